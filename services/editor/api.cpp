#include "api.hpp"

#include <algorithm>
#include <atomic>
#include <fstream>
#include <memory>
#include <sstream>

#include "api_parse.hpp"
#include "editor.hpp"

// Last: it pulls in <resolv.h>, whose `_res` macro breaks Eigen headers included after it.
#include <httplib.h>

namespace tbt::editor {

namespace {

using Req = httplib::Request;
using Res = httplib::Response;

// Every API error is a status with a JSON reason.
void reply_error(Res& res, int status, const std::string& why) {
  res.status = status;
  res.set_content(to_text({{"error", why}}), "application/json");
}
// The editor's errors by code: 400 a malformed value, 422 one past what the robot or motion has,
// 404 a missing motion or example, 409 the wrong moment, 503/504 a peer not there or not answering,
// 500 the disk or a bug.
int http_status(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalidArgument:
      return 400;
    case ErrorCode::kOutOfRange:
      return 422;
    case ErrorCode::kNotFound:
      return 404;
    case ErrorCode::kFailedPrecondition:
      return 409;
    case ErrorCode::kUnavailable:
      return 503;
    case ErrorCode::kUnsupported:
      return 501;
    case ErrorCode::kDeadlineExceeded:
      return 504;
    case ErrorCode::kDataLoss:
    case ErrorCode::kInternal:
      return 500;
  }
  return 500;
}
void reply_error(Res& res, const Error& e) {
  reply_error(res, http_status(e.code), e.message);
}
void reply(Res& res, const json& j) {
  res.set_content(to_text(j), "application/json");
}

// A request whose body was refused (api_parse.hpp): 400 with the reason.
void refuse(Res& res, const Error& e) {
  reply_error(res, 400, e.message);
}

// Runs an editor call and answers with the state, or the error's status and reason.
template <class R>
void answer(Res& res, Editor& editor, const R& r) {
  if (!r) return reply_error(res, r.error());
  reply(res, editor.state());
}

// The host part of a Host header ("localhost:8080" -> "localhost", "[::1]:8080" -> "::1").
std::string host_of(const std::string& header) {
  if (!header.empty() && header[0] == '[') {
    const auto end = header.find(']');
    return end == std::string::npos ? header : header.substr(1, end - 1);
  }
  return header.substr(0, header.find(':'));
}

// Why a request may not pass (empty: it may).
std::string gate(const Req& req, const std::vector<std::string>& hosts) {
  const std::string host_header = req.get_header_value("Host");
  const std::string host = host_of(host_header);
  if (std::find(hosts.begin(), hosts.end(), host) == hosts.end()) {
    return "the request is addressed to host '" + host_header +
           "', not to this editor (start it with --allow-host NAME to open the page under NAME)";
  }
  if (req.method == "GET" || req.method == "HEAD") return {};
  const std::string type = req.get_header_value("Content-Type");
  if (type.rfind("application/json", 0) != 0) {
    return "a request that changes anything must be JSON (Content-Type: application/json), not '" +
           type + "'";
  }
  const std::string origin = req.get_header_value("Origin");
  if (!origin.empty() && origin != "http://" + host_header) {
    return "a request from the page at '" + origin + "' may not change this editor";
  }
  return {};
}

// httplib compresses every response with brotli at its best quality when the client accepts it
// (browsers do): 3 s of CPU for the page's 570 kB of three.js on this machine, on every load,
// against 70 ms for gzip. Dropping "br" from what the request accepts leaves gzip. The request is
// httplib's own non-const object, handed to the handler as const.
void prefer_gzip(const Req& req) {
  auto& headers = const_cast<Req&>(req).headers;
  for (auto [at, end] = headers.equal_range("Accept-Encoding"); at != end; ++at) {
    std::string kept;
    std::size_t start = 0;
    while (start <= at->second.size()) {
      std::size_t comma = at->second.find(',', start);
      if (comma == std::string::npos) comma = at->second.size();
      std::string token = at->second.substr(start, comma - start);
      token.erase(0, token.find_first_not_of(' '));
      if (!token.empty() && token.rfind("br", 0) != 0) kept += (kept.empty() ? "" : ", ") + token;
      start = comma + 1;
    }
    at->second = kept;
  }
}

std::optional<std::string> read_file(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) return std::nullopt;
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

void install_api(httplib::Server& server, Editor& editor, const ApiOptions& options) {
  Editor* e = &editor;
  std::vector<std::string> hosts = {"127.0.0.1", "localhost", "::1"};
  hosts.insert(hosts.end(), options.allowed_hosts.begin(), options.allowed_hosts.end());
  server.set_pre_routing_handler([hosts](const Req& req, Res& res) {
    prefer_gzip(req);
    const std::string why = gate(req, hosts);
    if (why.empty()) return httplib::Server::HandlerResponse::Unhandled;
    reply_error(res, 403, to_valid_utf8(why));
    return httplib::Server::HandlerResponse::Handled;
  });
  server.Get("/api/state", [e](const Req&, Res& res) { reply(res, e->state()); });
  server.Get("/api/robot", [e](const Req&, Res& res) { reply(res, e->robot_json()); });
  server.Get("/api/robot/urdf", [e](const Req&, Res& res) {
    auto t = read_file(e->robot().urdf_path());
    if (!t) return reply_error(res, 500, "cannot read " + e->robot().urdf_path().string());
    res.set_content(*t, "application/xml");
  });
  server.Get("/api/robot/skin", [e](const Req&, Res& res) {
    auto t = read_file(e->robot().skin_path());
    if (!t) return reply_error(res, 500, "cannot read " + e->robot().skin_path().string());
    res.set_content(*t, "text/csv");
  });
  server.Get("/api/counters", [e](const Req&, Res& res) { reply(res, e->counters()); });
  server.Get("/api/motion",
             [e](const Req&, Res& res) { res.set_content(e->motion_json(), "application/json"); });
  server.Put("/api/motion", [e](const Req& req, Res& res) {
    auto m = parse_motion_request(req.body);
    if (!m) return refuse(res, m.error());
    answer(res, *e, e->set_motion(std::move(*m)));
  });
  server.Get("/api/motions", [e](const Req&, Res& res) { reply(res, e->list_motions()); });
  server.Post("/api/save", [e](const Req& req, Res& res) {
    auto b = parse_name_request(req.body);
    if (!b) return refuse(res, b.error());
    auto r = e->save(b->name);
    if (!r) return reply_error(res, r.error());
    reply(res, {{"path", *r}});
  });
  server.Post("/api/load", [e](const Req& req, Res& res) {
    auto b = parse_name_request(req.body);
    if (!b) return refuse(res, b.error());
    answer(res, *e, e->load(b->name));
  });
  server.Post("/api/new", [e](const Req&, Res& res) { answer(res, *e, e->new_motion()); });
  server.Post("/api/export", [e](const Req& req, Res& res) {
    auto b = parse_export_request(req.body);
    if (!b) return refuse(res, b.error());
    auto r = e->export_csv(b->name, b->rate, b->interpolation);
    if (!r) return reply_error(res, r.error());
    reply(res, {{"path", *r}});
  });

  server.Post("/api/play", [e](const Req& req, Res& res) {
    auto b = parse_play_request(req.body);
    if (!b) return refuse(res, b.error());
    answer(res, *e, e->play(b->speed, b->loop));
  });
  server.Post("/api/pause", [e](const Req&, Res& res) {
    e->pause();
    reply(res, e->state());
  });
  server.Post("/api/seek", [e](const Req& req, Res& res) {
    auto b = parse_seek_request(req.body);
    if (!b) return refuse(res, b.error());
    answer(res, *e, e->seek(b->time));
  });
  server.Post("/api/send_once", [e](const Req&, Res& res) { answer(res, *e, e->send_once()); });

  server.Post("/api/keyframes", [e](const Req& req, Res& res) {
    auto b = parse_insert_keyframe_request(req.body);
    if (!b) return refuse(res, b.error());
    auto r = e->insert_keyframe(b->time, std::move(b->position));
    if (!r) return reply_error(res, r.error());
    reply(res, {{"index", *r}});
  });
  server.Post("/api/keyframes/paste", [e](const Req& req, Res& res) {
    auto b = parse_paste_request(req.body);
    if (!b) return refuse(res, b.error());
    auto r = e->write_keyframes(std::move(b->keyframes));
    if (!r) return reply_error(res, r.error());
    reply(res, {{"indices", *r}});
  });
  server.Post("/api/keyframes/move", [e](const Req& req, Res& res) {
    auto b = parse_move_keyframe_request(req.body);
    if (!b) return refuse(res, b.error());
    auto r = e->move_keyframe(b->index, b->time);
    if (!r) return reply_error(res, r.error());
    reply(res, {{"index", *r}});
  });
  server.Post("/api/keyframes/delete", [e](const Req& req, Res& res) {
    auto b = parse_keyframe_index_request(req.body);
    if (!b) return refuse(res, b.error());
    answer(res, *e, e->delete_keyframe(b->index));
  });
  server.Post("/api/keyframes/delete_selection", [e](const Req& req, Res& res) {
    auto b = parse_selection_request(req.body, false);
    if (!b) return refuse(res, b.error());
    answer(res, *e, e->delete_keyframes(b->indices));
  });
  server.Post("/api/keyframes/shift", [e](const Req& req, Res& res) {
    auto b = parse_selection_request(req.body, true);
    if (!b) return refuse(res, b.error());
    auto r = e->move_keyframes(b->indices, b->shift);
    if (!r) return reply_error(res, r.error());
    reply(res, {{"indices", *r}});
  });
  server.Post("/api/keyframes/mirror", [e](const Req& req, Res& res) {
    auto b = parse_keyframe_index_request(req.body);
    if (!b) return refuse(res, b.error());
    answer(res, *e, e->mirror_keyframe(b->index));
  });
  server.Post("/api/interpolation", [e](const Req& req, Res& res) {
    auto b = parse_interpolation_request(req.body);
    if (!b) return refuse(res, b.error());
    answer(res, *e, e->set_interpolation(b->interpolation));
  });
  server.Post("/api/joints", [e](const Req& req, Res& res) {
    auto b = parse_joints_request(req.body);
    if (!b) return refuse(res, b.error());
    answer(res, *e, e->set_joints(b->values));
  });
  for (const bool redo : {false, true}) {
    server.Post(redo ? "/api/redo" : "/api/undo",
                [e, redo](const Req&, Res& res) { answer(res, *e, e->undo(redo)); });
  }

  server.Post("/api/pedal", [e](const Req& req, Res& res) {
    auto b = parse_pedal_request(req.body);
    if (!b) return refuse(res, b.error());
    answer(res, *e, e->pedal(b->pressed, b->episode));
  });
  server.Post("/api/stand_up", [e](const Req&, Res& res) { answer(res, *e, e->stand_up()); });
  server.Post("/api/hold", [e](const Req& req, Res& res) {
    auto b = parse_hold_request(req.body);
    if (!b) return refuse(res, b.error());
    answer(res, *e, e->hold(b->held));
  });
  server.Post("/api/compliant", [e](const Req& req, Res& res) {
    auto b = parse_compliant_request(req.body);
    if (!b) return refuse(res, b.error());
    answer(res, *e, e->set_compliant(b->joints));
  });
  server.Post("/api/touch", [e](const Req& req, Res& res) {
    auto b = parse_touch_request(req.body);
    if (!b) return refuse(res, b.error());
    answer(res, *e, e->touch(b->sensor, b->force, b->duration));
  });

  server.Get("/api/examples", [e](const Req&, Res& res) { reply(res, e->examples()); });
  // /api/examples/<id>/<action>: the id is digits only (at most 19: below 2^63), the action one
  // of three; anything else is no endpoint (404).
  server.Post(R"(/api/examples/([0-9]{1,19})/(enable|disable|delete))",
              [e](const Req& req, Res& res) {
                const std::uint64_t id = std::stoull(req.matches[1].str());
                if (id == 0) return reply_error(res, 404, "no example 0 (ids start at 1)");
                const std::string a = req.matches[2].str();
                const auto action = a == "enable"    ? Editor::ExampleAction::kEnable
                                    : a == "disable" ? Editor::ExampleAction::kDisable
                                                     : Editor::ExampleAction::kDelete;
                auto r = e->edit_example(id, action);
                if (!r) return reply_error(res, r.error());
                reply(res, *r);
              });

  // The live event stream (Server-Sent Events): state, joints, tactile (~20 Hz), interpretation,
  // motion, taught, teach_failed, counters, health, example. A comment line every second keeps it
  // alive.
  // Each stream holds a worker for as long as it is open: bounded, so streams cannot starve the
  // requests.
  auto streams = std::make_shared<std::atomic<std::size_t>>(0);
  server.Get("/api/events", [e, streams, max = options.max_event_streams](const Req&, Res& res) {
    if (streams->fetch_add(1) >= max) {
      streams->fetch_sub(1);
      return reply_error(
          res, 503,
          "too many event streams open (" + std::to_string(max) + "): close a page first");
    }
    auto sub = e->events().subscribe();
    res.set_header("Cache-Control", "no-cache");
    res.set_chunked_content_provider(
        "text/event-stream",
        [sub, e](std::size_t, httplib::DataSink& sink) {
          if (sub->closed()) {
            sink.done();
            return false;
          }
          auto ev = sub->next(std::chrono::milliseconds(1000));
          std::string out = ev ? "event: " + ev->type + "\ndata: " + ev->data + "\n\n"
                               : std::string(": alive\n\n");
          if (!ev && sub->closed()) {
            sink.done();
            return false;
          }
          return sink.write(out.data(), out.size());
        },
        [streams](bool) { streams->fetch_sub(1); });
  });
  server.set_error_handler([](const Req& req, Res& res) {
    if (res.status == 404 && req.path.rfind("/api/", 0) == 0 && res.body.empty()) {
      reply_error(res, 404, "no such API endpoint: " + to_valid_utf8(req.method + " " + req.path));
    }
  });
  // No request ends the editor: what a handler throws is a 500 with the reason.
  server.set_exception_handler([](const Req& req, Res& res, std::exception_ptr ep) {
    std::string why = "unknown exception";
    try {
      std::rethrow_exception(ep);
    } catch (const std::exception& x) {
      why = x.what();
    } catch (...) {
    }
    reply_error(res, 500,
                to_valid_utf8("internal error in " + req.method + " " + req.path + ": " + why));
  });

  // An edit the API has answered is durable: the autosave is written before the reply goes out,
  // and an edit that could not be is answered with the error (the edit itself stays made).
  server.set_post_routing_handler([e](const Req& req, Res& res) {
    if (req.method == "GET") return;
    if (auto r = e->autosave_if_due(); !r && res.status < 300) {
      reply_error(res, r.error());
      // httplib has already set the length of the body this replaces.
      res.headers.erase("Content-Length");
      res.set_header("Content-Length", std::to_string(res.body.size()));
    }
  });

  if (!options.static_dir.empty() && std::filesystem::is_directory(options.static_dir))
    server.set_mount_point("/", options.static_dir.string());
}

}  // namespace tbt::editor

#include "api.hpp"

#include <algorithm>
#include <atomic>
#include <fstream>
#include <memory>
#include <sstream>

#include "editor.hpp"
#include "tbt/json/fields.hpp"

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

// A request's body: a JSON object, its fields read by tbt::json (errors name the field).
struct Body {
  tbt::json::Document document{"", tbt::json::Style::kField};
  json value;
  tbt::json::Node node() const { return {document, value}; }
};

// The body; an empty body is {} when `required` is false. nullopt: refused (answered 400).
std::optional<Body> body(const Req& req, Res& res, bool required,
                         const char* what = "a JSON object") {
  Body b;
  if (req.body.empty()) {
    if (required) {
      reply_error(res, 400, std::string("a body is required: ") + what);
      return std::nullopt;
    }
    b.value = json::object();
    return b;
  }
  auto parsed = b.document.parse(req.body);
  if (!parsed) {
    reply_error(res, 400, parsed.error().message);
    return std::nullopt;
  }
  b.value = std::move(*parsed);
  if (auto o = b.node().object(); !o) {
    reply_error(res, 400, o.error().message);
    return std::nullopt;
  }
  return b;
}

// A field read from the body: its value, or nullopt after answering 400 with the reason.
template <class T>
std::optional<T> field(Res& res, Result<T> r) {
  if (!r) {
    reply_error(res, 400, r.error().message);
    return std::nullopt;
  }
  return std::move(*r);
}
// An optional field: absent is an empty value (`ok` true); present, it must pass `read`.
template <class F>
auto optional_field(Res& res, const Body& b, std::string_view key, bool& ok, F read)
    -> std::optional<typename decltype(read(std::declval<tbt::json::Node>()))::value_type> {
  ok = true;
  auto n = b.node().optional(key);
  if (!n) return std::nullopt;
  auto v = field(res, read(*n));
  ok = v.has_value();
  return v;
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
    auto m = motion::Motion::from_json_text(req.body, "request body");
    if (!m) return reply_error(res, 400, m.error().message);
    answer(res, *e, e->set_motion(std::move(*m)));
  });
  server.Get("/api/motions", [e](const Req&, Res& res) { reply(res, e->list_motions()); });
  server.Post("/api/save", [e](const Req& req, Res& res) {
    auto b = body(req, res, true, "{\"name\": motion name}");
    if (!b) return;
    auto name = field(res, b->node().string("name"));
    if (!name) return;
    auto r = e->save(*name);
    if (!r) return reply_error(res, r.error());
    reply(res, {{"path", *r}});
  });
  server.Post("/api/load", [e](const Req& req, Res& res) {
    auto b = body(req, res, true, "{\"name\": motion name}");
    if (!b) return;
    auto name = field(res, b->node().string("name"));
    if (!name) return;
    answer(res, *e, e->load(*name));
  });
  server.Post("/api/export", [e](const Req& req, Res& res) {
    auto b = body(req, res, true, "{\"name\", \"rate\"}");
    if (!b) return;
    auto name = field(res, b->node().string("name"));
    if (!name) return;
    bool ok = true;
    auto rate = optional_field(res, *b, "rate", ok, [](const auto& n) { return n.number(); });
    if (!ok) return;
    auto interpolation = motion::Interpolation::kLinear;
    auto text =
        optional_field(res, *b, "interpolation", ok, [](const auto& n) { return n.string(); });
    if (!ok) return;
    if (text) {
      auto i = motion::interpolation_from_string(*text);
      if (!i) return reply_error(res, 400, i.error().message);
      interpolation = *i;
    }
    auto r = e->export_csv(*name, rate.value_or(100.0), interpolation);
    if (!r) return reply_error(res, r.error());
    reply(res, {{"path", *r}});
  });

  server.Post("/api/play", [e](const Req& req, Res& res) {
    auto b = body(req, res, false);
    if (!b) return;
    bool ok = true;
    auto speed = optional_field(res, *b, "speed", ok, [](const auto& n) { return n.number(); });
    if (!ok) return;
    auto loop = optional_field(res, *b, "loop", ok, [](const auto& n) { return n.boolean(); });
    if (!ok) return;
    answer(res, *e, e->play(speed, loop));
  });
  server.Post("/api/pause", [e](const Req&, Res& res) {
    e->pause();
    reply(res, e->state());
  });
  server.Post("/api/seek", [e](const Req& req, Res& res) {
    auto b = body(req, res, true, "{\"time\": seconds}");
    if (!b) return;
    auto t = field(res, b->node().number("time"));
    if (!t) return;
    answer(res, *e, e->seek(*t));
  });
  server.Post("/api/send_once", [e](const Req&, Res& res) { answer(res, *e, e->send_once()); });

  server.Post("/api/keyframes", [e](const Req& req, Res& res) {
    auto b = body(req, res, false);
    if (!b) return;
    bool ok = true;
    auto t = optional_field(res, *b, "time", ok, [](const auto& n) { return n.number(); });
    if (!ok) return;
    auto position = optional_field(res, *b, "position", ok,
                                   [](const auto& n) { return n.template numbers<double>(); });
    if (!ok) return;
    auto r = e->insert_keyframe(t, std::move(position));
    if (!r) return reply_error(res, r.error());
    reply(res, {{"index", *r}});
  });
  server.Post("/api/keyframes/move", [e](const Req& req, Res& res) {
    auto b = body(req, res, true, "{\"index\", \"time\"}");
    if (!b) return;
    auto i = field(res, b->node().integer<std::size_t>("index"));
    if (!i) return;
    auto t = field(res, b->node().number("time"));
    if (!t) return;
    auto r = e->move_keyframe(*i, *t);
    if (!r) return reply_error(res, r.error());
    reply(res, {{"index", *r}});
  });
  server.Post("/api/keyframes/delete", [e](const Req& req, Res& res) {
    auto b = body(req, res, true, "{\"index\"}");
    if (!b) return;
    auto i = field(res, b->node().integer<std::size_t>("index"));
    if (!i) return;
    answer(res, *e, e->delete_keyframe(*i));
  });
  server.Post("/api/keyframes/mirror", [e](const Req& req, Res& res) {
    auto b = body(req, res, true, "{\"index\"}");
    if (!b) return;
    auto i = field(res, b->node().integer<std::size_t>("index"));
    if (!i) return;
    answer(res, *e, e->mirror_keyframe(*i));
  });
  server.Post("/api/interpolation", [e](const Req& req, Res& res) {
    auto b = body(req, res, true, "{\"interpolation\": \"linear\" | \"smooth\"}");
    if (!b) return;
    auto s = field(res, b->node().string("interpolation"));
    if (!s) return;
    auto i = motion::interpolation_from_string(*s);
    if (!i) return reply_error(res, 400, i.error().message);
    answer(res, *e, e->set_interpolation(*i));
  });
  server.Post("/api/joints", [e](const Req& req, Res& res) {
    auto b = body(req, res, true, "{\"joint name\": rad, ...}");
    if (!b) return;
    std::vector<std::pair<std::string, double>> values;
    for (const auto& [name, node] : b->node().members()) {
      auto v = field(res, node.number());  // rad
      if (!v) return;
      values.emplace_back(name, *v);
    }
    if (values.empty()) return reply_error(res, 400, "no joints given");
    answer(res, *e, e->set_joints(values));
  });
  for (const bool redo : {false, true}) {
    server.Post(redo ? "/api/redo" : "/api/undo",
                [e, redo](const Req&, Res& res) { answer(res, *e, e->undo(redo)); });
  }

  server.Post("/api/pedal", [e](const Req& req, Res& res) {
    auto b = body(req, res, true, "{\"pressed\": true | false, \"episode\"?: shown episode id}");
    if (!b) return;
    auto pressed = field(res, b->node().boolean("pressed"));
    if (!pressed) return;
    std::optional<std::uint64_t> episode;
    if (auto n = b->node().optional("episode"); n && !n->value().is_null()) {
      episode = field(res, n->integer<std::uint64_t>(1));  // the shown episode's id
      if (!episode) return;
    }
    answer(res, *e, e->pedal(*pressed, episode));
  });
  server.Post("/api/stand_up", [e](const Req&, Res& res) { answer(res, *e, e->stand_up()); });
  server.Post("/api/compliant", [e](const Req& req, Res& res) {
    auto b = body(req, res, true, "{\"joints\": [names]}");
    if (!b) return;
    auto list = field(res, b->node().array("joints"));
    if (!list) return;
    std::vector<std::string> joints;
    for (std::size_t k = 0; k < list->size(); ++k) {
      auto name = field(res, list->element(k).string());
      if (!name) return;
      joints.push_back(std::move(*name));
    }
    answer(res, *e, e->set_compliant(joints));
  });
  server.Post("/api/touch", [e](const Req& req, Res& res) {
    auto b = body(req, res, true, "{\"sensor\", \"force\", \"duration\"}");
    if (!b) return;
    // The sensor's id as given: never truncated to an int (4294967376 is not sensor 80).
    auto sensor = field(res, b->node().integer<int>("sensor", 0));
    if (!sensor) return;
    auto force = field(res, b->node().number("force"));
    if (!force) return;
    bool ok = true;
    auto duration =
        optional_field(res, *b, "duration", ok, [](const auto& n) { return n.number(); });
    if (!ok) return;
    answer(res, *e, e->touch(*sensor, *force, duration.value_or(0.3)));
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

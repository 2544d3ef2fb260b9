#include "api.hpp"

#include <fstream>
#include <sstream>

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

// The body as a JSON object; an empty body is {} when `required` is false.
std::optional<json> body(const Req& req, Res& res, bool required,
                         const char* what = "a JSON object") {
  if (req.body.empty()) {
    if (!required) return json::object();
    reply_error(res, 400, std::string("a body is required: ") + what);
    return std::nullopt;
  }
  try {
    json j = json::parse(req.body);
    if (!j.is_object()) {
      reply_error(res, 400, "the body must be a JSON object");
      return std::nullopt;
    }
    return j;
  } catch (const json::exception& e) {
    reply_error(res, 400, std::string("malformed JSON: ") + e.what());
    return std::nullopt;
  }
}

// Typed fields, with the reason when missing or mistyped.
std::optional<double> number(const json& b, const char* key, Res& res, bool required = true) {
  if (!b.contains(key)) {
    if (required) reply_error(res, 400, std::string("'") + key + "' is required");
    return std::nullopt;
  }
  if (!b[key].is_number()) {
    reply_error(res, 400, std::string("'") + key + "' must be a number");
    return std::nullopt;
  }
  return b[key].get<double>();
}
std::optional<std::size_t> index(const json& b, Res& res) {
  if (!b.contains("index") || !b["index"].is_number_unsigned()) {
    reply_error(res, 400, "'index' (keyframe index, an integer >= 0) is required");
    return std::nullopt;
  }
  return b["index"].get<std::size_t>();
}
std::optional<std::string> string(const json& b, const char* key, Res& res) {
  if (!b.contains(key) || !b[key].is_string()) {
    reply_error(res, 400, std::string("'") + key + "' (a string) is required");
    return std::nullopt;
  }
  return b[key].get<std::string>();
}

// Runs an editor call and answers with the state, or the error's status and reason.
template <class R>
void answer(Res& res, Editor& editor, const R& r) {
  if (!r) return reply_error(res, r.error());
  reply(res, editor.state());
}

std::optional<std::string> read_file(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) return std::nullopt;
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

void install_api(httplib::Server& server, Editor& editor, const std::filesystem::path& static_dir) {
  Editor* e = &editor;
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
    auto name = string(*b, "name", res);
    if (!name) return;
    auto r = e->save(*name);
    if (!r) return reply_error(res, r.error());
    reply(res, {{"path", *r}});
  });
  server.Post("/api/load", [e](const Req& req, Res& res) {
    auto b = body(req, res, true, "{\"name\": motion name}");
    if (!b) return;
    auto name = string(*b, "name", res);
    if (!name) return;
    answer(res, *e, e->load(*name));
  });
  server.Post("/api/export", [e](const Req& req, Res& res) {
    auto b = body(req, res, true, "{\"name\", \"rate\"}");
    if (!b) return;
    auto name = string(*b, "name", res);
    if (!name) return;
    auto rate = number(*b, "rate", res, false);
    if (!rate && b->contains("rate")) return;
    auto interpolation = motion::Interpolation::kLinear;
    if (b->contains("interpolation")) {
      if (!(*b)["interpolation"].is_string())
        return reply_error(res, 400, "'interpolation' must be a string");
      auto i = motion::interpolation_from_string((*b)["interpolation"].get<std::string>());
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
    auto speed = number(*b, "speed", res, false);
    if (!speed && b->contains("speed")) return;
    std::optional<bool> loop;
    if (b->contains("loop")) {
      if (!(*b)["loop"].is_boolean()) return reply_error(res, 400, "'loop' must be true or false");
      loop = (*b)["loop"].get<bool>();
    }
    answer(res, *e, e->play(speed, loop));
  });
  server.Post("/api/pause", [e](const Req&, Res& res) {
    e->pause();
    reply(res, e->state());
  });
  server.Post("/api/seek", [e](const Req& req, Res& res) {
    auto b = body(req, res, true, "{\"time\": seconds}");
    if (!b) return;
    auto t = number(*b, "time", res);
    if (!t) return;
    answer(res, *e, e->seek(*t));
  });
  server.Post("/api/send_once", [e](const Req&, Res& res) { answer(res, *e, e->send_once()); });

  server.Post("/api/keyframes", [e](const Req& req, Res& res) {
    auto b = body(req, res, false);
    if (!b) return;
    auto t = number(*b, "time", res, false);
    if (!t && b->contains("time")) return;
    std::optional<std::vector<double>> position;
    if (b->contains("position")) {
      if (!(*b)["position"].is_array())
        return reply_error(res, 400, "'position' must be an array (rad per joint)");
      position.emplace();
      for (const auto& v : (*b)["position"]) {
        if (!v.is_number()) return reply_error(res, 400, "'position' must hold numbers only");
        position->push_back(v.get<double>());
      }
    }
    auto r = e->insert_keyframe(t, std::move(position));
    if (!r) return reply_error(res, r.error());
    reply(res, {{"index", *r}});
  });
  server.Post("/api/keyframes/move", [e](const Req& req, Res& res) {
    auto b = body(req, res, true, "{\"index\", \"time\"}");
    if (!b) return;
    auto i = index(*b, res);
    if (!i) return;
    auto t = number(*b, "time", res);
    if (!t) return;
    auto r = e->move_keyframe(*i, *t);
    if (!r) return reply_error(res, r.error());
    reply(res, {{"index", *r}});
  });
  server.Post("/api/keyframes/delete", [e](const Req& req, Res& res) {
    auto b = body(req, res, true, "{\"index\"}");
    if (!b) return;
    auto i = index(*b, res);
    if (!i) return;
    answer(res, *e, e->delete_keyframe(*i));
  });
  server.Post("/api/keyframes/mirror", [e](const Req& req, Res& res) {
    auto b = body(req, res, true, "{\"index\"}");
    if (!b) return;
    auto i = index(*b, res);
    if (!i) return;
    answer(res, *e, e->mirror_keyframe(*i));
  });
  server.Post("/api/interpolation", [e](const Req& req, Res& res) {
    auto b = body(req, res, true, "{\"interpolation\": \"linear\" | \"smooth\"}");
    if (!b) return;
    auto s = string(*b, "interpolation", res);
    if (!s) return;
    auto i = motion::interpolation_from_string(*s);
    if (!i) return reply_error(res, 400, i.error().message);
    answer(res, *e, e->set_interpolation(*i));
  });
  server.Post("/api/joints", [e](const Req& req, Res& res) {
    auto b = body(req, res, true, "{\"joint name\": rad, ...}");
    if (!b) return;
    std::vector<std::pair<std::string, double>> values;
    for (const auto& [name, v] : b->items()) {
      if (!v.is_number())
        return reply_error(res, 400, "joint '" + name + "': the value must be a number (rad)");
      values.emplace_back(name, v.get<double>());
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
    if (!b->contains("pressed") || !(*b)["pressed"].is_boolean()) {
      return reply_error(res, 400, "'pressed' (true or false) is required");
    }
    std::optional<std::uint64_t> episode;
    if (b->contains("episode") && !(*b)["episode"].is_null()) {
      const json& v = (*b)["episode"];
      if (!v.is_number_unsigned() || v.get<std::uint64_t>() == 0) {
        return reply_error(res, 400, "'episode' must be the shown episode's id (an integer >= 1)");
      }
      episode = v.get<std::uint64_t>();
    }
    answer(res, *e, e->pedal((*b)["pressed"].get<bool>(), episode));
  });
  server.Post("/api/stand_up", [e](const Req&, Res& res) { answer(res, *e, e->stand_up()); });
  server.Post("/api/compliant", [e](const Req& req, Res& res) {
    auto b = body(req, res, true, "{\"joints\": [names]}");
    if (!b) return;
    if (!b->contains("joints") || !(*b)["joints"].is_array())
      return reply_error(res, 400, "'joints' (an array of names) is required");
    std::vector<std::string> joints;
    for (const auto& j : (*b)["joints"]) {
      if (!j.is_string()) return reply_error(res, 400, "'joints' must hold joint names");
      joints.push_back(j.get<std::string>());
    }
    answer(res, *e, e->set_compliant(joints));
  });
  server.Post("/api/touch", [e](const Req& req, Res& res) {
    auto b = body(req, res, true, "{\"sensor\", \"force\", \"duration\"}");
    if (!b) return;
    if (!b->contains("sensor") || !(*b)["sensor"].is_number_integer()) {
      return reply_error(res, 400, "'sensor' (sensor id, an integer) is required");
    }
    auto force = number(*b, "force", res);
    if (!force) return;
    auto duration = number(*b, "duration", res, false);
    if (!duration && b->contains("duration")) return;
    answer(res, *e, e->touch((*b)["sensor"].get<int>(), *force, duration.value_or(0.3)));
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
  server.Get("/api/events", [e](const Req&, Res& res) {
    auto sub = e->events().subscribe();
    res.set_header("Cache-Control", "no-cache");
    res.set_chunked_content_provider(
        "text/event-stream", [sub, e](std::size_t, httplib::DataSink& sink) {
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
        });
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

  if (!static_dir.empty() && std::filesystem::is_directory(static_dir))
    server.set_mount_point("/", static_dir.string());
}

}  // namespace tbt::editor

#include "tbt/teach/http_studio.hpp"

#include <httplib.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>
#include <thread>

namespace tbt::teach {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

struct HttpStudio::Reply {
  int status = 0;
  json body;
};

namespace {

std::chrono::milliseconds ms(double s) {
  return std::chrono::milliseconds(static_cast<long long>(s * 1000.0));
}

}  // namespace

HttpStudio::HttpStudio(const std::string& host, int port, const robot::Description& robot)
    : host_(host),
      port_(port),
      robot_(robot),
      http_(std::make_unique<httplib::Client>(host, port)) {
  http_->set_connection_timeout(2);
  http_->set_read_timeout(10);
}

HttpStudio::~HttpStudio() = default;

Result<HttpStudio::Reply> HttpStudio::call(const std::string& method, const std::string& path,
                                           const std::string& body) {
  httplib::Result r = method == "GET"   ? http_->Get(path)
                      : method == "PUT" ? http_->Put(path, body, "application/json")
                                        : http_->Post(path, body, "application/json");
  if (!r) {
    return make_error(method + " " + path + ": no answer from the editor at " + host_ + ":" +
                      std::to_string(port_) + " (" + httplib::to_string(r.error()) + ")");
  }
  Reply reply{r->status, json::parse(r->body, nullptr, false)};
  if (r->status >= 400) {
    const std::string why = reply.body.is_object() && reply.body.contains("error")
                                ? reply.body["error"].get<std::string>()
                                : r->body;
    return make_error(method + " " + path + ": " + std::to_string(r->status) + " " + why);
  }
  return reply;
}

Result<HttpStudio::Reply> HttpStudio::state() {
  return call("GET", "/api/state", "");
}

Result<std::vector<double>> HttpStudio::posture_of(const Reply& state) const {
  // The motion loaded by open() has every motor in motor order, so its posture is the robot's.
  const json& p = state.body.is_object() ? state.body["posture"] : json();
  if (!p.is_array() || p.size() != robot_.motor_count()) {
    return make_error("the editor's state has no posture of " +
                      std::to_string(robot_.motor_count()) + " joints");
  }
  std::vector<double> out;
  for (const json& v : p) out.push_back(v.get<double>());
  return out;
}

Result<std::unique_ptr<HttpStudio>> HttpStudio::open(const std::string& host, int port,
                                                     const robot::Description& robot,
                                                     const std::vector<double>& start,
                                                     const std::string& motion_name,
                                                     double wait_s) {
  std::unique_ptr<HttpStudio> s(new HttpStudio(host, port, robot));
  const auto deadline = Clock::now() + ms(wait_s);
  std::string last = "no answer";
  while (true) {
    auto st = s->state();
    if (st) {
      const json& h = st->body["health"];
      if (h.is_object() && h.value("robot", false) && h.value("interpreter_ready", false)) {
        s->interpreter_config_ = st->body.value("interpreter_config", std::string());
        break;
      }
      last = "health " + h.dump();
    } else {
      last = st.error().message;
    }
    if (Clock::now() > deadline) {
      return make_error("the editor did not see the robot and a ready interpreter within " +
                        std::to_string(wait_s) + " s: " + last);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  json joints = json::array();
  for (std::size_t j = 0; j < robot.motor_count(); ++j) joints.push_back(robot.motor_joint(j).name);
  const json motion = {{"format", "tbt-motion"},
                       {"version", 1},
                       {"name", motion_name},
                       {"joints", joints},
                       {"keyframes", json::array({{{"time", 0.0}, {"position", start}}})}};
  if (auto ok = s->call("POST", "/api/pause", "{}"); !ok) return std::unexpected(ok.error());
  if (auto ok = s->call("PUT", "/api/motion", motion.dump()); !ok) {
    return std::unexpected(ok.error());
  }
  if (auto ok = s->call("POST", "/api/seek", json{{"time", 0.0}}.dump()); !ok) {
    return std::unexpected(ok.error());
  }
  if (auto ok = s->call("POST", "/api/send_once", "{}"); !ok) return std::unexpected(ok.error());
  s->wait_robot_at(start, 10.0);
  return s;
}

void HttpStudio::wait_robot_at(const std::vector<double>& posture, double timeout_s) {
  httplib::Client c(host_, port_);
  c.set_read_timeout(static_cast<time_t>(timeout_s) + 2);
  const auto deadline = Clock::now() + ms(timeout_s);
  std::string buffer;
  int close_in_a_row = 0;
  c.Get("/api/events", [&](const char* data, std::size_t n) {
    buffer.append(data, n);
    for (std::size_t end; (end = buffer.find("\n\n")) != std::string::npos;) {
      const std::string block = buffer.substr(0, end);
      buffer.erase(0, end + 2);
      if (block.rfind("event: joints\n", 0) != 0) continue;
      const auto at = block.find("data: ");
      if (at == std::string::npos) continue;
      const json j = json::parse(block.substr(at + 6), nullptr, false);
      if (!j.is_object() || !j["position"].is_array()) continue;
      double worst = 0.0;
      for (std::size_t k = 0; k < posture.size() && k < j["position"].size(); ++k) {
        worst = std::max(worst, std::abs(j["position"][k].get<double>() - posture[k]));
      }
      close_in_a_row = worst < 0.03 ? close_in_a_row + 1 : 0;
    }
    // Two events in a row (~0.1 s) close enough: the robot is there and settled.
    return close_in_a_row < 2 && Clock::now() < deadline;
  });
}

Result<std::vector<double>> HttpStudio::seek(double time) {
  auto st = state();
  if (!st) return std::unexpected(st.error());
  // The editor clamps a seek to the motion's duration: beyond it, the keyframe is made first,
  // holding the posture at the end (which is what the playhead would show there anyway).
  if (time > st->body.value("duration", 0.0) + 1e-9) {
    auto end = posture_of(*st);
    if (!end) return std::unexpected(end.error());
    if (auto ok = call("POST", "/api/seek", json{{"time", st->body.value("duration", 0.0)}}.dump());
        !ok) {
      return std::unexpected(ok.error());
    }
    auto at_end = state();
    if (!at_end) return std::unexpected(at_end.error());
    auto q = posture_of(*at_end);
    if (!q) return std::unexpected(q.error());
    if (auto ok = call("POST", "/api/keyframes", json{{"time", time}, {"position", *q}}.dump());
        !ok) {
      return std::unexpected(ok.error());
    }
  }
  auto r = call("POST", "/api/seek", json{{"time", time}}.dump());
  if (!r) return std::unexpected(r.error());
  auto q = posture_of(*r);
  if (!q) return std::unexpected(q.error());
  wait_robot_at(*q, 5.0);
  last_seen_ = false;
  return q;
}

Result<Studio::Response> HttpStudio::touch(std::span<const Press> presses) {
  auto st = state();
  if (!st) return std::unexpected(st.error());
  auto before = posture_of(*st);
  if (!before) return std::unexpected(before.error());
  const auto touches = st->body.value("touches", 0);
  double longest = 0.0;
  for (const Press& p : presses) {
    const double force =
        p.pressure * robot_.sensors()[static_cast<std::size_t>(p.sensor)].full_scale;
    auto ok = call("POST", "/api/touch",
                   json{{"sensor", p.sensor}, {"force", force}, {"duration", p.duration}}.dump());
    if (!ok) return std::unexpected(ok.error());
    longest = std::max(longest, p.duration);
  }
  Response response;
  response.posture = *before;
  response.change.assign(before->size(), 0.0);
  last_seen_ = false;
  // The final interpretation comes after the release and the episode's hold time; on the
  // simulated skin an episode can outlast the press (weight shifting on the soles).
  const auto deadline = Clock::now() + ms(longest + 6.0);
  while (Clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    auto now = state();
    if (!now) return std::unexpected(now.error());
    const json& health = now->body["health"];
    if (health.is_object() && health.value("fallen", false)) {
      return make_error("the robot has fallen (the simulator says so): the session cannot go on");
    }
    if (now->body.value("touches", 0) <= touches) continue;
    // Counted: the final interpretation arrived and was applied at the playhead.
    auto after = posture_of(*now);
    if (!after) return std::unexpected(after.error());
    response.seen = true;
    response.posture = *after;
    for (std::size_t j = 0; j < after->size(); ++j) response.change[j] = (*after)[j] - (*before)[j];
    before_ = *before;
    last_seen_ = true;
    wait_robot_at(*after, 3.0);  // the next touch's context is the measured posture
    return response;
  }
  return response;
}

Result<std::vector<double>> HttpStudio::teach(std::span<const double> shown) {
  if (!last_seen_) return make_error("teach: no touch to teach");
  auto st = state();
  if (!st) return std::unexpected(st.error());
  const auto taught = st->body.value("taught", 0);
  const auto failed = st->body.value("teach_failed", 0);
  if (auto ok = call("POST", "/api/pedal", json{{"pressed", true}}.dump()); !ok) {
    return std::unexpected(ok.error());
  }
  json sliders = json::object();
  std::vector<double> after = before_;
  for (std::size_t j = 0; j < shown.size(); ++j) {
    const robot::Joint& joint = robot_.motor_joint(j);
    after[j] = std::clamp(before_[j] + shown[j], joint.lower, joint.upper);
    if (shown[j] != 0.0) sliders[joint.name] = after[j];
  }
  if (!sliders.empty()) {
    if (auto ok = call("POST", "/api/joints", sliders.dump()); !ok) {
      return std::unexpected(ok.error());
    }
  }
  wait_robot_at(after, 3.0);
  if (auto ok = call("POST", "/api/pedal", json{{"pressed", false}}.dump()); !ok) {
    return std::unexpected(ok.error());
  }
  const auto deadline = Clock::now() + std::chrono::seconds(7);
  while (Clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    auto now = state();
    if (!now) return std::unexpected(now.error());
    if (now->body.value("teach_failed", 0) > failed) {
      return make_error("teach: the interpreter did not acknowledge the example (" +
                        now->body.value("last_error", std::string()) + ")");
    }
    if (now->body.value("taught", 0) > taught) {
      last_seen_ = false;
      return posture_of(*now);
    }
  }
  return make_error("teach: no acknowledgement within 7 s");
}

Result<void> HttpStudio::set_posture(std::span<const double> posture) {
  json sliders = json::object();
  for (std::size_t j = 0; j < posture.size(); ++j) sliders[robot_.motor_joint(j).name] = posture[j];
  if (auto ok = call("POST", "/api/joints", sliders.dump()); !ok)
    return std::unexpected(ok.error());
  wait_robot_at(std::vector<double>(posture.begin(), posture.end()), 3.0);
  last_seen_ = false;
  return {};
}

Result<void> HttpStudio::keep_keyframe() {
  auto st = state();
  if (!st) return std::unexpected(st.error());
  if (st->body.contains("keyframe_here") && !st->body["keyframe_here"].is_null())
    return {};  // its index
  // Without a position the editor takes the posture at the playhead.
  if (auto ok =
          call("POST", "/api/keyframes", json{{"time", st->body.value("playhead", 0.0)}}.dump());
      !ok) {
    return std::unexpected(ok.error());
  }
  return {};
}

}  // namespace tbt::teach

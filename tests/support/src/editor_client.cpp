#include "tbt/testing/editor_client.hpp"

#include <thread>

// Last: it pulls in <resolv.h>, whose `_res` macro breaks Eigen headers included after it.
#include <httplib.h>

namespace tbt::testing {

using json = nlohmann::json;

namespace {
ApiReply to_reply(const httplib::Result& r) {
  ApiReply out;
  if (!r) return out;
  out.status = r->status;
  out.text = r->body;
  out.body = json::parse(r->body, nullptr, false);  // discarded (not an exception) when not JSON
  return out;
}
}  // namespace

EditorClient::EditorClient(int port)
    : port_(port), http_(std::make_unique<httplib::Client>("127.0.0.1", port)) {
  http_->set_connection_timeout(2);
  http_->set_read_timeout(10);
}
EditorClient::~EditorClient() = default;

bool EditorClient::wait_up(std::chrono::milliseconds timeout) {
  return wait_state([](const json& s) { return s.is_object(); }, timeout);
}

ApiReply EditorClient::get(const std::string& path) {
  return to_reply(http_->Get(path));
}
ApiReply EditorClient::post(const std::string& path, const json& body) {
  return to_reply(http_->Post(path, body.dump(), "application/json"));
}
ApiReply EditorClient::put(const std::string& path, const std::string& body) {
  return to_reply(http_->Put(path, body, "application/json"));
}
ApiReply EditorClient::post_text(const std::string& path, const std::string& body,
                                 const std::string& content_type) {
  return to_reply(http_->Post(path, body, content_type));
}
ApiReply EditorClient::send(const std::string& method, const std::string& path,
                            const std::string& body, const std::string& content_type,
                            const std::vector<std::pair<std::string, std::string>>& headers) {
  httplib::Headers h;
  for (const auto& [k, v] : headers) h.emplace(k, v);
  if (method == "GET") return to_reply(http_->Get(path, h));
  return to_reply(http_->Post(path, h, body, content_type));
}

json EditorClient::state() {
  auto r = get("/api/state");
  return r.status == 200 ? r.body : json();
}

bool EditorClient::wait_state(const std::function<bool(const json&)>& pred,
                              std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    if (auto s = state(); !s.is_null() && pred(s)) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

std::vector<SseEvent> EditorClient::read_events(
    const std::function<bool(const std::vector<SseEvent>&)>& done,
    std::chrono::milliseconds timeout) {
  std::vector<SseEvent> events;
  httplib::Client c("127.0.0.1", port_);
  c.set_read_timeout(std::chrono::duration_cast<std::chrono::seconds>(timeout).count() + 1);
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  std::string buffer;
  c.Get("/api/events", [&](const char* data, std::size_t n) {
    buffer.append(data, n);
    // Events are separated by a blank line; each has "event:" and "data:" lines.
    for (std::size_t end; (end = buffer.find("\n\n")) != std::string::npos;) {
      const std::string block = buffer.substr(0, end);
      buffer.erase(0, end + 2);
      SseEvent e;
      std::size_t pos = 0;
      while (pos < block.size()) {
        std::size_t nl = block.find('\n', pos);
        if (nl == std::string::npos) nl = block.size();
        const std::string line = block.substr(pos, nl - pos);
        if (line.rfind("event: ", 0) == 0) e.type = line.substr(7);
        if (line.rfind("data: ", 0) == 0) e.data = json::parse(line.substr(6), nullptr, false);
        pos = nl + 1;
      }
      if (!e.type.empty()) events.push_back(std::move(e));
    }
    return !done(events) && std::chrono::steady_clock::now() < deadline;
  });
  return events;
}

}  // namespace tbt::testing

#pragma once
// Drives tbt-editor through its control API exactly as the page or a script does: JSON requests,
// the state, bounded waits on it, and the live event stream.
#include <chrono>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace httplib {
class Client;
}

namespace tbt::testing {

struct ApiReply {
  int status = 0;  // 0: no answer (connection failed)
  nlohmann::json body;
  std::string text;
};

struct SseEvent {
  std::string type;
  nlohmann::json data;
};

class EditorClient {
 public:
  explicit EditorClient(int port);
  ~EditorClient();
  EditorClient(const EditorClient&) = delete;
  EditorClient& operator=(const EditorClient&) = delete;

  int port() const { return port_; }
  // Waits (bounded) until GET /api/state answers.
  bool wait_up(std::chrono::milliseconds timeout = std::chrono::seconds(10));
  ApiReply get(const std::string& path);
  ApiReply post(const std::string& path, const nlohmann::json& body = nlohmann::json::object());
  ApiReply put(const std::string& path, const std::string& body);
  // A body sent as given (bytes a JSON encoder would refuse to write, another content type).
  ApiReply post_text(const std::string& path, const std::string& body,
                     const std::string& content_type = "application/json");
  // A request with headers of the caller's (Host, Origin: as another site's page would send).
  ApiReply send(const std::string& method, const std::string& path, const std::string& body,
                const std::string& content_type,
                const std::vector<std::pair<std::string, std::string>>& headers);
  nlohmann::json state();
  // Polls the state until `pred` holds; false after `timeout`.
  bool wait_state(const std::function<bool(const nlohmann::json&)>& pred,
                  std::chrono::milliseconds timeout = std::chrono::seconds(10));
  // Reads /api/events until `done` returns true for the events so far, or `timeout`.
  std::vector<SseEvent> read_events(const std::function<bool(const std::vector<SseEvent>&)>& done,
                                    std::chrono::milliseconds timeout = std::chrono::seconds(10));

 private:
  int port_;
  std::unique_ptr<httplib::Client> http_;
};

}  // namespace tbt::testing

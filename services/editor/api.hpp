#pragma once
// The editor's one control API (HTTP + JSON, and a Server-Sent-Events stream): everything the page
// does, scripts and tests do the same way. Documented in services/editor/README.md ("The editor's
// control API").
#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

namespace httplib {
class Server;
}

namespace tbt::editor {

class Editor;

struct ApiOptions {
  std::filesystem::path static_dir;  // served at / (the page) when it exists
  // Host names a request may be addressed to (besides 127.0.0.1, localhost and ::1): the page
  // must be opened under one of them. A page of another site, or one rebound to this address by
  // DNS, names another host and is refused.
  std::vector<std::string> allowed_hosts;
  std::size_t max_event_streams = 8;  // of the server's workers; the rest stay for requests
};

// The editor's routes, and the gate every request passes first: its Host must be this editor's,
// a request that changes anything must be JSON (Content-Type application/json: a cross-site form
// or text/plain POST cannot be) and, if it says where it comes from, come from the page's origin.
void install_api(httplib::Server& server, Editor& editor, const ApiOptions& options);

}  // namespace tbt::editor

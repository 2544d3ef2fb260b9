#pragma once
// The editor's one control API (HTTP + JSON, and a Server-Sent-Events stream): everything the page
// does, scripts and tests do the same way. Documented in services/editor/README.md ("The editor's control API").
#include <filesystem>

namespace httplib {
class Server;
}

namespace tbt::editor {

class Editor;

// `static_dir`, when it exists, is served at / (the page).
void install_api(httplib::Server& server, Editor& editor, const std::filesystem::path& static_dir);

}  // namespace tbt::editor

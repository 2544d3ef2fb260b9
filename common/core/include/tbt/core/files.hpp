#pragma once
// Files every process writes the same way.
#include <filesystem>
#include <string_view>

#include "tbt/core/error.hpp"

namespace tbt {

// Writes `content` to `file` so that a crash, a power cut or a full disk leaves either the old
// file or the new one, whole: a temporary sibling (unique per process and call) written in full,
// fsync'ed, renamed over `file`, then the directory fsync'ed so the rename itself is durable.
// Errors: kUnavailable when the temporary cannot be created (a missing or read-only directory),
// kDataLoss when the content could not be made durable (write, fsync, rename); `file` is then
// unchanged and no temporary is left behind.
Result<void> write_file_atomically(const std::filesystem::path& file, std::string_view content);

// Where a process keeps its data when not told (--data-dir): $TBT_DATA_DIR, else
// $HOME/.local/share/tbt, else .tbt in the working directory. One rule, so that the editor and
// the interpreter started the same way find the same files.
std::filesystem::path default_data_dir();

}  // namespace tbt

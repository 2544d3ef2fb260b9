#pragma once
// Starts a real TbT process for a test and always stops it: SIGTERM, then SIGKILL after a bound.
#include <sys/types.h>

#include <chrono>
#include <string>
#include <vector>

namespace tbt::testing {

class Process {
 public:
  // Starts `path` with `args`; stdout+stderr go to `log_path` (appended) when not empty.
  Process(const std::string& path, const std::vector<std::string>& args,
          const std::string& log_path = {});
  ~Process();
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;

  pid_t pid() const { return pid_; }
  bool running();
  // Sends SIGTERM, waits up to `grace`, then SIGKILL. Returns the exit status (-signal if killed).
  // A process still running after `grace` has what its threads do written to stderr first.
  int stop(std::chrono::milliseconds grace = std::chrono::seconds(5));
  void kill_hard();
  // Waits for the process to exit on its own; returns false on timeout.
  bool wait_exit(std::chrono::milliseconds timeout, int* status = nullptr);

 private:
  void describe_stuck(std::chrono::milliseconds grace);
  std::string path_;
  std::string log_path_;
  pid_t pid_ = -1;
  int status_ = 0;
  bool exited_ = false;
};

// Log file path for a test's process output, under the build tree's test output directory.
std::string log_path(const std::string& name);

}  // namespace tbt::testing

#include "tbt/testing/process.hpp"

#include <fcntl.h>
#include <linux/close_range.h>
#include <sched.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <deque>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <thread>

namespace tbt::testing {

Process::Process(const std::string& path, const std::vector<std::string>& args,
                 const std::string& log_path)
    : path_(path), log_path_(log_path) {
  std::vector<std::string> argv_s{path};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& s : argv_s) argv.push_back(s.data());
  argv.push_back(nullptr);
  pid_ = ::fork();
  if (pid_ < 0) throw std::runtime_error("fork failed");
  if (pid_ == 0) {
    if (!log_path.empty()) {
      int fd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      if (fd >= 0) {
        ::dup2(fd, 1);
        ::dup2(fd, 2);
        ::close(fd);
      }
    }
    // The test's own DDS sockets (and other descriptors) must not live on in the child.
    ::close_range(3, ~0U, 0);
    ::execv(path.c_str(), argv.data());
    ::_exit(127);
  }
}

Process::~Process() {
  if (!exited_) stop();
}

bool Process::running() {
  if (exited_) return false;
  int st = 0;
  pid_t r = ::waitpid(pid_, &st, WNOHANG);
  if (r == pid_) {
    exited_ = true;
    status_ = WIFEXITED(st) ? WEXITSTATUS(st) : -WTERMSIG(st);
    return false;
  }
  return true;
}

bool Process::wait_exit(std::chrono::milliseconds timeout, int* status) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (running()) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    // waitpid has no timeout; a child's exit is polled at a fine grain, bounded by `timeout`.
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  if (status != nullptr) *status = status_;
  return true;
}

int Process::stop(std::chrono::milliseconds grace) {
  if (!running()) return status_;
  ::kill(pid_, SIGTERM);
  if (!wait_exit(grace)) {
    describe_stuck(grace);
    ::kill(pid_, SIGKILL);
    wait_exit(std::chrono::seconds(10));
  }
  return status_;
}

// A process that ignores SIGTERM is a hang to find, not to kill quietly: what each of its threads
// is doing goes to the test's output (a backtrace where gdb is installed), with its log's tail.
void Process::describe_stuck(std::chrono::milliseconds grace) {
  std::fprintf(stderr, "tbt-testing: %s (pid %d) did not exit within %.1f s of SIGTERM\n",
               path_.c_str(), static_cast<int>(pid_), grace.count() / 1000.0);
  const std::string task = "/proc/" + std::to_string(pid_) + "/task";
  std::error_code ec;
  for (const auto& t : std::filesystem::directory_iterator(task, ec)) {
    auto first_line = [&](const char* name) {
      std::ifstream in(t.path() / name);
      std::string line;
      std::getline(in, line);
      return line;
    };
    const std::string stat = first_line("stat");
    const auto close = stat.rfind(')');
    const pid_t tid = static_cast<pid_t>(std::atoi(t.path().filename().c_str()));
    const int policy = ::sched_getscheduler(tid);
    std::fprintf(stderr, "  thread %d: state %s, %s, in %s\n", static_cast<int>(tid),
                 close == std::string::npos || close + 2 >= stat.size()
                     ? "?"
                     : stat.substr(close + 2, 1).c_str(),
                 policy == SCHED_FIFO ? "SCHED_FIFO"
                 : policy == SCHED_RR ? "SCHED_RR"
                                      : "normal",
                 first_line("wchan").c_str());
  }
  if (::access("/usr/bin/gdb", X_OK) == 0) {
    const std::string gdb = "timeout 30 /usr/bin/gdb -p " + std::to_string(pid_) +
                            " -batch -ex 'thread apply all bt' 2>&1 | grep -v '^\\[New LWP' >&2";
    std::fflush(stderr);
    (void)std::system(gdb.c_str());
  }
  if (!log_path_.empty()) {
    std::ifstream in(log_path_);
    std::deque<std::string> lines;
    for (std::string line; std::getline(in, line);) {
      lines.push_back(std::move(line));
      if (lines.size() > 30) lines.pop_front();
    }
    std::fprintf(stderr, "  the end of its log (%s):\n", log_path_.c_str());
    for (const auto& line : lines) std::fprintf(stderr, "    %s\n", line.c_str());
  }
  std::fflush(stderr);
}

void Process::kill_hard() {
  if (!running()) return;
  ::kill(pid_, SIGKILL);
  wait_exit(std::chrono::seconds(10));
}

std::string log_path(const std::string& name) {
  const char* dir = std::getenv("TBT_TEST_OUTPUT");
  std::filesystem::path base = dir != nullptr ? dir : std::filesystem::temp_directory_path();
  std::filesystem::create_directories(base);
  return (base / (name + ".log")).string();
}

}  // namespace tbt::testing

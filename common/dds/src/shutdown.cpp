#include "tbt/dds/shutdown.hpp"

#include <poll.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <mutex>

namespace tbt::dds {
namespace {
int g_pipe[2] = {-1, -1};
std::atomic<bool> g_requested{false};
std::once_flag g_once;

void on_signal(int) {
  g_requested.store(true);
  const char c = 1;
  // Async-signal-safe: write(2) only. A full pipe already wakes every waiter.
  [[maybe_unused]] auto n = ::write(g_pipe[1], &c, 1);
}
}  // namespace

void ShutdownSignal::install() {
  std::call_once(g_once, [] {
    if (::pipe(g_pipe) != 0) return;
    struct sigaction sa {};
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    ::sigaction(SIGINT, &sa, nullptr);
    ::sigaction(SIGTERM, &sa, nullptr);
  });
}

bool ShutdownSignal::requested() {
  return g_requested.load();
}

void ShutdownSignal::request() {
  install();
  on_signal(0);
}

bool ShutdownSignal::wait_for(std::chrono::nanoseconds timeout) {
  install();
  if (g_requested.load()) return true;
  pollfd pfd{g_pipe[0], POLLIN, 0};
  const int ms =
      static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(timeout).count());
  // The pipe is never drained, so every later wait also returns at once.
  int r = ::poll(&pfd, 1, ms < 0 ? 0 : ms);
  (void)r;
  return g_requested.load();
}

}  // namespace tbt::dds

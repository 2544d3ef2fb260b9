#pragma once
// Clean shutdown on SIGINT/SIGTERM: the handler only writes to a pipe (async-signal-safe); the
// main loop waits on it with a timeout, so it wakes at once when told to stop.
#include <chrono>

namespace tbt::dds {

class ShutdownSignal {
 public:
  // Installs the handlers (once per process; later calls are no-ops).
  static void install();
  static bool requested();
  // Sleeps up to `timeout`; returns true as soon as shutdown was requested.
  static bool wait_for(std::chrono::nanoseconds timeout);
  // Requests shutdown from inside the process (e.g. on a fatal error in a thread).
  static void request();
};

}  // namespace tbt::dds

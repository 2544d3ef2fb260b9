#pragma once
// tbt-foxglove's core: every topic of the table (and the robot's description) as Foxglove
// channels, live samples forwarded as they are on the bus (CDR bytes, encapsulation header
// first), and, only when asked for, messages from clients published on the bus once checked.
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "tbt/core/error.hpp"
#include "tbt/dds/participant.hpp"
#include "tbt/robot/description.hpp"

namespace tbt::foxglove {

struct BridgeOptions {
  std::string bind = "127.0.0.1";
  std::uint16_t port = 8765;  // 0: any free port (port() says which)
  // Host names a request may be addressed to besides 127.0.0.1, localhost, ::1 and `bind`.
  std::vector<std::string> allow_hosts;
  // Origins (as a browser sends them, e.g. https://app.foxglove.dev) whose pages may connect;
  // a client that sends no Origin (a desktop app, a script) is not a page and may.
  std::vector<std::string> allow_origins;
  // Off by default: clients may then neither advertise nor publish.
  bool allow_publish = false;
  std::size_t max_clients = 16;
  // A client whose socket has this much unsent is skipped (its messages dropped and counted)
  // until it has caught up, so one slow viewer cannot grow the server's memory.
  std::size_t max_buffered_bytes = 16 << 20;
  // The derived channels (transforms, the skin scene) at most this often.
  double derived_rate_hz = 30.0;
};

// The topics a client may publish on when publishing is on: what the editor and a person at the
// robot send (commands, the pedal, the simulator's finger and control).
const std::vector<std::string>& publishable_topics();

class Bridge {
 public:
  // Listens (a bad address or a taken port is kUnavailable), subscribes to every topic and runs
  // the server on a thread of its own until destroyed.
  static Result<std::unique_ptr<Bridge>> start(dds::Participant& participant,
                                               const robot::Description& robot,
                                               BridgeOptions options);
  ~Bridge();
  Bridge(const Bridge&) = delete;
  Bridge& operator=(const Bridge&) = delete;

  std::uint16_t port() const;

  struct Counters {
    std::uint64_t clients = 0;
    std::uint64_t forwarded = 0;  // messageData frames sent
    std::uint64_t dropped = 0;    // not sent: the client's socket was backed up
    std::uint64_t published = 0;  // client messages published on the bus
    std::uint64_t refused = 0;    // client messages refused (status sent)
  };
  Counters counters() const;

  struct Impl;

 private:
  explicit Bridge(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace tbt::foxglove

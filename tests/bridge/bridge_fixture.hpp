#pragma once
// tbt-sim as the board behind tbt-bridge, as processes; the test drives the simulator through its
// DDS control topics and sees the robot only through what the bridge publishes, exactly as every
// other process does. The link is CAN over UDP on the test's own ports, unless the environment
// names a SocketCAN bus (then both processes open the same interface, as on a real robot):
//   TBT_TEST_SOCKETCAN=vcan0     the classic bus
//   TBT_TEST_SOCKETCAN_FD=vcan1  the CAN FD bus (MTU 72), for the tests in FD mode
//   TBT_TEST_CAN_MODE=fd         every test in FD mode (1 kHz state), not only the FD ones
// (tests/vm runs these tests so, inside a VM whose kernel has SocketCAN.)
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cstdlib>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "tbt/bridge/topics.hpp"
#include "tbt/dds/time.hpp"
#include "tbt/robot/description.hpp"
#include "tbt/testing/diagnostics.hpp"
#include "tbt/testing/interpreter_helpers.hpp"
#include "tbt/testing/process.hpp"
#include "tbt/testing/sim_client.hpp"
#include "tbt/testing/topic_probe.hpp"

namespace tbt::testing::bridge {

namespace tmsg = tbt_msgs::msg::dds_;
using Diagnostics = tmsg::Diagnostics_;

inline std::optional<std::string> value(const Diagnostics& d, const std::string& key) {
  return tbt::testing::diagnostics_value(d, key);
}
inline double number(const Diagnostics& d, const std::string& key) {
  auto v = value(d, key);
  return v ? std::atof(v->c_str()) : -1.0;
}

// True when a UDP port on 127.0.0.1 can be bound now.
inline bool port_free(std::uint16_t port) {
  const int s = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(port);
  const bool ok = ::bind(s, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0;
  ::close(s);
  return ok;
}

// UDP ports of this test's own: inside the port block of its DDS domain (7400 + 250 * domain),
// above the ports Fast DDS gives its first ~95 participants, so parallel tests (each on a domain
// of its own) never collide. Skips ports someone else holds. `first` picks a later group, for a
// test that needs more than two.
inline std::pair<std::uint16_t, std::uint16_t> test_ports(int first = 0) {
  const char* env = std::getenv("TBT_DOMAIN_ID");
  const int domain = env ? std::atoi(env) : 0;
  for (int k = first; k < 20; ++k) {
    const auto base = static_cast<std::uint16_t>(7400 + 250 * domain + 200 + 2 * k);
    if (port_free(base) && port_free(base + 1)) return {base, static_cast<std::uint16_t>(base + 1)};
  }
  ADD_FAILURE() << "no free UDP port pair for domain " << domain;
  return {0, 0};
}

inline std::string udp(std::uint16_t local, std::uint16_t peer, bool fd = false) {
  return "udp://127.0.0.1:" + std::to_string(local) + "?peer=127.0.0.1:" + std::to_string(peer) +
         (fd ? "&fd=1" : "");
}

// A bound on a wait, times TBT_TEST_TIME_SCALE (default 1): tests/vm runs these tests on an
// emulated CPU some 30 times slower than this one, where the margins chosen here are too short.
inline std::chrono::milliseconds scaled(std::chrono::milliseconds bound) {
  const char* v = std::getenv("TBT_TEST_TIME_SCALE");
  const double k = v != nullptr ? std::atof(v) : 1.0;
  return k > 1.0 ? std::chrono::milliseconds(static_cast<std::int64_t>(bound.count() * k)) : bound;
}

// The SocketCAN interface the environment names for this bus mode, or "" for CAN over UDP.
inline std::string socketcan_interface(bool fd) {
  const char* v = std::getenv(fd ? "TBT_TEST_SOCKETCAN_FD" : "TBT_TEST_SOCKETCAN");
  return v != nullptr ? std::string(v) : std::string();
}
// True when the environment asks for every test in FD mode.
inline bool fd_mode_requested() {
  const char* v = std::getenv("TBT_TEST_CAN_MODE");
  return v != nullptr && std::string(v) == "fd";
}

using DiagnosticsProbe = TopicProbe<std::remove_cvref_t<decltype(topics::kDiagnostics)>>;

class SimBoardBridge : public ::testing::Test {
 protected:
  // What a test changes before SetUp runs.
  std::string robot_dir_ = TBT_DEFAULT_ROBOT;
  std::vector<std::string> bridge_args_;
  double host_timeout_ = 1.0;  // the sim-board's; generous on a loaded 2-core machine
  bool lockstep_ = true;
  bool fd_ = fd_mode_requested();  // CAN FD frames (1 kHz state by default) instead of classic

  void SetUp() override { start(); }
  void start() {
    auto d = robot::Description::load(robot_dir_);
    ASSERT_TRUE(d) << d.error().message;
    robot_ = std::make_unique<robot::Description>(std::move(*d));
    name_ = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    std::tie(bridge_port_, board_port_) = test_ports();
    ASSERT_NE(bridge_port_, 0);
    before_processes();
    if (::testing::Test::HasFatalFailure() || ::testing::Test::IsSkipped()) return;
    start_sim();
    start_bridge();
    client_ = std::make_unique<SimClient>();
    diagnostics_ = std::make_unique<DiagnosticsProbe>(client_->participant(), topics::kDiagnostics);
    diagnostics_->keep_all(true);
    auto w = client_->participant().make_writer(::tbt::bridge::kEstopTopic);
    ASSERT_TRUE(w) << w.error().message;
    estop_ = std::move(*w);
    ASSERT_TRUE(client_->wait_ready(scaled(std::chrono::seconds(30))))
        << "the simulator behind the bridge was not seen on the bus";
    ASSERT_TRUE(bridge_says("board", "connected")) << "the bridge never connected to the board";
    // Test runs in two build directories give the same tests the same DDS domain: say so plainly
    // instead of failing later on someone else's samples.
    for (const auto& d : diagnostics_->all()) {
      const bool ours =
          (d.process() == "tbt-bridge" && d.pid() == static_cast<std::uint32_t>(bridge_->pid())) ||
          (d.process() == "tbt-sim" && d.pid() == static_cast<std::uint32_t>(sim_->pid()));
      if ((d.process() == "tbt-bridge" || d.process() == "tbt-sim") && !ours) {
        FAIL() << "another " << d.process() << " (pid " << d.pid() << " on " << d.host()
               << ") is on this test's DDS domain: is another test run using it?";
      }
    }
    diagnostics_->keep_all(false);
  }
  void TearDown() override {
    estop_.reset();
    diagnostics_.reset();
    client_.reset();
    if (bridge_) {
      EXPECT_EQ(bridge_->stop(), 0) << "tbt-bridge did not stop cleanly on SIGTERM";
    }
    if (sim_) {
      EXPECT_EQ(sim_->stop(), 0) << "tbt-sim did not stop cleanly on SIGTERM";
    }
  }

  // A test that sits between the two (on the path) sets the peers here.
  virtual void before_processes() {}

  // True when the simulator and the bridge share a SocketCAN bus instead of UDP.
  bool on_socketcan() const { return !socketcan_interface(fd_).empty(); }
  // What the bridge's diagnostics call its transport on a SocketCAN bus.
  std::string socketcan_description() const {
    return "socketcan " + socketcan_interface(fd_) + (fd_ ? " (FD)" : " (classic)");
  }
  // The board's end of the link, or the bridge's.
  std::string link_uri(bool board) const {
    if (on_socketcan()) return "socketcan://" + socketcan_interface(fd_) + (fd_ ? "?fd=1" : "");
    if (board) {
      const std::uint16_t peer = board_peer_port_ != 0 ? board_peer_port_ : bridge_port_;
      return udp(board_port_, peer, fd_);
    }
    const std::uint16_t peer = bridge_peer_port_ != 0 ? bridge_peer_port_ : board_port_;
    return udp(bridge_port_, peer, fd_);
  }

  void start_sim() {
    std::vector<std::string> args{"--board", link_uri(true), "--robot", robot_dir_};
    args.insert(args.end(), {"--host-timeout", std::to_string(host_timeout_)});
    if (lockstep_) args.push_back("--lockstep");
    sim_ = std::make_unique<Process>(TBT_SIM_EXE, args, log_path("bridge_sim_" + name_));
  }
  void start_bridge() {
    std::vector<std::string> args{"--can", link_uri(false), "--robot", robot_dir_};
    bool has_board_timeout = false;
    for (const auto& a : bridge_args_) has_board_timeout |= a == "--board-timeout";
    if (!has_board_timeout) {
      args.push_back("--board-timeout");
      args.push_back(
          "1");  // tests other than the loss test must not see a scheduling hiccup as one
    }
    args.insert(args.end(), bridge_args_.begin(), bridge_args_.end());
    bridge_ = std::make_unique<Process>(TBT_BRIDGE_EXE, args, log_path("bridge_bridge_" + name_));
  }

  // Waits for diagnostics of `process` (of the current process id when `pid` > 0) satisfying
  // `pred`.
  std::optional<Diagnostics> wait_diag(
      const std::string& process, const std::function<bool(const Diagnostics&)>& pred,
      pid_t pid = 0, std::chrono::milliseconds timeout = std::chrono::seconds(15)) {
    timeout = scaled(timeout);
    return diagnostics_->wait(
        [&](const Diagnostics& d) {
          return d.process() == process &&
                 (pid <= 0 || d.pid() == static_cast<std::uint32_t>(pid)) && pred(d);
        },
        timeout);
  }
  bool bridge_says(const std::string& key, const std::string& v) {
    return wait_diag(
               "tbt-bridge", [&](const Diagnostics& d) { return value(d, key) == v; },
               bridge_ ? bridge_->pid() : 0)
        .has_value();
  }
  bool sim_says(const std::string& key, const std::string& v) {
    return wait_diag(
               "tbt-sim", [&](const Diagnostics& d) { return value(d, key) == v; },
               sim_ ? sim_->pid() : 0)
        .has_value();
  }
  std::optional<Diagnostics> bridge_counter_at_least(const std::string& key, double n) {
    return wait_diag(
        "tbt-bridge", [&](const Diagnostics& d) { return number(d, key) >= n; },
        bridge_ ? bridge_->pid() : 0);
  }

  // `steps` lock-step physics steps, until every sensor topic reports their end.
  bool step(std::uint32_t steps) { return client_->step(steps, scaled(std::chrono::seconds(30))); }

  int motor(const std::string& joint) const {
    auto m = robot_->motor_index(joint);
    EXPECT_TRUE(m) << joint;
    return m.value_or(0);
  }
  double position(const std::string& joint) {
    return client_->joints().position()[static_cast<std::size_t>(motor(joint))];
  }

  // Runs `tool` (tbt-bridge --estop / --reenable) and returns its exit status.
  int run_bridge_tool(const std::string& flag, std::vector<std::string> more = {}) {
    more.insert(more.begin(), flag);
    Process p(TBT_BRIDGE_EXE, more, log_path("bridge_tool_" + name_));
    int status = -1;
    if (!p.wait_exit(scaled(std::chrono::seconds(20)), &status)) return -1;
    return status;
  }

  std::unique_ptr<robot::Description> robot_;
  std::string name_;
  std::uint16_t bridge_port_ = 0, board_port_ = 0;
  // Where the board (the simulator) and the bridge send; 0: to each other.
  std::uint16_t board_peer_port_ = 0, bridge_peer_port_ = 0;
  std::unique_ptr<Process> sim_, bridge_;
  std::unique_ptr<SimClient> client_;
  std::unique_ptr<DiagnosticsProbe> diagnostics_;
  std::unique_ptr<dds::Writer<std::remove_cvref_t<decltype(::tbt::bridge::kEstopTopic)>>> estop_;
};

}  // namespace tbt::testing::bridge

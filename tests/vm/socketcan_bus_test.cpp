// The board protocol on a kernel's CAN bus (SocketCAN), with third-party tools on the same bus:
// - candump records the traffic of tbt-sim (the board) and tbt-bridge, and a checker written
//   from hw/PROTOCOL.md alone (check_wire_format.py) decodes it: the wire format is the
//   document's, and the values on the wire are the values the bridge published;
// - cansend and cangen put bad traffic on the bus (unknown ids, wrong lengths, a flood as fast as
//   the kernel takes it): the bridge lives, counts every frame it read, and the robot stays put;
// - the bus load, measured on the kernel's own counters (`ip -s link`) with a board played at the
//   documented rates in real time, against PROTOCOL.md's computed table.
// Needs a SocketCAN bus (TBT_TEST_SOCKETCAN, TBT_TEST_SOCKETCAN_FD: tests/vm runs it inside a VM);
// skipped elsewhere, saying why.
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "bridge_fixture.hpp"
#include "tbt/can/bus_load.hpp"
#include "tbt/can/codec.hpp"
#include "tbt/can/decoder.hpp"
#include "tbt/can/transport.hpp"

namespace {

// Frames this kernel dropped before any socket saw them (its receive backlog was full), summed
// over the CPUs: /proc/net/softnet_stat's second column.
double backlog_drops() {
  std::ifstream in("/proc/net/softnet_stat");
  double sum = 0.0;
  for (std::string line; std::getline(in, line);) {
    std::istringstream fields(line);
    unsigned long processed = 0, dropped = 0;
    if (fields >> std::hex >> processed >> dropped) sum += static_cast<double>(dropped);
  }
  return sum;
}

using namespace tbt::testing::bridge;
using tbt::testing::log_path;
using tbt::testing::Process;
using Clock = std::chrono::steady_clock;
using nlohmann::json;
using std::chrono::milliseconds;
using std::chrono::seconds;

// The executable `name` on PATH, or "".
std::string find_tool(const std::string& name) {
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path != nullptr ? path : "/usr/bin:/bin");
  for (std::string d; std::getline(dirs, d, ':');) {
    const std::string p = d + "/" + name;
    if (::access(p.c_str(), X_OK) == 0) return p;
  }
  return {};
}

std::string read_file(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// Runs a tool to its end (at most `bound`) with its output in `log`; returns its exit status.
int run_tool(const std::string& tool, const std::vector<std::string>& args, const std::string& log,
             std::chrono::milliseconds bound = seconds(60)) {
  Process p(tool, args, log);
  int status = -1;
  bound = scaled(bound);
  if (!p.wait_exit(bound, &status)) {
    p.kill_hard();
    ADD_FAILURE() << tool << " did not finish within " << bound.count() << " ms";
    return -1;
  }
  return status;
}

// The kernel's transmit counters of a CAN interface, read with `ip -s -j link show`.
struct LinkCounters {
  std::uint64_t packets = 0;
  std::uint64_t bytes = 0;
};
std::optional<LinkCounters> link_counters(const std::string& interface, const std::string& tag) {
  const std::string out = log_path("socketcan_ip_" + tag);
  std::filesystem::remove(out);
  if (run_tool(find_tool("ip"), {"-s", "-j", "link", "show", "dev", interface}, out) != 0)
    return std::nullopt;
  try {
    const json j = json::parse(read_file(out));
    const auto& tx = j.at(0).at("stats64").at("tx");
    return LinkCounters{tx.at("packets").get<std::uint64_t>(), tx.at("bytes").get<std::uint64_t>()};
  } catch (const std::exception& e) {
    ADD_FAILURE() << "ip -s -j link: " << e.what() << ": " << read_file(out);
    return std::nullopt;
  }
}

// Frames that are no part of the protocol, sent by the test to mark the start and the end of what
// it checks in the candump log (sent while no process of the protocol is reading the bus).
constexpr const char* kStartMarker = "7FF#7E5701";
constexpr const char* kEndMarker = "7FF#7E5702";

// candump on `interface`, line-buffered into a file.
class Candump {
 public:
  // The log is written to the temporary directory (a tmpfs in the VM: a line a frame into the
  // shared directory would cost more than the traffic it records) and kept in the test output
  // when candump stops.
  Candump(const std::string& interface, const std::string& name)
      : interface_(interface),
        log_((std::filesystem::temp_directory_path() / (name + ".candump")).string()),
        kept_(log_path(name)) {
    std::filesystem::remove(log_);
    // -L: the log format, -d: report frames the socket dropped, -r: a receive buffer of 16 MiB.
    process_ =
        std::make_unique<Process>(find_tool("stdbuf"),
                                  std::vector<std::string>{"-oL", find_tool("candump"), "-L", "-d",
                                                           "-r", "16777216", interface},
                                  log_);
  }
  // Sends the start marker until candump logs it (it may not be listening yet): from then on
  // candump sees every frame. Returns false after 20 s.
  bool start() {
    const auto deadline = Clock::now() + scaled(seconds(20));
    while (Clock::now() < deadline) {
      if (!send(kStartMarker)) return false;
      if (wait_for(kStartMarker, milliseconds(500))) return true;
    }
    return false;
  }
  // Sends the end marker and waits until candump logged it: everything the bus carried before it
  // is in the log then (candump logs in the bus's order).
  bool end() { return send(kEndMarker) && wait_for(kEndMarker, scaled(seconds(20))); }
  void stop() {
    process_->stop();
    std::error_code ignored;
    std::filesystem::copy_file(log_, kept_, std::filesystem::copy_options::overwrite_existing,
                               ignored);
  }
  // The log between the last start marker and the end marker; returns how many frames.
  std::size_t write_between_markers(const std::string& out) const {
    std::vector<std::string> lines;
    std::ifstream in(log_);
    for (std::string line; std::getline(in, line);) {
      if (line.find(kStartMarker) != std::string::npos) {
        lines.clear();
      } else if (line.find(kEndMarker) != std::string::npos) {
        break;
      } else {
        lines.push_back(line);
      }
    }
    std::ofstream o(out);
    for (const auto& l : lines) o << l << "\n";
    return lines.size();
  }
  const std::string& log() const { return log_; }

 private:
  bool send(const char* frame) {
    return run_tool(find_tool("cansend"), {interface_, frame}, log_path("socketcan_cansend")) == 0;
  }
  bool wait_for(const char* frame, std::chrono::milliseconds timeout) const {
    const std::string needle = std::string(" ") + interface_ + " " + frame;
    const auto deadline = Clock::now() + timeout;
    while (Clock::now() < deadline) {
      std::ifstream in(log_);
      for (std::string line; std::getline(in, line);)
        if (line.find(needle) != std::string::npos) return true;
      std::this_thread::sleep_for(milliseconds(20));  // polling a file, bounded by the deadline
    }
    return false;
  }
  std::string interface_, log_, kept_;
  std::unique_ptr<Process> process_;
};

// Runs check_wire_format.py on a candump log; returns its exit status, the summary in `summary`.
int check_wire_format(const std::string& log, bool fd, std::size_t servos, std::size_t sensors,
                      json& summary, const std::string& window = {}) {
  const std::string out = log + ".summary.json";
  std::vector<std::string> args{TBT_CHECK_WIRE_FORMAT,
                                log,
                                "--servos",
                                std::to_string(servos),
                                "--sensors",
                                std::to_string(sensors),
                                "--mode",
                                fd ? "fd" : "classic",
                                "--summary",
                                out};
  if (!window.empty()) args.insert(args.end(), {"--window", window});
  const int status = run_tool(find_tool("python3"), args, log + ".check.log", seconds(120));
  std::printf("%s", read_file(log + ".check.log").c_str());
  try {
    summary = json::parse(read_file(out));
  } catch (const std::exception& e) {
    ADD_FAILURE() << "no summary from the checker: " << e.what();
  }
  return status;
}

// The same value, read by the document (in double) and by the codec (in float): 1e-6 relative.
::testing::AssertionResult same_value(double wire, double published) {
  if (std::abs(wire - published) <= 1e-6 * (1.0 + std::abs(published)))
    return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "on the wire " << wire << ", published " << published;
}

bool have_can_utils(std::string& missing) {
  for (const char* t : {"candump", "cansend", "cangen", "ip", "stdbuf", "python3"}) {
    if (find_tool(t).empty()) missing += std::string(missing.empty() ? "" : ", ") + t;
  }
  return missing.empty();
}

// ---- candump and the document's checker ----------------------------------------------------

class SocketCanWire : public SimBoardBridge {
 protected:
  void before_processes() override {
    if (!on_socketcan())
      GTEST_SKIP() << "SKIPPED: needs a SocketCAN bus (TBT_TEST_SOCKETCAN, TBT_TEST_SOCKETCAN_FD; "
                      "tests/vm runs this inside a VM)";
    std::string missing;
    if (!have_can_utils(missing)) GTEST_SKIP() << "SKIPPED: no " << missing << " (can-utils)";
    candump_ = std::make_unique<Candump>(socketcan_interface(fd_), "socketcan_wire_" + name_);
    ASSERT_TRUE(candump_->start()) << "candump never logged the start marker";
    auto c = link_counters(socketcan_interface(fd_), name_ + "_start");
    ASSERT_TRUE(c);
    start_ = *c;
  }
  void TearDown() override {
    SimBoardBridge::TearDown();
    if (candump_) candump_->stop();
  }

  // The scenario: connect, a command, a press, an emergency stop and its release, a last step.
  // Then both processes stop, and the log is checked and compared with what the bridge published.
  void run() {
    ASSERT_TRUE(step(300));
    ASSERT_TRUE(client_->command({"m00.neckY", "m21.rElbow"}, {0.5, 0.4}, {}, {1.0, 0.0}));
    ASSERT_TRUE(step(600));
    const int sensor = tbt::testing::head_top_sensor(*robot_);
    ASSERT_GE(sensor, 0);
    ASSERT_TRUE(client_->touch_sensor(sensor, 0.4 * robot_->sensors()[sensor].full_scale, 1.0));
    ASSERT_TRUE(step(200));
    ASSERT_EQ(run_bridge_tool("--estop"), 0);
    ASSERT_TRUE(sim_says("board_mode", "estop"));
    ASSERT_EQ(run_bridge_tool("--reenable"), 0);
    ASSERT_TRUE(bridge_says("estop", "off"));
    ASSERT_TRUE(step(100));
    const auto joints = client_->joints();
    const auto tactile = client_->tactile();
    const auto imu = client_->imu();
    auto diag = wait_diag("tbt-bridge", [](const Diagnostics& d) {
      return number(d, "decoder.states") > 0 && value(d, "estop") == "off";
    });
    ASSERT_TRUE(diag);
    EXPECT_EQ(bridge_->stop(), 0);
    EXPECT_EQ(sim_->stop(), 0);
    ASSERT_TRUE(candump_->end()) << "candump never logged the end marker";
    auto end = link_counters(socketcan_interface(fd_), name_ + "_end");
    ASSERT_TRUE(end);

    const std::string log = candump_->log() + ".between";
    const std::size_t frames = candump_->write_between_markers(log);
    // Every frame the kernel carried is in the log (the end marker is the rest).
    EXPECT_EQ(frames + 1, end->packets - start_.packets)
        << "candump's log and the kernel's counters disagree";

    json s;
    ASSERT_EQ(check_wire_format(log, fd_, robot_->motor_count(), robot_->sensor_count(), s), 0)
        << "the wire format is not what hw/PROTOCOL.md says (" << log << ")";
    EXPECT_EQ(s["frames"], frames);
    // HELLOs of both sides, with this layout; the board's rate is the documented one.
    ASSERT_FALSE(s["hello_host"].empty());
    ASSERT_FALSE(s["hello_board"].empty());
    EXPECT_EQ(s["hello_board"][0]["rate_hz"], fd_ ? 1000 : 200);
    EXPECT_GT(s["heartbeats_host"], 0);
    EXPECT_GT(s["heartbeats_board"], 0);
    EXPECT_GT(s["states"], 0);
    // State cycles are sampled at the board's rate: board time advances by its period (or not at
    // all: the same sample sent again at the end of a lock-step batch).
    for (const auto& step : s["board_time_steps_us"]) {
      EXPECT_TRUE(step == 0 || step == (fd_ ? 1000 : 5000)) << "board time stepped by " << step;
    }
    // The command as sent on DDS: 0.5 and 0.4 rad at 1 rad/s and "the servo's own" (clamped by
    // the bridge to the URDF's velocity), every other joint the hold of its measured posture.
    const int neck = motor("m00.neckY"), elbow = motor("m21.rElbow");
    // (The first command with these targets: the holds that follow it target the measured
    // posture at the servos' own speed.)
    bool commanded = false;
    for (const auto& c : s["distinct_commands"]) {
      if (std::abs(c["target"][neck].get<double>() - 0.5) < 2e-4 &&
          std::abs(c["target"][elbow].get<double>() - 0.4) < 2e-4) {
        commanded = true;
        EXPECT_NEAR(c["max_speed"][neck].get<double>(), 1.0, 1e-9);
        EXPECT_GT(c["max_speed"][elbow].get<double>(), 0.0) << "0 would mean no limit";
        break;
      }
    }
    EXPECT_TRUE(commanded) << "the DDS command (0.5, 0.4 rad) is not on the wire as documented";
    EXPECT_FALSE(s["compliance"].empty());
    EXPECT_EQ(s["compliance"][0]["modes"], std::string(robot_->motor_count(), 'P'));
    // The stop, and the release with its key.
    bool stop = false, release = false;
    for (const auto& e : s["emergency_stop"]) {
      stop |= e["action"] == "stop";
      release |= e["action"] == "release" && e["key"] == 0x5AA5;
    }
    EXPECT_TRUE(stop);
    EXPECT_TRUE(release);
    bool estop_status = false, estop_fault = false;
    for (const auto& b : s["board_status"]) estop_status |= b["mode"] == "estop";
    for (const auto& f : s["faults"]) estop_fault |= f["code"] == 1 && f["active"] == true;
    EXPECT_TRUE(estop_status) << "BOARD_STATUS never said estop";
    EXPECT_TRUE(estop_fault) << "no FAULT 'emergency stop' raised";

    // The last state on the wire, read by the document, is what the bridge published last.
    const auto& last = s["last_state"];
    ASSERT_EQ(last["position"].size(), joints.position().size());
    for (std::size_t m = 0; m < joints.position().size(); ++m) {
      EXPECT_TRUE(same_value(last["position"][m], joints.position()[m])) << "position " << m;
      EXPECT_TRUE(same_value(last["velocity"][m], joints.velocity()[m])) << "velocity " << m;
      EXPECT_TRUE(same_value(last["load"][m], joints.effort()[m])) << "load " << m;
    }
    EXPECT_NEAR(last["position"][neck].get<double>(), 0.5, 0.03);
    ASSERT_EQ(last["pressure"].size(), tactile.pressure().size());
    for (std::size_t j = 0; j < tactile.pressure().size(); ++j)
      EXPECT_TRUE(same_value(last["pressure"][j], tactile.pressure()[j])) << "pressure " << j;
    const auto& q = last["orientation"];
    EXPECT_TRUE(same_value(q[0], imu.orientation().x()));
    EXPECT_TRUE(same_value(q[1], imu.orientation().y()));
    EXPECT_TRUE(same_value(q[2], imu.orientation().z()));
    EXPECT_TRUE(same_value(q[3], imu.orientation().w()));
    const auto& w = imu.angular_velocity();
    const auto& a = imu.linear_acceleration();
    EXPECT_TRUE(same_value(last["angular_velocity"][2], w.z()));
    EXPECT_TRUE(same_value(last["linear_acceleration"][0], a.x()));
    EXPECT_TRUE(same_value(last["linear_acceleration"][2], a.z()));
    // The bridge decoded the same stream without a rejection.
    EXPECT_EQ(number(*diag, "decoder.rejected"), 0);
  }

  std::unique_ptr<Candump> candump_;
  LinkCounters start_;
};

TEST_F(SocketCanWire, CandumpSeesTheDocumentedProtocolOnAClassicBus) {
  ASSERT_FALSE(fd_);
  run();
}

class SocketCanWireFd : public SocketCanWire {
 protected:
  SocketCanWireFd() { fd_ = true; }
};

TEST_F(SocketCanWireFd, CandumpSeesTheDocumentedProtocolOnAnFdBus) {
  run();
}

// ---- bad traffic -------------------------------------------------------------------------------

class SocketCanBadTraffic : public SimBoardBridge {
 protected:
  void before_processes() override {
    if (!on_socketcan())
      GTEST_SKIP() << "SKIPPED: needs a SocketCAN bus (TBT_TEST_SOCKETCAN; tests/vm runs this "
                      "inside a VM)";
    std::string missing;
    if (!have_can_utils(missing)) GTEST_SKIP() << "SKIPPED: no " << missing << " (can-utils)";
  }
  int cansend(const std::string& frame) {
    return run_tool(find_tool("cansend"), {socketcan_interface(fd_), frame},
                    log_path("socketcan_bad_" + name_));
  }
  int cangen(std::vector<std::string> args) {
    args.insert(args.begin(), socketcan_interface(fd_));
    return run_tool(find_tool("cangen"), args, log_path("socketcan_bad_" + name_), seconds(120));
  }
  // The bridge's latest diagnostics once it has read at least these counts.
  std::optional<Diagnostics> counted(double unknown, double wrong_length, double wrong_format) {
    return wait_diag(
        "tbt-bridge",
        [&](const Diagnostics& d) {
          return number(d, "decoder.rejected.unknown_id") >= unknown &&
                 number(d, "decoder.rejected.wrong_length") >= wrong_length &&
                 number(d, "decoder.rejected.wrong_format") >= wrong_format;
        },
        bridge_->pid(), seconds(30));  // (wait_diag scales it)
  }
  double max_motion(const std::vector<double>& a, const std::vector<double>& b) {
    double worst = 0.0;
    for (std::size_t i = 0; i < a.size() && i < b.size(); ++i)
      worst = std::max(worst, std::abs(a[i] - b[i]));
    return worst;
  }
};

TEST_F(SocketCanBadTraffic, UnknownIdsWrongLengthsAndAFloodAreCountedAndMoveNothing) {
  ASSERT_TRUE(step(200));
  const auto before = client_->joints().position();
  auto d0 = wait_diag("tbt-bridge",
                      [](const Diagnostics& d) { return value(d, "safety") == "disarmed"; });
  ASSERT_TRUE(d0);
  ASSERT_EQ(number(*d0, "decoder.rejected"), 0);

  // One by one: ids the protocol does not have (the 27 classic state segments end at 0x21A), a
  // 29-bit id, and known ids with the wrong length (the board's heartbeat and status are 8 bytes,
  // every state segment of this layout 8).
  const std::vector<std::string> unknown{
      "555#1122334455667788", "7FE#",  "400#00", "21B#0000000000000000",
      "301#0000000000000000", "002#00"};
  const std::vector<std::string> wrong_length{"011#0102", "300#00", "205#00112233", "21A#00"};
  for (const auto& f : unknown) ASSERT_EQ(cansend(f), 0) << f;
  for (const auto& f : wrong_length) ASSERT_EQ(cansend(f), 0) << f;
  ASSERT_EQ(cansend("12345678#0011"), 0);
  // Then in bulk, paced at one frame a millisecond: every frame is read, so every one is counted.
  ASSERT_EQ(cangen({"-I", "555", "-L", "8", "-D", "r", "-g", "1", "-n", "500"}), 0);
  ASSERT_EQ(cangen({"-I", "011", "-L", "3", "-D", "r", "-g", "1", "-n", "300"}), 0);
  const double n_unknown = static_cast<double>(unknown.size()) + 500;
  const double n_length = static_cast<double>(wrong_length.size()) + 300;
  auto d1 = counted(n_unknown, n_length, 1);
  ASSERT_TRUE(d1) << "the bad frames were not all counted";
  EXPECT_EQ(number(*d1, "decoder.rejected.unknown_id"), n_unknown);
  EXPECT_EQ(number(*d1, "decoder.rejected.wrong_length"), n_length);
  EXPECT_EQ(number(*d1, "decoder.rejected.wrong_format"), 1);
  EXPECT_EQ(number(*d1, "decoder.rejected"), n_unknown + n_length + 1)
      << "something else was rejected too";
  EXPECT_EQ(value(*d1, "board"), "connected");
  EXPECT_EQ(number(*d1, "board_lost_count"), 0);

  // A flood of an unknown id, as fast as the kernel takes it (a real bus carries at most
  // 7 407-9 009 eight-byte frames a second at 1 Mbit/s).
  constexpr int kFlood = 20000;
  const double backlog_before = backlog_drops();
  const auto t0 = Clock::now();
  ASSERT_EQ(cangen({"-I", "555", "-L", "8", "-D", "r", "-g", "0", "-n", std::to_string(kFlood)}),
            0);
  const double flood_s = std::chrono::duration<double>(Clock::now() - t0).count();
  // The bridge lives and is (again) connected to the board; what it read of the flood is counted.
  ASSERT_TRUE(bridge_->running()) << "the flood ended tbt-bridge";
  // Read to its end: two diagnostics in a row (one a second) with the same count.
  double previous = -1.0, previous_stamp = -1.0;
  auto d2 = wait_diag(
      "tbt-bridge",
      [&](const Diagnostics& d) {
        const double stamp = tbt::dds::to_seconds(d.header().stamp());
        if (stamp == previous_stamp) return false;  // the same sample, seen again
        const double n = number(d, "decoder.rejected.unknown_id");
        const bool settled = n == previous && n > n_unknown;
        previous = n;
        previous_stamp = stamp;
        return settled && value(d, "board") == "connected";
      },
      bridge_->pid(), seconds(30));  // (wait_diag scales it)
  ASSERT_TRUE(d2) << "the bridge did not count the flood, or lost the board for good";
  const double read = number(*d2, "decoder.rejected.unknown_id") - n_unknown;
  EXPECT_LE(read, kFlood);
  EXPECT_EQ(number(*d2, "decoder.rejected.wrong_length"), n_length);
  // None lost unseen: what the bridge did not read the kernel dropped, at the bridge's full socket
  // (its frames_dropped, which counts the board's frames lost meanwhile too) or before any socket.
  const double dropped = number(*d2, "frames_dropped");
  const double backlog = backlog_drops() - backlog_before;
  EXPECT_GE(read + dropped + backlog, kFlood)
      << "frames lost and counted nowhere: read " << read << ", dropped at the socket " << dropped
      << ", in the backlog " << backlog;
  std::printf(
      "flood: %d frames in %.2f s (%.0f frames/s, %.1f x the line rate of 8-byte frames "
      "with no stuffing); the bridge read %.0f of them, the kernel dropped %.0f at its socket "
      "and %.0f before, board lost %g times\n",
      kFlood, flood_s, kFlood / flood_s, kFlood / flood_s / 9009.0, read, dropped, backlog,
      number(*d2, "board_lost_count"));

  // Nothing moved, and nothing was commanded: the robot holds its posture.
  ASSERT_TRUE(step(300));
  EXPECT_LT(max_motion(before, client_->joints().position()), 0.01)
      << "bad traffic on the bus moved the robot";
  auto d3 = wait_diag(
      "tbt-bridge", [](const Diagnostics& d) { return value(d, "board") == "connected"; },
      bridge_->pid());
  ASSERT_TRUE(d3);
  EXPECT_EQ(number(*d3, "commands_accepted"), 0);
  EXPECT_EQ(value(*d3, "safety"), "disarmed");
  EXPECT_NE(value(*d3, "board_mode"), "estop");
  // And the bus still works: a fresh command moves the neck.
  ASSERT_TRUE(client_->command({"m00.neckY"}, {0.3}));
  ASSERT_TRUE(step(400));
  EXPECT_NEAR(position("m00.neckY"), 0.3, 0.03);
}

// ---- bus load ----------------------------------------------------------------------------------

// The board at the documented rates in real time (the simulator in this VM runs far slower than
// real time): state cycles at `state_hz`, heartbeat and status at 10 Hz, answering the host's
// HELLO; on a grid of its own period, never faster (a late cycle is skipped, not sent twice).
class BoardPlayer {
 public:
  BoardPlayer(std::unique_ptr<tbt::can::Transport> transport, tbt::can::Layout layout,
              double state_hz)
      : transport_(std::move(transport)),
        layout_(layout),
        state_hz_(state_hz),
        decoder_(tbt::can::Role::kBoard, layout) {
    thread_ = std::thread([this] { loop(); });
  }
  ~BoardPlayer() {
    stop_ = true;
    thread_.join();
  }
  std::uint64_t states() const { return states_; }
  std::uint64_t skipped() const { return skipped_; }

 private:
  void send(const tbt::can::Frame& f) { transport_->send(f); }
  void loop() {
    using namespace tbt::can;
    const auto t0 = Clock::now();
    const auto period =
        std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / state_hz_));
    const auto slow = std::chrono::duration_cast<Clock::duration>(milliseconds(100));
    auto next_state = t0, next_slow = t0;
    std::uint8_t cycle = 0;
    std::uint16_t hb_seq = 0;
    FullState s;
    s.imu.linear_acceleration = {0.0f, 0.0f, 9.81f};
    Frame hello;
    make_hello({Role::kBoard, kProtocolVersion, layout_, static_cast<std::uint16_t>(state_hz_)},
               hello);
    send(hello);
    while (!stop_) {
      const auto now = Clock::now();
      const auto wake = std::min(next_state, next_slow);
      Frame f;
      if (now < wake && transport_->receive(
                            f, std::chrono::duration_cast<std::chrono::microseconds>(wake - now)) ==
                            IoStatus::kOk) {
        const Event e = decoder_.feed(f);
        if (e.status == Status::kOk && e.ready == Message::kHello) send(hello);
        continue;
      }
      if (Clock::now() >= next_state) {
        if (decoder_.connected()) {
          s.board_time_us = static_cast<std::uint32_t>(
              std::chrono::duration_cast<std::chrono::microseconds>(next_state - t0).count());
          FrameBatch batch;
          if (encode_state(layout_, s, cycle++, batch) == Status::kOk) {
            transport_->send(std::span<const Frame>(batch.frames.data(), batch.size));
            ++states_;
          }
        }
        next_state += period;
        while (next_state <= Clock::now()) {
          next_state += period;
          ++skipped_;
        }
      }
      if (Clock::now() >= next_slow) {
        if (decoder_.connected()) {
          const auto up = std::chrono::duration_cast<milliseconds>(next_slow - t0).count();
          make_heartbeat(
              {Role::kBoard, hb_seq++, decoder_.heartbeat().seq, static_cast<std::uint32_t>(up)},
              f);
          send(f);
          BoardStatus st;
          st.mode = BoardMode::kRunning;
          st.supply_decivolts = 120;
          st.temperature_c = 30;
          make_board_status(st, f);
          send(f);
        }
        next_slow += slow;
        while (next_slow <= Clock::now()) next_slow += slow;
      }
    }
  }

  std::unique_ptr<tbt::can::Transport> transport_;
  tbt::can::Layout layout_;
  double state_hz_;
  tbt::can::Decoder decoder_;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> states_{0}, skipped_{0};
  std::thread thread_;
};

class SocketCanBusLoad : public ::testing::Test {
 protected:
  void measure(bool fd) {
    const std::string interface = socketcan_interface(fd);
    if (interface.empty())
      GTEST_SKIP() << "SKIPPED: needs a SocketCAN bus (TBT_TEST_SOCKETCAN, TBT_TEST_SOCKETCAN_FD; "
                      "tests/vm runs this inside a VM)";
    std::string missing;
    if (!have_can_utils(missing)) GTEST_SKIP() << "SKIPPED: no " << missing << " (can-utils)";
    const auto layout =
        tbt::can::m3neony_layout(fd ? tbt::can::BusMode::kFd : tbt::can::BusMode::kClassic);
    const double state_hz = fd ? 1000 : 200, command_hz = fd ? 200 : 50;
    const auto table = tbt::can::bus_load(layout, state_hz, command_hz);
    const std::string uri = "socketcan://" + interface + (fd ? "?fd=1" : "");
    const std::string name = fd ? "fd" : "classic";

    Candump candump(interface, "socketcan_load_" + name);
    ASSERT_TRUE(candump.start());
    auto t = tbt::can::open_transport(uri);
    ASSERT_TRUE(t) << t.error().message;
    BoardPlayer board(std::move(*t), layout, state_hz);
    // The real bridge, at its default command rate for this bus.
    Process bridge(TBT_BRIDGE_EXE, {"--can", uri, "--board-timeout", "1"},
                   log_path("socketcan_load_bridge_" + name));
    // No subscriber of the sensor topics: at 1 kHz their delivery would take the VM's time.
    auto participant = tbt::dds::Participant::create({});
    ASSERT_TRUE(participant) << participant.error().message;
    DiagnosticsProbe diagnostics(**participant, tbt::topics::kDiagnostics);
    auto w = (*participant)->make_writer(tbt::topics::kJointCommand);
    ASSERT_TRUE(w) << w.error().message;
    auto commands = std::move(*w);
    ASSERT_TRUE(commands->wait_for_matched(1, scaled(seconds(30))))
        << "tbt-bridge was not discovered";
    ASSERT_TRUE(diagnostics.wait(
        [&](const Diagnostics& d) {
          return d.pid() == static_cast<std::uint32_t>(bridge.pid()) &&
                 value(d, "board") == "connected" && value(d, "safety") == "disarmed";
        },
        scaled(seconds(30))))
        << "the bridge did not connect to the played board";

    // Commands at twice the bridge's rate (it sends the latest at its own): the editor's stream.
    std::atomic<bool> stop{false};
    std::thread writer([&] {
      tbt_msgs::msg::dds_::JointCommand_ c;
      c.name({"m00.neckY"});
      const auto period = std::chrono::duration<double>(0.5 / command_hz);
      auto next = Clock::now();
      for (int i = 0; !stop; ++i) {
        c.header().stamp(tbt::dds::stamp_now());
        c.position({i % 2 == 0 ? 0.1 : 0.2});
        commands->write(c);
        next += std::chrono::duration_cast<Clock::duration>(period);
        std::this_thread::sleep_until(next);
      }
    });
    // The commands reach the bus before the window opens.
    ASSERT_TRUE(diagnostics.wait(
        [&](const Diagnostics& d) {
          return d.pid() == static_cast<std::uint32_t>(bridge.pid()) &&
                 number(d, "commands_sent") > 10;
        },
        scaled(seconds(30))));

    // The window: the kernel's counters (`ip -s link`) at both ends, 5 s of the wall clock apart.
    auto k0 = link_counters(interface, "load_" + name + "_0");
    const auto w0 = std::chrono::system_clock::now();
    const auto s0 = board.states(), skipped0 = board.skipped();
    std::this_thread::sleep_for(seconds(5));  // the measurement's window, not a wait for an event
    auto k1 = link_counters(interface, "load_" + name + "_1");
    const auto w1 = std::chrono::system_clock::now();
    const auto s1 = board.states(), skipped1 = board.skipped();
    stop = true;
    writer.join();
    ASSERT_TRUE(k0 && k1);
    EXPECT_EQ(bridge.stop(), 0);
    ASSERT_TRUE(candump.end());
    candump.stop();

    const double window = std::chrono::duration<double>(w1 - w0).count();
    const double kernel_fps = static_cast<double>(k1->packets - k0->packets) / window;
    const double kernel_bytes = static_cast<double>(k1->bytes - k0->bytes) / window;
    auto epoch = [](std::chrono::system_clock::time_point p) {
      return std::chrono::duration<double>(p.time_since_epoch()).count();
    };
    const std::string log = candump.log() + ".between";
    candump.write_between_markers(log);
    json s;
    char span[64];
    std::snprintf(span, sizeof(span), "%.6f:%.6f", epoch(w0), epoch(w1));
    ASSERT_EQ(check_wire_format(log, fd, layout.servo_count, layout.sensor_count, s, span), 0)
        << "the traffic at the documented rates is not what hw/PROTOCOL.md says";

    // Per stream in the window (candump), against the table's line.
    struct Row {
      const char* table_line;
      const char* stream;
    };
    const Row rows[] = {{"state", "state"},
                        {"joint command", "joint_command"},
                        {"compliance", "compliance"},
                        {"heartbeat host->board", "heartbeat_host"},
                        {"heartbeat board->host", "heartbeat_board"},
                        {"board status", "board_status"}};
    const auto& ws = s["window_streams"];
    std::ostringstream md;
    char buf[256];
    std::snprintf(
        buf, sizeof(buf),
        "| %s | computed frames/s | measured frames/s | measured / computed |\n"
        "|---|---:|---:|---:|\n",
        fd ? "CAN FD, state 1 kHz, commands 200 Hz" : "classic, state 200 Hz, commands 50 Hz");
    md << buf;
    double busy_us = 0.0;
    for (std::size_t i = 0; i < table.line_count; ++i) {
      const auto& line = table.lines[i];
      const Row* row = nullptr;
      for (const auto& r : rows)
        if (std::string(line.what).rfind(r.table_line, 0) == 0) row = &r;
      ASSERT_NE(row, nullptr) << line.what;
      const double frames =
          ws.contains(row->stream) ? ws[row->stream]["frames"].get<double>() : 0.0;
      const double fps = frames / window;
      // Busy time of what was measured: whole messages at the table's worst-case time each.
      busy_us += frames / static_cast<double>(line.frames_per_message) * line.message_time_us;
      std::snprintf(buf, sizeof(buf), "| %s | %.0f | %.0f | %.2f |\n", line.what,
                    line.frames_per_s(), fps, fps / line.frames_per_s());
      md << buf;
      // Never more than the table budgets (a message at each end of the window at most).
      EXPECT_LE(frames, line.frames_per_s() * window + 2.0 * line.frames_per_message)
          << line.what << ": more traffic than PROTOCOL.md's table";
      EXPECT_GT(frames, 0) << line.what << ": none in the window";
    }
    const double load = busy_us / (window * 1e6);
    std::snprintf(
        buf, sizeof(buf),
        "| **total** (kernel: `ip -s link` tx %.0f frames/s, %.0f payload B/s) | %.0f | "
        "%.0f | %.2f |\n",
        kernel_fps, kernel_bytes, table.total_frames_per_s,
        [&] {
          double f = 0;
          for (const auto& r : rows)
            if (ws.contains(r.stream)) f += ws[r.stream]["frames"].get<double>();
          return f / window;
        }(),
        kernel_fps / table.total_frames_per_s);
    md << buf;
    std::snprintf(buf, sizeof(buf),
                  "\nWindow %.2f s; load of the measured traffic (worst-case stuffing) %.2f %% "
                  "against the table's %.2f %%; board player %llu states, %llu periods late and "
                  "skipped.\n",
                  window, 100 * load, 100 * table.load, static_cast<unsigned long long>(s1 - s0),
                  static_cast<unsigned long long>(skipped1 - skipped0));
    md << buf;
    std::printf("%s", md.str().c_str());
    std::ofstream(log_path("socketcan_bus_load_" + name) + ".md") << md.str();
    EXPECT_LE(load, table.load * 1.01) << "the measured traffic exceeds the computed load";
  }
};

TEST_F(SocketCanBusLoad, ClassicAt200HzStaysWithinTheComputedTable) {
  measure(false);
}

TEST_F(SocketCanBusLoad, FdAt1kHzStaysWithinTheComputedTable) {
  measure(true);
}

}  // namespace

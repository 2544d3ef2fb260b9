// tbt-sim acting as the board, behind tbt-bridge over CAN-over-UDP: the bus sees the same topics
// as with the simulator on it, and the bridge's safety rules hold (limits, hold and release after
// the commands stop, board lost, latched emergency stop, no motion after a restart without a fresh
// command, malformed input counted). Everything is lock-stepped: the bridge's timeouts count the
// board's (simulated) time, so each check is on a known instant, and every wait is bounded.
#include <cmath>

#include "bridge_fixture.hpp"
#include "tbt/can/udp_datagram.hpp"
#include "tbt/dds/diagnostics.hpp"

namespace {

using namespace tbt::testing::bridge;
using std::chrono::milliseconds;
using std::chrono::seconds;
using tbt::testing::Process;

class BridgeProcess : public SimBoardBridge {};

// Sum over the joints of how far each moved between two samples, rad.
double total_motion(const std::vector<double>& a, const std::vector<double>& b) {
  double sum = 0.0;
  for (std::size_t i = 0; i < a.size() && i < b.size(); ++i) sum += std::abs(a[i] - b[i]);
  return sum;
}

TEST_F(BridgeProcess, PublishesTheSimulatorsTopicsWithTheDescriptionsNames) {
  ASSERT_TRUE(step(20));
  auto j = client_->joints();
  ASSERT_EQ(j.name().size(), robot_->motor_count());
  for (std::size_t m = 0; m < robot_->motor_count(); ++m)
    EXPECT_EQ(j.name()[m], robot_->motor_joint(m).name);
  EXPECT_EQ(j.position().size(), robot_->motor_count());
  EXPECT_EQ(j.velocity().size(), robot_->motor_count());
  EXPECT_EQ(j.effort().size(), robot_->motor_count());
  auto t = client_->tactile();
  EXPECT_EQ(t.pressure().size(), robot_->sensor_count());
  const auto first_seq = t.seq();
  ASSERT_TRUE(step(20));
  EXPECT_GT(client_->tactile().seq(), first_seq);
  auto imu = client_->imu();
  const auto& q = imu.orientation();
  EXPECT_NEAR(std::sqrt(q.x() * q.x() + q.y() * q.y() + q.z() * q.z() + q.w() * q.w()), 1.0, 1e-3);
  EXPECT_NEAR(imu.linear_acceleration().z(), 9.81, 1.5) << "standing: gravity reads upward";
  EXPECT_EQ(imu.header().frame_id(), "imu_link");

  auto d = wait_diag("tbt-bridge", [](const Diagnostics& d) {
    return value(d, "board") == "connected" && number(d, "decoder.states") > 0;
  });
  ASSERT_TRUE(d);
  EXPECT_EQ(d->level(), tbt_msgs::msg::DIAG_OK) << d->message();
  EXPECT_EQ(value(*d, "protocol_version"), "1");
  EXPECT_EQ(value(*d, "board_protocol_version"), "1");
  EXPECT_EQ(value(*d, "layout"),
            fd_ ? "fd, 22 servos, 90 sensors" : "classic, 22 servos, 90 sensors");
  EXPECT_EQ(value(*d, "board_state_rate_hz"), fd_ ? "1000" : "200");
  if (on_socketcan()) {
    EXPECT_EQ(value(*d, "transport"), socketcan_description());
  }
  EXPECT_EQ(number(*d, "decoder.rejected"), 0) << "a clean session rejects nothing";
  EXPECT_GT(number(*d, "frames_in"), 0);
  EXPECT_GT(number(*d, "frames_out"), 0);
  // Every decoder counter is there.
  for (const char* key : {"decoder.rejected.wrong_length", "decoder.rejected.wrong_format",
                          "decoder.rejected.unknown_id", "decoder.rejected.wrong_direction",
                          "decoder.rejected.out_of_range", "decoder.rejected.version_mismatch",
                          "decoder.rejected.not_connected", "decoder.rejected.incomplete_cycle",
                          "decoder.rejected.mixed_cycle", "decoder.missed_cycles",
                          "decoder.heartbeats", "decoder.missed_heartbeats"}) {
    EXPECT_TRUE(value(*d, key)) << key;
  }
  EXPECT_TRUE(sim_says("role", "board"));
  // By role: the bridge is the robot; the simulator behind it is only a simulator (the bridge,
  // not it, publishes joint_states and tactile).
  EXPECT_TRUE(tbt::dds::has_role(*d, tbt::dds::role::kRobot));
  auto sim = wait_diag(
      "tbt-sim", [](const Diagnostics&) { return true; }, sim_->pid());
  ASSERT_TRUE(sim);
  EXPECT_TRUE(tbt::dds::has_role(*sim, tbt::dds::role::kSimulator));
  EXPECT_FALSE(tbt::dds::has_role(*sim, tbt::dds::role::kRobot));
}

TEST_F(BridgeProcess, AJointCommandMovesTheSimulatedJoint) {
  ASSERT_TRUE(step(300));
  ASSERT_TRUE(bridge_says("safety", "disarmed")) << "a bridge starts holding, disarmed";
  ASSERT_TRUE(client_->command({"m00.neckY", "m21.rElbow"}, {0.5, 0.4}));
  EXPECT_TRUE(bridge_says("safety", "following"));
  ASSERT_TRUE(step(600));
  EXPECT_NEAR(position("m00.neckY"), 0.5, 0.03);
  EXPECT_NEAR(position("m21.rElbow"), 0.4, 0.03);
  EXPECT_TRUE(bridge_counter_at_least("commands_accepted", 1));
  EXPECT_TRUE(sim_says("board_mode", "running"));
}

TEST_F(BridgeProcess, AFingerPressShowsInTheTactileTopic) {
  ASSERT_TRUE(step(300));
  const int sensor = tbt::testing::head_top_sensor(*robot_);
  ASSERT_GE(sensor, 0);
  const auto& s = robot_->sensors()[sensor];
  ASSERT_TRUE(client_->touch_sensor(sensor, 0.4 * s.full_scale, 1.0));
  ASSERT_TRUE(step(200));
  auto f = client_->tactile().pressure();
  EXPECT_NEAR(f[sensor], 0.4, 0.06) << s.name;
  // Far away (the feet read the robot's weight; the arms nothing).
  for (std::size_t j = 0; j < f.size(); ++j) {
    const auto& link = robot_->links()[robot_->sensors()[j].link].name;
    if (link.find("hand") != std::string::npos || link.find("forearm") != std::string::npos) {
      EXPECT_LT(f[j], 0.05) << robot_->sensors()[j].name;
    }
  }
  ASSERT_TRUE(step(1200));  // released
  EXPECT_LT(client_->tactile().pressure()[sensor], 0.05);
}

TEST_F(BridgeProcess, MalformedCommandsAreRefusedWholeAndChangeNothing) {
  ASSERT_TRUE(step(200));
  const double neck = position("m00.neckY");
  ASSERT_TRUE(client_->command({"m00.neckY", "m99.noSuchJoint"}, {0.8, 0.0}));
  ASSERT_TRUE(client_->command({"m00.neckY"}, {std::nan("")}));
  ASSERT_TRUE(client_->command({"m00.neckY"}, {0.8}, {7}));
  ASSERT_TRUE(client_->command({"m00.neckY", "m00.neckY"}, {0.8, 0.8}));
  ASSERT_TRUE(client_->command({"m00.neckY"}, {0.8}, {}, {-1.0}));
  ASSERT_TRUE(step(500));
  EXPECT_NEAR(position("m00.neckY"), neck, 0.01) << "a malformed command was partly applied";
  auto d = bridge_counter_at_least("commands_rejected", 5);
  ASSERT_TRUE(d);
  EXPECT_EQ(number(*d, "commands_accepted"), 0);
  // The last one, in the words tbt-sim uses too (robot_io's rules).
  EXPECT_EQ(value(*d, "last_rejected").value_or(""),
            "joint_command: joint 'm00.neckY' (entry 1 of 1): max_velocity -1 is negative (0 means "
            "the servo's own speed)");
}

// Joint limits and a speed cap, both enforced in the bridge: the target is beyond what the wire
// can even carry (so it cannot be the simulator's own clamp at work), and --max-speed is far below
// the servo's 6 rad/s.
class BridgeLimits : public SimBoardBridge {
 protected:
  BridgeLimits() { bridge_args_ = {"--max-speed", "1.0"}; }
};

TEST_F(BridgeLimits, CommandsOutsideTheLimitsAreClampedAndSpeedIsCapped) {
  ASSERT_TRUE(step(300));
  const auto& neck = robot_->motor_joint(motor("m00.neckY"));
  const double q0 = position("m00.neckY");
  ASSERT_TRUE(client_->command({"m00.neckY"}, {10.0}, {}, {50.0}));
  ASSERT_TRUE(step(200));
  const double moved = position("m00.neckY") - q0;
  EXPECT_GT(moved, 0.1) << "it did not move";
  EXPECT_LE(moved, 1.0 * 0.2 + 0.03) << "faster than --max-speed 1.0 rad/s";
  ASSERT_TRUE(step(2000));
  EXPECT_NEAR(position("m00.neckY"), neck.upper, 0.03);
  EXPECT_LE(position("m00.neckY"), neck.upper + 0.01);
  auto d = bridge_counter_at_least("clamped_positions", 1);
  ASSERT_TRUE(d);
  EXPECT_GE(number(*d, "clamped_speeds"), 1);
  ASSERT_TRUE(client_->command({"m00.neckY"}, {-10.0}));
  ASSERT_TRUE(step(3500));
  EXPECT_NEAR(position("m00.neckY"), neck.lower, 0.03);
}

// Commands stop: hold after --hold-timeout (counted from when the last command's motion should
// have ended), then torque off after --release-timeout.
class BridgeTimeouts : public SimBoardBridge {
 protected:
  BridgeTimeouts() {
    bridge_args_ = {"--hold-timeout", "0.5",       "--release-timeout", "1.5",
                    "--on-timeout",   "torque-off"};
  }
};

TEST_F(BridgeTimeouts, CommandsThatStopHoldAndLaterTorqueOff) {
  ASSERT_TRUE(step(200));
  // The left arm raised to the horizontal; 1.5 rad at 6 rad/s is 0.25 s of motion.
  ASSERT_TRUE(client_->command({"m16.lShP"}, {-1.5}));
  ASSERT_TRUE(step(500));
  EXPECT_NEAR(position("m16.lShP"), -1.5, 0.05);
  ASSERT_TRUE(bridge_says("safety", "following"));
  // 0.25 s + 0.5 s after the command the bridge holds; at 1.0 s it certainly has.
  ASSERT_TRUE(step(500));
  auto held =
      wait_diag("tbt-bridge", [](const Diagnostics& d) { return value(d, "safety") == "holding"; });
  ASSERT_TRUE(held) << "the bridge did not hold after the commands stopped";
  EXPECT_EQ(number(*held, "holds"), 1);
  EXPECT_TRUE(sim_says("joint_modes", std::string(robot_->motor_count(), 'P')));
  auto before = client_->joints().position();
  ASSERT_TRUE(step(400));
  EXPECT_NEAR(position("m16.lShP"), -1.5, 0.05) << "holding must keep the arm where it is";
  EXPECT_LT(total_motion(before, client_->joints().position()), 0.1) << "holding, yet moving";
  // 1.5 s of holding: torque off (hold began at most 0.6 s after the command).
  ASSERT_TRUE(step(1300));
  auto released = wait_diag("tbt-bridge",
                            [](const Diagnostics& d) { return value(d, "safety") == "released"; });
  ASSERT_TRUE(released) << "the bridge did not release after --release-timeout";
  EXPECT_TRUE(sim_says("joint_modes", std::string(robot_->motor_count(), 'T')))
      << "the board's servos are not torqued off";
  before = client_->joints().position();
  ASSERT_TRUE(step(1000));
  // Torque off everywhere: the robot crumples under gravity.
  EXPECT_GT(total_motion(before, client_->joints().position()), 0.5)
      << "with the torque off the joints should give way";
  // A fresh command re-arms what it names.
  ASSERT_TRUE(client_->command({"m00.neckY"}, {0.3}));
  EXPECT_TRUE(bridge_says("safety", "following"));
}

class BridgeCompliantTimeout : public SimBoardBridge {
 protected:
  BridgeCompliantTimeout() {
    bridge_args_ = {"--hold-timeout", "0.2", "--release-timeout", "0.5"};  // compliant: default
  }
};

TEST_F(BridgeCompliantTimeout, ALongSilenceMakesTheServosCompliant) {
  ASSERT_TRUE(step(100));
  ASSERT_TRUE(client_->command({"m00.neckY"}, {0.2}));
  ASSERT_TRUE(step(1200));
  ASSERT_TRUE(bridge_says("safety", "released"));
  EXPECT_TRUE(sim_says("joint_modes", std::string(robot_->motor_count(), 'C')));
}

class BridgeBoardLost : public SimBoardBridge {
 protected:
  BridgeBoardLost() { bridge_args_ = {"--board-timeout", "0.3"}; }  // PROTOCOL.md's 300 ms
};

TEST_F(BridgeBoardLost, AKilledBoardIsReportedLostAndItsTopicsStop) {
  ASSERT_TRUE(step(100));
  sim_->kill_hard();
  auto lost =
      wait_diag("tbt-bridge", [](const Diagnostics& d) { return value(d, "board") == "lost"; });
  ASSERT_TRUE(lost) << "a killed board was not reported";
  EXPECT_EQ(lost->level(), tbt_msgs::msg::DIAG_ERROR);
  EXPECT_NE(lost->message().find("board lost"), std::string::npos) << lost->message();
  EXPECT_EQ(number(*lost, "board_lost_count"), 1);
  // Silence on the sensor topics: nothing arrives between two diagnostics of the bridge's.
  const auto count = client_->joint_probe().count();
  const auto next = number(*lost, "states_published");
  ASSERT_TRUE(wait_diag("tbt-bridge", [&](const Diagnostics& d) {
    return value(d, "board") == "lost" && d.header().stamp().sec() > lost->header().stamp().sec();
  }));
  EXPECT_EQ(client_->joint_probe().count(), count) << "joint_states kept coming from a lost board";
  EXPECT_EQ(number(*lost, "states_published"), next);

  // The board comes back (a fresh simulator on the same port): the bridge finds it again.
  start_sim();
  ASSERT_TRUE(wait_diag("tbt-bridge", [](const Diagnostics& d) {
    return value(d, "board") == "connected";
  })) << "the bridge did not reconnect to a restarted board";
  ASSERT_TRUE(client_->joint_probe().wait_count(count + 1, scaled(seconds(15))));
  EXPECT_TRUE(bridge_says("safety", "disarmed")) << "a new board session starts disarmed";
}

// The emergency stop on the turntable (its arm spins about the vertical: with the torque off it
// stays where it is instead of falling, so "does not move" is about the command alone).
class BridgeEstop : public SimBoardBridge {
 protected:
  BridgeEstop() { robot_dir_ = std::string(TBT_SOURCE_ROOT) + "/common/robot/models/turntable"; }
};

TEST_F(BridgeEstop, EmergencyStopLatchesUntilReenabled) {
  ASSERT_TRUE(step(100));
  ASSERT_TRUE(client_->command({"spin"}, {1.0}));
  ASSERT_TRUE(step(800));
  ASSERT_NEAR(position("spin"), 1.0, 0.03);

  ASSERT_EQ(run_bridge_tool("--estop"), 0);
  ASSERT_TRUE(bridge_says("estop", "latched"));
  ASSERT_TRUE(sim_says("board_mode", "estop"));
  EXPECT_TRUE(sim_says("joint_modes", "TT"));
  auto d =
      wait_diag("tbt-bridge", [](const Diagnostics& d) { return value(d, "estop") == "latched"; });
  ASSERT_TRUE(d);
  EXPECT_EQ(d->level(), tbt_msgs::msg::DIAG_WARN);

  // Latched: a command does not move it, however long we wait.
  const double stopped = position("spin");
  ASSERT_TRUE(client_->command({"spin"}, {-1.0}));
  ASSERT_TRUE(step(1500));
  EXPECT_NEAR(position("spin"), stopped, 0.05) << "a command moved an emergency-stopped robot";
  EXPECT_TRUE(bridge_counter_at_least("commands_refused_estop", 1));

  // Re-enabled: stiff where it is, and still not moving until a fresh command.
  ASSERT_EQ(run_bridge_tool("--reenable"), 0);
  ASSERT_TRUE(bridge_says("estop", "off"));
  EXPECT_TRUE(bridge_says("safety", "disarmed"));
  // The board follows the bridge's hold (the measured posture), stiff again.
  ASSERT_TRUE(sim_says("joint_modes", "PP"));
  EXPECT_TRUE(sim_says("board_mode", "running"));
  ASSERT_TRUE(step(800));
  EXPECT_NEAR(position("spin"), stopped, 0.05) << "the command from during the stop was resumed";
  ASSERT_TRUE(client_->command({"spin"}, {-1.0}));
  ASSERT_TRUE(step(1200));
  EXPECT_NEAR(position("spin"), -1.0, 0.03) << "a fresh command after re-enable must move it";
  EXPECT_TRUE(sim_says("board_mode", "running"));
}

TEST_F(BridgeEstop, TheStopOutlivesARestartedBridge) {
  ASSERT_TRUE(step(100));
  ASSERT_EQ(run_bridge_tool("--estop"), 0);
  ASSERT_TRUE(sim_says("board_mode", "estop"));
  bridge_->kill_hard();
  start_bridge();
  ASSERT_TRUE(bridge_says("board", "connected"));
  // The new bridge did not latch it, but sees and reports the board's stop, and refuses commands.
  ASSERT_TRUE(bridge_says("board_estop", "active"));
  EXPECT_TRUE(sim_says("board_mode", "estop")) << "a new host must not end an emergency stop";
  const auto seen = client_->joint_probe().count();
  ASSERT_TRUE(client_->joint_probe().wait_count(seen + 1, scaled(seconds(15))));
  const double stopped = position("spin");
  ASSERT_TRUE(client_->command({"spin"}, {stopped + 1.0}));
  ASSERT_TRUE(step(800));
  EXPECT_NEAR(position("spin"), stopped, 0.05);
  EXPECT_TRUE(bridge_counter_at_least("commands_refused_estop", 1));
  // Re-enabled through the new bridge: stiff, holding, moving only on a fresh command.
  ASSERT_EQ(run_bridge_tool("--reenable"), 0);
  ASSERT_TRUE(bridge_says("board_estop", "off"));
  ASSERT_TRUE(sim_says("joint_modes", "PP"));
  ASSERT_TRUE(step(500));
  EXPECT_NEAR(position("spin"), stopped, 0.05);
  ASSERT_TRUE(client_->command({"spin"}, {stopped + 1.0}));
  ASSERT_TRUE(step(1000));
  EXPECT_NEAR(position("spin"), stopped + 1.0, 0.03);
}

TEST_F(BridgeEstop, TheEstopToolSaysWhenNoBridgeListens) {
  bridge_->stop();
  bridge_.reset();
  EXPECT_EQ(run_bridge_tool("--estop", {"--wait", "1"}), 1);
}

TEST_F(BridgeProcess, ARestartedBridgeDoesNotMoveTheRobotUntilAFreshCommand) {
  ASSERT_TRUE(step(200));
  // A slow motion under way: 0.8 rad at 0.3 rad/s.
  ASSERT_TRUE(client_->command({"m00.neckY"}, {0.8}, {}, {0.3}));
  ASSERT_TRUE(step(500));
  const double at_kill = position("m00.neckY");
  ASSERT_GT(at_kill, 0.05);
  ASSERT_LT(at_kill, 0.4);
  const pid_t old_sim = sim_->pid();
  bridge_->kill_hard();
  // The board notices the host's silence and holds (on its own clock, while the sim is paused).
  ASSERT_TRUE(wait_diag(
      "tbt-sim", [](const Diagnostics& d) { return value(d, "board_mode") == "holding"; },
      old_sim));

  start_bridge();
  ASSERT_TRUE(bridge_says("board", "connected"));
  ASSERT_TRUE(bridge_says("safety", "disarmed"));
  const auto seen = client_->joint_probe().count();
  ASSERT_TRUE(
      client_->joint_probe().wait_count(seen + 1, scaled(seconds(15))));  // from the new bridge
  ASSERT_TRUE(step(1500));
  EXPECT_NEAR(position("m00.neckY"), at_kill, 0.02)
      << "the robot moved after the bridge restarted, without a fresh command";
  EXPECT_TRUE(sim_says("board_mode", "running"));  // the new bridge's hold is a command

  ASSERT_TRUE(client_->command({"m00.neckY"}, {-0.3}));
  ASSERT_TRUE(step(600));
  EXPECT_NEAR(position("m00.neckY"), -0.3, 0.03) << "a fresh command must move it";
}

TEST_F(BridgeProcess, MalformedDatagramsAreCountedAndDoNotCrash) {
  if (on_socketcan()) GTEST_SKIP() << "datagrams are CAN over UDP's; this run is on SocketCAN";
  ASSERT_TRUE(step(50));
  const int s = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  to.sin_port = htons(bridge_port_);
  auto send = [&](const std::vector<std::uint8_t>& g) {
    ASSERT_EQ(::sendto(s, g.data(), g.size(), 0, reinterpret_cast<sockaddr*>(&to), sizeof(to)),
              static_cast<ssize_t>(g.size()));
  };
  const std::vector<std::vector<std::uint8_t>> garbage{
      {},
      {0x54, 0x43},
      {'X', 'C', 2, 1, 0, 0, 0, 0, 0x10, 0, 0, 0, 0, 0},
      {'T', 'C', 2, 1, 0, 0, 0, 0, 0x10, 0, 0, 0, 0, 0},  // a header cut short
      {'T', 'C', 2, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0},
      {'T', 'C', 2, 3, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0x11, 0, 0, 0, 0, 8, 1},
      std::vector<std::uint8_t>(3000, 0xFF),
  };
  for (const auto& g : garbage) send(g);
  // Well-formed in the format's version 1: an old peer, named as such.
  const std::vector<std::vector<std::uint8_t>> old_version{
      {'T', 'C', 1, 1, 0, 0, 0, 0, 0x10, 0, 0, 0, 0, 0},
      {'T', 'C', 1, 1, 1, 0, 0, 0, 0x00, 0, 0, 0, 0, 4, 1, 0, 0, 0},
  };
  for (const auto& g : old_version) send(g);
  // Well-formed, but from a stranger: an emergency stop nobody may send this way.
  tbt::can::Frame stop;
  stop.id = 0x000;
  stop.len = 4;
  stop.data[0] = 1;
  std::vector<std::uint8_t> foreign(tbt::can::udp::kMaxDatagramLen);
  foreign.resize(tbt::can::udp::encode_datagram(42, 0, std::span(&stop, 1), foreign));
  send(foreign);
  ::close(s);
  auto d = wait_diag(
      "tbt-bridge",
      [&](const Diagnostics& d) {
        return number(d, "datagrams_malformed") >= static_cast<double>(garbage.size()) &&
               number(d, "datagrams_wrong_version") >= static_cast<double>(old_version.size()) &&
               number(d, "datagrams_foreign") >= 1;
      },
      bridge_->pid());
  ASSERT_TRUE(d) << "malformed datagrams were not counted";
  EXPECT_EQ(number(*d, "datagrams_malformed"), static_cast<double>(garbage.size()));
  EXPECT_EQ(number(*d, "datagrams_wrong_version"), static_cast<double>(old_version.size()));
  EXPECT_EQ(number(*d, "datagrams_foreign"), 1);
  EXPECT_EQ(number(*d, "datagrams_replayed"), 0);
  EXPECT_EQ(number(*d, "decoder.rejected"), 0) << "no malformed byte reached the decoder";
  // Still working.
  ASSERT_TRUE(client_->command({"m00.neckY"}, {0.3}));
  ASSERT_TRUE(step(300));
  EXPECT_NEAR(position("m00.neckY"), 0.3, 0.03);
  EXPECT_TRUE(bridge_->running());
}

// CAN FD (1 kHz state, 12-bit pressures) with the simulator running in real time: the same topics,
// and a command is followed; waits are on the samples themselves.
class BridgeFdRealTime : public SimBoardBridge {
 protected:
  BridgeFdRealTime() {
    fd_ = true;
    lockstep_ = false;
  }
};

TEST_F(BridgeFdRealTime, StreamsAt1kHzInFdFramesAndFollowsCommands) {
  auto d = wait_diag("tbt-bridge", [](const Diagnostics& d) {
    return value(d, "board") == "connected" && number(d, "decoder.states") > 100;
  });
  ASSERT_TRUE(d);
  EXPECT_EQ(value(*d, "layout"), "fd, 22 servos, 90 sensors");
  EXPECT_EQ(value(*d, "board_state_rate_hz"), "1000");
  EXPECT_EQ(number(*d, "decoder.rejected"), 0);
  // 4 FD frames per state cycle.
  EXPECT_GE(number(*d, "frames_in"), 4 * number(*d, "decoder.states"));
  // Joint stamps advance by the board's 1 ms cycles.
  auto& joints = client_->joint_probe();
  joints.keep_all(true);
  ASSERT_TRUE(joints.wait_count(joints.count() + 50, scaled(seconds(10))));
  auto all = joints.all();
  ASSERT_GE(all.size(), 2u);
  double step = 1.0;  // the smallest stamp step (best effort: a sample may be dropped)
  for (std::size_t i = 1; i < all.size(); ++i) {
    const double dt = tbt::dds::to_seconds(all[i].header().stamp()) -
                      tbt::dds::to_seconds(all[i - 1].header().stamp());
    if (dt > 0) step = std::min(step, dt);
  }
  EXPECT_NEAR(step, 0.001, 0.0002) << "not the FD board's 1 kHz cycle";
  joints.keep_all(false);
  ASSERT_TRUE(client_->command({"m00.neckY"}, {-0.6}));
  const int neck = motor("m00.neckY");
  EXPECT_TRUE(joints.wait([&](const auto& j) { return std::abs(j.position()[neck] + 0.6) < 0.02; },
                          scaled(seconds(15))))
      << "the neck did not follow the command";
  // The skin in 12 bits: the soles read the robot's weight with finer steps than 1/255.
  auto t = client_->tactile_probe().wait_any();
  ASSERT_TRUE(t);
  bool finer = false;
  for (float p : t->pressure()) {
    const double q = p * 255.0;
    finer |= p > 0.0f && std::abs(q - std::round(q)) > 0.05;
  }
  EXPECT_TRUE(finer) << "every pressure is a multiple of 1/255: not the FD layout's 12 bits";
}

// The bus budget: commands faster than --command-rate are coalesced to the latest.
class BridgeCommandRate : public SimBoardBridge {
 protected:
  BridgeCommandRate() { bridge_args_ = {"--command-rate", "20"}; }
};

TEST_F(BridgeCommandRate, FastCommandsAreCoalescedToTheLatest) {
  ASSERT_TRUE(step(100));
  for (int i = 1; i <= 10; ++i) ASSERT_TRUE(client_->command({"m00.neckY"}, {0.1 * i}));
  auto d = bridge_counter_at_least("commands_coalesced", 1);
  ASSERT_TRUE(d) << "a burst of 10 commands at once was not coalesced";
  EXPECT_EQ(number(*d, "commands_accepted"), 10);
  EXPECT_LT(number(*d, "commands_sent"), 10 + 1);  // + the initial hold
  ASSERT_TRUE(step(1500));
  EXPECT_NEAR(position("m00.neckY"), 1.0, 0.03) << "the latest command must win";
}

}  // namespace

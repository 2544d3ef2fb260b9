#pragma once
// tbt-sim around a World: the robot side of the bus (joint_states, imu, tactile out; joint_command
// in, through robot_io, the same code as tbt-bridge) plus the simulator's own topics (sim/touch:
// a virtual finger; sim/control: pause, resume, step, reset), paced to the wall clock or
// lock-stepped, with its health on diagnostics.
//
// As the board (a BoardLink), the sensors and commands go over the board protocol to tbt-bridge
// instead; sim/touch, sim/control and diagnostics stay on DDS.
//
// Threads: run()'s thread owns the World; the middleware's threads only fill an inbox it drains
// between steps, so commands, touches and controls are applied at step boundaries, in order.
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "tbt/core/error.hpp"
#include "tbt/dds/diagnostics.hpp"
#include "tbt/dds/participant.hpp"
#include "tbt/robot_io/description_topics.hpp"
#include "tbt/robot_io/interpolator.hpp"
#include "tbt/robot_io/joint_command.hpp"
#include "tbt/robot_io/sensors.hpp"
#include "tbt/sim/world.hpp"
#include "tbt/state/cog_estimator.hpp"

namespace tbt::sim {

class BoardLink;

struct SimulatorOptions {
  // Publishing rates, per simulated second; 0 = off. Rounded to a whole number of physics steps.
  double tactile_rate = 200.0;
  double joint_rate = 100.0;
  double imu_rate = 100.0;
  bool quiet = false;  // no line on stderr per refused command or touch
  // Move between playback commands (JointCommand_.playback_rate > 0) along the motion's line
  // instead of stepping to each (robot_io::CommandInterpolator), on simulated time.
  bool interpolate = true;
};

class Simulator {
 public:
  // `board`: act as the board behind tbt-bridge (it outlives the Simulator); nullptr: on the bus.
  static Result<std::unique_ptr<Simulator>> create(World& world, dds::Participant& participant,
                                                   const SimulatorOptions& options,
                                                   BoardLink* board = nullptr);
  ~Simulator();
  Simulator(const Simulator&) = delete;
  Simulator& operator=(const Simulator&) = delete;

  // Until dds::ShutdownSignal. `lockstep`: start paused, advance only on sim/control STEP.
  void run(bool lockstep);

 private:
  using Clock = std::chrono::steady_clock;
  // What the middleware's threads hand to run()'s thread.
  struct Inbox {
    std::mutex mutex;
    std::condition_variable wake;
    std::optional<tbt_msgs::msg::dds_::JointCommand_> command;  // the latest only
    // The source time of the newest command handed over: the listener and take_pending() can
    // deliver at once, and an older command must not replace a newer one.
    std::int64_t command_stamp_ns = std::numeric_limits<std::int64_t>::min();
    // Each with its source time: applied in the order they were written, across the topics (a
    // reset and the command written after it can both be waiting when the loop wakes).
    std::vector<std::pair<std::int64_t, tbt_msgs::msg::dds_::TouchStimulus_>> touches;
    std::deque<std::pair<std::int64_t, tbt_msgs::msg::dds_::SimControl_>> controls;
    int wake_fd = -1;  // board mode: an eventfd, so a paused loop can poll it with the transport
    void notify();
  };

  Simulator(World& world, dds::Participant& participant, const SimulatorOptions& options,
            BoardLink* board);
  Result<void> start();
  Result<void> start_topics();
  void wait_board(std::chrono::milliseconds timeout);
  void drain_inbox();
  void reject(const std::string& what);
  void apply_command(const tbt_msgs::msg::dds_::JointCommand_& command);
  void follow_interpolation();  // the interpolated targets at this instant
  void apply_touch(const tbt_msgs::msg::dds_::TouchStimulus_& touch);
  void lift_touch(int link, const Eigen::Vector3d& point);
  void apply_control(const tbt_msgs::msg::dds_::SimControl_& control);
  void publish_due();
  void publish_all();
  double stamp() const { return epoch_ + world_.time(); }
  void publish_joints();
  void publish_imu();
  void publish_tactile();
  void report(bool now = false);
  void say_lateness();

  // Fallen: the trunk tilted past kFallenTiltDeg and a link other than the feet within
  // kFallenClearance of the floor (World::body_clearance): a deep bow on its feet is not a fall.
  static constexpr double kFallenTiltDeg = 45.0;
  static constexpr double kFallenClearance = 0.005;             // m
  static constexpr std::uint64_t kMaxStepsPerRequest = 100000;  // 100 s at the 1 ms step

  World& world_;
  dds::Participant& participant_;
  SimulatorOptions options_;
  BoardLink* board_ = nullptr;  // board mode when set
  // Physics steps per sample; 0 = off.
  int tactile_every_ = 0, joint_every_ = 0, imu_every_ = 0, board_every_ = 0;
  Inbox inbox_;
  bool paused_ = false;
  bool fallen_ = false;
  std::string diverged_;  // what the world said when it diverged; empty: its physics is sound
  std::uint64_t pending_steps_ = 0;
  double epoch_ = 0.0;
  double rtf_ = 0.0;     // simulated s per wall s over the last 1000 running steps; 0: unmeasured
  bool behind_ = false;  // said on stderr: below kBehind, until back above kCaughtUp
  std::uint64_t overruns_ = 0, rejected_ = 0, commands_ = 0, touches_ = 0, lifts_ = 0,
                tactile_seq_ = 0;
  std::unique_ptr<robot_io::SensorWriters> sensors_;
  // The centre of mass's ground truth (rt/tbt/sim/cog_truth) at the joint rate, and its buffers.
  std::unique_ptr<dds::Writer<std::remove_cvref_t<decltype(topics::kSimCogTruth)>>> truth_writer_;
  state::CogEstimate truth_;
  tbt_msgs::msg::dds_::CogState_ truth_sample_;
  std::vector<Eigen::Isometry3d> truth_poses_;
  std::vector<Eigen::Vector3d> truth_corners_;
  std::unique_ptr<robot_io::DescriptionWriters>
      description_;  // published once, kept for late joiners
  robot_io::JointTable joints_;
  robot_io::ParsedCommand parsed_;  // reused: no allocation per command once grown
  robot_io::CommandInterpolator interpolator_;
  std::vector<double> command_speed_;  // per motor: the last command's max_velocity
  std::vector<robot_io::JointSample> joint_samples_;
  std::unique_ptr<dds::Reader<std::remove_cvref_t<decltype(topics::kJointCommand)>>>
      command_reader_;
  std::unique_ptr<dds::Reader<std::remove_cvref_t<decltype(topics::kSimTouch)>>> touch_reader_;
  std::unique_ptr<dds::Reader<std::remove_cvref_t<decltype(topics::kSimControl)>>> control_reader_;
  std::unique_ptr<dds::DiagnosticsPublisher> diagnostics_;
  void publish_truth();
};

}  // namespace tbt::sim

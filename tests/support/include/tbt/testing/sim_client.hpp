#pragma once
// Drives a running tbt-sim over its topics, as any test or tool would: lock-step control, the
// virtual finger, joint commands; and reads what it publishes.
#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <vector>

#include "tbt/dds/participant.hpp"
#include "tbt/testing/topic_probe.hpp"

namespace tbt::testing {

template <class Spec>
using WriterPtr = std::unique_ptr<dds::Writer<std::remove_cvref_t<Spec>>>;

class SimClient {
 public:
  // Joins the domain of $TBT_DOMAIN_ID with the shipped profiles; `physics_step` is the sim's
  // (tbt-sim --physics-rate), used to know when a STEP batch has ended.
  explicit SimClient(double physics_step = 0.001);
  ~SimClient();

  // Waits until the sim is discovered (its control reader matched, a state sample received).
  bool wait_ready(std::chrono::milliseconds timeout = std::chrono::seconds(20));
  // Runs `steps` physics steps in lock-step and waits until every sensor topic reports their end.
  // Returns false on timeout.
  bool step(std::uint32_t steps, std::chrono::milliseconds timeout = std::chrono::seconds(30));
  bool reset(const Eigen::Isometry3d* base = nullptr);
  // Sends a command and waits until the sim acknowledged it (reliable), so a following step sees
  // it.
  bool command(const std::vector<std::string>& names, const std::vector<double>& positions,
               const std::vector<std::uint8_t>& modes = {},
               const std::vector<double>& max_velocity = {});
  // The same stamped as playback does: `positions` is the motion at `motion_time`, playing at
  // `playback_rate` (JointCommand_'s timeline; see robot_io::CommandInterpolator).
  bool command_on_timeline(const std::vector<std::string>& names,
                           const std::vector<double>& positions, double motion_time,
                           double playback_rate = 1.0);
  bool touch_sensor(int sensor_id, double force, double duration);
  // Any control as given (a test of what the simulator refuses), acknowledged.
  bool send_control(const tbt_msgs::msg::dds_::SimControl_& c);

  double state_time();  // stamp of the latest joint_states, s
  sensor_msgs::msg::dds_::JointState_ joints();
  sensor_msgs::msg::dds_::Imu_ imu();
  tbt_msgs::msg::dds_::TactileFrame_ tactile();

  // Follows joint `motor` on joint_states (real-time sim) until its position reaches `until` or
  // `timeout` passes: the last position, and the peak speed measured from the states' own stamps
  // over steps of at least 20 ms. `states` is false when a second went by without a state.
  struct JointRun {
    bool states = true;
    double last = 0.0;
    double peak_speed = 0.0;
  };
  JointRun follow_joint(int motor, double until, std::chrono::milliseconds timeout);

  dds::Participant& participant() { return *participant_; }
  TopicProbe<std::remove_cvref_t<decltype(topics::kJointStates)>>& joint_probe() {
    return *joints_;
  }
  TopicProbe<std::remove_cvref_t<decltype(topics::kImu)>>& imu_probe() { return *imu_; }
  TopicProbe<std::remove_cvref_t<decltype(topics::kTactile)>>& tactile_probe() { return *tactile_; }

 private:
  double physics_step_;
  std::unique_ptr<dds::Participant> participant_;
  bool send_command(const tbt_msgs::msg::dds_::JointCommand_& c);  // acknowledged
  WriterPtr<decltype(topics::kSimControl)> control_;
  WriterPtr<decltype(topics::kSimTouch)> touch_;
  WriterPtr<decltype(topics::kJointCommand)> command_;
  std::unique_ptr<TopicProbe<std::remove_cvref_t<decltype(topics::kJointStates)>>> joints_;
  std::unique_ptr<TopicProbe<std::remove_cvref_t<decltype(topics::kImu)>>> imu_;
  std::unique_ptr<TopicProbe<std::remove_cvref_t<decltype(topics::kTactile)>>> tactile_;
};

}  // namespace tbt::testing

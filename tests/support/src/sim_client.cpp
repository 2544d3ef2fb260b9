#include "tbt/testing/sim_client.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <thread>

#include "tbt/dds/time.hpp"

namespace tbt::testing {

namespace {
template <class T>
T must(Result<T> r) {
  if (!r) throw std::runtime_error(r.error().message);
  return std::move(*r);
}
constexpr auto kAck = std::chrono::seconds(10);
}  // namespace

SimClient::SimClient(double physics_step) : physics_step_(physics_step) {
  dds::ParticipantOptions o;
  o.name = "tbt-test";
  participant_ = must(dds::Participant::create(o));
  control_ = must(participant_->make_writer(topics::kSimControl));
  touch_ = must(participant_->make_writer(topics::kSimTouch));
  command_ = must(participant_->make_writer(topics::kJointCommand));
  joints_ = std::make_unique<TopicProbe<std::remove_cvref_t<decltype(topics::kJointStates)>>>(
      *participant_, topics::kJointStates);
  imu_ = std::make_unique<TopicProbe<std::remove_cvref_t<decltype(topics::kImu)>>>(*participant_,
                                                                                   topics::kImu);
  tactile_ = std::make_unique<TopicProbe<std::remove_cvref_t<decltype(topics::kTactile)>>>(
      *participant_, topics::kTactile);
}

SimClient::~SimClient() = default;

bool SimClient::wait_ready(std::chrono::milliseconds timeout) {
  return control_->wait_for_matched(1, timeout) && touch_->wait_for_matched(1, timeout) &&
         command_->wait_for_matched(1, timeout) && joints_->wait_any(timeout) &&
         imu_->wait_any(timeout) && tactile_->wait_any(timeout);
}

bool SimClient::send_control(const tbt_msgs::msg::dds_::SimControl_& c) {
  if (!control_->write(c)) return false;
  return control_->raw()->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0)) ==
         eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK;
}

bool SimClient::step(std::uint32_t steps, std::chrono::milliseconds timeout) {
  auto latest = joints_->latest();
  if (!latest) return false;
  // Stamps are the sim's epoch + sim time; the end of the batch is known from the start.
  const double target =
      dds::to_seconds(latest->header().stamp()) + steps * physics_step_ - 0.5 * physics_step_;
  tbt_msgs::msg::dds_::SimControl_ c;
  c.command(tbt_msgs::msg::SIM_STEP);
  c.steps(steps);
  if (!send_control(c)) return false;
  auto at_end = [target](const auto& s) { return dds::to_seconds(s.header().stamp()) >= target; };
  return joints_->wait(at_end, timeout).has_value() && imu_->wait(at_end, timeout).has_value() &&
         tactile_->wait(at_end, timeout).has_value();
}

bool SimClient::reset(const Eigen::Isometry3d* base) {
  tbt_msgs::msg::dds_::SimControl_ c;
  c.command(tbt_msgs::msg::SIM_RESET);
  if (base != nullptr) {
    Eigen::Quaterniond q(base->rotation());
    c.base_orientation().x(q.x());
    c.base_orientation().y(q.y());
    c.base_orientation().z(q.z());
    c.base_orientation().w(q.w());
    c.base_position().x(base->translation().x());
    c.base_position().y(base->translation().y());
    c.base_position().z(base->translation().z());
  }
  return send_control(c);
}

bool SimClient::command(const std::vector<std::string>& names, const std::vector<double>& positions,
                        const std::vector<std::uint8_t>& modes,
                        const std::vector<double>& max_velocity) {
  tbt_msgs::msg::dds_::JointCommand_ c;
  c.header().stamp(dds::stamp_now());
  c.name(names);
  c.position(positions);
  c.mode(modes);
  c.max_velocity(max_velocity);
  return send_command(c);
}

bool SimClient::command_on_timeline(const std::vector<std::string>& names,
                                    const std::vector<double>& positions, double motion_time,
                                    double playback_rate) {
  tbt_msgs::msg::dds_::JointCommand_ c;
  c.header().stamp(dds::stamp_now());
  c.name(names);
  c.position(positions);
  c.motion_time(motion_time);
  c.playback_rate(playback_rate);
  return send_command(c);
}

bool SimClient::send_command(const tbt_msgs::msg::dds_::JointCommand_& c) {
  if (!command_->write(c)) return false;
  return command_->raw()->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0)) ==
         eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK;
}

bool SimClient::touch_sensor(int sensor_id, double force, double duration) {
  tbt_msgs::msg::dds_::TouchStimulus_ t;
  t.header().stamp(dds::stamp_now());
  t.sensor_id(sensor_id);
  t.force(force);
  t.duration(duration);
  if (!touch_->write(t)) return false;
  return touch_->raw()->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0)) ==
         eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK;
}

double SimClient::state_time() {
  auto l = joints_->latest();
  return l ? dds::to_seconds(l->header().stamp()) : 0.0;
}

sensor_msgs::msg::dds_::JointState_ SimClient::joints() {
  return joints_->latest().value();
}
sensor_msgs::msg::dds_::Imu_ SimClient::imu() {
  return imu_->latest().value();
}
tbt_msgs::msg::dds_::TactileFrame_ SimClient::tactile() {
  return tactile_->latest().value();
}

SimClient::JointRun SimClient::follow_joint(int motor, double until,
                                            std::chrono::milliseconds timeout) {
  JointRun run;
  double t0 = -1.0, p0 = 0.0;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline && run.last < until) {
    auto j = joints_->wait_any(std::chrono::seconds(1));
    if (!j) {
      run.states = false;
      return run;
    }
    const double t = dds::to_seconds(j->header().stamp());
    run.last = j->position()[motor];
    if (t0 < 0.0) {
      t0 = t, p0 = run.last;
    } else if (t - t0 >= 0.02) {
      run.peak_speed = std::max(run.peak_speed, std::abs(run.last - p0) / (t - t0));
      t0 = t, p0 = run.last;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return run;
}

}  // namespace tbt::testing

#include "tbt/sim/simulator.hpp"

#include "tbt/robot_io/cog_state.hpp"

#include <poll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <thread>

#include "board_link.hpp"
#include "tbt/dds/shutdown.hpp"
#include "tbt/dds/time.hpp"

namespace tbt::sim {

namespace {

namespace tmsg = tbt_msgs::msg::dds_;

// Physics steps per sample at `rate` per simulated second; 0 = off.
int every(double physics_rate, double rate) {
  if (rate <= 0.0) return 0;
  return std::max(1, static_cast<int>(std::lround(physics_rate / rate)));
}

}  // namespace

void Simulator::Inbox::notify() {
  wake.notify_one();
  if (wake_fd >= 0) {
    const std::uint64_t one = 1;
    [[maybe_unused]] auto n = ::write(wake_fd, &one, sizeof(one));
  }
}

Result<std::unique_ptr<Simulator>> Simulator::create(World& world, dds::Participant& participant,
                                                     const SimulatorOptions& options,
                                                     BoardLink* board) {
  std::unique_ptr<Simulator> s(new Simulator(world, participant, options, board));
  if (auto r = s->start(); !r) return std::unexpected(r.error());
  return s;
}

Simulator::Simulator(World& world, dds::Participant& participant, const SimulatorOptions& options,
                     BoardLink* board)
    : world_(world),
      participant_(participant),
      options_(options),
      board_(board),
      interpolator_(world.description().motor_count()),
      command_speed_(world.description().motor_count(), 0.0) {
  const double physics_rate = 1.0 / world_.options().step;
  tactile_every_ = every(physics_rate, options_.tactile_rate);
  joint_every_ = every(physics_rate, options_.joint_rate);
  imu_every_ = every(physics_rate, options_.imu_rate);
  if (board_ != nullptr) {
    board_every_ = every(physics_rate, board_->state_rate());
    inbox_.wake_fd = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  }
}

Simulator::~Simulator() {
  // Readers first: their callbacks write to the inbox's eventfd.
  command_reader_.reset();
  touch_reader_.reset();
  control_reader_.reset();
  if (inbox_.wake_fd >= 0) ::close(inbox_.wake_fd);
}

Result<void> Simulator::start() {
  // The source of the sensor topics only on the bus; as the board, tbt-bridge is.
  std::vector<std::string> roles;
  if (board_ == nullptr) roles.push_back(dds::role::kRobot);
  roles.push_back(dds::role::kSimulator);
  auto diag = dds::DiagnosticsPublisher::create(participant_, "tbt-sim", std::move(roles));
  if (!diag) return std::unexpected(diag.error());
  diagnostics_ = std::move(*diag);
  if (board_ == nullptr) {
    if (auto r = start_topics(); !r) return r;
  }
  auto touch = participant_.make_reader(
      topics::kSimTouch, [this](const tmsg::TouchStimulus_& t, const auto& info) {
        std::lock_guard<std::mutex> l(inbox_.mutex);
        inbox_.touches.emplace_back(info.source_timestamp.to_ns(), t);
        inbox_.notify();
      });
  auto control = participant_.make_reader(
      topics::kSimControl, [this](const tmsg::SimControl_& c, const auto& info) {
        std::lock_guard<std::mutex> l(inbox_.mutex);
        inbox_.controls.emplace_back(info.source_timestamp.to_ns(), c);
        inbox_.notify();
      });
  if (!touch) return std::unexpected(touch.error());
  if (!control) return std::unexpected(control.error());
  touch_reader_ = std::move(*touch);
  control_reader_ = std::move(*control);

  const auto& d = world_.description();
  epoch_ =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  diagnostics_->set_value("robot", d.name());
  diagnostics_->set_value("motors", std::to_string(d.motor_count()));
  diagnostics_->set_value("sensors", std::to_string(d.sensor_count()));
  diagnostics_->set_value("role", board_ ? "board" : "bus");
  diagnostics_->set_value("held", "no");
  if (board_) diagnostics_->set_value("board_transport", board_->transport_text());
  return {};
}

// The sim on the bus: sensor topics out, joint_command in.
Result<void> Simulator::start_topics() {
  const auto& d = world_.description();
  auto sensors = robot_io::SensorWriters::create(participant_, d);
  if (!sensors) return std::unexpected(sensors.error());
  sensors_ = std::move(*sensors);
  auto description =
      robot_io::DescriptionWriters::create(participant_, d, dds::to_seconds(dds::stamp_now()));
  if (!description) return std::unexpected(description.error());
  description_ = std::move(*description);
  joints_ = robot_io::joint_table(d);
  joint_samples_.resize(d.motor_count());
  auto truth = participant_.make_writer(topics::kSimCogTruth);
  if (!truth) return std::unexpected(truth.error());
  truth_writer_ = std::move(*truth);

  auto cmd = participant_.make_reader(topics::kJointCommand,
                                      [this](const tmsg::JointCommand_& c, const auto& info) {
                                        const std::int64_t at = info.source_timestamp.to_ns();
                                        std::lock_guard<std::mutex> l(inbox_.mutex);
                                        if (at < inbox_.command_stamp_ns) return;  // superseded
                                        inbox_.command_stamp_ns = at;
                                        inbox_.command = c;
                                        inbox_.notify();
                                      });
  if (!cmd) return std::unexpected(cmd.error());
  command_reader_ = std::move(*cmd);
  return {};
}

void Simulator::run(bool lockstep) {
  paused_ = lockstep;
  const auto dt = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(world_.options().step));
  auto next = Clock::now();
  auto last_idle_publish = Clock::now() - std::chrono::seconds(1);
  auto rtf_t0 = Clock::now();
  double rtf_sim0 = world_.time();
  publish_all();
  while (!dds::ShutdownSignal::requested()) {
    drain_inbox();
    if (!world_.diverged().empty()) {
      // The physics diverged: nothing more is stepped or published (it would be NaN) until a
      // reset; diagnostics say so at the error level.
      pending_steps_ = 0;
      report();
      std::unique_lock<std::mutex> l(inbox_.mutex);
      inbox_.wake.wait_for(l, std::chrono::milliseconds(20),
                           [this] { return !inbox_.controls.empty(); });
      next = Clock::now();
      continue;
    }
    if (paused_ && pending_steps_ == 0) {
      // Paused: keep reporting the (unchanging) state so late or lossy readers still see it.
      if (Clock::now() - last_idle_publish >= std::chrono::milliseconds(100)) {
        publish_all();
        last_idle_publish = Clock::now();
      }
      report();
      if (board_ != nullptr) {
        wait_board(std::chrono::milliseconds(20));
      } else {
        std::unique_lock<std::mutex> l(inbox_.mutex);
        inbox_.wake.wait_for(l, std::chrono::milliseconds(20), [this] {
          return inbox_.command || !inbox_.touches.empty() || !inbox_.controls.empty();
        });
      }
      next = Clock::now();
      continue;
    }
    if (interpolator_.moving(world_.time())) follow_interpolation();
    world_.step();
    publish_due();
    if (pending_steps_ > 0 && --pending_steps_ == 0) {
      publish_all();  // a STEP batch ends with every topic at its final instant
      last_idle_publish = Clock::now();
    }
    if (!paused_) {
      // Paced to the wall clock; if far behind (machine busy), drop the debt instead of racing.
      next += dt;
      auto now = Clock::now();
      if (next > now) {
        std::this_thread::sleep_until(next);
      } else if (now - next > std::chrono::milliseconds(100)) {
        next = now;
        ++overruns_;
      }
    }
    if (world_.steps() % 1000 == 0) {
      auto now = Clock::now();
      double wall = std::chrono::duration<double>(now - rtf_t0).count();
      if (wall > 0) rtf_ = (world_.time() - rtf_sim0) / wall;
      rtf_t0 = now;
      rtf_sim0 = world_.time();
      if (!paused_) say_lateness();
      report();
    }
  }
}

// Below real time every hold, timeout and motion counted in simulated time stretches in wall
// time: said once when it falls behind and once when it is back (hysteresis), not every second.
void Simulator::say_lateness() {
  constexpr double kBehind = 0.9;
  constexpr double kCaughtUp = 0.95;
  if (!behind_ && rtf_ > 0.0 && rtf_ < kBehind) {
    behind_ = true;
    std::fprintf(stderr,
                 "tbt-sim: running at %.2fx real time (a busy machine, or physics too fine for "
                 "it): touches' holds, playback and stamps stretch in wall time\n",
                 rtf_);
  } else if (behind_ && rtf_ >= kCaughtUp) {
    behind_ = false;
    std::fprintf(stderr, "tbt-sim: back at real time (%.2fx)\n", rtf_);
  }
}

// Board mode, paused: sleep until a frame, a DDS event or the timeout.
void Simulator::wait_board(std::chrono::milliseconds timeout) {
  pollfd fds[2] = {{board_->fd(), POLLIN, 0}, {inbox_.wake_fd, POLLIN, 0}};
  ::poll(fds, 2, static_cast<int>(timeout.count()));
  std::uint64_t n = 0;
  [[maybe_unused]] auto r = ::read(inbox_.wake_fd, &n, sizeof(n));
}

void Simulator::drain_inbox() {
  std::optional<tmsg::JointCommand_> command;
  std::int64_t command_at = 0;
  std::vector<std::pair<std::int64_t, tmsg::TouchStimulus_>> touches;
  std::deque<std::pair<std::int64_t, tmsg::SimControl_>> controls;
  {
    std::lock_guard<std::mutex> l(inbox_.mutex);
    controls.swap(inbox_.controls);
  }
  if (!controls.empty()) {
    // A client's "command (acknowledged), then STEP" must be applied in that order, but the
    // acknowledgement can precede the command reader's listener: take what the readers hold
    // before the controls are applied (each reader's callback fills the inbox).
    if (command_reader_) command_reader_->take_pending();
    if (touch_reader_) touch_reader_->take_pending();
  }
  {
    std::lock_guard<std::mutex> l(inbox_.mutex);
    command.swap(inbox_.command);
    command_at = inbox_.command_stamp_ns;
    touches.swap(inbox_.touches);
  }
  if (board_ != nullptr) {
    // After taking the controls: frames sent before a STEP was written are in the socket by
    // now (the bridge sends a command before acknowledging it on DDS), so a lock-stepped test's
    // "command, then step" is applied in that order.
    const auto now = Clock::now();
    board_->poll(now);
    board_->tick(now);
    if (board_->take_changed()) report(true);
  }
  // In the order they were written: a client's "reset (acknowledged), then command" must not
  // have its command undone by the reset when both wait here (the acknowledgement comes before
  // this loop takes them). Equal times keep the command, then the touches, then the controls.
  std::size_t t = 0, k = 0;
  bool commanded = !command;
  while (!commanded || t < touches.size() || k < controls.size()) {
    const std::int64_t next_control =
        k < controls.size() ? controls[k].first : std::numeric_limits<std::int64_t>::max();
    if (!commanded && command_at <= next_control &&
        (t >= touches.size() || command_at <= touches[t].first)) {
      apply_command(*command);
      commanded = true;
    } else if (t < touches.size() && touches[t].first <= next_control) {
      apply_touch(touches[t++].second);
    } else {
      apply_control(controls[k++].second);
    }
  }
}

void Simulator::reject(const std::string& what) {
  ++rejected_;
  if (!options_.quiet) std::fprintf(stderr, "tbt-sim: rejected %s\n", what.c_str());
  diagnostics_->set_value("rejected", std::to_string(rejected_));
  diagnostics_->set_value("last_rejected", what);
}

// Checked whole by the robot side's one set of rules (robot_io), then applied; the limits are
// the world's (set_target clamps).
void Simulator::apply_command(const tmsg::JointCommand_& c) {
  if (auto ok = robot_io::parse_command_into(c, joints_, parsed_); !ok) {
    return reject(ok.error().message);
  }
  if (options_.interpolate) interpolator_.accept(parsed_, world_.time());
  for (const auto& j : parsed_.joints) {
    world_.set_mode(j.motor, j.mode);
    if (j.mode == JointMode::kPosition) {
      command_speed_[j.motor] = j.max_velocity;
      world_.set_target(
          j.motor, options_.interpolate ? interpolator_.target(j.motor, world_.time()) : j.position,
          j.max_velocity);
    }
  }
  ++commands_;
}

void Simulator::follow_interpolation() {
  const double now = world_.time();
  for (std::size_t m = 0; m < command_speed_.size(); ++m) {
    if (interpolator_.commanded(m))
      world_.set_target(m, interpolator_.target(m, now), command_speed_[m]);
  }
}

void Simulator::apply_touch(const tmsg::TouchStimulus_& t) {
  const auto& d = world_.description();
  if (t.sensor_id() >= 0) {
    if (t.sensor_id() >= static_cast<int>(d.sensor_count()))
      return reject("sim/touch: no sensor " + std::to_string(t.sensor_id()));
    const auto& s = d.sensors()[static_cast<std::size_t>(t.sensor_id())];
    if (t.force() == 0.0) return lift_touch(s.link, s.centre);
    const Touch touch{s.link, s.centre, s.normal, t.force(), t.duration()};
    if (auto why = world_.check_touch(touch); !why.empty())
      return reject("sim/touch: sensor " + std::to_string(t.sensor_id()) + ": " + why);
    (void)world_.add_touch(touch);
    ++touches_;
    return;
  }
  auto link = d.link_index(t.link());
  if (!link) return reject("sim/touch: unknown link '" + t.link() + "'");
  Eigen::Vector3d p(t.point().x(), t.point().y(), t.point().z());
  if (t.force() == 0.0) return lift_touch(*link, p);
  // The surface normal there: that of the nearest patch of the link, else away from its COM.
  Eigen::Vector3d normal = p - d.links()[*link].inertial.com;
  double best = 1e9;
  for (const auto& s : d.sensors()) {
    if (s.link != *link) continue;
    double dist = (s.centre - p).norm();
    if (dist < best) {
      best = dist;
      normal = s.normal;
    }
  }
  if (normal.norm() < 1e-9) normal = Eigen::Vector3d::UnitZ();
  const Touch touch{*link, p, normal, t.force(), t.duration()};
  if (auto why = world_.check_touch(touch); !why.empty())
    return reject("sim/touch: link '" + t.link() + "': " + why);
  (void)world_.add_touch(touch);
  ++touches_;
}

// A stimulus of force 0 lifts the finger pressing there; one that ended already (its duration ran
// out before the lift came) is no error.
void Simulator::lift_touch(int link, const Eigen::Vector3d& point) {
  if (world_.lift_touch(link, point)) ++lifts_;
}

void Simulator::apply_control(const tmsg::SimControl_& c) {
  switch (c.command()) {
    case tbt_msgs::msg::SIM_PAUSE:
      paused_ = true;
      pending_steps_ = 0;
      break;
    case tbt_msgs::msg::SIM_RESUME:
      paused_ = false;
      pending_steps_ = 0;
      break;
    case tbt_msgs::msg::SIM_STEP:
      // One request is at most kMaxStepsPerRequest; a peer asking for 4e9 would keep the
      // simulator busy for days with nothing published in between.
      if (c.steps() > kMaxStepsPerRequest ||
          pending_steps_ + c.steps() > 10 * kMaxStepsPerRequest) {
        reject("sim/control: step refused: " + std::to_string(c.steps()) + " steps (at most " +
               std::to_string(kMaxStepsPerRequest) + " a request, " +
               std::to_string(10 * kMaxStepsPerRequest) + " pending)");
        break;
      }
      paused_ = true;
      pending_steps_ += c.steps();
      if (c.steps() == 0) publish_all();
      break;
    case tbt_msgs::msg::SIM_RESET: {
      const auto& q = c.base_orientation();
      std::optional<Eigen::Isometry3d> base;
      const bool any_orientation = q.x() != 0 || q.y() != 0 || q.z() != 0 || q.w() != 0;
      const auto& p = c.base_position();
      if (any_orientation || p.x() != 0 || p.y() != 0 || p.z() != 0) {
        Eigen::Isometry3d b = world_.standing_base();
        if (any_orientation) {
          // A quaternion far from unit length is a wrong value, not one to normalise.
          const Eigen::Quaterniond r(q.w(), q.x(), q.y(), q.z());
          if (!(std::abs(r.norm() - 1.0) < 0.01)) {
            reject("sim/control: reset refused: the base orientation is not a unit quaternion");
            break;
          }
          b.linear() = r.normalized().toRotationMatrix();
        }
        if (p.x() != 0 || p.y() != 0 || p.z() != 0)
          b.translation() = Eigen::Vector3d(p.x(), p.y(), p.z());
        base = b;
      }
      if (auto why = world_.check_reset({}, base); !why.empty()) {
        reject("sim/control: reset refused: " + why);
        break;
      }
      world_.reset({}, base);
      interpolator_.reset();  // the reset posture holds until the next command
      publish_all();
      break;
    }
    case tbt_msgs::msg::SIM_HOLD:
    case tbt_msgs::msg::SIM_RELEASE: {
      const bool hold = c.command() == tbt_msgs::msg::SIM_HOLD;
      world_.hold(hold);
      diagnostics_->set_value("held", hold ? "yes" : "no");
      if (!options_.quiet) {
        std::fprintf(stderr, "tbt-sim: %s\n",
                     hold ? "holding the trunk (a steady hand)" : "trunk let go");
      }
      break;
    }
    default:
      reject("sim/control: unknown command " + std::to_string(c.command()));
  }
}

void Simulator::publish_due() {
  const auto s = world_.steps();
  if (board_ != nullptr) {
    if (board_every_ && s % board_every_ == 0) board_->send_state();
    return;
  }
  if (joint_every_ && s % joint_every_ == 0) publish_joints();
  if (imu_every_ && s % imu_every_ == 0) publish_imu();
  if (tactile_every_ && s % tactile_every_ == 0) publish_tactile();
}

void Simulator::publish_all() {
  if (board_ != nullptr) {
    board_->send_state();
    return;
  }
  publish_joints();
  publish_imu();
  publish_tactile();
}

void Simulator::publish_joints() {
  for (std::size_t k = 0; k < joint_samples_.size(); ++k) {
    joint_samples_[k] = {world_.joint_position(k), world_.joint_velocity(k),
                         world_.joint_effort(k)};
  }
  sensors_->write_joints(stamp(), joint_samples_);
  publish_truth();
}

// What the estimators are checked against: Bullet's centre of mass and its velocity, the
// support from the bodies' corners on the floor (z = 0), judged by the estimator's own rules.
void Simulator::publish_truth() {
  const auto& d = world_.description();
  truth_poses_.resize(d.links().size());
  for (std::size_t l = 0; l < truth_poses_.size(); ++l) {
    truth_poses_[l] = world_.link_pose(static_cast<int>(l));
  }
  state::box_corners(d, truth_poses_, truth_corners_);
  const state::CogEstimatorOptions rules;
  const double lowest = state::support_polygon(truth_corners_, rules.support_band, truth_.support);
  truth_.contact = lowest <= rules.support_band;  // the floor is at z = 0
  state::footprint(truth_corners_, lowest, rules.support_band, truth_.footprint);
  if (!truth_.contact) {
    truth_.support.clear();
    truth_.footprint.clear();
  }
  truth_.position = world_.centre_of_mass();
  truth_.velocity = world_.centre_of_mass_velocity();
  state::assess_support(rules, truth_);
  robot_io::to_message(truth_, stamp(), robot_io::kWorldFrame, truth_sample_);
  truth_writer_->write(truth_sample_);
}

void Simulator::publish_imu() {
  const auto& r = world_.imu();
  robot_io::ImuSample s;
  s.orientation = {r.orientation.x(), r.orientation.y(), r.orientation.z(), r.orientation.w()};
  s.angular_velocity = {r.angular_velocity.x(), r.angular_velocity.y(), r.angular_velocity.z()};
  s.linear_acceleration = {r.linear_acceleration.x(), r.linear_acceleration.y(),
                           r.linear_acceleration.z()};
  sensors_->write_imu(stamp(), s);
}

void Simulator::publish_tactile() {
  world_.update_skin();
  sensors_->write_tactile(stamp(), ++tactile_seq_, world_.skin());
}

void Simulator::report(bool now) {
  if (board_ != nullptr) {
    const auto& c = board_->counters();
    const auto t = board_->transport_stats();
    diagnostics_->set_value("board_mode", board_->mode_name());
    diagnostics_->set_value("board_host", board_->connected() ? "connected" : "waiting");
    diagnostics_->set_value("joint_modes", board_->joint_modes());
    diagnostics_->set_value("board_commands", std::to_string(board_->commands_applied()));
    diagnostics_->set_value("board_commands_ignored", std::to_string(board_->commands_ignored()));
    diagnostics_->set_value("board_states_sent", std::to_string(board_->states_sent()));
    diagnostics_->set_value("board_saturated", std::to_string(board_->saturated_fields()));
    diagnostics_->set_value("board_rx_rejected", std::to_string(c.total_rejected()));
    diagnostics_->set_value("board_frames_in", std::to_string(t.frames_received));
    diagnostics_->set_value("board_frames_out", std::to_string(t.frames_sent));
    diagnostics_->set_value("board_frames_dropped", std::to_string(t.frames_dropped));
    diagnostics_->set_value("board_datagrams_malformed", std::to_string(t.datagrams_malformed));
    diagnostics_->set_value("board_datagrams_replayed", std::to_string(t.datagrams_replayed));
    diagnostics_->set_value("board_datagrams_wrong_version",
                            std::to_string(t.datagrams_wrong_version));
    diagnostics_->set_value("board_peer_sessions", std::to_string(t.peer_sessions));
  }
  // A fallen robot explains a session where touches stop working (a press at shoulder height
  // can topple it): the trunk tilted beyond 45 degrees (the IMU) with the body, not the feet, on
  // the floor. The tilt alone called a bow fallen: the trunk tilts past 45 degrees with the waist
  // and hips bent, balanced on the feet.
  if (world_.diverged() != diverged_) {
    diverged_ = world_.diverged();
    if (!diverged_.empty()) {
      std::fprintf(stderr, "tbt-sim: the physics diverged (%s); a reset brings it back\n",
                   diverged_.c_str());
    }
    fallen_ = false;  // said again from the state after the reset
    diagnostics_->set(diverged_.empty() ? tbt_msgs::msg::DIAG_OK : tbt_msgs::msg::DIAG_ERROR,
                      diverged_.empty() ? std::string()
                                        : "the physics diverged (" + diverged_ +
                                              "): nothing is published until a reset");
    now = true;
  }
  diagnostics_->set_value("physics", diverged_.empty() ? "ok" : "diverged");
  if (!diverged_.empty()) {
    diagnostics_->set_value("mode", "diverged");
    if (now) {
      diagnostics_->publish();
    } else {
      diagnostics_->publish_if_due();
    }
    return;
  }
  const Eigen::Vector3d up = world_.imu().orientation * Eigen::Vector3d::UnitZ();
  const double tilt = std::acos(std::clamp(up.z(), -1.0, 1.0)) * 180.0 / M_PI;
  const World::Clearance clearance = world_.body_clearance();
  const bool fallen = tilt > kFallenTiltDeg && clearance.height < kFallenClearance;
  char text[32];
  std::snprintf(text, sizeof text, "%.1f", tilt);
  diagnostics_->set_value("tilt_deg", text);
  diagnostics_->set_value("fallen", fallen ? "yes" : "no");
  if (fallen != fallen_) {
    fallen_ = fallen;
    // A fall has a link on the floor (its clearance is below kFallenClearance).
    const std::string why =
        std::string("trunk tilted ") + text + " deg" +
        (fallen ? ", " + world_.description().links()[clearance.link].name + " on the floor" : "");
    diagnostics_->set(fallen ? tbt_msgs::msg::DIAG_WARN : tbt_msgs::msg::DIAG_OK,
                      fallen ? "the robot has fallen (" + why + ")" : std::string());
    if (fallen || !options_.quiet) {
      std::fprintf(stderr, "tbt-sim: %s (%s)\n",
                   fallen ? "the robot has fallen" : "the robot is up again", why.c_str());
    }
  }
  diagnostics_->set_value("mode", paused_ ? "paused" : "running");
  diagnostics_->set_value("sim_time", std::to_string(world_.time()));
  diagnostics_->set_value("steps", std::to_string(world_.steps()));
  // Empty until measured (the first 1000 running steps), so no reader takes 0 for "stalled".
  diagnostics_->set_value("real_time_factor", rtf_ > 0.0 ? std::to_string(rtf_) : std::string());
  diagnostics_->set_value("overruns", std::to_string(overruns_));
  diagnostics_->set_value("commands", std::to_string(commands_));
  diagnostics_->set_value("commands_interpolated", std::to_string(interpolator_.segments()));
  diagnostics_->set_value("touches", std::to_string(touches_));
  diagnostics_->set_value("touches_lifted", std::to_string(lifts_));
  if (now) {
    diagnostics_->publish();
  } else {
    diagnostics_->publish_if_due();
  }
}

}  // namespace tbt::sim

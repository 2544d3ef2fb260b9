#include "bridge.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "tbt/bridge/joint_mode.hpp"
#include "tbt/can/codec.hpp"
#include "tbt/can/udp_datagram.hpp"
#include "tbt/dds/shutdown.hpp"
#include "tbt/dds/time.hpp"
#include "tbt/robot_io/description_topics.hpp"

namespace tbt::bridge {

namespace {

namespace tmsg = tbt_msgs::msg::dds_;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

constexpr auto kHelloPeriod = milliseconds(100);
constexpr auto kHelloPeriodLost = milliseconds(500);
constexpr auto kHeartbeatPeriod = milliseconds(100);
constexpr auto kCompliancePeriod = milliseconds(100);
constexpr auto kEstopPeriod = milliseconds(100);
// A board HELLO this soon after ours is its answer; later, with the link up, it rebooted.
constexpr auto kHelloAnswerWindow = milliseconds(500);
constexpr int kReleaseRepeats = 10;

// The largest magnitude a signed field of `bits` bits at `lsb` carries (its most negative code is
// reserved, so the range is symmetric).
constexpr double signed_range(unsigned bits, double lsb) {
  return static_cast<double>((1u << (bits - 1)) - 1u) * lsb;
}
constexpr double kMaxWirePosition =
    signed_range(can::field::kPositionBits, can::field::kPositionLsb);
constexpr double kMaxWireSpeed =
    static_cast<double>((1u << can::field::kMaxSpeedBits) - 1u) * can::field::kMaxSpeedLsb;

std::string layout_text(const can::Layout& l) {
  return std::string(l.mode == can::BusMode::kFd ? "fd" : "classic") + ", " +
         std::to_string(l.servo_count) + " servos, " + std::to_string(l.sensor_count) + " sensors";
}

}  // namespace

SafetyConfig safety_config(const robot::Description& robot, const BridgeOptions& options) {
  SafetyConfig c;
  for (std::size_t m = 0; m < robot.motor_count(); ++m) {
    const auto& j = robot.motor_joint(m);
    JointLimit l;
    // A continuous joint has infinite limits; the wire carries +-3.2764 rad.
    l.lower = std::max(j.lower, -kMaxWirePosition);
    l.upper = std::min(j.upper, kMaxWirePosition);
    l.max_speed = std::min(j.max_velocity, kMaxWireSpeed);
    if (options.max_speed > 0.0) l.max_speed = std::min(l.max_speed, options.max_speed);
    c.limits.push_back(l);
  }
  c.hold_timeout = options.hold_timeout;
  c.release_timeout = options.release_timeout;
  c.release_mode = options.on_timeout;
  return c;
}

Result<std::unique_ptr<Bridge>> Bridge::create(const BridgeOptions& options,
                                               const robot::Description& robot,
                                               std::unique_ptr<can::Transport> transport,
                                               dds::Participant& participant) {
  if (robot.motor_count() == 0 || robot.motor_count() > can::kMaxServos ||
      robot.sensor_count() > can::kMaxSensors) {
    return make_error("robot '" + robot.name() + "' has " + std::to_string(robot.motor_count()) +
                      " motors and " + std::to_string(robot.sensor_count()) +
                      " sensors; the protocol carries 1.." + std::to_string(can::kMaxServos) +
                      " and 0.." + std::to_string(can::kMaxSensors));
  }
  std::unique_ptr<Bridge> b(
      new Bridge(options, robot, std::move(transport), participant, safety_config(robot, options)));
  if (auto r = b->start(); !r) return std::unexpected(r.error());
  return b;
}

Bridge::Bridge(const BridgeOptions& options, const robot::Description& robot,
               std::unique_ptr<can::Transport> transport, dds::Participant& participant,
               SafetyConfig safety)
    : options_(options),
      robot_(robot),
      transport_(std::move(transport)),
      participant_(participant),
      layout_{transport_->fd_enabled() ? can::BusMode::kFd : can::BusMode::kClassic,
              static_cast<std::uint8_t>(robot.motor_count()),
              static_cast<std::uint8_t>(robot.sensor_count())},
      servos_(robot.motor_count()),
      sensors_(robot.sensor_count()),
      decoder_(can::Role::kHost, layout_),
      safety_(std::move(safety)),
      interpolator_(robot.motor_count()) {
  // The bus has a budget (PROTOCOL.md: <= 50 Hz classic, <= 200 Hz FD); UDP has no bus.
  double rate = options_.command_rate;
  if (rate < 0.0) rate = transport_->is_bus() ? (layout_.mode == can::BusMode::kFd ? 200 : 50) : 0;
  if (rate > 0.0) {
    command_period_ =
        std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / rate));
  }
  options_.command_rate = rate;
}

Bridge::~Bridge() {
  // Readers first: their callbacks use everything else.
  command_reader_.reset();
  estop_reader_.reset();
}

Result<void> Bridge::start() {
  auto sensors = robot_io::SensorWriters::create(participant_, robot_);
  if (!sensors) return std::unexpected(sensors.error());
  sensor_writers_ = std::move(*sensors);
  auto description =
      robot_io::DescriptionWriters::create(participant_, robot_, dds::to_seconds(dds::stamp_now()));
  if (!description) return std::unexpected(description.error());
  description_writers_ = std::move(*description);
  auto pedal = participant_.make_writer(topics::kPedal);
  if (!pedal) return std::unexpected(pedal.error());
  pedal_writer_ = std::move(*pedal);
  auto diag = dds::DiagnosticsPublisher::create(participant_, "tbt-bridge", {dds::role::kRobot});
  if (!diag) return std::unexpected(diag.error());
  diagnostics_ = std::move(*diag);
  joints_ = robot_io::joint_table(robot_);
  started_at_ = Clock::now();

  auto cmd = participant_.make_reader(
      topics::kJointCommand, [this](const tmsg::JointCommand_& c, const auto&) { on_command(c); });
  if (!cmd) return std::unexpected(cmd.error());
  command_reader_ = std::move(*cmd);
  auto stop = participant_.make_reader(kEstopTopic,
                                       [this](const tmsg::Pedal_& p, const auto&) { on_estop(p); });
  if (!stop) return std::unexpected(stop.error());
  estop_reader_ = std::move(*stop);
  return {};
}

// ---- the middleware's threads ------------------------------------------------------------------

void Bridge::on_command(const tmsg::JointCommand_& c) {
  std::lock_guard<std::mutex> lock(mutex_);
  ++commands_in_;
  // Checked whole before anything is applied, by the robot side's one set of rules (robot_io,
  // as tbt-sim does); the limits are Safety's.
  if (auto ok = robot_io::parse_command_into(c, joints_, parsed_); !ok) {
    ++commands_rejected_;
    last_rejected_ = ok.error().message;
    diagnostics_dirty_ = true;
    if (!options_.quiet) std::fprintf(stderr, "tbt-bridge: rejected %s\n", last_rejected_.c_str());
    return;
  }
  CommandRequest request;
  for (const auto& j : parsed_.joints) {
    request.named[j.motor] = true;
    request.position[j.motor] = j.position;
    request.max_speed[j.motor] = j.max_velocity;
    request.mode[j.motor] = to_can(j.mode);
  }
  if (interpolating()) {
    // Where the line between the last command and this one starts; periodic() moves along it.
    const double t = std::chrono::duration<double>(Clock::now() - started_at_).count();
    interpolator_.accept(parsed_, t);
    interpolation_open_ = interpolator_.moving(t);
    for (const auto& j : parsed_.joints) {
      if (interpolator_.commanded(j.motor))
        request.position[j.motor] = interpolator_.target(j.motor, t);
    }
    interpolated_request_ = request;
  }
  if (!link_up_locked()) {
    ++commands_refused_link_;  // nothing to command; and nothing stale is kept for later
    return;
  }
  if (board_estop_ && release_repeats_ == 0) {
    // Stopped on the board's side (its button, or a stop latched before this bridge started), and
    // not in the moment after our own release: the board would ignore it; refusing it here keeps
    // it from being followed after a release.
    ++commands_refused_board_estop_;
    return;
  }
  const Phase before = safety_.phase();
  Refusal why = Refusal::kNone;
  const Output out = safety_.command(request, measured_, robot_time_, &why);
  if (why != Refusal::kNone) {  // nothing to move along after a refusal
    interpolator_.reset();
    interpolation_open_ = false;
  }
  if (safety_.phase() != before) diagnostics_dirty_ = true;
  apply_locked(out, Clock::now());
}

bool Bridge::interpolating() const {
  return options_.interpolate && command_period_ <= std::chrono::milliseconds(10);
}

// A command slot while a playback segment runs: the targets where the line is now, through the
// same Safety as any command (limits, speeds, the emergency stop).
void Bridge::interpolate_locked(Clock::time_point now) {
  const double t = std::chrono::duration<double>(now - started_at_).count();
  // Until the segment's end has gone out: its last slot may come before the line's end.
  if (!interpolation_open_ || estop_latched_ || board_estop_ || !link_up_locked()) return;
  if (command_period_ != Clock::duration::zero() && now - last_command_sent_ < command_period_)
    return;
  CommandRequest r = interpolated_request_;
  for (std::size_t m = 0; m < servos_; ++m) {
    if (r.named[m] && interpolator_.commanded(m)) r.position[m] = interpolator_.target(m, t);
  }
  Refusal why = Refusal::kNone;
  const Output out = safety_.command(r, measured_, robot_time_, &why);
  if (why != Refusal::kNone) {
    interpolator_.reset();
    interpolation_open_ = false;
    return;
  }
  ++commands_interpolated_;
  if (!interpolator_.moving(t)) interpolation_open_ = false;  // the end is out
  apply_locked(out, now);
}

void Bridge::on_estop(const tmsg::Pedal_& p) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (p.pressed()) {
    estop_source_ =
        p.source() == "operator" ? can::EstopSource::kOperator : can::EstopSource::kHost;
    estop_latched_ = true;
    release_repeats_ = 0;
    command_pending_ = false;  // a deferred command must not go out after the stop
    interpolator_.reset();     // nor a point on the line the stop interrupted
    interpolation_open_ = false;
    safety_.estop();
    send_estop_locked(can::EstopAction::kStop);
    if (!options_.quiet)
      std::fprintf(stderr, "tbt-bridge: EMERGENCY STOP (%s)\n", p.source().c_str());
  } else if (estop_latched_ || board_estop_) {
    // Also a stop this bridge did not latch: one from before it (re)started, which the board
    // keeps until a keyed RELEASE.
    estop_latched_ = false;
    send_estop_locked(can::EstopAction::kRelease);
    release_repeats_ = kReleaseRepeats;
    // Hold what the board measures now; only a fresh command moves it again.
    const std::span<const double> posture = (have_measured_ && link_up_locked())
                                                ? std::span<const double>(measured_.data(), servos_)
                                                : std::span<const double>();
    const Output out = safety_.release(posture, robot_time_);
    if (!safety_.started()) need_start_ = true;
    disarmed_by_release_ = out.command;
    apply_locked(out, Clock::now());
    if (!options_.quiet) std::fprintf(stderr, "tbt-bridge: re-enabled (%s)\n", p.source().c_str());
  }
  diagnostics_dirty_ = true;
}

// ---- sending (mutex_ held)
// -----------------------------------------------------------------------

void Bridge::send_locked(const can::Frame& frame) {
  transport_->send(frame);
}

void Bridge::send_batch_locked(const can::FrameBatch& batch) {
  transport_->send(std::span<const can::Frame>(batch.frames.data(), batch.size));
}

void Bridge::send_hello_locked(Clock::time_point now) {
  can::Frame f;
  can::Hello h{can::Role::kHost, can::kProtocolVersion, layout_,
               static_cast<std::uint16_t>(options_.state_rate_hz)};
  if (can::make_hello(h, f) == can::Status::kOk) send_locked(f);
  last_hello_sent_ = now;
}

void Bridge::send_command_locked(Clock::time_point now) {
  can::FrameBatch batch;
  // Strict: the targets are clamped already; anything unrepresentable is a bug, never sent.
  if (can::encode_joint_command(layout_, safety_.targets(), command_cycle_++, batch) !=
      can::Status::kOk) {
    ++encode_errors_;
    return;
  }
  send_batch_locked(batch);
  ++commands_sent_;
  command_pending_ = false;
  last_command_sent_ = now;
}

void Bridge::send_compliance_locked() {
  can::ComplianceCommand c;
  c.seq = compliance_seq_;
  c.modes = safety_.modes();
  can::Frame f;
  if (can::make_compliance(layout_, c, f) != can::Status::kOk) {
    ++encode_errors_;
    return;
  }
  send_locked(f);
  ++compliance_sent_;
  last_compliance_sent_ = Clock::now();
}

void Bridge::send_estop_locked(can::EstopAction action) {
  can::EmergencyStop s{action, estop_source_,
                       action == can::EstopAction::kRelease ? can::kReleaseKey : std::uint16_t{0}};
  can::Frame f;
  if (can::make_emergency_stop(s, f) != can::Status::kOk) return;
  send_locked(f);
  ++estop_frames_sent_;
  last_estop_sent_ = Clock::now();
}

void Bridge::apply_locked(const Output& out, Clock::time_point now) {
  // Modes first: a joint that turns stiff holds where it is, then takes its new target.
  if (out.compliance) {
    ++compliance_seq_;
    send_compliance_locked();
  }
  if (out.command) {
    if (command_period_ == Clock::duration::zero() || now - last_command_sent_ >= command_period_) {
      send_command_locked(now);
    } else {
      // Coalesced: the latest targets go out when the bus's command slot comes.
      if (command_pending_) ++commands_coalesced_;
      command_pending_ = true;
    }
  }
}

void Bridge::session_reset_locked(const char* why) {
  confirmed_ = false;
  need_start_ = true;
  have_board_time_ = false;
  have_uptime_ = false;
  diagnostics_dirty_ = true;
  if (!options_.quiet) std::fprintf(stderr, "tbt-bridge: %s; handshaking again\n", why);
}

// ---- run()'s thread
// ------------------------------------------------------------------------------

void Bridge::run() {
  auto last_periodic = Clock::now() - std::chrono::seconds(1);
  bool reported_error = false;
  while (!dds::ShutdownSignal::requested()) {
    can::Frame frame;
    const can::IoStatus s = transport_->receive(frame, milliseconds(5));
    const auto now = Clock::now();
    if (s == can::IoStatus::kOk) {
      handle(frame, now);
    } else if (s == can::IoStatus::kError) {
      if (!reported_error && !options_.quiet) {
        std::fprintf(stderr, "tbt-bridge: receive failed: %s\n",
                     std::strerror(transport_->last_errno()));
      }
      reported_error = true;
      dds::ShutdownSignal::wait_for(milliseconds(10));
    }
    if (now - last_periodic >= milliseconds(5)) {
      periodic(now);
      last_periodic = now;
    }
  }
}

void Bridge::handle(const can::Frame& frame, Clock::time_point now) {
  const can::Event e = decoder_.feed(frame);
  if (e.status != can::Status::kOk) {
    if (frame.id == can::ids::kHelloBoard && e.status == can::Status::kVersionMismatch) {
      // Say what the board speaks: another version, or another robot or bus mode.
      // The codec refuses to read past another version's magic and version bytes; for the
      // message, the raw bytes say enough.
      std::string text = "the board's HELLO is not TbT protocol v" +
                         std::to_string(can::kProtocolVersion) + " (magic " +
                         std::to_string(frame.data[0]) + " " + std::to_string(frame.data[1]) + ")";
      if (frame.len >= 7 && frame.data[0] == can::kHelloMagic0 &&
          frame.data[1] == can::kHelloMagic1) {
        const can::Layout theirs{frame.data[4] == 1 ? can::BusMode::kFd : can::BusMode::kClassic,
                                 frame.data[5], frame.data[6]};
        text = "the board speaks protocol v" + std::to_string(frame.data[2]) + " (" +
               layout_text(theirs) + "); this bridge speaks v" +
               std::to_string(can::kProtocolVersion) + " (" + layout_text(layout_) + ")";
      }
      std::lock_guard<std::mutex> lock(mutex_);
      if (!mismatch_ && !options_.quiet) std::fprintf(stderr, "tbt-bridge: %s\n", text.c_str());
      mismatch_ = true;
      mismatch_text_ = text;
      confirmed_ = false;
      diagnostics_dirty_ = true;
    }
    return;
  }
  switch (e.ready) {
    case can::Message::kHello: {
      std::lock_guard<std::mutex> lock(mutex_);
      mismatch_ = false;
      if (confirmed_ && now - last_hello_sent_ > kHelloAnswerWindow) {
        session_reset_locked("the board restarted (HELLO)");
      }
      diagnostics_dirty_ = true;
      break;
    }
    case can::Message::kHeartbeat: {
      const can::Heartbeat& hb = decoder_.heartbeat();
      std::lock_guard<std::mutex> lock(mutex_);
      if (confirmed_ && have_uptime_ && hb.uptime_ms < last_uptime_ms_) {
        session_reset_locked("the board restarted (its uptime went back)");
      }
      have_uptime_ = true;
      last_uptime_ms_ = hb.uptime_ms;
      last_board_alive_ = now;
      if (lost_) {
        lost_ = false;
        need_start_ = true;  // whatever it did meanwhile, hold what it measures now
        diagnostics_dirty_ = true;
        if (!options_.quiet) std::fprintf(stderr, "tbt-bridge: board back\n");
      }
      if (!confirmed_) {
        confirmed_ = true;
        ever_confirmed_ = true;
        need_start_ = true;
        diagnostics_dirty_ = true;
      }
      break;
    }
    case can::Message::kState:
      on_state(now);
      break;
    case can::Message::kFault: {
      const can::Fault& f = decoder_.fault();
      std::lock_guard<std::mutex> lock(mutex_);
      ++faults_seen_;
      last_fault_ = f;
      const std::uint32_t bit = 1u << static_cast<unsigned>(f.code);
      active_faults_ = f.active ? (active_faults_ | bit) : (active_faults_ & ~bit);
      if (f.code == can::FaultCode::kHeartbeatLost && !f.active) {
        // Our heartbeats were late (a stalled host): the board dropped what we commanded and
        // holds on its own until a new command. Agree with it: hold what it measures, disarmed,
        // and say so with a command, so the board runs our hold rather than its own.
        need_start_ = true;
      }
      diagnostics_dirty_ = true;
      break;
    }
    default:
      break;  // board status: read from the decoder for diagnostics
  }
}

void Bridge::on_state(Clock::time_point now) {
  const can::FullState& s = decoder_.state();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (lost_) {
      ++states_dropped_;  // nothing is published for a board we consider lost
      return;
    }
    if (!confirmed_) {
      confirmed_ = true;
      ever_confirmed_ = true;
      need_start_ = true;
      last_board_alive_ = now;
      diagnostics_dirty_ = true;
    }
    if (!have_board_time_) {
      board_us_ = s.board_time_us;
      const double wall =
          std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch())
              .count();
      stamp_offset_ = wall - static_cast<double>(board_us_) * 1e-6;
      have_board_time_ = true;
    } else {
      board_us_ += static_cast<std::uint32_t>(s.board_time_us - last_board_us_);  // wraps in 71 min
    }
    last_board_us_ = s.board_time_us;
    robot_time_ = static_cast<double>(board_us_) * 1e-6;
    for (std::size_t i = 0; i < servos_; ++i) measured_[i] = s.servos[i].position;
    have_measured_ = true;
    if (board_estop_ && !s.estop_active) {
      release_repeats_ = 0;
      // A stop we did not release ourselves (the board's button, or one from before this bridge
      // started) ended: hold what it measures and wait for a fresh command. After our own
      // release Safety is disarmed already, and a command since must not be undone.
      if (!estop_latched_ && !disarmed_by_release_) need_start_ = true;
      disarmed_by_release_ = false;
    }
    if (board_estop_ != s.estop_active) diagnostics_dirty_ = true;
    board_estop_ = s.estop_active;
    const std::span<const double> posture(measured_.data(), servos_);
    Output out;
    if (need_start_) {
      out = safety_.start(posture, robot_time_);
      need_start_ = false;
      diagnostics_dirty_ = true;
    } else {
      const Phase before = safety_.phase();
      out = safety_.tick(posture, robot_time_);
      if (safety_.phase() != before) diagnostics_dirty_ = true;
    }
    apply_locked(out, now);
  }
  publish_state();
}

void Bridge::publish_state() {
  const can::FullState& s = decoder_.state();
  const double t = stamp_offset_ + static_cast<double>(board_us_) * 1e-6;
  for (std::size_t i = 0; i < servos_; ++i) {
    joint_samples_[i] = {s.servos[i].position, s.servos[i].velocity, s.servos[i].load};
  }
  sensor_writers_->write_joints(t, std::span(joint_samples_.data(), servos_));

  robot_io::ImuSample imu;
  std::copy(std::begin(s.imu.orientation), std::end(s.imu.orientation), imu.orientation.begin());
  std::copy(std::begin(s.imu.angular_velocity), std::end(s.imu.angular_velocity),
            imu.angular_velocity.begin());
  std::copy(std::begin(s.imu.linear_acceleration), std::end(s.imu.linear_acceleration),
            imu.linear_acceleration.begin());
  sensor_writers_->write_imu(t, imu);

  // seq skips the cycles the decoder saw missing, so a subscriber sees the loss as a gap.
  const std::uint64_t missed = decoder_.counters().missed_cycles;
  tactile_seq_ += 1 + (missed - missed_cycles_seen_);
  missed_cycles_seen_ = missed;
  sensor_writers_->write_tactile(t, tactile_seq_, std::span(s.tactile.pressure.data(), sensors_));
  ++states_published_;

  // The pedal is an event source shared with the editor's page: published when it changes (and
  // once if it is pressed at start), never repeated over someone else's.
  const int pressed = s.pedal.pressed ? 1 : 0;
  if (pressed != pedal_known_ && (pedal_known_ >= 0 || pressed == 1)) {
    tmsg::Pedal_ p;
    p.header().stamp(dds::to_stamp(t));
    p.pressed(s.pedal.pressed);
    p.source("board");
    pedal_writer_->write(p);
  }
  pedal_known_ = pressed;
}

void Bridge::periodic(Clock::time_point now) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!confirmed_ || lost_) {
      if (now - last_hello_sent_ >= (lost_ ? kHelloPeriodLost : kHelloPeriod))
        send_hello_locked(now);
    }
    if (decoder_.connected() && now - last_heartbeat_sent_ >= kHeartbeatPeriod) {
      can::Heartbeat hb{can::Role::kHost, heartbeat_seq_++, decoder_.heartbeat().seq,
                        static_cast<std::uint32_t>(
                            std::chrono::duration_cast<milliseconds>(now - started_at_).count())};
      can::Frame f;
      if (can::make_heartbeat(hb, f) == can::Status::kOk) send_locked(f);
      last_heartbeat_sent_ = now;
    }
    if (link_up_locked() && safety_.started() && now - last_compliance_sent_ >= kCompliancePeriod) {
      send_compliance_locked();  // unchanged (same seq): a rebooted board gets its modes back
    }
    if (estop_latched_ && now - last_estop_sent_ >= kEstopPeriod) {
      send_estop_locked(can::EstopAction::kStop);
    }
    if (release_repeats_ > 0 && now - last_estop_sent_ >= kEstopPeriod) {
      // Until the board's state says the stop is over (a lost RELEASE must not leave it stopped).
      if (board_estop_) {
        send_estop_locked(can::EstopAction::kRelease);
        --release_repeats_;
      } else {
        release_repeats_ = 0;
      }
    }
    interpolate_locked(now);
    if (command_pending_ && now - last_command_sent_ >= command_period_) send_command_locked(now);
    if (confirmed_ && !lost_ &&
        now - last_board_alive_ > std::chrono::duration<double>(options_.board_timeout)) {
      lost_ = true;
      ++lost_count_;
      command_pending_ = false;
      diagnostics_dirty_ = true;
      if (!options_.quiet) {
        std::fprintf(stderr, "tbt-bridge: BOARD LOST (no heartbeat for %.2f s)\n",
                     std::chrono::duration<double>(now - last_board_alive_).count());
      }
    }
  }
  update_diagnostics(now);
}

void Bridge::update_diagnostics(Clock::time_point now) {
  bool dirty = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    dirty = diagnostics_dirty_;
    diagnostics_dirty_ = false;
  }
  if (!dirty && now - last_diagnostics_ < std::chrono::seconds(1)) return;
  last_diagnostics_ = now;
  auto& d = *diagnostics_;
  auto num = [](std::uint64_t v) { return std::to_string(v); };
  const can::Counters& dc = decoder_.counters();
  const can::TransportStats ts = transport_->stats();
  const can::BoardStatus& bs = decoder_.board_status();

  {
    std::lock_guard<std::mutex> lock(mutex_);
    std::string board;
    std::uint8_t level = tbt_msgs::msg::DIAG_OK;
    std::string message;
    if (mismatch_) {
      board = "mismatch";
      level = tbt_msgs::msg::DIAG_ERROR;
      message = mismatch_text_;
    } else if (lost_) {
      board = "lost";
      level = tbt_msgs::msg::DIAG_ERROR;
      message = "board lost: no heartbeat for " +
                std::to_string(std::chrono::duration<double>(now - last_board_alive_).count()) +
                " s; joint_states, imu and tactile are not published";
    } else if (confirmed_) {
      board = "connected";
      message = "board connected (" + layout_text(layout_) + ", protocol v" +
                std::to_string(decoder_.peer_hello().version) + ", " +
                std::to_string(decoder_.peer_hello().state_rate_hz) + " Hz)";
    } else {
      board = "waiting";
      level = tbt_msgs::msg::DIAG_WARN;
      message = "waiting for the board on " + transport_->describe();
      if (ts.datagrams_wrong_version > 0) {
        // An old (or newer) build on the other end: nothing of it gets through, say why.
        message += ": it sends CAN-over-UDP datagrams of format v" +
                   std::to_string(ts.last_wrong_version) + ", this bridge speaks v" +
                   std::to_string(can::udp::kVersion) + " (refused, datagrams_wrong_version)";
      }
    }
    if (level == tbt_msgs::msg::DIAG_OK && (estop_latched_ || board_estop_)) {
      level = tbt_msgs::msg::DIAG_WARN;
      message = estop_latched_ ? "emergency stop latched (re-enable: tbt-bridge --reenable)"
                               : "the board's own emergency stop is active";
    } else if (level == tbt_msgs::msg::DIAG_OK && active_faults_ != 0) {
      level = tbt_msgs::msg::DIAG_WARN;
      message =
          "board fault active (code " + std::to_string(static_cast<int>(last_fault_.code)) + ")";
    }
    d.set(level, message);
    d.set_value("board", board);
    d.set_value("transport", transport_->describe());
    d.set_value("protocol_version", std::to_string(can::kProtocolVersion));
    d.set_value("board_protocol_version",
                dc.hellos > 0 ? std::to_string(decoder_.peer_hello().version) : "-");
    d.set_value("layout", layout_text(layout_));
    d.set_value("board_state_rate_hz",
                dc.hellos > 0 ? std::to_string(decoder_.peer_hello().state_rate_hz) : "-");
    d.set_value("robot", robot_.name());
    d.set_value("board_lost_count", num(lost_count_));
    d.set_value("board_mode", can::to_string(bs.mode));
    d.set_value("board_fault_count", num(bs.fault_count));
    d.set_value("board_rx_rejected", num(bs.rx_rejected));
    d.set_value("board_supply_v", std::to_string(bs.supply_decivolts / 10.0));
    d.set_value("board_temperature_c", std::to_string(bs.temperature_c));
    d.set_value("board_estop", board_estop_ ? "active" : "off");
    d.set_value("faults_seen", num(faults_seen_));
    d.set_value("faults_active", num(static_cast<std::uint64_t>(std::popcount(active_faults_))));
    d.set_value("last_fault", std::to_string(static_cast<int>(last_fault_.code)));
    // Safety.
    const SafetyCounters& sc = safety_.counters();
    d.set_value("safety", to_string(safety_.phase()));
    d.set_value("estop", estop_latched_ ? "latched" : "off");
    d.set_value("hold_timeout_s", std::to_string(options_.hold_timeout));
    d.set_value("release_timeout_s", std::to_string(options_.release_timeout));
    d.set_value("command_rate_hz", std::to_string(options_.command_rate));
    d.set_value("commands_in", num(commands_in_));
    d.set_value("commands_accepted", num(sc.accepted));
    d.set_value("commands_rejected", num(commands_rejected_));
    d.set_value("last_rejected", last_rejected_);
    d.set_value("commands_refused_estop", num(sc.refused_estop + commands_refused_board_estop_));
    d.set_value("commands_refused_no_board", num(commands_refused_link_ + sc.refused_waiting));
    d.set_value("commands_sent", num(commands_sent_));
    d.set_value("commands_coalesced", num(commands_coalesced_));
    d.set_value("commands_interpolated", num(commands_interpolated_));
    d.set_value("compliance_sent", num(compliance_sent_));
    d.set_value("clamped_positions", num(sc.clamped_positions));
    d.set_value("clamped_speeds", num(sc.clamped_speeds));
    d.set_value("holds", num(sc.holds));
    d.set_value("releases", num(sc.releases));
    d.set_value("estops", num(sc.estops));
    d.set_value("estop_frames_sent", num(estop_frames_sent_));
    d.set_value("encode_errors", num(encode_errors_));
    d.set_value("states_published", num(states_published_));
    d.set_value("states_dropped", num(states_dropped_));
    // Transport.
    d.set_value("frames_in", num(ts.frames_received));
    d.set_value("frames_out", num(ts.frames_sent));
    d.set_value("send_errors", num(ts.send_errors));
    d.set_value("receive_errors", num(ts.receive_errors));
    d.set_value("frames_dropped", num(ts.frames_dropped));
    d.set_value("datagrams_in", num(ts.datagrams_received));
    d.set_value("datagrams_out", num(ts.datagrams_sent));
    d.set_value("datagrams_malformed", num(ts.datagrams_malformed));
    d.set_value("datagrams_wrong_version", num(ts.datagrams_wrong_version));
    d.set_value("datagrams_foreign", num(ts.datagrams_foreign));
    d.set_value("datagrams_replayed", num(ts.datagrams_replayed));
    d.set_value("datagrams_duplicate", num(ts.datagrams_duplicate));
    d.set_value("datagrams_too_old", num(ts.datagrams_too_old));
    d.set_value("datagrams_stale_session", num(ts.datagrams_stale_session));
    d.set_value("datagrams_lost", num(ts.datagrams_lost));
    d.set_value("peer_sessions", num(ts.peer_sessions));
    // Every decoder counter.
    d.set_value("decoder.frames", num(dc.frames));
    d.set_value("decoder.accepted", num(dc.accepted));
    d.set_value("decoder.rejected", num(dc.total_rejected()));
    for (std::size_t r = 1; r < can::kStatusCount; ++r) {
      d.set_value(std::string("decoder.rejected.") + can::to_string(static_cast<can::Status>(r)),
                  num(dc.rejected[r]));
    }
    d.set_value("decoder.hellos", num(dc.hellos));
    d.set_value("decoder.states", num(dc.states));
    d.set_value("decoder.missed_cycles", num(dc.missed_cycles));
    d.set_value("decoder.heartbeats", num(dc.heartbeats));
    d.set_value("decoder.missed_heartbeats", num(dc.missed_heartbeats));
    d.set_value("board_echo_seq", std::to_string(decoder_.heartbeat().echo_seq));
    d.set_value("host_heartbeat_seq", std::to_string(heartbeat_seq_));
  }
  d.publish();  // outside the lock: commands are not held up by a DDS write
}

}  // namespace tbt::bridge

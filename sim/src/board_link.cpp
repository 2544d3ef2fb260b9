#include "board_link.hpp"

#include <cmath>

#include "tbt/bridge/joint_mode.hpp"
#include "tbt/can/codec.hpp"

namespace tbt::sim {

namespace {
constexpr auto kHeartbeatPeriod = std::chrono::milliseconds(100);
constexpr auto kStatusPeriod = std::chrono::milliseconds(100);
}  // namespace

Result<std::unique_ptr<BoardLink>> BoardLink::open(const std::string& uri, World& world,
                                                   const BoardOptions& options) {
  const auto& d = world.description();
  if (d.motor_count() == 0 || d.motor_count() > can::kMaxServos ||
      d.sensor_count() > can::kMaxSensors) {
    return make_error("--board: robot '" + d.name() + "' does not fit the protocol (1.." +
                      std::to_string(can::kMaxServos) + " servos, 0.." +
                      std::to_string(can::kMaxSensors) + " sensors)");
  }
  auto t = can::open_transport(uri);
  if (!t) return make_error("--board: " + t.error().message);
  std::unique_ptr<BoardLink> b(new BoardLink(world, std::move(*t), options));
  b->send_hello();  // one after boot (PROTOCOL.md §2)
  return b;
}

BoardLink::BoardLink(World& world, std::unique_ptr<can::Transport> transport,
                     const BoardOptions& options)
    : world_(world),
      transport_(std::move(transport)),
      options_(options),
      layout_{transport_->fd_enabled() ? can::BusMode::kFd : can::BusMode::kClassic,
              static_cast<std::uint8_t>(world.description().motor_count()),
              static_cast<std::uint8_t>(world.description().sensor_count())},
      decoder_(can::Role::kBoard, layout_) {
  state_rate_ = options.state_rate > 0.0 ? options.state_rate
                                         : (layout_.mode == can::BusMode::kFd ? 1000.0 : 200.0);
  modes_.fill(can::JointMode::kPosition);
  booted_ = Clock::now();
}

const char* BoardLink::mode_name() const {
  return can::to_string(mode_);
}

std::string BoardLink::joint_modes() const {
  std::string s;
  for (std::size_t m = 0; m < layout_.servo_count; ++m) {
    s += robot_io::to_letter(world_.mode(m));
  }
  return s;
}

bool BoardLink::take_changed() {
  const bool c = changed_;
  changed_ = false;
  return c;
}

void BoardLink::set_mode(can::BoardMode mode) {
  if (mode != mode_) changed_ = true;
  mode_ = mode;
}

void BoardLink::send_hello() {
  can::Frame f;
  const auto rate = static_cast<std::uint16_t>(std::lround(state_rate_ / 10.0) * 10);
  if (can::make_hello({can::Role::kBoard, can::kProtocolVersion, layout_, rate}, f) ==
      can::Status::kOk) {
    send(f);
  }
}

void BoardLink::send_fault(can::FaultCode code, bool active) {
  if (active) {
    ++fault_count_;
    active_fault_ = code;
  } else if (active_fault_ == code) {
    active_fault_ = can::FaultCode::kNone;
  }
  can::Frame f;
  if (can::make_fault(layout_, {code, can::kNoServo, active, 0, fault_count_}, f) ==
      can::Status::kOk) {
    send(f);
  }
}

void BoardLink::hold_all() {
  for (std::size_t m = 0; m < layout_.servo_count; ++m) {
    world_.set_mode(m, JointMode::kPosition);
    world_.set_target(m, world_.joint_position(m));
  }
}

void BoardLink::apply_modes() {
  for (std::size_t m = 0; m < layout_.servo_count; ++m) {
    const auto want = bridge::from_can(modes_[m]);
    if (world_.mode(m) != want) world_.set_mode(m, want);
  }
  changed_ = true;
}

void BoardLink::enter_estop() {
  if (mode_ == can::BoardMode::kEstop) return;
  for (std::size_t m = 0; m < layout_.servo_count; ++m) world_.set_mode(m, JointMode::kTorqueOff);
  set_mode(can::BoardMode::kEstop);
  send_fault(can::FaultCode::kEmergencyStop, true);
}

void BoardLink::poll(Clock::time_point now) {
  can::Frame f;
  while (transport_->receive(f, std::chrono::microseconds(0)) == can::IoStatus::kOk) {
    handle(f, now);
  }
}

void BoardLink::handle(const can::Frame& frame, Clock::time_point now) {
  const can::Event e = decoder_.feed(frame);
  if (e.status != can::Status::kOk) {
    // Fail-safe (PROTOCOL.md §4): anything on the stop id that is not a valid RELEASE stops.
    if (frame.id == can::ids::kEmergencyStop && !frame.extended) enter_estop();
    return;
  }
  switch (e.ready) {
    case can::Message::kHello:
      if (host_seen_ && mode_ != can::BoardMode::kEstop) {
        // The host restarted: whatever it commanded before is not continued.
        hold_all();
        set_mode(can::BoardMode::kHolding);
      }
      host_seen_ = true;
      last_host_alive_ = now;
      changed_ = true;
      send_hello();  // the answer
      break;
    case can::Message::kHeartbeat:
      last_host_alive_ = now;
      if (host_hb_lost_) {
        host_hb_lost_ = false;  // still holding until a new command (PROTOCOL.md §4)
        send_fault(can::FaultCode::kHeartbeatLost, false);
        changed_ = true;
      }
      break;
    case can::Message::kEmergencyStop: {
      const auto& s = decoder_.emergency_stop();
      if (s.action == can::EstopAction::kStop) {
        enter_estop();
      } else if (mode_ == can::BoardMode::kEstop) {
        // Keyed release: stiff again where the robot is now; commands from the next one on.
        hold_all();
        set_mode(can::BoardMode::kHolding);
        send_fault(can::FaultCode::kEmergencyStop, false);
      }
      break;
    }
    case can::Message::kJointCommand: {
      if (mode_ == can::BoardMode::kEstop || host_hb_lost_) {
        ++commands_ignored_;
        break;
      }
      const auto& c = decoder_.joint_command();
      if (mode_ != can::BoardMode::kRunning) {
        set_mode(can::BoardMode::kRunning);
        apply_modes();
      }
      // The board's own limits are the second line of defence: World::set_target clamps.
      for (std::size_t m = 0; m < layout_.servo_count; ++m)
        world_.set_target(m, c.targets[m].position, c.targets[m].max_speed);
      ++commands_applied_;
      break;
    }
    case can::Message::kCompliance: {
      const auto& c = decoder_.compliance();
      bool differs = false;
      for (std::size_t m = 0; m < layout_.servo_count; ++m) differs |= modes_[m] != c.modes[m];
      modes_ = c.modes;
      if (differs && mode_ == can::BoardMode::kRunning) apply_modes();
      break;
    }
    default:
      break;
  }
}

void BoardLink::tick(Clock::time_point now) {
  if (!decoder_.connected()) return;
  if (now - last_heartbeat_ >= kHeartbeatPeriod) {
    can::Heartbeat hb{
        can::Role::kBoard, heartbeat_seq_++, decoder_.heartbeat().seq,
        static_cast<std::uint32_t>(
            std::chrono::duration_cast<std::chrono::milliseconds>(now - booted_).count())};
    can::Frame f;
    if (can::make_heartbeat(hb, f) == can::Status::kOk) send(f);
    last_heartbeat_ = now;
  }
  if (now - last_status_ >= kStatusPeriod) {
    can::BoardStatus s;
    s.mode = mode_;
    s.active_fault = active_fault_;
    s.fault_count = fault_count_;
    s.rx_rejected = static_cast<std::uint16_t>(decoder_.counters().total_rejected());
    s.supply_decivolts = 120;
    s.temperature_c = 35;
    can::Frame f;
    if (can::make_board_status(s, f) == can::Status::kOk) send(f);
    last_status_ = now;
  }
  if (host_seen_ && !host_hb_lost_ &&
      now - last_host_alive_ > std::chrono::duration<double>(options_.host_timeout)) {
    host_hb_lost_ = true;
    if (mode_ != can::BoardMode::kEstop) {
      hold_all();
      set_mode(can::BoardMode::kHolding);
    }
    send_fault(can::FaultCode::kHeartbeatLost, true);
    changed_ = true;
  }
}

void BoardLink::send_state() {
  if (!decoder_.connected()) return;
  can::FullState s;
  s.board_time_us = static_cast<std::uint32_t>(
      static_cast<std::uint64_t>(std::llround(world_.time() * 1e6)) & 0xFFFFFFFFu);
  s.estop_active = mode_ == can::BoardMode::kEstop;
  s.fault_active = active_fault_ != can::FaultCode::kNone;
  for (std::size_t m = 0; m < layout_.servo_count; ++m) {
    s.servos[m].position = static_cast<float>(world_.joint_position(m));
    s.servos[m].velocity = static_cast<float>(world_.joint_velocity(m));
    s.servos[m].load = static_cast<float>(world_.joint_effort(m));
  }
  const auto& imu = world_.imu();
  s.imu.orientation = {
      static_cast<float>(imu.orientation.x()), static_cast<float>(imu.orientation.y()),
      static_cast<float>(imu.orientation.z()), static_cast<float>(imu.orientation.w())};
  for (int i = 0; i < 3; ++i) {
    s.imu.angular_velocity[i] = static_cast<float>(imu.angular_velocity[i]);
    s.imu.linear_acceleration[i] = static_cast<float>(imu.linear_acceleration[i]);
  }
  world_.update_skin();
  const auto& skin = world_.skin();
  for (std::size_t j = 0; j < layout_.sensor_count; ++j) s.tactile.pressure[j] = skin[j];
  can::FrameBatch batch;
  unsigned saturated = 0;
  // Measurements saturate (a pressure of 1.02 is a full-scale reading), as a board's would.
  if (can::encode_state(layout_, s, state_cycle_++, batch, can::OutOfRange::kSaturate,
                        &saturated) != can::Status::kOk) {
    return;  // NaN in the physics: nothing sensible to send
  }
  saturated_ += saturated;
  transport_->send(std::span<const can::Frame>(batch.frames.data(), batch.size));
  ++states_sent_;
}

}  // namespace tbt::sim

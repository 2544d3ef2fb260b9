#pragma once
// tbt-bridge: the board on the bus. Frames in (one transport, one decoder) become the same topics
// tbt-sim publishes; rt/tbt/joint_command goes back as command and compliance frames, through
// Safety; heartbeats both ways; everything it knows on rt/tbt/diagnostics.
//
// Threads: run() owns the transport's receive side, the decoder and the DDS sensor writers; the
// middleware's threads deliver commands and stops, which are clamped and sent at once (so a
// command acknowledged on DDS is already on its way to the board). One mutex guards what both
// touch: Safety, the link state, the posture and every send.
#include <array>
#include <chrono>
#include <memory>
#include <mutex>
#include <string>

#include "safety.hpp"
#include "tbt/bridge/topics.hpp"
#include "tbt/can/decoder.hpp"
#include "tbt/can/transport.hpp"
#include "tbt/dds/diagnostics.hpp"
#include "tbt/dds/participant.hpp"
#include "tbt/robot/description.hpp"
#include "tbt/robot_io/description_topics.hpp"
#include "tbt/robot_io/interpolator.hpp"
#include "tbt/robot_io/joint_command.hpp"
#include "tbt/robot_io/sensors.hpp"

namespace tbt::bridge {

struct BridgeOptions {
  double hold_timeout = 0.5;     // s (robot time) after the last command's motion ended
  double release_timeout = 0.0;  // s of holding before releasing; 0 = never
  can::JointMode on_timeout = can::JointMode::kCompliant;
  double max_speed = 0.0;      // rad/s cap on every joint; 0 = the URDF's velocities
  double board_timeout = 0.3;  // s (host clock) without a board heartbeat: the board is lost
  double command_rate =
      -1.0;  // Hz; 0 = no limit; < 0: 50 classic / 200 FD on a CAN bus, none on UDP
  unsigned state_rate_hz = 0;  // asked for in HELLO; 0 = whatever the board does
  // Between playback commands (JointCommand_.playback_rate > 0), commands along the motion's
  // line at the bus's command rate, where it takes commands at least twice as often as playback
  // sends them (FD: 200 Hz; UDP: every 5 ms); classic CAN's 50 Hz budget is playback's own rate.
  bool interpolate = true;
  bool quiet = false;
};

class Bridge {
 public:
  static Result<std::unique_ptr<Bridge>> create(const BridgeOptions& options,
                                                const robot::Description& robot,
                                                std::unique_ptr<can::Transport> transport,
                                                dds::Participant& participant);
  ~Bridge();
  Bridge(const Bridge&) = delete;
  Bridge& operator=(const Bridge&) = delete;

  // Until dds::ShutdownSignal.
  void run();

 private:
  using Clock = std::chrono::steady_clock;
  Bridge(const BridgeOptions& options, const robot::Description& robot,
         std::unique_ptr<can::Transport> transport, dds::Participant& participant,
         SafetyConfig safety);
  Result<void> start();

  // Middleware threads.
  void on_command(const tbt_msgs::msg::dds_::JointCommand_& command);
  void on_estop(const tbt_msgs::msg::dds_::Pedal_& estop);

  // run()'s thread.
  void handle(const can::Frame& frame, Clock::time_point now);
  void on_state(Clock::time_point now);
  void periodic(Clock::time_point now);
  void publish_state();
  void update_diagnostics(Clock::time_point now);

  // With mutex_ held.
  void send_locked(const can::Frame& frame);
  void send_batch_locked(const can::FrameBatch& batch);
  void send_hello_locked(Clock::time_point now);
  void send_command_locked(Clock::time_point now);
  void send_compliance_locked();
  void send_estop_locked(can::EstopAction action);
  void apply_locked(const Output& out, Clock::time_point now);
  void session_reset_locked(const char* why);
  bool link_up_locked() const { return confirmed_ && !lost_; }

  BridgeOptions options_;
  const robot::Description& robot_;
  std::unique_ptr<can::Transport> transport_;
  dds::Participant& participant_;
  can::Layout layout_;
  std::size_t servos_ = 0;
  std::size_t sensors_ = 0;
  Clock::duration command_period_{};
  can::Decoder decoder_;  // run()'s thread only

  std::mutex mutex_;
  Safety safety_;
  robot_io::JointTable joints_;
  robot_io::ParsedCommand parsed_;  // the latest command, parsed under mutex_ (reused)
  // Link state.
  bool confirmed_ = false;  // the board streams to us (a heartbeat or state since our HELLO)
  bool ever_confirmed_ = false;
  bool lost_ = false;       // no board heartbeat for board_timeout
  bool need_start_ = true;  // the next state (re)starts Safety: hold and disarm
  bool mismatch_ = false;
  std::string mismatch_text_;
  Clock::time_point last_hello_sent_{};
  Clock::time_point last_board_alive_{};
  Clock::time_point last_heartbeat_sent_{};
  Clock::time_point last_compliance_sent_{};
  Clock::time_point last_estop_sent_{};
  Clock::time_point last_command_sent_{};
  std::uint64_t lost_count_ = 0;
  std::uint32_t last_uptime_ms_ = 0;
  bool have_uptime_ = false;
  // Posture and robot time, from the latest state.
  std::array<double, can::kMaxServos> measured_{};
  bool have_measured_ = false;
  double robot_time_ = 0.0;  // s, board clock unwrapped
  std::uint32_t last_board_us_ = 0;
  std::uint64_t board_us_ = 0;
  bool have_board_time_ = false;
  double stamp_offset_ = 0.0;  // wall seconds at board time 0 (set on the first state)
  bool board_estop_ = false;
  // Outgoing.
  bool estop_latched_ = false;
  can::EstopSource estop_source_ = can::EstopSource::kHost;
  int release_repeats_ = 0;
  bool disarmed_by_release_ = false;  // our release already made Safety hold the posture
  bool command_pending_ = false;
  std::uint8_t command_cycle_ = 0;
  std::uint8_t compliance_seq_ = 0;
  std::uint16_t heartbeat_seq_ = 0;
  Clock::time_point started_at_{};
  // Counters (besides the decoder's, the transport's and Safety's).
  std::uint64_t commands_in_ = 0, commands_rejected_ = 0, commands_refused_link_ = 0,
                commands_refused_board_estop_ = 0, commands_sent_ = 0, commands_coalesced_ = 0,
                compliance_sent_ = 0, estop_frames_sent_ = 0, states_published_ = 0,
                states_dropped_ = 0, encode_errors_ = 0;
  std::string last_rejected_;
  std::uint64_t faults_seen_ = 0;
  can::Fault last_fault_{};
  std::uint32_t active_faults_ = 0;  // bit per FaultCode
  bool diagnostics_dirty_ = true;

  // run()'s thread: DDS.
  std::unique_ptr<robot_io::SensorWriters> sensor_writers_;
  std::unique_ptr<robot_io::DescriptionWriters> description_writers_;
  robot_io::CommandInterpolator interpolator_;
  CommandRequest interpolated_request_;  // the last playback command, its positions re-read
  std::uint64_t commands_interpolated_ = 0;
  bool interpolation_open_ = false;  // a segment whose end has not gone out yet
  bool interpolating() const;
  void interpolate_locked(Clock::time_point now);
  std::array<robot_io::JointSample, can::kMaxServos> joint_samples_{};
  std::unique_ptr<dds::Writer<std::remove_cvref_t<decltype(topics::kPedal)>>> pedal_writer_;
  std::unique_ptr<dds::Reader<std::remove_cvref_t<decltype(topics::kJointCommand)>>>
      command_reader_;
  std::unique_ptr<dds::Reader<std::remove_cvref_t<decltype(kEstopTopic)>>> estop_reader_;
  std::unique_ptr<dds::DiagnosticsPublisher> diagnostics_;
  std::uint64_t tactile_seq_ = 0;
  std::uint64_t missed_cycles_seen_ = 0;
  int pedal_known_ = -1;  // -1 unknown, else the last published value
  Clock::time_point last_diagnostics_{};
};

// The joint envelopes Safety enforces: the URDF's limits and velocities, capped by `max_speed`
// (> 0) and intersected with what the protocol's fields can carry.
SafetyConfig safety_config(const robot::Description& robot, const BridgeOptions& options);

}  // namespace tbt::bridge

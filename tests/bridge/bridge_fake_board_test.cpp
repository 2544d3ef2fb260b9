// tbt-bridge against a board played by the test itself (the codec on a UDP transport): the exact
// frames the bridge sends (HELLO, the initial hold, clamped commands, heartbeats), what it does
// with frames a real board might garble (each rejection counted per reason, nothing published from
// them, the next good state published), and a board speaking the old datagram format.
#include <cmath>
#include <cstdio>

#include "bridge_fixture.hpp"
#include "tbt/can/codec.hpp"
#include "tbt/can/decoder.hpp"
#include "tbt/can/transport.hpp"

namespace {

using namespace tbt::testing::bridge;
using namespace tbt::can;
using tbt::testing::Process;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;
using std::chrono::seconds;

class FakeBoard : public ::testing::Test {
 protected:
  void SetUp() override {
    auto d = tbt::robot::Description::load(TBT_DEFAULT_ROBOT);
    ASSERT_TRUE(d) << d.error().message;
    robot_ = std::make_unique<tbt::robot::Description>(std::move(*d));
    name_ = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    std::tie(bridge_port_, board_port_) = test_ports();
    auto t = open_transport(udp(board_port_, bridge_port_));
    ASSERT_TRUE(t) << t.error().message;
    board_ = std::move(*t);
    std::vector<std::string> args{"--can", udp(bridge_port_, board_port_), "--board-timeout", "5"};
    args.insert(args.end(), extra_args_.begin(), extra_args_.end());
    bridge_ = std::make_unique<Process>(TBT_BRIDGE_EXE, args,
                                        tbt::testing::log_path("bridge_fake_" + name_));
    participant_ = tbt::dds::Participant::create({}).value();
    joints_ = std::make_unique<JointProbe>(*participant_, tbt::topics::kJointStates);
    tactile_ = std::make_unique<TactileProbe>(*participant_, tbt::topics::kTactile);
    diagnostics_ = std::make_unique<DiagnosticsProbe>(*participant_, tbt::topics::kDiagnostics);
    auto w = participant_->make_writer(tbt::topics::kJointCommand);
    ASSERT_TRUE(w);
    commands_ = std::move(*w);
    // Best-effort sensor topics: a state published before discovery would simply be gone.
    ASSERT_TRUE(joints_->reader().wait_for_matched(1, seconds(20)));
    ASSERT_TRUE(tactile_->reader().wait_for_matched(1, seconds(20)));
    ASSERT_TRUE(commands_->wait_for_matched(1, seconds(20)));
  }
  void TearDown() override {
    commands_.reset();
    joints_.reset();
    tactile_.reset();
    diagnostics_.reset();
    participant_.reset();
    if (bridge_) {
      EXPECT_EQ(bridge_->stop(), 0);
    }
  }

  // Plays the board for up to `timeout`: receives and decodes the bridge's frames, sends a
  // heartbeat every 100 ms and, once streaming, `current_` every 10 ms (board time advancing),
  // until `done` holds. `done` sees the last frame and what the decoder made of it.
  bool pump(const std::function<bool(const Frame&, const Event&)>& done,
            milliseconds timeout = milliseconds(15000)) {
    const auto end = Clock::now() + timeout;
    while (Clock::now() < end) {
      const auto now = Clock::now();
      if (connected_ && now - last_heartbeat_ >= milliseconds(100)) heartbeat();
      if (streaming_ && now - last_state_ >= milliseconds(10)) {
        current_.board_time_us += 10000;
        state(current_);
        last_state_ = now;
      }
      Frame f;
      Event e;
      if (board_->receive(f, milliseconds(5)) == IoStatus::kOk) {
        e = decoder_.feed(f);
      } else {
        f = Frame{};
        f.id = 0x7FF;  // "nothing": lets `done` poll other things
      }
      if (done(f, e)) return true;
    }
    return false;
  }
  // Pumps until a condition on something else (a topic, diagnostics) holds.
  bool pump_until(const std::function<bool()>& cond, milliseconds timeout = milliseconds(15000)) {
    return pump([&](const Frame&, const Event&) { return cond(); }, timeout);
  }
  void send(const Frame& f) { ASSERT_EQ(board_->send(f), IoStatus::kOk); }
  void hello(std::uint8_t version = kProtocolVersion) {
    Frame f;
    ASSERT_EQ(make_hello({Role::kBoard, kProtocolVersion, layout_, 200}, f), Status::kOk);
    f.data[2] = version;
    send(f);
  }
  void heartbeat() {
    Frame f;
    ASSERT_EQ(make_heartbeat({Role::kBoard, hb_seq_++, decoder_.heartbeat().seq, 1000}, f),
              Status::kOk);
    send(f);
    last_heartbeat_ = Clock::now();
  }
  void state(const FullState& s) {
    FrameBatch b;
    ASSERT_EQ(encode_state(layout_, s, cycle_++, b), Status::kOk);
    ASSERT_EQ(board_->send(std::span<const Frame>(b.frames.data(), b.size)), IoStatus::kOk);
  }
  // HELLO exchange, then streaming `first`; returns the bridge's initial hold.
  std::optional<JointCommand> connect(const FullState& first) {
    if (!pump([](const Frame& f, const Event&) { return f.id == ids::kHelloHost; })) return {};
    hello();
    connected_ = true;
    heartbeat();
    current_ = first;
    streaming_ = true;
    if (!pump([](const Frame&, const Event& e) { return e.ready == Message::kJointCommand; }))
      return {};
    return decoder_.joint_command();
  }
  // The bridge's diagnostics satisfying `pred`, while the fake board keeps the link alive.
  std::optional<Diagnostics> diag(const std::function<bool(const Diagnostics&)>& pred) {
    std::optional<Diagnostics> found;
    pump_until([&] {
      found = diagnostics_->wait(
          [&](const Diagnostics& d) { return d.process() == "tbt-bridge" && pred(d); },
          milliseconds(0));
      return found.has_value();
    });
    return found;
  }
  template <class Probe, class Pred>
  auto sample(Probe& probe, Pred pred) {
    decltype(probe.latest()) found;
    pump_until([&] {
      found = probe.wait(pred, milliseconds(0));
      return found.has_value();
    });
    return found;
  }

  using JointProbe =
      tbt::testing::TopicProbe<std::remove_cvref_t<decltype(tbt::topics::kJointStates)>>;
  using TactileProbe =
      tbt::testing::TopicProbe<std::remove_cvref_t<decltype(tbt::topics::kTactile)>>;
  std::unique_ptr<tbt::robot::Description> robot_;
  std::string name_;
  std::uint16_t bridge_port_ = 0, board_port_ = 0;
  const Layout layout_ = m3neony_layout(BusMode::kClassic);
  Decoder decoder_{Role::kBoard, layout_};
  std::unique_ptr<Transport> board_;
  std::unique_ptr<Process> bridge_;
  std::unique_ptr<tbt::dds::Participant> participant_;
  std::unique_ptr<JointProbe> joints_;
  std::unique_ptr<TactileProbe> tactile_;
  std::unique_ptr<DiagnosticsProbe> diagnostics_;
  std::unique_ptr<tbt::dds::Writer<std::remove_cvref_t<decltype(tbt::topics::kJointCommand)>>>
      commands_;
  std::vector<std::string> extra_args_;  // more tbt-bridge options, set before SetUp
  bool connected_ = false;
  bool streaming_ = false;
  FullState current_{};
  Clock::time_point last_heartbeat_{};
  Clock::time_point last_state_{};
  std::uint16_t hb_seq_ = 0;
  std::uint8_t cycle_ = 0;
};

TEST_F(FakeBoard, HandshakesHoldsWhatItMeasuresAndSendsClampedCommands) {
  FullState s;
  s.board_time_us = 1'000'000;
  s.servos[0].position = 0.25f;
  s.servos[16].position = -1.0f;
  s.tactile.pressure[3] = 0.5f;
  auto hold = connect(s);
  ASSERT_TRUE(hold) << "no initial hold command from the bridge";
  EXPECT_NEAR(hold->targets[0].position, 0.25, 1e-3) << "the bridge must hold what it measures";
  EXPECT_NEAR(hold->targets[16].position, -1.0, 1e-3);
  EXPECT_NEAR(hold->targets[5].position, 0.0, 1e-3);
  // Published as the simulator would.
  auto j = sample(*joints_,
                  [](const auto& j) { return !j.position().empty() && j.position()[0] > 0.2; });
  ASSERT_TRUE(j);
  EXPECT_EQ(j->name()[0], "m00.neckY");
  EXPECT_NEAR(j->position()[16], -1.0, 1e-3);
  auto t = sample(*tactile_, [](const auto&) { return true; });
  ASSERT_TRUE(t);
  EXPECT_NEAR(t->pressure()[3], 0.5, 1.0 / 255);

  // A command beyond the limit goes out clamped (neck yaw: +-1.5 rad), at the joint's own speed.
  tbt_msgs::msg::dds_::JointCommand_ c;
  c.name({"m00.neckY", "m01.neckP"});
  c.position({10.0, -0.3});
  ASSERT_TRUE(commands_->write(c));
  ASSERT_TRUE(pump([](const Frame&, const Event& e) { return e.ready == Message::kJointCommand; }));
  const auto& cmd = decoder_.joint_command();
  EXPECT_NEAR(cmd.targets[0].position, 1.5, 1e-3);
  EXPECT_NEAR(cmd.targets[1].position, -0.3, 1e-3);
  EXPECT_NEAR(cmd.targets[0].max_speed, 6.0, 0.05);
  EXPECT_NEAR(cmd.targets[16].position, -1.0, 1e-3) << "joints not named keep their hold";
  // Heartbeats echo ours; compliance is repeated.
  ASSERT_TRUE(pump([](const Frame&, const Event& e) { return e.ready == Message::kCompliance; }));
  ASSERT_TRUE(pump([&](const Frame&, const Event& e) {
    return e.ready == Message::kHeartbeat && decoder_.heartbeat().echo_seq > 0;
  }));
}

// Targets the board got that lie between two the editor sent (not a multiple of 0.02 rad).
std::size_t between(const std::vector<double>& targets) {
  std::size_t n = 0;
  for (double v : targets) {
    const double r = std::fmod(v + 1e-9, 0.02);
    if (v > 1e-3 && v < 0.3 - 1e-3 && r > 1e-3 && r < 0.02 - 1e-3) ++n;
  }
  return n;
}

// A bridge whose bus takes 200 commands a second (with `stepping`: --no-interpolation).
class FakeBoardFastBus : public FakeBoard {
 protected:
  virtual bool stepping() const { return false; }
  void SetUp() override {
    extra_args_ = {"--command-rate", "200"};
    if (stepping()) extra_args_.push_back("--no-interpolation");
    FakeBoard::SetUp();
  }
  // Playback at 50 commands a second (the neck at 1 rad/s, each command stamped with its motion
  // time). Returns the neck targets the board received, in order, until the last one reached
  // 0.3 rad; empty if it never did.
  std::vector<double> play_through() {
    std::vector<double> at_board;
    int k = 0;
    auto next = Clock::now();
    const bool done = pump([&](const Frame&, const Event& e) {
      if (e.ready == Message::kJointCommand)
        at_board.push_back(decoder_.joint_command().targets[0].position);
      if (k <= 15 && Clock::now() >= next) {
        tbt_msgs::msg::dds_::JointCommand_ c;
        c.name({"m00.neckY"});
        c.position({0.02 * k});
        c.motion_time(0.02 * k);
        c.playback_rate(1.0);
        commands_->write(c);
        ++k;
        next += milliseconds(20);
      }
      return k > 15 && !at_board.empty() && at_board.back() > 0.3 - 1e-3;
    });
    return done ? at_board : std::vector<double>{};
  }
};

TEST_F(FakeBoardFastBus, PlaybackCommandsGoOutAlongTheMotionBetweenTwo) {
  FullState s;
  s.board_time_us = 1'000'000;
  ASSERT_TRUE(connect(s));
  const auto at_board = play_through();
  ASSERT_FALSE(at_board.empty()) << "the ramp never reached the board's end";
  std::printf("[bridge] %zu of %zu targets at the board lie between two playback commands\n",
              between(at_board), at_board.size());
  // The bus's slots between two playback commands carry the line between them, in order.
  EXPECT_GE(between(at_board), 8u) << at_board.size() << " targets";
  for (std::size_t i = 1; i < at_board.size(); ++i)
    EXPECT_GE(at_board[i], at_board[i - 1] - 1e-3) << "backwards at " << i;
  auto d = diag([](const Diagnostics& d) {
    auto v = tbt::testing::diagnostics_value(d, "commands_interpolated");
    return v && std::stoull(*v) >= 8;
  });
  EXPECT_TRUE(d) << "diagnostics count the interpolated commands";
}

class FakeBoardFastBusStepping : public FakeBoardFastBus {
 protected:
  bool stepping() const override { return true; }
};

TEST_F(FakeBoardFastBusStepping, WithoutInterpolationOnlyTheCommandsSentReachTheBoard) {
  FullState s;
  s.board_time_us = 1'000'000;
  ASSERT_TRUE(connect(s));
  const auto at_board = play_through();
  ASSERT_FALSE(at_board.empty());
  EXPECT_EQ(between(at_board), 0u) << "the control: a stepping bridge sends only what it got";
}

TEST_F(FakeBoard, AnotherProtocolVersionIsAnErrorNamingIt) {
  ASSERT_TRUE(pump([](const Frame& f, const Event&) { return f.id == ids::kHelloHost; }));
  hello(2);
  auto d = diag([](const Diagnostics& d) { return value(d, "board") == "mismatch"; });
  ASSERT_TRUE(d);
  EXPECT_EQ(d->level(), tbt_msgs::msg::DIAG_ERROR);
  EXPECT_NE(d->message().find("protocol v2"), std::string::npos) << d->message();
  EXPECT_GE(number(*d, "decoder.rejected.version_mismatch"), 1);
  EXPECT_EQ(joints_->count(), 0u);
}

// A board (or simulator) built before the datagram format's version 2: its HELLO, in the version 1
// format, from the board's own address. Refused before any frame of it reaches the decoder,
// counted, and the reason is in the bridge's message rather than a silent "waiting".
TEST_F(FakeBoard, AnOldDatagramFormatIsRefusedAndNamed) {
  board_.reset();  // frees the board's port for a socket that can send anything
  const int sock = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(board_port_);
  ASSERT_EQ(::bind(sock, reinterpret_cast<sockaddr*>(&a), sizeof(a)), 0);
  Frame f;
  ASSERT_EQ(make_hello({Role::kBoard, kProtocolVersion, layout_, 200}, f), Status::kOk);
  // Version 1: magic, version, count, a 32-bit sequence number, then the frame.
  std::vector<std::uint8_t> v1{'T',
                               'C',
                               1,
                               1,
                               0,
                               0,
                               0,
                               0,
                               static_cast<std::uint8_t>(f.id),
                               static_cast<std::uint8_t>(f.id >> 8),
                               0,
                               0,
                               0,
                               f.len};
  v1.insert(v1.end(), f.data.begin(), f.data.begin() + f.len);
  a.sin_port = htons(bridge_port_);
  ASSERT_EQ(::sendto(sock, v1.data(), v1.size(), 0, reinterpret_cast<sockaddr*>(&a), sizeof(a)),
            static_cast<ssize_t>(v1.size()));
  // No board to pump: wait on the diagnostics alone.
  auto d = diagnostics_->wait(
      [](const Diagnostics& d) {
        return d.process() == "tbt-bridge" && number(d, "datagrams_wrong_version") >= 1;
      },
      seconds(15));
  ::close(sock);
  ASSERT_TRUE(d) << "the old datagram was not counted";
  EXPECT_EQ(value(*d, "board"), "waiting");
  EXPECT_EQ(d->level(), tbt_msgs::msg::DIAG_WARN);
  EXPECT_NE(d->message().find("CAN-over-UDP datagrams of format v1, this bridge speaks v2"),
            std::string::npos)
      << d->message();
  EXPECT_EQ(number(*d, "decoder.hellos"), 0) << "a frame of a refused datagram was decoded";
  EXPECT_EQ(number(*d, "datagrams_in"), 0);
  EXPECT_EQ(number(*d, "datagrams_malformed"), 0);
}

TEST_F(FakeBoard, GarbledFramesAreCountedPerReasonAndTheNextGoodStateIsPublished) {
  FullState s;
  s.board_time_us = 5'000'000;
  ASSERT_TRUE(connect(s));
  joints_->keep_all(true);
  Frame unknown;
  unknown.id = 0x400;
  unknown.len = 8;
  send(unknown);
  Frame short_hb;
  ASSERT_EQ(make_heartbeat({Role::kBoard, hb_seq_, 0, 0}, short_hb), Status::kOk);
  short_hb.len = 7;
  send(short_hb);
  Frame host_hello;  // a host message, seen by the host
  ASSERT_EQ(make_hello({Role::kHost, kProtocolVersion, layout_, 0}, host_hello), Status::kOk);
  send(host_hello);
  // Half a cycle, then the stream goes on: the half cycle is abandoned, never delivered.
  streaming_ = false;
  FrameBatch half;
  FullState bad = current_;
  bad.servos[0].position = 0.9f;
  ASSERT_EQ(encode_state(layout_, bad, cycle_++, half), Status::kOk);
  ASSERT_EQ(board_->send(std::span<const Frame>(half.frames.data(), 10)), IoStatus::kOk);
  current_.servos[0].position = -0.4f;
  streaming_ = true;
  auto d = diag([](const Diagnostics& d) {
    return number(d, "decoder.rejected.unknown_id") >= 1 &&
           number(d, "decoder.rejected.wrong_length") >= 1 &&
           number(d, "decoder.rejected.wrong_direction") >= 1 &&
           number(d, "decoder.rejected.incomplete_cycle") >= 1;
  });
  ASSERT_TRUE(d) << "rejections were not counted per reason";
  EXPECT_EQ(value(*d, "board"), "connected");
  auto j = sample(*joints_, [](const auto& j) { return j.position()[0] < -0.3; });
  ASSERT_TRUE(j) << "the good state after the garbage was not published (decoder.states "
                 << number(*d, "decoder.states") << ", published " << number(*d, "states_published")
                 << ", mixed " << number(*d, "decoder.rejected.mixed_cycle") << ", out of range "
                 << number(*d, "decoder.rejected.out_of_range") << ")";
  for (const auto& sample : joints_->all())
    EXPECT_LT(sample.position()[0], 0.8) << "a state from an abandoned cycle was published";
  EXPECT_TRUE(bridge_->running());
}

// Commands never time out into a hold here (the bridge's own hold would look like the answer).
class FakeBoardNoHoldTimeout : public FakeBoard {
 protected:
  void SetUp() override {
    extra_args_ = {"--hold-timeout", "3600"};
    FakeBoard::SetUp();
  }
};

// A stalled host misses its heartbeats: the board holds on its own and drops the motion. When the
// heartbeats come back the bridge agrees with it: disarmed, holding what the board measures, and
// it says so with a command (the board then runs the host's hold, not the old motion).
TEST_F(FakeBoardNoHoldTimeout, AfterLateHeartbeatsTheBridgeHoldsWhatTheBoardMeasures) {
  FullState s;
  s.board_time_us = 2'000'000;
  ASSERT_TRUE(connect(s));
  tbt_msgs::msg::dds_::JointCommand_ c;
  c.name({"m00.neckY"});
  c.position({0.8});
  ASSERT_TRUE(commands_->write(c));
  ASSERT_TRUE(pump([this](const Frame&, const Event& e) {
    return e.ready == Message::kJointCommand && decoder_.joint_command().targets[0].position > 0.7;
  }));
  ASSERT_TRUE(diag([](const Diagnostics& d) { return value(d, "safety") == "following"; }));
  // Halfway there, the board reports the host's heartbeats lost, then back.
  current_.servos[0].position = 0.3f;
  Frame f;
  ASSERT_EQ(make_fault(layout_, {FaultCode::kHeartbeatLost, kNoServo, true, 0, 1}, f), Status::kOk);
  send(f);
  ASSERT_EQ(make_fault(layout_, {FaultCode::kHeartbeatLost, kNoServo, false, 0, 1}, f),
            Status::kOk);
  send(f);
  ASSERT_TRUE(pump([this](const Frame&, const Event& e) {
    return e.ready == Message::kJointCommand && decoder_.joint_command().targets[0].position < 0.5;
  })) << "the bridge did not say it holds where the board stopped";
  EXPECT_NEAR(decoder_.joint_command().targets[0].position, 0.3, 1e-3);
  EXPECT_TRUE(diag([](const Diagnostics& d) { return value(d, "safety") == "disarmed"; }));
}

TEST_F(FakeBoard, PedalFaultsAndStatusReachTheBus) {
  auto pedal = std::make_unique<
      tbt::testing::TopicProbe<std::remove_cvref_t<decltype(tbt::topics::kPedal)>>>(
      *participant_, tbt::topics::kPedal);
  ASSERT_TRUE(pedal->reader().wait_for_matched(1, seconds(20)));
  FullState s;
  ASSERT_TRUE(connect(s));
  // The pedal: published when it changes, as the board's.
  current_.pedal.pressed = true;
  auto down = sample(*pedal, [](const auto& p) { return p.pressed(); });
  ASSERT_TRUE(down) << "a pressed pedal was not published";
  EXPECT_EQ(down->source(), "board");
  current_.pedal.pressed = false;
  EXPECT_TRUE(sample(*pedal, [](const auto& p) { return !p.pressed(); }));
  // A fault raised: a warning naming it; the board's status in diagnostics.
  Frame f;
  ASSERT_EQ(make_fault(layout_, {FaultCode::kServoOverTemp, 3, true, 71, 1}, f), Status::kOk);
  send(f);
  BoardStatus st;
  st.mode = BoardMode::kRunning;
  st.active_fault = FaultCode::kServoOverTemp;
  st.fault_count = 1;
  st.supply_decivolts = 118;
  st.temperature_c = 41;
  ASSERT_EQ(make_board_status(st, f), Status::kOk);
  send(f);
  auto d = diag([](const Diagnostics& d) {
    return number(d, "faults_active") == 1 && value(d, "board_mode") == "running";
  });
  ASSERT_TRUE(d);
  EXPECT_EQ(d->level(), tbt_msgs::msg::DIAG_WARN);
  EXPECT_NE(d->message().find("fault"), std::string::npos) << d->message();
  EXPECT_EQ(value(*d, "last_fault"), "2");
  EXPECT_EQ(value(*d, "board_temperature_c"), "41");
  EXPECT_NEAR(number(*d, "board_supply_v"), 11.8, 1e-6);
  // Cleared: back to OK.
  ASSERT_EQ(make_fault(layout_, {FaultCode::kServoOverTemp, 3, false, 60, 1}, f), Status::kOk);
  send(f);
  d = diag([](const Diagnostics& d) { return number(d, "faults_active") == 0; });
  ASSERT_TRUE(d);
  EXPECT_EQ(d->level(), tbt_msgs::msg::DIAG_OK) << d->message();
}

}  // namespace

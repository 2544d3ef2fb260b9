// Replay protection on CAN-over-UDP, end to end: the test sits on the path between tbt-bridge and
// tbt-sim acting as the board (each one's configured peer is a socket of the test, which forwards
// everything), captures real datagrams, and sends them again from the address the other side
// trusts. Sent from any other address, a datagram is foreign and was always dropped; from the
// path, only the anti-replay window (hw/PROTOCOL.md §9) stands between an old command and the
// servos.
#include <poll.h>

#include <atomic>
#include <mutex>
#include <thread>

#include "bridge_fixture.hpp"
#include "tbt/can/codec.hpp"
#include "tbt/can/decoder.hpp"
#include "tbt/can/udp_datagram.hpp"

namespace {

using namespace tbt::testing::bridge;
namespace can = tbt::can;
using Bytes = std::vector<std::uint8_t>;

int bound_socket(std::uint16_t port) {
  const int s = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(port);
  if (::bind(s, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0) {
    ::close(s);
    return -1;
  }
  return s;
}

void send_to(int sock, std::uint16_t port, const Bytes& b) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(port);
  ::sendto(sock, b.data(), b.size(), 0, reinterpret_cast<sockaddr*>(&a), sizeof(a));
}

// The path: one socket the bridge sends to (and hears from), one the board sends to. Forwards
// every datagram, in order, and keeps what a replay needs: every joint command the bridge sent
// (decoded, to find one by its target) and the board's latest state datagram.
class Relay {
 public:
  struct Command {
    Bytes bytes;
    can::JointCommand command;
  };

  Relay(std::uint16_t bridge_side, std::uint16_t board_side, std::uint16_t bridge_port,
        std::uint16_t board_port, const can::Layout& layout)
      : bridge_port_(bridge_port), board_port_(board_port), layout_(layout) {
    bridge_sock_ = bound_socket(bridge_side);
    board_sock_ = bound_socket(board_side);
    if (ok()) thread_ = std::thread([this] { run(); });
  }
  ~Relay() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    if (bridge_sock_ >= 0) ::close(bridge_sock_);
    if (board_sock_ >= 0) ::close(board_sock_);
  }
  bool ok() const { return bridge_sock_ >= 0 && board_sock_ >= 0; }

  // The last command the bridge sent with servo `servo` at `target` (± 0.01 rad).
  std::optional<Command> command_with(std::size_t servo, double target) {
    std::lock_guard<std::mutex> l(mutex_);
    for (auto it = commands_.rbegin(); it != commands_.rend(); ++it) {
      if (std::abs(it->command.targets[servo].position - target) < 0.01) return *it;
    }
    return std::nullopt;
  }
  Bytes latest_state() {
    std::lock_guard<std::mutex> l(mutex_);
    return latest_state_;
  }
  std::uint64_t states_forwarded() const { return states_forwarded_.load(); }

  // Sent again as the path would: to the board from the socket it takes for the bridge, to the
  // bridge from the one it takes for the board.
  void replay_to_board(const Bytes& b) { send_to(board_sock_, board_port_, b); }
  void replay_to_bridge(const Bytes& b) { send_to(bridge_sock_, bridge_port_, b); }

 private:
  void run() {
    Bytes buf(can::udp::kMaxDatagramLen + 1);
    while (!stop_) {
      pollfd fds[2] = {{bridge_sock_, POLLIN, 0}, {board_sock_, POLLIN, 0}};
      if (::poll(fds, 2, 50) <= 0) continue;
      for (int i = 0; i < 2; ++i) {
        if ((fds[i].revents & POLLIN) == 0) continue;
        const ssize_t n = ::recv(fds[i].fd, buf.data(), buf.size(), MSG_DONTWAIT);
        if (n <= 0) continue;
        const Bytes b(buf.begin(), buf.begin() + n);
        if (i == 0) {
          look_at_command(b);
          send_to(board_sock_, board_port_, b);
        } else {
          look_at_state(b);
          send_to(bridge_sock_, bridge_port_, b);
        }
      }
    }
  }

  void look_at_command(const Bytes& b) {
    can::udp::Datagram d;
    if (can::udp::parse_datagram(b, d) != can::udp::DatagramError::kNone) return;
    if (d.frames[0].id != can::ids::kJointCommand) return;
    // A fresh decoder per datagram: one datagram is one whole command.
    can::Decoder decoder(can::Role::kBoard, layout_);
    can::Frame hello;
    can::make_hello({can::Role::kHost, can::kProtocolVersion, layout_, 200}, hello);
    decoder.feed(hello);
    for (std::size_t i = 0; i < d.count; ++i) {
      if (decoder.feed(d.frames[i]).ready == can::Message::kJointCommand) {
        std::lock_guard<std::mutex> l(mutex_);
        commands_.push_back({b, decoder.joint_command()});
      }
    }
  }

  void look_at_state(const Bytes& b) {
    can::udp::Datagram d;
    if (can::udp::parse_datagram(b, d) != can::udp::DatagramError::kNone) return;
    if (d.frames[0].id != can::ids::kState) return;
    ++states_forwarded_;
    std::lock_guard<std::mutex> l(mutex_);
    latest_state_ = b;
  }

  std::uint16_t bridge_port_, board_port_;
  can::Layout layout_;
  int bridge_sock_ = -1, board_sock_ = -1;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> states_forwarded_{0};
  std::mutex mutex_;
  std::vector<Command> commands_;
  Bytes latest_state_;
  std::thread thread_;
};

class BridgeReplay : public SimBoardBridge {
 protected:
  void before_processes() override {
    if (on_socketcan()) GTEST_SKIP() << "a relay on the UDP path; this run is on SocketCAN";
    const auto [bridge_side, board_side] = test_ports(10);
    ASSERT_NE(bridge_side, 0);
    bridge_peer_port_ = bridge_side;
    board_peer_port_ = board_side;
    auto d = tbt::robot::Description::load(robot_dir_);
    ASSERT_TRUE(d) << d.error().message;
    const can::Layout layout{can::BusMode::kClassic, static_cast<std::uint8_t>(d->motor_count()),
                             static_cast<std::uint8_t>(d->sensor_count())};
    relay_ = std::make_unique<Relay>(bridge_side, board_side, bridge_port_, board_port_, layout);
    ASSERT_TRUE(relay_->ok()) << "the relay's ports are taken";
  }
  void TearDown() override {
    SimBoardBridge::TearDown();
    relay_.reset();
  }
  std::unique_ptr<Relay> relay_;
};

TEST_F(BridgeReplay, AReplayedDatagramDoesNotMoveTheBoard) {
  const auto neck = static_cast<std::size_t>(motor("m00.neckY"));
  ASSERT_TRUE(client_->step(300));
  // A first command, captured on its way to the board.
  ASSERT_TRUE(client_->command({"m00.neckY"}, {0.5}));
  ASSERT_TRUE(client_->step(600));
  ASSERT_NEAR(position("m00.neckY"), 0.5, 0.03);
  const auto old_command = relay_->command_with(neck, 0.5);
  ASSERT_TRUE(old_command) << "the relay saw no command datagram with the neck at 0.5";
  const Bytes old_state = relay_->latest_state();  // the board saying "the neck is at 0.5"
  ASSERT_FALSE(old_state.empty());

  // A second command, and the bridge holding it once the motion is over: from here on it sends
  // no command, so nothing would undo a replayed one.
  ASSERT_TRUE(client_->command({"m00.neckY"}, {-0.3}));
  ASSERT_TRUE(client_->step(1200));
  ASSERT_TRUE(bridge_says("safety", "holding"));
  ASSERT_NEAR(position("m00.neckY"), -0.3, 0.03);

  // The first command again, from the address the board takes for the bridge's. Its cycle
  // counter is not the last command's, so only the window can tell it is old.
  relay_->replay_to_board(old_command->bytes);
  ASSERT_TRUE(client_->step(600));
  EXPECT_NEAR(position("m00.neckY"), -0.3, 0.03) << "a replayed command datagram moved the board";
  EXPECT_TRUE(sim_says("board_mode", "running"));

  // The other way: the board's old state again, to the bridge. Counted as a replay, not
  // delivered (the decoder counts no more states than went through the path), and the same bytes
  // from anyone else are foreign, as they always were.
  relay_->replay_to_bridge(old_state);
  auto d = bridge_counter_at_least("datagrams_replayed", 1);
  ASSERT_TRUE(d) << "the bridge did not count the replayed state datagram";
  EXPECT_EQ(number(*d, "datagrams_replayed"), 1);
  EXPECT_EQ(number(*d, "datagrams_replayed"),
            number(*d, "datagrams_duplicate") + number(*d, "datagrams_too_old"));
  EXPECT_EQ(number(*d, "datagrams_stale_session"), 0);
  EXPECT_LE(number(*d, "decoder.states"), static_cast<double>(relay_->states_forwarded()))
      << "the replayed state was delivered";
  EXPECT_EQ(number(*d, "peer_sessions"), 1);
  EXPECT_EQ(number(*d, "datagrams_lost"), 0);
  const int stranger = bound_socket(0);
  ASSERT_GE(stranger, 0);
  send_to(stranger, bridge_port_, old_state);
  ::close(stranger);
  auto f = bridge_counter_at_least("datagrams_foreign", 1);
  ASSERT_TRUE(f);
  EXPECT_EQ(number(*f, "datagrams_replayed"), 1);
  // Still following fresh commands.
  ASSERT_TRUE(client_->command({"m00.neckY"}, {0.2}));
  ASSERT_TRUE(client_->step(600));
  EXPECT_NEAR(position("m00.neckY"), 0.2, 0.03);
}

}  // namespace

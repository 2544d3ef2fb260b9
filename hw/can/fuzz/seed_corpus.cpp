// Writes the fuzzers' seed corpora: for the decoder, valid sessions (both sides, both bus modes,
// two robot sizes) made by the codec itself, so the fuzzer starts from inputs that reach every
// decoder path; for the datagram parser, the datagrams the transport sends in such sessions (a
// state cycle, a command, a heartbeat; classic and FD), in order, replayed, and from a restarted
// peer.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "datagram_fuzz_input.hpp"
#include "fuzz_input.hpp"
#include "tbt/can/codec.hpp"
#include "tbt/can/udp_datagram.hpp"

namespace {

using namespace tbt::can;
using Bytes = std::vector<std::uint8_t>;

FullState sample_state(int k) {
  FullState s;
  s.board_time_us = 1000u * static_cast<unsigned>(k);
  s.pedal.pressed = k % 2 == 1;
  for (std::size_t i = 0; i < kMaxServos; ++i) {
    s.servos[i] = {0.1f * static_cast<float>(i) - 1.0f, 0.3f * k, -0.1f};
  }
  s.imu.angular_velocity = {0.1f, -0.2f, 0.3f};
  s.imu.linear_acceleration = {0.0f, 0.0f, 9.81f};
  for (std::size_t i = 0; i < kMaxSensors; ++i) s.tactile.pressure[i] = (i % 7) / 7.0f;
  return s;
}

void add(Bytes& out, const Frame& f) {
  fuzz::write_frame(out, f);
}
void add(Bytes& out, const FrameBatch& b) {
  for (std::size_t i = 0; i < b.size; ++i) add(out, b.frames[i]);
}

Bytes session(Role side, const Layout& layout, bool handshake) {
  Bytes out{fuzz::config_byte(side, layout.mode, handshake),
            static_cast<std::uint8_t>(layout.servo_count - 1), layout.sensor_count};
  const Role peer = side == Role::kHost ? Role::kBoard : Role::kHost;
  Frame f;
  if (!handshake) {
    make_hello(Hello{peer, kProtocolVersion, layout, 200}, f);
    add(out, f);
  }
  make_heartbeat(Heartbeat{peer, 1, 0, 10}, f);
  add(out, f);
  FrameBatch batch;
  if (side == Role::kHost) {
    make_board_status(BoardStatus{BoardMode::kRunning, FaultCode::kNone, 0, 0, 74, 30}, f);
    add(out, f);
    make_fault(layout, Fault{FaultCode::kServoOverTemp, 0, true, 71, 1}, f);
    add(out, f);
    for (int k = 0; k < 3; ++k) {
      encode_state(layout, sample_state(k), static_cast<std::uint8_t>(k), batch);
      add(out, batch);
    }
  } else {
    make_emergency_stop(EmergencyStop{EstopAction::kStop, EstopSource::kHost, 0}, f);
    add(out, f);
    make_emergency_stop(EmergencyStop{EstopAction::kRelease, EstopSource::kOperator, kReleaseKey},
                        f);
    add(out, f);
    ComplianceCommand c;
    c.modes[1] = JointMode::kCompliant;
    c.modes[2] = JointMode::kTorqueOff;
    make_compliance(layout, c, f);
    add(out, f);
    for (int k = 0; k < 3; ++k) {
      JointCommand cmd;
      for (std::size_t i = 0; i < kMaxServos; ++i) cmd.targets[i] = {0.05f * k, 1.0f};
      encode_joint_command(layout, cmd, static_cast<std::uint8_t>(k), batch);
      add(out, batch);
    }
  }
  make_heartbeat(Heartbeat{peer, 2, 1, 110}, f);
  add(out, f);
  return out;
}

void write_file(const std::filesystem::path& path, const Bytes& bytes) {
  std::ofstream(path, std::ios::binary)
      .write(reinterpret_cast<const char*>(bytes.data()),
             static_cast<std::streamsize>(bytes.size()));
}

// The datagrams one side sends in a session: `nonce`, numbered from `first`.
std::vector<Bytes> datagrams(BusMode mode, bool board, std::uint64_t nonce, std::uint64_t first) {
  const Layout layout = m3neony_layout(mode);
  std::vector<FrameBatch> batches;
  FrameBatch batch;
  Frame f;
  make_hello(Hello{board ? Role::kBoard : Role::kHost, kProtocolVersion, layout, 200}, f);
  batch.size = 1;
  batch.frames[0] = f;
  batches.push_back(batch);
  make_heartbeat(Heartbeat{board ? Role::kBoard : Role::kHost, 1, 0, 10}, f);
  batch.frames[0] = f;
  batches.push_back(batch);
  for (int k = 0; k < 2; ++k) {
    if (board) {
      encode_state(layout, sample_state(k), static_cast<std::uint8_t>(k), batch);
    } else {
      JointCommand cmd;
      for (std::size_t i = 0; i < kMaxServos; ++i) cmd.targets[i] = {0.05f * k, 1.0f};
      encode_joint_command(layout, cmd, static_cast<std::uint8_t>(k), batch);
    }
    batches.push_back(batch);
  }
  std::vector<Bytes> out;
  for (const FrameBatch& b : batches) {
    Bytes d(udp::kMaxDatagramLen);
    d.resize(udp::encode_datagram(nonce, first + out.size(),
                                  std::span<const Frame>(b.frames.data(), b.size), d));
    out.push_back(d);
  }
  return out;
}

int write_datagram_seeds(const std::filesystem::path& dir) {
  std::filesystem::create_directories(dir);
  int n = 0;
  for (BusMode mode : {BusMode::kClassic, BusMode::kFd}) {
    for (bool board : {false, true}) {
      const auto a = datagrams(mode, board, 0x0123456789ABCDEFull, 0);
      const auto b = datagrams(mode, board, udp::fuzz::nonce_of(7), 0);
      Bytes in_order, replayed, restarted;
      for (const Bytes& d : a) udp::fuzz::write_datagram(in_order, d.data(), d.size());
      // Each datagram twice, then the first again: duplicates and a too old one.
      for (const Bytes& d : a) {
        udp::fuzz::write_datagram(replayed, d.data(), d.size());
        udp::fuzz::write_datagram(replayed, d.data(), d.size());
      }
      udp::fuzz::write_datagram(replayed, a[0].data(), a[0].size());
      // A session, a restart, and the old session's datagrams again (stale).
      for (const Bytes& d : a) udp::fuzz::write_datagram(restarted, d.data(), d.size());
      for (const Bytes& d : b) udp::fuzz::write_datagram(restarted, d.data(), d.size());
      for (const Bytes& d : a) udp::fuzz::write_datagram(restarted, d.data(), d.size());
      for (const Bytes* s : {&in_order, &replayed, &restarted})
        write_file(dir / ("datagrams-" + std::to_string(n++)), *s);
    }
  }
  // The window alone: sessions that collide, reordering, and numbers at the top.
  Bytes window;
  for (std::uint8_t nonce : {1, 2, 1, 3}) {
    for (std::uint8_t seq : {0, 1, 3, 2, 2, 70, 5, 69}) udp::fuzz::write_offer(window, nonce, seq);
  }
  window.insert(window.end(), {5, 9, 3, 4, 5, 9, 0});  // op 2 (kLastSeq - byte), nonce 9
  write_file(dir / ("window-" + std::to_string(n++)), window);
  std::printf("%d datagram seeds in %s\n", n, dir.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2 && argc != 3) {
    std::fprintf(stderr, "usage: %s DIR [DATAGRAM_DIR]\n", argv[0]);
    return 2;
  }
  if (argc == 3 && write_datagram_seeds(argv[2]) != 0) return 1;
  const std::filesystem::path dir = argv[1];
  std::filesystem::create_directories(dir);
  int n = 0;
  for (Role side : {Role::kHost, Role::kBoard}) {
    for (BusMode mode : {BusMode::kClassic, BusMode::kFd}) {
      for (Layout layout : {m3neony_layout(mode), Layout{mode, 2, 3}}) {
        for (bool handshake : {false, true}) {
          write_file(dir / ("seed-" + std::to_string(n++)), session(side, layout, handshake));
        }
      }
    }
  }
  std::printf("%d seeds in %s\n", n, dir.c_str());
  return 0;
}

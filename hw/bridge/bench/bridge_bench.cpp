// Frame-in to topic-out latency of the real tbt-bridge over the UDP transport, against a plain
// UDP echo through a second process, measured in the same run (interleaved rounds).
//
// The bench plays the board: it handshakes with a tbt-bridge it starts, then sends one state
// cycle per sample (one datagram, as the sim-as-board does) and takes the time until the state
// arrives on rt/joint_states and on rt/tbt/tactile at its own subscriber (the sample's number is
// written into servo positions and pressures). The baseline sends a datagram of the same size to
// an echo process and takes the time until it is back: two UDP hops and one process wake-up,
// where the bridge path is one UDP hop, decode, DDS write and one DDS hop (UDP on loopback).
//
//   tbt_bridge_bench [--samples N] [--rounds R] [--rate HZ] [--fd]
#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "tbt/bench/machine_load.hpp"
#include "tbt/can/codec.hpp"
#include "tbt/can/decoder.hpp"
#include "tbt/can/transport.hpp"
#include "tbt/can/udp_datagram.hpp"
#include "tbt/cli/args.hpp"
#include "tbt/dds/participant.hpp"

namespace {

using Clock = std::chrono::steady_clock;
using namespace tbt::can;
using std::chrono::microseconds;
using std::chrono::milliseconds;

std::uint16_t free_port() {
  auto t = open_transport("udp://127.0.0.1:0?peer=127.0.0.1:9");
  if (!t) return 0;
  const std::string d = (*t)->describe();  // "udp 127.0.0.1:PORT -> ..."
  const auto colon = d.find(':');
  return static_cast<std::uint16_t>(std::stoi(d.substr(colon + 1)));
}

// The baseline's second process: echoes every datagram back to where it came from.
[[noreturn]] void echo_loop(std::uint16_t port) {
  const int s = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(port);
  if (::bind(s, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0) _exit(1);
  std::vector<std::uint8_t> buf(65536);
  for (;;) {
    sockaddr_in from{};
    socklen_t len = sizeof(from);
    const ssize_t n =
        ::recvfrom(s, buf.data(), buf.size(), 0, reinterpret_cast<sockaddr*>(&from), &len);
    if (n > 0)
      ::sendto(s, buf.data(), static_cast<std::size_t>(n), 0, reinterpret_cast<sockaddr*>(&from),
               len);
  }
}

pid_t spawn(const std::vector<std::string>& args) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

struct Stats {
  double p50 = 0, p90 = 0, p99 = 0, max = 0;
  std::size_t n = 0;
};
Stats stats(std::vector<double> v) {
  Stats s;
  s.n = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  auto at = [&](double q) {
    return v[std::min(v.size() - 1, static_cast<std::size_t>(q * v.size()))];
  };
  s.p50 = at(0.5);
  s.p90 = at(0.9);
  s.p99 = at(0.99);
  s.max = v.back();
  return s;
}

// Sample numbers ride in the state: a byte per servo position (0.004 rad per unit, exact on the
// wire's 4e-4 rad grid) and per pressure (1/255 per unit on classic, exact).
constexpr int kIdBytes = 3;
void put_id(FullState& s, std::uint32_t id) {
  for (int k = 0; k < kIdBytes; ++k) {
    const auto b = static_cast<float>((id >> (8 * k)) & 0xFF);
    s.servos[k].position = b * 0.004f;
    s.tactile.pressure[k] = b / 255.0f;
  }
}

}  // namespace

int main(int argc, char** argv) {
  const auto load0 = tbt::bench::load_snapshot();
  auto args = tbt::cli::Args::parse(argc, argv, {"samples", "rounds", "rate"}, {"fd", "help"});
  if (!args || args->flag("help")) {
    std::fprintf(stderr, "usage: tbt_bridge_bench [--samples N] [--rounds R] [--rate HZ] [--fd]\n");
    return args ? 0 : 2;
  }
  const int samples = static_cast<int>(args->number("samples", 2000, 10, 1e6).value_or(2000));
  const int rounds = static_cast<int>(args->number("rounds", 4, 1, 100).value_or(4));
  const double rate = args->number("rate", 200, 1, 5000).value_or(200);
  const bool fd = args->flag("fd");
  const auto period =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / rate));
  const Layout layout = m3neony_layout(fd ? BusMode::kFd : BusMode::kClassic);

  // Processes first (no fork after the DDS participant exists).
  const std::uint16_t echo_port = free_port(), bridge_port = free_port(), board_port = free_port(),
                      probe_port = free_port();
  const pid_t echo = ::fork();
  if (echo == 0) echo_loop(echo_port);
  const std::string q = fd ? "&fd=1" : "";
  const pid_t bridge = spawn({TBT_BRIDGE_EXE, "--can",
                              "udp://127.0.0.1:" + std::to_string(bridge_port) +
                                  "?peer=127.0.0.1:" + std::to_string(board_port) + q,
                              "--board-timeout", "5", "--quiet"});
  auto cleanup = [&] {
    ::kill(bridge, SIGTERM);
    ::kill(echo, SIGKILL);
    ::waitpid(bridge, nullptr, 0);
    ::waitpid(echo, nullptr, 0);
  };

  auto board_t = open_transport("udp://127.0.0.1:" + std::to_string(board_port) +
                                "?peer=127.0.0.1:" + std::to_string(bridge_port) + q);
  auto probe_t = open_transport("udp://127.0.0.1:" + std::to_string(probe_port) +
                                "?peer=127.0.0.1:" + std::to_string(echo_port) + q);
  if (!board_t || !probe_t) {
    std::fprintf(stderr, "bench: %s\n",
                 (!board_t ? board_t.error() : probe_t.error()).message.c_str());
    cleanup();
    return 1;
  }
  auto& board = **board_t;
  auto& probe = **probe_t;

  // The subscriber: arrival times by sample number.
  const std::size_t total = static_cast<std::size_t>(samples) + 100;
  std::vector<std::atomic<std::int64_t>> joint_at(total), tactile_at(total);
  for (auto& a : joint_at) a = 0;
  for (auto& a : tactile_at) a = 0;
  auto participant = tbt::dds::Participant::create({.name = "tbt-bridge-bench"});
  if (!participant) {
    std::fprintf(stderr, "bench: %s\n", participant.error().message.c_str());
    cleanup();
    return 1;
  }
  auto now_ns = [] { return Clock::now().time_since_epoch().count(); };
  auto joints =
      (*participant)->make_reader(tbt::topics::kJointStates, [&](const auto& j, const auto&) {
        if (j.position().size() < kIdBytes) return;
        std::uint32_t id = 0;
        for (int k = 0; k < kIdBytes; ++k)
          id |= static_cast<std::uint32_t>(std::lround(j.position()[k] / 0.004)) << (8 * k);
        if (id < total) joint_at[id] = now_ns();
      });
  auto tactile =
      (*participant)->make_reader(tbt::topics::kTactile, [&](const auto& t, const auto&) {
        if (t.pressure().size() < kIdBytes) return;
        std::uint32_t id = 0;
        for (int k = 0; k < kIdBytes; ++k)
          id |= static_cast<std::uint32_t>(std::lround(t.pressure()[k] * 255.0)) << (8 * k);
        if (id < total) tactile_at[id] = now_ns();
      });
  std::mutex diag_mutex;
  tbt_msgs::msg::dds_::Diagnostics_ bridge_diag;
  auto diag =
      (*participant)->make_reader(tbt::topics::kDiagnostics, [&](const auto& d, const auto&) {
        if (d.process() != "tbt-bridge") return;
        std::lock_guard<std::mutex> l(diag_mutex);
        bridge_diag = d;
      });
  if (!joints || !tactile || !diag) {
    cleanup();
    return 1;
  }

  // Board side: handshake, then heartbeats and draining whatever the bridge sends.
  Decoder decoder(Role::kBoard, layout);
  std::uint16_t hb_seq = 0;
  auto last_hb = Clock::now() - std::chrono::seconds(1);
  std::uint8_t cycle = 0;
  std::uint32_t board_us = 0;
  auto service = [&] {
    Frame f;
    while (board.receive(f, microseconds(0)) == IoStatus::kOk) {
      if (decoder.feed(f).ready == Message::kHello) {
        Frame h;
        make_hello({Role::kBoard, kProtocolVersion, layout, static_cast<std::uint16_t>(rate)}, h);
        board.send(h);
      }
    }
    if (decoder.connected() && Clock::now() - last_hb >= milliseconds(100)) {
      Frame h;
      make_heartbeat({Role::kBoard, hb_seq++, decoder.heartbeat().seq, 0}, h);
      board.send(h);
      last_hb = Clock::now();
    }
  };
  auto send_state = [&](std::uint32_t id) {
    FullState s;
    s.board_time_us = board_us;
    board_us += 5000;
    put_id(s, id);
    FrameBatch b;
    encode_state(layout, s, cycle++, b);
    const auto t = now_ns();
    board.send(std::span<const Frame>(b.frames.data(), b.size));
    return t;
  };

  // Warm up: connected, and the subscriber matched and receiving (best effort drops samples
  // sent before discovery completes).
  const auto deadline = Clock::now() + std::chrono::seconds(30);
  std::uint32_t warm = 0;
  while (Clock::now() < deadline) {
    service();
    if (decoder.connected()) {
      send_state(total - 1 - (warm++ % 50));
      if (joint_at[total - 1].load() != 0 || warm > 2000) break;
    }
    std::this_thread::sleep_for(milliseconds(5));
  }
  if (joint_at[total - 1].load() == 0) {
    std::fprintf(stderr, "bench: the bridge never published (connected: %d)\n",
                 decoder.connected());
    cleanup();
    return 1;
  }

  // Interleaved rounds: bridge samples, then echo samples, each paced at `rate`.
  std::vector<std::int64_t> sent_at(total, 0);
  std::vector<double> echo_us;
  std::vector<std::uint8_t> datagram(udp::kMaxDatagramLen);
  FrameBatch same;
  encode_state(layout, FullState{}, 0, same);
  const std::size_t echo_len =
      udp::encode_datagram(0, 0, std::span<const Frame>(same.frames.data(), same.size), datagram);
  const int per_round = samples / rounds;
  std::uint32_t id = 0;
  for (int r = 0; r < rounds; ++r) {
    auto next = Clock::now();
    for (int i = 0; i < per_round; ++i, ++id) {
      service();
      sent_at[id] = send_state(id);
      next += period;
      std::this_thread::sleep_until(next);
    }
    for (int i = 0; i < per_round; ++i) {
      service();
      Frame f;
      const auto t0 = Clock::now();
      probe.send(std::span<const Frame>(same.frames.data(), same.size));
      // The echo comes back as the same frames; the first one is enough to time it.
      if (probe.receive(f, milliseconds(1000)) == IoStatus::kOk) {
        echo_us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
        while (probe.receive(f, microseconds(0)) == IoStatus::kOk) {
        }
      }
      next += period;
      std::this_thread::sleep_until(next);
    }
  }
  // Let the last samples arrive.
  const auto drain_end = Clock::now() + milliseconds(1200);  // and one diagnostics period
  while (Clock::now() < drain_end) {
    service();
    std::this_thread::sleep_for(milliseconds(5));
  }
  std::vector<double> joint_us, tactile_us;
  std::size_t joint_lost = 0, tactile_lost = 0;
  for (std::uint32_t i = 0; i < id; ++i) {
    const auto j = joint_at[i].load(), t = tactile_at[i].load();
    if (j)
      joint_us.push_back((j - sent_at[i]) / 1000.0);
    else
      ++joint_lost;
    if (t)
      tactile_us.push_back((t - sent_at[i]) / 1000.0);
    else
      ++tactile_lost;
  }
  const Stats e = stats(echo_us), js = stats(joint_us), ts = stats(tactile_us);
  std::printf(
      "tbt-bridge latency, %s (%zu frames per state, %zu B per datagram), %d samples per path "
      "at %.0f Hz in %d interleaved rounds\n\n",
      fd ? "CAN FD layout" : "classic layout", same.size, echo_len, id, rate, rounds);
  std::printf("| path | samples | lost | p50 us | p90 us | p99 us | max us | p50 vs echo |\n");
  std::printf("|---|---:|---:|---:|---:|---:|---:|---:|\n");
  auto row = [&](const char* name, const Stats& s, std::size_t lost) {
    std::printf("| %s | %zu | %zu | %.1f | %.1f | %.1f | %.1f | %.2fx |\n", name, s.n, lost, s.p50,
                s.p90, s.p99, s.max, e.p50 > 0 ? s.p50 / e.p50 : 0.0);
  };
  row("plain UDP echo, round trip via a 2nd process (baseline)", e, 0);
  row("tbt-bridge: state frames in -> rt/joint_states out", js, joint_lost);
  row("tbt-bridge: state frames in -> rt/tbt/tactile out", ts, tactile_lost);
  {
    // Where lost samples went: datagrams the bridge never got, or DDS samples a keep-last-1
    // subscriber did not take in time.
    std::lock_guard<std::mutex> l(diag_mutex);
    auto v = [&](const char* key) {
      for (const auto& kv : bridge_diag.values())
        if (kv.key() == key) return kv.value();
      return std::string("?");
    };
    std::printf(
        "\nbridge (its last diagnostics): states_published %s, datagrams_lost %s, "
        "decoder.missed_cycles %s, decoder.rejected %s\n",
        v("states_published").c_str(), v("datagrams_lost").c_str(),
        v("decoder.missed_cycles").c_str(), v("decoder.rejected").c_str());
  }
  // A loss on a quiet machine is a fault to look into; on a loaded one, the scheduler's.
  tbt::bench::print_load_verdict(load0);
  joints->reset();
  tactile->reset();
  diag->reset();
  participant->reset();
  cleanup();
  return 0;
}

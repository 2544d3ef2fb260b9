// Recorder benchmark (prints a table). 1) Offline: MCAP write throughput of tactile-sized
// messages (none / lz4 / zstd) against a plain sequential fwrite of the same bytes, same run.
// 2) Live: tbt-sim at full rates (tactile 1 kHz, joint states and IMU 500 Hz) recorded for
// --seconds; losses are the writers' sequence gaps the recorder saw.
//   tbt_recorder_bench [--seconds S] [--messages N]
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <random>

#include "recording.hpp"
#include "tbt/bench/machine_load.hpp"

extern char** environ;

namespace {

using Clock = std::chrono::steady_clock;

std::vector<std::uint8_t> tactile_like(std::mt19937& rng, std::uint64_t seq) {
  // What TactileFrame_ CDR looks like: header, seq, 90 floats of small noisy pressures.
  std::vector<std::uint8_t> b = {0x00, 0x01, 0x00, 0x00};
  b.resize(4 + 32 + 8 + 4 + 90 * 4);
  std::memcpy(b.data() + 36, &seq, 8);
  std::normal_distribution<float> noise(0.0F, 0.004F);
  for (int i = 0; i < 90; ++i) {
    float v = std::max(0.0F, noise(rng) + (i > 80 ? 0.3F : 0.0F));
    std::memcpy(b.data() + 48 + i * 4, &v, 4);
  }
  return b;
}

double offline(tbt::mcap::Compression c, const std::vector<std::vector<std::uint8_t>>& msgs,
               const std::filesystem::path& p, std::uint64_t* size) {
  auto w = tbt::mcap::Writer::open(p, {c, 1 << 20, "", "bench"});
  const auto s =
      (*w)->add_schema("tbt_msgs::msg::dds_::TactileFrame_", "omgidl", tbt::recorder::idl_text());
  const auto ch = (*w)->add_channel(s, "rt/tbt/tactile", "cdr");
  const auto t0 = Clock::now();
  std::uint64_t t = 0;
  for (const auto& m : msgs)
    (void)(*w)->write(ch, static_cast<std::uint32_t>(t), t * 1000000, t * 1000000, m), ++t;
  (void)(*w)->close();
  const double s_elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
  *size = std::filesystem::file_size(p);
  return msgs.size() / s_elapsed;
}

double plain(const std::vector<std::vector<std::uint8_t>>& msgs, const std::filesystem::path& p,
             std::uint64_t* size) {
  const auto t0 = Clock::now();
  std::FILE* f = std::fopen(p.c_str(), "wb");
  for (const auto& m : msgs) std::fwrite(m.data(), 1, m.size(), f);
  std::fflush(f);
  ::fsync(fileno(f));
  std::fclose(f);
  const double s = std::chrono::duration<double>(Clock::now() - t0).count();
  *size = std::filesystem::file_size(p);
  return msgs.size() / s;
}

}  // namespace

int main(int argc, char** argv) {
  double seconds = 10;
  std::size_t n = 200000;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--seconds") == 0) seconds = std::atof(argv[i + 1]);
    if (std::strcmp(argv[i], "--messages") == 0) n = std::strtoull(argv[i + 1], nullptr, 10);
  }
  const auto dir =
      std::filesystem::temp_directory_path() / ("tbt_recorder_bench_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::mt19937 rng(1);
  std::vector<std::vector<std::uint8_t>> msgs;
  for (std::size_t i = 0; i < n; ++i) msgs.push_back(tactile_like(rng, i));
  std::printf("offline write, %zu tactile-sized messages (%zu B each)\n", n, msgs[0].size());
  std::printf("%-22s %14s %10s %12s\n", "writer", "messages/s", "ratio", "file MB");
  std::uint64_t size = 0;
  const double base = plain(msgs, dir / "plain.bin", &size);
  std::printf("%-22s %14.0f %10.2f %12.1f\n", "plain fwrite (baseline)", base, 1.0, size / 1e6);
  for (auto c : {tbt::mcap::Compression::kNone, tbt::mcap::Compression::kLz4,
                 tbt::mcap::Compression::kZstd}) {
    const double r = offline(c, msgs, dir / "bench.mcap", &size);
    std::printf("%-22s %14.0f %10.2f %12.1f\n",
                (std::string("mcap ") +
                 (c == tbt::mcap::Compression::kNone ? "none" : tbt::mcap::to_string(c)))
                    .c_str(),
                r, r / base, size / 1e6);
  }

  // Live: the simulator at full rates on a domain of its own. The load verdict covers this part
  // only (the offline writes keep one core busy by design).
  const auto load0 = tbt::bench::load_snapshot();
  const std::string domain = "231";
  setenv("TBT_DOMAIN_ID", domain.c_str(), 1);
  const char* sim_argv[] = {TBT_SIM_EXE, "--tactile-rate", "1000", "--joint-rate",
                            "500",       "--imu-rate",     "500",  "--quiet",
                            nullptr};
  pid_t sim = -1;
  if (posix_spawn(&sim, TBT_SIM_EXE, nullptr, nullptr, const_cast<char**>(sim_argv), environ) !=
      0) {
    std::fprintf(stderr, "cannot start %s\n", TBT_SIM_EXE);
    return 1;
  }
  auto participant = tbt::dds::Participant::create({});
  if (!participant) return 1;
  tbt::recorder::RecordOptions o;
  o.out = dir / "live.mcap";
  o.topics = {"rt/tbt/tactile", "rt/joint_states", "rt/imu"};
  auto rec = tbt::recorder::Recorder::start(**participant, o);
  if (!rec) return 1;
  std::this_thread::sleep_for(
      std::chrono::duration<double>(seconds));  // a benchmark's measuring window, not a wait
  auto stats = (*rec)->stats();
  (void)(*rec)->stop();
  kill(sim, SIGTERM);
  waitpid(sim, nullptr, 0);
  std::printf("\nlive, tbt-sim at tactile 1 kHz, joint states and IMU 500 Hz, %.0f s\n", seconds);
  std::printf("%-18s %10s %10s %8s\n", "topic", "received", "rate Hz", "lost");
  for (const auto& [t, s] : stats) {
    std::printf("%-18s %10llu %10.1f %8llu\n", t.c_str(),
                static_cast<unsigned long long>(s.received), s.received / seconds,
                static_cast<unsigned long long>(s.lost));
  }
  // A loss on a quiet machine is a fault to look into; on a loaded one, the scheduler's.
  tbt::bench::print_load_verdict(load0);
  std::filesystem::remove_all(dir);
  return 0;
}

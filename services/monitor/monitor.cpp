// tbt-monitor: a live console summary of what is on the bus — per-topic rates, the tactile skin,
// the joints, the IMU and each process's diagnostics. Works the same against tbt-sim or a board.
#include <Eigen/Geometry>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <mutex>
#include <string>

#include "tbt/cli/program.hpp"
#include "tbt/core/text.hpp"

namespace {

constexpr const char* kUsage =
    "usage: tbt-monitor [--domain N] [--profiles FILE] [--count N]\n"
    "  prints a summary of the bus every second (N times; default: until Ctrl-C)\n";

namespace tmsg = tbt_msgs::msg::dds_;
namespace smsg = sensor_msgs::msg::dds_;

// Text from the bus may hold any bytes and any length: what reaches the console is valid UTF-8,
// without control characters, at most `max` bytes.
std::string printable(const std::string& text, std::size_t max = 80) {
  std::string out = tbt::to_valid_utf8(text);
  for (auto& c : out) {
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = '?';
  }
  if (out.size() > max) {
    std::size_t cut = max;
    while (cut > 0 && (static_cast<unsigned char>(out[cut]) & 0xC0) == 0x80) --cut;
    out = out.substr(0, cut) + "...";
  }
  return out;
}

// Diagnostics sources listed at once, and how long a silent one stays listed.
constexpr std::size_t kMaxSources = 32;
constexpr auto kSourceTimeout = std::chrono::seconds(5);

struct Source {
  std::string line;
  std::chrono::steady_clock::time_point seen;
};

struct State {
  std::mutex mutex;
  std::map<std::string, std::uint64_t> counts;
  std::vector<float> pressure;
  std::uint64_t tactile_seq = 0, tactile_lost = 0;
  std::vector<std::string> joint_names;
  std::vector<double> joint_pos;
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d accel = Eigen::Vector3d::Zero();
  std::map<std::string, Source> diagnostics;  // process@host:pid -> one-line summary
  std::uint64_t sources_ignored = 0;          // samples from sources beyond kMaxSources
  std::string last_interpretation;
  std::uint64_t examples = 0;
};

}  // namespace

int main(int argc, char** argv) {
  const tbt::cli::Program program("tbt-monitor", kUsage);
  auto args = program.parse(argc, argv, {"count"}, {"once"});
  if (!args) return program.usage_error(args.error().message);
  if (args->flag("help")) return program.help();
  auto count = args->number("count", 0, 0, 1e9);
  if (!count) return program.usage_error(count.error().message);
  auto bus = program.bus_options(*args);
  if (!bus) return program.usage_error(bus.error().message);
  auto participant = program.join_bus(*bus);
  if (!participant) return program.fail(participant.error());
  State st;
  auto& p = **participant;
  auto tactile =
      p.make_reader(tbt::topics::kTactile, [&](const tmsg::TactileFrame_& f, const auto&) {
        std::lock_guard<std::mutex> l(st.mutex);
        ++st.counts["tactile"];
        if (st.tactile_seq != 0 && f.seq() > st.tactile_seq + 1)
          st.tactile_lost += f.seq() - st.tactile_seq - 1;
        st.tactile_seq = f.seq();
        st.pressure = f.pressure();
      });
  auto joints =
      p.make_reader(tbt::topics::kJointStates, [&](const smsg::JointState_& j, const auto&) {
        std::lock_guard<std::mutex> l(st.mutex);
        ++st.counts["joint_states"];
        st.joint_names = j.name();
        st.joint_pos = j.position();
      });
  auto imu = p.make_reader(tbt::topics::kImu, [&](const smsg::Imu_& m, const auto&) {
    std::lock_guard<std::mutex> l(st.mutex);
    ++st.counts["imu"];
    st.orientation = Eigen::Quaterniond(m.orientation().w(), m.orientation().x(),
                                        m.orientation().y(), m.orientation().z());
    st.accel = {m.linear_acceleration().x(), m.linear_acceleration().y(),
                m.linear_acceleration().z()};
  });
  auto diag =
      p.make_reader(tbt::topics::kDiagnostics, [&](const tmsg::Diagnostics_& d, const auto&) {
        std::string line = "level " + std::to_string(d.level());
        if (!d.message().empty()) line += " \"" + printable(d.message()) + "\"";
        if (d.idl_version() != tbt_msgs::msg::IDL_VERSION) {
          line += " IDL VERSION MISMATCH: it speaks " + std::to_string(d.idl_version()) +
                  ", this monitor " + std::to_string(tbt_msgs::msg::IDL_VERSION);
        }
        bool running = false;
        double factor = 0.0;
        for (const auto& kv : d.values()) {
          if (kv.key() == "mode" || kv.key() == "sim_time" || kv.key() == "real_time_factor" ||
              kv.key() == "rejected" || kv.key() == "fallen") {
            line += " " + kv.key() + "=" + printable(kv.value(), 24);
          }
          if (kv.key() == "mode") running = kv.value() == "running";
          if (kv.key() == "real_time_factor" && kv.value().size() < 32) {
            char* end = nullptr;
            const double v = std::strtod(kv.value().c_str(), &end);
            if (end != kv.value().c_str() && *end == '\0' && std::isfinite(v)) factor = v;
          }
        }
        // A simulator below real time stretches every hold and motion: said where it is read.
        if (running && factor > 0.0 && factor < 0.9) line += " BEHIND REAL TIME";
        std::lock_guard<std::mutex> l(st.mutex);
        ++st.counts["diagnostics"];
        const std::string who = printable(d.process(), 32) + "@" + printable(d.host(), 32) + ":" +
                                std::to_string(d.pid());
        auto at = st.diagnostics.find(who);
        if (at == st.diagnostics.end() && st.diagnostics.size() >= kMaxSources) {
          ++st.sources_ignored;
          return;
        }
        st.diagnostics[who] = {line, std::chrono::steady_clock::now()};
      });
  auto interp = p.make_reader(tbt::topics::kInterpretation, [&](const tmsg::Interpretation_& m,
                                                                const auto&) {
    // The joint that moves most, in degrees, and how many examples produced it.
    int top = -1;
    for (std::size_t i = 0; i < m.change().size(); ++i) {
      if (top < 0 || std::abs(m.change()[i]) > std::abs(m.change()[top])) top = static_cast<int>(i);
    }
    char line[160];
    std::snprintf(line, sizeof(line),
                  "episode %llu %s: largest change %+.1f° on motor %d from %zu examples",
                  static_cast<unsigned long long>(m.episode_id()), m.is_final() ? "final" : "live",
                  top >= 0 ? m.change()[top] * 180.0 / M_PI : 0.0, top, m.example_ids().size());
    std::lock_guard<std::mutex> l(st.mutex);
    ++st.counts["interpretation"];
    st.last_interpretation = line;
  });
  auto examples =
      p.make_reader(tbt::topics::kExamples, [&](const tmsg::TeachingExample_&, const auto&) {
        std::lock_guard<std::mutex> l(st.mutex);
        ++st.examples;
      });
  if (!tactile || !joints || !imu || !diag || !interp || !examples) {
    std::fprintf(stderr, "tbt-monitor: cannot subscribe\n");
    return 2;
  }
  std::map<std::string, std::uint64_t> last;
  std::printf("tbt-monitor on domain %d; Ctrl-C to stop\n", p.domain_id());
  std::fflush(stdout);
  for (long n = 1; !tbt::dds::ShutdownSignal::wait_for(std::chrono::seconds(1)); ++n) {
    std::lock_guard<std::mutex> l(st.mutex);
    std::string rates;
    for (const char* t : {"tactile", "joint_states", "imu", "diagnostics"}) {
      rates += std::string(" ") + t + " " + std::to_string(st.counts[t] - last[t]) + "/s";
    }
    last = st.counts;
    int pressed = 0;
    int top = -1;
    for (std::size_t i = 0; i < st.pressure.size(); ++i) {
      if (st.pressure[i] > 0.05f) ++pressed;
      if (top < 0 || st.pressure[i] > st.pressure[top]) top = static_cast<int>(i);
    }
    const Eigen::Vector3d z = st.orientation * Eigen::Vector3d::UnitZ();
    const double incl = std::acos(std::clamp(z.z(), -1.0, 1.0)) * 180.0 / M_PI;
    std::printf(
        "[%4lds]%s | skin %zu sensors, %d pressed, max %.2f (sensor %d), lost %llu | %zu joints | "
        "IMU tilt %.1f° |a| %.2f m/s²\n",
        n, rates.c_str(), st.pressure.size(), pressed, top >= 0 ? st.pressure[top] : 0.0f, top,
        static_cast<unsigned long long>(st.tactile_lost), st.joint_pos.size(), incl,
        st.accel.norm());
    const auto now = std::chrono::steady_clock::now();
    std::erase_if(st.diagnostics,
                  [&](const auto& e) { return now - e.second.seen > kSourceTimeout; });
    for (const auto& [who, source] : st.diagnostics)
      std::printf("        %s %s\n", who.c_str(), source.line.c_str());
    if (st.sources_ignored > 0) {
      std::printf("        (%llu diagnostics from more than %zu sources not listed)\n",
                  static_cast<unsigned long long>(st.sources_ignored), kMaxSources);
    }
    if (!st.last_interpretation.empty() || st.examples > 0) {
      std::printf("        interpretations %llu, examples %llu; last: %s\n",
                  static_cast<unsigned long long>(st.counts["interpretation"]),
                  static_cast<unsigned long long>(st.examples), st.last_interpretation.c_str());
    }
    std::fflush(stdout);
    if (*count > 0 && n >= static_cast<long>(*count)) break;
  }
  return 0;
}

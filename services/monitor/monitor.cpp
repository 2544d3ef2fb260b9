// tbt-monitor: a live console summary of what is on the bus — per-topic rates, the tactile skin,
// the joints, the IMU and each process's diagnostics. Works the same against tbt-sim or a board.
// By default one compact status line (rewritten in place on a terminal, so what was printed above
// it — the page's address — stays on screen) and a line of its own for each event: a process
// joins, leaves, changes level, falls behind real time. --verbose prints the whole summary every
// second.
#include <unistd.h>

#include <sys/ioctl.h>
#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "losses.hpp"
#include "tbt/cli/program.hpp"
#include "tbt/core/text.hpp"
#include "tbt/dds/source_selector.hpp"
#include "tbt/robot/description.hpp"
#include "tbt/robot_io/cog_state.hpp"

namespace {

constexpr const char* kUsage =
    "usage: tbt-monitor [--domain N] [--profiles FILE] [--count N] [--verbose] [--interval S]\n"
    "                   [--robot DIR]\n"
    "  a summary of the bus: one status line (in place on a terminal; every S seconds, 10, in a\n"
    "  log) and a line for each event (a process joins, leaves, warns, falls behind real time);\n"
    "  --verbose: the whole summary every second. --count N: stop after N seconds.\n"
    "  --robot DIR: the description whose sensor names are printed (the shipped one)\n";

namespace tmsg = tbt_msgs::msg::dds_;
namespace smsg = sensor_msgs::msg::dds_;
using Clock = std::chrono::steady_clock;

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

// At most `columns` characters of UTF-8 (a status line must not wrap: rewriting it in place
// only returns to the start of its last row).
std::string fit(const std::string& text, std::size_t columns) {
  std::size_t chars = 0;
  for (std::size_t i = 0; i < text.size(); ++i) {
    if ((static_cast<unsigned char>(text[i]) & 0xC0) == 0x80) continue;
    if (++chars > columns) return text.substr(0, i);
  }
  return text;
}

// Diagnostics sources listed at once, and how long a silent one stays listed.
constexpr std::size_t kMaxSources = 32;
constexpr auto kSourceTimeout = std::chrono::seconds(5);

struct Source {
  std::string process;  // its process name, printable
  std::string line;     // the verbose summary of its last sample
  int level = 0;
  std::string message;
  bool behind = false;
  bool announced = false;  // its join was printed; the level and lag printed last
  int announced_level = 0;
  bool announced_behind = false;
  Clock::time_point seen;
};

struct State {
  std::mutex mutex;
  std::map<std::string, std::uint64_t> counts;
  std::vector<float> pressure;
  tbt::monitor::Losses<tbt::dds::WriterKey> tactile_losses{kMaxSources, kSourceTimeout};
  std::vector<std::string> joint_names;
  std::vector<double> joint_pos;
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d accel = Eigen::Vector3d::Zero();
  std::map<std::string, Source> diagnostics;  // process@host:pid -> its last sample
  std::uint64_t sources_ignored = 0;          // samples from sources beyond kMaxSources
  std::string last_interpretation;
  std::uint64_t examples = 0;
  std::optional<double> sim_factor;  // tbt-sim's real-time factor, while running
  // The centre of mass's estimate (rt/tbt/cog_state), checked, and when it came.
  std::optional<tmsg::CogState_> cog;
  Clock::time_point cog_seen{};
  std::uint64_t cog_refused = 0;
  std::uint8_t cog_announced = tbt_msgs::msg::COG_UNKNOWN;
};

const char* cog_name(std::uint8_t state) {
  switch (state) {
    case tbt_msgs::msg::COG_BALANCED:
      return "balanced";
    case tbt_msgs::msg::COG_OFF_BALANCE:
      return "OFF BALANCE";
    case tbt_msgs::msg::COG_FALLING:
      return "FALLING";
    default:
      return "unknown";
  }
}

std::string clock_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  localtime_r(&t, &tm);
  char b[16];
  std::strftime(b, sizeof b, "%H:%M:%S", &tm);
  return b;
}

const char* level_name(int level) {
  switch (level) {
    case 0:
      return "ok";
    case 1:
      return "WARN";
    case 2:
      return "ERROR";
    default:
      return "STALE";
  }
}

}  // namespace

int main(int argc, char** argv) {
  const tbt::cli::Program program("tbt-monitor", kUsage);
  auto args = program.parse(argc, argv, {"count", "interval", "robot"}, {"once", "verbose"});
  if (!args) return program.usage_error(args.error().message);
  if (args->flag("help")) return program.help();
  auto count = args->number("count", 0, 0, 1e9);
  if (!count) return program.usage_error(count.error().message);
  auto interval = args->number("interval", 10, 1, 3600);
  if (!interval) return program.usage_error(interval.error().message);
  const bool verbose = args->flag("verbose");
  const bool tty = isatty(STDOUT_FILENO) == 1;
  auto bus = program.bus_options(*args);
  if (!bus) return program.usage_error(bus.error().message);
  // Sensor names from the robot description; numbers when it cannot be read or does not match.
  std::vector<std::string> sensor_names;
  if (auto d = tbt::robot::Description::load(args->get("robot", TBT_DEFAULT_ROBOT)); d) {
    for (const auto& s : d->sensors()) sensor_names.push_back(s.name);
  } else {
    std::fprintf(stderr, "tbt-monitor: sensors by number: %s\n", d.error().message.c_str());
  }
  auto participant = program.join_bus(*bus);
  if (!participant) return program.fail(participant.error());
  State st;
  auto& p = **participant;
  auto tactile =
      p.make_reader(tbt::topics::kTactile, [&](const tmsg::TactileFrame_& f, const auto& info) {
        std::lock_guard<std::mutex> l(st.mutex);
        ++st.counts["tactile"];
        st.tactile_losses.offer(tbt::dds::writer_of(info), f.seq(), Clock::now());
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
        const bool behind = running && factor > 0.0 && factor < 0.9;
        if (behind) line += " BEHIND REAL TIME";
        std::lock_guard<std::mutex> l(st.mutex);
        ++st.counts["diagnostics"];
        const std::string process = printable(d.process(), 32);
        const std::string who =
            process + "@" + printable(d.host(), 32) + ":" + std::to_string(d.pid());
        auto at = st.diagnostics.find(who);
        if (at == st.diagnostics.end() && st.diagnostics.size() >= kMaxSources) {
          ++st.sources_ignored;
          return;
        }
        Source& s = st.diagnostics[who];
        s.process = process;
        s.line = line;
        s.level = d.level();
        s.message = printable(d.message());
        s.behind = behind;
        s.seen = Clock::now();
        if (process == "tbt-sim") {
          st.sim_factor = running && factor > 0.0 ? std::optional<double>(factor) : std::nullopt;
        }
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
  auto cog = p.make_reader(tbt::topics::kCogState, [&](const tmsg::CogState_& c, const auto&) {
    const bool ok = !tbt::robot_io::check_cog_state(c);
    std::lock_guard<std::mutex> l(st.mutex);
    ++st.counts["cog_state"];
    if (!ok) {
      ++st.cog_refused;
      return;
    }
    st.cog = c;
    st.cog_seen = Clock::now();
  });
  if (!tactile || !joints || !imu || !diag || !interp || !examples || !cog) {
    std::fprintf(stderr, "tbt-monitor: cannot subscribe\n");
    return 2;
  }
  const auto sensor_name = [&](std::size_t i) {
    return st.pressure.size() == sensor_names.size() ? sensor_names[i]
                                                     : "sensor " + std::to_string(i);
  };
  std::map<std::string, std::uint64_t> last;
  std::printf("tbt-monitor on domain %d%s; Ctrl-C to stop\n", p.domain_id(),
              verbose ? "" : " (a status line; --verbose for the whole summary)");
  // On a terminal the status line keeps the bottom row: the rows above scroll (a scroll region,
  // as apt's progress line does), so neither the events nor the other processes' output
  // overwrite it, and the page's address printed above stays on screen.
  const bool pinned = tty && !verbose;
  int rows = 0;
  const auto terminal_size = [] {
    winsize w{};
    return ioctl(STDOUT_FILENO, TIOCGWINSZ, &w) == 0 ? std::pair<int, int>(w.ws_row, w.ws_col)
                                                     : std::pair<int, int>(0, 0);
  };
  std::FILE* out = stdout;  // the summary's buffer while it is written (below)
  const auto pin = [&](int r) {
    rows = r;
    // Room for the status row, then the region above it (DECSTBM homes the cursor: restored).
    if (rows >= 3) std::fprintf(out, "\n\033[A\0337\033[1;%dr\0338", rows - 1);
  };
  if (pinned) pin(terminal_size().first);
  std::fflush(stdout);
  const auto event = [&](const std::string& text) {
    std::fprintf(out, "%s %s\n", clock_now().c_str(), text.c_str());
  };
  for (long n = 1; !tbt::dds::ShutdownSignal::wait_for(std::chrono::seconds(1)); ++n) {
    // The summary is written into a buffer under the lock and printed after it: stdout may block
    // (a paused pager, a terminal stopped with Ctrl-S), and the callbacks wait on this lock.
    char* summary = nullptr;
    std::size_t summary_size = 0;
    std::FILE* buffer = open_memstream(&summary, &summary_size);
    out = buffer != nullptr ? buffer : stdout;
    std::unique_lock<std::mutex> l(st.mutex);
    std::map<std::string, std::uint64_t> rate;
    for (const char* t : {"tactile", "joint_states", "imu", "diagnostics"})
      rate[t] = st.counts[t] - last[t];
    last = st.counts;
    int pressed = 0;
    int top = -1;
    // Touched: what the page draws red (the soles under the robot's weight read about 0.13).
    std::vector<std::pair<float, std::size_t>> strongest;
    for (std::size_t i = 0; i < st.pressure.size(); ++i) {
      if (st.pressure[i] > 0.05f) ++pressed;
      if (st.pressure[i] >= 0.25f) strongest.emplace_back(st.pressure[i], i);
      if (top < 0 || st.pressure[i] > st.pressure[top]) top = static_cast<int>(i);
    }
    std::ranges::sort(strongest, std::greater<>());
    const Eigen::Vector3d z = st.orientation * Eigen::Vector3d::UnitZ();
    const double incl = std::acos(std::clamp(z.z(), -1.0, 1.0)) * 180.0 / M_PI;
    const auto now = Clock::now();
    st.tactile_losses.expire(now);
    // What the skin's senders lost, each counted from its own numbering.
    std::string lost = std::to_string(st.tactile_losses.total_lost());
    if (st.tactile_losses.senders().size() > 1) {
      lost += " (" + std::to_string(st.tactile_losses.senders().size()) + " senders:";
      for (const auto& [key, s] : st.tactile_losses.senders()) lost += " " + std::to_string(s.lost);
      lost += ")";
    }
    // A process silent for 5 s is gone from the list (said once); joins and changes are events.
    for (auto it = st.diagnostics.begin(); it != st.diagnostics.end();) {
      if (now - it->second.seen > kSourceTimeout) {
        if (!verbose && it->second.announced) event("- " + it->first + " left (silent for 5 s)");
        it = st.diagnostics.erase(it);
      } else {
        ++it;
      }
    }
    std::string health;
    for (auto& [who, s] : st.diagnostics) {
      if (!verbose) {
        if (!s.announced) {
          event("+ " + who + " " + s.line);
        } else if (s.level != s.announced_level) {
          event("  " + who + " level " + std::to_string(s.level) + " " + level_name(s.level) +
                (s.message.empty() ? "" : " \"" + s.message + "\""));
        } else if (s.behind != s.announced_behind) {
          event("  " + who + (s.behind ? " BEHIND REAL TIME" : " back at real time"));
        }
        s.announced = true;
        s.announced_level = s.level;
        s.announced_behind = s.behind;
      }
      if (s.level != 0) health += " " + s.process + " " + level_name(s.level);
    }
    // The centre of mass: what it says, while its estimate is fresh (a second).
    const bool cog_fresh = st.cog && now - st.cog_seen < std::chrono::seconds(1);
    std::string cog_text = "no CoG";
    if (cog_fresh) {
      char text[96];
      std::snprintf(text, sizeof text, "CoG %s %.0f mm", cog_name(st.cog->state()),
                    1000.0 * st.cog->support_margin());
      cog_text = text;
    }
    const std::uint8_t cog_state = cog_fresh ? st.cog->state() : tbt_msgs::msg::COG_UNKNOWN;
    if (!verbose && cog_state != st.cog_announced) {
      if (cog_state != tbt_msgs::msg::COG_UNKNOWN || st.cog_announced != tbt_msgs::msg::COG_UNKNOWN)
        event("  " + cog_text);
      st.cog_announced = cog_state;
    }
    if (verbose) {
      std::string rates;
      for (const char* t : {"tactile", "joint_states", "imu", "diagnostics"})
        rates += std::string(" ") + t + " " + std::to_string(rate[t]) + "/s";
      const std::string where = top >= 0 ? sensor_name(static_cast<std::size_t>(top)) : "none";
      std::fprintf(
          out,
          "[%4lds]%s | skin %zu sensors, %d pressed, max %.2f (%s), lost %s | %zu joints | "
          "IMU tilt %.1f° |a| %.2f m/s²\n",
          n, rates.c_str(), st.pressure.size(), pressed, top >= 0 ? st.pressure[top] : 0.0f,
          where.c_str(), lost.c_str(), st.joint_pos.size(), incl, st.accel.norm());
      for (const auto& [who, source] : st.diagnostics)
        std::fprintf(out, "        %s %s\n", who.c_str(), source.line.c_str());
      if (cog_fresh) {
        const auto& v = st.cog->velocity();
        std::fprintf(
            out, "        %s: height %.3f m, speed %.3f m/s, capture point margin %.0f mm%s\n",
            cog_text.c_str(), st.cog->position().z(),
            std::sqrt(v.x() * v.x() + v.y() * v.y() + v.z() * v.z()),
            1000.0 * st.cog->capture_margin(),
            st.cog_refused ? (", " + std::to_string(st.cog_refused) + " refused").c_str() : "");
      }
      if (st.sources_ignored > 0) {
        std::fprintf(out, "        (%llu diagnostics from more than %zu sources not listed)\n",
                     static_cast<unsigned long long>(st.sources_ignored), kMaxSources);
      }
      if (!st.last_interpretation.empty() || st.examples > 0) {
        std::fprintf(out, "        interpretations %llu, examples %llu; last: %s\n",
                     static_cast<unsigned long long>(st.counts["interpretation"]),
                     static_cast<unsigned long long>(st.examples), st.last_interpretation.c_str());
      }
    } else {
      // The status line: the simulator's pace, the streams, losses, tilt, the processes, the
      // strongest touches by name.
      char sim[32] = "no sim";
      if (st.sim_factor) std::snprintf(sim, sizeof sim, "sim %.2fx", *st.sim_factor);
      std::string line = clock_now() + " " + sim + " | tactile " + std::to_string(rate["tactile"]) +
                         "/s joints " + std::to_string(rate["joint_states"]) + "/s imu " +
                         std::to_string(rate["imu"]) + "/s | lost " + lost + " | tilt ";
      char tilt[16];
      std::snprintf(tilt, sizeof tilt, "%.0f°", incl);
      line += tilt;
      line += " | " + cog_text;
      line += " | " + std::to_string(st.diagnostics.size()) + " processes" +
              (health.empty() ? " ok" : health);
      if (!strongest.empty()) {
        line += " | touched";
        for (std::size_t k = 0; k < strongest.size() && k < 3; ++k) {
          char v[16];
          std::snprintf(v, sizeof v, " %.2f", strongest[k].first);
          line += " " + sensor_name(strongest[k].second) + v;
        }
        if (strongest.size() > 3) line += " +" + std::to_string(strongest.size() - 3);
      }
      const bool last_one = *count > 0 && n >= static_cast<long>(*count);
      if (pinned) {
        const auto [r, c] = terminal_size();
        if (r != rows) pin(r);
        if (rows >= 3) {
          std::fprintf(out, "\0337\033[%d;1H\033[K%s\0338", rows,
                       fit(line, static_cast<std::size_t>(std::max(c - 1, 20))).c_str());
        } else {
          std::fprintf(out, "%s\n", line.c_str());
        }
      } else if (n % static_cast<long>(*interval) == 0 || n == 1 || last_one) {
        std::fprintf(out, "%s\n", line.c_str());
      }
    }
    l.unlock();
    if (buffer != nullptr) {
      std::fclose(buffer);
      std::fwrite(summary, 1, summary_size, stdout);
      std::free(summary);
      out = stdout;
    }
    std::fflush(stdout);
    if (*count > 0 && n >= static_cast<long>(*count)) break;
  }
  // The terminal as it was: no scroll region, the status row cleared.
  if (pinned && rows >= 3) std::printf("\0337\033[r\033[%d;1H\033[K\0338", rows);
  std::fflush(stdout);
  return 0;
}

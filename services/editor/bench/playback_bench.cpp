// Playback's timing as a robot sees it: tbt-editor plays a motion and this harness, an
// independent subscriber, stamps each rt/tbt/joint_command on arrival. In the same run, the
// baseline: a plain 50 Hz clock_nanosleep loop in a process of its own publishing on a topic of
// the same type and profile to the same subscriber — what the machine and DDS allow. Both run at
// once, so both see the same load. Reported: the period's deviation from 20 ms (p50, p99, max),
// commands closer than 5 ms (a burst), and how far the played motion's end is from where the clock
// puts it.
//   tbt_playback_bench [SECONDS]   (default 20)
#include <time.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "tbt/bench/machine_load.hpp"
#include "tbt/dds/participant.hpp"
#include "tbt/dds/time.hpp"
#include "tbt/robot/description.hpp"
#include "tbt/testing/editor_client.hpp"
#include "tbt/testing/percentile.hpp"
#include "tbt/testing/process.hpp"

namespace {

namespace tmsg = tbt_msgs::msg::dds_;
using tbt::testing::percentile;
using Clock = std::chrono::steady_clock;

struct Periods {
  std::vector<double> deviation_ms;  // |interval - period|
  int bursts = 0;                    // intervals under 5 ms
};

Periods periods(const std::vector<Clock::time_point>& at, double period_ms) {
  Periods out;
  for (std::size_t i = 1; i < at.size(); ++i) {
    const double d = std::chrono::duration<double, std::milli>(at[i] - at[i - 1]).count();
    out.deviation_ms.push_back(std::abs(d - period_ms));
    out.bursts += d < 5.0 ? 1 : 0;
  }
  return out;
}

}  // namespace

// The baseline's topic: the commands' type and profile on a name of its own (on the command
// topic itself the two streams would mix).
const tbt::topics::TopicSpec<tmsg::JointCommand_, tmsg::JointCommand_PubSubType> kBaseline{
    "rt/tbt_bench/baseline_command", "command"};

// The baseline sender, a process of its own (as tbt-editor is: a reader in the same process
// would be called in the writer's thread and measure no delivery at all): a clock_nanosleep
// loop at 50 Hz for `seconds`, once its reader has matched.
int send_baseline(double seconds) {
  tbt::dds::ParticipantOptions po;
  po.name = "playback-bench-baseline";
  auto p = tbt::dds::Participant::create(po);
  if (!p) return 1;
  auto writer = (*p)->make_writer(kBaseline);
  if (!writer || !(*writer)->wait_for_matched(1, std::chrono::seconds(20))) return 1;
  tmsg::JointCommand_ c;
  c.name({"m00.neckY"});
  c.position({0.0});
  timespec next{};
  clock_gettime(CLOCK_MONOTONIC, &next);
  const auto end = Clock::now() + std::chrono::duration<double>(seconds);
  while (Clock::now() < end) {
    (*writer)->write(c);
    next.tv_nsec += 20000000;
    if (next.tv_nsec >= 1000000000) {
      next.tv_nsec -= 1000000000;
      ++next.tv_sec;
    }
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr);
  }
  return 0;
}

int main(int argc, char** argv) {
  if (argc == 3 && std::string(argv[1]) == "--send-baseline")
    return send_baseline(std::atof(argv[2]));
  const auto load0 = tbt::bench::load_snapshot();
  const double seconds = std::clamp(argc > 1 ? std::atof(argv[1]) : 20.0, 2.0, 600.0);
  auto robot = tbt::robot::Description::load(TBT_DEFAULT_ROBOT);
  if (!robot) return 1;
  const auto dir =
      std::filesystem::temp_directory_path() / ("tbt_playback_bench_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  if (!std::getenv("TBT_DOMAIN_ID")) ::setenv("TBT_DOMAIN_ID", "204", 1);
  const int port = 18900 + std::atoi(std::getenv("TBT_DOMAIN_ID"));
  tbt::testing::Process editor(
      TBT_EDITOR_EXE,
      {"--http-port", std::to_string(port), "--data-dir", dir.string(), "--no-autosave"},
      (dir / "editor.log").string());
  tbt::dds::ParticipantOptions po;
  po.name = "playback-bench";
  auto p = tbt::dds::Participant::create(po);
  if (!p) return 1;
  auto& part = **p;
  auto joints = std::move(*part.make_writer(tbt::topics::kJointStates));
  std::mutex mutex;
  std::vector<Clock::time_point> command_at, baseline_at;
  std::vector<double> command_neck, command_stamp;  // position, and the motion_time stamped
  auto commands =
      part.make_reader(tbt::topics::kJointCommand, [&](const tmsg::JointCommand_& c, const auto&) {
        const auto now = Clock::now();
        std::lock_guard<std::mutex> l(mutex);
        command_at.push_back(now);
        command_neck.push_back(c.position().empty() ? 0.0 : c.position()[0]);
        command_stamp.push_back(c.playback_rate() > 0.0 ? c.motion_time() : NAN);
      });
  auto baseline_reader = part.make_reader(kBaseline, [&](const tmsg::JointCommand_&, const auto&) {
    const auto now = Clock::now();
    std::lock_guard<std::mutex> l(mutex);
    baseline_at.push_back(now);
  });
  if (!commands || !baseline_reader) return 1;
  // The robot at rest at the motion's first posture, so play starts without a soft start.
  sensor_msgs::msg::dds_::JointState_ js;
  for (std::size_t m = 0; m < robot->motor_count(); ++m) {
    js.name().push_back(robot->motor_joint(m).name);
    js.position().push_back(0.0);
  }
  std::atomic<bool> running{true};
  std::thread robot_thread([&] {
    auto next = Clock::now();
    while (running) {
      js.header().stamp(tbt::dds::stamp_now());
      joints->write(js);
      next += std::chrono::milliseconds(10);
      std::this_thread::sleep_until(next);
    }
  });
  tbt::testing::EditorClient api(port);
  if (!api.wait_up() ||
      !api.wait_state([](const nlohmann::json& s) { return s["health"]["robot"] == true; },
                      std::chrono::seconds(20))) {
    std::fprintf(stderr, "the editor did not come up\n");
    return 1;
  }
  // One joint, a ramp over the whole run: the command's value says the motion's time.
  const double rate = 0.5 / seconds;  // rad/s: 0.5 rad over the run
  nlohmann::json motion{
      {"format", "tbt-motion"},
      {"version", 1},
      {"name", "ramp"},
      {"joints", {"m00.neckY"}},
      {"interpolation", "linear"},
      {"keyframes",
       {{{"time", 0.0}, {"position", {0.0}}}, {{"time", seconds}, {"position", {0.5}}}}}};
  if (api.put("/api/motion", motion.dump()).status != 200) return 1;
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  {
    std::lock_guard<std::mutex> l(mutex);
    command_at.clear();
    command_neck.clear();
    command_stamp.clear();
  }
  // Both at once: the editor playing, and the plain timer loop in a process of its own.
  tbt::testing::Process baseline(argv[0], {"--send-baseline", std::to_string(seconds)},
                                 (dir / "baseline.log").string());
  if (!(*baseline_reader)->wait_for_matched(1, std::chrono::seconds(20))) return 1;
  const auto started = Clock::now();
  if (api.post("/api/play").status != 200) return 1;
  if (!baseline.wait_exit(std::chrono::milliseconds(static_cast<int>(1000 * seconds) + 20000)))
    return tbt::bench::cannot_finish("the baseline loop did not finish", load0);
  if (!api.wait_state([](const nlohmann::json& s) { return s["mode"] == "pause"; },
                      std::chrono::seconds(30)))
    return tbt::bench::cannot_finish("the motion did not end", load0);
  running = false;
  robot_thread.join();
  editor.stop();
  std::lock_guard<std::mutex> l(mutex);
  // Where the clock puts the motion at each command: (arrival - play) x rate; the played value
  // lags it by the loop's latency, never drifts away (a motion slowed by stalls would).
  std::vector<double> lag_ms, stamp_error_ms;
  std::size_t unstamped = 0;
  for (std::size_t i = 0; i < command_at.size(); ++i) {
    const double v = command_neck[i];
    if (v <= 0.001 || v >= 0.499) continue;
    const double t = std::chrono::duration<double>(command_at[i] - started).count();
    lag_ms.push_back(1000.0 * (t - v / rate));
    // The stamp says which instant of the motion the position is (the robot side interpolates
    // on it): it must be the ramp's own time for that value.
    if (std::isfinite(command_stamp[i])) {
      stamp_error_ms.push_back(1000.0 * std::abs(command_stamp[i] - v / rate));
    } else {
      ++unstamped;
    }
  }
  // The played duration, from the first command to the first at the end, against the motion
  // time between their values.
  double played = NAN, covered = NAN;
  for (std::size_t i = 0; i < command_at.size() && !command_at.empty(); ++i) {
    if (command_neck[i] < 0.5 - 1e-9) continue;
    played = std::chrono::duration<double>(command_at[i] - command_at.front()).count();
    covered = (command_neck[i] - command_neck.front()) / rate;
    break;
  }
  const Periods editor_periods = periods(command_at, 20.0);
  const Periods base_periods = periods(baseline_at, 20.0);
  std::printf("playback, %.0f s at 50 Hz; command arrivals at an independent subscriber\n\n",
              seconds);
  std::printf(
      "| stream | commands | period deviation p50 ms | p99 ms | max ms | under 5 ms |\n"
      "|---|---:|---:|---:|---:|---:|\n");
  std::printf("| tbt-editor playing | %zu | %.3f | %.3f | %.3f | %d |\n", command_at.size(),
              percentile(editor_periods.deviation_ms, 0.5),
              percentile(editor_periods.deviation_ms, 0.99),
              percentile(editor_periods.deviation_ms, 1.0), editor_periods.bursts);
  std::printf("| baseline: clock_nanosleep loop, same run | %zu | %.3f | %.3f | %.3f | %d |\n",
              baseline_at.size(), percentile(base_periods.deviation_ms, 0.5),
              percentile(base_periods.deviation_ms, 0.99),
              percentile(base_periods.deviation_ms, 1.0), base_periods.bursts);
  std::printf("\njitter ratio (p50, editor / baseline): %.2fx\n",
              percentile(editor_periods.deviation_ms, 0.5) /
                  std::max(1e-6, percentile(base_periods.deviation_ms, 0.5)));
  std::printf(
      "played motion vs the clock: arrival - motion time, p50 %.1f ms, spread (p99 - p1) %.1f ms\n",
      percentile(lag_ms, 0.5), percentile(lag_ms, 0.99) - percentile(lag_ms, 0.01));
  std::printf("played duration %.3f s for %.3f s of motion (%+.2f %%)\n", played, covered,
              100.0 * (played - covered) / covered);
  std::printf(
      "motion_time stamps: %zu playing commands stamped, %zu not; |stamp - the position's "
      "motion time| max %.4f ms\n",
      stamp_error_ms.size(), unstamped, percentile(stamp_error_ms, 1.0));
  tbt::bench::print_load_verdict(load0);
  std::filesystem::remove_all(dir);
  return 0;
}

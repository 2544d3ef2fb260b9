// Response to a touch as a user feels it: from the tactile frame where the finger lifts to the
// first rt/tbt/joint_command that carries the touch's change, through the real tbt-interpreter and
// tbt-editor processes (paused, as when editing). In the same run, for comparison: the final
// interpretation's arrival (what the editor waited for before it applied a touch, a release hold
// later) and a plain DDS sample to a reader in this process (the machinery's floor).
//
// The harness stands in for the robot (joint_states, imu, tactile at 200 Hz of its own clock, in
// real time) and teaches the interpreter one example first, so a touch means something.
//   tbt_response_bench [TOUCHES]   (default 40)
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "tbt/bench/machine_load.hpp"
#include "tbt/dds/participant.hpp"
#include "tbt/dds/time.hpp"
#include "tbt/robot/description.hpp"
#include "tbt/testing/editor_client.hpp"
#include "tbt/testing/percentile.hpp"
#include "tbt/testing/process.hpp"
#include "tbt/testing/topic_probe.hpp"

namespace {

namespace tmsg = tbt_msgs::msg::dds_;
using tbt::testing::percentile;
using Clock = std::chrono::steady_clock;

double ms_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

}  // namespace

int main(int argc, char** argv) {
  const auto load0 = tbt::bench::load_snapshot();
  const int n = std::clamp(argc > 1 ? std::atoi(argv[1]) : 40, 1, 200);
  auto robot = tbt::robot::Description::load(TBT_DEFAULT_ROBOT);
  if (!robot) return 1;
  const auto neck = robot->motor_index("m00.neckY");
  if (!neck) return 1;
  const auto dir =
      std::filesystem::temp_directory_path() / ("tbt_response_bench_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir / "interp");
  std::filesystem::create_directories(dir / "editor");
  if (!std::getenv("TBT_DOMAIN_ID")) ::setenv("TBT_DOMAIN_ID", "202", 1);
  const int port = 18900 + std::atoi(std::getenv("TBT_DOMAIN_ID"));
  tbt::testing::Process interpreter(
      TBT_INTERPRETER_EXE,
      {"--data-dir", (dir / "interp").string(), "--user", "bench", "--settle", "0"},
      (dir / "interpreter.log").string());
  tbt::testing::Process editor(TBT_EDITOR_EXE,
                               {"--http-port", std::to_string(port), "--data-dir",
                                (dir / "editor").string(), "--no-autosave"},
                               (dir / "editor.log").string());
  tbt::dds::ParticipantOptions po;
  po.name = "response-bench";
  auto p = tbt::dds::Participant::create(po);
  if (!p) return 1;
  auto& part = **p;
  auto tactile = std::move(*part.make_writer(tbt::topics::kTactile));
  auto joints = std::move(*part.make_writer(tbt::topics::kJointStates));
  auto imu = std::move(*part.make_writer(tbt::topics::kImu));
  auto teach = std::move(*part.make_writer(tbt::topics::kTeach));

  // Arrival times, taken in the middleware's thread as each sample comes.
  std::mutex mutex;
  std::optional<Clock::time_point> change_seen, final_seen, released_seen;
  std::uint64_t final_episode = 0;
  double neck_base = 0.0;
  auto commands =
      part.make_reader(tbt::topics::kJointCommand, [&](const tmsg::JointCommand_& c, const auto&) {
        const auto now = Clock::now();
        for (std::size_t j = 0; j < c.name().size() && j < c.position().size(); ++j) {
          if (c.name()[j] != "m00.neckY") continue;
          std::lock_guard<std::mutex> l(mutex);
          if (!change_seen && std::abs(c.position()[j] - neck_base) > 0.1) change_seen = now;
        }
      });
  auto interpretations = part.make_reader(
      tbt::topics::kInterpretation, [&](const tmsg::Interpretation_& i, const auto&) {
        const auto now = Clock::now();
        std::lock_guard<std::mutex> l(mutex);
        if (!i.is_final()) {
          // The live interpretation that says every sensor let go: what the preview acts on.
          if (!released_seen && i.end_reason() == tbt::topics::kReleasedReason) released_seen = now;
          return;
        }
        final_seen = now;
        final_episode = i.episode_id();
      });
  tbt::testing::TopicProbe<std::remove_cvref_t<decltype(tbt::topics::kExamples)>> examples(
      part, tbt::topics::kExamples);
  if (!commands || !interpretations || !teach->wait_for_matched(1, std::chrono::seconds(20)) ||
      !tactile->wait_for_matched(2, std::chrono::seconds(20)) ||
      !joints->wait_for_matched(2, std::chrono::seconds(20))) {
    std::fprintf(stderr, "tbt-interpreter and tbt-editor were not discovered\n");
    return 1;
  }

  // The stand-in robot, in real time: its clock advances 5 ms a frame, a frame every 5 ms.
  std::atomic<float> pressure{0.0f};
  std::atomic<bool> running{true};
  std::mutex release_mutex;
  std::optional<Clock::time_point> released_at;  // the first frame written with no pressure
  std::thread robot_thread([&] {
    sensor_msgs::msg::dds_::JointState_ js;
    for (std::size_t m = 0; m < robot->motor_count(); ++m) {
      js.name().push_back(robot->motor_joint(m).name);
      js.position().push_back(0.0);
    }
    sensor_msgs::msg::dds_::Imu_ im;
    im.linear_acceleration().z(9.81);
    im.orientation().w(1.0);
    tmsg::TactileFrame_ f;
    f.pressure().assign(robot->sensor_count(), 0.0f);
    std::int64_t ms = 1000000;
    auto next = Clock::now();
    bool was_pressed = false;
    for (int frame = 0; running; ++frame, ms += 5) {
      builtin_interfaces::msg::dds_::Time_ stamp;
      stamp.sec(static_cast<std::int32_t>(ms / 1000));
      stamp.nanosec(static_cast<std::uint32_t>(ms % 1000) * 1000000u);
      if (frame % 2 == 0) {
        js.header().stamp(stamp);
        im.header().stamp(stamp);
        joints->write(js);
        imu->write(im);
      }
      f.header().stamp(stamp);
      f.seq(f.seq() + 1);
      f.pressure()[0] = pressure.load();
      const bool pressed = f.pressure()[0] > 0.0f;
      if (was_pressed && !pressed) {
        std::lock_guard<std::mutex> l(release_mutex);
        released_at = Clock::now();
      }
      was_pressed = pressed;
      tactile->write(f);
      next += std::chrono::milliseconds(5);
      std::this_thread::sleep_until(next);
    }
  });
  auto reset = [&] {
    std::lock_guard<std::mutex> l(mutex), r(release_mutex);
    change_seen.reset();
    final_seen.reset();
    released_seen.reset();
    released_at.reset();
  };
  // A press of 300 ms; true once its final interpretation has come (within 3 s).
  auto press = [&]() -> bool {
    reset();
    const std::uint64_t before = final_episode;
    pressure = 0.5f;
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    pressure = 0.0f;
    const auto deadline = Clock::now() + std::chrono::seconds(3);
    while (Clock::now() < deadline) {
      {
        std::lock_guard<std::mutex> l(mutex);
        if (final_seen && final_episode > before) return true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return false;
  };

  tbt::testing::EditorClient api(port);
  if (!api.wait_up() ||
      !api.wait_state(
          [](const nlohmann::json& s) { return s["health"]["interpreter_ready"] == true; },
          std::chrono::seconds(20))) {
    std::fprintf(stderr, "the editor does not see a ready interpreter\n");
    return 1;
  }
  // One example: sensor 0 turns the neck by 0.3 rad.
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  if (!press()) return tbt::bench::cannot_finish("no episode was interpreted", load0);
  tmsg::TeachRequest_ r;
  r.episode_id(final_episode);
  r.user("bench");
  r.shown_change(std::vector<double>(robot->motor_count(), 0.0));
  r.shown_change()[*neck] = 0.3;
  r.keyframe(-1);
  teach->write(r);
  if (!examples.wait_count(1, std::chrono::seconds(10)))
    return tbt::bench::cannot_finish("the example was not acknowledged", load0);
  std::vector<double> to_command, to_live, to_final;
  for (int i = 0; i < n; ++i) {
    if (api.post("/api/seek", {{"time", 0.0}}).status != 200) return 1;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    if (!press()) {
      const std::string what = "touch " + std::to_string(i) + ": no final interpretation";
      return tbt::bench::cannot_finish(what.c_str(), load0);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));  // a command after a final
    std::lock_guard<std::mutex> l(mutex), rl(release_mutex);
    if (!released_at || !change_seen || !final_seen || !released_seen) {
      const std::string what =
          "touch " + std::to_string(i) + ": no " +
          (released_seen ? "command with the change" : "live interpretation saying 'released'");
      return tbt::bench::cannot_finish(what.c_str(), load0);
    }
    to_command.push_back(ms_between(*released_at, *change_seen));
    to_live.push_back(ms_between(*released_at, *released_seen));
    to_final.push_back(ms_between(*released_at, *final_seen));
    // Back where it was, for the next touch (one undo step per touch).
    if (api.post("/api/undo").status != 200) return 1;
  }
  // Baseline: a reliable sample to a reader in this process, the teach topic's profile.
  std::vector<double> echo;
  tbt::testing::TopicProbe<std::remove_cvref_t<decltype(tbt::topics::kTeach)>> probe(
      part, tbt::topics::kTeach);
  teach->wait_for_matched(2, std::chrono::seconds(10));
  for (int i = 0; i < n; ++i) {
    const auto t0 = Clock::now();
    r.episode_id(0);  // an episode the interpreter refuses: it must not teach again
    teach->write(r);
    if (!probe.wait_count(i + 1, std::chrono::seconds(10))) return 1;
    echo.push_back(ms_between(t0, Clock::now()));
  }
  running = false;
  robot_thread.join();
  editor.stop();
  interpreter.stop();
  std::printf("response to a touch, %d touches (the frame where the finger lifts -> ...)\n\n", n);
  std::printf("| path | p50 ms | p90 ms | max ms |\n|---|---:|---:|---:|\n");
  std::printf(
      "| -> live interpretation saying 'released' (tbt-interpreter) | %.1f | %.1f | %.1f |\n",
      percentile(to_live, 0.5), percentile(to_live, 0.9), percentile(to_live, 1.0));
  std::printf("| -> first joint_command with the change (the preview) | %.1f | %.1f | %.1f |\n",
              percentile(to_command, 0.5), percentile(to_command, 0.9),
              percentile(to_command, 1.0));
  std::printf("| -> final interpretation (applying only finals: the hold) | %.1f | %.1f | %.1f |\n",
              percentile(to_final, 0.5), percentile(to_final, 0.9), percentile(to_final, 1.0));
  std::printf("| baseline: reliable DDS sample to a local reader | %.3f | %.3f | %.3f |\n",
              percentile(echo, 0.5), percentile(echo, 0.9), percentile(echo, 1.0));
  std::printf("\nfinal / preview (p50): %.1fx\n",
              percentile(to_final, 0.5) / percentile(to_command, 0.5));
  tbt::bench::print_load_verdict(load0);
  std::filesystem::remove_all(dir);
  return 0;
}

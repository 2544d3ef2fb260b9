// Teach latency of tbt-interpreter: a TeachRequest written -> the example durable in SQLite ->
// acknowledged on rt/tbt/examples, measured end to end from outside the process, as the editor
// sees it. Baseline in the same run: a plain reliable DDS round trip through the same kind of
// participants (this harness echoing to itself), so the table separates DDS from the service.
//
// The harness stands in for the robot: it publishes joint_states, imu and a tactile stream with a
// press before each request, so the interpreter knows a new episode to teach (one teach per
// episode).
#include <algorithm>
#include <chrono>
#include <condition_variable>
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
#include "tbt/testing/percentile.hpp"
#include "tbt/testing/process.hpp"
#include "tbt/testing/topic_probe.hpp"

namespace {

namespace tmsg = tbt_msgs::msg::dds_;
using tbt::testing::percentile;
using Clock = std::chrono::steady_clock;

}  // namespace

int main(int argc, char** argv) {
  const auto load0 = tbt::bench::load_snapshot();
  // At most the episodes the interpreter keeps for teaching (256).
  const int n = std::clamp(argc > 1 ? std::atoi(argv[1]) : 200, 1, 256);
  auto robot = tbt::robot::Description::load(TBT_DEFAULT_ROBOT);
  if (!robot) return 1;
  const auto dir =
      std::filesystem::temp_directory_path() / ("tbt_teach_bench_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  if (!std::getenv("TBT_DOMAIN_ID")) ::setenv("TBT_DOMAIN_ID", "201", 1);
  tbt::testing::Process interpreter(
      TBT_INTERPRETER_EXE,
      {"--data-dir", dir.string(), "--user", "bench", "--settle", "0", "--verbose"},
      (dir / "interpreter.log").string());
  tbt::dds::ParticipantOptions po;
  po.name = "teach-bench";
  auto p = tbt::dds::Participant::create(po);
  if (!p) return 1;
  auto& part = **p;
  auto tactile = std::move(*part.make_writer(tbt::topics::kTactile));
  auto joints = std::move(*part.make_writer(tbt::topics::kJointStates));
  auto imu = std::move(*part.make_writer(tbt::topics::kImu));
  auto teach = std::move(*part.make_writer(tbt::topics::kTeach));
  tbt::testing::TopicProbe<std::remove_cvref_t<decltype(tbt::topics::kInterpretation)>> interp(
      part, tbt::topics::kInterpretation);
  tbt::testing::TopicProbe<std::remove_cvref_t<decltype(tbt::topics::kExamples)>> examples(
      part, tbt::topics::kExamples);
  if (!teach->wait_for_matched(1, std::chrono::seconds(20)) ||
      !tactile->wait_for_matched(1, std::chrono::seconds(20)) ||
      !joints->wait_for_matched(1, std::chrono::seconds(20)) ||
      !imu->wait_for_matched(1, std::chrono::seconds(20)) ||
      !examples.reader().wait_for_matched(1, std::chrono::seconds(20))) {
    std::fprintf(stderr, "tbt-interpreter was not discovered\n");
    return 1;
  }
  // The robot's state, then a press: frames at 100 Hz of simulated time.
  sensor_msgs::msg::dds_::JointState_ js;
  for (std::size_t m = 0; m < robot->motor_count(); ++m) {
    js.name().push_back(robot->motor_joint(m).name);
    js.position().push_back(0.0);
  }
  sensor_msgs::msg::dds_::Imu_ im;
  im.linear_acceleration().z(9.81);
  im.orientation().w(1.0);  // upright (an IMU sample must hold a unit quaternion)
  tmsg::TactileFrame_ f;
  f.pressure().assign(robot->sensor_count(), 0.0f);
  std::int64_t ms = 1000000;  // the stand-in robot's clock, whole milliseconds
  // `frames` frames 10 ms apart (of its clock), sensor 0 pressed in [from, to).
  auto stream = [&](int frames, int from, int to) {
    for (int i = 0; i < frames; ++i, ms += 10) {
      builtin_interfaces::msg::dds_::Time_ stamp;
      stamp.sec(static_cast<std::int32_t>(ms / 1000));
      stamp.nanosec(static_cast<std::uint32_t>(ms % 1000) * 1000000u);
      js.header().stamp(stamp);
      im.header().stamp(stamp);
      joints->write(js);
      imu->write(im);
      f.header().stamp(stamp);
      f.seq(f.seq() + 1);
      f.pressure()[0] = (i >= from && i < to) ? 0.5f : 0.0f;
      tactile->write(f);
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  };
  // One press, and the final interpretation of a new episode (best effort: frames right after
  // discovery may be lost, so press again if need be).
  std::uint64_t last_episode = 0;
  auto touch = [&]() -> std::optional<std::uint64_t> {
    for (int attempt = 0; attempt < 3; ++attempt) {
      stream(70, 0, 30);
      auto final = interp.wait(
          [&](const tmsg::Interpretation_& i) {
            return i.is_final() && i.episode_id() > last_episode;
          },
          std::chrono::seconds(2));
      if (final) return last_episode = final->episode_id();
    }
    return std::nullopt;
  };
  stream(20, -1, -1);
  std::vector<double> teach_ms, echo_ms;
  tmsg::TeachRequest_ r;
  r.shown_change(std::vector<double>(robot->motor_count(), 0.0));
  r.keyframe(-1);
  // An episode is taught once: a touch before each request (not timed).
  for (int i = 0; i < n; ++i) {
    auto episode = touch();
    if (!episode) return tbt::bench::cannot_finish("no episode was interpreted", load0);
    r.episode_id(*episode);
    r.shown_change()[i % robot->motor_count()] = 0.001 * i;
    const auto t0 = Clock::now();
    teach->write(r);
    if (!examples.wait_count(i + 1, std::chrono::seconds(10))) {
      const std::string what = "example " + std::to_string(i + 1) + " was not acknowledged";
      return tbt::bench::cannot_finish(what.c_str(), load0);
    }
    teach_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  // Baseline: a reliable sample to a reader in this process, same profiles.
  tbt::testing::TopicProbe<std::remove_cvref_t<decltype(tbt::topics::kTeach)>> echo(
      part, tbt::topics::kTeach);
  teach->wait_for_matched(2, std::chrono::seconds(10));
  for (int i = 0; i < n; ++i) {
    const auto t0 = Clock::now();
    teach->write(r);
    if (!echo.wait_count(i + 1, std::chrono::seconds(10))) return 1;
    echo_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  interpreter.stop();
  std::printf(
      "teach latency, %d requests (request written -> durable in SQLite -> acknowledged)\n\n", n);
  std::printf("| path | p50 ms | p99 ms | max ms |\n|---|---:|---:|---:|\n");
  std::printf("| teach: request -> durable -> acknowledged | %.2f | %.2f | %.2f |\n",
              percentile(teach_ms, 0.5), percentile(teach_ms, 0.99), percentile(teach_ms, 1.0));
  std::printf("| baseline: reliable DDS sample to a local reader | %.3f | %.3f | %.3f |\n",
              percentile(echo_ms, 0.5), percentile(echo_ms, 0.99), percentile(echo_ms, 1.0));
  tbt::bench::print_load_verdict(load0);
  std::filesystem::remove_all(dir);
  return 0;
}

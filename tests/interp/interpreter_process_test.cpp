// tbt-interpreter with tbt-sim, as processes: a press through the virtual finger is interpreted,
// a correction is taught, and the same press then means what was taught; a kill -9 during a burst
// of teaching loses no acknowledged example.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <thread>

#include "tbt/dds/time.hpp"
#include "tbt/interp/interpreter.hpp"
#include "tbt/robot/description.hpp"
#include "tbt/testing/diagnostics.hpp"
#include "tbt/testing/interpreter_helpers.hpp"
#include "tbt/testing/process.hpp"
#include "tbt/testing/sim_client.hpp"
#include "tbt/testing/topic_probe.hpp"

namespace {

using tbt::testing::Process;
using tbt::testing::SimClient;
using tbt::testing::TopicProbe;
namespace tmsg = tbt_msgs::msg::dds_;
using InterpretationProbe = TopicProbe<std::remove_cvref_t<decltype(tbt::topics::kInterpretation)>>;
using ExamplesProbe = TopicProbe<std::remove_cvref_t<decltype(tbt::topics::kExamples)>>;
using tbt::testing::DiagnosticsProbe;

class InterpreterProcess : public ::testing::Test {
 protected:
  void SetUp() override {
    auto d = tbt::robot::Description::load(TBT_DEFAULT_ROBOT);
    ASSERT_TRUE(d) << d.error().message;
    robot_ = std::make_unique<tbt::robot::Description>(std::move(*d));
    name_ = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    data_dir_ = std::filesystem::path(tbt::testing::log_path("interp_" + name_ + "_data"))
                    .replace_extension();
    std::filesystem::remove_all(data_dir_);
    std::filesystem::create_directories(data_dir_);
    sim_ = std::make_unique<Process>(TBT_SIM_EXE, std::vector<std::string>{"--lockstep"},
                                     tbt::testing::log_path("interp_sim_" + name_));
    start_interpreter();
    client_ = std::make_unique<SimClient>();
    interpretations_ =
        std::make_unique<InterpretationProbe>(client_->participant(), tbt::topics::kInterpretation);
    interpretations_->keep_all(true);
    diagnostics_ =
        std::make_unique<DiagnosticsProbe>(client_->participant(), tbt::topics::kDiagnostics);
    examples_ = std::make_unique<ExamplesProbe>(client_->participant(), tbt::topics::kExamples);
    examples_->keep_all(true);
    auto w = client_->participant().make_writer(tbt::topics::kTeach);
    ASSERT_TRUE(w) << w.error().message;
    teach_ = std::move(*w);
    ASSERT_TRUE(client_->wait_ready()) << "tbt-sim was not discovered";
    ASSERT_TRUE(teach_->wait_for_matched(1, std::chrono::seconds(20)))
        << "tbt-interpreter was not discovered";
    ASSERT_TRUE(interpretations_->reader().wait_for_matched(1, std::chrono::seconds(20)));
    // Standing, and the interpreter's skin baseline settled (it counts in sim time from the first
    // frame it saw, which depends on when it discovered the sim).
    ASSERT_TRUE(tbt::testing::step_until_interpreter_ready(*client_, *diagnostics_))
        << "the interpreter never reported its skin baseline ready";
  }
  void TearDown() override {
    teach_.reset();
    diagnostics_.reset();
    interpretations_.reset();
    examples_.reset();
    client_.reset();
    if (interpreter_) {
      EXPECT_EQ(interpreter_->stop(), 0) << "tbt-interpreter did not stop cleanly";
    }
    if (sim_) {
      EXPECT_EQ(sim_->stop(), 0);
    }
  }

  void start_interpreter(const std::vector<std::string>& extra = {}) {
    std::vector<std::string> args{"--data-dir", data_dir_.string(), "--user", "tester",
                                  "--verbose"};
    args.insert(args.end(), extra.begin(), extra.end());
    interpreter_ = std::make_unique<Process>(TBT_INTERPRETER_EXE, args,
                                             tbt::testing::log_path("interp_interpreter_" + name_));
  }

  // Stops the interpreter and starts it again with `extra` options, on the same database; back
  // when its skin is settled again.
  // The probe must be matched with the new process's writer before a press: a volatile sample
  // written before the match never arrives (under load the match came after the first
  // interpretation), and the old process's last "ready" must not stand for the new one's.
  void restart_interpreter(const std::vector<std::string>& extra) {
    const std::size_t writers = interpretations_->reader().matched_total();
    ASSERT_EQ(interpreter_->stop(), 0);
    start_interpreter(extra);
    ASSERT_TRUE(interpretations_->wait_for_new_writer(writers))
        << "the restarted interpreter's writer was never matched";
    ASSERT_TRUE(
        tbt::testing::step_until_interpreter_ready(*client_, *diagnostics_, interpreter_->pid()))
        << "the restarted interpreter never reported its skin baseline ready";
  }

  int head_top() const { return tbt::testing::head_top_sensor(*robot_); }

  // Presses `sensor` and steps until the interpreter's final interpretation of that episode.
  std::optional<tmsg::Interpretation_> press(int sensor, double fraction) {
    const std::uint64_t last = last_episode_;
    if (!client_->touch_sensor(sensor, fraction * robot_->sensors()[sensor].full_scale, 0.3))
      return std::nullopt;
    // 0.3 s press + 0.25 s hold + margin, in lock-step.
    if (!client_->step(800)) return std::nullopt;
    auto final = interpretations_->wait(
        [&](const tmsg::Interpretation_& i) { return i.is_final() && i.episode_id() > last; },
        std::chrono::seconds(10));
    if (final) last_episode_ = final->episode_id();
    return final;
  }

  bool teach(std::uint64_t episode, const std::vector<double>& shown) {
    tmsg::TeachRequest_ r;
    r.header().stamp(tbt::dds::stamp_now());
    r.episode_id(episode);
    r.shown_change(shown);
    r.user("tester");
    r.keyframe(-1);
    return teach_->write(r);
  }

  std::unique_ptr<tbt::robot::Description> robot_;
  std::string name_;
  std::uint64_t last_episode_ = 0;
  std::filesystem::path data_dir_;
  std::unique_ptr<Process> sim_, interpreter_;
  std::unique_ptr<SimClient> client_;
  std::unique_ptr<InterpretationProbe> interpretations_;
  std::unique_ptr<DiagnosticsProbe> diagnostics_;
  std::unique_ptr<ExamplesProbe> examples_;
  std::unique_ptr<tbt::dds::Writer<std::remove_cvref_t<decltype(tbt::topics::kTeach)>>> teach_;
};

TEST_F(InterpreterProcess, PressTeachPressAgainGivesWhatWasTaught) {
  const int sensor = head_top();
  ASSERT_GE(sensor, 0);
  const int neck_pitch = *robot_->motor_index("m01.neckP");

  auto first = press(sensor, 0.5);
  ASSERT_TRUE(first) << "no final interpretation of the first press";
  ASSERT_EQ(first->touch().size(), robot_->sensor_count());
  EXPECT_GT(first->touch()[sensor], 0.3f) << "the episode's intensity did not see the press";
  for (std::size_t s = 0; s < first->touch().size(); ++s) {
    if (static_cast<int>(s) != sensor) {
      EXPECT_EQ(first->touch()[s], 0.0f) << robot_->sensors()[s].name;
    }
  }
  for (double c : first->change()) EXPECT_EQ(c, 0.0) << "nothing taught yet, yet something moves";
  EXPECT_TRUE(first->example_ids().empty());

  std::vector<double> shown(robot_->motor_count(), 0.0);
  shown[neck_pitch] = 0.3;
  ASSERT_TRUE(teach(first->episode_id(), shown));
  auto ack = examples_->wait(
      [&](const tmsg::TeachingExample_& e) { return e.episode_id() == first->episode_id(); });
  ASSERT_TRUE(ack) << "the example was not acknowledged";
  EXPECT_EQ(ack->shown_change(), shown);

  auto second = press(sensor, 0.5);
  ASSERT_TRUE(second);
  EXPECT_NE(second->episode_id(), first->episode_id());
  EXPECT_NEAR(second->change()[neck_pitch], 0.3, 0.06)
      << "the same press should now mean the taught change";
  ASSERT_EQ(second->example_ids().size(), 1u);
  EXPECT_EQ(second->example_ids()[0], ack->id());
  EXPECT_EQ(second->example_roles(), std::vector<std::uint8_t>{tbt_msgs::msg::EXAMPLE_ROLE_TAUGHT})
      << "the taught example answers as taught";
  EXPECT_TRUE(second->guessed_sensors().empty());

  // A teach request for an episode the interpreter never saw changes nothing.
  ASSERT_TRUE(teach(9999, shown));
  auto third = press(sensor, 0.5);
  ASSERT_TRUE(third);
  EXPECT_EQ(third->example_ids().size(), 1u);
  EXPECT_EQ(examples_->count(), 1u);

  // The user's examples export to the documented file, and import into another profile.
  ASSERT_EQ(interpreter_->stop(), 0);
  interpreter_.reset();
  const auto file = data_dir_ / "tester.jsonl";
  auto run = [&](std::vector<std::string> args) {
    Process p(TBT_INTERPRETER_EXE, args, tbt::testing::log_path("interp_cli_" + name_));
    int status = -1;
    EXPECT_TRUE(p.wait_exit(std::chrono::seconds(20), &status));
    return status;
  };
  ASSERT_EQ(run({"--data-dir", data_dir_.string(), "--user", "tester", "--export", file.string()}),
            0);
  std::ifstream in(file);
  std::string header, line;
  std::getline(in, header);
  EXPECT_NE(header.find("\"tbt-examples\""), std::string::npos) << header;
  int lines = 0;
  while (std::getline(in, line)) lines += line.empty() ? 0 : 1;
  EXPECT_EQ(lines, 1) << "one taught example";
  EXPECT_EQ(run({"--data-dir", data_dir_.string(), "--user", "copy", "--import", file.string()}),
            0);
  EXPECT_NE(run({"--data-dir", data_dir_.string(), "--user", "copy", "--import",
                 (data_dir_ / "missing.jsonl").string()}),
            0);
}

// A database taught without the CoG velocity opens with --cog-velocity: its example counts as
// taught with the CoG at rest and still means what it was taught; what is taught then carries
// the longer context, and the database opens without the option again with both.
// A sideways push on an arm rocks the robot on its feet: the soles' readings shift, some more
// than the contact model's springs say. None of that is the person's touch: the touch is the arm
// alone, so that the same push later matches what was taught on it.
TEST_F(InterpreterProcess, APushOnTheArmIsATouchOfTheArmAlone) {
  for (const char* name : {"s61.lUpArmB", "s60.lUpArmF", "s71.rUpArmB", "s70.rUpArmF"}) {
    const int sensor = *robot_->sensor_index(name);
    auto touch = press(sensor, 0.2);
    ASSERT_TRUE(touch) << "no final interpretation of a 2 N push on " << name;
    EXPECT_TRUE(touch->end_reason().empty()) << name << ": " << touch->end_reason();
    EXPECT_GT(touch->touch()[sensor], 0.1f) << name;
    for (std::size_t s = 0; s < touch->touch().size(); ++s) {
      if (static_cast<int>(s) != sensor) {
        EXPECT_EQ(touch->touch()[s], 0.0f)
            << name << " pushed, " << robot_->sensors()[s].name << " read as touched";
      }
    }
    ASSERT_TRUE(client_->step(1000)) << "settle after " << name;
  }
}

// --push-prior: with nothing taught, a press on the front of the left upper arm moves the left
// shoulder back, by kPushStep per unit of the pressure read, and nothing else; without the option
// (the first press of PressTeachPressAgainGivesWhatWasTaught) the same untaught press moves
// nothing.
TEST_F(InterpreterProcess, WithThePushPriorAnUntaughtPressMovesTheJointThePushTurns) {
  restart_interpreter({"--push-prior"});
  const int sensor = *robot_->sensor_index("s60.lUpArmF");
  const auto shoulder = static_cast<std::size_t>(*robot_->motor_index("m16.lShP"));
  auto touch = press(sensor, 0.3);
  ASSERT_TRUE(touch) << "no final interpretation of the press";
  ASSERT_EQ(touch->change().size(), robot_->motor_count());
  EXPECT_GT(touch->touch()[sensor], 0.1f);
  EXPECT_NEAR(touch->change()[shoulder],
              tbt::interp::kPushStep * static_cast<double>(touch->touch()[sensor]), 1e-5)
      << "the push on the front of the arm moves the shoulder back";
  for (std::size_t j = 0; j < touch->change().size(); ++j) {
    if (j != shoulder) {
      EXPECT_EQ(touch->change()[j], 0.0) << robot_->motor_joint(j).name;
    }
  }
  EXPECT_TRUE(touch->example_ids().empty()) << "no taught example answered";
  EXPECT_EQ(touch->guessed_sensors(),
            std::vector<std::uint16_t>{static_cast<std::uint16_t>(sensor)})
      << "the interpretation says the push guessed for the patch";
}

TEST_F(InterpreterProcess, ExamplesTaughtWithoutTheCogVelocityStillMeanItWithIt) {
  const int sensor = head_top();
  const int neck_pitch = *robot_->motor_index("m01.neckP");
  const std::size_t base = robot_->motor_count() + 2;
  auto first = press(sensor, 0.5);
  ASSERT_TRUE(first);
  EXPECT_EQ(first->context_values().size(), base);
  std::vector<double> shown(robot_->motor_count(), 0.0);
  shown[neck_pitch] = 0.3;
  ASSERT_TRUE(teach(first->episode_id(), shown));
  ASSERT_TRUE(examples_->wait(
      [&](const tmsg::TeachingExample_& e) { return e.episode_id() == first->episode_id(); }));

  restart_interpreter({"--cog-velocity"});
  auto second = press(sensor, 0.5);
  ASSERT_TRUE(second) << "no interpretation with --cog-velocity";
  ASSERT_EQ(second->context_values().size(), base + 3);
  for (std::size_t i = base; i < base + 3; ++i) {
    EXPECT_LT(std::abs(second->context_values()[i]), 0.05) << "standing still, the CoG moves";
  }
  EXPECT_NEAR(second->change()[neck_pitch], 0.3, 0.06) << "the old example no longer means it";
  std::vector<double> more(robot_->motor_count(), 0.0);
  more[neck_pitch] = 0.2;
  ASSERT_TRUE(teach(second->episode_id(), more));
  auto ack = examples_->wait(
      [&](const tmsg::TeachingExample_& e) { return e.episode_id() == second->episode_id(); });
  ASSERT_TRUE(ack) << "the example with the longer context was not acknowledged";
  EXPECT_EQ(ack->context_values().size(), base + 3);

  restart_interpreter({});
  auto history = std::make_unique<ExamplesProbe>(client_->participant(), tbt::topics::kExamples);
  history->keep_all(true);
  ASSERT_TRUE(history->wait_count(2, std::chrono::seconds(20)))
      << "both layouts' examples should load without the option";
  auto third = press(sensor, 0.5);
  ASSERT_TRUE(third);
  EXPECT_EQ(third->context_values().size(), base);
  EXPECT_EQ(third->example_ids().size(), 2u);
}

TEST_F(InterpreterProcess, KillDuringABurstOfTeachingLosesNoAcknowledgedExample) {
  const int sensor = head_top();
  // An episode is taught once: one touch per example of the burst.
  constexpr int kBurst = 8;
  std::vector<std::uint64_t> episodes;
  for (int i = 0; i < kBurst; ++i) {
    auto episode = press(sensor, 0.5);
    ASSERT_TRUE(episode) << "press " << i;
    episodes.push_back(episode->episode_id());
  }
  for (int i = 0; i < kBurst; ++i) {
    std::vector<double> shown(robot_->motor_count(), 0.0);
    shown[i % shown.size()] = 0.01 * (i + 1);
    ASSERT_TRUE(teach(episodes[i], shown));
  }
  // Kill it mid-burst: as soon as a few acknowledgements are in.
  ASSERT_TRUE(examples_->wait_count(3, std::chrono::seconds(20)));
  interpreter_->kill_hard();
  const auto acked = examples_->all();
  ASSERT_GE(acked.size(), 3u);
  std::map<std::uint64_t, std::vector<double>> before;
  for (const auto& e : acked) before[e.id()] = e.shown_change();

  // Restarted on the same database: its history (transient local) is everything acknowledged.
  examples_.reset();
  start_interpreter();
  auto history = std::make_unique<ExamplesProbe>(client_->participant(), tbt::topics::kExamples);
  history->keep_all(true);
  ASSERT_TRUE(history->wait_count(before.size(), std::chrono::seconds(20)))
      << "after the restart only " << history->count() << " of " << before.size()
      << " acknowledged examples";
  std::map<std::uint64_t, std::vector<double>> after;
  for (const auto& e : history->all()) after[e.id()] = e.shown_change();
  for (const auto& [id, shown] : before) {
    ASSERT_TRUE(after.count(id)) << "acknowledged example " << id << " was lost";
    EXPECT_EQ(after[id], shown) << "example " << id << " changed";
  }
  std::printf("acknowledged before the kill: %zu, in the database after: %zu (of %d sent)\n",
              before.size(), after.size(), kBurst);
}

// A flood of requests it must refuse is counted in full but said at most ten times a second:
// each refusal once made a diagnostics sample of its own (22 000 in 9 s).
TEST_F(InterpreterProcess, AFloodOfRefusalsIsCountedNotEchoedOneByOne) {
  DiagnosticsProbe echoes(client_->participant(), tbt::topics::kDiagnostics);
  echoes.keep_all(true);
  ASSERT_TRUE(echoes.reader().wait_for_matched(1, std::chrono::seconds(10)));
  constexpr int kFlood = 300;
  for (int i = 0; i < kFlood; ++i)
    ASSERT_TRUE(teach(900000 + i, std::vector<double>(robot_->motor_count(), 0.0)));
  ASSERT_EQ(teach_->raw()->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0)),
            eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK);
  // The count, from the interpreter's next periodic sample (at least once a second).
  std::uint64_t rejected = 0;
  auto counted = echoes.wait(
      [&](const tmsg::Diagnostics_& d) {
        if (d.process() != "tbt-interpreter") return false;
        rejected = std::stoull(tbt::testing::diagnostics_value(d, "rejected").value_or("0"));
        return rejected >= 100 && d.message().find("unknown episode") != std::string::npos;
      },
      std::chrono::seconds(10));
  ASSERT_TRUE(counted) << "the refusals were not counted (rejected " << rejected << ")";
  std::size_t samples = 0;
  for (const auto& d : echoes.all()) {
    if (d.process() == "tbt-interpreter" &&
        d.message().find("unknown episode") != std::string::npos)
      ++samples;
  }
  EXPECT_LT(2 * samples, rejected)
      << samples << " diagnostics samples for " << rejected << " refusals";
  EXPECT_TRUE(interpreter_->running());
}

// A TeachRequest for a real episode with a shown change of 1e30, replayed 100 times, is refused
// and counted, never stored, and the next ordinary touch means only what was plausibly taught
// (it was stored 100 times, and that touch drove every joint to its limit).
TEST_F(InterpreterProcess, AReplayedImplausibleTeachIsNeverStored) {
  const int sensor = head_top();
  const int neck_pitch = *robot_->motor_index("m01.neckP");
  auto episode = press(sensor, 0.5);
  ASSERT_TRUE(episode);
  std::vector<double> shown(robot_->motor_count(), 0.0);
  shown[neck_pitch] = 1e30;
  for (int i = 0; i < 100; ++i) {
    ASSERT_TRUE(teach(episode->episode_id(), shown));
    if (i % 16 == 15) {  // keep-last 64 on the writer: each batch delivered before the next
      ASSERT_EQ(teach_->raw()->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0)),
                eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK);
    }
  }
  auto counted = diagnostics_->wait(
      [&](const tmsg::Diagnostics_& d) {
        return d.process() == "tbt-interpreter" &&
               std::stoull(tbt::testing::diagnostics_value(d, "rejected.teach_implausible")
                               .value_or("0")) >= 100;
      },
      std::chrono::seconds(10));
  ASSERT_TRUE(counted) << "100 implausible requests were not all counted";
  EXPECT_NE(counted->message().find("implausible: field 'shown[" + std::to_string(neck_pitch) +
                                    "]' (joint m01.neckP): 1e+30"),
            std::string::npos)
      << counted->message();
  EXPECT_EQ(examples_->count(), 0u);

  shown[neck_pitch] = 0.3;
  ASSERT_TRUE(teach(episode->episode_id(), shown));
  ASSERT_TRUE(examples_->wait(
      [&](const tmsg::TeachingExample_& e) { return e.episode_id() == episode->episode_id(); }));
  auto again = press(sensor, 0.5);
  ASSERT_TRUE(again);
  for (std::size_t j = 0; j < again->change().size(); ++j) {
    EXPECT_NEAR(again->change()[j], static_cast<int>(j) == neck_pitch ? 0.3 : 0.0, 0.06)
        << robot_->motor_joint(j).name;
  }
  EXPECT_EQ(examples_->count(), 1u);
}

// "writer <participant prefix>.<entity>", as tbt-interpreter names a tactile source.
std::string describe_writer(const eprosima::fastrtps::rtps::GUID_t& g) {
  static const char* const kHex = "0123456789abcdef";
  std::string s = "writer ";
  for (auto b : g.guidPrefix.value) (s += kHex[b >> 4]) += kHex[b & 15];
  s += '.';
  for (auto b : g.entityId.value) (s += kHex[b >> 4]) += kHex[b & 15];
  return s;
}

// Another participant publishes valid tactile frames, 100 a second, while the robot is touched:
// the touch is interpreted from the robot's own frames, and diagnostics name the second source
// (its frames once kept the interpreter "settling", and no real touch was ever interpreted).
TEST_F(InterpreterProcess, ASecondTactileWriterCannotHideARealTouch) {
  tbt::dds::ParticipantOptions po;
  po.name = "second-skin";
  auto other = tbt::dds::Participant::create(po);
  ASSERT_TRUE(other) << other.error().message;
  auto writer = (*other)->make_writer(tbt::topics::kTactile);
  ASSERT_TRUE(writer) << writer.error().message;
  std::atomic<bool> done{false};
  std::thread flood([&] {
    tmsg::TactileFrame_ f;
    f.pressure().assign(robot_->sensor_count(), 0.0f);
    for (std::uint64_t k = 1; !done; ++k) {
      f.seq(k);
      f.header().stamp(tbt::dds::stamp_now());
      (*writer)->write(f);
      std::this_thread::sleep_for(std::chrono::milliseconds(10));  // the pace of the flood
    }
  });
  struct StopFlood {
    std::atomic<bool>& done;
    std::thread& flood;
    ~StopFlood() {
      done = true;
      flood.join();
    }
  } stop{done, flood};
  const std::string name = describe_writer((*writer)->raw()->guid());
  std::uint64_t ignored_before = 0;
  auto named = [&](const tmsg::Diagnostics_& d) {
    auto v = tbt::testing::diagnostics_value(d, "tactile.second_source");
    if (d.process() != "tbt-interpreter" || !v || v->find(name) == std::string::npos) return false;
    ignored_before = std::stoull(
        tbt::testing::diagnostics_value(d, "rejected.tactile_second_source").value_or("0"));
    return true;
  };
  // The robot keeps speaking (lock-step: it publishes only when stepped) until the interpreter
  // hears the second source.
  bool heard = false;
  for (int i = 0; i < 200 && !heard; ++i) {
    ASSERT_TRUE(client_->step(20));
    heard = diagnostics_->wait(named, std::chrono::milliseconds(20)).has_value();
  }
  ASSERT_TRUE(heard) << "diagnostics never named the second tactile source " << name;

  const int sensor = head_top();
  auto touch = press(sensor, 0.5);
  ASSERT_TRUE(touch) << "the touch was not interpreted beside a second tactile source";
  EXPECT_GT(touch->touch()[sensor], 0.3f);
  // Its frames went on arriving, ignored, while the touch was made.
  auto later = diagnostics_->wait(
      [&](const tmsg::Diagnostics_& d) {
        return d.process() == "tbt-interpreter" &&
               std::stoull(tbt::testing::diagnostics_value(d, "rejected.tactile_second_source")
                               .value_or("0")) > ignored_before + 20;
      },
      std::chrono::seconds(10));
  EXPECT_TRUE(later) << "the second source's frames were not counted during the touch";
}

}  // namespace

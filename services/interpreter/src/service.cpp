// tbt-interpreter's service (service.hpp): the interpreter, the contact model and the episode
// detector between the bus and the user's examples database.
#include "service.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <deque>
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <span>

#include "tbt/core/text.hpp"
#include "tbt/dds/diagnostics.hpp"
#include "tbt/dds/shutdown.hpp"
#include "tbt/dds/source_selector.hpp"
#include "tbt/dds/time.hpp"
#include "tbt/robot/contact_model.hpp"
#include "tbt/robot_io/cog_state.hpp"
#include "tbt/state/cog_estimator.hpp"

namespace tbt::interpreter {

namespace {

namespace tmsg = tbt_msgs::msg::dds_;
namespace smsg = sensor_msgs::msg::dds_;
using tbt::dds::ShutdownSignal;

constexpr std::size_t kMaxContributions = 64;
constexpr std::size_t kEpisodesKept = 256;
constexpr double kGravity = 9.81;
constexpr double kMovingAbort = 0.3;  // s of the robot moving that end a touch (not a push)
constexpr double kFallenTilt = 45.0 * 3.14159265358979 / 180.0;  // rad from upright: fallen
constexpr double kMovingSpeed =
    0.5;  // rad/s: a joint this fast is being moved (a push only jiggles)
// Wall-clock silence after which the skin is reported "no frames": a stopped or killed source
// must not leave "ready" standing, or a touch on its successor could come before we see it.
constexpr auto kSkinSilence = std::chrono::seconds(1);
// A robot topic's writer silent this long is gone; the next one heard is listened to. No more
// than kSourcesKept writers are remembered (the silent longest are forgotten first).
constexpr auto kSourceSilence = std::chrono::seconds(1);
constexpr std::size_t kSourcesKept = 16;
// Each tactile frame is read with the joint state and IMU sample of its own instant (the latest
// stamped at or before it), not with the latest received: the three topics arrive on their own
// threads, and under load a frame can come tens of milliseconds before the joint state of its
// instant, when the robot was still in its previous posture. A frame whose instant the joints or
// IMU have not reached yet waits for them, at most kHoldAtMost (or kHeldAtMost frames), then
// goes with what there is. Samples of the last kStampsKept are kept (1.3 s at 100 Hz); stamps
// further apart than kUnrelatedClocks are of clocks that do not match (a robot whose skin and
// joints are timed apart): then the latest received is used, as before.
constexpr auto kHoldAtMost = std::chrono::milliseconds(100);
constexpr std::size_t kHeldAtMost = 64;
constexpr std::size_t kStampsKept = 128;
constexpr double kUnrelatedClocks = 1.0;  // s
// rad past a joint's limits that a measured position may be (examples::check_teaching's slack).
constexpr double kJointSlack = 0.2;

using tbt::dds::WriterKey;

struct Frame {
  double t;
  std::uint64_t seq;
  std::vector<float> pressure;
  WriterKey source;
};

// A joint_states sample of the writer listened to, checked (check_joint_state): positions in
// motor order.
struct Posture {
  double t = 0.0;
  std::vector<double> q;  // motor order; 0 for a motor the sample did not give
  bool complete = false;  // every motor given (else the contact model and the context wait)
  double fastest = 0.0;   // rad/s: the largest joint speed
  // The CoG estimate's velocity at this sample (estimate_cog()), m/s; none until its IMU sample
  // is in.
  std::optional<Eigen::Vector3d> cog_velocity;
  std::optional<tbt::state::CogStatus> cog_status;
};

// An IMU sample of the writer listened to, checked (check_imu).
struct Tilt {
  double t = 0.0;
  Eigen::Vector3d accel = Eigen::Vector3d::Zero();  // m/s², the IMU's frame
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();    // up in the IMU's frame, from its orientation
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();  // IMU frame -> world
};

// A name from the bus in a message: valid UTF-8, at most 64 bytes of it.
std::string quoted(const std::string& name) {
  return "'" + tbt::to_valid_utf8(std::string_view(name).substr(0, 64)) +
         (name.size() > 64 ? "...'" : "'");
}

// Why `j` is not a posture of `robot` (names it does not have or gives twice, lengths that
// differ, values that are not finite or far outside a joint's range), else nothing, and `out`.
std::optional<std::string> check_joint_state(const tbt::robot::Description& robot,
                                             const smsg::JointState_& j, Posture& out) {
  const auto& names = j.name();
  const std::size_t n = names.size();
  if (n == 0 || n > robot.motor_count()) {
    return std::to_string(n) + " joints (the robot has " + std::to_string(robot.motor_count()) +
           ")";
  }
  if (j.position().size() != n || (!j.velocity().empty() && j.velocity().size() != n) ||
      (!j.effort().empty() && j.effort().size() != n)) {
    return std::to_string(n) + " names, " + std::to_string(j.position().size()) + " positions, " +
           std::to_string(j.velocity().size()) + " velocities, " +
           std::to_string(j.effort().size()) + " efforts (the lengths differ)";
  }
  out.q.assign(robot.motor_count(), 0.0);
  out.fastest = 0.0;
  std::vector<bool> given(robot.motor_count(), false);
  for (std::size_t i = 0; i < n; ++i) {
    auto m = robot.motor_index(names[i]);
    if (!m) return "joint " + quoted(names[i]) + " is not one of the robot's";
    if (given[*m]) return "joint " + names[i] + " given twice";
    given[*m] = true;
    const double q = j.position()[i];
    const double v = j.velocity().empty() ? 0.0 : j.velocity()[i];
    const double e = j.effort().empty() ? 0.0 : j.effort()[i];
    if (!std::isfinite(q) || !std::isfinite(v) || !std::isfinite(e)) {
      return "joint " + names[i] + ": a value that is not a number (position " + std::to_string(q) +
             ", velocity " + std::to_string(v) + ", effort " + std::to_string(e) + ")";
    }
    // The joint's range with the slack the teaching check allows (a servo overshoots a little).
    const auto& joint = robot.motor_joint(*m);
    if (std::isfinite(joint.lower) && std::isfinite(joint.upper) &&
        (q < joint.lower - kJointSlack || q > joint.upper + kJointSlack)) {
      return "joint " + names[i] + ": position " + std::to_string(q) + " outside its range [" +
             std::to_string(joint.lower) + ", " + std::to_string(joint.upper) + "]";
    }
    out.q[*m] = q;
    out.fastest = std::max(out.fastest, std::abs(v));
  }
  out.complete = n == robot.motor_count();
  out.t = tbt::dds::to_seconds(j.header().stamp());
  return std::nullopt;
}

// Why `m` is not an IMU reading (values not finite, an orientation that is not a unit
// quaternion), else nothing, and `out`.
std::optional<std::string> check_imu(const smsg::Imu_& m, Tilt& out) {
  const auto& a = m.linear_acceleration();
  const auto& w = m.angular_velocity();
  const auto& o = m.orientation();
  for (double v : {a.x(), a.y(), a.z(), w.x(), w.y(), w.z(), o.x(), o.y(), o.z(), o.w()}) {
    if (!std::isfinite(v)) return std::string("a value that is not a number");
  }
  const Eigen::Quaterniond q(o.w(), o.x(), o.y(), o.z());
  if (!(std::abs(q.norm() - 1.0) < 0.01)) {
    return "an orientation of norm " + std::to_string(q.norm()) + ", not a unit quaternion";
  }
  out.accel = Eigen::Vector3d(a.x(), a.y(), a.z());
  // Up in the IMU's frame from its orientation estimate (a moving body accelerates, and the
  // accelerometer alone then tilts by a lot: 22 deg seen at the end of a soft move).
  out.up = q.normalized().conjugate() * Eigen::Vector3d::UnitZ();
  out.orientation = q.normalized();
  out.t = tbt::dds::to_seconds(m.header().stamp());
  return std::nullopt;
}

std::vector<int> sensor_links(const tbt::robot::Description& robot) {
  std::vector<int> links;
  for (const auto& s : robot.sensors()) links.push_back(s.link);
  return links;
}

struct EpisodeRecord {
  std::vector<float> touch;
  std::vector<double> context;
  std::uint64_t taught_as = 0;  // the example taught from it; 0: none yet (one teach per episode)
  std::vector<double> change;   // the final interpretation's change
  bool inferred = false;        // some of it inferred (interp::inferred)
};

// A robot topic listened to from one writer, the first still speaking (dds::SourceSelector):
// the others' samples are counted per writer for diagnostics (`TOPIC.second_source`).
struct Listened {
  Listened(const char* t, const char* u) : topic(t), unit(u) {}
  const char* topic;  // diagnostics keys TOPIC.source, TOPIC.second_source
  const char* unit;   // "frames", "samples"
  tbt::dds::SourceSelector selector{kSourceSilence, kSourcesKept};
  std::map<WriterKey, std::uint64_t> ignored;  // at most kSourcesKept writers
};
}  // namespace

class Service::Impl {
 public:
  Impl(const tbt::robot::Description& robot, ServiceOptions options, tbt::examples::Database& db,
       tbt::dds::Participant& participant)
      : robot_(robot),
        interpreter_(std::make_unique<tbt::interp::Interpreter>(robot, options.interpreter)),
        detector_(robot.sensor_count(), options.episode, sensor_links(robot)),
        live_period_(options.live_rate > 0 ? 1.0 / options.live_rate : 0.0),
        user_(std::move(options.user)),
        verbose_(options.verbose),
        db_(db),
        participant_(participant) {}

  tbt::Result<void> start() {
    // The database first: nothing is published before the history is loaded.
    auto records = db_.all();
    if (!records) return std::unexpected(records.error());
    for (const auto& r : *records) {
      tbt::interp::Example e{r.id, r.touch, fitted(r.context), r.stored};
      if (r.state != tbt::examples::ExampleState::kActive) {
        // Disabled: kept and published, not used by the kernel.
      } else if (auto ok = interpreter_->add(e); !ok) {
        return tbt::make_error(db_.path().string() + ": example " + std::to_string(r.id) + ": " +
                               ok.error().message);
      }
      last_id_ = std::max(last_id_, r.id);
      last_episode_ = std::max(last_episode_, r.episode);
    }
    // Deleted examples: their ids and episodes are never handed out again.
    auto deleted = db_.tombstones();
    if (!deleted) return std::unexpected(deleted.error());
    for (const auto& t : *deleted) {
      last_id_ = std::max(last_id_, t.id);
      last_episode_ = std::max(last_episode_, t.episode);
    }
    // Episode ids continue after the last one taught, so a restart never reuses one.
    detector_.set_next_id(last_episode_);

    auto iw = participant_.make_writer(tbt::topics::kInterpretation);
    auto ew = participant_.make_writer(tbt::topics::kExamples);
    auto cw = participant_.make_writer(tbt::topics::kCogState);
    if (!cw) return std::unexpected(cw.error());
    cog_writer_ = std::move(*cw);
    auto diag = tbt::dds::DiagnosticsPublisher::create(participant_, "tbt-interpreter");
    if (!iw) return std::unexpected(iw.error());
    if (!ew) return std::unexpected(ew.error());
    if (!diag) return std::unexpected(diag.error());
    interpretation_writer_ = std::move(*iw);
    examples_writer_ = std::move(*ew);
    diagnostics_ = std::move(*diag);
    for (const auto& r : *records) publish_example(r);
    for (const auto& t : *deleted) publish_tombstone(t);

    // The middleware's threads only queue; run() selects the source and checks each sample.
    auto tactile = participant_.make_reader(
        tbt::topics::kTactile, [this](const tmsg::TactileFrame_& f, const auto& info) {
          std::lock_guard<std::mutex> l(mutex_);
          frames_.push_back({tbt::dds::to_seconds(f.header().stamp()), f.seq(), f.pressure(),
                             tbt::dds::writer_of(info)});
          wake_.notify_one();
        });
    auto joints = participant_.make_reader(
        tbt::topics::kJointStates, [this](const smsg::JointState_& j, const auto& info) {
          std::lock_guard<std::mutex> l(mutex_);
          joint_samples_.emplace_back(j, tbt::dds::writer_of(info));
          wake_.notify_one();  // a frame may be waiting for it
        });
    auto imu =
        participant_.make_reader(tbt::topics::kImu, [this](const smsg::Imu_& m, const auto& info) {
          std::lock_guard<std::mutex> l(mutex_);
          imu_samples_.emplace_back(m, tbt::dds::writer_of(info));
          wake_.notify_one();
        });
    auto teach = participant_.make_reader(tbt::topics::kTeach,
                                          [this](const tmsg::TeachRequest_& r, const auto&) {
                                            std::lock_guard<std::mutex> l(mutex_);
                                            teaches_.push_back(r);
                                            wake_.notify_one();
                                          });
    auto motion =
        participant_.make_reader(tbt::topics::kMotion, [this](const tmsg::Motion_& m, const auto&) {
          std::lock_guard<std::mutex> l(mutex_);
          motion_ = m;
          wake_.notify_one();
        });
    auto edit = participant_.make_reader(tbt::topics::kExampleEdit,
                                         [this](const tmsg::ExampleEdit_& e, const auto&) {
                                           std::lock_guard<std::mutex> l(mutex_);
                                           edits_.push_back(e);
                                           wake_.notify_one();
                                         });
    if (!tactile || !joints || !imu || !teach || !motion || !edit) {
      return tbt::make_error("cannot subscribe to the interpreter's inputs");
    }
    edit_reader_ = std::move(*edit);
    tactile_reader_ = std::move(*tactile);
    joint_reader_ = std::move(*joints);
    imu_reader_ = std::move(*imu);
    teach_reader_ = std::move(*teach);
    motion_reader_ = std::move(*motion);
    diagnostics_->set_value("user", user_);
    diagnostics_->set_value("database", db_.path().string());
    diagnostics_->set_value("config", interpreter_->options().describe());
    report();
    diagnostics_->publish();
    return {};
  }

  void run() {
    run_loop();
    if (verbose_) {
      std::fprintf(stderr, "tbt-interpreter: %llu tactile frames seen, %llu episodes\n",
                   static_cast<unsigned long long>(frames_seen_),
                   static_cast<unsigned long long>(episodes_));
    }
  }

  // Makes run() return within a wake-up (any thread).
  void stop() {
    stop_requested_ = true;
    std::lock_guard<std::mutex> l(mutex_);
    wake_.notify_one();
  }

  void run_loop() {
    while (!ShutdownSignal::requested() && !stop_requested_) {
      std::deque<Frame> frames;
      std::deque<std::pair<smsg::JointState_, WriterKey>> joints;
      std::deque<std::pair<smsg::Imu_, WriterKey>> imus;
      std::deque<tmsg::TeachRequest_> teaches;
      std::deque<tmsg::ExampleEdit_> edits;
      std::optional<tmsg::Motion_> motion;
      {
        std::unique_lock<std::mutex> l(mutex_);
        // Held frames: woken by the next joint state or IMU sample, or when the first must go.
        const auto wait = held_.empty()
                              ? std::chrono::steady_clock::duration(std::chrono::milliseconds(100))
                              : held_.front().until - std::chrono::steady_clock::now();
        wake_.wait_for(l, std::max(wait, std::chrono::steady_clock::duration::zero()), [this] {
          return !frames_.empty() || !teaches_.empty() || !edits_.empty() || motion_ ||
                 (!held_.empty() && (!joint_samples_.empty() || !imu_samples_.empty()));
        });
        frames.swap(frames_);
        joints.swap(joint_samples_);
        imus.swap(imu_samples_);
        teaches.swap(teaches_);
        edits.swap(edits_);
        motion.swap(motion_);
      }
      if (motion) apply_motion(*motion);
      for (const auto& [j, writer] : joints) on_joint_state(j, writer);
      for (const auto& [m, writer] : imus) on_imu(m, writer);
      estimate_cog();
      for (const auto& f : frames) on_frame(f);
      release_frames();
      for (const auto& t : teaches) on_teach(t);
      for (const auto& e : edits) on_edit(e);
      report();
      diagnostics_->publish_if_due();
    }
  }

 private:
  // `reason`: the counter this refusal adds to besides `rejected` (diagnostics `rejected.REASON`).
  void reject(const std::string& what, const char* reason = nullptr) {
    ++rejected_;
    if (reason) {
      const auto n = ++rejected_by_[reason];
      diagnostics_->set_value(std::string("rejected.") + reason, std::to_string(n));
    }
    // Every refusal is counted; it is said at most ten times a second (a flood of bad frames
    // once made one diagnostics sample and one log line each: 22 000 samples in 9 s). The latest
    // reason goes out with the next sample.
    const auto now = std::chrono::steady_clock::now();
    diagnostics_->set(tbt_msgs::msg::DIAG_WARN, "rejected " + what);
    diagnostics_->set_value("rejected", std::to_string(rejected_));
    if (now - last_rejection_said_ < kRejectionInterval) return;
    last_rejection_said_ = now;
    std::fprintf(stderr, "tbt-interpreter: rejected %s (%llu so far)\n", what.c_str(),
                 static_cast<unsigned long long>(rejected_));
    diagnostics_->publish();
  }

  // The context now: joint angles in motor order, then the orientation from the accelerometer;
  // nothing until every motor and the IMU were heard.
  std::optional<std::vector<double>> context() const {
    if (!tilt_ || !posture_ || !posture_->complete) return std::nullopt;
    std::vector<double> c(interpreter_->context_size(), 0.0);
    std::copy(posture_->q.begin(), posture_->q.end(), c.begin());
    const Eigen::Vector2d o = tbt::interp::orientation_from_accelerometer(tilt_->accel);
    c[robot_.motor_count()] = o.x();
    c[robot_.motor_count() + 1] = o.y();
    if (interpreter_->options().cog_velocity) {
      // The velocity the estimate had at this posture; at rest until one was made (the first
      // sample after a start, or an IMU that never came).
      const Eigen::Vector3d v = posture_->cog_velocity.value_or(Eigen::Vector3d::Zero());
      for (int i = 0; i < 3; ++i) {
        c[robot_.motor_count() + 2 + static_cast<std::size_t>(i)] =
            std::clamp(v[i], -tbt::examples::kMaxCogSpeed, tbt::examples::kMaxCogSpeed);
      }
    }
    return c;
  }

  bool moving() const { return posture_ && posture_->fastest > kMovingSpeed; }

  // Whether a sample of `l`'s topic from `writer` comes from the writer listened to (the
  // earliest heard that still speaks, dds::SourceSelector); `what` names the sample. Another
  // writer's samples (each valid, of another robot or a replay or a hostile peer) are counted
  // and named on diagnostics, never blended in: tactile frames would restart the baseline or fake
  // a touch, joint states would make the robot seem to move or stand in another posture. A
  // writer silent for a second is gone (a killed simulator: its successor is a new writer) and
  // the next one heard takes over; the earlier one, heard again, takes back. `switched`: set
  // when it did (not for the first writer heard).
  bool listened(Listened& l, const WriterKey& writer, const std::string& what, const char* reason,
                bool& switched) {
    switched = false;
    const std::optional<WriterKey> was = l.selector.current();
    const auto verdict = l.selector.offer(writer, std::chrono::steady_clock::now());
    if (verdict == tbt::dds::SourceSelector::Verdict::kIgnored) {
      auto it = l.ignored.find(writer);
      if (it == l.ignored.end()) {
        if (l.ignored.size() >= kSourcesKept) l.ignored.erase(l.ignored.begin());
        it = l.ignored.emplace(writer, 0).first;
      }
      ++it->second;
      diagnostics_->set_value(std::string(l.topic) + ".second_source",
                              tbt::dds::describe(writer) + ": " + std::to_string(it->second) + " " +
                                  l.unit + " ignored");
      reject(what + " from a second source, " + tbt::dds::describe(writer) +
                 ": ignored, interpreting " + tbt::dds::describe(*l.selector.current()),
             reason);
      return false;
    }
    if (was && *was == writer) return true;
    diagnostics_->set_value(std::string(l.topic) + ".source", tbt::dds::describe(writer));
    if (was) {
      switched = true;
      std::fprintf(stderr, "tbt-interpreter: %s source is now %s (%s fell silent)\n", l.topic,
                   tbt::dds::describe(writer).c_str(), tbt::dds::describe(*was).c_str());
      diagnostics_->publish();
    }
    return true;
  }

  void on_joint_state(const smsg::JointState_& j, const WriterKey& writer) {
    bool switched = false;
    if (!listened(joint_source_, writer, "joint_states", "joint_states_second_source", switched))
      return;
    Posture p;
    if (auto why = check_joint_state(robot_, j, p)) {
      // The robot's posture and speed come from here: a forged or broken sample would make it
      // seem to move (no touch while it "moves") or stand in a posture it is not in.
      return reject("joint_states from " + tbt::dds::describe(writer) + ": " + *why,
                    "joint_states_invalid");
    }
    // A clock that goes back (a restarted robot) or another source: the samples kept are of
    // another time.
    if (switched || (!postures_.empty() && p.t < postures_.back().t)) {
      postures_.clear();
      cog_.reset();
      cog_t_ = -std::numeric_limits<double>::infinity();
    }
    postures_.push_back(std::move(p));
    while (postures_.size() > kStampsKept) postures_.pop_front();
  }

  void on_imu(const smsg::Imu_& m, const WriterKey& writer) {
    bool switched = false;
    if (!listened(imu_source_, writer, "imu", "imu_second_source", switched)) return;
    Tilt t;
    if (auto why = check_imu(m, t)) {
      return reject("imu from " + tbt::dds::describe(writer) + ": " + *why, "imu_invalid");
    }
    if (switched || (!tilts_.empty() && t.t < tilts_.back().t)) tilts_.clear();
    tilts_.push_back(t);
    while (tilts_.size() > kStampsKept) tilts_.pop_front();
  }

  // A stored example's context in this interpreter's layout: one taught without the CoG
  // velocity counts as taught at rest (examples::fit_context).
  std::vector<double> fitted(const std::vector<double>& stored) const {
    return tbt::examples::fit_context(stored, robot_.motor_count(),
                                      interpreter_->options().cog_velocity);
  }

  // The CoG estimate at each new complete posture whose IMU sample is in, in stamp order, each
  // published on rt/tbt/cog_state and kept with its posture for the context.
  void estimate_cog() {
    for (Posture& p : postures_) {
      if (p.t <= cog_t_ || !p.complete) continue;
      if (tilts_.empty() || !reached(tilts_, p.t)) break;  // its IMU sample is still to come
      const Tilt* t = at(tilts_, p.t);
      const tbt::state::ImuSample imu{t->orientation, t->accel};
      const tbt::state::CogEstimate& e = cog_.update(p.t, p.q, imu);
      p.cog_velocity = e.velocity;
      p.cog_status = e.status;
      cog_t_ = p.t;
      ++cog_estimates_;
      if (e.status != cog_status_) {
        cog_status_ = e.status;
        diagnostics_->set_value("cog", tbt::state::to_string(e.status));
        if (verbose_) {
          std::fprintf(stderr, "tbt-interpreter: CoG %s (height %.3f m, margin %.3f m)\n",
                       tbt::state::to_string(e.status), e.position.z(), e.support_margin);
        }
      }
      tbt::robot_io::to_message(e, p.t, tbt::robot_io::kOdomFrame, cog_sample_);
      cog_writer_->write(cog_sample_);
    }
  }

  // Whether `f` comes from the tactile source interpreted (listened()); a new source after
  // another: its robot, its clock and its baseline are new, the skin settles afresh.
  bool from_interpreted_source(const Frame& f) {
    bool switched = false;
    if (!listened(tactile_source_, f.source, "tactile frame " + std::to_string(f.seq),
                  "tactile_second_source", switched)) {
      return false;
    }
    if (switched) {
      abort_episode("the tactile source changed");
      detector_.restart();
      last_seq_ = f.seq;
    }
    return true;
  }

  // A frame of the source interpreted waits (held_) until the joint states and IMU samples of
  // its instant are in (kHoldAtMost), in the order it came.
  void on_frame(const Frame& f) {
    if (!from_interpreted_source(f)) return;
    last_frame_at_ = std::chrono::steady_clock::now();
    held_.push_back({f, last_frame_at_ + kHoldAtMost});
    // How far the joints lag the skin as they come (what reading the latest would cost).
    if (!postures_.empty() && std::abs(f.t - postures_.back().t) < kUnrelatedClocks) {
      const double lag = f.t - postures_.back().t;
      joint_lag_max_ = std::max(joint_lag_max_, lag);
      if (lag > 0.010) ++frames_joints_late_;  // later than one period of 100 Hz joints
    }
  }

  // Whether `kept` (in stamp order) will get no sample stamped at or before `t` any more: one
  // stamped at `t` or after is in, or the next one, a period after the last, will be after `t`.
  // Nothing kept, or clocks that do not match: nothing to wait for.
  template <class Kept>
  static bool reached(const Kept& kept, double t) {
    if (kept.empty()) return true;
    const double last = kept.back().t;
    if (last >= t || std::abs(last - t) > kUnrelatedClocks) return true;
    if (kept.size() < 2) return false;
    // The period: the smallest step of the last few (a lost sample makes a longer one).
    double period = kUnrelatedClocks;
    for (std::size_t i = kept.size() - 1, n = 0; i > 0 && n < 8; --i, ++n) {
      const double step = kept[i].t - kept[i - 1].t;
      if (step > 0.0) period = std::min(period, step);
    }
    return last + period > t + 1e-6;
  }

  // The sample of `kept` for instant `t`: the latest stamped at or before it; if all are later,
  // the earliest; with clocks that do not match, the latest.
  template <class Kept>
  static const typename Kept::value_type* at(const Kept& kept, double t) {
    if (kept.empty()) return nullptr;
    if (std::abs(kept.back().t - t) > kUnrelatedClocks) return &kept.back();
    auto after = std::upper_bound(kept.begin(), kept.end(), t,
                                  [](double x, const auto& k) { return x < k.t; });
    return after == kept.begin() ? &kept.front() : &*std::prev(after);
  }

  // The frames held whose instant the joints and IMU reached, or that waited long enough, in
  // order, each with the joint state and IMU sample of its instant.
  void release_frames() {
    const auto now = std::chrono::steady_clock::now();
    while (!held_.empty()) {
      const Held& h = held_.front();
      const bool ready = reached(postures_, h.frame.t) && reached(tilts_, h.frame.t);
      if (!ready && now < h.until && held_.size() <= kHeldAtMost) break;
      if (!ready) ++frames_not_aligned_;
      const Posture* p = at(postures_, h.frame.t);
      const Tilt* t = at(tilts_, h.frame.t);
      posture_ = p ? std::optional<Posture>(*p) : std::nullopt;
      tilt_ = t ? std::optional<Tilt>(*t) : std::nullopt;
      interpret_frame(h.frame);
      held_.pop_front();
    }
  }

  void interpret_frame(const Frame& f) {
    // A reading is a fraction of the sensor's full scale: [0, 1]. Anything else is not a
    // reading (NaN, negative, 1e30) and must not reach the baseline or a touch.
    if (f.pressure.size() == robot_.sensor_count()) {
      for (std::size_t s = 0; s < f.pressure.size(); ++s) {
        if (!(f.pressure[s] >= 0.0f && f.pressure[s] <= 1.0f)) {
          return reject("tactile frame " + std::to_string(f.seq) + ": sensor " +
                            robot_.sensors()[s].name + " reads " + std::to_string(f.pressure[s]) +
                            ", outside the sensor's range [0, 1]",
                        "tactile_out_of_range");
        }
      }
    }
    // A frame counter that goes back means a restarted source (its robot settling anew would
    // otherwise look like a touch that never ends).
    if (frames_seen_ > 0 && f.seq < last_seq_) {
      abort_episode("the tactile source restarted");
      detector_.restart();
      report();  // "settling" at once: a touch now would be taken for the new baseline
      if (verbose_)
        std::fprintf(stderr, "tbt-interpreter: tactile source restarted (seq %llu after %llu)\n",
                     static_cast<unsigned long long>(f.seq),
                     static_cast<unsigned long long>(last_seq_));
    }
    last_seq_ = f.seq;
    const bool is_moving = moving();
    const std::vector<float>& skin = unexplained(f);
    if (fallen_) {
      // Lying on its skin is no touch; once up again, the skin settles afresh.
      abort_episode("the robot fell");
      detector_.restart();
      return;
    }
    if (posture_ && posture_->cog_status == tbt::state::CogStatus::kFalling) {
      // Falling (the CoG estimate says so long before the trunk has tilted over): what the skin
      // reads now is the fall, not a touch. The baseline stays: a fall caught in time leaves the
      // skin as it was.
      abort_episode("the robot is falling");
      return;
    }
    if (!is_moving) {
      moving_since_ = -1.0;
    } else if (moving_since_ < 0.0) {
      moving_since_ = f.t;
    } else if (detector_.active() && f.t - moving_since_ > kMovingAbort) {
      abort_episode("the robot moved during the touch");
    }
    if (is_moving && detector_.active() && only_soles_pressed()) {
      // A motion that just began throws the weight about on the soles before joint_states
      // shows it moving (a 100 Hz topic against 200 Hz tactile frames): not a touch.
      abort_episode("the robot's own motion moved its weight on the soles");
    }
    // While the robot moves, its new posture loads the soles anew: re-tare, no new episode.
    auto event = is_moving ? detector_.retare(f.t, skin) : detector_.update(f.t, skin);
    if (++frames_seen_ == 1 && verbose_) {
      std::fprintf(stderr, "tbt-interpreter: first tactile frame at t=%.3f (%zu values)\n", f.t,
                   f.pressure.size());
    }
    if (!event)
      return reject("tactile frame " + std::to_string(f.seq) + ": " + event.error().message);
    if (*event == tbt::interp::EpisodeEvent::kNone) return;
    if (*event == tbt::interp::EpisodeEvent::kAborted) return publish_aborted();
    if (verbose_ && *event != tbt::interp::EpisodeEvent::kUpdated) {
      std::fprintf(stderr, "tbt-interpreter: episode %llu %s at t=%.3f\n",
                   static_cast<unsigned long long>(detector_.id()),
                   *event == tbt::interp::EpisodeEvent::kStarted ? "started" : "ended", f.t);
    }
    if (*event == tbt::interp::EpisodeEvent::kStarted) {
      std::string why;
      for (std::size_t s = 0; s < skin.size(); ++s) {
        if (skin[s] - detector_.baseline()[s] > 0.03f) {
          char buf[128];
          std::snprintf(buf, sizeof buf, " %s read %.3f predicted %.3f%s",
                        robot_.sensors()[s].name.c_str(), f.pressure[s], expected_.pressure[s],
                        expected_.support[s] ? " (sole)" : "");
          why += buf;
        }
      }
      // Why this was a touch, for a user who wonders: on diagnostics always, on stderr verbose.
      diagnostics_->set_value("episode.started", "episode " + std::to_string(detector_.id()) +
                                                     ": unexplained contact:" + why);
      if (verbose_) {
        std::fprintf(stderr,
                     "tbt-interpreter: episode %llu: unexplained contact:%s (model: standing %s, "
                     "load %.2f N, up %.3f %.3f %.3f; frame t=%.3f, joints t=%.3f, imu t=%.3f, "
                     "fastest joint %.2f rad/s)\n",
                     static_cast<unsigned long long>(detector_.id()), why.c_str(),
                     expected_.standing ? "yes" : "no", expected_.load, up_.x(), up_.y(), up_.z(),
                     f.t, posture_ ? posture_->t : -1.0, tilt_ ? tilt_->t : -1.0,
                     posture_ ? posture_->fastest : 0.0);
      }
    }
    if (*event == tbt::interp::EpisodeEvent::kStarted) {
      // The context of a touch is the robot's state when the touch began.
      auto c = context();
      if (!c) {
        diagnostics_->set(tbt_msgs::msg::DIAG_WARN,
                          "touch while no joint_states/imu: not interpreted");
        episode_context_.reset();
        return;
      }
      episode_context_ = std::move(*c);
      ++episodes_;
      last_live_ = -1e9;
    }
    if (!episode_context_) return;
    const bool final = *event == tbt::interp::EpisodeEvent::kEnded;
    if (verbose_ && f.t - detector_.started_at() > 0.6 && f.t - last_debug_ > 0.1) {
      last_debug_ = f.t;
      std::string over;
      for (std::size_t s = 0; s < f.pressure.size(); ++s) {
        const float o = residual_[s] - detector_.baseline()[s];
        if (detector_.intensity()[s] > 0.0f)
          over += " " + robot_.sensors()[s].name + "=" + std::to_string(o);
      }
      std::fprintf(stderr, "tbt-interpreter: episode %llu still on after %.1f s:%s\n",
                   static_cast<unsigned long long>(detector_.id()), f.t - detector_.started_at(),
                   over.c_str());
    }
    // The frame where every sensor is let go is published at once, marked released: the editor
    // applies it as a preview, so the robot answers when the finger lifts, not a hold later
    // (the final confirms it; a touch that resumes within the hold is still one touch).
    const bool released = !final && detector_.released();
    const bool release_now = released && !release_published_;
    if (!released) release_published_ = false;
    if (!final && !release_now && f.t - last_live_ < live_period_) return;
    if (release_now) release_published_ = true;
    last_live_ = f.t;
    if (auto r = interpreter_->interpret(detector_.intensity(), *episode_context_, prediction_);
        !r) {
      return reject("interpretation of episode " + std::to_string(detector_.id()) + ": " +
                    r.error().message);
    }
    // Every live sample of a released touch says so (a reader that sees one without it takes
    // the touch for resumed).
    publish_interpretation(detector_.id(), final,
                           released ? tbt::topics::kReleasedReason : std::string());
    if (final) {
      episodes_kept_[detector_.id()] = {detector_.intensity(), *episode_context_, 0,
                                        prediction_.change, tbt::interp::inferred(prediction_)};
      while (episodes_kept_.size() > kEpisodesKept) episodes_kept_.erase(episodes_kept_.begin());
    }
  }

  // The skin less what the robot's own body presses on it (its weight on the soles, shifted by
  // the touches read elsewhere; a limb lying against another): what is left is contact nobody
  // predicted. Without joint states and IMU yet, the raw skin (the baseline tare still applies).
  const std::vector<float>& unexplained(const Frame& f) {
    residual_ = f.pressure;
    if (!tilt_ || !posture_ || !posture_->complete) return residual_;
    const Eigen::Vector3d accel = tilt_->up * kGravity;
    q_ = posture_->q;
    if (f.pressure.size() != robot_.sensor_count()) {
      return residual_;  // the detector says what is wrong with the frame
    }
    // Up in the root frame: the accelerometer at rest reads +g along up, in the IMU's frame.
    const auto& imu = robot_.imu();
    const Eigen::Isometry3d imu_in_root = robot_.forward_kinematics(q_)[imu.link] * imu.origin;
    const Eigen::Vector3d up = imu_in_root.linear() * accel.normalized();
    up_ = up;
    fallen_ = up.z() < std::cos(kFallenTilt);
    contact_model_.predict(q_, up, f.pressure, expected_);
    for (std::size_t s = 0; s < residual_.size(); ++s) {
      if (expected_.self_contact[s]) {
        residual_[s] = 0.0f;
      } else if (expected_.support[s]) {
        // A sole on the floor cannot be touched (the floor is under it): what it reads is the
        // robot's weight. How that weight splits between two feet on the floor is not determined
        // by statics (it depends on the path taken: friction, the servos' small errors), so
        // its reading is compared with the prediction on diagnostics, never taken for a touch.
        residual_[s] = 0.0f;
      }
    }
    if (f.t - last_contact_report_ >= 0.5) report_contact(f);
    return residual_;
  }

  // What the contact model predicted against what the skin read, on diagnostics: why something
  // was or was not a touch.
  void report_contact(const Frame& f) {
    last_contact_report_ = f.t;
    double measured = 0.0;
    int worst = -1;
    float worst_gap = 0.0f;
    std::string self;
    for (std::size_t s = 0; s < f.pressure.size(); ++s) {
      const auto& sensor = robot_.sensors()[s];
      if (expected_.support[s]) {
        measured += f.pressure[s] * sensor.full_scale;
        const float gap = std::abs(f.pressure[s] - expected_.pressure[s]);
        if (gap > worst_gap) {
          worst_gap = gap;
          worst = static_cast<int>(s);
        }
      }
      if (expected_.self_contact[s]) self += (self.empty() ? "" : " ") + sensor.name;
    }
    char buf[160];
    diagnostics_->set_value("contact.fallen", fallen_ ? "yes" : "no");
    diagnostics_->set_value("contact.standing", expected_.standing ? "yes" : "no");
    std::snprintf(buf, sizeof buf, "%.2f", expected_.load);
    diagnostics_->set_value("contact.load_predicted_N", buf);
    std::snprintf(buf, sizeof buf, "%.2f", measured);
    diagnostics_->set_value("contact.load_measured_N", buf);
    if (worst >= 0) {
      std::snprintf(buf, sizeof buf, "%s read %.3f, predicted %.3f",
                    robot_.sensors()[worst].name.c_str(), f.pressure[worst],
                    expected_.pressure[worst]);
      diagnostics_->set_value("contact.worst_support", buf);
    }
    diagnostics_->set_value("contact.self", self.empty() ? "none" : self);
    if (verbose_ && f.t - last_contact_print_ >= 5.0) {
      last_contact_print_ = f.t;
      std::fprintf(stderr,
                   "tbt-interpreter: contact model: standing %s, fallen %s, soles carry %.2f N "
                   "(predicted %.2f), worst %s, self-contact: %s; joints came up to %.0f ms after "
                   "the skin, %llu frames before their joints, %llu went unaligned\n",
                   expected_.standing ? "yes" : "no", fallen_ ? "yes" : "no", measured,
                   expected_.load, worst >= 0 ? buf : "-", self.empty() ? "none" : self.c_str(),
                   joint_lag_max_ * 1e3, static_cast<unsigned long long>(frames_joints_late_),
                   static_cast<unsigned long long>(frames_not_aligned_));
      joint_lag_max_ = 0.0;
    }
  }

  bool only_soles_pressed() const {
    const auto& in = detector_.intensity();
    bool any = false;
    for (std::size_t s = 0; s < in.size(); ++s) {
      if (in[s] <= 0.0f) continue;
      if (!is_support_sensor_[s]) return false;
      any = true;
    }
    return any;
  }

  // Ends the episode that is on, if any, without a meaning, and says so.
  void abort_episode(const std::string& reason) {
    if (detector_.abort(reason)) publish_aborted();
  }

  void publish_aborted() {
    ++aborted_;
    const std::string what = "episode " + std::to_string(detector_.id()) +
                             " ended without a "
                             "meaning: " +
                             detector_.end_reason();
    std::fprintf(stderr, "tbt-interpreter: %s\n", what.c_str());
    diagnostics_->set_value("episode.last", what);
    diagnostics_->publish();
    if (!episode_context_) return;
    std::fill(prediction_.change.begin(), prediction_.change.end(), 0.0);
    prediction_.contributions.clear();
    publish_interpretation(detector_.id(), true, detector_.end_reason());
  }

  void on_teach(const tmsg::TeachRequest_& r) {
    const std::string what = "teach request for episode " + std::to_string(r.episode_id());
    if (!r.user().empty() && r.user() != user_) {
      return reject(what + ": it is for user '" + r.user() + "', this interpreter serves '" +
                    user_ + "'");
    }
    auto ep = episodes_kept_.find(r.episode_id());
    if (ep == episodes_kept_.end()) return reject(what + ": unknown episode", "teach_unknown");
    if (ep->second.taught_as != 0) {
      // One example per episode: a replayed or repeated request must not stack examples.
      return reject(what + ": already taught (example " + std::to_string(ep->second.taught_as) +
                        "); touch again to teach it anew",
                    "teach_repeated");
    }
    // No shown change: the teacher accepted the response as this interpreter gave it (the editor
    // says so when an inferred response stood); taught as shown, with the episode's own touch and
    // context, where accept_inferred is on and the response was inferred.
    const bool accepted = r.shown_change().empty();
    if (accepted && !interpreter_->options().accept_inferred) {
      ++accepted_ignored_;
      diagnostics_->set_value("accepted_ignored", std::to_string(accepted_ignored_));
      return;  // an editor tells every inferred response that stood; this interpreter keeps none
    }
    if (accepted && !ep->second.inferred) {
      return reject(what + ": accepted, but nothing of its response was inferred",
                    "accept_not_inferred");
    }
    // The request may carry the touch and context the editor captured; else the episode's own.
    std::vector<float> touch = r.touch().empty() || accepted ? ep->second.touch : r.touch();
    std::vector<double> context =
        r.context_values().empty() || accepted ? ep->second.context : r.context_values();
    const std::vector<double>& shown = accepted ? ep->second.change : r.shown_change();
    if (touch.size() != robot_.sensor_count() || context.size() != interpreter_->context_size() ||
        shown.size() != robot_.motor_count()) {
      return reject(what + ": " + std::to_string(touch.size()) + " touch, " +
                    std::to_string(context.size()) + " context, " + std::to_string(shown.size()) +
                    " change values (expected " + std::to_string(robot_.sensor_count()) + ", " +
                    std::to_string(interpreter_->context_size()) + ", " +
                    std::to_string(robot_.motor_count()) + ")");
    }
    // Plausible for this robot (record.hpp: the same check the database makes on insert and
    // import): a shown change of 1e30 or past a joint's range would drive the joints to their
    // limits on the next ordinary touch.
    if (auto why = tbt::examples::check_teaching(touch, context, shown, db_.robot())) {
      return reject(what + ": implausible: " + *why, "teach_implausible");
    }
    const std::uint64_t provisional = last_id_ + 1;
    auto taught = interpreter_->teach(provisional, touch, context, shown);
    if (!taught) return reject(what + ": " + taught.error().message);
    tbt::examples::Record rec;
    rec.episode = r.episode_id();
    rec.user = user_;
    rec.time =
        std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
    rec.touch = touch;
    rec.context = context;
    rec.shown = shown;
    rec.stored = taught->stored;
    rec.prediction_before = taught->prediction_before;
    rec.motion = r.motion();
    rec.keyframe = r.keyframe();
    rec.config = interpreter_->options().describe();
    auto id = db_.insert(rec);
    if (!id || *id != provisional) {
      // Rare (disk full, another writer): the kernel's copy must match the disk again.
      reload();
      if (!id) return reject(what + ": not stored: " + id.error().message, "teach_not_stored");
    }
    ep->second.taught_as = *id;
    last_id_ = std::max(last_id_, *id);
    ++(accepted ? accepted_ : taught_);
    publish_example(rec);  // acknowledged only now that it is durable
  }

  // The user enables, disables or deletes an example (the editor's page): applied to the
  // database durably, the kernel reloaded without the inactive ones, and only then the example
  // republished with its new state, which acknowledges the edit.
  void on_edit(const tmsg::ExampleEdit_& e) {
    const std::string what = "edit of example " + std::to_string(e.id());
    if (!e.user().empty() && e.user() != user_) {
      return reject(what + ": it is for user '" + e.user() + "', this interpreter serves '" +
                    user_ + "'");
    }
    if (e.action() == tbt_msgs::msg::EXAMPLE_DELETE) {
      auto gone = db_.remove(e.id());
      if (!gone) return reject(what + ": " + gone.error().message);
      if (!*gone) {
        // Already deleted (a repeated request): acknowledged again; never taught: refused.
        auto deleted = db_.tombstones();
        if (!deleted) return reject(what + ": " + deleted.error().message);
        for (const auto& t : *deleted) {
          if (t.id == e.id()) return publish_tombstone(t);
        }
        return reject(what + ": no such example");
      }
      reload();
      return publish_tombstone(**gone);
    }
    if (e.action() != tbt_msgs::msg::EXAMPLE_ENABLE &&
        e.action() != tbt_msgs::msg::EXAMPLE_DISABLE) {
      return reject(what + ": unknown action " + std::to_string(e.action()));
    }
    const auto state = e.action() == tbt_msgs::msg::EXAMPLE_ENABLE
                           ? tbt::examples::ExampleState::kActive
                           : tbt::examples::ExampleState::kDisabled;
    auto changed = db_.set_state(e.id(), state);
    if (!changed) return reject(what + ": " + changed.error().message);
    if (!*changed) return reject(what + ": no such example (never taught, or deleted)");
    reload();
    publish_example(**changed);
  }

  void reload() {
    auto fresh = std::make_unique<tbt::interp::Interpreter>(robot_, interpreter_->options());
    auto records = db_.all();
    if (records) {
      for (const auto& r : *records) {
        if (r.state == tbt::examples::ExampleState::kActive)
          (void)fresh->add({r.id, r.touch, fitted(r.context), r.stored});
        last_id_ = std::max(last_id_, r.id);
      }
    }
    fresh->set_keyframes(keyframes_);
    interpreter_ = std::move(fresh);
  }

  void apply_motion(const tmsg::Motion_& m) {
    std::vector<std::vector<double>> keyframes;
    for (const auto& k : m.keyframes()) {
      std::vector<double> p(robot_.motor_count(), 0.0);
      for (std::size_t i = 0; i < m.joint_names().size() && i < k.position().size(); ++i) {
        if (auto idx = robot_.motor_index(m.joint_names()[i])) p[*idx] = k.position()[i];
      }
      keyframes.push_back(std::move(p));
    }
    keyframes_ = keyframes;
    interpreter_->set_keyframes(std::move(keyframes));
  }

  void publish_interpretation(std::uint64_t episode, bool final, const std::string& reason = {}) {
    tmsg::Interpretation_ msg;
    msg.end_reason(reason);
    msg.header().stamp(tbt::dds::stamp_now());
    msg.episode_id(episode);
    msg.is_final(final);
    msg.touch(detector_.intensity());
    msg.context_values(*episode_context_);
    msg.change(prediction_.change);
    for (std::size_t i = 0; i < prediction_.contributions.size() && i < kMaxContributions; ++i) {
      msg.example_ids().push_back(prediction_.contributions[i].id);
      msg.weights().push_back(prediction_.contributions[i].weight);
      msg.example_roles().push_back(static_cast<std::uint8_t>(prediction_.contributions[i].role));
    }
    msg.guessed_sensors(prediction_.guessed);
    interpretation_writer_->write(msg);
    ++interpretations_;
  }

  void publish_example(const tbt::examples::Record& r) {
    tmsg::TeachingExample_ msg;
    msg.header().stamp(tbt::dds::to_stamp(r.time));
    msg.id(r.id);
    msg.episode_id(r.episode);
    msg.user(r.user);
    msg.touch(r.touch);
    msg.context_values(r.context);
    msg.shown_change(r.shown);
    msg.stored_change(r.stored);
    msg.prediction_before(r.prediction_before);
    msg.motion(r.motion);
    msg.keyframe(r.keyframe);
    msg.state(r.state == tbt::examples::ExampleState::kDisabled ? tbt_msgs::msg::EXAMPLE_DISABLED
                                                                : tbt_msgs::msg::EXAMPLE_ACTIVE);
    examples_writer_->write(msg);
  }

  // A deleted example on rt/tbt/examples: its id, episode and user, no data.
  void publish_tombstone(const tbt::examples::Tombstone& t) {
    tmsg::TeachingExample_ msg;
    msg.header().stamp(tbt::dds::to_stamp(t.time));
    msg.id(t.id);
    msg.episode_id(t.episode);
    msg.user(t.user);
    msg.keyframe(-1);
    msg.state(tbt_msgs::msg::EXAMPLE_DELETED);
    examples_writer_->write(msg);
  }

  void report() {
    diagnostics_->set_value("examples", std::to_string(interpreter_->examples().size()));
    diagnostics_->set_value("episodes", std::to_string(episodes_));
    diagnostics_->set_value("taught", std::to_string(taught_));
    diagnostics_->set_value("accepted", std::to_string(accepted_));
    diagnostics_->set_value("interpretations", std::to_string(interpretations_));
    diagnostics_->set_value("rejected", std::to_string(rejected_));
    diagnostics_->set_value("episodes_aborted", std::to_string(aborted_));
    // Frames that waited for their instant's joint state or IMU sample in vain (kHoldAtMost).
    diagnostics_->set_value("tactile.frames_unaligned", std::to_string(frames_not_aligned_));
    // Frames that came more than 10 ms (of the robot's clock) before their joint state.
    diagnostics_->set_value("tactile.frames_before_joints", std::to_string(frames_joints_late_));
    const bool silent =
        std::chrono::steady_clock::now() - last_frame_at_ > kSkinSilence;  // none yet: epoch
    const char* skin = silent ? "no frames" : detector_.settled() ? "ready" : "settling";
    if (skin != last_skin_state_) {
      last_skin_state_ = skin;
      diagnostics_->set_value("skin", skin);
      diagnostics_->publish();  // a state change is announced at once
    }
  }

  const tbt::robot::Description& robot_;
  std::unique_ptr<tbt::interp::Interpreter> interpreter_;
  std::vector<std::vector<double>> keyframes_;
  tbt::interp::EpisodeDetector detector_;
  double live_period_;
  std::string user_;
  bool verbose_;
  tbt::examples::Database& db_;
  tbt::dds::Participant& participant_;

  std::mutex mutex_;
  std::condition_variable wake_;
  std::atomic<bool> stop_requested_{false};
  std::deque<Frame> frames_;
  std::deque<tmsg::TeachRequest_> teaches_;
  std::deque<tmsg::ExampleEdit_> edits_;
  std::optional<tmsg::Motion_> motion_;
  std::deque<std::pair<smsg::JointState_, WriterKey>> joint_samples_;
  std::deque<std::pair<smsg::Imu_, WriterKey>> imu_samples_;
  // run()'s own from here on.
  std::deque<Posture> postures_;  // of the writer listened to, the last kStampsKept
  tbt::state::CogEstimator cog_{robot_};
  double cog_t_ = -std::numeric_limits<double>::infinity();  // the last posture estimated
  std::uint64_t cog_estimates_ = 0;
  tbt::state::CogStatus cog_status_ = tbt::state::CogStatus::kUnknown;
  tmsg::CogState_ cog_sample_;
  std::unique_ptr<tbt::dds::Writer<std::remove_cvref_t<decltype(tbt::topics::kCogState)>>>
      cog_writer_;
  std::deque<Tilt> tilts_;  // likewise
  // The joint state and IMU sample of the instant of the frame being interpreted.
  std::optional<Posture> posture_;
  std::optional<Tilt> tilt_;
  struct Held {
    Frame frame;
    std::chrono::steady_clock::time_point until;  // then it goes with what there is
  };
  std::deque<Held> held_;
  std::uint64_t frames_joints_late_ = 0, frames_not_aligned_ = 0;
  double joint_lag_max_ = 0.0;  // s, since the last verbose report
  Listened tactile_source_{"tactile", "frames"};
  Listened joint_source_{"joint_states", "samples"};
  Listened imu_source_{"imu", "samples"};

  tbt::robot::ContactModel contact_model_{robot_};
  std::vector<bool> is_support_sensor_ = [this] {
    std::vector<bool> v(robot_.sensor_count(), false);
    for (int s : contact_model_.support()) v[s] = true;
    return v;
  }();
  tbt::robot::ExpectedContact expected_;
  std::vector<float> residual_;
  std::vector<double> q_;
  bool fallen_ = false;
  double moving_since_ = -1.0;
  double last_contact_report_ = -1e9;
  double last_contact_print_ = -1e9;
  Eigen::Vector3d up_ = Eigen::Vector3d::Zero();
  std::uint64_t aborted_ = 0;

  std::optional<std::vector<double>> episode_context_;
  std::map<std::uint64_t, EpisodeRecord> episodes_kept_;
  tbt::interp::Prediction prediction_;
  double last_live_ = -1e9;
  bool release_published_ = false;  // this release of the episode was published
  double last_debug_ = -1e9;
  const char* last_skin_state_ = "";
  std::chrono::steady_clock::time_point last_frame_at_{};
  std::uint64_t last_seq_ = 0;
  std::uint64_t frames_seen_ = 0;
  std::map<std::string, std::uint64_t> rejected_by_;
  std::uint64_t last_id_ = 0, last_episode_ = 0;
  std::uint64_t episodes_ = 0, taught_ = 0, interpretations_ = 0, rejected_ = 0;
  std::uint64_t accepted_ = 0, accepted_ignored_ = 0;  // accepted responses kept, ignored
  static constexpr std::chrono::milliseconds kRejectionInterval{100};
  std::chrono::steady_clock::time_point last_rejection_said_{};

  std::unique_ptr<tbt::dds::Writer<std::remove_cvref_t<decltype(tbt::topics::kInterpretation)>>>
      interpretation_writer_;
  std::unique_ptr<tbt::dds::Writer<std::remove_cvref_t<decltype(tbt::topics::kExamples)>>>
      examples_writer_;
  std::unique_ptr<tbt::dds::DiagnosticsPublisher> diagnostics_;
  std::unique_ptr<tbt::dds::Reader<std::remove_cvref_t<decltype(tbt::topics::kTactile)>>>
      tactile_reader_;
  std::unique_ptr<tbt::dds::Reader<std::remove_cvref_t<decltype(tbt::topics::kJointStates)>>>
      joint_reader_;
  std::unique_ptr<tbt::dds::Reader<std::remove_cvref_t<decltype(tbt::topics::kImu)>>> imu_reader_;
  std::unique_ptr<tbt::dds::Reader<std::remove_cvref_t<decltype(tbt::topics::kTeach)>>>
      teach_reader_;
  std::unique_ptr<tbt::dds::Reader<std::remove_cvref_t<decltype(tbt::topics::kMotion)>>>
      motion_reader_;
  std::unique_ptr<tbt::dds::Reader<std::remove_cvref_t<decltype(tbt::topics::kExampleEdit)>>>
      edit_reader_;
};

Service::Service(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

Service::~Service() = default;

Result<std::unique_ptr<Service>> Service::create(const robot::Description& robot,
                                                 ServiceOptions options, examples::Database& db,
                                                 dds::Participant& participant) {
  auto impl = std::make_unique<Impl>(robot, std::move(options), db, participant);
  if (auto started = impl->start(); !started) return std::unexpected(started.error());
  return std::unique_ptr<Service>(new Service(std::move(impl)));
}

void Service::run() {
  impl_->run();
}

void Service::stop() {
  impl_->stop();
}

}  // namespace tbt::interpreter

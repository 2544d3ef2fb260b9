// tbt-interpreter's service (service.hpp): the interpreter, the contact model and the episode
// detector between the bus and the user's examples database.
#include "service.hpp"

#include <Eigen/Geometry>
#include <array>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <deque>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <span>

#include "tbt/dds/diagnostics.hpp"
#include "tbt/dds/shutdown.hpp"
#include "tbt/dds/time.hpp"
#include "tbt/robot/contact_model.hpp"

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

// A tactile source: the DDS writer (its GUID, as the sample's publication handle) of a frame.
using SourceKey = std::array<std::uint8_t, 16>;

SourceKey source_of(const eprosima::fastdds::dds::SampleInfo& info) {
  SourceKey k{};
  const eprosima::fastrtps::rtps::octet* v = info.publication_handle.value;
  std::memcpy(k.data(), v, k.size());
  return k;
}

// "writer 010f3a4b5c6d7e8f90a1b2c3.00000103": the GUID's participant prefix, then its entity.
std::string describe_source(const SourceKey& k) {
  static const char* const kHex = "0123456789abcdef";
  std::string s = "writer ";
  for (std::size_t i = 0; i < k.size(); ++i) {
    if (i == 12) s += '.';
    s += kHex[k[i] >> 4];
    s += kHex[k[i] & 15];
  }
  return s;
}

struct Frame {
  double t;
  std::uint64_t seq;
  std::vector<float> pressure;
  SourceKey source;
};

// The sources heard recently. The one interpreted is the earliest heard that still speaks; no
// more than this many are remembered (the silent longest are forgotten first).
constexpr std::size_t kSourcesKept = 16;

std::vector<int> sensor_links(const tbt::robot::Description& robot) {
  std::vector<int> links;
  for (const auto& s : robot.sensors()) links.push_back(s.link);
  return links;
}

struct EpisodeRecord {
  std::vector<float> touch;
  std::vector<double> context;
  std::uint64_t taught_as = 0;  // the example taught from it; 0: none yet (one teach per episode)
};

struct Source {
  std::uint64_t order = 0;  // first heard: 1, 2, 3 ...
  std::chrono::steady_clock::time_point last_at{};
  std::uint64_t frames = 0;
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
      tbt::interp::Example e{r.id, r.touch, r.context, r.stored};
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
    auto diag = tbt::dds::DiagnosticsPublisher::create(participant_, "tbt-interpreter");
    if (!iw) return std::unexpected(iw.error());
    if (!ew) return std::unexpected(ew.error());
    if (!diag) return std::unexpected(diag.error());
    interpretation_writer_ = std::move(*iw);
    examples_writer_ = std::move(*ew);
    diagnostics_ = std::move(*diag);
    for (const auto& r : *records) publish_example(r);
    for (const auto& t : *deleted) publish_tombstone(t);

    auto tactile = participant_.make_reader(
        tbt::topics::kTactile, [this](const tmsg::TactileFrame_& f, const auto& info) {
          std::lock_guard<std::mutex> l(mutex_);
          frames_.push_back(
              {tbt::dds::to_seconds(f.header().stamp()), f.seq(), f.pressure(), source_of(info)});
          wake_.notify_one();
        });
    auto joints = participant_.make_reader(tbt::topics::kJointStates,
                                           [this](const smsg::JointState_& j, const auto&) {
                                             std::lock_guard<std::mutex> l(mutex_);
                                             joints_ = j;
                                           });
    auto imu =
        participant_.make_reader(tbt::topics::kImu, [this](const smsg::Imu_& m, const auto&) {
          std::lock_guard<std::mutex> l(mutex_);
          accel_ = Eigen::Vector3d(m.linear_acceleration().x(), m.linear_acceleration().y(),
                                   m.linear_acceleration().z());
          // Up in the IMU's frame from its orientation estimate when it gives one (a moving body
          // accelerates, and the accelerometer alone then tilts by a lot: 22 deg seen at the end
          // of a soft move); else from the accelerometer.
          const Eigen::Quaterniond q(m.orientation().w(), m.orientation().x(), m.orientation().y(),
                                     m.orientation().z());
          const double n = q.norm();
          if (std::isfinite(n) && std::abs(n - 1.0) < 0.01) {
            imu_up_ = q.normalized().conjugate() * Eigen::Vector3d::UnitZ();
          } else {
            imu_up_.reset();
          }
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
      std::deque<tmsg::TeachRequest_> teaches;
      std::deque<tmsg::ExampleEdit_> edits;
      std::optional<tmsg::Motion_> motion;
      {
        std::unique_lock<std::mutex> l(mutex_);
        wake_.wait_for(l, std::chrono::milliseconds(100), [this] {
          return !frames_.empty() || !teaches_.empty() || !edits_.empty() || motion_;
        });
        frames.swap(frames_);
        teaches.swap(teaches_);
        edits.swap(edits_);
        motion.swap(motion_);
      }
      if (motion) apply_motion(*motion);
      for (const auto& f : frames) on_frame(f);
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

  // The context now: joint angles in motor order, then the orientation from the accelerometer.
  // The latest joint angles in motor order into q[0, motor_count); false unless every motor is
  // in joint_states. Call with mutex_ held.
  bool motor_positions_locked(std::span<double> q) const {
    if (!joints_) return false;
    const auto& names = joints_->name();
    std::size_t found = 0;
    for (std::size_t i = 0; i < names.size() && i < joints_->position().size(); ++i) {
      if (auto m = robot_.motor_index(names[i])) {
        q[*m] = joints_->position()[i];
        ++found;
      }
    }
    return found >= robot_.motor_count();
  }

  std::optional<std::vector<double>> context() {
    std::lock_guard<std::mutex> l(mutex_);
    if (!accel_) return std::nullopt;
    std::vector<double> c(interpreter_->context_size(), 0.0);
    if (!motor_positions_locked(c)) return std::nullopt;
    const Eigen::Vector2d o = tbt::interp::orientation_from_accelerometer(*accel_);
    c[robot_.motor_count()] = o.x();
    c[robot_.motor_count() + 1] = o.y();
    return c;
  }

  bool moving() {
    std::lock_guard<std::mutex> l(mutex_);
    if (!joints_) return false;
    for (double v : joints_->velocity()) {
      if (std::abs(v) > kMovingSpeed) return true;
    }
    return false;
  }

  // Whether `f` comes from the source interpreted. Every writer heard is remembered in the order
  // first heard; the source interpreted is the earliest one still speaking (a frame within the
  // skin's silence, 1 s). A second writer is counted and named on diagnostics, never blended in:
  // its frames (each a valid frame, of another robot or a replay) would restart the baseline
  // or fake a touch. A source silent that long is gone (a killed simulator: its successor is a
  // new writer) and the next one heard takes over; the earlier one, heard again, takes back.
  bool from_interpreted_source(const Frame& f) {
    const auto now = std::chrono::steady_clock::now();
    auto it = sources_.find(f.source);
    if (it == sources_.end()) {
      while (sources_.size() >= kSourcesKept) forget_quietest_source();
      it = sources_.emplace(f.source, Source{++sources_heard_, now, 0}).first;
    }
    it->second.last_at = now;
    ++it->second.frames;
    if (source_ && *source_ == f.source) return true;
    auto current = source_ ? sources_.find(*source_) : sources_.end();
    if (current != sources_.end() && now - current->second.last_at <= kSkinSilence &&
        current->second.order < it->second.order) {
      ++foreign_frames_;
      diagnostics_->set_value(
          "tactile.second_source",
          describe_source(f.source) + ": " + std::to_string(it->second.frames) + " frames ignored");
      reject("tactile frame " + std::to_string(f.seq) + " from a second source, " +
                 describe_source(f.source) + ": ignored, interpreting " + describe_source(*source_),
             "tactile_second_source");
      return false;
    }
    const std::string was = source_ ? describe_source(*source_) : std::string();
    source_ = f.source;
    diagnostics_->set_value("tactile.source", describe_source(f.source));
    if (!was.empty()) {
      // Another source: its robot, its clock and its baseline are new; settle afresh.
      abort_episode("the tactile source changed");
      detector_.restart();
      last_seq_ = f.seq;
      std::fprintf(stderr, "tbt-interpreter: tactile source is now %s (%s fell silent)\n",
                   describe_source(f.source).c_str(), was.c_str());
      diagnostics_->publish();
    }
    return true;
  }

  void forget_quietest_source() {
    auto quietest = sources_.end();
    for (auto it = sources_.begin(); it != sources_.end(); ++it) {
      if (source_ && it->first == *source_) continue;
      if (quietest == sources_.end() || it->second.last_at < quietest->second.last_at)
        quietest = it;
    }
    if (quietest == sources_.end()) quietest = sources_.begin();
    sources_.erase(quietest);
  }

  void on_frame(const Frame& f) {
    if (!from_interpreted_source(f)) return;
    last_frame_at_ = std::chrono::steady_clock::now();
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
                     "load %.2f N, up %.3f %.3f %.3f)\n",
                     static_cast<unsigned long long>(detector_.id()), why.c_str(),
                     expected_.standing ? "yes" : "no", expected_.load, up_.x(), up_.y(), up_.z());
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
    if (!final && f.t - last_live_ < live_period_) return;
    last_live_ = f.t;
    if (auto r = interpreter_->interpret(detector_.intensity(), *episode_context_, prediction_);
        !r) {
      return reject("interpretation of episode " + std::to_string(detector_.id()) + ": " +
                    r.error().message);
    }
    publish_interpretation(detector_.id(), final);
    if (final) {
      episodes_kept_[detector_.id()] = {detector_.intensity(), *episode_context_};
      while (episodes_kept_.size() > kEpisodesKept) episodes_kept_.erase(episodes_kept_.begin());
    }
  }

  // The skin less what the robot's own body presses on it (its weight on the soles, shifted by
  // the touches read elsewhere; a limb lying against another): what is left is contact nobody
  // predicted. Without joint states and IMU yet, the raw skin (the baseline tare still applies).
  const std::vector<float>& unexplained(const Frame& f) {
    residual_ = f.pressure;
    Eigen::Vector3d accel;
    {
      std::lock_guard<std::mutex> l(mutex_);
      q_.assign(robot_.motor_count(), 0.0);
      if (!accel_ || !motor_positions_locked(q_)) return residual_;
      accel = imu_up_ ? Eigen::Vector3d(*imu_up_ * kGravity) : *accel_;
    }
    if (f.pressure.size() != robot_.sensor_count() || accel.norm() < 1.0 || !accel.allFinite()) {
      return residual_;  // the detector says what is wrong with the frame
    }
    for (float p : f.pressure) {
      if (!std::isfinite(p) || p < 0.0f) return residual_;
    }
    for (double q : q_) {
      if (!std::isfinite(q)) return residual_;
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
                   "(predicted %.2f), worst %s, self-contact: %s\n",
                   expected_.standing ? "yes" : "no", fallen_ ? "yes" : "no", measured,
                   expected_.load, worst >= 0 ? buf : "-", self.empty() ? "none" : self.c_str());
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
    // The request may carry the touch and context the editor captured; else the episode's own.
    std::vector<float> touch = r.touch().empty() ? ep->second.touch : r.touch();
    std::vector<double> context =
        r.context_values().empty() ? ep->second.context : r.context_values();
    if (touch.size() != robot_.sensor_count() || context.size() != interpreter_->context_size() ||
        r.shown_change().size() != robot_.motor_count()) {
      return reject(what + ": " + std::to_string(touch.size()) + " touch, " +
                    std::to_string(context.size()) + " context, " +
                    std::to_string(r.shown_change().size()) + " change values (expected " +
                    std::to_string(robot_.sensor_count()) + ", " +
                    std::to_string(interpreter_->context_size()) + ", " +
                    std::to_string(robot_.motor_count()) + ")");
    }
    // Plausible for this robot (record.hpp: the same check the database makes on insert and
    // import): a shown change of 1e30 or past a joint's range would drive the joints to their
    // limits on the next ordinary touch.
    if (auto why = tbt::examples::check_teaching(touch, context, r.shown_change(), db_.robot())) {
      return reject(what + ": implausible: " + *why, "teach_implausible");
    }
    const std::uint64_t provisional = last_id_ + 1;
    auto taught = interpreter_->teach(provisional, touch, context, r.shown_change());
    if (!taught) return reject(what + ": " + taught.error().message);
    tbt::examples::Record rec;
    rec.episode = r.episode_id();
    rec.user = user_;
    rec.time =
        std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
    rec.touch = touch;
    rec.context = context;
    rec.shown = r.shown_change();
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
    ++taught_;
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
          (void)fresh->add({r.id, r.touch, r.context, r.stored});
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
    }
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
    diagnostics_->set_value("interpretations", std::to_string(interpretations_));
    diagnostics_->set_value("rejected", std::to_string(rejected_));
    diagnostics_->set_value("episodes_aborted", std::to_string(aborted_));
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
  std::optional<smsg::JointState_> joints_;
  std::optional<Eigen::Vector3d> accel_;
  std::optional<Eigen::Vector3d> imu_up_;  // up in the IMU frame, from its orientation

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
  double last_debug_ = -1e9;
  const char* last_skin_state_ = "";
  std::chrono::steady_clock::time_point last_frame_at_{};
  std::uint64_t last_seq_ = 0;
  std::uint64_t frames_seen_ = 0;
  std::map<SourceKey, Source> sources_;
  std::optional<SourceKey> source_;  // the tactile source interpreted
  std::uint64_t sources_heard_ = 0, foreign_frames_ = 0;
  std::map<std::string, std::uint64_t> rejected_by_;
  std::uint64_t last_id_ = 0, last_episode_ = 0;
  std::uint64_t episodes_ = 0, taught_ = 0, interpretations_ = 0, rejected_ = 0;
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

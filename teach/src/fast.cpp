#include "tbt/teach/fast.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string_view>

namespace tbt::teach {
namespace {

constexpr double kFrameRate = 200.0;  // Hz, tbt-sim's tactile rate
constexpr double kRamp = 0.01;        // s, the virtual finger's force ramps
constexpr double kIdleBefore = 0.05;  // s of untouched skin before each press
constexpr double kMaxWait = 2.0;      // s after the release for the episode to end
constexpr std::string_view kPedal = "tbt-teach";
constexpr double kJointRate = 100.0;  // Hz, joint_states and the IMU while the motion plays

std::vector<int> sensor_links(const robot::Description& robot) {
  std::vector<int> links;
  for (const robot::Sensor& s : robot.sensors()) links.push_back(s.link);
  return links;
}

// The per-touch log's "answered": the roles of the examples that answered, then the push's guess.
std::string answered_by(const interp::Prediction& p) {
  bool taught = false, part = false, split = false;
  for (const interp::Contribution& c : p.contributions) {
    switch (c.role) {  // every role named: a new one is a -Wswitch warning here
      case interp::Role::kTaught:
        taught = true;
        break;
      case interp::Role::kPart:
        part = true;
        break;
      case interp::Role::kSplit:
        split = true;
        break;
    }
  }
  std::string out;
  const auto add = [&](bool on, const char* name) {
    if (!on) return;
    if (!out.empty()) out += '+';
    out += name;
  };
  add(taught, "taught");
  add(part, "part");
  add(split, "split");
  add(!p.guessed.empty(), "guessed");
  return out.empty() ? "nothing" : out;
}

}  // namespace

FastStudio::FastStudio(const robot::Description& robot, interp::Options options,
                       std::vector<double> start, std::uint64_t seed,
                       interp::EpisodeOptions episode, Measurement measurement)
    : robot_(robot),
      interpreter_(robot, options),
      detector_(robot.sensor_count(), episode, sensor_links(robot)),
      session_(robot, session::Options{}),
      skin_noise_(seed, 10),
      context_noise_(seed, 11),
      measurement_(measurement),
      baseline_(robot.sensor_count(), 0.0f),
      scratch_(robot.sensor_count(), 0.0f),
      cog_(robot),
      playback_noise_(seed, 12) {
  start.resize(robot.motor_count(), 0.0);
  if (auto ok = session_.rename("teach"); !ok) throw std::invalid_argument(ok.error().message);
  if (auto ok = session_.insert_keyframe(0.0, start); !ok)
    throw std::invalid_argument("start posture: " + ok.error().message);
  (void)session_.take_outbox();
  interpreter_.set_keyframes({start});
  // Standing: the sensors facing the floor at the lowest level share the robot's weight.
  const auto poses = robot.forward_kinematics(start);
  double lowest = 1e9;
  std::vector<double> z(robot.sensor_count());
  std::vector<bool> down(robot.sensor_count());
  for (std::size_t s = 0; s < robot.sensor_count(); ++s) {
    const robot::Sensor& sensor = robot.sensors()[s];
    const auto& pose = poses[static_cast<std::size_t>(sensor.link)];
    z[s] = (pose * sensor.centre).z();
    down[s] = (pose.linear() * sensor.normal).z() < -0.9;
    if (down[s]) lowest = std::min(lowest, z[s]);
  }
  std::vector<std::size_t> soles;
  for (std::size_t s = 0; s < robot.sensor_count(); ++s) {
    if (down[s] && z[s] <= lowest + 0.01) soles.push_back(s);
  }
  for (std::size_t s : soles) {
    const double force = robot.total_mass() * 9.81 / static_cast<double>(soles.size());
    baseline_[s] = static_cast<float>(std::min(1.0, force / robot.sensors()[s].full_scale));
  }
  // Playing, the first sole's link stays where it is at the zero posture (flat on the floor);
  // a robot without soles keeps its root still.
  foot_ = soles.empty() ? 0 : robot.sensors()[soles.front()].link;
  foot_standing_ = robot.forward_kinematics()[static_cast<std::size_t>(foot_)];
  // Switched on and settled before the first touch.
  const std::vector<float> none(robot.sensor_count(), 0.0f);
  const int settle_frames = static_cast<int>(std::ceil((episode.settle + 0.1) * kFrameRate));
  for (int i = 0; i < settle_frames; ++i) (void)frame(none);
}

Result<interp::EpisodeEvent> FastStudio::frame(const std::vector<float>& press) {
  for (std::size_t s = 0; s < scratch_.size(); ++s) {
    const double noise = robot_.sensors()[s].noise;
    const double v = baseline_[s] + press[s] + (noise > 0.0 ? skin_noise_.normal(0.0, noise) : 0.0);
    scratch_[s] = static_cast<float>(std::clamp(v, 0.0, 2.0));
  }
  auto event = detector_.update(clock_, scratch_);
  clock_ += 1.0 / kFrameRate;
  return event;
}

Result<void> FastStudio::add_draft(std::span<const TargetKeyframe> draft) {
  for (const TargetKeyframe& k : draft) {
    if (auto ok = session_.insert_keyframe(k.time, k.posture); !ok) {
      return make_error(ok.error().code, "draft keyframe at " + std::to_string(k.time) +
                                             " s: " + ok.error().message);
    }
  }
  (void)session_.seek(0.0);
  return keyframes_changed();
}

// The motion's postures over [from, to], asked many times: for linear interpolation (the
// session's) from its postures at the window's ends and at the keyframe instants inside, between
// which every joint moves linearly — the same values, without walking every keyframe of a long
// motion per query; any other interpolation asks the motion each time.
class FastStudio::Window {
 public:
  Window(const motion::Motion& motion, double from, double to)
      : motion_(motion), linear_(motion.interpolation() == motion::Interpolation::kLinear) {
    if (!linear_) return;
    times_.push_back(from);
    for (const motion::Keyframe& k : motion.keyframes()) {
      if (k.time > from && k.time < to) times_.push_back(k.time);
    }
    times_.push_back(to);
    for (double t : times_) postures_.push_back(ask(t));
  }

  // t within [from, to].
  void at(double t, std::vector<double>& q) const {
    if (!linear_) {
      q = ask(t);
      return;
    }
    const auto hi = std::ranges::upper_bound(times_, t) - times_.begin();
    const auto k = static_cast<std::size_t>(
        std::clamp<std::ptrdiff_t>(hi - 1, 0, static_cast<std::ptrdiff_t>(times_.size()) - 2));
    const double span = times_[k + 1] - times_[k];
    const double s = span > 0.0 ? std::clamp((t - times_[k]) / span, 0.0, 1.0) : 0.0;
    const std::vector<double>& a = postures_[k];
    const std::vector<double>& b = postures_[k + 1];
    q.resize(a.size());
    for (std::size_t j = 0; j < a.size(); ++j) q[j] = a[j] + s * (b[j] - a[j]);
  }

 private:
  std::vector<double> ask(double t) const {
    auto q = motion_.posture_at(t, motion_.interpolation());  // never empty: the start's keyframe
    return q ? std::move(*q) : std::vector<double>(motion_.joint_count(), 0.0);
  }

  const motion::Motion& motion_;
  bool linear_;
  std::vector<double> times_;
  std::vector<std::vector<double>> postures_;
};

Eigen::Isometry3d FastStudio::imu_pose(std::span<const double> q) {
  robot_.forward_kinematics(q, Eigen::Isometry3d::Identity(), poses_);
  const Eigen::Isometry3d root = foot_standing_ * poses_[static_cast<std::size_t>(foot_)].inverse();
  const robot::Imu& imu = robot_.imu();
  return root * poses_[static_cast<std::size_t>(imu.link)] * imu.origin;
}

void FastStudio::imu_samples(const Window& w, double last, int count, double period,
                             std::vector<state::ImuSample>& out) {
  // At times last - n period, n = count ... 0. Each sample is the mean over the period that ends
  // at its time (as tbt-sim's IMU gives it): the velocity change over it, the velocities by
  // backward differences, so that no sample sees past its time (where a linear motion may turn).
  constexpr double h = 1e-4;
  std::vector<double> q;
  const auto velocity_at = [&](double t, Eigen::Isometry3d* pose) -> Eigen::Vector3d {
    w.at(t, q);
    const Eigen::Isometry3d now = imu_pose(q);
    w.at(t - h, q);
    const Eigen::Vector3d before = imu_pose(q).translation();
    if (pose) *pose = now;
    return (now.translation() - before) / h;
  };
  out.clear();
  Eigen::Vector3d previous = velocity_at(last - (count + 1) * period, nullptr);
  for (int n = count; n >= 0; --n) {
    Eigen::Isometry3d pose;
    const Eigen::Vector3d v = velocity_at(last - n * period, &pose);
    state::ImuSample sample;
    sample.orientation = Eigen::Quaterniond(pose.linear());
    sample.specific_force = pose.linear().transpose() *
                            ((v - previous) / period + Eigen::Vector3d(0.0, 0.0, state::kGravity));
    out.push_back(sample);
    previous = v;
  }
}

state::ImuSample FastStudio::imu_at(double t, double period) {
  const Window w(session_.motion(), t - 2.0 * period - 1e-3, t);
  std::vector<state::ImuSample> one;
  imu_samples(w, t, 0, period, one);
  return one.front();
}

Result<Studio::Passing> FastStudio::play_to(double time, double lead) {
  auto at = seek(time);  // as a seek: a time past the end gets its keyframe first
  if (!at) return std::unexpected(at.error());
  Passing out;
  out.posture = std::move(*at);
  const double period = 1.0 / kJointRate;
  const int samples = static_cast<int>(std::floor(std::min(lead, time) * kJointRate + 1e-9));
  const Window w(session_.motion(), time - (samples + 2) * period, time);
  // How each joint arrives: its velocity over the last joint_states period before the instant.
  out.velocity.assign(robot_.motor_count(), 0.0);
  if (time > 0.0) {
    const double h = std::min(period, time);
    std::vector<double> before;
    w.at(time - h, before);
    for (std::size_t j = 0; j < out.velocity.size(); ++j)
      out.velocity[j] = (out.posture[j] - before[j]) / h;
  }
  passing_velocity_ = out.velocity;
  passing_cog_.setZero();
  if (interpreter_.options().cog_velocity) {
    // What the robot would measure on the way: the motion's postures at 100 Hz from `lead` s
    // before (0 at the earliest) up to the touch instant, each joint off by the measurement's
    // noise, with the IMU's samples of the same motion.
    imu_samples(w, time, samples, period, imu_);
    cog_.reset();
    std::vector<double> q;
    for (int n = samples; n >= 0; --n) {
      const double t = time - n * period;
      w.at(t, q);
      if (measurement_.joint_sd > 0.0) {
        for (double& x : q) x += playback_noise_.normal(0.0, measurement_.joint_sd);
      }
      (void)cog_.update(t, q, imu_[static_cast<std::size_t>(samples - n)]);
    }
    passing_cog_ = cog_.estimate().velocity;
  }
  passing_ = true;
  return out;
}

Result<std::vector<double>> FastStudio::seek(double time) {
  last_seen_ = false;
  passing_ = false;
  // As on the page: the editor clamps a seek to the motion's duration, so a time beyond it gets
  // its keyframe first, holding the posture at the end.
  const double end = session_.motion().duration();
  if (time > end + 1e-9) {
    if (auto ok = session_.seek(end); !ok) return std::unexpected(ok.error());
    if (auto ok = session_.insert_keyframe(time, session_.posture()); !ok)
      return std::unexpected(ok.error());
    if (auto ok = keyframes_changed(); !ok) return std::unexpected(ok.error());
  }
  if (auto ok = session_.seek(time); !ok) return std::unexpected(ok.error());
  if (auto out = take_outbox(); !out) return std::unexpected(out.error());  // what the seek settled
  return session_.posture();
}

Result<Studio::Response> FastStudio::touch(std::span<const Press> presses) {
  const std::vector<double> before = session_.posture();
  last_seen_ = false;
  // Made while the motion played past the playhead (play_to just before), or on the paused motion.
  const bool passing = passing_;
  passing_ = false;
  Response response;
  response.posture = before;
  response.change.assign(robot_.motor_count(), 0.0);

  std::vector<float> press(robot_.sensor_count(), 0.0f);
  double longest = 0.0;
  for (const Press& p : presses) {
    if (p.sensor < 0 || static_cast<std::size_t>(p.sensor) >= press.size()) {
      return make_error("touch: no sensor " + std::to_string(p.sensor));
    }
    longest = std::max(longest, p.duration);
  }
  const std::vector<float> none(robot_.sensor_count(), 0.0f);
  for (int i = 0; i < static_cast<int>(kIdleBefore * kFrameRate); ++i) {
    if (auto e = frame(none); !e) return std::unexpected(e.error());
  }
  // Each finger ramps up, holds for its own duration, ramps down; all start together.
  const double total = longest + 2.0 * kRamp;
  bool ended = false;
  for (double t = 0.0; t < total + kMaxWait && !ended; t += 1.0 / kFrameRate) {
    std::ranges::fill(press, 0.0f);
    for (const Press& p : presses) {
      const double end = p.duration + 2.0 * kRamp;
      double envelope = 0.0;
      if (t < kRamp) {
        envelope = t / kRamp;
      } else if (t < end - kRamp) {
        envelope = 1.0;
      } else if (t < end) {
        envelope = (end - t) / kRamp;
      }
      press[static_cast<std::size_t>(p.sensor)] += static_cast<float>(p.pressure * envelope);
    }
    auto e = frame(press);
    if (!e) return std::unexpected(e.error());
    ended = *e == interp::EpisodeEvent::kEnded;
  }
  if (!ended) return response;  // too light: the interpreter saw nothing

  last_touch_ = detector_.intensity();
  for (std::size_t s = 0; s < last_touch_.size(); ++s) {
    if (last_touch_[s] > 0.0f) response.read.push_back(static_cast<int>(s));
  }
  last_context_ = before;
  last_context_.push_back(0.0);  // upright: no inclination
  last_context_.push_back(0.0);
  if (measurement_.joint_sd > 0.0 || measurement_.tilt_sd > 0.0) {
    const std::size_t m = robot_.motor_count();
    for (std::size_t j = 0; j < m; ++j)
      last_context_[j] += context_noise_.normal(0.0, measurement_.joint_sd);
    last_context_[m] += context_noise_.normal(0.0, measurement_.tilt_sd);
    last_context_[m + 1] += context_noise_.normal(0.0, measurement_.tilt_sd);
  }
  if (interpreter_.options().cog_velocity) {
    // Paused, the robot is at rest; passing, the estimate at the touch instant.
    const std::size_t at = last_context_.size();
    last_context_.resize(interpreter_.context_size(), 0.0);
    if (passing) {
      for (std::size_t i = 0; i < 3 && at + i < last_context_.size(); ++i)
        last_context_[at + i] = passing_cog_[static_cast<Eigen::Index>(i)];
    }
  }
  if (protocol_ == nullptr) {
    // The touch's first live interpretation, as the editor sees one while the finger is still
    // down: the teacher has moved on from the response before, which the session settles.
    session::Interpretation live;
    live.episode = next_episode_;
    live.change.assign(robot_.motor_count(), 0.0);
    live.touch = last_touch_;
    session_.on_interpretation(live, clock_);
    if (auto out = take_outbox(); !out) return std::unexpected(out.error());
  }
  interp::Prediction prediction;
  if (protocol_ != nullptr) {
    prediction.change = read_protocol(
        *protocol_, robot_, presses, before,
        passing ? std::span<const double>(passing_velocity_) : std::span<const double>{});
  } else if (auto ok = interpreter_.interpret(last_touch_, last_context_, prediction); !ok) {
    return std::unexpected(ok.error());
  }
  // The final interpretation, applied at the playhead by the session as the editor applies it.
  session::Interpretation interpretation;
  interpretation.episode = next_episode_++;
  interpretation.final = true;
  interpretation.change = prediction.change;
  interpretation.touch = last_touch_;
  interpretation.inferred = protocol_ == nullptr && interp::inferred(prediction);
  session_.on_interpretation(interpretation, clock_);
  if (interpretation.inferred && interpreter_.options().accept_inferred) {
    offered_ = Offered{interpretation.episode, last_touch_, last_context_, prediction.change};
  }
  if (auto ok = keyframes_changed(); !ok) return std::unexpected(ok.error());
  last_seen_ = true;
  response.seen = true;
  response.change = prediction.change;
  response.posture = session_.posture();
  if (protocol_ == nullptr) response.answered = answered_by(prediction);
  return response;
}

Result<std::vector<double>> FastStudio::teach(std::span<const double> shown) {
  passing_ = false;
  if (!last_seen_) return make_error("teach: no touch to teach");
  if (shown.size() != robot_.motor_count()) return make_error("teach: wrong length");
  session_.pedal(true, kPedal, clock_);  // the applied change is undone
  if (session_.mode() != session::Mode::kTeach)
    return make_error("teach: " + session_.last_error());
  // The sliders of the joints shown stop at the limits: what is taught is what the robot was
  // brought to.
  const std::vector<double> before = session_.posture();
  std::vector<std::pair<std::string, double>> sliders;
  for (std::size_t j = 0; j < shown.size(); ++j) {
    const robot::Joint& joint = robot_.motor_joint(j);
    if (shown[j] != 0.0)
      sliders.emplace_back(joint.name, std::clamp(before[j] + shown[j], joint.lower, joint.upper));
  }
  if (!sliders.empty()) {
    if (auto ok = session_.set_joints(sliders); !ok) return std::unexpected(ok.error());
  }
  session_.pedal(false, kPedal, clock_);
  auto drained = take_outbox();
  if (!drained) return std::unexpected(drained.error());
  const session::Outbox& out = *drained;
  if (auto ok = keyframes_changed(); !ok) return std::unexpected(ok.error());
  if (out.teach.size() != 1) return make_error(ErrorCode::kInternal, "teach: no teach request");
  const session::TeachRequest& request = out.teach.front();
  const std::uint64_t id = next_id_++;
  if (protocol_ == nullptr) {
    auto taught = interpreter_.teach(id, last_touch_, last_context_, request.shown_change);
    if (!taught) return std::unexpected(taught.error());
  }
  (void)session_.on_example(request.episode, id, clock_);
  if (auto out = take_outbox(); !out) return std::unexpected(out.error());
  last_seen_ = false;
  return session_.posture();
}

Result<void> FastStudio::set_posture(std::span<const double> posture) {
  last_seen_ = false;
  passing_ = false;
  std::vector<std::pair<std::string, double>> sliders;
  for (std::size_t j = 0; j < posture.size() && j < robot_.motor_count(); ++j)
    sliders.emplace_back(robot_.motor_joint(j).name, posture[j]);
  if (auto ok = session_.set_joints(sliders); !ok) return ok;
  return keyframes_changed();
}

Result<void> FastStudio::keep_keyframe() {
  if (session_.motion().find_keyframe(session_.playhead())) return {};
  if (auto ok = session_.insert_keyframe(session_.playhead(), session_.posture()); !ok)
    return std::unexpected(ok.error());
  return keyframes_changed();
}

Result<session::Outbox> FastStudio::take_outbox() {
  session::Outbox out = session_.take_outbox();  // nothing here publishes: no bus
  for (const session::Accepted& a : out.accepted) {
    if (!offered_ || offered_->episode != a.episode) continue;
    auto taught =
        interpreter_.teach(next_id_++, offered_->touch, offered_->context, offered_->change);
    if (!taught) return std::unexpected(taught.error());
    offered_.reset();
  }
  return out;
}

Result<void> FastStudio::keyframes_changed() {
  if (auto out = take_outbox(); !out) return std::unexpected(out.error());
  if (interpreter_.options().projection_gamma < 0.0) return {};
  std::vector<std::vector<double>> frames;
  for (const motion::Keyframe& k : session_.motion().keyframes()) frames.push_back(k.position);
  interpreter_.set_keyframes(std::move(frames));
  return {};
}

Result<RunMetrics> run_fast(const Profile& profile, const robot::Description& robot,
                            const interp::Options& options, std::uint64_t seed,
                            interp::EpisodeOptions episode, Measurement measurement,
                            bool protocol) {
  FastStudio studio(robot, options, profile.start, seed, episode, measurement);
  if (auto ok = studio.add_draft(profile.draft); !ok) return std::unexpected(ok.error());
  if (protocol) studio.read_protocol_instead(&profile);
  return run_teacher(profile, robot, studio, seed);
}

}  // namespace tbt::teach

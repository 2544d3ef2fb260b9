#pragma once
// Fast mode: the editor's teaching loop in process, against tbt::interp::Interpreter itself — no
// DDS, no physics. A press becomes the tactile frames the skin would send (the soles loaded by
// the robot's weight, each sensor's noise, a 10 ms ramp, the hold, the release), fed through the
// interpreter's own EpisodeDetector, so the touch vector is what tbt-interpreter would see. The
// context is the posture at the playhead plus an upright orientation, as a robot measures them:
// with noise (Measurement). The motion, the playhead and the pedal are a tbt::session::Session,
// the one tbt-editor runs: the interpretation sets the changed joints at the playhead, the pedal
// undoes it, the teacher's sliders (stopping at the joint limits, as the page's do) show the
// meaning and the release makes the teach request; its keyframes go to the interpreter for the
// projection.
//
// Touching while the motion plays (play_to): the robot is taken to follow the motion exactly,
// its feet fixed on the floor; what it would measure on the way (the motion's postures sampled
// at 100 Hz up to the touch instant, with the IMU sample those postures make: the torso's
// orientation and the specific force of its motion) runs through tbt::state::CogEstimator, and
// with Options::cog_velocity its velocity at the touch instant is the context's CoG part. A touch
// on the paused motion has the CoG at rest (0). teach/README.md lists what this gives the
// simulated teacher that a real robot would not.
#include <cstdint>
#include <vector>

#include "tbt/interp/episode.hpp"
#include "tbt/interp/interpreter.hpp"
#include "tbt/motion/motion.hpp"
#include "tbt/session/session.hpp"
#include "tbt/state/cog_estimator.hpp"
#include "tbt/teach/rng.hpp"
#include "tbt/teach/teacher.hpp"

namespace tbt::teach {

// What the interpreter's context carries besides the commanded posture on the real stack: the
// measured joints are off by a servo's error and sag, the tilt from the IMU by the robot's sway.
// The defaults are what tbt-sim gave in the DDS-mode test (tests/teach: joints sd 0.34 mrad,
// max 1.1; tilt sd 0.031 rad, max 0.059), rounded up. Zero: the exact posture, upright.
struct Measurement {
  double joint_sd = 0.0005;  // rad, per joint, independent per touch
  double tilt_sd = 0.03;     // rad, per tilt component
};

class FastStudio : public Studio {
 public:
  // `start`: the motion's posture before teaching (one keyframe at time 0).
  FastStudio(const robot::Description& robot, interp::Options options, std::vector<double> start,
             std::uint64_t seed, interp::EpisodeOptions episode = {}, Measurement measurement = {});

  // The motion before teaching gets these keyframes too, after the start's (Profile::draft).
  Result<void> add_draft(std::span<const TargetKeyframe> draft);

  Result<std::vector<double>> seek(double time) override;
  Result<Response> touch(std::span<const Press> presses) override;
  Result<std::vector<double>> teach(std::span<const double> shown) override;
  Result<void> set_posture(std::span<const double> posture) override;
  Result<void> keep_keyframe() override;
  Result<Passing> play_to(double time, double lead) override;

  // The context of the last touch seen (posture, tilt, and with Options::cog_velocity the CoG
  // velocity), as the interpreter got it and the pedal teaches it.
  const std::vector<double>& last_context() const { return last_context_; }
  // The CoG estimate at the instant of the last play_to() (at rest before any).
  const state::CogEstimate& passing_estimate() const { return cog_.estimate(); }
  // The IMU sample the robot would give at motion time `t` following the motion as it is now,
  // feet fixed: the orientation, and the specific force averaged over the `period` before t.
  state::ImuSample imu_at(double t, double period);

  // Responds with the protocol read exactly (read_protocol, teacher.hpp) instead of the
  // interpreter's interpretation, and learns nothing: the sweep's `protocol` floor. nullptr: the
  // interpreter (the default). The profile must outlive the studio.
  void read_protocol_instead(const Profile* profile) { protocol_ = profile; }

  const interp::Interpreter& interpreter() const { return interpreter_; }
  const motion::Motion& motion() const { return session_.motion(); }
  const session::Session& session() const { return session_; }

 private:
  // Feeds one frame: every sensor at its baseline plus `press` (per sensor) plus noise.
  Result<interp::EpisodeEvent> frame(const std::vector<float>& press);
  // The session's keyframes to the interpreter (for the projection) after an edit; and what the
  // session says the teacher accepted (accept_inferred: taught, as the interpreter service does).
  Result<void> keyframes_changed();
  // The session's outbox, its accepted responses taught.
  Result<session::Outbox> take_outbox();
  class Window;
  // The IMU's pose at the posture q, its foot where it is at the zero posture (flat).
  Eigen::Isometry3d imu_pose(std::span<const double> q);
  // The IMU's samples at last - n period (n = count ... 0) following the motion `w`.
  void imu_samples(const Window& w, double last, int count, double period,
                   std::vector<state::ImuSample>& out);

  const robot::Description& robot_;
  interp::Interpreter interpreter_;
  interp::EpisodeDetector detector_;
  session::Session session_;
  Rng skin_noise_;
  Rng context_noise_;
  Measurement measurement_;
  const Profile* protocol_ = nullptr;
  std::vector<float> baseline_;  // the soles carry the robot's weight
  std::vector<float> scratch_;
  // Touching while playing: the estimator, the joint samples' noise, the foot kept on the floor
  // (the link of the first sole patch, where it is at the zero posture), and the last play_to():
  // whether the next touch is made while passing, the joints' and the CoG's velocity then.
  state::CogEstimator cog_;
  Rng playback_noise_;
  int foot_ = -1;
  Eigen::Isometry3d foot_standing_ = Eigen::Isometry3d::Identity();
  std::vector<Eigen::Isometry3d> poses_;
  std::vector<state::ImuSample> imu_;
  bool passing_ = false;
  std::vector<double> passing_velocity_;
  Eigen::Vector3d passing_cog_ = Eigen::Vector3d::Zero();
  double clock_ = 0.0;
  std::uint64_t next_id_ = 1;       // of the examples taught
  std::uint64_t next_episode_ = 1;  // of the touches
  // The last touch, for the pedal.
  bool last_seen_ = false;
  std::vector<float> last_touch_;
  std::vector<double> last_context_;
  // accept_inferred: the last response that was inferred, until the session says whether it
  // stood (the interpreter service keeps its episodes' touches and changes the same way).
  struct Offered {
    std::uint64_t episode = 0;
    std::vector<float> touch;
    std::vector<double> context, change;
  };
  std::optional<Offered> offered_;
};

// Convenience: one run of the profile's teacher in fast mode (`protocol`: against the protocol
// read exactly instead of the interpreter).
Result<RunMetrics> run_fast(const Profile& profile, const robot::Description& robot,
                            const interp::Options& options, std::uint64_t seed,
                            interp::EpisodeOptions episode = {}, Measurement measurement = {},
                            bool protocol = false);

}  // namespace tbt::teach

#pragma once
// tbt-interpreter: turns touches into posture changes and learns new meanings from the teacher's
// corrections (services/interpreter/README.md). Subscribes tactile, joint_states, imu, teach,
// motion and example_edit; publishes live and final interpretations and the examples (late
// joiners get the whole history); applies the user's example edits (enable, disable, delete);
// keeps the examples of one user profile in an SQLite database, acknowledging each only once it
// is durable.
//
// Threads: run() does everything; the middleware's threads only queue what arrives and wake it.
#include <memory>
#include <string>

#include "tbt/core/error.hpp"
#include "tbt/dds/participant.hpp"
#include "tbt/examples/database.hpp"
#include "tbt/interp/episode.hpp"
#include "tbt/interp/interpreter.hpp"
#include "tbt/robot/description.hpp"

namespace tbt::interpreter {

// The episode detector behind the contact model: EpisodeOptions' defaults, with the support
// margin off. The contact model predicts what the soles carry and the detector sees only what it
// does not explain, so the detector's own "loaded before the touch" margin would hide real touches.
inline interp::EpisodeOptions service_episode_options() {
  interp::EpisodeOptions o;
  o.support_margin = 0.0f;
  return o;
}

struct ServiceOptions {
  interp::Options interpreter = interp::recommended_options();
  interp::EpisodeOptions episode = service_episode_options();
  double live_rate = 20.0;  // Hz: live interpretations during an episode at most; 0: every frame
  std::string user = "default";  // teach requests and edits for another user are rejected
  bool verbose = false;          // episodes, the contact model and restarts on stderr
};

class Service {
 public:
  // Loads the examples from `db` (the kernel gets the active ones; episode ids continue after the
  // last one taught), publishes the whole history on rt/tbt/examples, then subscribes to the
  // inputs. `robot`, `db` and `participant` must outlive the service.
  static Result<std::unique_ptr<Service>> create(const robot::Description& robot,
                                                 ServiceOptions options, examples::Database& db,
                                                 dds::Participant& participant);
  ~Service();
  Service(const Service&) = delete;
  Service& operator=(const Service&) = delete;

  // Until dds::ShutdownSignal or stop().
  void run();
  // Makes run() return soon; from any thread.
  void stop();

 private:
  class Impl;
  explicit Service(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace tbt::interpreter

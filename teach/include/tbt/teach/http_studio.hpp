#pragma once
// DDS mode: the same teacher against the running stack (tbt-sim, tbt-interpreter, tbt-editor,
// started by the user), through the editor's HTTP control API and the simulator's virtual finger
// (README.md, "DDS mode"). Real time: a touch takes as long as the finger, the release hold and
// the servos. The interpreter's configuration is whatever tbt-interpreter was started with.
#include <memory>
#include <string>
#include <vector>

#include "tbt/robot/description.hpp"
#include "tbt/teach/teacher.hpp"

namespace httplib {
class Client;
}

namespace tbt::teach {

class HttpStudio : public Studio {
 public:
  // Connects, waits (up to `wait_s`) until the editor sees the robot and a ready interpreter,
  // then loads a fresh motion of every motor with one keyframe (`start`) at time 0, paused.
  static Result<std::unique_ptr<HttpStudio>> open(const std::string& host, int port,
                                                  const robot::Description& robot,
                                                  const std::vector<double>& start,
                                                  const std::string& motion_name,
                                                  double wait_s = 30.0);
  ~HttpStudio() override;

  Result<std::vector<double>> seek(double time) override;
  Result<Response> touch(std::span<const Press> presses) override;
  Result<std::vector<double>> teach(std::span<const double> shown) override;
  Result<void> set_posture(std::span<const double> posture) override;
  Result<void> keep_keyframe() override;

  // The interpreter's configuration line, as it reports it on diagnostics.
  const std::string& interpreter_config() const { return interpreter_config_; }

 private:
  HttpStudio(const std::string& host, int port, const robot::Description& robot);
  struct Reply;
  Result<Reply> call(const std::string& method, const std::string& path, const std::string& body);
  Result<Reply> state();
  Result<std::vector<double>> posture_of(const Reply& state) const;
  // Waits (bounded) until the measured joints (the `joints` events) are within 0.03 rad of
  // `posture`: a loaded joint may sag a little under the weight.
  void wait_robot_at(const std::vector<double>& posture, double timeout_s);

  std::string host_;
  int port_;
  const robot::Description& robot_;
  std::unique_ptr<httplib::Client> http_;
  std::string interpreter_config_;
  std::vector<double> before_;  // the posture before the last touch
  bool last_seen_ = false;
};

}  // namespace tbt::teach

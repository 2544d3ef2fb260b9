#pragma once
// Per-process health on rt/tbt/diagnostics: who (process, host, pid, roles), which IDL version, a
// level and message, and key/value details; published on change and at least once a second.
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "tbt/dds/participant.hpp"

namespace tbt::dds {

// The roles a process announces in Diagnostics_.roles: what it is on the bus, so a peer finds
// the robot or the simulator whatever the process is called.
namespace role {
inline constexpr const char* kRobot = "robot";          // joint_states, imu, tactile out;
                                                        // joint_command in (tbt-sim, tbt-bridge)
inline constexpr const char* kSimulator = "simulator";  // sim/touch, sim/control in (tbt-sim)
inline constexpr const char* kInterpreter = "interpreter";
inline constexpr const char* kEditor = "editor";
inline constexpr const char* kRecorder = "recorder";
inline constexpr const char* kMonitor = "monitor";
}  // namespace role

// Whether `sample` announces `role`.
bool has_role(const tbt_msgs::msg::dds_::Diagnostics_& sample, std::string_view role);
// The roles of a process that names none: its name without the "tbt-" prefix ("tbt-editor" ->
// {"editor"}).
std::vector<std::string> default_roles(std::string_view process);

class DiagnosticsPublisher {
 public:
  // Roles from the process name (default_roles).
  static Result<std::unique_ptr<DiagnosticsPublisher>> create(Participant& participant,
                                                              std::string process);
  static Result<std::unique_ptr<DiagnosticsPublisher>> create(Participant& participant,
                                                              std::string process,
                                                              std::vector<std::string> roles);
  void set(uint8_t level, std::string message);
  void set_value(const std::string& key, std::string value);
  // Publishes now. Called by the owner's loop at its own pace (cheap; not real-time critical).
  void publish();
  // Publishes if a second has passed since the last time.
  void publish_if_due();

 private:
  DiagnosticsPublisher() = default;
  std::unique_ptr<Writer<std::remove_cvref_t<decltype(topics::kDiagnostics)>>> writer_;
  std::mutex mutex_;
  tbt_msgs::msg::dds_::Diagnostics_ msg_;
  std::map<std::string, std::string> values_;
  std::chrono::steady_clock::time_point last_{};
};

}  // namespace tbt::dds

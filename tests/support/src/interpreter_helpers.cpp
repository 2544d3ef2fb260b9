#include "tbt/testing/interpreter_helpers.hpp"
#include "tbt/testing/diagnostics.hpp"

namespace tbt::testing {

int head_top_sensor(const robot::Description& robot) {
  for (const auto& s : robot.sensors()) {
    if (robot.links()[s.link].name == "head" && s.normal.z() > 0.9) return s.id;
  }
  return -1;
}

bool step_until_interpreter_ready(SimClient& sim, DiagnosticsProbe& diagnostics, pid_t pid) {
  auto ready = [pid](const tbt_msgs::msg::dds_::Diagnostics_& d) {
    if (d.process() != "tbt-interpreter") return false;
    if (pid > 0 && d.pid() != static_cast<std::uint32_t>(pid)) return false;
    return diagnostics_value(d, "skin") == "ready";
  };
  for (int i = 0; i < 20; ++i) {
    if (!sim.step(250)) return false;
    if (diagnostics.wait(ready, std::chrono::milliseconds(500))) return true;
  }
  return false;
}

}  // namespace tbt::testing

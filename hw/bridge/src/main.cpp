// tbt-bridge: the robot's board on the bus (see bridge.hpp), and the emergency-stop client.
#include <cstdio>
#include <string>

#include "bridge.hpp"
#include "tbt/cli/program.hpp"
#include "tbt/dds/time.hpp"

namespace {

constexpr const char* kUsage =
    "usage: tbt-bridge --can URI [--robot DIR] [--domain N] [--profiles FILE]\n"
    "                  [--hold-timeout S] [--release-timeout S] [--on-timeout "
    "compliant|torque-off]\n"
    "                  [--max-speed RAD_S] [--board-timeout S] [--command-rate HZ]\n"
    "                  [--state-rate HZ] [--no-interpolation] [--quiet]\n"
    "       tbt-bridge --estop|--reenable [--source NAME] [--wait S] [--domain N] [--profiles "
    "FILE]\n"
    "  --can URI           socketcan://can0, socketcan://vcan0?fd=1,\n"
    "                      udp://127.0.0.1:PORT?peer=127.0.0.1:PORT[&fd=1]\n"
    "  --robot DIR         robot description (joint names, limits); default: the M3-Neony\n"
    "  --hold-timeout S    no command for S after the last one's motion ended: hold (0.5)\n"
    "  --release-timeout S holding for S: go --on-timeout (default 0 = hold for ever)\n"
    "  --on-timeout MODE   compliant (default) or torque-off\n"
    "  --max-speed RAD_S   cap on every joint's speed (default: the URDF's velocities)\n"
    "  --board-timeout S   no board heartbeat for S: the board is lost (0.3)\n"
    "  --command-rate HZ   most command cycles per second, coalescing to the latest\n"
    "                      (default 50 classic / 200 FD on SocketCAN, no limit on UDP)\n"
    "  --state-rate HZ     state rate asked for in HELLO (default 0: the board's own)\n"
    "  --no-interpolation  send each playback command as it comes (default: between two, the\n"
    "                      motion's line at the command rate, where it is >= 100 Hz)\n"
    "  --estop, --reenable latch / release the emergency stop of the bridges on the domain\n"
    "                      (rt/tbt/bridge/estop); exit 0 once every bridge found acknowledged\n"
    "                      it, 1 when none answers within --wait S (5)\n";

const tbt::cli::Program program("tbt-bridge", kUsage);

// --estop / --reenable: one sample on rt/tbt/bridge/estop, acknowledged by every bridge that
// matched. The bridge acts on it in its listener, before it acknowledges.
int send_estop(bool stop, const std::string& source, double wait,
               const tbt::dds::ParticipantOptions& po) {
  auto participant = tbt::dds::Participant::create(po);
  if (!participant) return program.fail(participant.error());
  auto writer = (*participant)->make_writer(tbt::bridge::kEstopTopic);
  if (!writer) return program.fail(writer.error());
  const auto bound = std::chrono::milliseconds(static_cast<long>(wait * 1000));
  if (!(*writer)->wait_for_matched(1, bound)) {
    std::fprintf(stderr, "tbt-bridge: no tbt-bridge found on domain %d\n",
                 (*participant)->domain_id());
    return 1;
  }
  tbt_msgs::msg::dds_::Pedal_ p;
  p.header().stamp(tbt::dds::stamp_now());
  p.pressed(stop);
  p.source(source);
  if (!(*writer)->write(p) ||
      (*writer)->raw()->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(wait)) !=
          eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
    std::fprintf(stderr, "tbt-bridge: the %s was not acknowledged\n",
                 stop ? "emergency stop" : "re-enable");
    return 1;
  }
  std::printf("%s acknowledged by %zu bridge(s) on domain %d\n",
              stop ? "emergency stop" : "re-enable", (*writer)->matched(),
              (*participant)->domain_id());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  auto args =
      program.parse(argc, argv,
                    {"can", "robot", "hold-timeout", "release-timeout", "on-timeout", "max-speed",
                     "board-timeout", "command-rate", "state-rate", "source", "wait"},
                    {"estop", "reenable", "quiet", "no-interpolation"});
  if (!args) return program.usage_error(args.error().message);
  if (args->flag("help")) return program.help();
  auto bus = program.bus_options(*args);
  if (!bus) return program.usage_error(bus.error().message);
  const tbt::dds::ParticipantOptions& po = *bus;

  if (args->flag("estop") || args->flag("reenable")) {
    if (args->flag("estop") && args->flag("reenable"))
      return program.usage_error("--estop or --reenable, not both");
    auto wait = args->number("wait", 5, 0.1, 600);
    if (!wait) return program.usage_error(wait.error().message);
    return send_estop(args->flag("estop"), args->get("source", "operator"), *wait, po);
  }

  if (!args->has("can")) return program.usage_error("--can URI is required");
  tbt::bridge::BridgeOptions o;
  auto hold = args->number("hold-timeout", 0.5, 0.01, 3600);
  auto release = args->number("release-timeout", 0.0, 0.0, 86400);
  auto max_speed = args->number("max-speed", 0.0, 0.0, 100);
  auto board_timeout = args->number("board-timeout", 0.3, 0.05, 60);
  auto rate = args->number("command-rate", -1, -1, 10000);
  auto state_rate = args->number("state-rate", 0, 0, 2550);
  for (const auto* r : {&hold, &release, &max_speed, &board_timeout, &rate, &state_rate}) {
    if (!*r) return program.usage_error(r->error().message);
  }
  const std::string on_timeout = args->get("on-timeout", "compliant");
  if (on_timeout == "compliant") {
    o.on_timeout = tbt::can::JointMode::kCompliant;
  } else if (on_timeout == "torque-off") {
    o.on_timeout = tbt::can::JointMode::kTorqueOff;
  } else {
    return program.usage_error("option --on-timeout: '" + on_timeout +
                               "' is not compliant or torque-off");
  }
  if (*release > 0.0 && *release <= *hold) {
    return program.usage_error(
        "option --release-timeout: must be longer than --hold-timeout (or 0 = never)");
  }
  o.hold_timeout = *hold;
  o.release_timeout = *release;
  o.max_speed = *max_speed;
  o.board_timeout = *board_timeout;
  o.command_rate = *rate;
  o.state_rate_hz = static_cast<unsigned>(*state_rate / 10) * 10;
  o.quiet = args->flag("quiet");
  o.interpolate = !args->flag("no-interpolation");

  auto robot = tbt::robot::Description::load(args->get("robot", TBT_DEFAULT_ROBOT));
  if (!robot) return program.fail(robot.error());
  auto transport = tbt::can::open_transport(args->get("can"));
  if (!transport) return program.fail(transport.error());
  const std::string where = (*transport)->describe();

  auto participant = program.join_bus(po);
  if (!participant) return program.fail(participant.error());
  auto bridge = tbt::bridge::Bridge::create(o, *robot, std::move(*transport), **participant);
  if (!bridge) return program.fail(bridge.error());
  std::fprintf(stderr, "tbt-bridge: robot '%s' (%zu motors, %zu sensors) on %s, domain %d\n",
               robot->name().c_str(), robot->motor_count(), robot->sensor_count(), where.c_str(),
               (*participant)->domain_id());
  (*bridge)->run();
  std::fprintf(stderr, "tbt-bridge: stopped\n");
  return 0;
}

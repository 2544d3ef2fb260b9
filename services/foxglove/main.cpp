// tbt-foxglove: the bus in Foxglove or Lichtblick, live, over the Foxglove WebSocket protocol
// (README.md beside this file): every topic of the table with its IDL schema, the robot's
// description for the 3D panel and, only with --allow-publish, the editor's commands from the
// client.
#include <cstdio>
#include <sstream>

#include "bridge.hpp"
#include "tbt/cli/program.hpp"
#include "tbt/dds/diagnostics.hpp"
#include "tbt/robot/description.hpp"

namespace {

constexpr const char* kUsage =
    "usage: tbt-foxglove [--bind ADDR] [--port N] [--robot DIR] [--allow-host NAMES]\n"
    "                    [--allow-origin ORIGINS] [--allow-publish] [--domain N] [--profiles "
    "FILE]\n"
    "  a Foxglove WebSocket server (foxglove.websocket.v1) of every topic of the bus;\n"
    "  open ws://127.0.0.1:8765 in Foxglove or Lichtblick\n"
    "  --bind ADDR          the address to listen on (127.0.0.1: this machine only)\n"
    "  --port N             the port (8765, Foxglove's default; 0: any free one)\n"
    "  --robot DIR          the robot description served to the 3D panel (the shipped one)\n"
    "  --allow-host NAMES   host names a client may address besides 127.0.0.1, localhost, ::1\n"
    "                       and --bind (comma-separated)\n"
    "  --allow-origin LIST  web pages that may connect, by origin, e.g. https://app.foxglove.dev\n"
    "                       (comma-separated; a client that sends no Origin may always)\n"
    "  --allow-publish      let clients publish joint_command, pedal, sim/touch and\n"
    "                       sim/control, each message checked before it reaches the bus (off)\n"
    "exit status: 0 stopped by Ctrl-C / SIGTERM, 1 a failure (the port, the bus, the robot),\n"
    "  2 a bad command line\n";

}  // namespace

int main(int argc, char** argv) {
  const tbt::cli::Program program("tbt-foxglove", kUsage);
  auto args = program.parse(argc, argv, {"bind", "port", "robot", "allow-host", "allow-origin"},
                            {"allow-publish"});
  if (!args) return program.usage_error(args.error().message);
  if (args->flag("help")) return program.help();
  auto port = args->number("port", 8765, 0, 65535);
  if (!port) return program.usage_error(port.error().message);
  if (*port != static_cast<double>(static_cast<int>(*port))) {
    return program.usage_error("option --port: " + args->get("port") + " is not a whole number");
  }
  auto bus = program.bus_options(*args);
  if (!bus) return program.usage_error(bus.error().message);
  tbt::foxglove::BridgeOptions o;
  o.bind = args->get("bind", "127.0.0.1");
  o.port = static_cast<std::uint16_t>(*port);
  o.allow_hosts = args->list("allow-host");
  o.allow_origins = args->list("allow-origin");
  o.allow_publish = args->flag("allow-publish");
  auto robot = tbt::robot::Description::load(args->get("robot", TBT_DEFAULT_ROBOT));
  if (!robot) return program.fail(robot.error());
  auto participant = program.join_bus(*bus);
  if (!participant) return program.fail(participant.error());
  auto bridge = tbt::foxglove::Bridge::start(**participant, *robot, o);
  if (!bridge) return program.fail(bridge.error());
  auto diag = tbt::dds::DiagnosticsPublisher::create(**participant, "tbt-foxglove", {"foxglove"});
  if (!diag) return program.fail(diag.error());
  const std::string url = "ws://" +
                          (o.bind.find(':') != std::string::npos ? "[" + o.bind + "]" : o.bind) +
                          ":" + std::to_string((*bridge)->port());
  (*diag)->set_value("url", url);
  (*diag)->set_value("client_publish", o.allow_publish ? "on" : "off");
  std::printf("tbt-foxglove: serving %s on %s (client publishing %s), domain %d\n",
              robot->name().c_str(), url.c_str(), o.allow_publish ? "ON" : "off",
              (*participant)->domain_id());
  std::fflush(stdout);
  while (!tbt::dds::ShutdownSignal::wait_for(std::chrono::milliseconds(500))) {
    const auto c = (*bridge)->counters();
    (*diag)->set_value("clients", std::to_string(c.clients));
    (*diag)->set_value("forwarded", std::to_string(c.forwarded));
    (*diag)->set_value("dropped", std::to_string(c.dropped));
    (*diag)->set_value("published", std::to_string(c.published));
    (*diag)->set_value("refused", std::to_string(c.refused));
    (*diag)->set(c.dropped ? tbt_msgs::msg::DIAG_WARN : tbt_msgs::msg::DIAG_OK,
                 c.dropped ? "messages dropped for a slow client" : "serving");
    (*diag)->publish_if_due();
  }
  bridge->reset();
  std::printf("tbt-foxglove: stopped\n");
  return 0;
}

// tbt-sim: the simulated robot on the bus (tbt::sim::Simulator around a tbt::sim::World, see
// simulator.hpp), or with --board URI the board behind tbt-bridge (board_link.hpp).
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include "board_link.hpp"
#include "tbt/cli/program.hpp"
#include "tbt/dds/participant.hpp"
#include "tbt/robot/description.hpp"
#include "tbt/sim/simulator.hpp"
#include "tbt/sim/world.hpp"

namespace {

constexpr const char* kUsage =
    "usage: tbt-sim [--robot DIR] [--domain N] [--profiles FILE] [--lockstep]\n"
    "               [--physics-rate HZ] [--iterations N] [--tactile-rate HZ] [--joint-rate HZ]\n"
    "               [--imu-rate HZ] [--seed N] [--model SPEC] [--quiet] [--no-interpolation]\n"
    "               [--board URI [--board-rate HZ] [--host-timeout S]]\n"
    "  --robot DIR        robot description (robot.urdf + skin.csv); default: the shipped "
    "M3-Neony\n"
    "  --lockstep         start paused; advance only on rt/tbt/sim/control STEP (deterministic)\n"
    "  --physics-rate HZ  physics steps per simulated second (default 1000)\n"
    "  --tactile-rate, --joint-rate, --imu-rate HZ  publishing rates (default 200, 100, 100; 0 = "
    "off)\n"
    "  --model SPEC       the physics model's cost options, applied last (sim/README.md,\n"
    "                     Benchmark), e.g. 'classic' for the model before merged fixed links,\n"
    "                     sphere-box pads and the solver's one-body rows (default: default,\n"
    "                     or the environment's TBT_SIM_MODEL)\n"
    "  --no-interpolation step to each playback command instead of moving along the line\n"
    "                     between two (JointCommand_'s motion_time / playback_rate)\n"
    "  --board URI        act as the board behind tbt-bridge: speak the CAN protocol over URI\n"
    "                     (udp://HOST:PORT?peer=HOST:PORT[&fd=1] or socketcan://IFACE[?fd=1])\n"
    "                     instead of publishing sensor topics and reading joint_command\n"
    "  --board-rate HZ    state cycles per simulated second (default 200 classic, 1000 FD)\n"
    "  --host-timeout S   no host heartbeat for S (wall clock): hold (default 0.3)\n";

const tbt::cli::Program program("tbt-sim", kUsage);

}  // namespace

int main(int argc, char** argv) {
  auto args = program.parse(argc, argv,
                            {"robot", "physics-rate", "iterations", "tactile-rate", "joint-rate",
                             "imu-rate", "seed", "model", "board", "board-rate", "host-timeout"},
                            {"lockstep", "quiet", "no-interpolation"});
  if (!args) return program.usage_error(args.error().message);
  if (args->flag("help")) return program.help();
  auto bus = program.bus_options(*args);
  if (!bus) return program.usage_error(bus.error().message);
  auto physics = args->number("physics-rate", 1000, 100, 10000);
  auto iterations = args->number("iterations", tbt::sim::WorldOptions{}.solver_iterations, 1, 1000);
  auto tactile = args->number("tactile-rate", 200, 0, 10000);
  auto joint = args->number("joint-rate", 100, 0, 10000);
  auto imu = args->number("imu-rate", 100, 0, 10000);
  auto seed = args->number("seed", 1, 0, 1e15);
  auto board_rate = args->number("board-rate", 0, 0, 10000);
  auto host_timeout = args->number("host-timeout", 0.3, 0.05, 60);
  for (const auto* r :
       {&physics, &iterations, &tactile, &joint, &imu, &seed, &board_rate, &host_timeout}) {
    if (!*r) return program.usage_error(r->error().message);
  }

  auto description = tbt::robot::Description::load(args->get("robot", TBT_DEFAULT_ROBOT));
  if (!description) return program.fail(description.error());

  tbt::sim::WorldOptions wo;
  wo.step = 1.0 / *physics;
  wo.solver_iterations = static_cast<int>(*iterations);
  wo.seed = static_cast<std::uint64_t>(*seed);
  if (*imu > 0) wo.imu_window = 1.0 / *imu;  // the IMU's mean over its own sample period
  // --model, or TBT_SIM_MODEL (to run a whole test against a model variant).
  const char* env_model = std::getenv("TBT_SIM_MODEL");
  const std::string model = args->get("model", env_model != nullptr ? env_model : "default");
  if (const auto wrong = tbt::sim::parse_model(model, wo); !wrong.empty()) {
    return program.usage_error("--model: " + wrong);
  }
  if (model != "default") {
    std::fprintf(stderr, "tbt-sim: model %s\n", tbt::sim::describe_model(wo).c_str());
  }
  auto world = tbt::sim::World::create(*description, wo);
  if (!world) return program.fail(world.error());

  auto participant = program.join_bus(*bus);
  if (!participant) return program.fail(participant.error());

  std::unique_ptr<tbt::sim::BoardLink> board;
  if (args->has("board")) {
    auto b = tbt::sim::BoardLink::open(args->get("board"), **world,
                                       tbt::sim::BoardOptions{*board_rate, *host_timeout});
    if (!b) return program.fail(b.error());
    board = std::move(*b);
    std::fprintf(stderr, "tbt-sim: acting as the board on %s, %.0f state cycles/s\n",
                 board->transport_text().c_str(), board->state_rate());
  }

  tbt::sim::SimulatorOptions so;
  so.tactile_rate = *tactile;
  so.joint_rate = *joint;
  so.imu_rate = *imu;
  so.quiet = args->flag("quiet");
  so.interpolate = !args->flag("no-interpolation");
  auto sim = tbt::sim::Simulator::create(**world, **participant, so, board.get());
  if (!sim) return program.fail(sim.error());
  std::fprintf(stderr, "tbt-sim: robot '%s' (%zu motors, %zu sensors) on domain %d, %s\n",
               description->name().c_str(), description->motor_count(), description->sensor_count(),
               (*participant)->domain_id(),
               args->flag("lockstep") ? "lock-step (paused)" : "real time");
  (*sim)->run(args->flag("lockstep"));
  std::fprintf(stderr, "tbt-sim: stopped at t=%.3f s after %llu steps\n", (*world)->time(),
               static_cast<unsigned long long>((*world)->steps()));
  return 0;
}

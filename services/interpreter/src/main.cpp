// tbt-interpreter: the touch interpreter on the bus (see service.hpp), and the user's examples
// exported or imported as JSON lines.
#include <cstdio>
#include <filesystem>
#include <string>

#include "service.hpp"
#include "tbt/cli/program.hpp"
#include "tbt/core/files.hpp"
#include "tbt/examples/robot_info.hpp"

namespace {

constexpr const char* kUsage =
    "usage: tbt-interpreter [--robot DIR] [--domain N] [--profiles FILE] [--user NAME]\n"
    "         [--data-dir DIR] [--kernel tbt-avg|tbt-norm|tbt|naive|knn] [--knn-k K] [--residual]\n"
    "         [--gamma G] [--symmetry] [--max-change RAD] [--no-clamp] [--balance]\n"
    "         [--context-floor RAD] [--threshold X] [--no-derive-parts] [--no-split-parts]\n"
    "         [--no-share-parts] [--no-near-patches] [--no-complete-patterns]\n"
    "         [--damp-unexplained] [--push-prior] [--no-accept-inferred]\n"
    "         [--no-majority-meaning] [--pattern-scales] [--decompose] [--cog-velocity]\n"
    "         [--cog-floor M/S]\n"
    "         [--release-threshold X] [--hold S] [--intensity peak|integral] [--live-rate HZ]\n"
    "  --user NAME      user profile: examples live in DATA_DIR/NAME.sqlite (default: default)\n"
    "  --data-dir DIR   default $TBT_DATA_DIR, else $HOME/.local/share/tbt\n"
    "  --kernel         tbt-avg (default: the papers' kernel, averaging the examples of a touch\n"
    "                   pattern by context), tbt-norm, tbt (the papers' kernel as written), naive\n"
    "                   or knn (common/interp/README.md, Kernel)\n"
    "  --residual       store shown minus prediction, so a taught example reproduces exactly\n"
    "                   (default: the shown change as such; --no-residual is accepted)\n"
    "  --gamma G        project predictions onto the motion's keyframes with L1 penalty G\n"
    "  --context-floor RAD  no context component's scale below RAD (0.1; 0: the design's rule,\n"
    "                   which measured joints that never repeat exactly defeat)\n"
    "  --no-derive-parts  a touch taught whole teaches only itself (default: the part no smaller\n"
    "                   taught pattern covers is derived from it; common/interp/README.md)\n"
    "  --no-split-parts a derived rest of several sensors, or a touch nothing of which is taught,\n"
    "                   is not shared among its sensors by body nearness (default: it is)\n"
    "  --no-share-parts a derived part keeps the whole's change less the covered part's\n"
    "                   prediction (default: only its own sensors' share of it)\n"
    "  --no-near-patches a press on a patch no taught touch has pressed means nothing (default:\n"
    "                   it is read as the nearest taught patch within 6 cm, if that one is free)\n"
    "  --no-complete-patterns such a press among others is read as that nearest patch too\n"
    "                   (default: as the one that makes the touch a taught combination, if any)\n"
    "  --push-prior     a press nothing taught answers moves the joint the push turns, the way\n"
    "                   it turns it, by the taught examples' typical size (default: nothing)\n"
    "  --no-accept-inferred a teach request without a shown change (the editor's word that an\n"
    "                   inferred response stood) is ignored (default: taught as it answered)\n"
    "  --damp-unexplained tbt-avg: the taught patterns of a touch are shrunk by the pressure no\n"
    "                   taught pattern explains, as the papers' kernel does (default: they answer\n"
    "                   whole)\n"
    "  --no-majority-meaning tbt-avg: every example of a pattern answers (default: those whose\n"
    "                   change points away from the meaning best supported near the posture are\n"
    "                   left out)\n"
    "  --pattern-scales each touch pattern fits its own context scales from its examples\n"
    "  --decompose      store a touch partly covered by taught patterns as its uncovered part\n"
    "  --cog-velocity   the context carries the centre of mass's velocity as estimated from the\n"
    "                   joints and the IMU (published on rt/tbt/cog_state either way)\n"
    "  --cog-floor M/S  no CoG-velocity component's scale below M/S (0.01)\n"
    "  --threshold X    fraction of full scale over the baseline that starts a touch (0.05)\n"
    "  --max-episode S  a touch still on after S seconds ends without a meaning (10)\n"
    "  --export FILE    write the user's examples to FILE (JSON lines, see common/examples_db) and "
    "exit\n"
    "  --import FILE    add FILE's examples to the user's database (all or none) and exit\n";

// The options over ServiceOptions' defaults (the sweep's recommendation, teach/README.md); an
// error is a bad command line.
tbt::Result<tbt::interpreter::ServiceOptions> service_options(const tbt::cli::Args& args) {
  tbt::interpreter::ServiceOptions o;
  tbt::interp::Options& in = o.interpreter;
  tbt::interp::EpisodeOptions& eo = o.episode;
  TBT_TRY(kernel,
          tbt::interp::parse_kernel(args.get("kernel", tbt::interp::kernel_name(in.kernel))));
  TBT_TRY(knn, args.number("knn-k", in.knn_k, 1, 1000));
  TBT_TRY(gamma, args.number("gamma", in.projection_gamma, -1, 1e6));
  TBT_TRY(max_change, args.number("max-change", in.max_change, 0, 10));
  TBT_TRY(floor, args.number("context-floor", in.context_floor, 0, 10));
  TBT_TRY(cog_floor, args.number("cog-floor", in.cog_floor, 0, 10));
  TBT_TRY(threshold, args.number("threshold", eo.on_threshold, 0.001, 1));
  TBT_TRY(release, args.number("release-threshold", eo.off_threshold, 0.0, 1));
  TBT_TRY(hold, args.number("hold", eo.hold, 0.0, 10));
  TBT_TRY(max_episode, args.number("max-episode", eo.max_duration, 0.5, 3600));
  TBT_TRY(settle, args.number("settle", eo.settle, 0.0, 60));
  TBT_TRY(live, args.number("live-rate", o.live_rate, 0, 1000));
  if (release > threshold) {
    return tbt::make_error("--release-threshold must not exceed --threshold");
  }
  if (args.flag("residual") && args.flag("no-residual")) {
    return tbt::make_error("--residual and --no-residual together");
  }
  const std::string intensity = args.get("intensity", eo.integral ? "integral" : "peak");
  if (intensity != "peak" && intensity != "integral") {
    return tbt::make_error("--intensity must be peak or integral, not '" + intensity + "'");
  }
  in.kernel = kernel;
  in.knn_k = static_cast<int>(knn);
  in.projection_gamma = gamma;
  in.max_change = max_change;
  in.context_floor = floor;
  in.cog_floor = cog_floor;
  if (args.flag("residual")) in.residual = true;
  if (args.flag("no-residual")) in.residual = false;
  if (args.flag("symmetry")) in.symmetry = true;
  if (args.flag("no-clamp")) in.clamp_limits = false;
  if (args.flag("balance")) in.balance = true;
  if (args.flag("no-derive-parts")) in.derive_parts = false;
  if (args.flag("no-split-parts")) in.split_parts = false;
  if (args.flag("no-share-parts")) in.share_parts = false;
  if (args.flag("no-near-patches")) in.near_patches = false;
  if (args.flag("no-complete-patterns")) in.complete_patterns = false;
  if (args.flag("damp-unexplained")) in.damp_unexplained = true;
  if (args.flag("push-prior")) in.push_prior = true;
  if (args.flag("no-accept-inferred")) in.accept_inferred = false;
  if (args.flag("no-majority-meaning")) in.majority_meaning = false;
  if (args.flag("pattern-scales")) in.pattern_scales = true;
  if (args.flag("decompose")) in.decompose = true;
  if (args.flag("cog-velocity")) in.cog_velocity = true;
  eo.on_threshold = static_cast<float>(threshold);
  eo.off_threshold = static_cast<float>(release);
  eo.hold = hold;
  eo.max_duration = max_episode;
  eo.settle = settle;
  eo.integral = intensity == "integral";
  o.live_rate = live;
  o.user = args.get("user", o.user);
  if (o.user.empty() || o.user.find_first_of("/\\") != std::string::npos || o.user[0] == '.') {
    return tbt::make_error("--user '" + o.user + "' is not a valid profile name");
  }
  o.verbose = args.flag("verbose");
  return o;
}

}  // namespace

int main(int argc, char** argv) {
  const tbt::cli::Program program("tbt-interpreter", kUsage);
  auto args =
      program.parse(argc, argv,
                    {"robot", "user", "data-dir", "kernel", "knn-k", "gamma", "max-change",
                     "context-floor", "cog-floor", "threshold", "release-threshold", "hold",
                     "max-episode", "settle", "intensity", "live-rate", "export", "import"},
                    {"residual", "no-residual", "symmetry", "no-clamp", "balance", "verbose",
                     "no-derive-parts", "no-split-parts", "no-share-parts", "no-near-patches",
                     "no-complete-patterns", "damp-unexplained", "push-prior", "no-accept-inferred",
                     "no-majority-meaning", "pattern-scales", "decompose", "cog-velocity"});
  if (!args) return program.usage_error(args.error().message);
  if (args->flag("help")) return program.help();
  auto options = service_options(*args);
  if (!options) return program.usage_error(options.error().message);
  auto bus = program.bus_options(*args);
  if (!bus) return program.usage_error(bus.error().message);

  auto robot = tbt::robot::Description::load(args->get("robot", TBT_DEFAULT_ROBOT));
  if (!robot) return program.fail(robot.error());
  const std::string& user = options->user;
  const std::filesystem::path dir = args->get("data-dir", tbt::default_data_dir().string());
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) {
    return program.fail({tbt::ErrorCode::kUnavailable,
                         "cannot create data directory " + dir.string() + ": " + ec.message()});
  }
  // The robot's limits bound what may be taught or imported (record.hpp, check_record).
  const auto info =
      tbt::examples::robot_info(*robot, {.integral = options->episode.integral,
                                         .max_episode = options->episode.max_duration,
                                         .cog_velocity = options->interpreter.cog_velocity});
  auto db = tbt::examples::Database::open(dir / (user + ".sqlite"), info);
  if (!db) return program.fail(db.error());
  if (args->has("export")) {
    if (auto r = (*db)->export_file(args->get("export")); !r) return program.fail(r.error());
    auto n = (*db)->count();
    std::fprintf(stderr, "tbt-interpreter: exported %zu examples of user '%s' to %s\n", n ? *n : 0,
                 user.c_str(), args->get("export").c_str());
    return 0;
  }
  if (args->has("import")) {
    auto n = (*db)->import_file(args->get("import"));
    if (!n) return program.fail(n.error());
    std::fprintf(stderr, "tbt-interpreter: imported %zu examples into user '%s' (%s)\n", *n,
                 user.c_str(), (*db)->path().c_str());
    return 0;
  }

  auto participant = program.join_bus(*bus);
  if (!participant) return program.fail(participant.error());
  auto service = tbt::interpreter::Service::create(*robot, *options, **db, **participant);
  if (!service) return program.fail(service.error());
  std::fprintf(stderr, "tbt-interpreter: user '%s', %s, database %s, domain %d\n", user.c_str(),
               options->interpreter.describe().c_str(), (*db)->path().c_str(),
               (*participant)->domain_id());
  (*service)->run();
  std::fprintf(stderr, "tbt-interpreter: stopped\n");
  return 0;
}

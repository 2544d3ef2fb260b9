// tbt-teach: simulated teachers against the interpreter, in process (fast mode). One run prints
// its metrics; --sweep runs the matrix of configurations x teachers x seeds and writes its
// tables and learning curves; --check says what a profile's protocol cannot express and whether
// its target postures stand balanced.
#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "tbt/cli/args.hpp"
#include "tbt/interp/refine.hpp"
#include "tbt/teach/fast.hpp"
#include "tbt/teach/http_studio.hpp"
#include "tbt/teach/profile.hpp"
#include "tbt/teach/sweep.hpp"

namespace {

using namespace tbt;
namespace fs = std::filesystem;

constexpr const char* kUsage =
    "usage:\n"
    "  tbt-teach --teacher FILE [--robot DIR] [--kernel tbt-avg|tbt-norm|tbt|naive|knn|protocol]\n"
    "            [--knn-k K] [--residual] [--decompose] [--pattern-scales] [--derive-parts]\n"
    "            [--refresh-parts] [--split-parts] [--share-parts] [--near-patches]\n"
    "            [--no-complete-patterns]\n"
    "            [--damp-unexplained] [--no-majority-meaning] [--[no-]push-prior]\n"
    "            [--[no-]accept-inferred]\n"
    "            [--gamma G] [--symmetry] [--balance] [--cog-velocity]\n"
    "            [--max-change RAD]\n"
    "            [--context-floor RAD] [--intensity peak|integral] [--seed N] [--out CSV]\n"
    "            [--joint-noise RAD] [--tilt-noise RAD]\n"
    "  tbt-teach --sweep --teachers DIR --seeds N --out DIR [--robot DIR] [--gamma G]\n"
    "            [--configs NAME,NAME,...] [--jobs N] [--bins N] [--from RUNS.csv]\n"
    "            [--context-floor RAD] [--joint-noise RAD] [--tilt-noise RAD]\n"
    "  tbt-teach --check --teacher FILE [--robot DIR]\n"
    "  tbt-teach --teacher FILE --editor HOST:PORT [--robot DIR] [--seed N] [--out CSV]\n"
    "            (DDS mode: the running tbt-editor, tbt-interpreter and tbt-sim)\n";

int usage_error(const std::string& message) {
  std::cerr << "tbt-teach: " << message << "\n" << kUsage;
  return 2;
}

int failure(const std::string& message) {
  std::cerr << "tbt-teach: " << message << "\n";
  return 1;
}

Result<void> write_file(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return make_error(path.string() + ": cannot open for writing");
  out << text;
  out.close();
  if (!out) return make_error(path.string() + ": write failed");
  return {};
}

std::string fixed(double v, int digits) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", digits, v);
  return buffer;
}

void print_metrics(const teach::Profile& p, const std::string& config, std::uint64_t seed,
                   const teach::RunMetrics& m) {
  std::cout << "teacher " << p.name << "  config " << config << "  seed " << seed << "\n"
            << "  touches " << m.touches << "  taught " << m.taught << "  accepted " << m.accepted
            << "  missed " << m.missed << "  misplaced " << m.misplaced << "  slider joints "
            << m.slider_joints << "  noticed " << m.noticed << "  edits " << m.edits << "\n"
            << "  why taught: new pattern " << m.taught_new << ", misplaced " << m.taught_misplaced
            << ", moved other joints " << m.taught_wrong << ", too small " << m.taught_small
            << ", too large " << m.taught_large << "\n"
            << "  taught/touch " << fixed(100.0 * m.ratio, 1) << " %  first quarter "
            << fixed(100.0 * m.ratio_first_quarter, 1) << " %  last quarter "
            << fixed(100.0 * m.ratio_last_quarter, 1) << " %\n"
            << "  corrections/touch " << fixed(100.0 * m.corrections_per_touch, 1)
            << " %  touches pressing a rule for the first time " << m.first_uses << "\n"
            << "  final error " << fixed(1000.0 * m.final_error, 1) << " mrad (rms "
            << fixed(1000.0 * m.final_rms, 1) << ", tolerance " << fixed(1000.0 * p.tolerance, 0)
            << ")  keyframes within tolerance " << m.keyframes_within << "/" << m.keyframes << "\n"
            << "  modelled time " << fixed(m.modelled_minutes, 1) << " min (sliders only "
            << fixed(m.editor_minutes, 1) << " min)  wall " << fixed(m.wall_s, 3) << " s\n";
}

std::string log_csv(const teach::RunMetrics& m) {
  std::ostringstream s;
  s << "touch,keyframe,rules,sensors,misplaced,taught,why,cumulative_taught,cumulative_ratio,"
       "error_before,error_after,intended,along,across,answered\n";
  std::size_t taught = 0;
  for (const teach::TouchRecord& r : m.log) {
    taught += r.taught ? 1 : 0;
    s << r.index + 1 << ',' << r.keyframe << ',' << r.rules << ',' << r.sensors << ','
      << (r.misplaced ? 1 : 0) << ',' << (r.taught ? 1 : 0) << ',' << r.why << ',' << taught << ','
      << fixed(static_cast<double>(taught) / static_cast<double>(r.index + 1), 4) << ','
      << fixed(r.error_before, 4) << ',' << fixed(r.error_after, 4) << ',' << fixed(r.intended, 4)
      << ',' << fixed(r.along, 3) << ',' << fixed(r.across, 4) << ',' << r.answered << '\n';
  }
  return s.str();
}

int check(const teach::Profile& p, const robot::Description& robot) {
  std::cout << "teacher " << p.name << ": " << p.keyframes.size() << " keyframes, "
            << p.rules.size() << " rules\n";
  const auto gaps = teach::coverage_gaps(p, robot);
  if (gaps.empty()) std::cout << "  every needed change is expressible by some rule\n";
  for (const std::string& g : gaps) std::cout << "  not expressible: " << g << "\n";
  // A target the balance refinement would move is one that refinement is bound to fight.
  int unbalanced = 0;
  for (std::size_t k = 0; k < p.keyframes.size(); ++k) {
    std::vector<double> change(robot.motor_count(), 0.0);
    const bool ok = interp::keep_balance(robot, p.keyframes[k].posture, change);
    double moved = 0.0;
    for (double c : change) moved = std::max(moved, std::abs(c));
    if (!ok || moved > 1e-6) {
      ++unbalanced;
      std::cout << "  keyframe " << k << " (t=" << p.keyframes[k].time
                << "): not statically balanced (balance would move the legs by up to "
                << fixed(moved, 3) << " rad)\n";
    }
  }
  if (unbalanced == 0) std::cout << "  every target keyframe stands balanced\n";
  return gaps.empty() && unbalanced == 0 ? 0 : 1;
}

// The measured context's noise in fast mode (teach::Measurement; defaults from the DDS run).
Result<teach::Measurement> measurement_of(const cli::Args& args) {
  teach::Measurement m;
  auto joint = args.number("joint-noise", m.joint_sd, 0.0, 1.0);
  auto tilt = args.number("tilt-noise", m.tilt_sd, 0.0, 1.0);
  if (!joint) return std::unexpected(joint.error());
  if (!tilt) return std::unexpected(tilt.error());
  m.joint_sd = *joint;
  m.tilt_sd = *tilt;
  return m;
}

int sweep(const cli::Args& args, const robot::Description& robot) {
  if (!args.has("teachers") || !args.has("out")) {
    return usage_error("--sweep needs --teachers DIR and --out DIR");
  }
  auto seeds = args.number("seeds", 5, 1, 1000);
  auto jobs = args.number("jobs", 1, 1, 64);
  auto gamma = args.number("gamma", 0.001, 0.0, 1e6);
  auto bins = args.number("bins", 10, 2, 100);
  for (const auto* r : {&seeds, &jobs, &gamma, &bins}) {
    if (!*r) return usage_error(r->error().message);
  }
  auto measurement = measurement_of(args);
  if (!measurement) return usage_error(measurement.error().message);
  std::vector<fs::path> files;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(args.get("teachers"), ec)) {
    if (entry.path().extension() == ".json") files.push_back(entry.path());
  }
  if (ec) return failure(args.get("teachers") + ": " + ec.message());
  std::ranges::sort(files);
  if (files.empty()) return failure(args.get("teachers") + ": no *.json teacher profiles");
  std::vector<teach::Profile> profiles;
  for (const fs::path& f : files) {
    auto p = teach::load_profile(f, robot);
    if (!p) return failure(p.error().message);
    profiles.push_back(std::move(*p));
  }
  auto floor = args.number("context-floor", interp::recommended_options().context_floor, 0.0, 10.0);
  if (!floor) return usage_error(floor.error().message);
  std::vector<teach::Config> configs = teach::standard_configs(*gamma, *floor);
  if (args.has("configs")) {
    std::vector<teach::Config> chosen;
    std::stringstream list(args.get("configs"));
    for (std::string name; std::getline(list, name, ',');) {
      auto it = std::ranges::find(configs, name, &teach::Config::name);
      if (it == configs.end())
        return usage_error("--configs: unknown configuration '" + name + "'");
      chosen.push_back(*it);
    }
    configs = std::move(chosen);
  }
  const auto started = std::chrono::steady_clock::now();
  Result<std::vector<teach::RunRow>> rows;
  if (args.has("from")) {
    // Summarise an earlier sweep again from its runs.csv (the learning curves need the per-touch
    // logs, so curves.csv and the figures are left as they are).
    std::ifstream in(args.get("from"), std::ios::binary);
    if (!in) return failure(args.get("from") + ": cannot open");
    std::ostringstream text;
    text << in.rdbuf();
    rows = teach::parse_runs_csv(text.str(), profiles);
    if (rows) {
      std::erase_if(*rows, [&](const teach::RunRow& r) {
        return std::ranges::find(configs, r.config, &teach::Config::name) == configs.end();
      });
    }
  } else {
    rows = teach::run_sweep(profiles, robot, configs, static_cast<int>(*seeds),
                            static_cast<int>(*jobs), *measurement);
  }
  if (!rows) return failure(rows.error().message);
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();

  const fs::path out = args.get("out");
  fs::create_directories(out, ec);
  if (ec) return failure(out.string() + ": " + ec.message());
  const teach::BestConfig best_of = teach::best_config(*rows, configs);
  const std::string& best = best_of.name;
  std::ostringstream md;
  md << "# tbt-teach sweep\n\n"
     << configs.size() << " configurations x " << profiles.size() << " teachers, " << rows->size()
     << " runs";
  if (!args.has("from")) md << " in " << fixed(wall, 1) << " s (" << *jobs << " thread(s))";
  md << "; gamma = " << *gamma << " rad^2; measured context noise: joints " << measurement->joint_sd
     << " rad, tilt " << measurement->tilt_sd << " rad (sd). "
     << teach::best_config_sentence(best_of) << "\n\n"
     << teach::summary_markdown(*rows, configs, profiles, best);
  // From an earlier sweep's runs: the summary only (runs.csv holds no per-touch log, so no curves).
  if (args.has("from")) {
    if (auto ok = write_file(out / "summary.md", md.str()); !ok) return failure(ok.error().message);
    std::cout << md.str();
    return 0;
  }
  const auto curves = teach::learning_curves(*rows, static_cast<int>(*bins));
  for (const auto& [name, text] :
       {std::pair{"runs.csv", teach::runs_csv(*rows)}, std::pair{"summary.md", md.str()},
        std::pair{"curves.csv", teach::curves_csv(curves)}}) {
    if (auto ok = write_file(out / name, text); !ok) return failure(ok.error().message);
  }
  // Curves of the best configuration, the default, the plain kernels and the protocol's floor.
  std::vector<std::string> shown = {best};
  for (const std::string& c : {teach::recommended_config().name, std::string("tbt"),
                               std::string("naive"), std::string("knn"), std::string("protocol")}) {
    if (std::ranges::find(shown, c) == shown.end() &&
        std::ranges::find(configs, c, &teach::Config::name) != configs.end()) {
      shown.push_back(c);
    }
  }
  for (const teach::Profile& p : profiles) {
    auto svg = teach::curves_svg(curves, p.name, shown);
    if (!svg) return failure(svg.error().message);
    if (auto ok = write_file(out / ("curves-" + p.name + ".svg"), *svg); !ok) {
      return failure(ok.error().message);
    }
  }
  std::cout << md.str();
  std::cerr << "tbt-teach: wrote runs.csv, summary.md, curves.csv and curves-*.svg to "
            << out.string() << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  auto parsed =
      cli::Args::parse(argc, argv,
                       {"teacher", "teachers", "robot", "kernel", "knn-k", "gamma", "max-change",
                        "intensity", "seed", "seeds", "out", "jobs", "configs", "bins", "editor",
                        "from", "context-floor", "joint-noise", "tilt-noise"},
                       {"residual",
                        "no-residual",
                        "decompose",
                        "no-decompose",
                        "pattern-scales",
                        "no-pattern-scales",
                        "derive-parts",
                        "no-derive-parts",
                        "refresh-parts",
                        "no-refresh-parts",
                        "split-parts",
                        "no-split-parts",
                        "share-parts",
                        "no-share-parts",
                        "near-patches",
                        "no-near-patches",
                        "complete-patterns",
                        "no-complete-patterns",
                        "damp-unexplained",
                        "no-damp-unexplained",
                        "majority-meaning",
                        "no-majority-meaning",
                        "push-prior",
                        "no-push-prior",
                        "accept-inferred",
                        "no-accept-inferred",
                        "symmetry",
                        "balance",
                        "cog-velocity",
                        "sweep",
                        "check",
                        "help"});
  if (!parsed) return usage_error(parsed.error().message);
  const cli::Args& args = *parsed;
  if (args.flag("help")) {
    std::cout << kUsage;
    return 0;
  }
  auto robot = robot::Description::load(args.get("robot", TBT_DEFAULT_ROBOT));
  if (!robot) return failure(robot.error().message);
  if (args.flag("sweep")) return sweep(args, *robot);

  if (!args.has("teacher")) return usage_error("--teacher FILE is needed (or --sweep)");
  auto profile = teach::load_profile(args.get("teacher"), *robot);
  if (!profile) return failure(profile.error().message);
  if (args.flag("check")) return check(*profile, *robot);

  // The defaults are interp::recommended_options(), as tbt-interpreter's.
  const interp::Options recommended = interp::recommended_options();
  auto gamma = args.number("gamma", recommended.projection_gamma, 0.0, 1e6);
  auto knn_k = args.number("knn-k", recommended.knn_k, 1, 1000);
  auto max_change = args.number("max-change", recommended.max_change, 0.0, 10.0);
  auto floor = args.number("context-floor", recommended.context_floor, 0.0, 10.0);
  auto seed = args.number("seed", static_cast<double>(profile->seed), 0, 9.007199254740992e15);
  for (const auto* r : {&gamma, &knn_k, &max_change, &floor, &seed}) {
    if (!*r) return usage_error(r->error().message);
  }
  if (args.flag("residual") && args.flag("no-residual")) {
    return usage_error("--residual and --no-residual together");
  }
  if (args.flag("decompose") && args.flag("no-decompose")) {
    return usage_error("--decompose and --no-decompose together");
  }
  if (args.flag("pattern-scales") && args.flag("no-pattern-scales")) {
    return usage_error("--pattern-scales and --no-pattern-scales together");
  }
  if (args.flag("derive-parts") && args.flag("no-derive-parts")) {
    return usage_error("--derive-parts and --no-derive-parts together");
  }
  const std::string kernel = args.get("kernel", interp::kernel_name(recommended.kernel));
  // A refinement the recommendation turns on goes with the kernel it is for (asked for, it must
  // fit the kernel asked); `on` turns it on, `off` off.
  const auto refinement = [&](bool recommended_on, const std::string& on, const std::string& off) {
    return ((recommended_on && kernel == interp::kernel_name(recommended.kernel)) ||
            args.flag(on)) &&
           !args.flag(off);
  };
  teach::Refinements r;
  r.residual = (recommended.residual || args.flag("residual")) && !args.flag("no-residual");
  r.gamma = args.has("gamma") ? *gamma : recommended.projection_gamma;
  r.symmetry = recommended.symmetry || args.flag("symmetry");
  r.balance = recommended.balance || args.flag("balance");
  r.context_floor = *floor;
  r.decompose = (recommended.decompose || args.flag("decompose")) && !args.flag("no-decompose");
  r.pattern_scales = refinement(recommended.pattern_scales, "pattern-scales", "no-pattern-scales");
  r.derive_parts = refinement(recommended.derive_parts, "derive-parts", "no-derive-parts");
  r.cog_velocity = recommended.cog_velocity || args.flag("cog-velocity");
  r.refresh_parts = refinement(recommended.refresh_parts, "refresh-parts", "no-refresh-parts");
  r.split_parts = refinement(recommended.split_parts, "split-parts", "no-split-parts");
  r.share_parts = refinement(recommended.share_parts, "share-parts", "no-share-parts");
  r.near_patches = refinement(recommended.near_patches, "near-patches", "no-near-patches");
  // Undamped and the majority meaning are tbt-avg's alone; the other kernels always damp and let
  // every example answer. Completed patterns go with near patches.
  r.undamped = kernel == "tbt-avg" &&
               refinement(!recommended.damp_unexplained, "no-damp-unexplained", "damp-unexplained");
  r.majority = kernel == "tbt-avg" &&
               refinement(recommended.majority_meaning, "majority-meaning", "no-majority-meaning");
  // (Asked for without near patches, make_config refuses it.)
  r.complete = (r.near_patches || args.flag("complete-patterns")) &&
               refinement(recommended.near_patches && recommended.complete_patterns,
                          "complete-patterns", "no-complete-patterns");
  r.push = refinement(recommended.push_prior, "push-prior", "no-push-prior");
  r.accept = r.derive_parts &&
             refinement(recommended.accept_inferred, "accept-inferred", "no-accept-inferred");
  auto config = teach::make_config(kernel, r);
  if (!config) return usage_error(config.error().message);
  config->options.knn_k = static_cast<int>(*knn_k);
  config->options.max_change = *max_change;
  interp::EpisodeOptions episode;
  const std::string intensity = args.get("intensity", "peak");
  if (intensity != "peak" && intensity != "integral") {
    return usage_error("--intensity: '" + intensity + "' (peak or integral)");
  }
  episode.integral = intensity == "integral";
  const auto s = static_cast<std::uint64_t>(std::llround(*seed));
  if (args.has("editor")) {
    // DDS mode: the interpreter's configuration is tbt-interpreter's own.
    if (profile->playback.playing || !profile->draft.empty()) {
      return failure(args.get("teacher") +
                     ": DDS mode takes neither touches while the motion plays (the editor "
                     "applies a touch only when paused) nor a draft motion yet");
    }
    const std::string where = args.get("editor");
    const auto colon = where.rfind(':');
    int port = 0;
    if (colon == std::string::npos ||
        std::from_chars(where.data() + colon + 1, where.data() + where.size(), port).ec !=
            std::errc() ||
        port <= 0 || port > 65535) {
      return usage_error("--editor: expected HOST:PORT, got '" + where + "'");
    }
    auto studio = teach::HttpStudio::open(where.substr(0, colon), port, *robot, profile->start,
                                          "teach-" + profile->name);
    if (!studio) return failure(studio.error().message);
    std::cerr << "tbt-teach: DDS mode, interpreter " << (*studio)->interpreter_config() << "\n";
    auto metrics = teach::run_teacher(*profile, *robot, **studio, s);
    if (!metrics) return failure(metrics.error().message);
    print_metrics(*profile, "editor " + where, s, *metrics);
    if (args.has("out")) {
      if (auto ok = write_file(args.get("out"), log_csv(*metrics)); !ok) {
        return failure(ok.error().message);
      }
    }
    return 0;
  }
  auto measurement = measurement_of(args);
  if (!measurement) return usage_error(measurement.error().message);
  auto metrics = teach::run_fast(*profile, *robot, config->options, s, episode, *measurement,
                                 config->protocol);
  if (!metrics) return failure(metrics.error().message);
  print_metrics(*profile, config->name, s, *metrics);
  if (args.has("out")) {
    if (auto ok = write_file(args.get("out"), log_csv(*metrics)); !ok) {
      return failure(ok.error().message);
    }
  }
  return 0;
}

// tbt-analyze: the papers' analyses of an examples database or an MCAP recording, per user, as
// CSV / Markdown tables and SVG figures with an index.md (see README.md).
#include <charconv>
#include <cmath>
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include "analyze.hpp"
#include "inputs.hpp"
#include "tbt/cli/args.hpp"
#include "tbt/core/exit.hpp"
#include "tbt/robot/description.hpp"

namespace {

constexpr const char* kUsage =
    "usage: tbt-analyze (--db FILE.db | --recording FILE.mcap) --out DIR [--user NAME]\n"
    "                   [--robot DIR] [--window S] [--alphas a,b,...] [--gammas g,...]\n"
    "                   [--lambda L] [--basis complete|span]\n"
    "  --db FILE         an examples database (no touch times: no learning curve)\n"
    "  --recording FILE  an MCAP recording (rt/tbt/examples, rt/tbt/interpretation, "
    "rt/tbt/motion)\n"
    "  --out DIR         where the tables, figures and index.md are written\n"
    "  --user NAME       only this user's examples (default: every user, each apart)\n"
    "  --robot DIR       robot description (default: the shipped model)\n"
    "  --window S        learning-curve window, s (default 300)\n"
    "  --alphas LIST     elastic-net alphas in [0, 1] (default 0,0.1,...,1)\n"
    "  --gammas LIST     keyframe-projection penalties >= 0, rad^2 (default 0,0.0005,...,0.004)\n"
    "  --lambda L        elastic-net penalty, rad (default 0.01)\n"
    "  --basis B         Table I's directions: complete (a basis of R^m, the paper's: 0 at q = m;\n"
    "                    the default) or span (the data's span only)\n";

int usage_error(const std::string& message) {
  std::fprintf(stderr, "tbt-analyze: %s\n%s", message.c_str(), kUsage);
  return tbt::kExitUsage;
}

int fail(const tbt::Error& e) {
  return tbt::report_failure("tbt-analyze", e);
}

// "a,b,c" as finite numbers in [lo, hi]; the error names the option and the bad item.
tbt::Result<std::vector<double>> number_list(const std::string& option, const std::string& text,
                                             double lo, double hi) {
  std::vector<double> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = text.find(',', start);
    const std::string item =
        text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    double v = 0;
    auto [p, ec] = std::from_chars(item.data(), item.data() + item.size(), v);
    if (item.empty() || ec != std::errc() || p != item.data() + item.size() || !std::isfinite(v)) {
      return tbt::make_error("option --" + option + ": '" + item + "' is not a number");
    }
    if (v < lo || v > hi) {
      return tbt::make_error("option --" + option + ": " + item + " is outside [" +
                             std::to_string(lo) + ", " + std::to_string(hi) + "]");
    }
    out.push_back(v);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

}  // namespace

int run_main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::string(argv[i]) == "--help" || std::string(argv[i]) == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    }
  }
  auto args = tbt::cli::Args::parse(
      argc, argv,
      {"db", "recording", "out", "user", "robot", "window", "alphas", "gammas", "lambda", "basis"},
      {});
  if (!args) return usage_error(args.error().message);
  if (args->has("db") == args->has("recording")) {
    return usage_error("give exactly one of --db and --recording");
  }
  if (!args->has("out") || args->get("out").empty()) return usage_error("--out DIR is required");

  // Option values: wrong ones are reported (exit 1) before any file is read.
  tbt::analyze::Options options;
  options.out = args->get("out");
  options.user = args->get("user");
  if (args->has("user") && options.user.empty()) return usage_error("option --user: empty name");
  auto window = args->number("window", 300.0, 1e-9, 1e12);
  if (!window) return usage_error(window.error().message);
  options.window = *window;
  auto lambda = args->number("lambda", 0.01, 0.0, 1e6);
  if (!lambda) return usage_error(lambda.error().message);
  options.lambda = *lambda;
  const std::string basis = args->get("basis", "complete");
  if (basis != "complete" && basis != "span") {
    return usage_error("option --basis: '" + basis + "' is neither complete nor span");
  }
  options.complete_basis = basis == "complete";
  options.alphas = tbt::analyze::default_alphas();
  if (args->has("alphas")) {
    auto a = number_list("alphas", args->get("alphas"), 0.0, 1.0);
    if (!a) return usage_error(a.error().message);
    options.alphas = *a;
  }
  options.gammas = tbt::analyze::default_gammas();
  if (args->has("gammas")) {
    auto g = number_list("gammas", args->get("gammas"), 0.0, 1e12);
    if (!g) return usage_error(g.error().message);
    options.gammas = *g;
  }

  auto robot = tbt::robot::Description::load(args->get("robot", TBT_DEFAULT_ROBOT));
  if (!robot) return fail(robot.error());
  auto data = args->has("db") ? tbt::analyze::load_database(args->get("db"), *robot)
                              : tbt::analyze::load_recording(args->get("recording"), *robot);
  if (!data) return fail(data.error());
  for (const std::string& w : data->warnings)
    std::fprintf(stderr, "tbt-analyze: warning: %s\n", w.c_str());

  auto summary = tbt::analyze::run(*data, *robot, options);
  if (!summary) return fail(summary.error());
  for (const std::string& s : summary->skipped) {
    std::fprintf(stderr, "tbt-analyze: not computed: %s\n", s.c_str());
  }
  std::fprintf(stderr, "tbt-analyze: %zu users, %zu files in %s (see index.md)\n",
               summary->users.size(), summary->files.size(), options.out.string().c_str());
  return 0;
}

int main(int argc, char** argv) {
  // Never a crash: an unexpected exception (out of memory, a library contract) is one message.
  try {
    return run_main(argc, argv);
  } catch (const std::exception& e) {
    return fail({tbt::ErrorCode::kInternal, std::string("internal error: ") + e.what()});
  }
}

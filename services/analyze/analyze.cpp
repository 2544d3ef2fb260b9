#include "analyze.hpp"

#include <algorithm>
#include <numbers>
#include <set>
#include <sstream>
#include <utility>

#include "tbt/analysis/binarise.hpp"
#include "tbt/analysis/elastic_net.hpp"
#include "tbt/analysis/gini.hpp"
#include "tbt/analysis/keyframe_projection.hpp"
#include "tbt/analysis/learning_curve.hpp"
#include "tbt/analysis/mutual_information.hpp"
#include "tbt/analysis/pca.hpp"
#include "tbt/analysis/svg.hpp"
#include "tbt/analysis/table.hpp"

namespace tbt::analyze {
namespace {

using namespace tbt::analysis;
namespace fs = std::filesystem;

constexpr double kToDegrees = 180.0 / std::numbers::pi;

// A user name as a directory name: anything but [A-Za-z0-9._-] becomes '_', never "." or "..".
std::string directory_name(const std::string& user) {
  std::string out;
  for (char c : user) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '.' || c == '_' || c == '-';
    out += ok ? c : '_';
  }
  if (out.empty() || out == "." || out == "..") out = "_" + out;
  return out;
}

// Writes files under the output directory and remembers each, with a line for the index.
class Output {
 public:
  explicit Output(fs::path root) : root_(std::move(root)) {}

  Result<void> text(const std::string& relative, std::string_view content,
                    const std::string& what) {
    std::error_code ec;
    fs::create_directories((root_ / relative).parent_path(), ec);
    if (ec)
      return make_error("cannot create " + (root_ / relative).parent_path().string() + ": " +
                        ec.message());
    if (auto r = write_text_file(root_ / relative, content); !r) return r;
    files_.emplace_back(relative, what);
    return {};
  }
  // "<stem>.csv" with every digit always; "<stem>.md", rounded, too when given.
  Result<void> table(const std::string& stem, const Table& full, const std::string& what,
                     const Table* rounded = nullptr) {
    if (auto r = text(stem + ".csv", full.to_csv(), what + " (CSV, full precision)"); !r) return r;
    if (rounded) return text(stem + ".md", rounded->to_markdown(), what + " (Markdown, rounded)");
    return {};
  }
  Result<void> svg(const std::string& relative, const Result<std::string>& svg,
                   const std::string& what) {
    if (!svg) return std::unexpected(svg.error());
    return text(relative, *svg, what);
  }
  const std::vector<std::pair<std::string, std::string>>& files() const { return files_; }

 private:
  fs::path root_;
  std::vector<std::pair<std::string, std::string>> files_;
};

Series series(std::string name, std::vector<double> x, std::vector<double> y) {
  return Series{std::move(name), std::move(x), std::move(y)};
}

struct Labels {
  std::vector<std::string> sensors, motors;
};

}  // namespace

std::vector<std::vector<std::vector<double>>> keyframes_for(const Dataset& data,
                                                            std::span<const Example> examples,
                                                            std::string& note) {
  // A motion is this example's user's when the recording says whose it is; otherwise when it
  // has the example's motion name.
  const auto belongs = [](const MotionSnapshot& m, const Example& e) {
    return m.user.empty() ? m.name == e.motion : m.user == e.user;
  };
  std::vector<std::vector<std::vector<double>>> out;
  std::size_t before = 0, later = 0;
  for (const Example& e : examples) {
    const MotionSnapshot* latest = nullptr;
    const MotionSnapshot* last = nullptr;
    for (const MotionSnapshot& m : data.motions) {
      if (!belongs(m, e)) continue;
      if (m.time <= e.time) latest = &m;
      last = &m;
    }
    if (latest) {
      ++before;
    } else if (last) {
      ++later;
    }
    const MotionSnapshot* use = latest ? latest : last;
    out.push_back(use ? use->frames : std::vector<std::vector<double>>{});
  }
  if (before + later == 0) {
    note = data.motions.empty()
               ? "keyframes from the examples (the posture each taught keyframe reached)"
               : "keyframes from the examples (no rt/tbt/motion of this user)";
    return keyframes_before_examples(examples);
  }
  note = "keyframes of the user's own latest rt/tbt/motion before each example";
  if (later > 0) {
    note += " (" + std::to_string(later) + " examples before the user's first motion: its last)";
  }
  return out;
}

namespace {

struct UserResult {
  ReconstructionTable reconstruction;
  ExampleGini gini;
  bool has_reconstruction = false, has_gini = false;
};

// One user's analyses; an analysis that fails on these data is skipped with its reason.
Result<UserResult> analyse_user(const std::string& user, std::span<const Example> examples,
                                const Dataset& data, const Labels& labels, const Options& options,
                                Output& out, std::vector<std::string>& skipped,
                                std::vector<std::string>& notes) {
  UserResult result;
  const std::string dir = directory_name(user) + "/";
  auto skip = [&](const std::string& what, const std::string& why) {
    skipped.push_back(user + ": " + what + ": " + why);
  };
  auto note = [&](const std::string& what) { notes.push_back(user + ": " + what); };
  // Writing errors end the run (the output is unusable); analysis errors only skip.
#define TBT_WRITE(expr)                                            \
  do {                                                             \
    if (auto w_ = (expr); !w_) return std::unexpected(w_.error()); \
  } while (0)

  // Mutual information on binarised data (paper 000, Figs. 7-8), normalised to [0, 1].
  if (auto binary = binarise(examples); !binary) {
    skip("mutual information", binary.error().message);
  } else {
    auto sm = sensor_motor_mi(*binary, MiNormalisation::kGeometricMean);
    auto mm = motor_motor_mi(*binary, MiNormalisation::kGeometricMean);
    if (!sm || !mm) {
      skip("mutual information", (!sm ? sm.error() : mm.error()).message);
    } else {
      auto smt = matrix_table(*sm, labels.motors, labels.sensors, "motor", kFullPrecision);
      auto mmt = matrix_table(*mm, labels.motors, labels.motors, "motor", kFullPrecision);
      if (!smt || !mmt) return std::unexpected((!smt ? smt.error() : mmt.error()));
      TBT_WRITE(out.table(dir + "mi_sensor_motor", *smt,
                          "mutual information, motors (rows) x sensors (columns)"));
      TBT_WRITE(
          out.svg(dir + "mi_sensor_motor.svg",
                  heat_map_svg({"Mutual information sensor x motor (" + user + ")", labels.motors,
                                labels.sensors, *sm, "normalised MI", 0.0, 1.0}),
                  "heat map, sensor x motor mutual information"));
      TBT_WRITE(out.table(dir + "mi_motor_motor", *mmt, "mutual information, motor x motor"));
      TBT_WRITE(
          out.svg(dir + "mi_motor_motor.svg",
                  heat_map_svg({"Mutual information motor x motor (" + user + ")", labels.motors,
                                labels.motors, *mm, "normalised MI", 0.0, 1.0}),
                  "heat map, motor x motor mutual information"));
    }
  }

  // Table I: PCA reconstruction error, in degrees (paper 000).
  PcaOptions pca;
  pca.complete_basis = options.complete_basis;
  if (auto t = reconstruction_error_table(examples, postures_before_examples(examples), pca); !t) {
    skip("Table I (PCA reconstruction error)", t.error().message);
  } else {
    result.reconstruction = *t;
    result.has_reconstruction = true;
    const Table rounded = to_table(*t, kToDegrees, 2);
    TBT_WRITE(out.table(dir + "table_I_reconstruction", to_table(*t, kToDegrees, kFullPrecision),
                        "Table I, PCA reconstruction error (deg) for q = 1..m", &rounded));
  }

  // Table 1: Gini index of touch and motor vectors (paper 002).
  if (auto g = example_gini(examples); !g) {
    skip("Table 1 (Gini index)", g.error().message);
  } else {
    result.gini = *g;
    result.has_gini = true;
    const Table rounded = gini_table({{user, *g}}, 3);
    TBT_WRITE(out.table(dir + "table_1_gini", gini_table({{user, *g}}, kFullPrecision),
                        "Table 1, mean Gini index of touch and motor vectors", &rounded));
  }

  // The taught / touch ratio over time (paper 000, Fig. 5): only a recording knows the touches.
  if (!data.touches) {
    skip("learning curve",
         "needs a recording (--recording): an examples database has no touch "
         "times");
  } else {
    // Only what happened inside the recording: the touches it holds that are this user's (or of
    // no known user), and the teachings stamped after it started (the interpreter republishes
    // its history at start); a teaching before the user's first touch there has no touch.
    std::vector<double> touches, teach;
    std::size_t unknown = 0, before_recording = 0;
    for (const Touch& t : *data.touches) {
      if (t.user.empty()) ++unknown;
      if (t.user.empty() || t.user == user) touches.push_back(t.time);
    }
    for (const Example& e : examples) {
      if (data.recording_start && e.time < *data.recording_start) {
        ++before_recording;
      } else {
        teach.push_back(e.time);
      }
    }
    LearningCurveOptions curve_options;
    curve_options.window = options.window;
    auto curve = touches.empty()
                     ? Result<LearningCurve>(make_error(
                           data.touches->empty()
                               ? "the recording has no final rt/tbt/interpretation (no touch)"
                               : "no touch of this user in the recording"))
                     : learning_curve(touches, teach, curve_options);
    if (!curve) {
      skip("learning curve", curve.error().message);
    } else {
      note("learning curve: " + std::to_string(touches.size()) + " touches (" +
           std::to_string(unknown) + " of no known user, counted for every user), " +
           std::to_string(curve->teachings) + " teachings; left out: " +
           std::to_string(before_recording) + " taught before the recording, " +
           std::to_string(curve->left_out) + " before the user's first touch in it");
      TBT_WRITE(out.table(dir + "learning_curve", to_table(curve->points, kFullPrecision),
                          "learning curve, taught / touch ratio per touch"));
      std::vector<double> x, windowed, cumulative, fraction;
      for (const CurvePoint& p : curve->points) {
        x.push_back(p.touch_percent);
        windowed.push_back(p.windowed_ratio);
        cumulative.push_back(p.cumulative_ratio);
        fraction.push_back(p.taught_fraction);
      }
      std::ostringstream w;
      w << "taught / touches (" << options.window << " s window)";
      TBT_WRITE(out.svg(dir + "learning_curve.svg",
                        line_plot_svg({"Taught instructions per touch (" + user + ")",
                                       "touches (%)",
                                       "ratio",
                                       {series(w.str(), x, windowed),
                                        series("taught / touches (cumulative)", x, cumulative),
                                        series("taught so far / all taught", x, fraction)}}),
                        "learning curve plot"));
    }
  }

  // Elastic-net predictors over alpha (paper 002, Figs. 5-7).
  ElasticNetOptions base;
  base.lambda = options.lambda;
  if (auto sweep = elastic_net_sweep(examples, options.alphas, base); !sweep) {
    skip("elastic-net sweep", sweep.error().message);
  } else {
    TBT_WRITE(out.table(dir + "elastic_net_alpha", to_table(*sweep, kFullPrecision),
                        "elastic-net sweep over alpha: Gini of B and p, prediction error (rad)"));
    for (const AlphaPoint& p : *sweep) {
      if (p.non_unique_fits == 0) continue;
      std::ostringstream n;
      n << "elastic net: at alpha " << p.alpha << ", " << p.non_unique_fits << " of " << p.fits
        << " fits have several optima (sensors pressed together); the minimum-norm one is used";
      note(n.str());
    }
    std::vector<double> a, cg, pg, err;
    for (const AlphaPoint& p : *sweep) {
      a.push_back(p.alpha);
      cg.push_back(p.coefficient_gini);
      pg.push_back(p.prediction_gini);
      err.push_back(p.prediction_error);
    }
    TBT_WRITE(
        out.svg(dir + "elastic_net_gini.svg",
                line_plot_svg({"Elastic net: sparsity over alpha (" + user + ")",
                               "alpha",
                               "Gini index",
                               {series("predictor B", a, cg), series("prediction p", a, pg)}}),
                "elastic net, Gini of predictor and prediction over alpha"));
    TBT_WRITE(out.svg(dir + "elastic_net_error.svg",
                      line_plot_svg({"Elastic net: one-step prediction error (" + user + ")",
                                     "alpha",
                                     "error (rad)",
                                     {series("||M - p||", a, err)}}),
                      "elastic net, prediction error over alpha"));
  }

  // Projection of the lasso predictions on the keyframe subspace over gamma (paper 002, Figs.
  // 8-10).
  std::string frames_note;
  const auto frames = keyframes_for(data, examples, frames_note);
  base.alpha = 1.0;
  auto cases = projection_cases(examples, frames, base);
  auto projection = cases ? keyframe_projection_sweep(*cases, options.gammas)
                          : Result<std::vector<GammaPoint>>(std::unexpected(cases.error()));
  if (!projection) {
    skip("keyframe-projection sweep", projection.error().message);
  } else {
    TBT_WRITE(out.table(dir + "keyframe_projection_gamma", to_table(*projection, kFullPrecision),
                        "keyframe-projection sweep over gamma (" + frames_note + ")"));
    std::vector<double> g, cg, qg, err, raw;
    for (const GammaPoint& p : *projection) {
      g.push_back(p.gamma);
      cg.push_back(p.coefficient_gini);
      qg.push_back(p.projection_gini);
      err.push_back(p.error);
      raw.push_back(p.unprojected_error);
    }
    TBT_WRITE(out.svg(dir + "keyframe_projection_gini.svg",
                      line_plot_svg({"Keyframe projection: sparsity over gamma (" + user + ")",
                                     "gamma (rad^2)",
                                     "Gini index",
                                     {series("rho", g, cg), series("projection q", g, qg)}}),
                      "keyframe projection, Gini of rho and q over gamma"));
    TBT_WRITE(out.svg(dir + "keyframe_projection_error.svg",
                      line_plot_svg({"Keyframe projection: error (" + user + ")",
                                     "gamma (rad^2)",
                                     "error (rad)",
                                     {series("||M - Gamma rho||", g, err),
                                      series("||M - p|| (unprojected)", g, raw)}}),
                      "keyframe projection, error over gamma"));
  }
#undef TBT_WRITE
  return result;
}

}  // namespace

std::vector<double> default_alphas() {
  return linspace(0.0, 1.0, 11);
}
std::vector<double> default_gammas() {
  return linspace(0.0, 0.004, 9);
}

Result<Summary> run(const Dataset& data, const robot::Description& robot, const Options& options) {
  std::vector<Example> selected;
  std::set<std::string> users_seen;
  for (const Example& e : data.examples) {
    users_seen.insert(e.user);
    if (options.user.empty() || e.user == options.user) selected.push_back(e);
  }
  if (data.examples.empty()) return make_error(data.source + ": no examples");
  if (selected.empty()) {
    std::string names;
    for (const std::string& u : users_seen) names += (names.empty() ? "'" : ", '") + u + "'";
    return make_error(data.source + ": no examples for user '" + options.user +
                      "' (users: " + names + ")");
  }
  if (auto v = validate(selected); !v) return make_error(data.source + ": " + v.error().message);
  const std::size_t n = selected.front().touch.size(), m = selected.front().change.size();
  if (n != robot.sensor_count() || m != robot.motor_count()) {
    return make_error(data.source + ": the examples have " + std::to_string(n) + " sensors and " +
                      std::to_string(m) + " motors, robot '" + robot.name() + "' has " +
                      std::to_string(robot.sensor_count()) + " and " +
                      std::to_string(robot.motor_count()) + " (pass its --robot)");
  }
  Labels labels;
  for (const auto& s : robot.sensors()) labels.sensors.push_back(s.name);
  for (std::size_t k = 0; k < m; ++k) labels.motors.push_back(robot.motor_joint(k).name);

  std::error_code ec;
  fs::create_directories(options.out, ec);
  if (ec) return make_error("cannot create " + options.out.string() + ": " + ec.message());

  Output out(options.out);
  Summary summary;
  std::vector<std::pair<std::string, ReconstructionTable>> reconstructions;
  std::vector<std::pair<std::string, ExampleGini>> ginis;
  std::vector<std::pair<std::string, std::size_t>> counts;
  for (const auto& [user, examples] : split_by_user(selected)) {
    auto r =
        analyse_user(user, examples, data, labels, options, out, summary.skipped, summary.notes);
    if (!r) return std::unexpected(r.error());
    summary.users.push_back(user);
    counts.emplace_back(user, examples.size());
    if (r->has_reconstruction) reconstructions.emplace_back(user, r->reconstruction);
    if (r->has_gini) ginis.emplace_back(user, r->gini);
  }
  // Every user side by side, as the papers lay the tables out.
  if (!reconstructions.empty()) {
    const Table rounded = reconstruction_table(reconstructions, kToDegrees, 2);
    if (auto w = out.table("table_I_reconstruction",
                           reconstruction_table(reconstructions, kToDegrees, kFullPrecision),
                           "Table I, every user side by side (deg)", &rounded);
        !w) {
      return std::unexpected(w.error());
    }
  }
  if (!ginis.empty()) {
    const Table rounded = gini_table(ginis, 3);
    if (auto w = out.table("table_1_gini", gini_table(ginis, kFullPrecision),
                           "Table 1, every user side by side", &rounded);
        !w) {
      return std::unexpected(w.error());
    }
  }

  std::ostringstream md;
  md << "# tbt-analyze\n\n";
  md << "- source: `" << data.source << "`\n";
  md << "- robot: " << robot.name() << " (" << n << " sensors, " << m << " motors)\n";
  md << "- users: ";
  for (std::size_t i = 0; i < counts.size(); ++i) {
    md << (i ? ", " : "") << counts[i].first << " (" << counts[i].second
       << (counts[i].second == 1 ? " example)" : " examples)");
  }
  md << "\n- options: lambda " << options.lambda << " rad, learning-curve window " << options.window
     << " s, " << options.alphas.size() << " alphas, " << options.gammas.size()
     << " gammas (rad^2)\n";
  md << "- mutual information: normalised I / sqrt(H(X) H(Y)) on binarised data (sensor on from "
        "20 % of full scale, motor +-1 beyond +-5 deg)\n";
  md << "- Table I: directions "
     << (options.complete_basis ? "completed to a basis of R^m (the paper's; 0 at q = m)"
                                : "spanning the data only (--basis span)")
     << "\n";
  md << "- Gini index: a vector whose every |value| is <= " << kGiniZeroTolerance
     << " is a zero vector: no index, left out and counted\n";
  md << "- elastic net: where the lasso has several optima, the minimum-norm one\n";
  md << "- CSV files hold every digit (%.17g); the Markdown tables are rounded\n";
  for (const std::string& w : data.warnings) md << "- warning: " << w << "\n";
  md << "\n## Files\n\n";
  for (const auto& [file, what] : out.files()) {
    md << "- [" << file << "](" << file << "): " << what << "\n";
    summary.files.push_back(file);
  }
  if (!summary.notes.empty()) {
    md << "\n## Notes\n\n";
    for (const std::string& s : summary.notes) md << "- " << s << "\n";
  }
  if (!summary.skipped.empty()) {
    md << "\n## Not computed\n\n";
    for (const std::string& s : summary.skipped) md << "- " << s << "\n";
  }
  if (auto w = write_text_file(options.out / "index.md", md.str()); !w) {
    return std::unexpected(w.error());
  }
  summary.files.push_back("index.md");
  return summary;
}

}  // namespace tbt::analyze

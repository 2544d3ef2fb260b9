#include "tbt/analysis/keyframe_projection.hpp"

#include <cmath>
#include <limits>
#include <map>
#include <string>
#include <utility>

#include "tbt/analysis/gini.hpp"
#include "tbt/interp/refine.hpp"

namespace tbt::analysis {
namespace {

bool finite(const std::vector<double>& v) {
  for (double x : v) {
    if (!std::isfinite(x)) return false;
  }
  return true;
}

double gini_or_nan(const Eigen::VectorXd& v) {
  auto g = gini(std::span<const double>(v.data(), static_cast<std::size_t>(v.size())));
  return g ? *g : std::numeric_limits<double>::quiet_NaN();
}

struct Mean {
  double sum = 0.0;
  std::size_t count = 0;
  void add(double v) {
    if (std::isfinite(v)) {
      sum += v;
      ++count;
    }
  }
  double value() const {
    return count > 0 ? sum / static_cast<double>(count) : std::numeric_limits<double>::quiet_NaN();
  }
};

}  // namespace

Result<std::vector<GammaPoint>> keyframe_projection_sweep(std::span<const ProjectionCase> cases,
                                                          std::span<const double> gammas) {
  if (cases.empty()) return make_error("keyframe projection: no cases");
  if (gammas.empty()) return make_error("keyframe projection: no gamma values");
  for (double gamma : gammas) {
    if (!std::isfinite(gamma) || gamma < 0.0) {
      return make_error("keyframe projection: gamma must be finite and >= 0");
    }
  }
  const Eigen::Index m = cases.front().prediction.size();
  if (m == 0) return make_error("keyframe projection: case 0 has an empty prediction");
  std::size_t with_frames = 0;
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const ProjectionCase& c = cases[i];
    const std::string which = "keyframe projection: case " + std::to_string(i);
    if (c.prediction.size() != m || c.target.size() != m) {
      return make_error(which + ": prediction and target must both have " + std::to_string(m) +
                        " values");
    }
    if (!c.prediction.allFinite() || !c.target.allFinite()) {
      return make_error(which + " has a non-finite value");
    }
    for (const std::vector<double>& f : c.frames) {
      // project_onto_keyframes treats a length mismatch as a programming error: check here.
      if (f.size() != static_cast<std::size_t>(m)) {
        return make_error(which + ": a frame of " + std::to_string(f.size()) + " values, not " +
                          std::to_string(m));
      }
      if (!finite(f)) return make_error(which + ": a frame with a non-finite value");
    }
    if (!c.frames.empty()) ++with_frames;
  }
  if (with_frames == 0) return make_error("keyframe projection: no case has a keyframe");

  std::vector<GammaPoint> out;
  for (double gamma : gammas) {
    Mean rho_gini, q_gini, error, unprojected;
    std::size_t zero_rho = 0, zero_q = 0;
    for (const ProjectionCase& c : cases) {
      if (c.frames.empty()) continue;
      std::vector<double> q(c.prediction.data(), c.prediction.data() + m);
      const Eigen::VectorXd rho = interp::project_onto_keyframes(q, c.frames, gamma);
      const Eigen::Map<const Eigen::VectorXd> projected(q.data(), m);
      const double g_rho = gini_or_nan(rho);
      const double g_q = gini_or_nan(projected);
      rho_gini.add(g_rho);
      q_gini.add(g_q);
      if (std::isnan(g_rho)) ++zero_rho;
      if (std::isnan(g_q)) ++zero_q;
      error.add((c.target - projected).norm());
      unprojected.add((c.target - c.prediction).norm());
    }
    out.push_back({gamma, rho_gini.value(), q_gini.value(), error.value(), unprojected.value(),
                   error.count, zero_rho, zero_q});
  }
  return out;
}

Result<std::vector<ProjectionCase>> projection_cases(
    std::span<const Example> examples,
    const std::vector<std::vector<std::vector<double>>>& frames_before,
    const ElasticNetOptions& options) {
  if (auto ok = validate(examples); !ok) return std::unexpected(ok.error());
  if (frames_before.size() != examples.size()) {
    return make_error("keyframe projection: " + std::to_string(frames_before.size()) +
                      " frame sets for " + std::to_string(examples.size()) + " examples");
  }
  auto predictions = one_step_predictions(examples, options);
  if (!predictions) return std::unexpected(predictions.error());
  std::vector<ProjectionCase> out;
  out.reserve(predictions->size());
  for (OneStepPrediction& p : *predictions) {
    const Example& e = examples[p.example];
    out.push_back({std::move(p.prediction),
                   Eigen::Map<const Eigen::VectorXd>(e.change.data(),
                                                     static_cast<Eigen::Index>(e.change.size())),
                   frames_before[p.example]});
  }
  return out;
}

std::vector<std::vector<std::vector<double>>> keyframes_before_examples(
    std::span<const Example> examples) {
  std::vector<std::vector<std::vector<double>>> out;
  out.reserve(examples.size());
  // Latest reached posture per (motion, keyframe), in order of first appearance; an example
  // without a keyframe is its own frame.
  std::vector<std::vector<double>> frames;
  std::map<std::pair<std::string, int>, std::size_t> slot;
  for (const Example& e : examples) {
    out.push_back(frames);
    if (e.posture.empty() || e.posture.size() != e.change.size()) continue;
    std::vector<double> reached(e.posture.size());
    for (std::size_t j = 0; j < reached.size(); ++j) reached[j] = e.posture[j] + e.change[j];
    if (e.keyframe < 0) {
      frames.push_back(std::move(reached));
      continue;
    }
    const auto [it, inserted] = slot.try_emplace({e.motion, e.keyframe}, frames.size());
    if (inserted) {
      frames.push_back(std::move(reached));
    } else {
      frames[it->second] = std::move(reached);
    }
  }
  return out;
}

Table to_table(std::span<const GammaPoint> points, int precision) {
  Table out({"gamma", "coefficient_gini", "projection_gini", "error", "unprojected_error", "cases",
             "zero_rho", "zero_projections"});
  for (const GammaPoint& p : points) {
    (void)out.add_row(
        {format_number(p.gamma, precision), format_number(p.coefficient_gini, precision),
         format_number(p.projection_gini, precision), format_number(p.error, precision),
         format_number(p.unprojected_error, precision), std::to_string(p.cases),
         std::to_string(p.zero_rho), std::to_string(p.zero_projections)});
  }
  return out;
}

}  // namespace tbt::analysis

#include "tbt/analysis/elastic_net.hpp"

#include <Eigen/Cholesky>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "tbt/analysis/gini.hpp"

namespace tbt::analysis {
namespace {

double soft_threshold(double z, double t) {
  if (z > t) return z - t;
  if (z < -t) return z + t;
  return 0.0;
}

// The training inputs, prepared once for every response and every alpha: the columns that vary
// (the others get beta = 0), their centring and scale, and the Gram matrix Z^T Z / N of the
// standardised columns, so a coordinate update costs O(active columns) (glmnet's covariance
// updates) instead of O(N).
class Design {
 public:
  Design(const Eigen::MatrixXd& x, bool standardise) : n_(x.cols()), rows_(x.rows()) {
    const double count = static_cast<double>(rows_);
    mean_ = x.colwise().mean().transpose();
    scale_ = Eigen::VectorXd::Ones(n_);
    for (Eigen::Index j = 0; j < n_; ++j) {
      const double sd = std::sqrt((x.col(j).array() - mean_(j)).square().sum() / count);
      // A constant column computes to a sd of rounding size, not 0: a relative threshold.
      if (sd > 1e-12 * std::max(1.0, std::abs(mean_(j)))) {
        active_.push_back(j);
        if (standardise) scale_(j) = sd;
      }
    }
    const auto a = static_cast<Eigen::Index>(active_.size());
    z_.resize(rows_, a);
    for (Eigen::Index k = 0; k < a; ++k) {
      const Eigen::Index j = active_[static_cast<std::size_t>(k)];
      z_.col(k) = (x.col(j).array() - mean_(j)) / scale_(j);
    }
    gram_ = z_.transpose() * z_ / count;
  }

  Eigen::Index active_count() const { return static_cast<Eigen::Index>(active_.size()); }

  // Minimises 1/(2N) ||yc - Z beta||^2 + lambda ((1-alpha)/2 ||beta||^2 + alpha ||beta||_1) for a
  // centred response yc, from the warm start in `beta` (standardised scale, active columns).
  // Cyclic coordinate descent; whenever the sign pattern has held for a sweep, the exact solution
  // on that support is tried (one small linear solve) and kept if it satisfies the optimality
  // (KKT) conditions — this ends the slow linear convergence of CD on correlated sensors.
  // Returns whether the optimum is one of several (see settle()).
  bool solve(const Eigen::VectorXd& yc, const ElasticNetOptions& o, Eigen::VectorXd& beta) const {
    const Eigen::Index a = active_count();
    if (a == 0) return false;
    const double count = static_cast<double>(rows_);
    const Eigen::VectorXd c = z_.transpose() * yc / count;
    const double l1 = o.lambda * o.alpha;
    const double l2 = o.lambda * (1.0 - o.alpha);
    Eigen::VectorXd g = c - gram_ * beta;  // g_j = c_j - (G beta)_j
    Eigen::VectorXi previous_signs = signs(beta);
    bool tried = false;
    for (int sweep = 0; sweep < o.max_sweeps; ++sweep) {
      double largest = 0.0;
      for (Eigen::Index j = 0; j < a; ++j) {
        const double gjj = gram_(j, j);
        const double next = soft_threshold(g(j) + gjj * beta(j), l1) / (gjj + l2);
        const double delta = next - beta(j);
        if (delta != 0.0) {
          g.noalias() -= delta * gram_.col(j);
          beta(j) = next;
          largest = std::max(largest, std::abs(delta) * std::sqrt(gjj));
        }
      }
      if (largest <= o.tolerance) break;
      const Eigen::VectorXi now = signs(beta);
      if (now != previous_signs) {
        previous_signs = now;
        tried = false;
      } else if (!tried) {
        tried = true;
        if (exact_on_support(c, now, l1, l2, beta)) break;
        g = c - gram_ * beta;
      }
    }
    if (l2 > 0.0) return false;  // strictly convex: one optimum
    return settle(c, l1, o.optimum == LassoOptimum::kMinimumNorm, beta);
  }

  // Back to the original scale: beta_j / scale_j and the intercept that centring removed.
  LinearModel model(const Eigen::VectorXd& beta, double y_mean) const {
    LinearModel out{y_mean, Eigen::VectorXd::Zero(n_)};
    for (std::size_t k = 0; k < active_.size(); ++k) {
      const Eigen::Index j = active_[k];
      out.beta(j) = beta(static_cast<Eigen::Index>(k)) / scale_(j);
      out.intercept -= out.beta(j) * mean_(j);
    }
    return out;
  }

 private:
  static Eigen::VectorXi signs(const Eigen::VectorXd& beta) {
    return beta.unaryExpr([](double v) { return v > 0.0 ? 1 : (v < 0.0 ? -1 : 0); });
  }

  // On support S with signs s the optimum solves (G_SS + l2 I) b = c_S - l1 s. Accepted (written
  // to beta) when b keeps the signs and every coordinate off S satisfies |c_j - (G b)_j| <= l1.
  bool exact_on_support(const Eigen::VectorXd& c, const Eigen::VectorXi& s, double l1, double l2,
                        Eigen::VectorXd& beta) const {
    std::vector<Eigen::Index> support;
    for (Eigen::Index j = 0; j < s.size(); ++j) {
      if (s(j) != 0) support.push_back(j);
    }
    const auto k = static_cast<Eigen::Index>(support.size());
    Eigen::VectorXd candidate = Eigen::VectorXd::Zero(beta.size());
    if (k > 0) {
      Eigen::MatrixXd m(k, k);
      Eigen::VectorXd rhs(k);
      for (Eigen::Index p = 0; p < k; ++p) {
        const Eigen::Index jp = support[static_cast<std::size_t>(p)];
        rhs(p) = c(jp) - l1 * s(jp);
        for (Eigen::Index q = 0; q < k; ++q)
          m(p, q) = gram_(jp, support[static_cast<std::size_t>(q)]);
        m(p, p) += l2;
      }
      Eigen::VectorXd b = m.ldlt().solve(rhs);
      const double scale = 1.0 + rhs.norm();
      if (!b.allFinite() || (m * b - rhs).norm() > 1e-10 * scale) {
        b = m.completeOrthogonalDecomposition().solve(rhs);  // singular (lambda = 0, N < n)
        if (!b.allFinite() || (m * b - rhs).norm() > 1e-10 * scale) return false;
      }
      for (Eigen::Index p = 0; p < k; ++p) {
        const Eigen::Index jp = support[static_cast<std::size_t>(p)];
        if (b(p) * s(jp) <= 0.0) return false;
        candidate(jp) = b(p);
      }
    }
    const Eigen::VectorXd g = c - gram_ * candidate;
    const double slack = 1e-12 * (1.0 + c.lpNorm<Eigen::Infinity>());
    for (Eigen::Index j = 0; j < s.size(); ++j) {
      if (s(j) == 0 && std::abs(g(j)) > l1 + slack) return false;
    }
    beta = candidate;
    return true;
  }

  // Without a ridge term every optimum b has the gradient of `beta` (the fit is unique), is zero
  // off the equicorrelation set E = { j : |g_j| = l1 } and solves G_EE b_E = c_E - l1 s_E with
  // s = sign(g) and s_j b_j >= 0; the least-norm such b is unique. Found by the pseudo-inverse,
  // or, when that breaks a sign, by Dykstra's projections of 0 on the two sets; written to beta
  // when `replace` and it meets the optimality conditions. Returns whether the optimum reached
  // is one of several: its support's Gram matrix is singular, so weight moves freely within it.
  bool settle(const Eigen::VectorXd& c, double l1, bool replace, Eigen::VectorXd& beta) const {
    const Eigen::VectorXd g = c - gram_ * beta;
    const double scale = 1.0 + c.lpNorm<Eigen::Infinity>();
    std::vector<Eigen::Index> e;
    for (Eigen::Index j = 0; j < beta.size(); ++j) {
      // The band absorbs coordinate descent's tolerance, far below any real gap in correlation.
      if (beta(j) != 0.0 || std::abs(g(j)) >= l1 - 1e-7 * scale) e.push_back(j);
    }
    if (e.empty()) return false;
    const auto k = static_cast<Eigen::Index>(e.size());
    Eigen::MatrixXd a(k, k);
    Eigen::VectorXd s(k), r(k);
    for (Eigen::Index p = 0; p < k; ++p) {
      const Eigen::Index jp = e[static_cast<std::size_t>(p)];
      for (Eigen::Index q = 0; q < k; ++q) a(p, q) = gram_(jp, e[static_cast<std::size_t>(q)]);
      const double sign = g(jp) != 0.0 ? g(jp) : beta(jp);
      s(p) = l1 > 0.0 ? (sign > 0.0 ? 1.0 : (sign < 0.0 ? -1.0 : 0.0)) : 0.0;
      r(p) = c(jp) - l1 * s(p);
    }
    const Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod(a);
    const auto sign_ok = [&](const Eigen::VectorXd& b) {
      for (Eigen::Index p = 0; p < k; ++p) {
        if (s(p) * b(p) < 0.0) return false;
      }
      return true;
    };
    Eigen::VectorXd b = cod.solve(r);
    // A coefficient of rounding size on the wrong side of zero is zero.
    for (Eigen::Index p = 0; p < k; ++p) {
      if (s(p) * b(p) < 0.0 && std::abs(b(p)) <= 1e-12 * (1.0 + b.norm())) b(p) = 0.0;
    }
    if (!sign_ok(b)) {
      Eigen::VectorXd x = Eigen::VectorXd::Zero(k), px = x, qx = x;
      for (int it = 0; it < 10000; ++it) {
        Eigen::VectorXd y = x + px;
        y -= cod.solve(a * y - r);
        px += x - y;
        Eigen::VectorXd z = y + qx;
        for (Eigen::Index p = 0; p < k; ++p) {
          if (s(p) * z(p) < 0.0) z(p) = 0.0;
        }
        qx += y - z;
        const bool still = (z - x).norm() <= 1e-15 * (1.0 + z.norm());
        x = std::move(z);
        if (still) break;
      }
      b = std::move(x);
    }
    Eigen::VectorXd candidate = Eigen::VectorXd::Zero(beta.size());
    for (Eigen::Index p = 0; p < k; ++p) candidate(e[static_cast<std::size_t>(p)]) = b(p);
    const bool candidate_optimal = optimal(c, l1, candidate, 1e-8 * scale);
    if (replace && candidate_optimal) beta = candidate;
    // Judged at the least-norm optimum, whose support holds every sensor that can carry weight
    // (coordinate descent's may hold one of a pair only).
    const Eigen::VectorXd& judged = candidate_optimal ? candidate : beta;
    std::vector<Eigen::Index> support;
    for (Eigen::Index j = 0; j < judged.size(); ++j) {
      if (judged(j) != 0.0) support.push_back(j);
    }
    if (support.size() < 2) return false;
    const auto f = static_cast<Eigen::Index>(support.size());
    Eigen::MatrixXd gf(f, f);
    for (Eigen::Index p = 0; p < f; ++p) {
      for (Eigen::Index q = 0; q < f; ++q)
        gf(p, q) =
            gram_(support[static_cast<std::size_t>(p)], support[static_cast<std::size_t>(q)]);
    }
    Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> support_cod(gf);
    support_cod.setThreshold(1e-10);
    return support_cod.rank() < f;
  }

  // The optimality (KKT) conditions without a ridge term, within `slack`.
  bool optimal(const Eigen::VectorXd& c, double l1, const Eigen::VectorXd& b, double slack) const {
    const Eigen::VectorXd g = c - gram_ * b;
    for (Eigen::Index j = 0; j < b.size(); ++j) {
      if (b(j) != 0.0) {
        if (std::abs(g(j) - (b(j) > 0.0 ? l1 : -l1)) > slack) return false;
      } else if (std::abs(g(j)) > l1 + slack) {
        return false;
      }
    }
    return true;
  }

  Eigen::Index n_;
  Eigen::Index rows_;
  Eigen::VectorXd mean_;
  Eigen::VectorXd scale_;
  std::vector<Eigen::Index> active_;
  Eigen::MatrixXd z_;
  Eigen::MatrixXd gram_;
};

Result<void> check_data(const Eigen::MatrixXd& x, Eigen::Index y_rows, bool y_finite) {
  if (x.rows() == 0) return make_error("elastic net: no training rows");
  if (x.cols() == 0) return make_error("elastic net: no inputs");
  if (y_rows != x.rows()) {
    return make_error("elastic net: " + std::to_string(x.rows()) + " input rows, " +
                      std::to_string(y_rows) + " responses");
  }
  if (!x.allFinite() || !y_finite) return make_error("elastic net: a non-finite value");
  return {};
}

// Gini of a vector; nullopt-like NaN when undefined (all zero).
double gini_or_nan(const Eigen::VectorXd& v) {
  auto g = gini(std::span<const double>(v.data(), static_cast<std::size_t>(v.size())));
  return g ? *g : std::numeric_limits<double>::quiet_NaN();
}

bool zero(const Eigen::VectorXd& v) {
  return is_zero_vector(std::span<const double>(v.data(), static_cast<std::size_t>(v.size())));
}

// Mean over the rows of B of their Gini index (NaN when every row is zero); counts the zero rows.
double mean_row_gini(const Eigen::MatrixXd& b, std::size_t& zero_rows) {
  double sum = 0.0;
  int count = 0;
  for (Eigen::Index k = 0; k < b.rows(); ++k) {
    const double g = gini_or_nan(b.row(k).transpose());
    if (std::isfinite(g)) {
      sum += g;
      ++count;
    } else {
      ++zero_rows;
    }
  }
  return count > 0 ? sum / count : std::numeric_limits<double>::quiet_NaN();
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

Result<void> validate(const ElasticNetOptions& o) {
  if (!std::isfinite(o.alpha) || o.alpha < 0.0 || o.alpha > 1.0) {
    return make_error("elastic net: alpha must be in [0, 1]");
  }
  if (!std::isfinite(o.lambda) || o.lambda < 0.0) {
    return make_error("elastic net: lambda must be finite and >= 0");
  }
  if (o.max_sweeps < 1) return make_error("elastic net: max_sweeps must be >= 1");
  if (!std::isfinite(o.tolerance) || !(o.tolerance > 0.0)) {
    return make_error("elastic net: tolerance must be finite and > 0");
  }
  return {};
}

Result<LinearModel> fit_elastic_net(const Eigen::MatrixXd& x, const Eigen::VectorXd& y,
                                    const ElasticNetOptions& options) {
  if (auto ok = validate(options); !ok) return std::unexpected(ok.error());
  if (auto ok = check_data(x, y.size(), y.allFinite()); !ok) return std::unexpected(ok.error());
  const Design design(x, options.standardise);
  Eigen::VectorXd beta = Eigen::VectorXd::Zero(design.active_count());
  const double y_mean = y.mean();
  const bool non_unique = design.solve(y.array() - y_mean, options, beta);
  LinearModel out = design.model(beta, y_mean);
  out.non_unique = non_unique;
  return out;
}

namespace {

// fit_linear_predictor(), also saying how many responses have several optima.
Result<Eigen::MatrixXd> fit_predictor(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y,
                                      const ElasticNetOptions& options, std::size_t& non_unique) {
  if (auto ok = validate(options); !ok) return std::unexpected(ok.error());
  if (auto ok = check_data(x, y.rows(), y.allFinite()); !ok) return std::unexpected(ok.error());
  if (y.cols() == 0) return make_error("elastic net: no responses");
  const Design design(x, options.standardise);
  Eigen::MatrixXd b(y.cols(), x.cols() + 1);
  non_unique = 0;
  for (Eigen::Index k = 0; k < y.cols(); ++k) {
    Eigen::VectorXd beta = Eigen::VectorXd::Zero(design.active_count());
    const double y_mean = y.col(k).mean();
    if (design.solve(y.col(k).array() - y_mean, options, beta)) ++non_unique;
    const LinearModel model = design.model(beta, y_mean);
    b(k, 0) = model.intercept;
    b.row(k).tail(x.cols()) = model.beta.transpose();
  }
  return b;
}

}  // namespace

Result<Eigen::MatrixXd> fit_linear_predictor(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y,
                                             const ElasticNetOptions& options) {
  std::size_t non_unique = 0;
  return fit_predictor(x, y, options, non_unique);
}

Eigen::VectorXd predict(const Eigen::MatrixXd& predictor, const Eigen::VectorXd& x) {
  return predictor.col(0) + predictor.rightCols(predictor.cols() - 1) * x;
}

Result<std::vector<OneStepPrediction>> one_step_predictions(std::span<const Example> examples,
                                                            const ElasticNetOptions& options) {
  if (auto ok = validate(examples); !ok) return std::unexpected(ok.error());
  if (auto ok = validate(options); !ok) return std::unexpected(ok.error());
  const Eigen::MatrixXd x = touch_matrix(examples);
  const Eigen::MatrixXd y = change_matrix(examples);
  std::vector<OneStepPrediction> out;
  for (Eigen::Index e = 1; e < x.rows(); ++e) {
    std::size_t non_unique = 0;
    auto b = fit_predictor(x.topRows(e), y.topRows(e), options, non_unique);
    if (!b) return std::unexpected(b.error());
    Eigen::VectorXd p = predict(*b, x.row(e).transpose());
    out.push_back({static_cast<std::size_t>(e), std::move(*b), std::move(p), non_unique});
  }
  return out;
}

Result<std::vector<AlphaPoint>> elastic_net_sweep(std::span<const Example> examples,
                                                  std::span<const double> alphas,
                                                  const ElasticNetOptions& base) {
  if (auto ok = validate(examples); !ok) return std::unexpected(ok.error());
  if (examples.size() < 2) return make_error("elastic net sweep: needs at least two examples");
  if (alphas.empty()) return make_error("elastic net sweep: no alpha values");
  for (double alpha : alphas) {
    ElasticNetOptions o = base;
    o.alpha = alpha;
    if (auto ok = validate(o); !ok) return std::unexpected(ok.error());
  }
  const Eigen::MatrixXd x = touch_matrix(examples);
  const Eigen::MatrixXd y = change_matrix(examples);
  const Eigen::Index m = y.cols();
  const std::size_t na = alphas.size();
  std::vector<Mean> coefficient(na), prediction(na), error(na);
  std::vector<std::size_t> zero_rows(na, 0), zero_predictions(na, 0), non_unique(na, 0);

  for (Eigen::Index e = 1; e < x.rows(); ++e) {
    // One design per training set; per motor, warm starts carried along the alpha grid.
    const Design design(x.topRows(e), base.standardise);
    const Eigen::VectorXd query = x.row(e).transpose();
    std::vector<Eigen::MatrixXd> b(na, Eigen::MatrixXd(m, x.cols() + 1));
    for (Eigen::Index k = 0; k < m; ++k) {
      const double y_mean = y.col(k).head(e).mean();
      const Eigen::VectorXd yc = y.col(k).head(e).array() - y_mean;
      Eigen::VectorXd beta = Eigen::VectorXd::Zero(design.active_count());
      for (std::size_t i = 0; i < na; ++i) {
        ElasticNetOptions o = base;
        o.alpha = alphas[i];
        if (design.solve(yc, o, beta)) ++non_unique[i];
        const LinearModel model = design.model(beta, y_mean);
        b[i](k, 0) = model.intercept;
        b[i].row(k).tail(x.cols()) = model.beta.transpose();
      }
    }
    for (std::size_t i = 0; i < na; ++i) {
      const Eigen::VectorXd p = predict(b[i], query);
      coefficient[i].add(mean_row_gini(b[i], zero_rows[i]));
      prediction[i].add(gini_or_nan(p));
      if (zero(p)) ++zero_predictions[i];
      error[i].add((y.row(e).transpose() - p).norm());
    }
  }
  std::vector<AlphaPoint> out;
  const auto predictions = static_cast<std::size_t>(x.rows() - 1);
  for (std::size_t i = 0; i < na; ++i) {
    out.push_back({alphas[i], coefficient[i].value(), prediction[i].value(), error[i].value(),
                   predictions, zero_rows[i], zero_predictions[i],
                   predictions * static_cast<std::size_t>(m), non_unique[i]});
  }
  return out;
}

std::vector<double> linspace(double first, double last, std::size_t n) {
  std::vector<double> out;
  if (n == 0) return out;
  if (n == 1) return {first};
  out.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    // The last value exactly `last`, not first + (n-1) * step with its rounding.
    const double t = static_cast<double>(i) / static_cast<double>(n - 1);
    out.push_back(i + 1 == n ? last : first + t * (last - first));
  }
  return out;
}

Table to_table(std::span<const AlphaPoint> points, int precision) {
  Table out({"alpha", "coefficient_gini", "prediction_gini", "prediction_error",
             "zero_coefficient_rows", "zero_predictions", "fits", "non_unique_fits"});
  for (const AlphaPoint& p : points) {
    (void)out.add_row(
        {format_number(p.alpha, precision), format_number(p.coefficient_gini, precision),
         format_number(p.prediction_gini, precision), format_number(p.prediction_error, precision),
         std::to_string(p.zero_coefficient_rows), std::to_string(p.zero_predictions),
         std::to_string(p.fits), std::to_string(p.non_unique_fits)});
  }
  return out;
}

}  // namespace tbt::analysis

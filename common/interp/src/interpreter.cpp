#include "tbt/interp/interpreter.hpp"

#include <cmath>
#include <sstream>

namespace tbt::interp {

std::string Options::describe() const {
  std::ostringstream s;
  s << "kernel=" << (kernel == Kernel::kTbt ? "tbt" : kernel == Kernel::kNaive ? "naive" : "knn");
  if (kernel == Kernel::kKnn) s << " k=" << knn_k;
  s << " residual=" << residual << " gamma=" << projection_gamma << " symmetry=" << symmetry
    << " max_change=" << max_change << " clamp=" << clamp_limits << " balance=" << balance
    << " cog_velocity=" << cog_velocity;
  return s.str();
}

Result<Kernel> parse_kernel(const std::string& name) {
  if (name == "tbt") return Kernel::kTbt;
  if (name == "naive") return Kernel::kNaive;
  if (name == "knn") return Kernel::kKnn;
  return make_error("unknown kernel '" + name + "' (tbt, naive, knn)");
}

Eigen::Vector2d orientation_from_accelerometer(const Eigen::Vector3d& a) {
  const double norm = a.norm();
  if (norm < 1e-6) return Eigen::Vector2d::Zero();
  // At rest the specific force points up in the sensor frame: its angle to the sensor's z axis is
  // the trunk's inclination, and the direction it leans is the azimuth.
  const double inclination = std::acos(std::clamp(a.z() / norm, -1.0, 1.0));
  const double azimuth = std::atan2(a.y(), a.x());
  return {inclination * std::cos(azimuth), inclination * std::sin(azimuth)};
}

Interpreter::Interpreter(const robot::Description& robot, Options options)
    : robot_(robot),
      options_(options),
      examples_(robot.sensor_count(), robot.motor_count() + 2 + (options.cog_velocity ? 3 : 0),
                robot.motor_count()),
      mirror_(mirror_pairs(robot)) {
  scratch_.change.reserve(robot.motor_count());
}

std::size_t Interpreter::context_size() const {
  return examples_.context_size();
}

Result<void> Interpreter::add(const Example& example) {
  return examples_.add(example);
}

Result<void> Interpreter::interpret(std::span<const float> touch, std::span<const double> context,
                                    Prediction& out) const {
  auto r = examples_.predict(options_.kernel, touch, context, out, options_.knn_k);
  if (!r) return r;
  const std::size_t m = robot_.motor_count();
  std::span<const double> posture = context.subspan(0, m);
  std::span<double> change(out.change.data(), m);
  if (options_.projection_gamma >= 0.0 && !keyframes_.empty()) {
    project_onto_keyframes(change, keyframes_, options_.projection_gamma);
  }
  if (options_.symmetry) symmetrize(posture, change, mirror_);
  if (options_.clamp_limits || options_.max_change > 0.0) {
    clamp_change(robot_, posture, change, options_.clamp_limits ? options_.max_change : 0.0);
  }
  if (options_.balance) keep_balance(robot_, posture, change);
  return {};
}

Result<Interpreter::Taught> Interpreter::teach(std::uint64_t id, std::span<const float> touch,
                                               std::span<const double> context,
                                               std::span<const double> shown) {
  if (shown.size() != robot_.motor_count()) {
    return make_error("shown change has " + std::to_string(shown.size()) + " values, the robot " +
                      std::to_string(robot_.motor_count()) + " motors");
  }
  for (double v : shown) {
    if (!std::isfinite(v)) return make_error("shown change has a non-finite value");
  }
  Taught taught;
  Prediction before;
  if (auto r = interpret(touch, context, before); !r) return std::unexpected(r.error());
  taught.prediction_before = before.change;
  Example e;
  e.id = id;
  e.touch.assign(touch.begin(), touch.end());
  e.context.assign(context.begin(), context.end());
  e.change.assign(shown.begin(), shown.end());
  if (auto r = examples_.add(e); !r) return std::unexpected(r.error());
  if (options_.residual) {
    // Predicted by the others, with the normalisation that now includes this example's input.
    Prediction others;
    if (auto r = examples_.predict(options_.kernel, touch, context, others, options_.knn_k, id);
        !r) {
      return std::unexpected(r.error());
    }
    for (std::size_t j = 0; j < e.change.size(); ++j) e.change[j] = shown[j] - others.change[j];
    if (auto r = examples_.set_change(id, e.change); !r) return std::unexpected(r.error());
  }
  taught.stored = e.change;
  return taught;
}

}  // namespace tbt::interp

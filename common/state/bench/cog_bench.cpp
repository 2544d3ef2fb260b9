// The CoG estimator's cost per sample (CogEstimator::update: forward kinematics, the centre of
// mass, every collision-box corner, the support hull, the filter) against the forward kinematics
// alone at the same postures (Description::forward_kinematics into a buffer), the part no
// estimator from the URDF can skip: the ratio says what the estimate adds. M3-Neony, postures of
// a sway, 100 Hz stamps. Prints a Markdown table.
//
//   tbt_cog_bench [samples=200000]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "tbt/state/cog_estimator.hpp"

namespace {

using Clock = std::chrono::steady_clock;

double per_sample_ns(Clock::time_point start, int samples) {
  return std::chrono::duration<double, std::nano>(Clock::now() - start).count() / samples;
}

}  // namespace

int main(int argc, char** argv) {
  const int samples = argc > 1 ? std::atoi(argv[1]) : 200000;
  if (samples < 100) {
    std::fprintf(stderr, "usage: tbt_cog_bench [samples >= 100]\n");
    return 2;
  }
  const auto& robot = tbt::robot::Description::shipped();
  std::vector<std::vector<double>> postures(1000, std::vector<double>(robot.motor_count(), 0.0));
  for (std::size_t k = 0; k < postures.size(); ++k) {
    for (std::size_t m = 0; m < robot.motor_count(); ++m) {
      postures[k][m] = 0.1 * std::sin(0.01 * static_cast<double>(k) + static_cast<double>(m));
    }
  }
  std::vector<Eigen::Isometry3d> poses;
  double sink = 0.0;
  // Warm both paths, then time them alternately, three rounds each: the best round counts.
  double fk_best = 1e300, estimator_best = 1e300;
  tbt::state::CogEstimator estimator(robot);
  tbt::state::ImuSample imu;
  for (int round = 0; round < 4; ++round) {
    auto t0 = Clock::now();
    for (int i = 0; i < samples; ++i) {
      robot.forward_kinematics(postures[static_cast<std::size_t>(i) % postures.size()],
                               Eigen::Isometry3d::Identity(), poses);
      sink += poses.back().translation().x();
    }
    const double fk = per_sample_ns(t0, samples);
    t0 = Clock::now();
    for (int i = 0; i < samples; ++i) {
      const auto& e = estimator.update(
          0.01 * i, postures[static_cast<std::size_t>(i) % postures.size()], imu);
      sink += e.velocity.x();
    }
    const double est = per_sample_ns(t0, samples);
    if (round > 0) {  // round 0 warms the caches
      fk_best = std::min(fk_best, fk);
      estimator_best = std::min(estimator_best, est);
    }
  }
  std::printf("| path (M3-Neony, %zu links, %d samples) | ns per sample | ratio to FK |\n",
              robot.links().size(), samples);
  std::printf("|---|---:|---:|\n");
  std::printf("| forward kinematics alone | %.0f | 1.00 |\n", fk_best);
  std::printf("| CogEstimator::update | %.0f | %.2f |\n", estimator_best, estimator_best / fk_best);
  std::printf("\nAt 100 Hz the estimate costs %.3f %% of one core. (checksum %.3g)\n",
              estimator_best * 100.0 / 1e9 * 100.0, sink);
  return 0;
}

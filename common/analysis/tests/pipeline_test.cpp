// Every analysis on one synthetic user the size of the papers' (about 96 examples, 90 sensors,
// 22 motors), written out as the command-line tool would: a usage example and an end-to-end check.
#include <gtest/gtest.h>
#include <tinyxml2.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "tbt/analysis/binarise.hpp"
#include "tbt/analysis/elastic_net.hpp"
#include "tbt/analysis/gini.hpp"
#include "tbt/analysis/keyframe_projection.hpp"
#include "tbt/analysis/learning_curve.hpp"
#include "tbt/analysis/mutual_information.hpp"
#include "tbt/analysis/pca.hpp"
#include "tbt/analysis/svg.hpp"
#include "tbt/analysis/table.hpp"

namespace tbt::analysis {
namespace {

constexpr std::size_t kSensors = 90;
constexpr std::size_t kMotors = 22;

// Sensor s "means" motor s % 22 turning by +-12 degrees (sign by s / 22 parity); a touch presses
// one or two sensors; the robot walks through the postures the changes lead to, at 12 keyframes.
std::vector<Example> synthetic_user(std::size_t count) {
  std::mt19937 rng(21);
  std::uniform_int_distribution<std::size_t> sensor(0, kSensors - 1);
  std::uniform_real_distribution<double> pressure(0.4, 1.0);
  std::normal_distribution<double> noise(0.0, 0.5 * kDegree);
  std::vector<double> posture(kMotors, 0.0);
  std::vector<Example> out;
  for (std::size_t i = 0; i < count; ++i) {
    Example e;
    e.touch.assign(kSensors, 0.0);
    e.change.assign(kMotors, 0.0);
    const std::size_t pressed = i % 4 == 0 ? 2 : 1;
    for (std::size_t k = 0; k < pressed; ++k) {
      const std::size_t s = sensor(rng);
      e.touch[s] = pressure(rng);
      e.change[s % kMotors] += ((s / kMotors) % 2 == 0 ? 12.0 : -12.0) * kDegree * e.touch[s];
    }
    for (double& c : e.change) c += noise(rng);
    e.posture = posture;
    for (std::size_t j = 0; j < kMotors; ++j) posture[j] += e.change[j];
    e.time = 30.0 * static_cast<double>(i);
    e.user = std::string(1, 'A');
    e.motion = std::string(5, 'd');
    e.keyframe = static_cast<int>(i % 12);
    out.push_back(std::move(e));
  }
  return out;
}

std::string read(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(PipelineTest, EveryAnalysisOnAPaperSizedUser) {
  const auto dir = std::filesystem::temp_directory_path() / "tbt_analysis_pipeline_test";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const auto examples = synthetic_user(96);
  // Labels built by appending: `"s" + std::to_string(s)` trips GCC 12's false -Wrestrict.
  auto label = [](char prefix, std::size_t i) {
    std::string out(1, prefix);
    out += std::to_string(i);
    return out;
  };
  std::vector<std::string> sensors, motors;
  for (std::size_t s = 0; s < kSensors; ++s) sensors.push_back(label('s', s));
  for (std::size_t j = 0; j < kMotors; ++j) motors.push_back(label('m', j));

  // Mutual information: each motor shares most with its own sensors.
  const auto binary = binarise(examples);
  ASSERT_TRUE(binary.has_value());
  const auto mi = sensor_motor_mi(*binary, MiNormalisation::kGeometricMean);
  ASSERT_TRUE(mi.has_value());
  const auto table = matrix_table(*mi, motors, sensors, "motor", 3);
  ASSERT_TRUE(table.has_value());
  ASSERT_TRUE(write_text_file(dir / "mi.csv", table->to_csv()).has_value());
  auto svg = heat_map_svg({"MI sensor x motor", motors, sensors, *mi, "normalised MI", 0.0, 1.0});
  ASSERT_TRUE(svg.has_value());
  ASSERT_TRUE(write_text_file(dir / "mi.svg", *svg).has_value());
  int own_best = 0;
  for (Eigen::Index j = 0; j < mi->rows(); ++j) {
    Eigen::Index best = 0;
    mi->row(j).maxCoeff(&best);
    if (best % static_cast<Eigen::Index>(kMotors) == j) ++own_best;
  }
  EXPECT_GE(own_best, 18);

  // Table I (degrees): P.E. is never better than A.E. on average.
  const auto pca = reconstruction_error_table(examples, postures_before_examples(examples));
  ASSERT_TRUE(pca.has_value());
  EXPECT_GE(pca->previous_examples_mean.mean(), pca->all_examples_mean.mean());
  const Table table1 = reconstruction_table({{"A", *pca}, {"B", *pca}}, 180.0 / std::numbers::pi);
  EXPECT_EQ(table1.header().size(), 7u);
  EXPECT_EQ(table1.rows().size(), kMotors);
  ASSERT_TRUE(write_text_file(dir / "table1.md", table1.to_markdown()).has_value());

  // Table 1: touches are sparse (one or two of 90 sensors).
  const auto gini = example_gini(examples);
  ASSERT_TRUE(gini.has_value());
  EXPECT_GT(gini->touch.mean, 0.95);
  EXPECT_GT(gini->change.mean, 0.5);

  // Elastic net over alpha and the keyframe projection over gamma.
  ElasticNetOptions base;
  base.lambda = 0.001;
  const auto alphas = linspace(0.0, 1.0, 11);
  const auto sweep = elastic_net_sweep(examples, alphas, base);
  ASSERT_TRUE(sweep.has_value());
  ASSERT_TRUE(write_text_file(dir / "alpha.csv", to_table(*sweep).to_csv()).has_value());
  Series error{"A", {}, {}};
  for (const AlphaPoint& p : *sweep) {
    error.x.push_back(p.alpha);
    error.y.push_back(p.prediction_error);
  }
  svg = line_plot_svg({"Prediction error", "alpha", "error (rad)", {error}});
  ASSERT_TRUE(svg.has_value());
  ASSERT_TRUE(write_text_file(dir / "alpha.svg", *svg).has_value());
  // The relation is linear and sparse: the late predictors are good, whatever alpha.
  EXPECT_LT(sweep->back().prediction_error, 0.2);

  base.alpha = 1.0;
  const auto cases = projection_cases(examples, keyframes_before_examples(examples), base);
  ASSERT_TRUE(cases.has_value());
  const auto gammas = linspace(0.0, 0.01, 6);
  const auto projection = keyframe_projection_sweep(*cases, gammas);
  ASSERT_TRUE(projection.has_value());
  EXPECT_EQ(projection->front().cases, 95u);
  ASSERT_TRUE(write_text_file(dir / "gamma.csv", to_table(*projection).to_csv()).has_value());

  // Learning curve: one touch every 3 s, the teachings thinning out.
  std::vector<double> touches, teaches;
  for (int i = 0; i < 900; ++i) touches.push_back(3.0 * i);
  for (const Example& e : examples) teaches.push_back(e.time * e.time / 2700.0 + 1.0);
  const auto curve = learning_curve(touches, teaches, {300.0});
  ASSERT_TRUE(curve.has_value());
  EXPECT_GT(curve->points.at(50).windowed_ratio, curve->points.back().windowed_ratio);
  ASSERT_TRUE(write_text_file(dir / "curve.csv", to_table(curve->points, kFullPrecision).to_csv())
                  .has_value());

  // Everything written reads back.
  for (const char* csv : {"mi.csv", "alpha.csv", "gamma.csv", "curve.csv"}) {
    const auto back = parse_csv(read(dir / csv));
    ASSERT_TRUE(back.has_value()) << csv;
    EXPECT_FALSE(back->rows().empty()) << csv;
  }
  EXPECT_EQ(parse_csv(read(dir / "alpha.csv"))->rows().size(), 11u);
  for (const char* file : {"mi.svg", "alpha.svg"}) {
    tinyxml2::XMLDocument doc;
    EXPECT_EQ(doc.Parse(read(dir / file).c_str()), tinyxml2::XML_SUCCESS) << file;
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace tbt::analysis

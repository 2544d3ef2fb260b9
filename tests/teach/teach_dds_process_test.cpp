// tbt-teach's DDS mode (teach/README.md) end to end: a simulated teacher develops a short target
// through the editor's API and the simulator's virtual finger, against the real stack — tbt-sim
// in real time, tbt-interpreter with its defaults, tbt-editor. The test checks what a user of the
// mode relies on: it finishes within the teacher's tolerance, and what it reports (touches,
// teachings) is what the editor and the interpreter saw.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "tbt/robot/description.hpp"
#include "tbt/testing/editor_client.hpp"
#include "tbt/testing/process.hpp"

namespace {

using json = nlohmann::json;
using tbt::testing::Process;

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<std::vector<std::string>> csv_rows(const std::string& text) {
  std::vector<std::vector<std::string>> rows;
  std::stringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    std::vector<std::string> cells;
    std::stringstream fields(line);
    for (std::string cell; std::getline(fields, cell, ',');) cells.push_back(cell);
    rows.push_back(std::move(cells));
  }
  return rows;
}

TEST(TeachDds, ASimulatedTeacherDevelopsATargetThroughTheEditorAndTheSimulator) {
  const char* d = std::getenv("TBT_DOMAIN_ID");
  const int port = 18900 + std::atoi(d != nullptr ? d : "0");
  const std::filesystem::path out =
      std::filesystem::path(tbt::testing::log_path("teach_dds_data")).replace_extension();
  std::filesystem::remove_all(out);
  std::filesystem::create_directories(out);
  const std::string profile = std::string(TBT_SOURCE_ROOT) + "/tests/teach/neck.json";

  Process sim(TBT_SIM_EXE, {}, tbt::testing::log_path("teach_dds_sim"));
  Process interpreter(TBT_INTERPRETER_EXE,
                      {"--data-dir", out.string(), "--user", "teach-neck", "--verbose"},
                      tbt::testing::log_path("teach_dds_interpreter"));
  Process editor(TBT_EDITOR_EXE,
                 {"--http-port", std::to_string(port), "--data-dir", out.string(), "--user",
                  "teach-neck"},
                 tbt::testing::log_path("teach_dds_editor"));
  tbt::testing::EditorClient api(port);
  ASSERT_TRUE(api.wait_up()) << "the editor's API did not come up";

  const std::filesystem::path log = out / "teach.log";
  const std::filesystem::path csv = out / "touches.csv";
  Process teacher(TBT_TEACH_EXE,
                  {"--teacher", profile, "--editor", "127.0.0.1:" + std::to_string(port), "--out",
                   csv.string()},
                  log.string());
  int status = -1;
  // A session of about ten touches takes 20-60 s here (each press, release hold and servo move
  // is real time); the bound is for a loaded CI machine.
  ASSERT_TRUE(teacher.wait_exit(std::chrono::seconds(200), &status))
      << "tbt-teach did not finish: " << slurp(log);
  const std::string report = slurp(log);
  ASSERT_EQ(status, 0) << report;
  // The DDS mode reports the interpreter's own configuration: the service's defaults.
  EXPECT_NE(report.find("kernel=tbt-avg residual=0"), std::string::npos) << report;
  EXPECT_NE(report.find("context_floor=0.1 "), std::string::npos) << report;
  EXPECT_NE(report.find("keyframes within tolerance 5/5"), std::string::npos) << report;

  // Its per-touch log against the editor's counters: every touch it counted is one the editor
  // applied, and every teaching one the interpreter acknowledged.
  const auto rows = csv_rows(slurp(csv));
  ASSERT_GE(rows.size(), 2u) << "no touch in the log";
  ASSERT_EQ(rows[0][5], "taught");
  int taught = 0;
  for (std::size_t i = 1; i < rows.size(); ++i) taught += rows[i][5] == "1" ? 1 : 0;
  const json state = api.state();
  EXPECT_EQ(state["taught"].get<int>(), taught) << state.dump();
  EXPECT_EQ(state["teach_failed"].get<int>(), 0) << state.dump();
  EXPECT_GE(state["touches"].get<int>(), static_cast<int>(rows.size()) - 1) << state.dump();
  EXPECT_GE(taught, 2) << "each of the two touch patterns it needs is new at first";
  EXPECT_LT(taught, static_cast<int>(rows.size()) - 1)
      << "at least one touch should have been answered as taught, without teaching";

  // The motion the editor holds now is the target, within the teacher's tolerance of 0.06 rad.
  auto d0 = tbt::robot::Description::load(TBT_DEFAULT_ROBOT);
  ASSERT_TRUE(d0);
  const auto yaw = static_cast<std::size_t>(*d0->motor_index("m00.neckY"));
  const auto pitch = static_cast<std::size_t>(*d0->motor_index("m01.neckP"));
  const json motion = json::parse(api.get("/api/motion").text);
  const std::vector<std::array<double, 3>> target = {
      {0.5, 0.3, 0.0}, {1.0, 0.3, 0.2}, {1.5, 0.6, 0.2}, {2.0, 0.6, 0.4}, {2.5, 0.3, 0.4}};
  for (const auto& [t, y, p] : target) {
    const json* found = nullptr;
    for (const json& k : motion["keyframes"]) {
      if (std::abs(k["time"].get<double>() - t) < 1e-6) found = &k;
    }
    ASSERT_NE(found, nullptr) << "no keyframe at " << t << ": " << motion.dump();
    EXPECT_NEAR((*found)["position"][yaw].get<double>(), y, 0.06) << "yaw at " << t;
    EXPECT_NEAR((*found)["position"][pitch].get<double>(), p, 0.06) << "pitch at " << t;
  }

  for (Process* p : {&editor, &interpreter, &sim}) EXPECT_EQ(p->stop(), 0);
}

}  // namespace

// What an example may hold, checked in one place from the robot description (check_teaching,
// check_record), and the database refusing the same things on insert, on import and on reading
// a row; an empty database file reported, not silently replaced.
#include <cmath>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>

#include "tbt/examples/robot_info.hpp"
#include "tbt/robot/description.hpp"
#include "test_support.hpp"

namespace tbt::examples {
namespace {

const robot::Description& shipped() {
  return robot::Description::shipped();
}

class PlausibilityTest : public test::ScratchDir {
 protected:
  RobotInfo robot_ = robot_info(shipped());

  // A plausible example: a head press taught as a small neck change, at the zero posture.
  Record plausible(std::uint64_t k = 1) const {
    Record r;
    r.episode = k;
    r.user = "anna";
    r.time = 1.7e9;
    r.touch.assign(robot_.sensors, 0.0f);
    r.touch[k % robot_.sensors] = 0.6f;
    r.context.assign(robot_.context, 0.0);
    r.shown.assign(robot_.motors, 0.0);
    r.shown[k % robot_.motors] = 0.2;
    r.stored = r.shown;
    r.prediction_before.assign(robot_.motors, 0.0);
    return r;
  }
  std::size_t motor_with_limits() const {
    for (std::size_t m = 0; m < robot_.motors; ++m) {
      if (std::isfinite(robot_.limits->upper[m] - robot_.limits->lower[m])) return m;
    }
    return 0;
  }
  double span(std::size_t m) const { return robot_.limits->upper[m] - robot_.limits->lower[m]; }
};

TEST_F(PlausibilityTest, LimitsComeFromTheRobotDescription) {
  ASSERT_TRUE(robot_.limits);
  ASSERT_EQ(robot_.limits->lower.size(), shipped().motor_count());
  for (std::size_t m = 0; m < shipped().motor_count(); ++m) {
    EXPECT_EQ(robot_.limits->lower[m], shipped().motor_joint(m).lower);
    EXPECT_EQ(robot_.limits->upper[m], shipped().motor_joint(m).upper);
    EXPECT_EQ(robot_.limits->motors[m], shipped().motor_joint(m).name);
  }
  EXPECT_EQ(robot_.limits->touch_max, 1.0);
  EXPECT_GT(robot_info(shipped(), {.integral = true, .max_episode = 10.0}).limits->touch_max, 10.0);
}

TEST_F(PlausibilityTest, ImpossibleTaughtChangesAreRefusedWithWhatAndWhere) {
  const std::size_t m = motor_with_limits();
  const std::string joint = robot_.limits->motors[m];
  struct Case {
    const char* what;
    std::function<void(Record&)> spoil;
    std::string message;
  };
  const Case cases[] = {
      {"shown 1e30", [&](Record& r) { r.shown[m] = 1e30; },
       "field 'shown[" + std::to_string(m) + "]' (joint " + joint +
           "): 1e+30, more than the "
           "joint's range"},
      {"shown NaN", [&](Record& r) { r.shown[m] = std::nan(""); },
       "field 'shown[" + std::to_string(m) + "]': NaN, not finite"},
      {"shown just past the span", [&](Record& r) { r.shown[m] = -(span(m) + 1e-6); },
       "more than the joint's range"},
      {"touch past full scale", [&](Record& r) { r.touch[5] = 1.5f; },
       "field 'touch[5]' (sensor " + shipped().sensors()[5].name +
           "): 1.5, outside the sensor's range [0, 1]"},
      {"negative touch", [&](Record& r) { r.touch[7] = -0.25f; }, "field 'touch[7]'"},
      {"infinite touch", [&](Record& r) { r.touch[2] = HUGE_VALF; }, "field 'touch[2]': inf"},
      {"posture past a limit", [&](Record& r) { r.context[m] = robot_.limits->upper[m] + 0.5; },
       "outside the joint's limits"},
      {"tilt of 4 rad", [&](Record& r) { r.context[robot_.motors] = 4.0; }, "more than pi"},
      {"stored 1e30", [&](Record& r) { r.stored[m] = 1e30; },
       "field 'stored[" + std::to_string(m) + "]' (joint " + joint + "): 1e+30, more than 8 times"},
      {"prediction NaN", [&](Record& r) { r.prediction_before[0] = std::nan(""); },
       "field 'prediction_before[0]': NaN"},
  };
  auto db = Database::open(dir_ / "anna.sqlite", robot_);
  ASSERT_TRUE(db) << db.error().message;
  for (const auto& c : cases) {
    auto r = plausible();
    c.spoil(r);
    auto why = check_record(r, robot_);
    ASSERT_TRUE(why) << c.what;
    EXPECT_NE(why->find(c.message), std::string::npos) << c.what << ": " << *why;
    auto id = (*db)->insert(r);
    ASSERT_FALSE(id) << c.what;
    EXPECT_NE(id.error().message.find(c.message), std::string::npos) << id.error().message;
  }
  EXPECT_EQ((*db)->count().value(), 0u);
  // The edges are plausible: a change of the whole span, a touch at full scale, a joint at a limit.
  auto edge = plausible();
  edge.shown[m] = span(m);
  edge.touch[0] = 1.0f;
  edge.context[m] = robot_.limits->lower[m];
  EXPECT_FALSE(check_record(edge, robot_)) << *check_record(edge, robot_);
  EXPECT_TRUE((*db)->insert(edge));
}

TEST_F(PlausibilityTest, ImportRefusesWhatTeachingRefusesNamingTheFileAndLine) {
  const auto file = dir_ / "export.jsonl";
  {
    auto source = Database::open(dir_ / "source.sqlite", robot_);
    ASSERT_TRUE(source) << source.error().message;
    for (std::uint64_t k = 1; k <= 3; ++k) {
      auto r = plausible(k);
      ASSERT_TRUE((*source)->insert(r));
    }
    ASSERT_TRUE((*source)->export_file(file));
  }
  // Line 3 (the second example) edited to a shown change of 1e30.
  std::istringstream in(test::read_text(file));
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  ASSERT_EQ(lines.size(), 4u);
  auto j = nlohmann::json::parse(lines[2]);
  const std::size_t m = motor_with_limits();
  j["shown"][m] = 1e30;
  lines[2] = j.dump();
  std::string text;
  for (const auto& l : lines) text += l + "\n";
  test::write_text(file, text);

  auto target = Database::open(dir_ / "target.sqlite", robot_);
  ASSERT_TRUE(target) << target.error().message;
  auto n = (*target)->import_file(file);
  ASSERT_FALSE(n);
  EXPECT_NE(n.error().message.find(file.string() + ":3: field 'shown[" + std::to_string(m) +
                                   "]' (joint " + robot_.limits->motors[m] + "): 1e+30"),
            std::string::npos)
      << n.error().message;
  EXPECT_EQ((*target)->count().value(), 0u) << "all or nothing";
}

TEST_F(PlausibilityTest, AnImplausibleRowIsDamageNamingItsId) {
  const auto file = dir_ / "anna.sqlite";
  {
    auto db = Database::open(file, robot_);
    ASSERT_TRUE(db) << db.error().message;
    for (std::uint64_t k = 1; k <= 2; ++k) {
      auto r = plausible(k);
      ASSERT_TRUE((*db)->insert(r));
    }
  }
  // 1e30 (0x46293E5939A08CEA) as shown[0], written behind the database's back.
  test::raw_sql(file,
                "UPDATE examples SET shown = CAST(x'ea8ca039593e2946' || substr(shown, 9) AS BLOB) "
                "WHERE id = 2");
  auto db = Database::open(file, robot_);
  ASSERT_TRUE(db) << db.error().message;
  auto all = (*db)->all();
  ASSERT_FALSE(all);
  EXPECT_NE(all.error().message.find("example 2 is damaged: field 'shown[0]'"), std::string::npos)
      << all.error().message;
}

TEST_F(PlausibilityTest, AnEmptyDatabaseFileIsReportedNotReplacedByAnEmptyDatabase) {
  const auto file = dir_ / "anna.sqlite";
  test::write_text(file, "");
  auto db = Database::open(file, robot_);
  ASSERT_FALSE(db);
  EXPECT_NE(db.error().message.find(file.string() + ": the examples database is empty (0 bytes)"),
            std::string::npos)
      << db.error().message;
  EXPECT_NE(db.error().message.find("remove the file to start this profile anew"),
            std::string::npos);
  EXPECT_EQ(std::filesystem::file_size(file), 0u) << "the empty file was touched";

  // An SQLite file with no tables (not made by TbT) is not taken over either.
  const auto bare = dir_ / "bare.sqlite";
  test::raw_sql(bare, "CREATE TABLE t (x); DROP TABLE t;");
  auto refused = Database::open(bare, robot_);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("an SQLite file with no tables"), std::string::npos)
      << refused.error().message;

  // A file that does not exist is a new profile: created whole, no temporary left beside it.
  auto fresh = Database::open(dir_ / "new.sqlite", robot_);
  ASSERT_TRUE(fresh) << fresh.error().message;
  for (const auto& e : std::filesystem::directory_iterator(dir_)) {
    EXPECT_EQ(e.path().filename().string().find(".new-"), std::string::npos) << e.path();
  }
  // An empty import file: refused with its name and line.
  const auto empty_export = dir_ / "empty.jsonl";
  test::write_text(empty_export, "");
  auto n = (*fresh)->import_file(empty_export);
  ASSERT_FALSE(n);
  EXPECT_NE(n.error().message.find(empty_export.string() + ":1: empty file, no header line"),
            std::string::npos)
      << n.error().message;
}

}  // namespace
}  // namespace tbt::examples

// The context's two layouts (record.hpp): the joints and the tilt (base), or that and the CoG
// velocity. fit_context; check_record accepting either; a database holding both, each example its
// own, whichever layout it is opened with; schema 1 and 2 files migrated to schema 3 whole or not
// at all; the interchange file carrying either layout, older exports still read.
#include <bit>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <tuple>

#include "tbt/examples/robot_info.hpp"
#include "tbt/robot/description.hpp"
#include "test_support.hpp"

namespace tbt::examples {
namespace {

using test::m3neony;
using test::make_record;
using test::with_cog;

// Bit for bit (-0.0 is not 0.0), which == on doubles does not tell.
template <class T>
::testing::AssertionResult same_bits(const std::vector<T>& a, const std::vector<T>& b) {
  using Bits = std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>;
  if (a.size() != b.size()) {
    return ::testing::AssertionFailure() << a.size() << " values, expected " << b.size();
  }
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (std::bit_cast<Bits>(a[i]) != std::bit_cast<Bits>(b[i])) {
      return ::testing::AssertionFailure() << "[" << i << "]: " << a[i] << ", expected " << b[i];
    }
  }
  return ::testing::AssertionSuccess();
}

::testing::AssertionResult same_record(const Record& a, const Record& b) {
  if (!test::same_content(a, b)) return ::testing::AssertionFailure() << "content differs";
  for (auto [x, y] :
       {std::pair{&a.context, &b.context}, std::pair{&a.shown, &b.shown},
        std::pair{&a.stored, &b.stored}, std::pair{&a.prediction_before, &b.prediction_before}}) {
    if (auto same = same_bits(*x, *y); !same) return same;
  }
  return same_bits(a.touch, b.touch);
}

// make_record with awkward context values that only a bit-exact round trip keeps.
Record awkward(const RobotInfo& robot, std::uint64_t k) {
  Record r = make_record(robot, k);
  r.context[0] = -0.0;
  r.context[1] = std::numeric_limits<double>::denorm_min();
  r.context.back() = -0.0;
  return r;
}

// ---- fit_context ----

TEST(FitContextTest, ABaseContextForACogInterpreterGetsTheCogAtRest) {
  const std::vector<double> base = {0.1, -0.0, 0.3, 0.01, -0.02};  // 3 joints, the tilt
  const auto fitted = fit_context(base, 3, true);
  const std::vector<double> want = {0.1, -0.0, 0.3, 0.01, -0.02, 0.0, 0.0, 0.0};
  EXPECT_TRUE(same_bits(fitted, want));
}

TEST(FitContextTest, ACogContextForABaseInterpreterLosesItsVelocity) {
  const std::vector<double> cog = {0.1, 0.2, 0.3, 0.01, -0.02, 1.5, -0.25, 9.0};
  EXPECT_TRUE(same_bits(fit_context(cog, 3, false), {0.1, 0.2, 0.3, 0.01, -0.02}));
}

TEST(FitContextTest, AContextOfTheWantedLayoutIsReturnedAsItIs) {
  const std::vector<double> base = {0.1, std::numeric_limits<double>::denorm_min(), -0.0};
  EXPECT_TRUE(same_bits(fit_context(base, 1, false), base));
  const std::vector<double> cog = {0.5, 0.01, -0.0, 1.0, 2.0, -3.0};
  EXPECT_TRUE(same_bits(fit_context(cog, 1, true), cog));
  // No motors: the tilt alone.
  EXPECT_TRUE(
      same_bits(fit_context(std::vector<double>{0.1, 0.2}, 0, true), {0.1, 0.2, 0.0, 0.0, 0.0}));
  // Both ways back: base -> CoG -> base is the base context bit for bit.
  EXPECT_TRUE(same_bits(fit_context(fit_context(base, 1, true), 1, false), base));
}

TEST(FitContextTest, ALengthOfNeitherLayoutIsAProgrammingError) {
  for (std::size_t n : {0u, 3u, 4u, 6u, 7u, 9u}) {
    const std::vector<double> v(n, 0.0);
    EXPECT_THROW((void)fit_context(v, 3, true), std::invalid_argument) << n;
    EXPECT_THROW((void)fit_context(v, 3, false), std::invalid_argument) << n;
  }
  try {
    (void)fit_context(std::vector<double>(7, 0.0), 3, true);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(),
                 "fit_context: a context of 7 values for 3 motors is neither 5 (the joints and "
                 "the tilt) nor 8 (with the CoG velocity)");
  }
}

// ---- the plausibility check ----

class ContextLayoutTest : public test::ScratchDir {
 protected:
  std::filesystem::path db_file() const { return dir_ / "anna.sqlite"; }

  static std::unique_ptr<Database> open_ok(const std::filesystem::path& file,
                                           const RobotInfo& robot) {
    auto db = Database::open(file, robot);
    EXPECT_TRUE(db.has_value()) << (db ? "" : db.error().message);
    return db ? std::move(*db) : nullptr;
  }

  // PRAGMA user_version, meta.schema_version, meta.context: straight through SQLite.
  static std::tuple<int, int, int> versions(const std::filesystem::path& file) {
    sqlite3* raw = nullptr;
    EXPECT_EQ(sqlite3_open(file.c_str(), &raw), SQLITE_OK);
    sqlite3_stmt* q = nullptr;
    sqlite3_prepare_v2(raw,
                       "SELECT (SELECT user_version FROM pragma_user_version), schema_version, "
                       "context FROM meta",
                       -1, &q, nullptr);
    std::tuple<int, int, int> v{-1, -1, -1};
    if (sqlite3_step(q) == SQLITE_ROW) {
      v = {sqlite3_column_int(q, 0), sqlite3_column_int(q, 1), sqlite3_column_int(q, 2)};
    }
    sqlite3_finalize(q);
    sqlite3_close(raw);
    return v;
  }

  // Every schema object's SQL and every row (its BLOBs in hex): what the file holds, to compare.
  static std::string contents(const std::filesystem::path& file) {
    sqlite3* raw = nullptr;
    EXPECT_EQ(sqlite3_open(file.c_str(), &raw), SQLITE_OK);
    std::string out;
    auto collect = [](void* to, int n, char** values, char**) {
      auto& s = *static_cast<std::string*>(to);
      for (int i = 0; i < n; ++i) s += std::string(values[i] ? values[i] : "NULL") + "|";
      s += "\n";
      return 0;
    };
    const char* queries[] = {
        "SELECT type, name, sql FROM sqlite_master ORDER BY name",
        "SELECT * FROM meta",
        "SELECT id, episode, user, time, hex(touch), hex(context), hex(shown), hex(stored), "
        "hex(prediction_before), motion, keyframe, config, original_id FROM examples ORDER BY id",
        "SELECT user_version FROM pragma_user_version",
    };
    for (const char* sql : queries) {
      char* msg = nullptr;
      if (sqlite3_exec(raw, sql, collect, &out, &msg) != SQLITE_OK) out += msg ? msg : "error";
      sqlite3_free(msg);
    }
    sqlite3_close(raw);
    return out;
  }

  // A BLOB literal of the values, little-endian, as schemas 1 to 3 store them.
  template <class T>
  static std::string blob(const std::vector<T>& v) {
    using Bits = std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>;
    std::string out = "x'";
    for (T x : v) {
      const auto bits = std::bit_cast<Bits>(x);
      for (std::size_t b = 0; b < sizeof(T); ++b) {
        char hex[3];
        std::snprintf(hex, sizeof hex, "%02x", static_cast<unsigned>((bits >> (8 * b)) & 0xff));
        out += hex;
      }
    }
    return out + "'";
  }

  // An example row as an INSERT of schema 1 (`with_state` false) or 2.
  static std::string insert_sql(const Record& r, bool with_state) {
    auto text = [](const std::string& s) {
      std::string out = "'";
      for (char c : s) out += c == '\'' ? std::string("''") : std::string(1, c);
      return out + "'";
    };
    char time[40];
    std::snprintf(time, sizeof time, "%.17g", r.time);
    std::string sql = "INSERT INTO examples VALUES (NULL, " +
                      std::to_string(static_cast<std::int64_t>(r.episode)) + ", " + text(r.user) +
                      ", " + time + ", " + blob(r.touch) + ", " + blob(r.context) + ", " +
                      blob(r.shown) + ", " + blob(r.stored) + ", " + blob(r.prediction_before) +
                      ", " + text(r.motion) + ", " + std::to_string(r.keyframe) + ", " +
                      text(r.config) + ", NULL";
    if (with_state) sql += std::string(", ") + (r.state == ExampleState::kDisabled ? "1" : "0");
    return sql + ");\n";
  }

  // A database as a build of schema `version` (1 or 2) wrote it, with that schema's own SQL:
  // meta.context `context` (24 without the CoG velocity, 27 with it) and these rows.
  static void write_old(const std::filesystem::path& file, int version, std::size_t context,
                        const std::vector<Record>& rows) {
    std::string sql = R"sql(
      CREATE TABLE meta (
        singleton INTEGER PRIMARY KEY CHECK (singleton = 1),
        schema_version INTEGER NOT NULL, robot_name TEXT NOT NULL, fingerprint TEXT NOT NULL,
        motors INTEGER NOT NULL, sensors INTEGER NOT NULL, context INTEGER NOT NULL,
        created REAL NOT NULL);
    )sql";
    if (version == 1) {
      sql += R"sql(
        CREATE TABLE examples (
          id INTEGER PRIMARY KEY AUTOINCREMENT, episode INTEGER NOT NULL, user TEXT NOT NULL,
          time REAL NOT NULL, touch BLOB NOT NULL, context BLOB NOT NULL, shown BLOB NOT NULL,
          stored BLOB NOT NULL, prediction_before BLOB NOT NULL, motion TEXT NOT NULL,
          keyframe INTEGER NOT NULL, config TEXT NOT NULL, original_id INTEGER);
      )sql";
    } else {
      sql += R"sql(
        CREATE TABLE examples (
          id INTEGER PRIMARY KEY AUTOINCREMENT, episode INTEGER NOT NULL, user TEXT NOT NULL,
          time REAL NOT NULL, touch BLOB NOT NULL, context BLOB NOT NULL, shown BLOB NOT NULL,
          stored BLOB NOT NULL, prediction_before BLOB NOT NULL, motion TEXT NOT NULL,
          keyframe INTEGER NOT NULL, config TEXT NOT NULL, original_id INTEGER,
          state INTEGER NOT NULL DEFAULT 0 CHECK (state IN (0, 1)));
        CREATE TABLE deleted (
          id INTEGER PRIMARY KEY, episode INTEGER NOT NULL, user TEXT NOT NULL,
          time REAL NOT NULL);
      )sql";
    }
    sql += "INSERT INTO meta VALUES (1, " + std::to_string(version) +
           ", 'm3neony', '0123456789abcdef', 22, 90, " + std::to_string(context) +
           ", 1700000000.0);\n";
    for (const Record& r : rows) sql += insert_sql(r, version >= 2);
    sql += "PRAGMA application_id = 1415730245; PRAGMA user_version = " + std::to_string(version) +
           ";";
    test::raw_sql(file, sql);
  }

  static std::vector<std::string> lines_of(const std::filesystem::path& file) {
    return test::lines_of(file);
  }
  static std::string join(const std::vector<std::string>& lines) { return test::join(lines); }
};

TEST_F(ContextLayoutTest, CheckRecordAcceptsEitherLayoutAndNamesBothLengthsOtherwise) {
  const auto& shipped = robot::Description::shipped();
  const RobotInfo base = robot_info(shipped);
  const RobotInfo cog = robot_info(shipped, {.cog_velocity = true});
  const std::size_t m = shipped.motor_count();
  ASSERT_EQ(base.context, m + 2);
  ASSERT_EQ(cog.context, m + 5);
  EXPECT_EQ(base_context(m), m + 2);
  EXPECT_EQ(cog_context(m), m + 5);
  auto plausible = [&](std::size_t context) {
    Record r;
    r.touch.assign(base.sensors, 0.0f);
    r.touch[3] = 0.5f;
    r.context.assign(context, 0.0);
    r.shown.assign(m, 0.0);
    r.stored = r.shown;
    r.prediction_before = r.shown;
    return r;
  };
  const RobotInfo bare = [&] {  // a tool without the description: lengths and finiteness only
    RobotInfo r = base;
    r.limits.reset();
    return r;
  }();
  for (const RobotInfo* robot : {&base, &cog, &bare}) {
    // Either layout, whichever the robot's own context is.
    for (std::size_t n : {m + 2, m + 5}) {
      auto r = plausible(n);
      EXPECT_FALSE(check_record(r, *robot)) << n << ": " << *check_record(r, *robot);
      EXPECT_FALSE(check_teaching(r.touch, r.context, r.shown, *robot)) << n;
    }
    auto moving = plausible(m + 5);
    moving.context[m] = 0.1;  // tilt
    moving.context[m + 2] = 0.5;
    moving.context[m + 3] = -kMaxCogSpeed;  // at the bound
    moving.context[m + 4] = 9.99;
    EXPECT_FALSE(check_record(moving, *robot));
    // Any other length is refused, naming both.
    for (std::size_t n : {std::size_t{0}, m, m + 1, m + 3, m + 4, m + 6, m + 10}) {
      auto r = plausible(n);
      const auto why = check_record(r, *robot);
      ASSERT_TRUE(why) << n;
      EXPECT_EQ(*why, "field 'context': " + std::to_string(n) + " values, expected " +
                          std::to_string(m + 2) + " (the joints and the tilt) or " +
                          std::to_string(m + 5) + " (the joints, the tilt and the CoG velocity)");
      EXPECT_EQ(check_teaching(r.touch, r.context, r.shown, *robot), why);
    }
    auto nan = plausible(m + 5);
    nan.context[m + 4] = std::nan("");
    EXPECT_NE(check_record(nan, *robot)
                  .value_or("")
                  .find("field 'context[" + std::to_string(m + 4) + "]': NaN"),
              std::string::npos);
  }
  // With limits: each CoG velocity value at most kMaxCogSpeed, named with its index and bound.
  for (const RobotInfo* robot : {&base, &cog}) {
    auto fast = plausible(m + 5);
    fast.context[m + 3] = -12.5;
    EXPECT_EQ(
        check_record(fast, *robot).value_or(""),
        "field 'context[" + std::to_string(m + 3) + "]' (CoG velocity): -12.5 m/s, more than 10");
    auto tilted = plausible(m + 5);
    tilted.context[m + 1] = 4.0;
    EXPECT_NE(check_record(tilted, *robot).value_or("").find("more than pi"), std::string::npos);
  }
  auto fast = plausible(m + 5);
  fast.context[m + 3] = -12.5;
  EXPECT_FALSE(check_record(fast, bare)) << "without limits: lengths and finiteness only";
}

// ---- the database ----

// A schema-2 file taught without the CoG velocity (meta.context = 24), opened by an interpreter
// without the option and by one with it: either migrates it to schema 3, and reads every example
// as it was stored, 24 values; fit_context gives the CoG interpreter its 27.
TEST_F(ContextLayoutTest, ASchemaTwoFileOpensWithAndWithoutTheCogVelocity) {
  std::vector<Record> rows;
  for (std::uint64_t k = 1; k <= 4; ++k) rows.push_back(awkward(m3neony(), k));
  rows[1].state = ExampleState::kDisabled;
  for (const RobotInfo& robot : {m3neony(), with_cog(m3neony())}) {
    const auto file = dir_ / ("v2-" + std::to_string(robot.context) + ".sqlite");
    write_old(file, 2, 24, rows);
    // Example 4 deleted, as a schema-2 build's remove() left it.
    test::raw_sql(file,
                  "DELETE FROM examples WHERE id = 4; "
                  "INSERT INTO deleted VALUES (4, 99, 'anna', 1700000009.0)");
    EXPECT_EQ(versions(file), std::make_tuple(2, 2, 24));
    {
      auto db = open_ok(file, robot);
      ASSERT_TRUE(db);
      EXPECT_EQ(db->robot().context, robot.context);
      auto all = db->all();
      ASSERT_TRUE(all) << all.error().message;
      ASSERT_EQ(all->size(), 3u);
      for (std::size_t i = 0; i < 3; ++i) {
        EXPECT_EQ((*all)[i].id, i + 1);
        EXPECT_TRUE(same_record((*all)[i], rows[i])) << robot.context << " row " << i + 1;
        EXPECT_EQ((*all)[i].state, rows[i].state);
        const auto fitted = fit_context((*all)[i].context, robot.motors, robot.context == 27);
        ASSERT_EQ(fitted.size(), robot.context);
        EXPECT_TRUE(
            same_bits(std::vector<double>(fitted.begin(), fitted.begin() + 24), rows[i].context));
        for (std::size_t c = 24; c < fitted.size(); ++c) EXPECT_EQ(fitted[c], 0.0);
      }
      EXPECT_EQ(db->tombstones().value().at(0).id, 4u);
      // New examples of the opened layout continue after the old ids (and the tombstone).
      auto r = make_record(robot, 5);
      EXPECT_EQ(db->insert(r).value(), 5u);
      EXPECT_TRUE(db->integrity_check()) << db->integrity_check().error().message;
    }
    EXPECT_EQ(versions(file), std::make_tuple(3, 3, 24)) << robot.context;
    EXPECT_EQ(test::raw_integrity(file), "ok");
    // And opens again, either way, as a schema-3 file.
    for (const RobotInfo& again : {m3neony(), with_cog(m3neony())}) {
      auto db = open_ok(file, again);
      ASSERT_TRUE(db);
      auto all = db->all().value();
      ASSERT_EQ(all.size(), 4u);
      EXPECT_EQ(all[3].context.size(), robot.context);
    }
  }
}

// A schema-2 file made with the CoG velocity (meta.context = 27, every row of that layout): its
// rows stay as they are, meta.context becomes the base length.
TEST_F(ContextLayoutTest, ASchemaTwoCogFileKeepsItsRowsAndBecomesSchemaThree) {
  std::vector<Record> rows;
  for (std::uint64_t k = 1; k <= 3; ++k) rows.push_back(awkward(with_cog(m3neony()), k));
  for (const RobotInfo& robot : {m3neony(), with_cog(m3neony())}) {
    const auto file = dir_ / ("v2cog-" + std::to_string(robot.context) + ".sqlite");
    write_old(file, 2, 27, rows);
    {
      auto db = open_ok(file, robot);
      ASSERT_TRUE(db);
      auto all = db->all();
      ASSERT_TRUE(all) << all.error().message;
      ASSERT_EQ(all->size(), 3u);
      for (std::size_t i = 0; i < 3; ++i) {
        EXPECT_TRUE(same_record((*all)[i], rows[i])) << "row " << i + 1;
        EXPECT_EQ((*all)[i].context.size(), 27u);
      }
    }
    EXPECT_EQ(versions(file), std::make_tuple(3, 3, 24));
    EXPECT_EQ(test::raw_integrity(file), "ok");
  }
}

// A schema-1 file migrates to schema 3 in one transaction: when its last step refuses (a row
// whose context is not of the length schema 1 gave every row: damage, which schema 3 would read
// as the other layout), the steps before it are undone too, and the file holds what it held.
TEST_F(ContextLayoutTest, AFailedMigrationLeavesTheOldFileAsItWas) {
  std::vector<Record> rows = {awkward(with_cog(m3neony()), 1), awkward(m3neony(), 2),
                              awkward(with_cog(m3neony()), 3)};
  write_old(db_file(), 1, 27, rows);  // row 2 is 24 values in a file of 27: damaged
  const std::string before = contents(db_file());
  for (const RobotInfo& robot : {m3neony(), with_cog(m3neony())}) {
    auto refused = Database::open(db_file(), robot);
    ASSERT_FALSE(refused);
    EXPECT_EQ(
        refused.error().message,
        db_file().string() +
            ": example 2 is damaged: field 'context' is 192 bytes, expected 216 (27 "
            "float64) in a schema-1 file; not migrated to schema 3 (the file is left at schema "
            "1)");
    EXPECT_EQ(versions(db_file()), std::make_tuple(1, 1, 27));
    EXPECT_EQ(contents(db_file()), before) << "schema 1 -> 2 was not undone";
    EXPECT_EQ(test::raw_integrity(db_file()), "ok");
  }
  // Repaired (the damaged row removed by hand), it migrates whole.
  test::raw_sql(db_file(), "DELETE FROM examples WHERE id = 2");
  auto db = open_ok(db_file(), m3neony());
  ASSERT_TRUE(db);
  auto all = db->all().value();
  ASSERT_EQ(all.size(), 2u);
  EXPECT_TRUE(same_record(all[0], rows[0]));
  EXPECT_TRUE(same_record(all[1], rows[2]));
  EXPECT_EQ(all[1].state, ExampleState::kActive);
  EXPECT_EQ(versions(db_file()), std::make_tuple(3, 3, 24));
}

// Examples of both layouts in one file, taught by a CoG interpreter and by one without: each
// reads back as it was stored, bit for bit, whichever way the file is opened; and so through an
// export and an import.
TEST_F(ContextLayoutTest, RowsOfBothLayoutsRoundTripBitForBit) {
  std::vector<Record> taught;
  {
    auto cog = open_ok(db_file(), with_cog(m3neony()));
    ASSERT_TRUE(cog);
    for (std::uint64_t k = 1; k <= 2; ++k) {
      taught.push_back(awkward(with_cog(m3neony()), k));
      ASSERT_TRUE(cog->insert(taught.back()));
    }
  }
  {
    auto base = open_ok(db_file(), m3neony());
    ASSERT_TRUE(base);
    for (std::uint64_t k = 3; k <= 4; ++k) {
      taught.push_back(awkward(m3neony(), k));
      ASSERT_TRUE(base->insert(taught.back()));
    }
  }
  {
    auto cog = open_ok(db_file(), with_cog(m3neony()));
    taught.push_back(awkward(with_cog(m3neony()), 5));
    ASSERT_TRUE(cog->insert(taught.back()));
  }
  EXPECT_EQ(versions(db_file()), std::make_tuple(3, 3, 24));
  const auto export_file = dir_ / "both.jsonl";
  for (const RobotInfo& robot : {m3neony(), with_cog(m3neony())}) {
    auto db = open_ok(db_file(), robot);
    ASSERT_TRUE(db);
    auto all = db->all().value();
    ASSERT_EQ(all.size(), taught.size());
    for (std::size_t i = 0; i < all.size(); ++i) {
      EXPECT_EQ(all[i].id, i + 1);
      EXPECT_TRUE(same_record(all[i], taught[i])) << robot.context << " example " << i + 1;
    }
    EXPECT_TRUE(db->integrity_check());
    ASSERT_TRUE(db->export_file(export_file));
  }
  const auto lines = lines_of(export_file);
  ASSERT_EQ(lines.size(), 6u);
  const auto header = nlohmann::json::parse(lines[0]);
  EXPECT_EQ(header["version"], 3);
  EXPECT_EQ(header["robot"]["context"], 24) << "the base length";
  const std::size_t sizes[] = {27, 27, 24, 24, 27};
  for (std::size_t i = 0; i < 5; ++i) {
    EXPECT_EQ(nlohmann::json::parse(lines[i + 1])["context"].size(), sizes[i]);
  }
  for (const RobotInfo& robot : {m3neony(), with_cog(m3neony())}) {
    auto target = open_ok(dir_ / ("target-" + std::to_string(robot.context) + ".sqlite"), robot);
    ASSERT_TRUE(target);
    ASSERT_EQ(target->import_file(export_file).value(), 5u);
    auto all = target->all().value();
    ASSERT_EQ(all.size(), 5u);
    for (std::size_t i = 0; i < 5; ++i) {
      EXPECT_TRUE(same_record(all[i], taught[i])) << robot.context << " example " << i + 1;
      EXPECT_EQ(all[i].original_id, i + 1);
    }
  }
}

// What a CoG interpreter taught reads back, in a process without the option, with its own 27
// values; fit_context makes them the 24 that process uses.
TEST_F(ContextLayoutTest, ACogExampleReadWithoutTheCogVelocityKeepsItsOwnLength) {
  const Record taught = awkward(with_cog(m3neony()), 1);
  {
    auto db = open_ok(db_file(), with_cog(m3neony()));
    ASSERT_TRUE(db);
    Record r = taught;
    ASSERT_EQ(db->insert(r).value(), 1u);
  }
  auto db = open_ok(db_file(), m3neony());
  ASSERT_TRUE(db);
  auto all = db->all().value();
  ASSERT_EQ(all.size(), 1u);
  EXPECT_TRUE(same_record(all[0], taught));
  ASSERT_EQ(all[0].context.size(), 27u);
  EXPECT_TRUE(same_bits(fit_context(all[0].context, 22, false),
                        std::vector<double>(taught.context.begin(), taught.context.begin() + 24)));
  EXPECT_TRUE(same_bits(fit_context(all[0].context, 22, true), taught.context));
  // One row read alone (set_state returns it) is as stored too.
  auto one = db->set_state(1, ExampleState::kDisabled).value();
  ASSERT_TRUE(one);
  EXPECT_TRUE(same_bits(one->context, taught.context));
}

TEST_F(ContextLayoutTest, InsertTakesTheOpenedLayoutAndRefusesOtherLengths) {
  struct Case {
    RobotInfo robot;
    std::size_t context;
    std::string message;
  };
  const std::string both =
      " values, expected 24 (the joints and the tilt) or 27 (the joints, the tilt and the CoG "
      "velocity)";
  const Case cases[] = {
      {m3neony(), 27,
       "field 'context': 27 values, expected 24 (the database is open without the CoG velocity)"},
      {with_cog(m3neony()), 24,
       "field 'context': 24 values, expected 27 (the database is open with the CoG velocity)"},
      {m3neony(), 25, "field 'context': 25" + both},
      {with_cog(m3neony()), 26, "field 'context': 26" + both},
      {with_cog(m3neony()), 28, "field 'context': 28" + both},
      {m3neony(), 22, "field 'context': 22" + both},
  };
  for (const auto& c : cases) {
    auto db = open_ok(db_file(), c.robot);
    ASSERT_TRUE(db);
    RobotInfo as = c.robot;
    as.context = c.context;
    Record r = make_record(as, 1);
    auto id = db->insert(r);
    ASSERT_FALSE(id) << c.message;
    EXPECT_EQ(id.error().message, db_file().string() + ": example not inserted: " + c.message);
    EXPECT_EQ(r.id, 0u);
    EXPECT_EQ(db->count().value(), 0u);
  }
}

TEST_F(ContextLayoutTest, ADamagedContextRowNamesBothLengths) {
  {
    auto db = open_ok(db_file(), m3neony());
    ASSERT_TRUE(db);
    auto r = make_record(m3neony(), 1);
    ASSERT_TRUE(db->insert(r));
  }
  test::raw_sql(db_file(), "UPDATE examples SET context = zeroblob(200) WHERE id = 1");
  auto db = open_ok(db_file(), with_cog(m3neony()));
  ASSERT_TRUE(db);
  auto all = db->all();
  ASSERT_FALSE(all);
  EXPECT_EQ(all.error().message,
            db_file().string() +
                ": example 1 is damaged: field 'context' is 200 bytes, expected 192 (24 "
                "float64) or 216 (27 float64)");
  // A schema-3 meta table keeps the base length; another is damage, not a CoG file.
  test::raw_sql(db_file(), "UPDATE meta SET context = 27");
  auto refused = Database::open(db_file(), with_cog(m3neony()));
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().message,
            db_file().string() +
                ": damaged: the meta table says context 27, schema 3 keeps the "
                "base length there (24 for 22 motors)");
}

// Another robot is refused as before, whichever layout either side has; a robot whose context is
// neither layout is refused before the file is looked at.
TEST_F(ContextLayoutTest, AnotherRobotIsRefusedAsBeforeAndAContextOfNeitherLayoutToo) {
  write_old(db_file(), 2, 27, {awkward(with_cog(m3neony()), 1)});
  const std::string before = contents(db_file());
  RobotInfo other = test::small_robot();
  for (const RobotInfo& robot : {other, with_cog(other)}) {
    auto refused = Database::open(db_file(), robot);
    ASSERT_FALSE(refused);
    EXPECT_NE(refused.error().message.find(
                  ": made for robot 'm3neony' with 22 motors, 90 sensors and context 27 "
                  "(fingerprint 0123456789abcdef), this robot 'x' has 12 motors, 40 sensors and "
                  "context " +
                  std::to_string(robot.context)),
              std::string::npos)
        << refused.error().message;
    EXPECT_NE(refused.error().message.find("(differs in fingerprint, motors, sensors, context)"),
              std::string::npos)
        << refused.error().message;
  }
  auto twin = with_cog(m3neony());
  twin.fingerprint ^= 1;
  auto refused = Database::open(db_file(), twin);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("(differs in fingerprint)"), std::string::npos)
      << refused.error().message;
  EXPECT_EQ(contents(db_file()), before);
  EXPECT_EQ(versions(db_file()), std::make_tuple(2, 2, 27));

  for (std::size_t n : {23u, 25u, 26u, 28u}) {
    RobotInfo odd = m3neony();
    odd.context = n;
    auto bad = Database::open(db_file(), odd);
    ASSERT_FALSE(bad);
    EXPECT_EQ(bad.error().message,
              db_file().string() + ": the robot's context of " + std::to_string(n) +
                  " values is neither 24 (the joints and the tilt) nor 27 (with the CoG velocity) "
                  "for 22 motors");
    EXPECT_FALSE(std::filesystem::exists(dir_ / ("new-" + std::to_string(n) + ".sqlite")));
    EXPECT_FALSE(Database::open(dir_ / ("new-" + std::to_string(n) + ".sqlite"), odd));
    EXPECT_FALSE(std::filesystem::exists(dir_ / ("new-" + std::to_string(n) + ".sqlite")));
  }
  EXPECT_EQ(contents(db_file()), before);
}

// ---- the interchange file ----

// An export of an older build: version 2 (or 1), its header's context either layout's length and
// every example of that length. It imports, whichever layout the database is opened with, and
// its examples keep their length; the version-3 rules are checked too.
TEST_F(ContextLayoutTest, ImportReadsOlderExportsOfEitherLayoutAndChecksTheNewRules) {
  const auto file = dir_ / "old.jsonl";
  std::vector<Record> taught;
  {
    auto source = open_ok(dir_ / "source.sqlite", with_cog(m3neony()));
    ASSERT_TRUE(source);
    for (std::uint64_t k = 1; k <= 3; ++k) {
      taught.push_back(awkward(with_cog(m3neony()), k));
      ASSERT_TRUE(source->insert(taught.back()));
    }
    ASSERT_TRUE(source->export_file(file));
  }
  const auto v3 = lines_of(file);
  ASSERT_EQ(v3.size(), 4u);
  auto with_header = [](std::vector<std::string> lines,
                        const std::function<void(nlohmann::json&)>& f) {
    auto h = nlohmann::json::parse(lines[0]);
    f(h);
    lines[0] = h.dump();
    return lines;
  };
  auto with_line = [](std::vector<std::string> lines, std::size_t i,
                      const std::function<void(nlohmann::json&)>& f) {
    auto j = nlohmann::json::parse(lines[i]);
    f(j);
    lines[i] = j.dump();
    return lines;
  };
  // What a schema-2 build with the CoG velocity exported: version 2, context 27.
  const auto v2_cog = with_header(v3, [](auto& h) {
    h["version"] = 2;
    h["robot"]["context"] = 27;
  });
  auto v1_cog = with_header(v2_cog, [](auto& h) { h["version"] = 1; });
  for (std::size_t i = 1; i < v1_cog.size(); ++i) {
    v1_cog = with_line(v1_cog, i, [](auto& j) { j.erase("state"); });
  }
  for (const auto& lines : {v2_cog, v1_cog}) {
    for (const RobotInfo& robot : {m3neony(), with_cog(m3neony())}) {
      const auto target = dir_ / ("t-" + std::to_string(robot.context) + ".sqlite");
      std::filesystem::remove(target);
      auto db = open_ok(target, robot);
      ASSERT_TRUE(db);
      test::write_text(file, join(lines));
      auto n = db->import_file(file);
      ASSERT_TRUE(n) << n.error().message;
      EXPECT_EQ(*n, 3u);
      auto all = db->all().value();
      ASSERT_EQ(all.size(), 3u);
      for (std::size_t i = 0; i < 3; ++i) EXPECT_TRUE(same_record(all[i], taught[i]));
    }
  }
  const std::pair<std::vector<std::string>, std::string> refused[] = {
      // Version 2: every example of the header's length.
      {with_line(v2_cog, 2,
                 [](auto& j) {
                   j["context"].erase(26);
                   j["context"].erase(25);
                   j["context"].erase(24);
                 }),
       ":3: field 'context': has 24 values, expected 27 (one per context component)"},
      // The header's context of neither layout: another robot.
      {with_header(v2_cog, [](auto& h) { h["robot"]["context"] = 25; }),
       ":1: field 'robot': made for robot 'm3neony' with 22 motors, 90 sensors and context 25"},
      // Version 3: the header has the base length, each example either layout.
      {with_header(v3, [](auto& h) { h["robot"]["context"] = 27; }),
       ":1: field 'robot.context': 27, not the base context length 24 (the joints and the tilt) "
       "of a version-3 file"},
      {with_line(v3, 2,
                 [](auto& j) {
                   j["context"].erase(26);
                   j["context"].erase(25);
                 }),
       ":3: field 'context': 25 values, expected 24 (the joints and the tilt) or 27 (the joints, "
       "the tilt and the CoG velocity)"},
      {with_line(v3, 3, [](auto& j) { j["context"][24] = -11.0; }),
       ":4: field 'context[24]' (CoG velocity): -11 m/s, more than 10"},
      {with_line(v3, 1, [](auto& j) { j["context"] = 5; }),
       ":2: field 'context': must be an array, not 5"},
  };
  // Limits, so the CoG velocity's bound is checked (m3neony() here has none).
  RobotInfo limited = m3neony();
  limited.limits = Limits{};
  limited.limits->lower.assign(22, -10.0);
  limited.limits->upper.assign(22, 10.0);
  limited.limits->touch_max = 2.0;  // make_record's touches reach 1.3
  auto target = open_ok(dir_ / "refusing.sqlite", limited);
  ASSERT_TRUE(target);
  for (const auto& [lines, expect] : refused) {
    test::write_text(file, join(lines));
    auto n = target->import_file(file);
    ASSERT_FALSE(n) << expect;
    EXPECT_NE(n.error().message.find(file.string() + expect), std::string::npos)
        << "want '" << expect << "', got: " << n.error().message;
  }
  EXPECT_EQ(target->count().value(), 0u);
  test::write_text(file, join(v3));
  EXPECT_EQ(target->import_file(file).value(), 3u);
}

}  // namespace
}  // namespace tbt::examples

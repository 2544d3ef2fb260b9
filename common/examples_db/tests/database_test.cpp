// The examples database: round trips, refusals, the interchange file, concurrent processes and
// the cost of a durable insert.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>

#include "test_support.hpp"

namespace tbt::examples {
namespace {

using test::expect_same_content;
using test::m3neony;
using test::make_record;
using test::small_robot;

class DatabaseTest : public test::ScratchDir {
 protected:
  std::filesystem::path db_file() const { return dir_ / "examples.sqlite"; }

  std::unique_ptr<Database> open_ok(const std::filesystem::path& file,
                                    const RobotInfo& robot = m3neony()) {
    auto db = Database::open(file, robot);
    EXPECT_TRUE(db.has_value()) << (db ? "" : db.error().message);
    return db ? std::move(*db) : nullptr;
  }

  // Fills a database with n examples (k = 1..n) and exports it; returns the file's lines.
  std::vector<std::string> export_lines(const std::filesystem::path& out, std::size_t n,
                                        const RobotInfo& robot = m3neony()) {
    auto db = open_ok(dir_ / "source.sqlite", robot);
    for (std::size_t k = 1; k <= n; ++k) {
      auto r = make_record(robot, k);
      EXPECT_TRUE(db->insert(r).has_value());
    }
    auto done = db->export_file(out);
    EXPECT_TRUE(done.has_value()) << (done ? "" : done.error().message);
    return test::lines_of(out);
  }

  static std::string join(const std::vector<std::string>& lines) { return test::join(lines); }
};

TEST_F(DatabaseTest, RoundTripsEveryField) {
  auto db = open_ok(db_file());
  ASSERT_TRUE(db);
  EXPECT_EQ(db->path(), db_file());
  EXPECT_EQ(db->robot().fingerprint, m3neony().fingerprint);
  std::vector<Record> in;
  for (std::uint64_t k = 1; k <= 5; ++k) in.push_back(make_record(m3neony(), k));
  in[3].original_id = 77;  // stored as given
  in[4].touch.assign(in[4].touch.size(), 0.0f);
  in[4].touch[5] = std::numeric_limits<float>::denorm_min();
  in[4].shown[0] = -0.0;
  in[4].user.clear();
  for (std::uint64_t k = 1; k <= 5; ++k) {
    auto id = db->insert(in[k - 1]);
    ASSERT_TRUE(id.has_value()) << id.error().message;
    EXPECT_EQ(*id, k);
    EXPECT_EQ(in[k - 1].id, k);  // assigned into the record too
  }
  auto out = db->all();
  ASSERT_TRUE(out.has_value()) << out.error().message;
  ASSERT_EQ(out->size(), 5u);
  for (std::size_t i = 0; i < 5; ++i) {
    EXPECT_EQ((*out)[i].id, i + 1);
    expect_same_content((*out)[i], in[i]);
  }
  EXPECT_EQ((*out)[0].original_id, 0u);
  EXPECT_EQ((*out)[3].original_id, 77u);
  EXPECT_TRUE(std::signbit((*out)[4].shown[0]));
  EXPECT_EQ(db->count().value(), 5u);
  EXPECT_TRUE(db->integrity_check().has_value());
}

TEST_F(DatabaseTest, IdsIncreaseAndAreNeverReusedAcrossReopens) {
  {
    auto db = open_ok(db_file());
    for (std::uint64_t k = 1; k <= 5; ++k) {
      auto r = make_record(m3neony(), k);
      EXPECT_EQ(db->insert(r).value(), k);
    }
  }
  {
    auto db = open_ok(db_file());
    ASSERT_TRUE(db);
    EXPECT_EQ(db->count().value(), 5u);
    for (std::uint64_t k = 6; k <= 8; ++k) {
      auto r = make_record(m3neony(), k);
      EXPECT_EQ(db->insert(r).value(), k);
    }
    auto all = db->all().value();
    ASSERT_EQ(all.size(), 8u);
    for (std::uint64_t k = 1; k <= 8; ++k) {
      EXPECT_EQ(all[k - 1].id, k);
      expect_same_content(all[k - 1], make_record(m3neony(), k));
    }
  }
  // Even if someone deletes the newest rows behind our back, their ids are not handed out again.
  test::raw_sql(db_file(), "DELETE FROM examples WHERE id >= 7");
  auto db = open_ok(db_file());
  auto r = make_record(m3neony(), 9);
  EXPECT_EQ(db->insert(r).value(), 9u);
}

TEST_F(DatabaseTest, RefusesAnotherRobotNamingWhatDiffers) {
  {
    auto db = open_ok(db_file(), small_robot());
    auto r = make_record(small_robot(), 1);
    ASSERT_TRUE(db->insert(r).has_value());
  }
  auto refused = Database::open(db_file(), m3neony());
  ASSERT_FALSE(refused.has_value());
  const std::string& m = refused.error().message;
  EXPECT_NE(m.find(db_file().string() + ": made for robot 'x' with 12 motors, 40 sensors"),
            std::string::npos)
      << m;
  EXPECT_NE(m.find("fedcba9876543210"), std::string::npos) << m;
  EXPECT_NE(m.find("this robot 'm3neony' has 22 motors, 90 sensors and context 24"),
            std::string::npos)
      << m;
  EXPECT_NE(m.find("0123456789abcdef"), std::string::npos) << m;
  EXPECT_NE(m.find("differs in fingerprint, motors, sensors, context"), std::string::npos) << m;

  // Same shape, other fingerprint: still another robot.
  auto twin = small_robot();
  twin.fingerprint ^= 1;
  auto refused_twin = Database::open(db_file(), twin);
  ASSERT_FALSE(refused_twin.has_value());
  EXPECT_NE(refused_twin.error().message.find("(differs in fingerprint)"), std::string::npos)
      << refused_twin.error().message;

  // Refusing changed nothing; the name alone is informative and does not matter.
  auto renamed = small_robot();
  renamed.name = "x-renamed";
  auto db = open_ok(db_file(), renamed);
  ASSERT_TRUE(db);
  EXPECT_EQ(db->count().value(), 1u);
}

TEST_F(DatabaseTest, RefusesNewerSchemaAndLeavesItUnchanged) {
  { auto db = open_ok(db_file()); }
  test::raw_sql(db_file(), "PRAGMA user_version = 4");
  for (const RobotInfo& robot : {m3neony(), test::with_cog(m3neony())}) {
    auto refused = Database::open(db_file(), robot);
    ASSERT_FALSE(refused.has_value());
    const std::string& m = refused.error().message;
    EXPECT_NE(m.find(db_file().string()), std::string::npos) << m;
    EXPECT_NE(m.find("schema version 4 is newer than this build's (3)"), std::string::npos) << m;
  }
  test::raw_sql(db_file(), "PRAGMA user_version = 3");
  EXPECT_TRUE(Database::open(db_file(), m3neony()).has_value());
}

TEST_F(DatabaseTest, RefusesFilesThatAreNotExamplesDatabases) {
  const auto text = dir_ / "notes.txt";
  const std::string content(5000, 'x');
  test::write_text(text, content);
  auto refused = Database::open(text, m3neony());
  ASSERT_FALSE(refused.has_value());
  EXPECT_NE(refused.error().message.find(text.string() + ": not a TbT examples database (not an "
                                                         "SQLite file"),
            std::string::npos)
      << refused.error().message;
  EXPECT_EQ(test::read_text(text), content);

  // Another application's SQLite file: refused, and not given our tables.
  const auto other = dir_ / "other.sqlite";
  test::raw_sql(other, "CREATE TABLE songs (title TEXT)");
  auto refused_other = Database::open(other, m3neony());
  ASSERT_FALSE(refused_other.has_value());
  EXPECT_NE(refused_other.error().message.find("another application"), std::string::npos)
      << refused_other.error().message;
  test::raw_sql(other, "SELECT title FROM songs");  // still there
  sqlite3* raw = nullptr;
  ASSERT_EQ(sqlite3_open(other.c_str(), &raw), SQLITE_OK);
  EXPECT_NE(sqlite3_exec(raw, "SELECT * FROM examples", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(raw);

  // Ours, but with a table gone.
  { auto db = open_ok(db_file()); }
  test::raw_sql(db_file(), "DROP TABLE examples");
  auto refused_damaged = Database::open(db_file(), m3neony());
  ASSERT_FALSE(refused_damaged.has_value());
  EXPECT_NE(refused_damaged.error().message.find("no 'examples' table"), std::string::npos)
      << refused_damaged.error().message;

  // A directory that does not exist: named in the error.
  auto missing = Database::open(dir_ / "nope" / "examples.sqlite", m3neony());
  ASSERT_FALSE(missing.has_value());
  EXPECT_NE(missing.error().message.find("nope"), std::string::npos) << missing.error().message;
}

TEST_F(DatabaseTest, RefusesBadRecordsAndWritesNothing) {
  auto db = open_ok(db_file());
  ASSERT_TRUE(db);
  struct Case {
    const char* what;
    void (*spoil)(Record&);
    const char* message;
  };
  const Case cases[] = {
      {"short touch", [](Record& r) { r.touch.pop_back(); },
       "field 'touch': 89 values, expected 90 (one per sensor)"},
      {"long context", [](Record& r) { r.context.push_back(0); }, "field 'context': 25 values"},
      {"short shown", [](Record& r) { r.shown.clear(); }, "field 'shown': 0 values, expected 22"},
      {"long stored", [](Record& r) { r.stored.push_back(1); }, "field 'stored': 23 values"},
      {"short prediction", [](Record& r) { r.prediction_before.pop_back(); },
       "field 'prediction_before': 21 values"},
      {"NaN touch", [](Record& r) { r.touch[3] = std::nanf(""); }, "field 'touch[3]': NaN, not finite"},
      {"inf shown", [](Record& r) { r.shown[0] = HUGE_VAL; }, "field 'shown[0]': inf, not finite"},
      {"NaN context", [](Record& r) { r.context[1] = std::nan(""); },
       "field 'context[1]': NaN, not finite"},
      {"NaN time", [](Record& r) { r.time = std::nan(""); }, "field 'time': not finite"},
      {"keyframe", [](Record& r) { r.keyframe = -2; }, "field 'keyframe'"},
      {"bad UTF-8", [](Record& r) { r.user = "\xff\xfe"; }, "field 'user': not valid UTF-8"},
  };
  for (const auto& c : cases) {
    auto r = make_record(m3neony(), 1);
    c.spoil(r);
    auto id = db->insert(r);
    ASSERT_FALSE(id.has_value()) << c.what;
    EXPECT_NE(id.error().message.find(db_file().string() + ": example not inserted: "),
              std::string::npos)
        << id.error().message;
    EXPECT_NE(id.error().message.find(c.message), std::string::npos)
        << c.what << ": " << id.error().message;
    EXPECT_EQ(r.id, 0u) << c.what;
  }
  EXPECT_EQ(db->count().value(), 0u);
  auto good = make_record(m3neony(), 1);
  EXPECT_EQ(db->insert(good).value(), 1u);  // refusals used up no id
}

TEST_F(DatabaseTest, DamagedRowIsAnErrorNamingItsId) {
  {
    auto db = open_ok(db_file());
    for (std::uint64_t k = 1; k <= 3; ++k) {
      auto r = make_record(m3neony(), k);
      ASSERT_TRUE(db->insert(r).has_value());
    }
  }
  test::raw_sql(db_file(), "UPDATE examples SET touch = zeroblob(12) WHERE id = 2");
  {
    auto db = open_ok(db_file());
    auto all = db->all();
    ASSERT_FALSE(all.has_value());
    EXPECT_NE(all.error().message.find(
                  "example 2 is damaged: field 'touch' is 12 bytes, expected 360 (90 float32)"),
              std::string::npos)
        << all.error().message;
    EXPECT_FALSE(db->integrity_check().has_value());
  }
  // A NaN hidden in a BLOB of the right length (float64 all-ones bytes is a NaN).
  test::raw_sql(
      db_file(),
      "UPDATE examples SET touch = (SELECT touch FROM examples WHERE id = 1) WHERE id = 2;"
      "UPDATE examples SET shown = CAST(x'ffffffffffffffff' || substr(shown, 9) AS BLOB) "
      "WHERE id = 3");
  auto db = open_ok(db_file());
  auto all = db->all();
  ASSERT_FALSE(all.has_value());
  EXPECT_NE(all.error().message.find("example 3 is damaged: field 'shown[0]': NaN, not finite"),
            std::string::npos)
      << all.error().message;
  test::raw_sql(db_file(), "UPDATE examples SET user = x'00' WHERE id = 1");
  auto again = db->all();
  ASSERT_FALSE(again.has_value());
  EXPECT_NE(again.error().message.find("example 1 is damaged: field 'user' is not text"),
            std::string::npos)
      << again.error().message;
}

TEST_F(DatabaseTest, ExportThenImportIntoAFreshDatabaseRoundTrips) {
  const auto file = dir_ / "examples.jsonl";
  test::write_text(file, "an older export\n");  // replaced whole
  const auto lines = export_lines(file, 10);
  ASSERT_EQ(lines.size(), 11u);
  const auto header = nlohmann::json::parse(lines[0]);
  EXPECT_EQ(header["format"], "tbt-examples");
  EXPECT_EQ(header["version"], 3);
  EXPECT_EQ(header["robot"]["name"], "m3neony");
  EXPECT_EQ(header["robot"]["fingerprint"], "0123456789abcdef");
  EXPECT_EQ(header["robot"]["motors"], 22);
  EXPECT_EQ(header["robot"]["sensors"], 90);
  EXPECT_EQ(header["robot"]["context"], 24);
  EXPECT_TRUE(header["exported"].is_number_integer());
  EXPECT_EQ(header["count"], 10);
  const auto first = nlohmann::json::parse(lines[1]);
  for (const char* key : {"id", "episode", "user", "time", "touch", "context", "shown", "stored",
                          "prediction_before", "motion", "keyframe", "config", "state"}) {
    EXPECT_TRUE(first.contains(key)) << key;
  }
  EXPECT_EQ(first["touch"].size(), 90u);
  // Nothing but the export left in the directory (the temporary file was renamed).
  std::size_t entries = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir_)) {
    const auto n = e.path().filename().string();
    EXPECT_EQ(n.find(".tmp-"), std::string::npos) << n;
    ++entries;
  }
  EXPECT_GE(entries, 2u);

  auto fresh = open_ok(dir_ / "fresh.sqlite");
  auto pre = make_record(m3neony(), 100);
  ASSERT_TRUE(fresh->insert(pre).has_value());  // imported examples get new ids after it
  auto n = fresh->import_file(file);
  ASSERT_TRUE(n.has_value()) << n.error().message;
  EXPECT_EQ(*n, 10u);
  auto all = fresh->all().value();
  ASSERT_EQ(all.size(), 11u);
  for (std::uint64_t k = 1; k <= 10; ++k) {
    EXPECT_EQ(all[k].id, k + 1);
    EXPECT_EQ(all[k].original_id, k);
    expect_same_content(all[k], make_record(m3neony(), k));
  }
  // And back out again: the same examples, byte-identical lines apart from the ids.
  ASSERT_TRUE(fresh->export_file(dir_ / "again.jsonl").has_value());
  std::istringstream again(test::read_text(dir_ / "again.jsonl"));
  std::string line;
  std::getline(again, line);
  std::getline(again, line);  // example 100 taught here
  for (std::size_t k = 1; k <= 10; ++k) {
    ASSERT_TRUE(std::getline(again, line));
    auto a = nlohmann::json::parse(line);
    auto b = nlohmann::json::parse(lines[k]);
    a.erase("id");
    b.erase("id");
    EXPECT_EQ(a, b) << k;
  }
}

TEST_F(DatabaseTest, ImportWithOneBadLineAtLineSevenImportsNothing) {
  const auto good_file = dir_ / "good.jsonl";
  const auto lines = export_lines(good_file, 10);
  ASSERT_EQ(lines.size(), 11u);
  auto db = open_ok(db_file());
  ASSERT_TRUE(db);
  for (std::uint64_t k = 1; k <= 2; ++k) {
    auto r = make_record(m3neony(), 50 + k);
    ASSERT_TRUE(db->insert(r).has_value());
  }
  auto spoil = [&](const std::function<void(nlohmann::json&)>& f) {
    auto j = nlohmann::json::parse(lines[6]);  // line 7
    f(j);
    return j.dump();
  };
  struct Case {
    std::string line7;
    std::string expect;
  };
  const Case cases[] = {
      {spoil([](auto& j) { j["touch"].erase(j["touch"].size() - 1); }),
       ":7: field 'touch': has 89 values, expected 90 (one per sensor)"},
      {spoil([](auto& j) { j.erase("stored"); }), ":7: field 'stored': missing"},
      {spoil([](auto& j) { j["shown"][4] = nullptr; }),
       ":7: field 'shown[4]': must be a number, not null"},
      {spoil([](auto& j) { j["context"][0] = 1e300 * 1e300; }),
       ":7: field 'context[0]': must be a number, not null"},  // what a JSON writer makes of inf
      {spoil([](auto& j) { j["touch"][0] = 1e300; }),
       ":7: field 'touch[0]': must be a number a float can hold, not 1e+300"},  // no float holds it
      {spoil([](auto& j) { j["user"] = 5; }), ":7: field 'user': must be a string, not 5"},
      {spoil([](auto& j) { j["keyframe"] = 1.5; }),
       ":7: field 'keyframe': must be an integer >= -1, not 1.5"},
      {spoil([](auto& j) { j["id"] = 0; }), ":7: field 'id': must be an integer >= 1, not 0"},
      {spoil([](auto& j) { j["id"] = 3; }), ":7: field 'id': 3 repeats line 4"},
      {lines[6].substr(0, lines[6].size() / 2), ":7: malformed JSON"},
      {"{\"id\": NaN}", ":7: malformed JSON"},
      {"{\"id\": 1e999}", ":7: malformed JSON"},  // no double holds it: an error, no exception
      {"[1, 2]", ":7: must be an object, not an array"},
  };
  for (const auto& c : cases) {
    auto bad = lines;
    bad[6] = c.line7;
    const auto file = dir_ / "bad.jsonl";
    test::write_text(file, join(bad));
    auto n = db->import_file(file);
    ASSERT_FALSE(n.has_value()) << c.expect;
    EXPECT_NE(n.error().message.find(file.string() + c.expect), std::string::npos)
        << "want '" << c.expect << "', got: " << n.error().message;
    EXPECT_EQ(db->count().value(), 2u);
  }
  // Control: the unspoilt file imports.
  EXPECT_EQ(db->import_file(good_file).value(), 10u);
  EXPECT_EQ(db->count().value(), 12u);
}

TEST_F(DatabaseTest, ImportRefusesAnotherRobotsFile) {
  const auto file = dir_ / "x.jsonl";
  export_lines(file, 3, small_robot());
  auto db = open_ok(db_file());
  ASSERT_TRUE(db);
  auto n = db->import_file(file);
  ASSERT_FALSE(n.has_value());
  const std::string& m = n.error().message;
  EXPECT_NE(m.find(file.string() + ":1: field 'robot': made for robot 'x' with 12 motors"),
            std::string::npos)
      << m;
  EXPECT_NE(m.find("this robot 'm3neony' has 22 motors"), std::string::npos) << m;
  EXPECT_EQ(db->count().value(), 0u);
}

TEST_F(DatabaseTest, ImportRefusesUnknownFormatVersionAndTruncation) {
  const auto file = dir_ / "e.jsonl";
  const auto lines = export_lines(file, 3);
  auto db = open_ok(db_file());
  ASSERT_TRUE(db);
  auto with_header = [&](const std::function<void(nlohmann::json&)>& f) {
    auto copy = lines;
    auto h = nlohmann::json::parse(copy[0]);
    f(h);
    copy[0] = h.dump();
    return join(copy);
  };
  const std::pair<std::string, std::string> cases[] = {
      {with_header([](auto& h) { h["format"] = "csv"; }),
       ":1: field 'format': 'csv' is not 'tbt-examples'"},
      {with_header([](auto& h) { h["version"] = 4; }),
       ":1: field 'version': 4 is not a version this build reads (1 to 3; use a newer TbT)"},
      {with_header([](auto& h) { h["version"] = 0; }),
       ":1: field 'version': 0 is not a version this build reads (1 to 3)"},
      {with_header([](auto& h) { h["robot"].erase("sensors"); }),
       ":1: field 'robot.sensors': missing"},
      {with_header([](auto& h) { h["robot"]["fingerprint"] = "12"; }),
       ":1: field 'robot.fingerprint': '12' is not 16 hex digits"},
      {join({lines[0], lines[1], lines[2]}),
       ":3: the header announces 3 examples, the file holds 2"},
      {"", ":1: empty file"},
  };
  for (const auto& [text, expect] : cases) {
    test::write_text(file, text);
    auto n = db->import_file(file);
    ASSERT_FALSE(n.has_value()) << expect;
    EXPECT_NE(n.error().message.find(file.string() + expect), std::string::npos)
        << "want '" << expect << "', got: " << n.error().message;
  }
  EXPECT_EQ(db->count().value(), 0u);
  // Blank lines and CRLF line ends are tolerated; a file without "count" is accepted.
  auto h = nlohmann::json::parse(lines[0]);
  h.erase("count");
  test::write_text(file, h.dump() + "\r\n" + lines[1] + "\r\n\n" + lines[2] + "\n\n");
  EXPECT_EQ(db->import_file(file).value(), 2u);
  auto missing = db->import_file(dir_ / "absent.jsonl");
  ASSERT_FALSE(missing.has_value());
  EXPECT_NE(missing.error().message.find("absent.jsonl: cannot read"), std::string::npos);
}

TEST_F(DatabaseTest, DisabledAndDeletedExamplesAreDurableAndDeletedIdsStayDeleted) {
  {
    auto db = open_ok(db_file());
    ASSERT_TRUE(db);
    for (std::uint64_t k = 1; k <= 4; ++k) {
      auto r = make_record(m3neony(), k);
      ASSERT_EQ(db->insert(r).value(), k);
    }
    auto disabled = db->set_state(2, ExampleState::kDisabled);
    ASSERT_TRUE(disabled.has_value()) << disabled.error().message;
    ASSERT_TRUE(disabled->has_value());
    EXPECT_EQ((*disabled)->id, 2u);
    EXPECT_EQ((*disabled)->state, ExampleState::kDisabled);
    expect_same_content(**disabled, make_record(m3neony(), 2));
    auto gone = db->remove(3);
    ASSERT_TRUE(gone.has_value()) << gone.error().message;
    ASSERT_TRUE(gone->has_value());
    EXPECT_EQ((*gone)->id, 3u);
    EXPECT_EQ((*gone)->episode, make_record(m3neony(), 3).episode);
    EXPECT_EQ((*gone)->user, make_record(m3neony(), 3).user);
    auto newest = db->remove(4);  // the newest id: still never handed out again
    ASSERT_TRUE(newest.has_value() && newest->has_value());
  }
  // Reopened (as a restarted interpreter would): the states and the tombstones are on disk.
  auto db = open_ok(db_file());
  ASSERT_TRUE(db);
  auto all = db->all().value();
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[0].id, 1u);
  EXPECT_EQ(all[0].state, ExampleState::kActive);
  EXPECT_EQ(all[1].id, 2u);
  EXPECT_EQ(all[1].state, ExampleState::kDisabled);
  EXPECT_EQ(db->count().value(), 2u);
  auto tombstones = db->tombstones().value();
  ASSERT_EQ(tombstones.size(), 2u);
  EXPECT_EQ(tombstones[0].id, 3u);
  EXPECT_EQ(tombstones[1].id, 4u);
  EXPECT_GT(tombstones[0].time, 1.7e9);
  // A deleted example cannot come back, nor be deleted twice; unknown ids are nothing too.
  EXPECT_FALSE(db->set_state(3, ExampleState::kActive).value().has_value());
  EXPECT_FALSE(db->remove(3).value().has_value());
  EXPECT_FALSE(db->set_state(99, ExampleState::kDisabled).value().has_value());
  EXPECT_FALSE(db->remove(99).value().has_value());
  // Enabled again, and the next example gets a fresh id, not a deleted one.
  auto enabled = db->set_state(2, ExampleState::kActive).value();
  ASSERT_TRUE(enabled.has_value());
  EXPECT_EQ(enabled->state, ExampleState::kActive);
  auto r = make_record(m3neony(), 5);
  EXPECT_EQ(db->insert(r).value(), 5u);
  // A state outside the enumeration is refused, not stored.
  auto bad = make_record(m3neony(), 6);
  bad.state = static_cast<ExampleState>(7);
  auto refused = db->insert(bad);
  ASSERT_FALSE(refused.has_value());
  EXPECT_NE(refused.error().message.find("field 'state': 7"), std::string::npos)
      << refused.error().message;
  EXPECT_FALSE(db->set_state(1, static_cast<ExampleState>(7)).has_value());
  EXPECT_TRUE(db->integrity_check().has_value());
  EXPECT_EQ(test::raw_integrity(db_file()), "ok");
}

// A database written by an older build (schema 1: no state, no tombstones), made here with that
// schema's own SQL, is migrated by open() to schema 3: its examples are kept bit for bit and
// active.
TEST_F(DatabaseTest, MigratesASchemaOneFile) {
  const std::string v1 = R"sql(
    CREATE TABLE meta (
      singleton INTEGER PRIMARY KEY CHECK (singleton = 1),
      schema_version INTEGER NOT NULL, robot_name TEXT NOT NULL, fingerprint TEXT NOT NULL,
      motors INTEGER NOT NULL, sensors INTEGER NOT NULL, context INTEGER NOT NULL,
      created REAL NOT NULL);
    CREATE TABLE examples (
      id INTEGER PRIMARY KEY AUTOINCREMENT, episode INTEGER NOT NULL, user TEXT NOT NULL,
      time REAL NOT NULL, touch BLOB NOT NULL, context BLOB NOT NULL, shown BLOB NOT NULL,
      stored BLOB NOT NULL, prediction_before BLOB NOT NULL, motion TEXT NOT NULL,
      keyframe INTEGER NOT NULL, config TEXT NOT NULL, original_id INTEGER);
    INSERT INTO meta VALUES (1, 1, 'm3neony', '0123456789abcdef', 22, 90, 24, 1700000000.0);
    INSERT INTO examples VALUES (NULL, 7, 'anna', 1700000001.5, zeroblob(360), zeroblob(192),
      zeroblob(176), zeroblob(176), zeroblob(176), 'wave', 2, 'kernel=papers', NULL);
    INSERT INTO examples VALUES (NULL, 9, 'anna', 1700000002.5, zeroblob(360), zeroblob(192),
      zeroblob(176), zeroblob(176), zeroblob(176), '', -1, 'kernel=papers', 41);
    PRAGMA application_id = 1415730245;
    PRAGMA user_version = 1;
  )sql";
  test::raw_sql(db_file(), v1);
  // Another robot's old file is refused and left as it was (still schema 1).
  auto refused = Database::open(db_file(), small_robot());
  ASSERT_FALSE(refused.has_value());
  auto version = [&] {
    sqlite3* raw = nullptr;
    EXPECT_EQ(sqlite3_open(db_file().c_str(), &raw), SQLITE_OK);
    sqlite3_stmt* q = nullptr;
    sqlite3_prepare_v2(raw, "SELECT (SELECT user_version FROM pragma_user_version), "
                       "(SELECT schema_version FROM meta)", -1, &q, nullptr);
    std::pair<int, int> v{-1, -1};
    if (sqlite3_step(q) == SQLITE_ROW) v = {sqlite3_column_int(q, 0), sqlite3_column_int(q, 1)};
    sqlite3_finalize(q);
    sqlite3_close(raw);
    return v;
  };
  EXPECT_EQ(version(), std::make_pair(1, 1));
  {
    auto db = open_ok(db_file());
    ASSERT_TRUE(db);
    auto all = db->all().value();
    ASSERT_EQ(all.size(), 2u);
    EXPECT_EQ(all[0].episode, 7u);
    EXPECT_EQ(all[0].motion, "wave");
    EXPECT_EQ(all[0].keyframe, 2);
    EXPECT_EQ(all[0].touch, std::vector<float>(90, 0.0f));
    EXPECT_EQ(all[1].original_id, 41u);
    for (const auto& r : all) EXPECT_EQ(r.state, ExampleState::kActive);
    EXPECT_TRUE(db->tombstones().value().empty());
    // The migrated file takes the new operations and new examples after the old ids.
    ASSERT_TRUE(db->set_state(1, ExampleState::kDisabled).value().has_value());
    ASSERT_TRUE(db->remove(2).value().has_value());
    auto r = make_record(m3neony(), 3);
    EXPECT_EQ(db->insert(r).value(), 3u);
  }
  EXPECT_EQ(version(), std::make_pair(3, 3));
  EXPECT_EQ(test::raw_integrity(db_file()), "ok");
  auto db = open_ok(db_file());  // and opens again as a current file
  ASSERT_TRUE(db);
  auto all = db->all().value();
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[0].state, ExampleState::kDisabled);
  EXPECT_EQ(db->tombstones().value().at(0).id, 2u);
}

TEST_F(DatabaseTest, ExportWritesStatesLeavesDeletedOutAndImportKeepsThem) {
  const auto file = dir_ / "states.jsonl";
  {
    auto db = open_ok(dir_ / "source.sqlite");
    ASSERT_TRUE(db);
    for (std::uint64_t k = 1; k <= 4; ++k) {
      auto r = make_record(m3neony(), k);
      ASSERT_TRUE(db->insert(r).has_value());
    }
    ASSERT_TRUE(db->set_state(2, ExampleState::kDisabled).value().has_value());
    ASSERT_TRUE(db->remove(3).value().has_value());
    ASSERT_TRUE(db->export_file(file).has_value());
  }
  std::vector<std::string> lines;
  {
    std::istringstream in(test::read_text(file));
    for (std::string line; std::getline(in, line);) lines.push_back(line);
  }
  ASSERT_EQ(lines.size(), 4u);
  EXPECT_EQ(nlohmann::json::parse(lines[0])["count"], 3);
  std::vector<std::pair<std::uint64_t, std::string>> seen;
  for (std::size_t i = 1; i < lines.size(); ++i) {
    auto j = nlohmann::json::parse(lines[i]);
    seen.emplace_back(j["id"].get<std::uint64_t>(), j["state"].get<std::string>());
  }
  const std::vector<std::pair<std::uint64_t, std::string>> want = {
      {1, "active"}, {2, "disabled"}, {4, "active"}};
  EXPECT_EQ(seen, want) << "the deleted example 3 is not exported";

  auto fresh = open_ok(db_file());
  ASSERT_TRUE(fresh);
  ASSERT_EQ(fresh->import_file(file).value(), 3u);
  auto all = fresh->all().value();
  ASSERT_EQ(all.size(), 3u);
  EXPECT_EQ(all[0].state, ExampleState::kActive);
  EXPECT_EQ(all[1].state, ExampleState::kDisabled);
  EXPECT_EQ(all[1].original_id, 2u);
  expect_same_content(all[1], make_record(m3neony(), 2));
  EXPECT_EQ(all[2].state, ExampleState::kActive);

  // A version-1 file (no state) still imports, every example active.
  auto v1 = lines;
  auto h = nlohmann::json::parse(v1[0]);
  h["version"] = 1;
  v1[0] = h.dump();
  for (std::size_t i = 1; i < v1.size(); ++i) {
    auto j = nlohmann::json::parse(v1[i]);
    j.erase("state");
    v1[i] = j.dump();
  }
  test::write_text(file, join(v1));
  auto old_db = open_ok(dir_ / "old.sqlite");
  ASSERT_EQ(old_db->import_file(file).value(), 3u);
  const auto imported_v1 = old_db->all().value();
  for (const auto& r : imported_v1) EXPECT_EQ(r.state, ExampleState::kActive);

  // A file of version 2 or later with an unknown or missing state is refused whole, naming line
  // and field.
  auto with_line3 = [&](const std::function<void(nlohmann::json&)>& f) {
    auto copy = lines;
    auto j = nlohmann::json::parse(copy[3]);
    f(j);
    copy[3] = j.dump();
    return join(copy);
  };
  const std::pair<std::string, std::string> cases[] = {
      {with_line3([](auto& j) { j["state"] = "deleted"; }),
       ":4: field 'state': 'deleted' is not 'active' or 'disabled'"},
      {with_line3([](auto& j) { j["state"] = "zombie"; }),
       ":4: field 'state': 'zombie' is not 'active' or 'disabled'"},
      {with_line3([](auto& j) { j["state"] = 1; }), ":4: field 'state': must be a string, not 1"},
      {with_line3([](auto& j) { j.erase("state"); }), ":4: field 'state': missing"},
  };
  auto target = open_ok(dir_ / "target.sqlite");
  for (const auto& [text, expect] : cases) {
    test::write_text(file, text);
    auto n = target->import_file(file);
    ASSERT_FALSE(n.has_value()) << expect;
    EXPECT_NE(n.error().message.find(file.string() + expect), std::string::npos)
        << "want '" << expect << "', got: " << n.error().message;
  }
  EXPECT_EQ(target->count().value(), 0u);
}

// Two processes creating and filling one file at once: the busy timeout makes them take turns.
TEST_F(DatabaseTest, TwoProcessesShareOneFile) {
  constexpr int kEach = 25;
  pid_t children[2];
  for (int c = 0; c < 2; ++c) {
    children[c] = ::fork();
    ASSERT_GE(children[c], 0);
    if (children[c] == 0) {
      auto db = Database::open(db_file(), m3neony());
      if (!db) {
        std::fprintf(stderr, "child: %s\n", db.error().message.c_str());
        ::_exit(2);
      }
      for (int k = 0; k < kEach; ++k) {
        auto r = make_record(m3neony(), static_cast<std::uint64_t>(c * 1000 + k));
        if (!(*db)->insert(r)) {
          std::fprintf(stderr, "child insert failed\n");
          ::_exit(3);
        }
      }
      ::_exit(0);
    }
  }
  for (pid_t child : children) {
    int status = 0;
    ASSERT_EQ(::waitpid(child, &status, 0), child);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
  }
  auto db = open_ok(db_file());
  auto all = db->all().value();
  ASSERT_EQ(all.size(), 2u * kEach);
  for (std::size_t i = 0; i < all.size(); ++i) EXPECT_EQ(all[i].id, i + 1);
}

// Not a pass/fail test: what a durable insert costs on this disk (synchronous=FULL: one fsync of
// the WAL per insert).
TEST_F(DatabaseTest, InsertLatency) {
  auto db = open_ok(db_file());
  ASSERT_TRUE(db);
  constexpr int kN = 200;
  std::vector<double> ms;
  for (int k = 0; k < kN; ++k) {
    auto r = make_record(m3neony(), static_cast<std::uint64_t>(k));
    const auto t0 = std::chrono::steady_clock::now();
    ASSERT_TRUE(db->insert(r).has_value());
    ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(ms.begin(), ms.end());
  const double p50 = ms[kN / 2], p99 = ms[kN * 99 / 100], max = ms.back();
  std::printf("insert latency over %d inserts in %s: p50 %.3f ms, p99 %.3f ms, max %.3f ms\n", kN,
              dir_.c_str(), p50, p99, max);
  RecordProperty("insert_p50_ms", std::to_string(p50));
  RecordProperty("insert_p99_ms", std::to_string(p99));
}

}  // namespace
}  // namespace tbt::examples

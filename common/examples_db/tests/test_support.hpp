#pragma once
// Shared by the examples-database tests: robots, deterministic examples, scratch directories.
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "tbt/examples/database.hpp"

namespace tbt::examples::test {

inline RobotInfo m3neony() {
  return RobotInfo{"m3neony", 0x0123456789abcdefULL, 22, 90, 24};
}

inline RobotInfo small_robot() {
  return RobotInfo{"x", 0xfedcba9876543210ULL, 12, 40, 14};
}

// The same robot with the CoG velocity in its context (RobotInfoOptions::cog_velocity).
inline RobotInfo with_cog(RobotInfo robot) {
  robot.context = cog_context(robot.motors);
  return robot;
}

// Every field different per k and full of awkward values (large uint64, UTF-8, quotes, newlines,
// zeros, negatives, values that are not exact in decimal), so a round trip that loses a bit fails.
inline Record make_record(const RobotInfo& robot, std::uint64_t k) {
  Record r;
  r.episode = 0xF000000000000000ULL + k;  // above INT64_MAX: the bit pattern must survive
  r.user = "user-ü-" + std::to_string(k % 3);
  r.time = 1.7e9 + static_cast<double>(k) * 0.123456789;
  for (std::size_t s = 0; s < robot.sensors; ++s) {
    r.touch.push_back((s + k) % 7 == 0 ? 0.1f * static_cast<float>(s % 11 + k % 5) : 0.0f);
  }
  for (std::size_t i = 0; i < robot.context; ++i) {
    r.context.push_back(std::sin(static_cast<double>(k * 31 + i)) * 1.5);
  }
  for (std::size_t m = 0; m < robot.motors; ++m) {
    r.shown.push_back(std::cos(static_cast<double>(k + m)) / 3.0);
    r.stored.push_back(-std::sqrt(static_cast<double>(k + m + 2)) * 1e-3);
    r.prediction_before.push_back(k % 2 ? 0.0 : 1.0 / static_cast<double>(m + k + 7));
  }
  r.motion = k % 2 ? "" : "wave \"hello\"";
  r.keyframe = static_cast<int>(k % 5) - 1;
  r.config = "kernel=papers\nγ=3.5 k=" + std::to_string(k);
  return r;
}

// Content equality: every field except the ids, which the database assigns.
inline void expect_same_content(const Record& a, const Record& b) {
  EXPECT_EQ(a.episode, b.episode);
  EXPECT_EQ(a.user, b.user);
  EXPECT_EQ(a.time, b.time);
  EXPECT_EQ(a.touch, b.touch);
  EXPECT_EQ(a.context, b.context);
  EXPECT_EQ(a.shown, b.shown);
  EXPECT_EQ(a.stored, b.stored);
  EXPECT_EQ(a.prediction_before, b.prediction_before);
  EXPECT_EQ(a.motion, b.motion);
  EXPECT_EQ(a.keyframe, b.keyframe);
  EXPECT_EQ(a.config, b.config);
}

inline bool same_content(const Record& a, const Record& b) {
  return a.episode == b.episode && a.user == b.user && a.time == b.time && a.touch == b.touch &&
         a.context == b.context && a.shown == b.shown && a.stored == b.stored &&
         a.prediction_before == b.prediction_before && a.motion == b.motion &&
         a.keyframe == b.keyframe && a.config == b.config;
}

// A scratch directory per test, on the same file system as the temp dir (ext4 here: fsync is real).
class ScratchDir : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = std::filesystem::path(::testing::TempDir()) /
           ("tbt_exdb_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  std::filesystem::path dir_;
};

inline std::string read_text(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

inline void write_text(const std::filesystem::path& file, const std::string& text) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out << text;
}

// A text file's lines (an export's header and examples), and back.
inline std::vector<std::string> lines_of(const std::filesystem::path& file) {
  std::vector<std::string> lines;
  std::istringstream in(read_text(file));
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

inline std::string join(const std::vector<std::string>& lines) {
  std::string out;
  for (const auto& l : lines) out += l + "\n";
  return out;
}

// Raw SQL on a closed database file, for the tests that damage it on purpose.
inline void raw_sql(const std::filesystem::path& file, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(file.c_str(), &db), SQLITE_OK);
  char* msg = nullptr;
  const int rc = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &msg);
  const std::string text = msg ? msg : "";
  sqlite3_free(msg);
  sqlite3_close(db);
  ASSERT_EQ(rc, SQLITE_OK) << text;
}

// `PRAGMA integrity_check` straight through SQLite, independent of the code under test.
inline std::string raw_integrity(const std::filesystem::path& file) {
  sqlite3* db = nullptr;
  if (sqlite3_open(file.c_str(), &db) != SQLITE_OK) return "cannot open";
  std::string result;
  auto collect = [](void* out, int, char** values, char**) {
    auto& s = *static_cast<std::string*>(out);
    s += values[0] ? values[0] : "NULL";
    return 0;
  };
  if (sqlite3_exec(db, "PRAGMA integrity_check", collect, &result, nullptr) != SQLITE_OK) {
    result = sqlite3_errmsg(db);
  }
  sqlite3_close(db);
  return result;
}

}  // namespace tbt::examples::test

// The one way files are written: whole or not at all, and the default data directory rule.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "tbt/core/files.hpp"

namespace {

namespace fs = std::filesystem;

class Files : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("tbt_files_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::permissions(dir_, fs::perms::owner_all, ec);
    fs::remove_all(dir_, ec);
  }
  static std::string read(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }
  std::size_t entries() const {
    return static_cast<std::size_t>(std::distance(fs::directory_iterator(dir_), {}));
  }
  fs::path dir_;
};

TEST_F(Files, AWriteReplacesTheFileWholeAndLeavesNoTemporary) {
  const auto f = dir_ / "motion.json";
  ASSERT_TRUE(tbt::write_file_atomically(f, "first"));
  ASSERT_TRUE(tbt::write_file_atomically(f, std::string(100000, 'x')));
  EXPECT_EQ(read(f), std::string(100000, 'x'));
  ASSERT_TRUE(tbt::write_file_atomically(f, ""));
  EXPECT_EQ(read(f), "");
  EXPECT_EQ(entries(), 1u) << "a temporary was left in " << dir_;
}

TEST_F(Files, AMissingDirectoryIsUnavailableAndNamesTheFile) {
  const auto f = dir_ / "nowhere" / "motion.json";
  auto r = tbt::write_file_atomically(f, "x");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, tbt::ErrorCode::kUnavailable);
  EXPECT_NE(r.error().message.find(f.string()), std::string::npos) << r.error().message;
}

TEST_F(Files, AReadOnlyDirectoryKeepsTheOldFile) {
  if (::geteuid() == 0) GTEST_SKIP() << "SKIPPED: root writes into read-only directories";
  const auto f = dir_ / "table.md";
  ASSERT_TRUE(tbt::write_file_atomically(f, "old"));
  fs::permissions(dir_, fs::perms::owner_read | fs::perms::owner_exec);
  auto r = tbt::write_file_atomically(f, "new");
  ASSERT_FALSE(r);
  EXPECT_EQ(read(f), "old");
}

TEST(DataDir, EnvironmentThenHomeThenTheWorkingDirectory) {
  const char* saved_data = std::getenv("TBT_DATA_DIR");
  const char* saved_home = std::getenv("HOME");
  const std::string data = saved_data ? saved_data : "", home = saved_home ? saved_home : "";
  ::setenv("TBT_DATA_DIR", "/srv/tbt", 1);
  EXPECT_EQ(tbt::default_data_dir(), fs::path("/srv/tbt"));
  ::unsetenv("TBT_DATA_DIR");
  ::setenv("HOME", "/home/teacher", 1);
  EXPECT_EQ(tbt::default_data_dir(), fs::path("/home/teacher/.local/share/tbt"));
  ::unsetenv("HOME");
  EXPECT_EQ(tbt::default_data_dir(), fs::path(".tbt"));
  if (saved_data) ::setenv("TBT_DATA_DIR", data.c_str(), 1);
  if (saved_home) ::setenv("HOME", home.c_str(), 1);
}

}  // namespace

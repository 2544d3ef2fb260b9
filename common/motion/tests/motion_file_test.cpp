// Motion file save/load, refusal of malformed files, and CSV export.
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>

#include <gtest/gtest.h>

#include "tbt/motion/motion.hpp"

namespace tbt::motion {
namespace {

namespace fs = std::filesystem;

class MotionFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("tbt_motion_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path write(const std::string& name, const std::string& text) {
    const fs::path path = dir_ / name;
    std::ofstream(path) << text;
    return path;
  }
  static std::string read(const fs::path& path) {
    std::ifstream in(path);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
  }

  fs::path dir_;
};

Motion sample() {
  Motion m("greet", {"l_shoulder", "neck", "r_shoulder"});
  EXPECT_TRUE(m.insert_keyframe({0.0, {0.1, 0.0, -0.1}, {}}));
  EXPECT_TRUE(m.insert_keyframe({0.75, {1.0 / 3.0, 1e-17, 2.5}, {true, false, true}}));
  EXPECT_TRUE(m.insert_keyframe({2.0, {-0.5, 0.25, 0.5}, {}}));
  m.set_interpolation(Interpolation::kSmooth);
  return m;
}

// A valid file with one substitution, to break one thing at a time.
std::string valid_text(const std::string& replace_from = "", const std::string& replace_to = "") {
  std::string text = R"({
  "format": "tbt-motion",
  "version": 1,
  "name": "m",
  "joints": ["a", "b"],
  "interpolation": "linear",
  "keyframes": [
    {"time": 0.0, "position": [0.0, 1.0]},
    {"time": 1.0, "position": [2.0, 3.0], "mask": [true, false]}
  ]
})";
  if (!replace_from.empty()) {
    const auto at = text.find(replace_from);
    EXPECT_NE(at, std::string::npos) << replace_from;
    text.replace(at, replace_from.size(), replace_to);
  }
  return text;
}

TEST_F(MotionFile, SaveLoadRoundTripIsExact) {
  const Motion m = sample();
  const fs::path path = dir_ / "greet.json";
  ASSERT_TRUE(m.save(path));
  EXPECT_FALSE(fs::exists(dir_ / "greet.json.tmp"));  // the temporary was renamed away
  auto loaded = Motion::load(path);
  ASSERT_TRUE(loaded) << loaded.error().message;
  EXPECT_EQ(loaded->name(), m.name());
  EXPECT_EQ(loaded->joint_names(), m.joint_names());
  EXPECT_EQ(loaded->interpolation(), Interpolation::kSmooth);
  EXPECT_EQ(loaded->keyframes(), m.keyframes());  // doubles compare bit-exactly
  EXPECT_FALSE(loaded->can_undo());                // loading is not an edit
  // Saving over an existing file replaces it.
  Motion changed = m;
  ASSERT_TRUE(changed.delete_keyframe(0));
  ASSERT_TRUE(changed.save(path));
  EXPECT_EQ(Motion::load(path)->keyframes().size(), 2u);
}

TEST_F(MotionFile, ValidHandWrittenFileLoads) {
  auto m = Motion::load(write("ok.json", valid_text()));
  ASSERT_TRUE(m) << m.error().message;
  EXPECT_EQ(m->keyframes()[1].mask, (std::vector<bool>{true, false}));
  EXPECT_TRUE(m->keyframes()[0].mask.empty());
}

struct BadCase {
  const char* label;
  std::string text;
  std::string expected;  // substring the error must contain
};

TEST_F(MotionFile, MalformedFilesAreRefusedNamingTheField) {
  const std::vector<BadCase> cases = {
      {"malformed", valid_text("\"version\": 1,", "\"version\": 1,,"), "line 3, column"},
      {"not_object", "[1, 2]", "top level"},
      {"format", valid_text("tbt-motion", "other"), "format: unknown format \"other\""},
      {"no_format", valid_text("\"format\": \"tbt-motion\",", ""), "format: missing"},
      {"newer", valid_text("\"version\": 1", "\"version\": 2"), "version: file is version 2"},
      {"version_type", valid_text("\"version\": 1", "\"version\": \"1\""), "version:"},
      {"name", valid_text("\"name\": \"m\"", "\"name\": 5"), "name:"},
      {"dup_joint", valid_text("[\"a\", \"b\"]", "[\"a\", \"a\"]"), "joints[1]: duplicate"},
      {"interp", valid_text("\"linear\"", "\"cubic\""), "interpolation:"},
      {"no_keyframes", valid_text("\"keyframes\"", "\"frames\""), "keyframes: missing"},
      {"short_position", valid_text("[2.0, 3.0]", "[2.0]"),
       "keyframes[1].position: has 1 values, expected 2"},
      {"nan", valid_text("[2.0, 3.0]", "[2.0, null]"), "keyframes[1].position[1]"},
      {"string_value", valid_text("[0.0, 1.0]", "[0.0, \"x\"]"), "keyframes[0].position[1]"},
      {"huge", valid_text("[2.0, 3.0]", "[2.0, 1e999]"), "malformed JSON"},
      {"short_mask", valid_text("[true, false]", "[true]"), "keyframes[1].mask"},
      {"mask_type", valid_text("[true, false]", "[true, 0]"), "keyframes[1].mask[1]"},
      {"empty_mask", valid_text("[true, false]", "[false, false]"), "keyframes[1]: "},
      {"unsorted", valid_text("\"time\": 1.0", "\"time\": -0.0"), "keyframes[1].time: not after"},
      {"duplicate", valid_text("\"time\": 1.0", "\"time\": 0.0"), "keyframes[1].time: not after"},
      {"negative", valid_text("\"time\": 0.0", "\"time\": -1.0"),
       ":8: keyframes[0].time: must be a number >= 0, not -1.0"},
      {"no_time", valid_text("\"time\": 1.0,", ""), "keyframes[1].time: missing"},
  };
  Motion editing = sample();
  const auto before = editing.keyframes();
  for (const auto& c : cases) {
    const fs::path path = write(std::string(c.label) + ".json", c.text);
    auto loaded = Motion::load(path);
    ASSERT_FALSE(loaded) << c.label << " was accepted";
    const std::string& message = loaded.error().message;
    EXPECT_NE(message.find(path.string()), std::string::npos) << c.label << ": " << message;
    EXPECT_NE(message.find(c.expected), std::string::npos) << c.label << ": " << message;
    // The editor keeps its motion: a failed load returns an error, never a half-filled motion.
    EXPECT_EQ(editing.keyframes(), before);
  }
  auto missing = Motion::load(dir_ / "absent.json");
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("absent.json"), std::string::npos);
}

// 1.000001 >= 1 + 1e-6 in doubles, yet the editor's edits take the two for one instant (their
// difference is below 1 µs): the reader once accepted such a file (found by motion_file_fuzz).
TEST_F(MotionFile, KeyframesTheEditorTakesForOneInstantAreRefused) {
  std::string text = valid_text("\"time\": 0.0", "\"time\": 1");
  const std::string second = "\"time\": 1.0";
  text.replace(text.find(second), second.size(), "\"time\": 1.000001");
  auto m = Motion::from_json_text(text, "m.json");
  ASSERT_FALSE(m);
  EXPECT_NE(m.error().message.find("keyframes[1].time: not after"), std::string::npos)
      << m.error().message;
  EXPECT_TRUE(Motion::from_json_text(valid_text("\"time\": 1.0", "\"time\": 0.000002"), "m"));
}

// A profile or a command line may name any path: a device is not read until memory runs out,
// nor a file larger than the editor would accept in a request.
TEST_F(MotionFile, LoadReadsOnlyARegularFileOfBoundedSize) {
  auto device = Motion::load("/dev/zero");
  ASSERT_FALSE(device);
  EXPECT_EQ(device.error().message, "/dev/zero: not a regular file");
  const fs::path big = dir_ / "big.json";
  {
    std::ofstream out(big, std::ios::binary);
    const std::string text = valid_text();
    out << text << std::string(kMaxFileBytes + 1 - text.size(), ' ');
  }
  auto large = Motion::load(big);
  ASSERT_FALSE(large);
  EXPECT_EQ(large.error().code, ErrorCode::kOutOfRange);
  EXPECT_NE(large.error().message.find("larger than 16 MiB"), std::string::npos)
      << large.error().message;
  fs::resize_file(big, kMaxFileBytes);
  EXPECT_TRUE(Motion::load(big));
}

// A refusal quotes what it names, escaped and cut: not a megabyte, not a terminal's escape codes.
TEST_F(MotionFile, ARefusalQuotesNamesEscapedAndCut) {
  auto m = Motion::from_json_text(valid_text("tbt-motion", std::string(1 << 20, 'x')), "m.json");
  ASSERT_FALSE(m);
  EXPECT_LT(m.error().message.size(), 200u) << m.error().message;
  auto e = Motion::from_json_text(valid_text("[\"a\", \"b\"]", "[\"\\u001b[2J\", \"\\u001b[2J\"]"),
                                  "m.json");
  ASSERT_FALSE(e);
  EXPECT_NE(e.error().message.find("duplicate joint name \"\\u001b[2J\""), std::string::npos)
      << e.error().message;
  EXPECT_NE(interpolation_from_string(std::string(1000, 'q')).error().message.size(), 0u);
  EXPECT_LT(interpolation_from_string(std::string(1000, 'q')).error().message.size(), 150u);
}

TEST_F(MotionFile, NewerFormatFieldsAreIgnoredWithinAVersion) {
  const std::string text = valid_text("\"name\": \"m\"", "\"name\": \"m\", \"x\": 1");
  auto m = Motion::load(write("extra.json", text));
  EXPECT_TRUE(m) << m.error().message;
}

TEST_F(MotionFile, CsvHasOneRowPerSampleWithInterpolatedValues) {
  Motion m("m", {"a", "b"});
  ASSERT_TRUE(m.insert_keyframe({0.0, {0.0, 1.0}, {}}));
  ASSERT_TRUE(m.insert_keyframe({1.0, {10.0, 1.0}, {}}));
  const fs::path path = dir_ / "m.csv";
  ASSERT_TRUE(m.export_csv(path, 4.0, Interpolation::kLinear));
  EXPECT_EQ(read(path),
            "time,a,b\n"
            "0,0,1\n"
            "0.25,2.5,1\n"
            "0.5,5,1\n"
            "0.75,7.5,1\n"
            "1,10,1\n");
  // A duration that is not a whole number of periods still ends on the last keyframe.
  ASSERT_TRUE(m.move_keyframe(1, 1.1));
  ASSERT_TRUE(m.export_csv(path, 4.0, Interpolation::kLinear));
  const std::string text = read(path);
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 1 + 6);  // 0 .. 1.0 then 1.1
  EXPECT_NE(text.find("\n1.1,10,1\n"), std::string::npos) << text;
  // Smooth export at 100 Hz over 1.1 s: 111 samples.
  ASSERT_TRUE(m.export_csv(path, 100.0, Interpolation::kSmooth));
  const std::string smooth = read(path);
  EXPECT_EQ(std::count(smooth.begin(), smooth.end(), '\n'), 1 + 111);
  EXPECT_FALSE(m.export_csv(path, 0.0, Interpolation::kLinear));
  EXPECT_FALSE(Motion("e", {"a"}).export_csv(path, 10.0, Interpolation::kLinear));
}

}  // namespace
}  // namespace tbt::motion

// The processes' shared prologue: the options it adds, the participant options, exit statuses.
#include "tbt/cli/program.hpp"

#include <gtest/gtest.h>

#include <vector>

namespace tbt::cli {
namespace {

// argv for Args::parse from words (argv[0] is the program).
class Argv {
 public:
  explicit Argv(std::vector<std::string> words) : words_(std::move(words)) {
    words_.insert(words_.begin(), "tbt-x");
    for (auto& w : words_) pointers_.push_back(w.data());
  }
  int argc() { return static_cast<int>(pointers_.size()); }
  char** argv() { return pointers_.data(); }

 private:
  std::vector<std::string> words_;
  std::vector<char*> pointers_;
};

const Program program("tbt-x", "usage: tbt-x [--robot DIR]\n");

TEST(Program, AddsDomainProfilesAndHelpToTheProgramsOwnOptions) {
  Argv a({"--robot", "r", "--domain", "7", "--profiles", "p.xml", "--verbose", "--help"});
  auto args = program.parse(a.argc(), a.argv(), {"robot"}, {"verbose"});
  ASSERT_TRUE(args) << args.error().message;
  EXPECT_EQ(args->get("robot"), "r");
  EXPECT_TRUE(args->flag("verbose"));
  EXPECT_TRUE(args->flag("help"));
  auto bus = program.bus_options(*args);
  ASSERT_TRUE(bus) << bus.error().message;
  EXPECT_EQ(bus->domain_id, 7);
  EXPECT_EQ(bus->profiles_file, "p.xml");
  EXPECT_EQ(bus->name, "tbt-x");
}

TEST(Args, AListOptionIsItsCommaSeparatedItemsWithoutEmptyOnes) {
  Argv a({"--robot", "a,,b,", "--profiles", ","});
  auto args = program.parse(a.argc(), a.argv(), {"robot"}, {});
  ASSERT_TRUE(args) << args.error().message;
  EXPECT_EQ(args->list("robot"), (std::vector<std::string>{"a", "b"}));
  EXPECT_TRUE(args->list("profiles").empty());
  EXPECT_TRUE(args->list("absent").empty());
}

TEST(Program, WithoutDomainTheEnvironmentDecidesLater) {
  Argv a({});
  auto args = program.parse(a.argc(), a.argv(), {}, {});
  ASSERT_TRUE(args);
  auto bus = program.bus_options(*args);
  ASSERT_TRUE(bus);
  EXPECT_EQ(bus->domain_id, -1);
  EXPECT_EQ(bus->profiles_file, "");
}

TEST(Program, ABadDomainOrUnknownOptionIsAUsageError) {
  Argv bad_domain({"--domain", "999"});
  auto args = program.parse(bad_domain.argc(), bad_domain.argv(), {}, {});
  ASSERT_TRUE(args);
  auto bus = program.bus_options(*args);
  ASSERT_FALSE(bus);
  EXPECT_NE(bus.error().message.find("--domain"), std::string::npos) << bus.error().message;
  Argv unknown({"--colour", "red"});
  auto refused = program.parse(unknown.argc(), unknown.argv(), {"robot"}, {});
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("--colour"), std::string::npos);
}

TEST(Program, ExitStatuses) {
  EXPECT_EQ(program.usage_error("unknown option --colour"), kExitUsage);
  EXPECT_EQ(program.fail({ErrorCode::kUnavailable, "the bus is down"}), kExitFailure);
  EXPECT_EQ(program.help(), 0);
  EXPECT_EQ(program.name(), "tbt-x");
}

}  // namespace
}  // namespace tbt::cli

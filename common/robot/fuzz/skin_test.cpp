// Unit tests of the skin.csv reader for what the fuzz target guards (skin_fuzz.cpp): messages
// that are valid UTF-8 and short whatever the file holds, plain names, bounded noise and full
// scale, numbers decimal as written. On detail::parse_skin with one box link: no files.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "loader.hpp"
#include "tbt/core/text.hpp"

namespace tbt::robot {
namespace {

const char* kRow = "0,s0.top,body,0,0,0.05,0,0,1,1,0,0,0.02,0.02,10,0.01";

std::vector<Link> links() {
  Link body;
  body.name = "body";
  Box box;
  box.size = Eigen::Vector3d(0.1, 0.1, 0.1);
  body.collision.push_back(box);
  return {body};
}

std::string skin(const std::string& row = kRow) {
  return "format,tbt-skin,1\nid,name,link,cx,cy,cz,nx,ny,nz,ux,uy,uz,su,sv,full_scale,noise\n" +
         row + "\n";
}

// The refusal of `row`, "" when it is accepted.
std::string refusal(const std::string& row) {
  auto s = detail::parse_skin(skin(row), "s.csv", links(), "robot.urdf");
  return s ? std::string() : s.error().message;
}

TEST(SkinParse, TheRowLoads) {
  auto s = detail::parse_skin(skin(), "s.csv", links(), "robot.urdf");
  ASSERT_TRUE(s) << s.error().message;
  ASSERT_EQ(s->size(), 1u);
  EXPECT_EQ((*s)[0].name, "s0.top");
}

// A name goes on the bus and the page; a message to logs and the diagnostics topic.
TEST(SkinParse, ANameThatIsNotPlainUtf8IsRefusedWithAValidMessage) {
  for (const std::string name : {"s0.\xff", "s0.\x1b[2J", "s0.\x7f", "s0 top"}) {
    const std::string m = refusal("0," + name + ",body,0,0,0.05,0,0,1,1,0,0,0.02,0.02,10,0.01");
    EXPECT_NE(m.find("s.csv:3: field 'name'"), std::string::npos) << m;
    EXPECT_TRUE(is_valid_utf8(m)) << m;
  }
}

TEST(SkinParse, AMessageQuotesAtMost64BytesOfAField) {
  const std::string m =
      refusal("0,s0.top,body," + std::string(100000, '7') + "x,0,0.05,0,0,1,1,0,0,0.02,0.02,10,0");
  EXPECT_NE(m.find("field 'cx': '7777"), std::string::npos) << m;
  EXPECT_LT(m.size(), 200u) << m;
  const std::string line = refusal(std::string(100000, 'x'));
  EXPECT_LT(line.size(), 200u) << line;
}

TEST(SkinParse, NoiseAndFullScaleWithinTheirRange) {
  EXPECT_NE(refusal("0,s0.top,body,0,0,0.05,0,0,1,1,0,0,0.02,0.02,10,1.5")
                .find("field 'noise': must be in [0, 1] (of full scale), got 1.5"),
            std::string::npos);
  EXPECT_NE(refusal("0,s0.top,body,0,0,0.05,0,0,1,1,0,0,0.02,0.02,1e5,0")
                .find("field 'full_scale': must be in (0, 10000] N, got 1e5"),
            std::string::npos);
  EXPECT_EQ(refusal("0,s0.top,body,0,0,0.05,0,0,1,1,0,0,0.02,0.02,10000,1"), "");
}

// What std::from_chars read (the parser this replaced: libc++ has none for doubles), no more.
TEST(SkinParse, NumbersAreDecimalAsWritten) {
  for (const char* bad : {"+0.05", "0x1p-4", "0.05x", "inf", "nan", "1e999", ".", "-", "1e", "1e+"}) {
    const std::string m =
        refusal(std::string("0,s0.top,body,0,0,") + bad + ",0,0,1,1,0,0,0.02,0.02,10,0");
    EXPECT_NE(m.find("field 'cz'"), std::string::npos) << bad << ": " << m;
  }
  auto s = detail::parse_skin(skin("0,s0.top,body,-.0,0,.5e-1,0,0,1.,1,0,0,0.02,0.02,10,0"), "s.csv",
                              links(), "robot.urdf");
  ASSERT_TRUE(s) << s.error().message;
  EXPECT_EQ((*s)[0].centre.z(), 0.05);
}

}  // namespace
}  // namespace tbt::robot

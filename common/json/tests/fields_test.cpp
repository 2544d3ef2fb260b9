// The field reader: paths, bounds, how errors name their place, every check's message.
#include "tbt/json/fields.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <string>

#include "tbt/core/text.hpp"

namespace tbt::json {
namespace {

// The message of a failed result (empty if it succeeded).
template <class T>
std::string message(const Result<T>& r) {
  return r ? std::string() : r.error().message;
}

TEST(Paths, MembersElementsAndParents) {
  EXPECT_EQ(member_path("", "target"), "target");
  EXPECT_EQ(member_path("target", "keyframes"), "target.keyframes");
  EXPECT_EQ(member_path("change", "m16.lShP"), "change[\"m16.lShP\"]");
  EXPECT_EQ(member_path("", "2d"), "[\"2d\"]");
  EXPECT_EQ(element_path("keyframes", 3), "keyframes[3]");
  EXPECT_EQ(parent_path("keyframes[3].time"), "keyframes[3]");
  EXPECT_EQ(parent_path("keyframes[3]"), "keyframes");
  EXPECT_EQ(parent_path("keyframes"), "");
  EXPECT_EQ(parent_path("rules[1].change[\"m16.lShP\"]"), "rules[1].change");
  EXPECT_EQ(parent_path(""), "");
}

// A member name reaches messages through its path: escaped and cut, not a megabyte of raw bytes.
TEST(Paths, NamesAreQuotedAndCutInPaths) {
  EXPECT_EQ(member_path("a", "x\"y\n"), "a[\"x\\\"y\\n\"]");
  const std::string path = member_path("a", std::string(1 << 20, '-'));
  EXPECT_EQ(path, "a[\"" + std::string(64, '-') + "...\"]");
  EXPECT_EQ(parent_path(path), "a");
  EXPECT_EQ(quoted("\x1b[2J\xff"), "\"\\u001b[2J\xEF\xBF\xBD\"");
}

TEST(Bounds, ContainsAndDescribe) {
  EXPECT_EQ(Bounds{}.describe(), "");
  EXPECT_TRUE(Bounds{}.contains(-1e300));
  EXPECT_EQ(Bounds::at_least(0).describe(), ">= 0");
  EXPECT_TRUE(Bounds::at_least(0).contains(0.0));
  EXPECT_FALSE(Bounds::at_least(0).contains(-1e-9));
  EXPECT_EQ(Bounds::above(0).describe(), "> 0");
  EXPECT_FALSE(Bounds::above(0).contains(0.0));
  EXPECT_EQ(Bounds::within(0.01, 1).describe(), "in [0.01, 1]");
  EXPECT_TRUE(Bounds::within(0.01, 1).contains(1.0));
  EXPECT_EQ(Bounds::above_up_to(0, 1).describe(), "in (0, 1]");
  EXPECT_FALSE(Bounds::above_up_to(0, 1).contains(0.0));
  EXPECT_EQ(Bounds{.max = 3}.describe(), "<= 3");
}

TEST(Document, ErrorsNameTheirPlaceInEachStyle) {
  EXPECT_EQ(Document("m.json").error("keyframes[3].time", "missing").message,
            "m.json: keyframes[3].time: missing");
  EXPECT_EQ(Document("m.json").error("", "must be an object, not an array").message,
            "m.json: top level: must be an object, not an array");
  EXPECT_EQ(Document("x.jsonl:7", Style::kField).error("touch", "missing").message,
            "x.jsonl:7: field 'touch': missing");
  EXPECT_EQ(Document("x.jsonl:7", Style::kField).error("", "no header").message,
            "x.jsonl:7: no header");
  EXPECT_EQ(Document("", Style::kField).error("loop", "must be true or false").message,
            "field 'loop': must be true or false");
  EXPECT_EQ(Document("").error("a", "b").code, ErrorCode::kInvalidArgument);
}

TEST(Document, ErrorsNameTheLineOfTheValueOrOfTheObjectLackingIt) {
  const std::string text = "{\n  \"a\": {\n    \"b\": [1,\n      2]\n  }\n}\n";
  const Document doc("t.json", text);
  EXPECT_EQ(doc.error("a.b[1]", "x").message, "t.json:4: a.b[1]: x");
  EXPECT_EQ(doc.error("a.b", "x").message, "t.json:3: a.b: x");
  EXPECT_EQ(doc.error("a.missing", "missing").message, "t.json:2: a.missing: missing");
  EXPECT_EQ(doc.error("", "x").message, "t.json:1: top level: x");
}

TEST(Document, ParseNamesMalformedJsonWithTheParsersLine) {
  const Document doc("t.json");
  EXPECT_TRUE(doc.parse("{\"a\": 1}"));
  const auto bad = doc.parse("{\n\"a\": 1,,\n}");
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().message.rfind("t.json: malformed JSON: ", 0), 0u) << bad.error().message;
  EXPECT_NE(bad.error().message.find("line 2"), std::string::npos) << bad.error().message;
  // A number no double holds is no exception escaping the reader.
  EXPECT_NE(message(doc.parse("[1e999]")).find("t.json: malformed JSON"), std::string::npos);
}

TEST(Document, ADocumentNestedTooDeepIsRefusedBeforeItIsBuilt) {
  const std::size_t n = 100000;
  const std::string deep = std::string(n, '[') + std::string(n, ']');
  const Document doc("deep.json", deep);
  const auto r = doc.parse(deep);
  ASSERT_FALSE(r);
  EXPECT_EQ(message(r), "deep.json:1: nested deeper than 64 arrays and objects (column 65)");
  // Brackets inside strings are text, and kMaxDepth levels are fine.
  const std::string ok =
      std::string(kMaxDepth, '[') + "\"[[[[\\\"{{{{\"" + std::string(kMaxDepth, ']');
  EXPECT_TRUE(doc.parse(ok)) << message(doc.parse(ok));
  EXPECT_FALSE(
      doc.parse("{\"a\":" + std::string(kMaxDepth, '[') + std::string(kMaxDepth, ']') + "}"));
}

// nlohmann's parser stops at a NUL byte: "{}\0<anything>" was a valid {} (the rest dropped).
TEST(Document, ANulByteIsRefusedWhereverItIs) {
  const Document doc("nul.json");
  const std::string after("{\"a\": 1}\n\0garbage", 17);
  auto r = doc.parse(after);
  ASSERT_FALSE(r) << "a document followed by a NUL was accepted";
  EXPECT_EQ(message(r), "nul.json:2: a NUL byte (column 1): not JSON text");
  const std::string inside("[\"a\0b\"]", 7);
  EXPECT_FALSE(doc.parse(inside)) << "a raw NUL in a string";
  EXPECT_TRUE(doc.parse("[\"a\\u0000b\"]")) << "an escaped one is a character like any other";
}

TEST(Document, ParseMessagesAreValidUtf8AndShortWhateverTheText) {
  const Document doc("\xff.json");
  // The parser quotes what it last read: a byte that is no UTF-8, a megabyte-long string.
  const std::string bad = message(doc.parse("[\"\xfe\xff\"]"));
  EXPECT_TRUE(is_valid_utf8(bad)) << bad;
  EXPECT_EQ(bad.rfind("\xEF\xBF\xBD.json: malformed JSON: ", 0), 0u) << bad;
  const std::string long_token = message(doc.parse("[\"" + std::string(1 << 20, 'x') + "\\q\"]"));
  EXPECT_LT(long_token.size(), 400u);
  EXPECT_TRUE(is_valid_utf8(long_token));
  EXPECT_TRUE(is_valid_utf8(doc.error("a", "b").message));
}

class Fields : public ::testing::Test {
 protected:
  Json value_ = Json::parse(R"({
    "name": "walk", "long": "an unusually long string value that is not repeated whole",
    "time": -1, "scale": 0.5, "count": 3, "big": 18446744073709551615, "neg": -3,
    "half": 2.5, "flag": true, "list": [0.5, 1e300, "x"], "empty": [], "obj": {"k": 1},
    "_note": "free", "comment": "free", "joints": {"m16.lShP": 1, "plain": 2}
  })");
  Document doc_{"m.json"};
  Node root_{doc_, value_};
};

TEST_F(Fields, RequiredMembersAndTheirTypes) {
  EXPECT_EQ(*root_.string("name"), "walk");
  EXPECT_EQ(message(root_.string("nope")), "m.json: nope: missing");
  EXPECT_EQ(message(root_.string("count")), "m.json: count: must be a string, not 3");
  EXPECT_EQ(message(root_.string("obj")), "m.json: obj: must be a string, not an object");
  EXPECT_EQ(message(root_.boolean("name")), "m.json: name: must be true or false, not \"walk\"");
  EXPECT_EQ(message(root_.boolean("long")), "m.json: long: must be true or false, not a string");
  EXPECT_TRUE(*root_.boolean("flag"));
  EXPECT_EQ(message(root_.object("list")), "m.json: list: must be an object, not an array");
  EXPECT_EQ(message(root_.array("obj")), "m.json: obj: must be an array, not an object");
  auto obj = root_.object("obj");
  ASSERT_TRUE(obj);
  EXPECT_EQ(obj->path(), "obj");
  EXPECT_EQ(message(obj->string("k")), "m.json: obj.k: must be a string, not 1");
  // A member asked of what is not an object says so instead of "missing".
  EXPECT_EQ(message(root_.required("name")->required("x")),
            "m.json: name: must be an object, not \"walk\"");
}

TEST_F(Fields, NumbersWithinBounds) {
  EXPECT_EQ(*root_.number("scale", Bounds::within(0, 1)), 0.5);
  EXPECT_EQ(message(root_.number("time", Bounds::at_least(0))),
            "m.json: time: must be a number >= 0, not -1");
  EXPECT_EQ(message(root_.number("scale", Bounds::within(0.01, 0.1))),
            "m.json: scale: must be a number in [0.01, 0.1], not 0.5");
  EXPECT_EQ(message(root_.number("name")), "m.json: name: must be a number, not \"walk\"");
  const Json nan = std::nan("");
  EXPECT_EQ(message(Node(doc_, nan, "x").number()), "m.json: x: must be a number, not NaN");
  const Json inf = HUGE_VAL;
  EXPECT_EQ(message(Node(doc_, inf, "x").number()), "m.json: x: must be a number, not infinity");
}

TEST_F(Fields, IntegersOfEveryWidthAndSign) {
  EXPECT_EQ(*root_.integer<int>("count", 1, 4), 3);
  EXPECT_EQ(message(root_.integer<int>("count", 4, 9)),
            "m.json: count: must be an integer in [4, 9], not 3");
  EXPECT_EQ(message(root_.integer<int>("half")), "m.json: half: must be an integer, not 2.5");
  EXPECT_EQ(message(root_.integer<std::uint64_t>("neg")),
            "m.json: neg: must be a non-negative integer, not -3");
  EXPECT_EQ(*root_.integer<std::uint64_t>("big"), UINT64_MAX);
  EXPECT_EQ(message(root_.integer<int>("big")),
            "m.json: big: must be an integer, not 18446744073709551615");
  EXPECT_EQ(*root_.integer<int>("neg", -3), -3);
  EXPECT_EQ(message(root_.integer<std::uint64_t>("count", 5)),
            "m.json: count: must be an integer >= 5, not 3");
  EXPECT_EQ(message(root_.integer<int>("count", INT_MIN, 2)),
            "m.json: count: must be an integer <= 2, not 3");
}

TEST_F(Fields, ArraysOfNumbersAndTheirLength) {
  auto list = root_.array("list");
  ASSERT_TRUE(list);
  EXPECT_EQ(list->size(), 3u);
  EXPECT_EQ(list->element(2).path(), "list[2]");
  EXPECT_EQ(message(list->numbers<double>()), "m.json: list[2]: must be a number, not \"x\"");
  EXPECT_EQ(message(list->array(4, "sensor")),
            "m.json: list: has 3 values, expected 4 (one per sensor)");
  EXPECT_EQ(message(list->numbers<double>(2)), "m.json: list: has 3 values, expected 2");
  const Json floats = Json::parse("[0.5, 1e300]");
  EXPECT_EQ(message(Node(doc_, floats, "touch").numbers<float>()),
            "m.json: touch[1]: must be a number a float can hold, not 1e+300");
  EXPECT_EQ(*Node(doc_, floats, "touch").numbers<double>(), (std::vector<double>{0.5, 1e300}));
  EXPECT_EQ(message(Node(doc_, floats, "touch").numbers<double>(Bounds::within(0, 1))),
            "m.json: touch[1]: must be a number in [0, 1], not 1e+300");
  auto empty = root_.array("empty");
  ASSERT_TRUE(empty);
  EXPECT_TRUE(empty->empty());
  EXPECT_TRUE(empty->numbers<float>()->empty());
}

TEST_F(Fields, OptionalMembersFallBackAndAreCheckedWhenPresent) {
  EXPECT_EQ(*root_.number_or("absent", 0.25, Bounds::at_least(0)), 0.25);
  EXPECT_EQ(*root_.number_or("scale", 0.25), 0.5);
  EXPECT_EQ(message(root_.number_or("time", 0.25, Bounds::at_least(0))),
            "m.json: time: must be a number >= 0, not -1");
  EXPECT_EQ(*root_.string_or("absent", "x"), "x");
  EXPECT_FALSE(root_.string_or("count", "x"));
  EXPECT_FALSE(*root_.boolean_or("absent", false));
  EXPECT_FALSE(root_.boolean_or("count", false));
  EXPECT_EQ(*root_.integer_or<int>("absent", 7, 1, 9), 7);
  EXPECT_FALSE(root_.integer_or<int>("count", 7, 5, 9));
  EXPECT_TRUE(root_.has("flag"));
  EXPECT_FALSE(root_.has("absent"));
  EXPECT_FALSE(root_.optional("absent"));
  ASSERT_TRUE(root_.optional("flag"));
  EXPECT_EQ(root_.optional("flag")->path(), "flag");
}

TEST_F(Fields, UnknownMembersAreRefusedButNotesAreFree) {
  auto obj = root_.object("obj");
  ASSERT_TRUE(obj);
  EXPECT_TRUE(obj->only({"k"}));
  EXPECT_EQ(message(obj->only({"a", "b"})), "m.json: obj.k: unknown field (expected one of: a, b)");
  EXPECT_EQ(message(root_.only({"name", "long", "time", "scale", "count", "big", "neg", "half",
                                "flag", "list", "empty", "obj"})),
            "m.json: joints: unknown field (expected one of: name, long, time, scale, count, big, "
            "neg, half, flag, list, empty, obj)");
}

TEST_F(Fields, MembersCarryTheirPaths) {
  auto joints = root_.object("joints");
  ASSERT_TRUE(joints);
  const auto members = joints->members();
  ASSERT_EQ(members.size(), 2u);
  EXPECT_EQ(members[0].first, "m16.lShP");
  EXPECT_EQ(members[0].second.path(), "joints[\"m16.lShP\"]");
  EXPECT_EQ(members[1].second.path(), "joints.plain");
  EXPECT_EQ(message(members[0].second.number(Bounds::within(-1, 0.5))),
            "m.json: joints[\"m16.lShP\"]: must be a number in [-1, 0.5], not 1");
}

TEST(LinedDocument, ErrorsNameTheLineOfTheValue) {
  const std::string text = "{\n  \"keyframes\": [\n    {\"time\": 0},\n    {\"time\": -1}\n  ]\n}";
  const Document doc("walk.json", text);
  auto value = doc.parse(text);
  ASSERT_TRUE(value);
  const Node root(doc, *value);
  auto keyframes = root.array("keyframes");
  ASSERT_TRUE(keyframes);
  EXPECT_EQ(message(keyframes->element(1).number("time", Bounds::at_least(0))),
            "walk.json:4: keyframes[1].time: must be a number >= 0, not -1");
  EXPECT_EQ(message(keyframes->element(1).string("name")),
            "walk.json:4: keyframes[1].name: missing");
}

}  // namespace
}  // namespace tbt::json

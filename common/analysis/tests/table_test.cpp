#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "tbt/analysis/table.hpp"

namespace tbt::analysis {
namespace {

Table awkward() {
  Table t({"name", "value", "note"});
  EXPECT_TRUE(t.add_row({"plain", "1.5", ""}).has_value());
  EXPECT_TRUE(t.add_row({"comma, inside", "\"quoted\"", "line\nbreak"}).has_value());
  EXPECT_TRUE(t.add_row({"pipe | here", "-2", "crlf\r\nend"}).has_value());
  return t;
}

TEST(TableTest, CsvRoundTrip) {
  const Table t = awkward();
  const std::string csv = t.to_csv();
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "name,value,note");
  EXPECT_NE(csv.find("\"comma, inside\",\"\"\"quoted\"\"\",\"line\nbreak\""), std::string::npos);
  const auto back = parse_csv(csv);
  ASSERT_TRUE(back.has_value()) << back.error().message;
  EXPECT_EQ(back->header(), t.header());
  EXPECT_EQ(back->rows(), t.rows());
}

TEST(TableTest, CsvParsesCrlfAndMissingFinalNewline) {
  const auto t = parse_csv("a,b\r\n1,2\r\n3,");
  ASSERT_TRUE(t.has_value());
  ASSERT_EQ(t->rows().size(), 2u);
  EXPECT_EQ(t->rows()[1], (std::vector<std::string>{"3", ""}));
}

TEST(TableTest, CsvErrors) {
  EXPECT_FALSE(parse_csv("").has_value());
  EXPECT_FALSE(parse_csv("a,b\n\"open,2\n").has_value());
  const auto wide = parse_csv("a,b\n1,2,3\n");
  ASSERT_FALSE(wide.has_value());
  EXPECT_NE(wide.error().message.find("record 2"), std::string::npos);
  EXPECT_FALSE(parse_csv("a\nx\"y\n").has_value());
}

TEST(TableTest, Markdown) {
  const std::string md = awkward().to_markdown();
  std::istringstream lines(md);
  std::string line;
  std::vector<std::string> all;
  while (std::getline(lines, line)) all.push_back(line);
  ASSERT_EQ(all.size(), 5u);  // header, rule, three rows: breaks inside cells became spaces
  EXPECT_EQ(all[0], "| name | value | note |");
  EXPECT_EQ(all[1], "|---|---|---|");
  EXPECT_EQ(all[2], "| plain | 1.5 |  |");
  EXPECT_EQ(all[4], "| pipe \\| here | -2 | crlf end |");
  // Every line has the same number of unescaped pipes.
  for (const std::string& l : all) {
    int pipes = 0;
    for (std::size_t i = 0; i < l.size(); ++i) {
      if (l[i] == '|' && (i == 0 || l[i - 1] != '\\')) ++pipes;
    }
    EXPECT_EQ(pipes, 4) << l;
  }
}

TEST(TableTest, RowWidthAndHeader) {
  Table t({"a", "b"});
  EXPECT_FALSE(t.add_row({"1"}).has_value());
  EXPECT_FALSE(t.add_row({"1", "2", "3"}).has_value());
  EXPECT_TRUE(t.rows().empty());
  EXPECT_THROW(Table(std::vector<std::string>{}), std::invalid_argument);
}

TEST(TableTest, NumbersAndMatrices) {
  EXPECT_EQ(format_number(3.14159, 2), "3.14");
  EXPECT_EQ(format_number(-0.0001, 2), "0.00");
  EXPECT_EQ(format_number(-1.5, 1), "-1.5");
  EXPECT_EQ(format_number(std::nan(""), 2), "nan");
  EXPECT_EQ(format_number(-std::numeric_limits<double>::infinity(), 2), "-inf");
  // Full precision reads back as the same double (a CSV beside the rounded Markdown).
  for (double v : {0.1, 1.0 / 3.0, -2.5e-300, 123456.789012345678, 1e308, 0.1 + 0.2}) {
    const std::string text = format_number(v, kFullPrecision);
    EXPECT_EQ(std::stod(text), v) << text;
  }
  EXPECT_EQ(format_number(-0.0, kFullPrecision), "0");
  EXPECT_EQ(format_number(std::nan(""), kFullPrecision), "nan");
  EXPECT_EQ(format_number(1e308, 2).size(), 312u);  // 309 digits, the point, 2 decimals
  Eigen::MatrixXd m(2, 3);
  m << 1, 2, 3, 4, 5, 6;
  const auto t = matrix_table(m, {"r0", "r1"}, {"c0", "c1", "c2"}, "motor", 1);
  ASSERT_TRUE(t.has_value());
  EXPECT_EQ(t->header(), (std::vector<std::string>{"motor", "c0", "c1", "c2"}));
  EXPECT_EQ(t->rows()[1], (std::vector<std::string>{"r1", "4.0", "5.0", "6.0"}));
  EXPECT_FALSE(matrix_table(m, {"r0"}, {"c0", "c1", "c2"}, "", 1).has_value());
}

TEST(TableTest, WriteTextFile) {
  const auto dir =
      std::filesystem::temp_directory_path() /
      ("tbt_analysis_table_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()));
  std::filesystem::create_directories(dir);
  const auto file = dir / "t.csv";
  ASSERT_TRUE(write_text_file(file, awkward().to_csv()).has_value());
  std::ifstream in(file, std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text, awkward().to_csv());
  EXPECT_FALSE(write_text_file(dir / "missing" / "t.csv", "x").has_value());
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace tbt::analysis

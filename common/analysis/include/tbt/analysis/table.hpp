#pragma once
// A small table (a header and rows of text) with CSV and Markdown output: every analysis returns
// its numbers as one, so the command-line tool writes them without knowing their shape.
#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "tbt/core/error.hpp"

namespace tbt::analysis {

class Table {
 public:
  // An empty header is a programming error (std::invalid_argument).
  explicit Table(std::vector<std::string> header);

  // A row must have exactly as many cells as the header.
  Result<void> add_row(std::vector<std::string> row);

  const std::vector<std::string>& header() const { return header_; }
  const std::vector<std::vector<std::string>>& rows() const { return rows_; }

  // RFC 4180: cells holding a comma, a quote, CR or LF are quoted, quotes doubled; lines end
  // with "\n" (the RFC's CRLF is accepted back by parse_csv).
  std::string to_csv() const;
  // A GitHub pipe table: '|' escaped as "\|", line breaks inside a cell become spaces.
  std::string to_markdown() const;

 private:
  std::vector<std::string> header_;
  std::vector<std::vector<std::string>> rows_;
};

// Reads what to_csv() writes (RFC 4180, LF or CRLF): the first record is the header. An empty
// text, an unterminated quote or a record of another width is an error naming the line.
Result<Table> parse_csv(std::string_view text);

// `precision` for format_number() and every to_table(): 17 significant digits (%.17g), which read
// back as the same double, for CSVs that keep every digit; the Markdown tables are rounded.
inline constexpr int kFullPrecision = -1;

// Fixed notation with `precision` decimals (0 to 17), or every digit with kFullPrecision (%.17g;
// any negative value); NaN as "nan", infinities as "inf" / "-inf", -0 as 0.
std::string format_number(double value, int precision);

// A matrix as a table: a corner cell, then one column per column label; each row starts with its
// label. Label counts must match the matrix.
Result<Table> matrix_table(const Eigen::MatrixXd& values,
                           const std::vector<std::string>& row_labels,
                           const std::vector<std::string>& column_labels, std::string corner,
                           int precision);

// Writes `text` to `file` (through a temporary file renamed over it, so a reader never sees half).
Result<void> write_text_file(const std::filesystem::path& file, std::string_view text);

}  // namespace tbt::analysis

#include "tbt/analysis/table.hpp"
#include "tbt/core/files.hpp"

#include <unistd.h>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <system_error>

namespace tbt::analysis {
namespace {

std::string csv_cell(const std::string& cell) {
  if (cell.find_first_of(",\"\r\n") == std::string::npos) return cell;
  std::string out = "\"";
  for (char c : cell) {
    if (c == '"') out += '"';
    out += c;
  }
  out += '"';
  return out;
}

std::string markdown_cell(const std::string& cell) {
  std::string out;
  for (std::size_t i = 0; i < cell.size(); ++i) {
    const char c = cell[i];
    if (c == '|') {
      out += "\\|";
    } else if (c == '\r' || c == '\n') {
      if (c == '\r' && i + 1 < cell.size() && cell[i + 1] == '\n') ++i;
      out += ' ';
    } else {
      out += c;
    }
  }
  return out;
}

}  // namespace

Table::Table(std::vector<std::string> header) : header_(std::move(header)) {
  if (header_.empty()) throw std::invalid_argument("Table: empty header");
}

Result<void> Table::add_row(std::vector<std::string> row) {
  if (row.size() != header_.size()) {
    return make_error("table row of " + std::to_string(row.size()) + " cells, the header has " +
                      std::to_string(header_.size()));
  }
  rows_.push_back(std::move(row));
  return {};
}

std::string Table::to_csv() const {
  std::string out;
  auto line = [&](const std::vector<std::string>& cells) {
    for (std::size_t i = 0; i < cells.size(); ++i) {
      if (i > 0) out += ',';
      out += csv_cell(cells[i]);
    }
    out += '\n';
  };
  line(header_);
  for (const auto& row : rows_) line(row);
  return out;
}

std::string Table::to_markdown() const {
  std::string out;
  auto line = [&](const std::vector<std::string>& cells) {
    out += '|';
    for (const std::string& c : cells) out += ' ' + markdown_cell(c) + " |";
    out += '\n';
  };
  line(header_);
  out += '|';
  for (std::size_t i = 0; i < header_.size(); ++i) out += "---|";
  out += '\n';
  for (const auto& row : rows_) line(row);
  return out;
}

Result<Table> parse_csv(std::string_view text) {
  if (text.empty()) return make_error("CSV: empty text");
  std::vector<std::vector<std::string>> records;
  std::vector<std::string> record;
  std::string cell;
  std::size_t line = 1;
  std::size_t i = 0;
  bool quoted = false;
  bool cell_started = false;
  while (i < text.size()) {
    const char c = text[i];
    if (quoted) {
      if (c == '"') {
        if (i + 1 < text.size() && text[i + 1] == '"') {
          cell += '"';
          i += 2;
          continue;
        }
        quoted = false;
      } else {
        if (c == '\n') ++line;
        cell += c;
      }
      ++i;
      continue;
    }
    if (c == '"') {
      if (!cell.empty())
        return make_error("CSV line " + std::to_string(line) + ": a quote inside an unquoted cell");
      quoted = true;
      cell_started = true;
    } else if (c == ',') {
      record.push_back(std::move(cell));
      cell.clear();
      cell_started = true;
    } else if (c == '\r' || c == '\n') {
      if (c == '\r' && i + 1 < text.size() && text[i + 1] == '\n') ++i;
      record.push_back(std::move(cell));
      cell.clear();
      records.push_back(std::move(record));
      record.clear();
      cell_started = false;
      ++line;
    } else {
      cell += c;
      cell_started = true;
    }
    ++i;
  }
  if (quoted) return make_error("CSV line " + std::to_string(line) + ": unterminated quote");
  if (cell_started || !cell.empty() || !record.empty()) {  // last record without a line break
    record.push_back(std::move(cell));
    records.push_back(std::move(record));
  }
  if (records.empty()) return make_error("CSV: no header");
  Table table(records.front());
  for (std::size_t r = 1; r < records.size(); ++r) {
    if (auto ok = table.add_row(records[r]); !ok) {
      return make_error("CSV record " + std::to_string(r + 1) + ": " + ok.error().message);
    }
  }
  return table;
}

std::string format_number(double value, int precision) {
  if (std::isnan(value)) return "nan";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  char buffer[400];  // %.17f of 1e308 is 309 digits and 17 decimals
  if (precision < 0) {
    if (value == 0.0) return "0";
    std::snprintf(buffer, sizeof buffer, "%.17g", value);
    return buffer;
  }
  const int p = precision > 17 ? 17 : precision;
  std::snprintf(buffer, sizeof buffer, "%.*f", p, value);
  std::string out = buffer;
  if (out.find_first_not_of("-0.") == std::string::npos && out.front() == '-') out.erase(0, 1);
  return out;  // "-0.0" printed as "0.0"
}

Result<Table> matrix_table(const Eigen::MatrixXd& values,
                           const std::vector<std::string>& row_labels,
                           const std::vector<std::string>& column_labels, std::string corner,
                           int precision) {
  if (static_cast<Eigen::Index>(row_labels.size()) != values.rows() ||
      static_cast<Eigen::Index>(column_labels.size()) != values.cols()) {
    return make_error("matrix table: " + std::to_string(row_labels.size()) + " x " +
                      std::to_string(column_labels.size()) + " labels for a " +
                      std::to_string(values.rows()) + " x " + std::to_string(values.cols()) +
                      " matrix");
  }
  std::vector<std::string> header{std::move(corner)};
  header.insert(header.end(), column_labels.begin(), column_labels.end());
  Table out(std::move(header));
  for (Eigen::Index r = 0; r < values.rows(); ++r) {
    std::vector<std::string> row{row_labels[static_cast<std::size_t>(r)]};
    for (Eigen::Index c = 0; c < values.cols(); ++c)
      row.push_back(format_number(values(r, c), precision));
    (void)out.add_row(std::move(row));
  }
  return out;
}

Result<void> write_text_file(const std::filesystem::path& file, std::string_view text) {
  return write_file_atomically(file, text);
}

}  // namespace tbt::analysis

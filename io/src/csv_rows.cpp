#include "hmt/io/csv_rows.hpp"

#include <cmath>

#include <fmt/format.h>

#include "hmt/csv.hpp"
#include "hmt/io/problem.hpp"
#include "hmt/options.hpp"

namespace hmt::io {

CsvRows::CsvRows(const std::string& text, const std::string& path) : in_(text), shown_(one_line(path)) {}

bool CsvRows::next_line() {
  std::string raw;
  while (std::getline(in_, raw)) {
    ++line_;
    const std::string t = csv::trim(raw);
    if (t.empty() || t[0] == '#') continue;
    cells_ = csv::split(t);
    return true;
  }
  return false;
}

bool CsvRows::read_header() {
  if (!next_line()) return false;
  header_ = cells_;
  return true;
}

bool CsvRows::next() {
  if (!next_line()) return false;
  if (cells_.size() != header_.size()) fail(fmt::format("{} cells, the header has {}", cells_.size(), header_.size()));
  return true;
}

int CsvRows::column(std::string_view name) const {
  for (std::size_t i = 0; i < header_.size(); ++i)
    if (header_[i] == name) return int(i);
  return -1;
}

std::vector<int> CsvRows::columns(const std::vector<std::string>& names) const {
  std::vector<int> col(names.size(), -1);
  for (std::size_t i = 0; i < header_.size(); ++i) {
    std::size_t k = 0;
    while (k < names.size() && names[k] != header_[i]) ++k;
    if (k == names.size()) {
      std::string list;
      for (const std::string& n : names) list += (list.empty() ? "" : ", ") + n;
      fail(fmt::format("column '{}': not one of {}", one_line(header_[i]), list));
    }
    if (col[k] >= 0) fail(fmt::format("column '{}' appears twice", one_line(header_[i])));
    col[k] = int(i);
  }
  return col;
}

double CsvRows::number(int col) const {
  const std::string& c = cells_[std::size_t(col)];
  double v = 0;
  if (!csv::parse_number(c, v) || !std::isfinite(v))
    fail(fmt::format("{} = '{}': not a finite number", header_[std::size_t(col)], one_line(c)));
  return v;
}

void CsvRows::fail(const std::string& why) const { throw ProblemError(fmt::format("{}:{}: {}", shown_, line_, why)); }

}  // namespace hmt::io

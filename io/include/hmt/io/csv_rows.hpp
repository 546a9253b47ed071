#pragma once
// Streaming reading of the project's CSV inputs (duty files, speed traces): blank lines and
// '#' lines are skipped, the first other line is the header, every row has as many cells as
// the header. Errors are ProblemError "FILE:LINE: why", with the cell named as written.
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

namespace hmt::io {

class CsvRows {
 public:
  CsvRows(const std::string& text, const std::string& path);

  // Reads the header; false for a file with no line but comments.
  bool read_header();
  // Advances to the next row; false at the end. Throws for a row of the wrong width.
  bool next();

  const std::vector<std::string>& header() const { return header_; }
  const std::vector<std::string>& cells() const { return cells_; }
  int line() const { return line_; }
  const std::string& shown() const { return shown_; }  // the path, on one line

  int column(std::string_view name) const;  // −1 when the header has no such column
  // The header's column of each of `names` (−1 where absent); a header cell not among them, or
  // one given twice, is "FILE:LINE: column 'X': not one of a, b, …" / "… appears twice".
  std::vector<int> columns(const std::vector<std::string>& names) const;
  // The cell of column col as a finite number, else "FILE:LINE: NAME = 'CELL': not a finite number".
  double number(int col) const;
  [[noreturn]] void fail(const std::string& why) const;  // "FILE:LINE: why"

 private:
  bool next_line();
  std::istringstream in_;
  std::string shown_;
  std::vector<std::string> header_, cells_;
  int line_ = 0;
};

}  // namespace hmt::io

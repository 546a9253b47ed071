#pragma once
// The output folder of a command and the files it writes there: the folder made once, each
// file checked after writing, the paths kept for the report. Failures are said on stderr as
// "hmt CMD: …" (one line) and returned as false / nullopt: the command exits 1.
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "hmt/options.hpp"

namespace hmt::cli {

class Outputs {
 public:
  static std::optional<Outputs> open(const std::string& cmd, const std::string& dir, const std::string& problem) {
    namespace fs = std::filesystem;
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec || !fs::is_directory(dir)) {
      std::cerr << "hmt " << cmd << ": --out-dir " << one_line(dir) << ": cannot create the output folder\n";
      return std::nullopt;
    }
    return Outputs(cmd, (fs::path(dir) / fs::path(problem).stem()).string());
  }
  const std::string& prefix() const { return prefix_; }  // DIR/STEM
  // Writes `path` by body(std::ostream&).
  template <class F> bool write(const std::string& path, F&& body) {
    std::ofstream f(path);
    body(static_cast<std::ostream&>(f));
    f.close();
    if (!f) {
      std::cerr << "hmt " << cmd_ << ": " << one_line(path) << ": cannot write the file\n";
      return false;
    }
    written_.push_back(path);
    return true;
  }
  void add(const std::string& path) { written_.push_back(path); }  // written by another tool (gnuplot)
  const std::vector<std::string>& written() const { return written_; }
  std::string list() const {
    std::string s;
    for (std::size_t i = 0; i < written_.size(); ++i) s += (i ? ", " : "") + written_[i];
    return s;
  }

 private:
  Outputs(std::string cmd, std::string prefix) : cmd_(std::move(cmd)), prefix_(std::move(prefix)) {}
  std::string cmd_, prefix_;
  std::vector<std::string> written_;
};

}  // namespace hmt::cli

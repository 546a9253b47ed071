#include "hmt/input_file.hpp"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "hmt/options.hpp"

namespace hmt {

std::string bytes_text(double b) {
  char buf[32];
  if (b >= 1e9) std::snprintf(buf, sizeof buf, "%.1f GB", b / 1e9);
  else if (b >= 1e6) std::snprintf(buf, sizeof buf, "%.0f MB", b / 1e6);
  else if (b >= 1e3) std::snprintf(buf, sizeof buf, "%.0f kB", b / 1e3);
  else std::snprintf(buf, sizeof buf, "%.0f B", b);
  return buf;
}

bool read_input_file(const std::string& path, const std::string& what, std::uintmax_t max_bytes, std::string& text,
                     std::string& why) {
  namespace fs = std::filesystem;
  const std::string shown = one_line(path);
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) {
    why = shown + ": cannot open the " + what + " (no such file)";
    return false;
  }
  if (fs::is_directory(st)) {
    why = shown + ": is a directory, not a " + what;
    return false;
  }
  if (!fs::is_regular_file(st)) {
    why = shown + ": is not a regular file (a device or a pipe), not a " + what;
    return false;
  }
  const std::uintmax_t size = fs::file_size(path, ec);
  if (!ec && size > max_bytes) {
    why = shown + ": " + bytes_text(double(size)) + " is more than the " + bytes_text(double(max_bytes)) +
          " this machine's memory allows for a " + what;
    return false;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    why = shown + ": cannot open the " + what;
    return false;
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) {
    why = shown + ": cannot read the " + what;
    return false;
  }
  text = ss.str();
  return true;
}

std::uintmax_t available_memory() {
  std::ifstream in("/proc/meminfo");
  std::string key;
  std::uintmax_t kb = 0;
  std::string unit;
  while (in >> key >> kb >> unit)
    if (key == "MemAvailable:") return kb * 1024;
  return 0;
}

std::uintmax_t memory_budget() {
  if (const char* mb = std::getenv("HMT_MEMORY_LIMIT_MB")) {
    char* end = nullptr;
    const double v = std::strtod(mb, &end);
    if (end != mb && v > 0) return std::uintmax_t(v * 1e6);
  }
  const std::uintmax_t avail = available_memory();
  return avail > 0 ? avail / 10 * 8 : std::uintmax_t(4) << 30;  // 80 %; 4 GiB if unknown
}

}  // namespace hmt

#pragma once
// The plumbing every diagram shares: is gnuplot there, run a script, and where the
// output files of an input go. Each command writes its own scripts.
#include <cmath>
#include <string>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

namespace hmt::io {

// Whether gnuplot is on the PATH; otherwise `why` says so (the data files are still written).
bool gnuplot_found(std::string& why);

// Runs gnuplot on a script; false with the first line of its complaint in `why`.
bool run_gnuplot(const std::string& script, std::string& why);

// DIR/STEM-of-input (DIR created): the prefix of the output files made from `input`.
std::string output_prefix(const std::string& dir, const std::string& input);

// A number for JSON, null where it is not finite (JSON has no NaN).
inline nlohmann::json number_or_null(double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr); }
// A number in a text report, or "-" where there is none (not finite): a report never prints nan or inf.
inline std::string text_number(double x, const char* spec = "{:g}") {
  return std::isfinite(x) ? fmt::format(fmt::runtime(spec), x) : std::string("-");
}

}  // namespace hmt::io

#pragma once
// What every options struct of hmtkit shares: validation that names the field and the
// value (as Ceres' Options::IsValid does), and enums selected by name.
//
// Each options struct has `void validate() const`, which throws OptionError
//   "SolverOptions.tolerance = -1: must be in (0, 0.001]"
// and is called by the library entry points that take it, so that a typo or an
// impossible value is an error, never a silent default.
#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>

namespace hmt {

class OptionError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// A number as people read it (%g; "inf", "nan" spelled out).
std::string number_text(double x);
// A string value, quoted, with control characters escaped (\n, \t, \xNN): one line.
std::string quote_value(std::string_view s);
// The message on one line: control characters escaped.
std::string one_line(std::string_view s);

// Throws OptionError "FIELD = VALUE: WHY" unless ok.
inline void require_option(bool ok, std::string_view field, double value, std::string_view why) {
  if (!ok) throw OptionError(std::string(field) + " = " + number_text(value) + ": " + std::string(why));
}
// lo ≤ v ≤ hi, finite.
inline void require_in(std::string_view field, double v, double lo, double hi) {
  // The message only on failure: validate() runs at every library entry point, and the
  // solvers' inner calls (a duty evaluation's chunks of points) spent 2 % formatting it.
  if (!(v >= lo && v <= hi))
    require_option(false, field, v, "must be in [" + number_text(lo) + ", " + number_text(hi) + "]");
}

// Enums selected by name: a table of (value, name) pairs.
template <class E> using EnumNames = std::pair<E, const char*>;

template <class E, std::size_t N> const char* enum_name(E e, const EnumNames<E> (&names)[N]) {
  for (const auto& [v, n] : names)
    if (v == e) return n;
  return "?";
}
// Throws OptionError "WHAT = "VALUE": one of "a", "b", …" for a name not in the table.
template <class E, std::size_t N> E parse_enum(std::string_view value, const EnumNames<E> (&names)[N], std::string_view what) {
  std::string list;
  for (const auto& [v, n] : names) {
    if (value == n) return v;
    list += (list.empty() ? "\"" : ", \"") + std::string(n) + "\"";
  }
  throw OptionError(std::string(what) + " = " + quote_value(value) + ": one of " + list);
}

}  // namespace hmt

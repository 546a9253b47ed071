#include "hmt/fitting/size_laws.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>

#include "hmt/csv.hpp"
#include "hmt/input_file.hpp"
#include "hmt/options.hpp"

namespace hmt::fitting {

double PowerLaw::operator()(double V) const { return coefficient * std::pow(V, exponent); }

Catalogue parse_catalogue(const std::string& text, const std::string& path) {
  Catalogue c;
  c.path = path;
  std::stringstream in(text);
  std::string line;
  std::map<std::string, std::size_t> col;
  int n = 0;
  const char* need[] = {"type", "manufacturer", "displacement", "speed", "mass"};
  while (std::getline(in, line)) {
    ++n;
    const std::string t = csv::trim(line);
    if (t.empty()) continue;
    std::vector<std::string> cells = csv::split(t);
    if (col.empty()) {
      // The header may itself start with '#' (the effmap file's first column is named so).
      std::map<std::string, std::size_t> h;
      for (std::size_t i = 0; i < cells.size(); ++i) {
        std::string name = cells[i];
        std::transform(name.begin(), name.end(), name.begin(), [](unsigned char ch) { return char(std::tolower(ch)); });
        h[name] = i;
      }
      const char* missing = nullptr;
      for (const char* k : need)
        if (!h.count(k) && !missing) missing = k;
      if (!missing) {
        col = h;
        continue;
      }
      if (t[0] == '#') continue;  // a comment before the header
      throw MapError(fmt::format("{}:{}: header has no column '{}' (needs type, manufacturer, displacement, speed, mass)",
                                 path, n, missing));
    }
    if (t[0] == '#') continue;
    const auto cell = [&](const char* k) { return col[k] < cells.size() ? cells[col[k]] : std::string(); };
    CatalogueEntry e{n, cell("type"), cell("manufacturer"), 0, 0, 0};
    std::transform(e.type.begin(), e.type.end(), e.type.begin(), [](unsigned char ch) { return char(std::tolower(ch)); });
    std::string bad;
    if (e.type != "pump" && e.type != "motor") bad = fmt::format("type = '{}' is neither Pump nor Motor", one_line(cell("type")));
    const std::pair<const char*, double*> nums[] = {{"displacement", &e.displacement_cm3}, {"speed", &e.speed_rpm}, {"mass", &e.mass_kg}};
    for (const auto& [k, v] : nums) {
      if (!bad.empty()) break;
      if (!csv::parse_number(cell(k), *v)) bad = fmt::format("{} = '{}' is not a number", k, one_line(cell(k)));
      else if (!(std::isfinite(*v) && *v > 0)) bad = fmt::format("{} = {} must be positive", k, one_line(cell(k)));
    }
    if (bad.empty()) c.entries.push_back(e);
    else c.rejected.push_back({n, bad});
  }
  if (col.empty()) throw MapError(path + ": no header line");
  return c;
}

Catalogue read_catalogue(const std::string& path, std::uintmax_t max_bytes) {
  std::string text, why;
  if (!read_input_file(path, "catalogue file", max_bytes, text, why)) throw MapError(why);
  return parse_catalogue(text, path);
}

PowerLaw fit_power_law(const std::vector<double>& x, const std::vector<double>& y) {
  const std::size_t n = x.size();
  if (n < 3 || y.size() != n) throw std::invalid_argument("a power law needs at least 3 points");
  double mx = 0, my = 0;
  for (std::size_t i = 0; i < n; ++i) {
    mx += std::log(x[i]);
    my += std::log(y[i]);
  }
  mx /= double(n);
  my /= double(n);
  double sxx = 0, sxy = 0, syy = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double dx = std::log(x[i]) - mx, dy = std::log(y[i]) - my;
    sxx += dx * dx;
    sxy += dx * dy;
    syy += dy * dy;
  }
  if (!(sxx > 0)) throw std::invalid_argument("a power law needs distinct displacements");
  PowerLaw p;
  p.n = int(n);
  p.exponent = sxy / sxx;
  p.coefficient = std::exp(my - p.exponent * mx);
  const double sse = std::max(syy - p.exponent * sxy, 0.0);
  p.r2 = syy > 0 ? 1.0 - sse / syy : 1.0;
  p.rms_log = std::sqrt(sse / double(n));
  p.exponent_std_error = std::sqrt(sse / double(n - 2) / sxx);
  return p;
}

}  // namespace hmt::fitting

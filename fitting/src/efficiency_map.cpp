#include "hmt/fitting/efficiency_map.hpp"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

#include <fmt/format.h>

#include "hmt/csv.hpp"
#include "hmt/input_file.hpp"
#include "hmt/options.hpp"
#include "hmt/units.hpp"

namespace hmt::fitting {

EfficiencyMap parse_efficiency_map(const std::string& text, const std::string& path, double D, UnitMode mode) {
  EfficiencyMap map;
  map.path = path;
  std::stringstream in(text);
  std::string line;
  int n = 0;
  std::map<std::string, int> col;
  bool flows = false;
  while (std::getline(in, line)) {
    ++n;
    const std::string t = csv::trim(line);
    if (t.empty() || t[0] == '#') continue;
    const std::vector<std::string> cells = csv::split(t);
    if (col.empty()) {  // the header
      for (int i = 0; i < int(cells.size()); ++i) {
        const std::string& c = cells[i];
        if (c != "speed_rpm" && c != "dp_bar" && c != "eps" && c != "Q_lpm" && c != "M_Nm" && c != "eta_v" && c != "eta_hm")
          throw MapError(fmt::format("{}:{}: column '{}': unknown (expected speed_rpm, dp_bar, eps and Q_lpm, M_Nm or eta_v, eta_hm)", path, n, one_line(c)));
        if (col.count(c)) throw MapError(fmt::format("{}:{}: column '{}' appears twice", path, n, c));
        col[c] = i;
      }
      for (const char* c : {"speed_rpm", "dp_bar", "eps"})
        if (!col.count(c)) throw MapError(fmt::format("{}:{}: header lacks column '{}'", path, n, c));
      flows = col.count("Q_lpm") && col.count("M_Nm");
      const bool effs = col.count("eta_v") && col.count("eta_hm");
      if (flows == effs)
        throw MapError(fmt::format("{}:{}: header needs either Q_lpm and M_Nm or eta_v and eta_hm", path, n));
      continue;
    }
    const auto reject = [&](std::string why) { map.rejected.push_back({n, std::move(why)}); };
    if (cells.size() != col.size()) {
      reject(fmt::format("{} cells, the header has {}", cells.size(), col.size()));
      continue;
    }
    std::map<std::string, double> v;
    std::string bad;
    for (const auto& [name, i] : col) {
      double x = 0;
      if (!csv::parse_number(cells[i], x)) bad = fmt::format("{} = '{}' is not a number", name, one_line(cells[i]));
      else if (!std::isfinite(x)) bad = fmt::format("{} = {} is not finite", name, one_line(cells[i]));
      if (!bad.empty()) break;
      v[name] = x;
    }
    if (!bad.empty()) {
      reject(bad);
      continue;
    }
    for (const auto& [name, limit] : {std::pair{"speed_rpm", kMaxMapSpeedRpm}, std::pair{"dp_bar", kMaxMapDpBar},
                                      std::pair{"Q_lpm", kMaxMapFlowLpm}, std::pair{"M_Nm", kMaxMapTorqueNm}})
      if (v.count(name) && std::abs(v[name]) > limit) {
        bad = fmt::format("{} = {} outside the physical range [-{}, {}]", name, one_line(cells[col[name]]), limit, limit);
        break;
      }
    if (!bad.empty()) {
      reject(bad);
      continue;
    }
    MapRow r{n, v["speed_rpm"] * units::rpm, v["dp_bar"] * units::bar, v["eps"], 0, 0, false};
    if (std::abs(r.eps) > 1.0) {
      reject(fmt::format("eps = {} outside [-1, 1]", r.eps));
      continue;
    }
    const double power = r.eps * r.omega * r.dp;
    if (mode == UnitMode::pump && power < 0) {
      reject(fmt::format("speed_rpm = {} with dp_bar = {} is motoring, but --unit pump", v["speed_rpm"], v["dp_bar"]));
      continue;
    }
    if (mode == UnitMode::motor && power > 0) {
      reject(fmt::format("speed_rpm = {} with dp_bar = {} is pumping, but --unit motor", v["speed_rpm"], v["dp_bar"]));
      continue;
    }
    r.pumping = mode == UnitMode::pump || (mode == UnitMode::automatic && power > 0);
    if (flows) {
      r.Q = v["Q_lpm"] * units::lpm;
      r.M = v["M_Nm"];
    } else {
      const double ev = v["eta_v"], eh = v["eta_hm"];
      for (const auto& [name, e] : {std::pair{"eta_v", ev}, std::pair{"eta_hm", eh}})
        if (!(e > 0.0 && e <= 1.0)) bad = fmt::format("{} = {} outside (0, 1]", name, e);
      if (power == 0.0) bad = "efficiencies need non-zero speed and pressure";
      if (!bad.empty()) {
        reject(bad);
        continue;
      }
      const double qi = r.eps * D * r.omega, mi = r.eps * D * r.dp;
      r.Q = r.pumping ? ev * qi : qi / ev;
      r.M = r.pumping ? mi / eh : eh * mi;
    }
    map.rows.push_back(r);
  }
  if (col.empty()) throw MapError(fmt::format("{}: no header line (speed_rpm, dp_bar, eps, ...)", path));
  return map;
}

EfficiencyMap read_efficiency_map(const std::string& path, double D, UnitMode mode, std::uintmax_t max_bytes) {
  std::string text, why;
  if (!read_input_file(path, "map file", max_bytes, text, why)) throw MapError(why);
  return parse_efficiency_map(text, path, D, mode);
}

}  // namespace hmt::fitting

#include "hmt/io/engine_maps.hpp"

#include <cmath>

#include <fmt/format.h>

#include "hmt/io/csv_rows.hpp"
#include "hmt/io/problem.hpp"
#include "hmt/options.hpp"
#include "hmt/units.hpp"

namespace hmt::io {

PiecewiseLinear parse_full_load_csv(const std::string& text, const std::string& path) {
  CsvRows rows(text, path);
  PiecewiseLinear t;
  if (rows.read_header()) {
    const std::vector<int> c = rows.columns({"speed_rpm", "torque_Nm"});
    if (c[0] < 0 || c[1] < 0) rows.fail("the header needs speed_rpm and torque_Nm");
    while (rows.next()) {
      const double w = rows.number(c[0]), T = rows.number(c[1]);
      if (!(w > 0.0 && w <= 1e5)) rows.fail(fmt::format("speed_rpm = {}: must be in (0, 100000]", w));
      if (!t.x.empty() && !(w * units::rpm > t.x.back()))
        rows.fail(fmt::format("speed_rpm = {}: does not follow {} (speeds must increase strictly)", w, t.x.back() / units::rpm));
      if (!(T >= 0.0 && T <= 1e6)) rows.fail(fmt::format("torque_Nm = {}: must be in [0, 1e6]", T));
      t.x.push_back(w * units::rpm);
      t.y.push_back(T);
    }
  }
  if (t.x.size() < 2) throw ProblemError(fmt::format("{}: a full-load curve needs at least two rows (speed_rpm, torque_Nm)", one_line(path)));
  return t;
}

FuelMap parse_fuel_map_csv(const std::string& text, const std::string& path) {
  CsvRows rows(text, path);
  FuelMap m;
  if (!rows.read_header()) throw ProblemError(fmt::format("{}: no header (speed_rpm, torque_Nm, fuel_g_per_kWh or fuel_g_per_s)", one_line(path)));
  const std::vector<int> c = rows.columns({"speed_rpm", "torque_Nm", "fuel_g_per_kWh", "fuel_g_per_s"});
  if (c[0] < 0 || c[1] < 0) rows.fail("the header needs speed_rpm and torque_Nm");
  if ((c[2] >= 0) == (c[3] >= 0)) rows.fail("the header needs one fuel column: fuel_g_per_kWh or fuel_g_per_s");
  const bool bsfc = c[2] >= 0;
  const int c_f = bsfc ? c[2] : c[3];
  m.basis = bsfc ? FuelMap::Basis::bsfc : FuelMap::Basis::rate;
  std::size_t j = 0;  // the row's index within its speed
  while (rows.next()) {
    const double w = rows.number(c[0]), T = rows.number(c[1]), f = rows.number(c_f);
    if (!(w > 0.0 && w <= 1e5)) rows.fail(fmt::format("speed_rpm = {}: must be in (0, 100000]", w));
    if (!(std::abs(T) <= 1e6)) rows.fail(fmt::format("torque_Nm = {}: must be in [-1e6, 1e6]", T));
    if (bsfc ? !(f > 0.0 && f <= 1e5) : !(f >= 0.0 && f <= 1e5))
      rows.fail(fmt::format("{} = {}: must be in {}", rows.header()[std::size_t(c_f)], f, bsfc ? "(0, 100000]" : "[0, 100000]"));
    const double ws = w * units::rpm;
    if (m.speed.empty() || ws != m.speed.back()) {
      if (!m.speed.empty()) {
        if (!(ws > m.speed.back()))
          rows.fail(fmt::format("speed_rpm = {}: does not follow {} (rows go speed by speed, speeds increasing)", w,
                                m.speed.back() / units::rpm));
        if (j != m.torque.size())
          rows.fail(fmt::format("speed_rpm = {}: the speed before has {} torques, the first speed {} (a ragged grid)", w, j,
                                m.torque.size()));
      }
      m.speed.push_back(ws);
      j = 0;
    }
    if (m.speed.size() == 1) {
      if (!m.torque.empty() && !(T > m.torque.back()))
        rows.fail(fmt::format("torque_Nm = {}: does not follow {} (torques must increase within a speed)", T, m.torque.back()));
      m.torque.push_back(T);
    } else if (j >= m.torque.size() || T != m.torque[j]) {
      rows.fail(fmt::format("torque_Nm = {} at speed_rpm = {}: the first speed has {} here (every speed needs the same torques)", T, w,
                            j < m.torque.size() ? fmt::format("{}", m.torque[j]) : "no more rows"));
    }
    const double z = bsfc ? f * 1e-3 / 3.6e6 : f * 1e-3;  // g/kWh → kg/J, g/s → kg/s
    if (bsfc && !(z > 0.0)) rows.fail(fmt::format("fuel_g_per_kWh = {}: too small to be a BSFC", f));
    m.z.push_back(z);
    ++j;
  }
  if (m.speed.size() >= 2 && j != m.torque.size())
    throw ProblemError(fmt::format("{}: the last speed has {} torques, the first {} (a ragged grid)", one_line(path), j, m.torque.size()));
  if (m.speed.size() < 2 || m.torque.size() < 2)
    throw ProblemError(fmt::format("{}: a fuel map needs at least two speeds and two torques ({} × {} here)", one_line(path),
                                   m.speed.size(), m.torque.size()));
  return m;
}

void check_fuel_map(FuelMap& m, const EngineDynamics& e, const std::string& path) {
  const std::string f = one_line(path);
  // The speeds the full-load curve spans: a table's, or model two's from 0.5·ω_pt to 1.2·ω_pp.
  double lo, hi;
  if (e.model_two) {
    lo = 0.5 * e.model_two->w_pt;
    hi = std::min(1.2 * e.model_two->w_pp, e.model_two->w_pt + std::sqrt(e.model_two->C3() / -e.model_two->C2()));
  } else {
    lo = e.full_load.x.front();
    hi = e.full_load.x.back();
  }
  if (m.speed.front() > lo * 1.01 || m.speed.back() < hi * 0.99)
    throw ProblemError(fmt::format("{}: the map spans {:.0f}–{:.0f} rpm; the full-load curve {:.0f}–{:.0f} rpm (it must cover it "
                                   "within 1 %)",
                                   f, m.speed.front() / units::rpm, m.speed.back() / units::rpm, lo / units::rpm, hi / units::rpm));
  const double T_top = m.torque.back();
  std::vector<double> at;  // where the curve is checked: a table's breakpoints, model two's samples
  if (e.model_two)
    for (int k = 0; k <= 200; ++k) at.push_back(lo + (hi - lo) * k / 200);
  else
    at = e.full_load.x;
  for (double w : at) {
    const double T = e.full_load_torque(w);
    if (T > T_top * 1.01)
      throw ProblemError(fmt::format("{}: the map's torques end at {:g} N·m; the full-load curve reaches {:.0f} N·m at {:.0f} rpm "
                                     "(it must cover it within 1 %)",
                                     f, T_top, T, w / units::rpm));
  }
  m.above_full_load = 0;
  for (std::size_t i = 0; i < m.speed.size(); ++i)
    for (double T : m.torque)
      if (T > e.full_load_torque(m.speed[i])) ++m.above_full_load;
}

}  // namespace hmt::io

#include "hmt/io/study.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "hmt/io/gnuplot.hpp"
#include "hmt/io/toml_reader.hpp"
#include "hmt/units.hpp"

namespace hmt::io {

PowerRangeStudy parse_power_range(const std::string& text, const std::string& path) {
  const toml::table doc = parse_toml(text, path);
  PowerRangeStudy s;
  s.path = path;
  s.echo = to_json(doc);
  TableReader top(doc, path, "");
  s.name = top.optional_string("name").value_or("");
  s.description = top.optional_string("description").value_or("");
  s.source = top.optional_string("source").value_or("");
  s.machine.path = path;
  read_machine(top, s.machine, true);
  {
    TableReader e = top.table("engine");
    s.machine.engine.speed = e.positive("speed_rpm", 1e5) * units::rpm;
    e.done();
  }
  TableReader st = top.table("study");
  if (auto list = st.optional_numbers("power_kW")) {
    if (st.has("power_kW_from")) st.fail("power_kW_from", "give power_kW = [...] or power_kW_from/_to/_step, not both");
    for (std::size_t k = 0; k < list->size(); ++k) {
      if (!((*list)[k] > 0)) st.fail("power_kW", fmt::format("element {}: {} kW is not positive", k + 1, (*list)[k]));
      if ((*list)[k] > 1e5) st.fail("power_kW", fmt::format("element {}: {} kW is above 100000 kW (its physical range)", k + 1, (*list)[k]));
      s.powers.push_back((*list)[k] * units::kW);
    }
  } else {
    const double from = st.positive("power_kW_from", 1e5), to = st.positive("power_kW_to", 1e5), step = st.positive("power_kW_step", 1e5);
    if (!(to >= from)) st.fail("power_kW_to", "must not be below power_kW_from");
    if ((to - from) / step > 10000) st.fail("power_kW_step", "gives more than 10000 rows");
    for (int k = 0; from + k * step <= to * (1 + 1e-12); ++k) s.powers.push_back((from + k * step) * units::kW);
  }
  if (s.powers.empty()) st.fail("power_kW", "no powers");
  s.eps_1 = st.optional_number("eps_1").value_or(1.0);
  s.eps_2 = st.optional_number("eps_2").value_or(1.0);
  if (!(std::abs(s.eps_1) <= 1.0)) st.fail("eps_1", "must be in [-1, 1]");
  if (!(std::abs(s.eps_2) <= 1.0)) st.fail("eps_2", "must be in [-1, 1]");
  s.accessories = st.boolean("accessories", true);
  if (auto rows = st.optional_numbers("thesis_power_kW")) {
    const auto T = st.optional_numbers("thesis_torque_Nm"), e = st.optional_numbers("thesis_efficiency_pct");
    if (!T || !e || T->size() != rows->size() || e->size() != rows->size())
      st.fail("thesis_power_kW", "give thesis_power_kW, thesis_torque_Nm and thesis_efficiency_pct of one length");
    for (std::size_t k = 0; k < rows->size(); ++k) {
      if (!(std::abs((*rows)[k]) <= 1e5 && std::abs((*T)[k]) <= 1e7 && std::abs((*e)[k]) <= 1e3))
        st.fail("thesis_power_kW", fmt::format("row {}: beyond the physical range (|P| ≤ 1e5 kW, |T| ≤ 1e7 N·m, |η| ≤ 1000 %)", k + 1));
      s.thesis.push_back({(*rows)[k], (*T)[k], (*e)[k] / 100.0});
    }
  }
  st.done();
  top.done();
  return s;
}

PowerRangeStudy load_power_range(const std::string& path) { return parse_power_range(read_text_file(path, "problem file"), path); }

std::vector<PowerRangeRow> run_power_range(const PowerRangeStudy& s) {
  const double w = s.machine.engine.speed;
  const double r = s.machine.vehicle.wheel_radius, i_fr = s.machine.vehicle.final_drive;
  std::vector<PowerRangeRow> rows;
  for (double P : s.powers) {
    PowerRangeRow row{};
    row.power_kW = P / units::kW;
    row.torque_Nm = P / w;
    const double M_acc = s.accessories ? 20.0 + 0.0126 * w : 0.0;  // thesis eq 93 (notes §4)
    row.accessory_kW = M_acc * w / units::kW;
    const OperatingPoint<double> op =
        solve_forward(s.machine.transmission, w, s.eps_1, s.eps_2, Load::engine_torque, row.torque_Nm - M_acc);
    row.status = op.status == 0 ? "ok" : status_text(int(op.status));
    const double nan = std::nan("");
    row.transmission_efficiency = op.status == 0 ? op.P_out / op.P_in : nan;
    row.efficiency = op.status == 0 ? op.P_out / P : nan;
    row.hydrostatic_share = op.status == 0 ? std::abs(op.P_h) / op.P_in : nan;
    row.dp_bar = op.dp / units::bar;
    row.v_kmh = op.omega_o * r / i_fr / units::kmh;
    for (const ThesisRow& t : s.thesis)
      if (std::abs(t.power_kW - row.power_kW) < 1e-9 * row.power_kW) row.thesis = t;
    rows.push_back(row);
  }
  return rows;
}

nlohmann::json power_range_json(const PowerRangeStudy& s, const std::vector<PowerRangeRow>& rows) {
  nlohmann::json out = nlohmann::json::array();
  for (const PowerRangeRow& r : rows) {
    nlohmann::json j = {{"power_kW", r.power_kW},
                        {"torque_Nm", r.torque_Nm},
                        {"efficiency", number_or_null(r.efficiency)},
                        {"transmission_efficiency", number_or_null(r.transmission_efficiency)},
                        {"accessory_kW", r.accessory_kW},
                        {"hydrostatic_share", number_or_null(r.hydrostatic_share)},
                        {"dp_bar", number_or_null(r.dp_bar)},
                        {"v_kmh", number_or_null(r.v_kmh)},
                        {"status", r.status}};
    if (r.thesis) {
      j["thesis_torque_Nm"] = r.thesis->torque_Nm;
      j["thesis_efficiency"] = r.thesis->efficiency;
      // The transmission efficiency the thesis's figure implies when the accessories are
      // counted against the engine as here: η_thesis·P_e/(P_e − P_acc).
      j["thesis_implied_transmission_efficiency"] = r.thesis->efficiency * r.power_kW / (r.power_kW - r.accessory_kW);
    }
    out.push_back(j);
  }
  return {{"problem", s.path},
          {"name", s.name},
          {"source", s.source},
          {"engine_rpm", s.machine.engine.speed / units::rpm},
          {"eps_1", s.eps_1},
          {"eps_2", s.eps_2},
          {"accessories", s.accessories},
          {"rows", out},
          {"inputs", s.echo}};
}

std::vector<CyclePhase> cycle_phases(const CycleProblem& p, const CycleRun& run) {
  const SimulationResult<double>& r = run.result;
  const std::size_t nc = r.columns.size();
  const auto col = [&](const char* name) {
    for (std::size_t j = 0; j < nc; ++j)
      if (r.columns[j].name == name) return j;
    throw std::logic_error(std::string("no series column ") + name);
  };
  const std::size_t c_t = col("t_s"), c_in = col("P_in_kW"), c_out = col("P_out_kW"), c_h = col("P_h_kW"), c_v = col("v_kmh");
  const std::size_t rows = nc ? r.rows.size() / nc : 0;
  const auto at = [&](std::size_t i, std::size_t j) { return r.rows[i * nc + j]; };
  double peak = 0;
  for (std::size_t i = 0; i < rows; ++i) peak = std::max(peak, at(i, c_in));
  std::vector<double> cuts{0.0};
  for (double x : p.cycle.schedules.eps_1.x)
    if (x > cuts.back() + 1e-9 && x < r.totals.t_end - 1e-9) cuts.push_back(x);
  cuts.push_back(r.totals.t_end);
  std::vector<CyclePhase> out;
  for (std::size_t k = 0; k + 1 < cuts.size(); ++k) {
    CyclePhase ph{cuts[k], cuts[k + 1], p.cycle.schedules.eps_1(cuts[k]), p.cycle.schedules.eps_1(cuts[k + 1]),
                  std::nan(""), std::nan(""), std::nan(""), std::nan(""), ""};
    double e_in = 0, e_out = 0, e_h = 0, lo = 1e300;
    for (std::size_t i = 0; i + 1 < rows; ++i) {
      const double t0 = at(i, c_t), t1 = at(i + 1, c_t);
      if (t0 < ph.t_start - 1e-9 || t1 > ph.t_end + 1e-9) continue;
      const double dt = t1 - t0;  // trapezoids between output instants
      e_in += 0.5 * (at(i, c_in) + at(i + 1, c_in)) * dt;
      e_out += 0.5 * (at(i, c_out) + at(i + 1, c_out)) * dt;
      e_h += 0.5 * (std::abs(at(i, c_h)) + std::abs(at(i + 1, c_h))) * dt;
      if (at(i + 1, c_in) > 0.01 * peak) lo = std::min(lo, at(i + 1, c_out) / at(i + 1, c_in));
      ph.v_end_kmh = at(i + 1, c_v) / r.columns[c_v].unit;  // rows hold SI values
    }
    if (e_in > 0) {
      ph.efficiency = e_out / e_in;
      ph.hydrostatic_share = e_h / e_in;
    }
    if (lo < 1e300) ph.efficiency_min = lo;
    const double d = ph.eps_1_end - ph.eps_1_start;
    ph.label = k == 0 && d == 0 ? "start" : d > 0 ? "accelerate" : d < 0 ? "decelerate" : "uniform";
    out.push_back(ph);
  }
  return out;
}

nlohmann::json working_cycle_json(const CycleProblem& p, const CycleRun& run, const std::vector<CyclePhase>& phases,
                                  std::optional<double> thesis_min_efficiency) {
  nlohmann::json rows = nlohmann::json::array();
  for (const CyclePhase& ph : phases) {
    nlohmann::json j = {{"phase", ph.label},
                        {"t_start_s", ph.t_start},
                        {"t_end_s", ph.t_end},
                        {"eps_1_start", ph.eps_1_start},
                        {"eps_1_end", ph.eps_1_end},
                        {"efficiency", number_or_null(ph.efficiency)},
                        {"efficiency_min", number_or_null(ph.efficiency_min)},
                        {"hydrostatic_share", number_or_null(ph.hydrostatic_share)},
                        {"v_end_kmh", number_or_null(ph.v_end_kmh)}};
    if (thesis_min_efficiency) j["thesis_efficiency_min"] = *thesis_min_efficiency;
    rows.push_back(j);
  }
  nlohmann::json j = {{"problem", p.path}, {"name", p.name}, {"source", p.source}, {"phases", rows}, {"totals", totals_json(p, run)}};
  if (thesis_min_efficiency) j["thesis_claim"] = fmt::format("transmission efficiency above {:.0f} % during the whole cycle (§6.8)", 100 * *thesis_min_efficiency);
  return j;
}

}  // namespace hmt::io

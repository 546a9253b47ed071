#include "hmt/io/cycle_run.hpp"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "hmt/io/gnuplot.hpp"
#include "hmt/units.hpp"

namespace hmt::io {

CycleRun run_cycle(const CycleProblem& p, std::function<void(double)> progress, const std::atomic<bool>* cancel) {
  SimulationOptions o = p.options;
  o.cancel = cancel;
  const auto t0 = std::chrono::steady_clock::now();
  const double share = p.error_estimate && p.options.method == SimulationOptions::Method::dynamic ? 2.0 / 3.0 : 1.0;  // the second run takes half the steps
  if (progress) o.progress = [&](double f) { progress(f * share); };
  CycleRun run{simulate(p.spec, p.cycle, o), 0.0, std::nullopt};
  run.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // The step error estimate is the dynamic run's (the quasi-static mode has no time step to halve).
  if (p.error_estimate && run.result.ok() && p.options.method == SimulationOptions::Method::dynamic) {
    SimulationOptions o2 = o;
    o2.integrator.step *= 2.0;
    o2.output_interval = 0.0;
    if (progress) o2.progress = [&](double f) { progress(share + f * (1.0 - share)); };
    const SimulationResult<double> coarse = simulate(p.spec, p.cycle, o2);
    const double E = run.result.totals.E[energy::engine];
    if (coarse.ok() && E > 0) run.step_error_estimate = std::abs(E - coarse.totals.E[energy::engine]) / 3.0 / E;
  }
  return run;
}

void write_series_csv(std::ostream& out, const CycleRun& run) {
  const auto& cols = run.result.columns;
  for (std::size_t j = 0; j < cols.size(); ++j) out << (j ? "," : "") << cols[j].name;
  out << "\n";
  const std::size_t n = cols.size();
  for (std::size_t i = 0; n && i < run.result.rows.size() / n; ++i) {
    for (std::size_t j = 0; j < n; ++j) {
      const double v = run.result.rows[i * n + j] / cols[j].unit;
      if (j) out << ',';
      if (std::isfinite(v)) out << fmt::format("{:.9g}", v);
    }
    out << "\n";
  }
}

FuelFigures fuel_figures(const CycleProblem& p, const CycleTotals<double>& T) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  FuelFigures f{"no_map", nan, nan, nan, nan};
  if (!p.spec.engine.fuel_map) return f;
  f.fuel_g = T.E[energy::fuel] * 1e3;
  const double d = T.E[energy::distance];
  if (d >= 1.0) f.L_per_100km = (f.fuel_g * 1e-3 / p.fuel_density * 1e3) / (d / 1e5);
  if (T.E[energy::engine] > 0) f.bsfc_mean = f.fuel_g / (T.E[energy::engine] / 3.6e6);
  f.outside_share = T.fuelled_time > 0 ? T.fuel_outside_time / T.fuelled_time : 0.0;
  f.status = f.outside_share > 0 ? "outside_map" : "ok";
  return f;
}

nlohmann::json control_json(const CycleProblem& p) {
  const EngineControl& c = p.cycle.control;
  nlohmann::json j;
  j["strategy"] = c.strategy == EngineControl::Strategy::operating_line ? "operating_line" : "set_speed";
  if (const auto& m = p.spec.engine.fuel_map) {
    j["fuel_map"] = {{"file", p.fuel_map_file.empty() ? "inline bsfc_… keys" : p.fuel_map_file},
                     {"basis", m->basis == FuelMap::Basis::rate ? "fuel_g_per_s" : "fuel_g_per_kWh"},
                     {"points", m->z.size()},
                     {"above_full_load", m->above_full_load}};
  }
  if (c.strategy == EngineControl::Strategy::operating_line) {
    const OperatingLine& l = c.line;
    nlohmann::json P = nlohmann::json::array(), w = P, T = P, b = P;
    for (std::size_t k = 0; k < l.power.size(); ++k) {
      P.push_back(l.power[k] / units::kW);
      w.push_back(l.speed[k] / units::rpm);
      T.push_back(l.torque[k]);
      b.push_back(l.fuel_rate[k] / l.power[k] * 3.6e9);
    }
    j["min_speed_rpm"] = c.omega_lo / units::rpm;
    j["max_speed_rpm"] = c.omega_hi / units::rpm;
    j["speed_rate_rpm_per_s"] = c.rate / units::rpm;
    j["power_reserve_pct"] = c.reserve * 100.0;
    j["operating_line"] = {{"power_kW", P}, {"speed_rpm", w}, {"torque_Nm", T}, {"bsfc_g_kWh", b}};
  }
  return j;
}

nlohmann::json totals_json(const CycleProblem& p, const CycleRun& run) {
  const CycleTotals<double>& T = run.result.totals;
  nlohmann::json losses = nlohmann::json::object();
  for (int k = kFirstLoss; k <= kLastLoss; ++k) losses[energy_name(k)] = T.E[k];
  nlohmann::json j;
  j["method"] = p.options.method == SimulationOptions::Method::dynamic ? "dynamic" : "quasi_static";
  j["t_end_s"] = T.t_end;
  j["E_engine_J"] = T.E[energy::engine];
  j["E_out_J"] = T.E[energy::trans_out];
  j["E_in_J"] = T.E[energy::trans_in];
  j["E_back_J"] = T.E[energy::trans_back];
  j["E_loss_J"] = T.loss_total;
  j["E_loss_transmission_J"] = T.loss_transmission;
  j["losses"] = losses;
  j["work"] = {{"load", T.E[energy::work_load]}, {"draft", T.E[energy::work_draft]}, {"grade", T.E[energy::work_grade]}};
  j["delta_kinetic_J"] = T.kinetic_end - T.kinetic_start;
  j["delta_hydraulic_J"] = T.hydraulic_end - T.hydraulic_start;
  j["energy_balance_residual_J"] = T.residual;
  j["energy_balance_error"] = T.E[energy::engine] > 0 ? T.residual / T.E[energy::engine] : 0.0;
  j["step_error_estimate"] = number_or_null(run.step_error_estimate.value_or(std::numeric_limits<double>::quiet_NaN()));
  j["eta_cycle"] = T.eta_cycle;
  j["E_brake_driving_J"] = T.E[energy::brake_driving];
  j["E_engine_back_J"] = T.E[energy::engine_back];
  j["distance_m"] = T.E[energy::distance];
  j["net_distance_m"] = T.E[energy::net_distance];
  if (p.cycle.trace) {
    j["trace_distance_m"] = T.trace_distance;
    j["speed_error_rms_kmh"] = T.t_end > 0 ? std::sqrt(std::max(T.speed_error_sq, 0.0) / T.t_end) / units::kmh : 0.0;
    j["speed_error_max_kmh"] = T.speed_error_max / units::kmh;
    j["speed_error_rms_following_kmh"] = T.free_time > 0 ? std::sqrt(T.free_error_sq / T.free_time) / units::kmh : 0.0;
    j["rollback_m"] = T.rollback;
    nlohmann::json lim = nlohmann::json::object();
    lim["lagging"] = T.t_end > 0 ? T.lag_time / T.t_end : 0.0;
    for (int k = 0; k < kLimits; ++k) lim[limit_name(k)] = T.t_end > 0 ? T.limited_time[k] / T.t_end : 0.0;
    j["limited"] = lim;
  }
  j["dp_max_bar"] = T.dp_max / units::bar;
  j["relief_flow_max_Lmin"] = T.relief_flow_max / units::lpm;
  j["pump_speed_max_rpm"] = T.omega_1_max / units::rpm;
  j["motor_speed_max_rpm"] = T.omega_2_max / units::rpm;
  j["engine_speed_min_rpm"] = T.omega_e_min / units::rpm;
  const FuelFigures f = fuel_figures(p, T);
  j["fuel_status"] = f.status;
  j["fuel_g"] = number_or_null(f.fuel_g);
  j["fuel_L_per_100km"] = number_or_null(f.L_per_100km);
  j["bsfc_mean_g_kWh"] = number_or_null(f.bsfc_mean);
  j["fuel_density_kg_L"] = p.fuel_density / 1e3;
  j["fuel_outside_map_share"] = number_or_null(f.outside_share);
  j["steps"] = run.result.stats.steps;
  j["halvings"] = run.result.stats.halvings;
  j["rhs_evaluations"] = run.result.stats.rhs;
  j["wall_s"] = run.wall_s;
  j["real_time_factor"] = run.wall_s > 0 ? T.t_end / run.wall_s : 0.0;
  return j;
}

nlohmann::json run_json(const CycleProblem& p, const CycleRun& run) {
  nlohmann::json j;
  j["problem"] = {{"file", p.path}, {"name", p.name}, {"description", p.description}, {"source", p.source}, {"input", p.echo}};
  j["status"] = to_string(run.result.status);
  if (!run.result.message.empty()) j["message"] = run.result.message;
  j["totals"] = totals_json(p, run);
  j["engine_control"] = control_json(p);
  nlohmann::json cols = nlohmann::json::array();
  for (const auto& c : run.result.columns) cols.push_back(c.name);
  nlohmann::json rows = nlohmann::json::array();
  const std::size_t n = run.result.columns.size();
  for (std::size_t i = 0; n && i < run.result.rows.size() / n; ++i) {
    nlohmann::json r = nlohmann::json::array();
    for (std::size_t k = 0; k < n; ++k) r.push_back(number_or_null(run.result.rows[i * n + k] / run.result.columns[k].unit));
    rows.push_back(std::move(r));
  }
  j["series"] = {{"columns", cols}, {"rows", rows}};
  return j;
}

std::string cycle_summary(const CycleProblem& p, const CycleRun& run) {
  const CycleTotals<double>& T = run.result.totals;
  std::ostringstream o;
  const double E = T.E[energy::engine];
  o << fmt::format("{}\n", p.name.empty() ? p.path : p.name);
  if (!p.source.empty()) o << fmt::format("  source   {}\n", p.source);
  if (p.options.method == SimulationOptions::Method::quasi_static)
    o << fmt::format("  run      quasi-static: {:.1f} s in {} intervals ({} steady solves), {:.4f} s wall, {:.0f}× real time, status {}\n",
                     T.t_end, run.result.stats.steps, run.result.stats.rhs, run.wall_s,
                     run.wall_s > 0 ? T.t_end / run.wall_s : 0.0, to_string(run.result.status));
  else
    o << fmt::format("  run      {:.1f} s in {} steps ({} halved), {:.3f} s wall, {:.0f}× real time, status {}\n", T.t_end,
                     run.result.stats.steps, run.result.stats.halvings, run.wall_s, run.wall_s > 0 ? T.t_end / run.wall_s : 0.0,
                     to_string(run.result.status));
  const EngineControl& ctl = p.cycle.control;
  if (ctl.strategy == EngineControl::Strategy::operating_line)
    o << fmt::format("  engine   {:.1f} kJ delivered; speed on the fuel map's minimum-fuel line ({:.0f}–{:.0f} rpm, "
                     "≤ {:.0f} rpm/s, {:.0f} % power reserve), at least {:.0f} rpm\n",
                     E / 1e3, ctl.omega_lo / units::rpm, ctl.omega_hi / units::rpm, ctl.rate / units::rpm, 100 * ctl.reserve,
                     T.omega_e_min / units::rpm);
  else
    o << fmt::format("  engine   {:.1f} kJ delivered at its set speed\n", E / 1e3);
  const FuelFigures f = fuel_figures(p, T);
  const auto num = [](double x, const char* spec) { return std::isfinite(x) ? fmt::format(fmt::runtime(spec), x) : std::string("-"); };
  if (const auto& m = p.spec.engine.fuel_map) {
    o << fmt::format("  fuel     {} g, {} L/100 km (at {:.3f} kg/L), mean BSFC {} g/kWh; none while motored (fuel cut)\n",
                     num(f.fuel_g, "{:.1f}"), num(f.L_per_100km, "{:.2f}"), p.fuel_density / 1e3, num(f.bsfc_mean, "{:.1f}"));
    o << fmt::format("  map      {}: {} points{}; outside it {:.1f} % of the fuelled time{}\n",
                     p.fuel_map_file.empty() ? std::string("inline bsfc_… keys") : std::filesystem::path(p.fuel_map_file).filename().string(),
                     m->z.size(),
                     m->above_full_load > 0 ? fmt::format(", {} above the full-load curve (not operating points)", m->above_full_load) : "",
                     100 * f.outside_share, f.outside_share > 0 ? " (its edge values stood in)" : "");
  } else {
    o << "  fuel     - (no fuel map: give [engine] fuel_map)\n";
  }
  o << fmt::format("  trans.   {:.1f} kJ in, {:.1f} kJ out, {:.1f} kJ back from the wheels, losses {:.1f} kJ, η_cycle {:.4f}\n",
                   T.E[energy::trans_in] / 1e3, T.E[energy::trans_out] / 1e3, T.E[energy::trans_back] / 1e3,
                   T.loss_transmission / 1e3, T.eta_cycle);
  o << "  losses  ";
  for (int k = kFirstLoss; k <= kLastLoss; ++k)
    if (std::abs(T.E[k]) > 1e-6 * std::max(E, 1.0)) o << fmt::format(" {} {:.2f} kJ;", energy_name(k), T.E[k] / 1e3);
  o << "\n";
  o << fmt::format("  audit    E_engine = ΔKE {:.2f} + ΔE_hyd {:.3f} + work {:.2f} + losses {:.2f} kJ; residual {:.3g} J ({:.2e} of E_engine)\n",
                   (T.kinetic_end - T.kinetic_start) / 1e3, (T.hydraulic_end - T.hydraulic_start) / 1e3,
                   (T.E[energy::work_load] + T.E[energy::work_draft] + T.E[energy::work_grade]) / 1e3, T.loss_total / 1e3,
                   T.residual, E > 0 ? T.residual / E : 0.0);
  if (p.options.method == SimulationOptions::Method::quasi_static)
    o << "  accuracy quasi-static on the trace's grid: no time step to halve (no step error estimate); the dynamic run "
         "(--method dynamic) is its reference\n";
  else
    o << fmt::format("  accuracy step error of E_engine {} (twice the step, Richardson); the audit's residual measures the "
                     "model's consistency, not this\n",
                     run.step_error_estimate ? fmt::format("≈ {:.1e}", *run.step_error_estimate) : std::string("-"));
  o << fmt::format("  brakes   {:.1f} kJ, of which {:.2f} kJ while the transmission drove; {:.1f} kJ driven back into the engine\n",
                   T.E[energy::brakes] / 1e3, T.E[energy::brake_driving] / 1e3, T.E[energy::engine_back] / 1e3);
  o << fmt::format("  peaks    |Δp| {:.1f} bar, pump {:.0f} rpm, motor {:.0f} rpm, relief {:.2f} L/min; engine ≥ {:.0f} rpm\n",
                   T.dp_max / units::bar, T.omega_1_max / units::rpm, T.omega_2_max / units::rpm,
                   T.relief_flow_max / units::lpm, T.omega_e_min / units::rpm);
  o << fmt::format("  distance {:.1f} m (net {:.1f} m)", T.E[energy::distance], T.E[energy::net_distance]);
  if (p.cycle.trace)
    o << fmt::format("; trace {:.1f} m; speed error RMS {:.2f} km/h, max {:.2f} km/h", T.trace_distance,
                     T.t_end > 0 ? std::sqrt(std::max(T.speed_error_sq, 0.0) / T.t_end) / units::kmh : 0.0,
                     T.speed_error_max / units::kmh);
  o << "\n";
  if (p.cycle.trace && T.t_end > 0) {
    if (T.rollback > 0.01) o << fmt::format("  rollback {:.2f} m against the trace's direction (the brakes could not hold)\n", T.rollback);
    if (T.lag_time > 0) {
      int top = 0;
      for (int k = 1; k < kLimits; ++k)
        if (T.limited_time[k] > T.limited_time[top]) top = k;
      std::string causes;
      for (int k = 0; k < kLimits; ++k)
        if (T.limited_time[k] > 0) causes += fmt::format("{}{} {:.1f} %", causes.empty() ? "" : ", ", limit_name(k), 100 * T.limited_time[k] / T.t_end);
      if (T.limited_time[top] > 0)
        o << fmt::format("  warning  the machine lagged the trace by > {:.1f} km/h for {:.1f} % of the time, mostly limited by {} ({})\n",
                         kLagThreshold / units::kmh, 100 * T.lag_time / T.t_end, limit_name(top), causes);
      else
        o << fmt::format("  lag      {:.1f} % of the time > {:.1f} km/h behind the trace, with no limit reached (the driver's response)\n",
                         100 * T.lag_time / T.t_end, kLagThreshold / units::kmh);
    }
  }
  if (!run.result.message.empty()) o << "  note     " << run.result.message << "\n";
  return o.str();
}

std::optional<std::vector<std::string>> plot_cycle(const CycleProblem& p, const CycleRun& run, const std::string& csv,
                                                   const std::string& prefix, std::string& why) {
  if (!gnuplot_found(why)) return std::nullopt;
  const std::string title = p.name.empty() ? p.path : p.name;
  const std::string script = prefix + "_plots.gp", series = prefix + "_series.png", energy = prefix + "_energy.png";
  const std::string energy_dat = prefix + "_energy.dat";
  {
    std::ofstream d(energy_dat);
    const CycleTotals<double>& T = run.result.totals;
    for (int k = kFirstLoss; k <= kLastLoss; ++k)
      if (std::abs(T.E[k]) > 0) d << fmt::format("\"{}\" {:.9g}\n", energy_name(k), T.E[k] / 1e3);
    d << fmt::format("\"work_load\" {:.9g}\n\"work_draft\" {:.9g}\n\"work_grade\" {:.9g}\n", T.E[energy::work_load] / 1e3,
                     T.E[energy::work_draft] / 1e3, T.E[energy::work_grade] / 1e3);
    d << fmt::format("\"Δ kinetic\" {:.9g}\n", (T.kinetic_end - T.kinetic_start) / 1e3);
  }
  std::ofstream gp(script);
  if (!gp) {
    why = "cannot write " + script;
    return std::nullopt;
  }
  const std::string c = csv;
  gp << "set datafile separator ','\nset datafile columnheaders\nset datafile missing ''\n"
     << "set terminal pngcairo size 1100,1400 font 'sans,10'\nset grid\nset key outside right top\n"
     << fmt::format("set output '{}'\nset multiplot layout 6,1 title \"{}\" noenhanced\nset xlabel 't [s]'\n", series, title)
     << "set ylabel 'v [km/h]'\n"
     << fmt::format("plot '{0}' using 't_s':'v_kmh' with lines lw 2 title 'vehicle'{1}\n", c,
                    p.cycle.trace ? fmt::format(", '{}' using 't_s':'v_ref_kmh' with lines lw 1 dt 2 title 'trace'", c) : "")
     << "set ylabel 'Δp [bar]'\n"
     << fmt::format("plot '{0}' using 't_s':'dp_bar' with lines lw 2 title 'Δp'\n", c)
     << "set ylabel 'setting'\n"
     << fmt::format("plot '{0}' using 't_s':'eps_1' with lines lw 2 title 'ε_1', '{0}' using 't_s':'eps_2' with lines lw 2 title 'ε_2', "
                    "'{0}' using 't_s':'eps_1_cmd' with lines dt 2 title 'ε_1 cmd', '{0}' using 't_s':'eps_2_cmd' with lines dt 2 title 'ε_2 cmd'\n", c)
     << "set ylabel 'engine [rpm]'\n"
     << fmt::format("plot '{0}' using 't_s':'engine_rpm' with lines lw 2 title 'engine', '{0}' using 't_s':'engine_set_rpm' with lines dt 2 title 'set'\n", c)
     << "set ylabel 'η, P_h/P_{in}'\nset yrange [-0.5:1.5]\n"
     << fmt::format("plot '{0}' using 't_s':'eta' with lines lw 2 title 'η', '{0}' using 't_s':(column('P_in_kW') != 0 ? column('P_h_kW')/column('P_in_kW') : NaN) with lines lw 1 title 'P_h/P_{{in}}'\n", c)
     << "set yrange [*:*]\nset ylabel 'power [kW]'\n"
     << fmt::format("plot '{0}' using 't_s':'P_engine_kW' with lines lw 2 title 'engine', '{0}' using 't_s':'P_out_kW' with lines lw 1 title 'output', "
                    "'{0}' using 't_s':'P_h_kW' with lines lw 1 title 'hydrostatic'\n", c)
     << "unset multiplot\n"
     << "set terminal pngcairo size 1000,600 font 'sans,10'\n"
     << fmt::format("set output '{}'\nset title \"Energy by component — {}\" noenhanced\n", energy, title)
     << "set datafile separator whitespace\nunset xlabel\nset ylabel 'energy [kJ]'\nset style fill solid 0.6\nset boxwidth 0.7\n"
     << "set xtics rotate by -45 noenhanced\nunset key\n"
     << fmt::format("plot '{}' using 0:2:xtic(1) with boxes\n", energy_dat);
  std::vector<std::string> pngs{series, energy};
  if (const auto& m = p.spec.engine.fuel_map) {
    // The engine's map: BSFC contours within the full-load curve, the curve, the operating
    // line (under that strategy) and where the engine ran (fuelled points of the series).
    const std::string map_dat = prefix + "_engine_map.dat", curves_dat = prefix + "_engine_curves.dat",
                      contours_dat = prefix + "_engine_contours.dat", map_png = prefix + "_engine_map.png";
    const EngineDynamics& e = p.spec.engine;
    {
      std::ofstream d(map_dat);
      for (std::size_t i = 0; i < m->speed.size(); ++i) {
        const double w = m->speed[i];
        for (std::size_t j = 0; j < m->torque.size(); ++j) {
          const double T = m->torque[j];
          // The whole grid (gnuplot contours a full grid only); above the full-load curve it is painted over.
          const double b = T > 0 ? m->rate(w, T) / (T * w) * 3.6e9 : 1e4;
          d << fmt::format("{:.6g} {:.6g} {:.6g}\n", w / units::rpm, T, std::min(b, 1e4));
        }
        d << "\n";
      }
    }
    {
      std::ofstream d(curves_dat);
      const double lo = m->speed.front(), hi = m->speed.back();
      for (int k = 0; k <= 200; ++k) {
        const double w = lo + (hi - lo) * k / 200;
        d << fmt::format("{:.6g} {:.6g}\n", w / units::rpm, e.full_load_torque(w));
      }
      d << "\n\n";
      const OperatingLine& l = p.cycle.control.line;
      if (p.cycle.control.strategy == EngineControl::Strategy::operating_line)
        for (std::size_t k = 0; k < l.power.size(); ++k) d << fmt::format("{:.6g} {:.6g}\n", l.speed[k] / units::rpm, l.torque[k]);
      else
        d << "NaN NaN\n";
      // Where the engine ran: its fuelled points of the series.
      d << "\n\n";
      const auto& cols = run.result.columns;
      const auto col = [&](const char* n) {
        return std::size_t(std::find_if(cols.begin(), cols.end(), [&](const SeriesColumn& x) { return x.name == n; }) - cols.begin());
      };
      const std::size_t nc = cols.size(), i_w = col("engine_rpm"), i_T = col("T_engine_Nm"), i_u = col("fuel_fraction");
      bool any = false;
      if (i_w < nc && i_T < nc && i_u < nc)
        for (std::size_t r = 0; r + 1 <= run.result.rows.size() / nc; ++r) {
          const double* row = run.result.rows.data() + r * nc;
          if (row[i_u] > 0 && row[i_T] > 0) {
            d << fmt::format("{:.6g} {:.6g}\n", row[i_w] / cols[i_w].unit, row[i_T] / cols[i_T].unit);
            any = true;
          }
        }
      if (!any) d << "NaN NaN\n";
    }
    gp << "reset\nset datafile missing 'NaN'\nset datafile separator whitespace\nset datafile nocolumnheaders\n"
       << "set contour base\nset cntrparam levels discrete 205,210,215,220,230,240,250,270,300,350,420\nunset surface\n"
       << fmt::format("set table '{}'\nsplot '{}' using 1:2:3 with lines notitle\nunset table\nunset contour\n", contours_dat, map_dat)
       << "set terminal pngcairo size 1000,700 font 'sans,10'\n"
       << fmt::format("set output '{}'\nset title \"Engine map and operating points — {}\" noenhanced\n", map_png, title)
       << "set xlabel 'engine speed [rpm]'\nset ylabel 'brake torque [N·m]'\nset grid\nset key below horizontal\n"
       << fmt::format("set xrange [{:.0f}:{:.0f}]\nset yrange [0:{:.0f}]\n", m->speed.front() / units::rpm, m->speed.back() / units::rpm,
                       1.08 * m->torque.back())
       << fmt::format("plot '{0}' using 1:2 with lines lc rgb '#999999' title 'BSFC [g/kWh]', "
                      "'{0}' using 1:2:3 every 25 with labels font ',8' tc rgb '#555555' notitle, "
                      "'{1}' index 0 using 1:2:({2:.6g}) with filledcurves lc rgb 'white' fs solid 1.0 notitle, "
                      "'{1}' index 0 using 1:2 with lines lw 3 lc rgb 'black' title 'full load', "
                      "'{1}' index 2 using 1:2 with points pt 7 ps 0.4 lc rgb '#1f77b4' title 'engine (fuelled, every output interval)', "
                      "'{1}' index 1 using 1:2 with lines lw 3 lc rgb '#d62728' title 'minimum-fuel line'\n",
                      contours_dat, curves_dat, 1.08 * m->torque.back());
    pngs.push_back(map_png);
  }
  gp.close();
  if (!run_gnuplot(script, why)) return std::nullopt;
  return pngs;
}

}  // namespace hmt::io

#include "hmt/io/cycle_run.hpp"

#include <chrono>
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
  const double share = p.error_estimate ? 2.0 / 3.0 : 1.0;  // the second run takes half the steps
  if (progress) o.progress = [&](double f) { progress(f * share); };
  CycleRun run{simulate(p.spec, p.cycle, o), 0.0, std::nullopt};
  run.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (p.error_estimate && run.result.ok()) {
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

nlohmann::json totals_json(const CycleProblem& p, const CycleRun& run) {
  const CycleTotals<double>& T = run.result.totals;
  nlohmann::json losses = nlohmann::json::object();
  for (int k = kFirstLoss; k <= kLastLoss; ++k) losses[energy_name(k)] = T.E[k];
  nlohmann::json j;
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
  if (p.spec.engine.bsfc) j["fuel_g"] = T.E[energy::fuel] * 1e3;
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
  o << fmt::format("  run      {:.1f} s in {} steps ({} halved), {:.3f} s wall, {:.0f}× real time, status {}\n", T.t_end,
                   run.result.stats.steps, run.result.stats.halvings, run.wall_s, run.wall_s > 0 ? T.t_end / run.wall_s : 0.0,
                   to_string(run.result.status));
  o << fmt::format("  engine   {:.1f} kJ delivered{}\n", E / 1e3,
                   p.spec.engine.bsfc ? fmt::format(", {:.1f} g fuel", T.E[energy::fuel] * 1e3) : "");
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
  gp.close();
  if (!run_gnuplot(script, why)) return std::nullopt;
  return std::vector<std::string>{series, energy};
}

}  // namespace hmt::io

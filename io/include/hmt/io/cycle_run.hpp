#pragma once
// A work-cycle run of a problem file and its outputs: the time series (CSV, JSON on
// request), the totals with the energy audit (JSON), a text summary and gnuplot diagrams.
#include <functional>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hmt/io/cycle_problem.hpp"

namespace hmt::io {

struct CycleRun {
  SimulationResult<double> result;
  double wall_s = 0;             // of the run (the estimate's second run not included)
  // |E_engine(h) − E_engine(2h)|/3 / E_engine(h): the step error of the engine energy by
  // Richardson's estimate for the method's order 2, from a second run at twice the step.
  std::optional<double> step_error_estimate;
};

// Runs the problem's cycle (and, with error_estimate, again at twice the step, without its
// time series); progress(fraction) about a hundred times, cancel stops it.
CycleRun run_cycle(const CycleProblem& p, std::function<void(double)> progress = {},
                   const std::atomic<bool>* cancel = nullptr);

// The fuel figures of a run: status "ok", "outside_map" (the engine ran outside the map for
// a share of its fuelled time) or "no_map" (then the numbers are NaN); fuel [g], per 100 km
// of path at the problem's fuel density, and the mean BSFC over the engine's positive work.
struct FuelFigures {
  std::string status;
  double fuel_g, L_per_100km, bsfc_mean, outside_share;
};
FuelFigures fuel_figures(const CycleProblem& p, const CycleTotals<double>& T);
// The engine's control: strategy, the fuel map's provenance and, on the operating line, the
// line itself (power_kW, speed_rpm, torque_Nm, bsfc_g_kWh) and its limits.
nlohmann::json control_json(const CycleProblem& p);

// The time series, one row per output interval, in the units named in the header.
void write_series_csv(std::ostream& out, const CycleRun& run);
// The totals (contract of `hmt simulate --format json`): t_end_s, E_engine_J, E_out_J,
// E_loss_J, losses {component: J}, eta_cycle, energy_balance_error, distance_m, trace
// figures, dp_max_bar, fuel_g, steps, wall_s, and more.
nlohmann::json totals_json(const CycleProblem& p, const CycleRun& run);
// totals_json plus the problem, status and the time series (columns and rows).
nlohmann::json run_json(const CycleProblem& p, const CycleRun& run);
std::string cycle_summary(const CycleProblem& p, const CycleRun& run);

// Diagrams from the CSV: speed against the trace, Δp, settings, engine speed, efficiency
// and power split over time, and the energy by component. nullopt (why) without gnuplot.
std::optional<std::vector<std::string>> plot_cycle(const CycleProblem& p, const CycleRun& run, const std::string& csv_path,
                                                   const std::string& prefix, std::string& why);

}  // namespace hmt::io

#pragma once
// The thesis's chapter-6 studies (Sun 2011, §6.8 and §6.9) as data in, rows out, with the
// thesis's own figures beside ours where the problem file gives them.
//
// Power range (table 6.5): the engine at one speed delivering each power of a list into the
// transmission at held settings, steady state (the dynamic model's held-input limit, which
// equals the steady solve: tests/test_dynamics.cpp). The engine's accessories (thesis eq 93,
// notes §4) take their torque first. efficiency = P_out/P_engine (what the thesis's table
// counts, see README), beside the transmission's own P_out/P_in.
//
// Working cycle (table 6.3): the cycle problem's run, split into the phases of its ε_1
// schedule (each segment between breakpoints), with each phase's efficiency by energy
// (∫P_out/∫P_in), its lowest instantaneous efficiency and the hydrostatic share.
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hmt/io/cycle_run.hpp"
#include "hmt/io/problem.hpp"

namespace hmt::io {

struct ThesisRow {
  double power_kW, torque_Nm, efficiency;  // efficiency as a fraction
};

struct PowerRangeStudy {
  std::string path, name, description, source;
  SteadyProblem machine;          // the transmission and the engine speed ([engine] speed_rpm)
  std::vector<double> powers;     // engine powers [W]
  double eps_1 = 1.0, eps_2 = 1.0;  // held settings
  bool accessories = true;        // thesis eq 93 at the engine speed
  std::vector<ThesisRow> thesis;  // [study] thesis_table: the thesis's rows, for the comparison
  nlohmann::json echo;
};

struct PowerRangeRow {
  double power_kW, torque_Nm, accessory_kW;
  double efficiency;               // P_out / P_engine
  double transmission_efficiency;  // P_out / P_in (P_in = P_engine − accessories)
  double hydrostatic_share;        // P_h / P_in
  double dp_bar, v_kmh;
  std::string status;              // "ok" or why the point has no solution
  std::optional<ThesisRow> thesis;  // the thesis's row at this power, if given
};

// [study] keys: power_kW = [..] or power_kW_from/_to/_step, eps_1, eps_2, accessories,
// thesis_table = [[P_kW, T_Nm, efficiency_pct], …]. ProblemError on bad input.
PowerRangeStudy load_power_range(const std::string& path);
PowerRangeStudy parse_power_range(const std::string& text, const std::string& path);
std::vector<PowerRangeRow> run_power_range(const PowerRangeStudy& s);
nlohmann::json power_range_json(const PowerRangeStudy& s, const std::vector<PowerRangeRow>& rows);

struct CyclePhase {
  double t_start, t_end, eps_1_start, eps_1_end;
  double efficiency;          // ∫P_out dt / ∫P_in dt over the phase (NaN when no power went in)
  double efficiency_min;      // lowest P_out/P_in at the output instants where P_in > 1 % of its peak
  double hydrostatic_share;   // ∫P_h dt / ∫P_in dt
  double v_end_kmh;
  std::string label;          // "accelerate", "uniform", "decelerate", "hold"
};
// The phases of a run (its time series at the problem's output interval).
std::vector<CyclePhase> cycle_phases(const CycleProblem& p, const CycleRun& run);
nlohmann::json working_cycle_json(const CycleProblem& p, const CycleRun& run, const std::vector<CyclePhase>& phases,
                                  std::optional<double> thesis_min_efficiency);

}  // namespace hmt::io

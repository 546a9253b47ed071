#pragma once
// Dynamic (work-cycle) problem files for `hmt simulate` -> validated machine, cycle and
// run options in SI. The machine tables are those of a steady problem (problem.hpp), with
// the dynamic engine's keys in [engine], plus [inertia], [vehicle], [hydraulics],
// [simulation] and [cycle]. Errors are ProblemError, one line: FILE:LINE: KEY = VALUE: why.
// The format is documented in docs/simulate.md.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hmt/io/problem.hpp"
#include "hmt/simulation.hpp"

namespace hmt::io {

struct CycleProblem {
  std::string path, name, description, source;
  SteadyProblem machine;        // circuit, units, fluid, gears (final drive, wheel radius), limits
  PowertrainSpec<double> spec;  // the machine of the dynamic run
  WorkCycle cycle;
  SimulationOptions options;    // step and output interval (no progress, no cancel)
  bool error_estimate = true;   // [simulation] error_estimate: a second run at twice the step (step_error_estimate)
  std::string trace_file;       // the trace as found (relative paths resolved), or empty
  std::string fuel_map_file, full_load_file;  // [engine] data files as found, or empty
  double fuel_density = 835.0;  // [kg/m³] of the fuel ([engine] fuel_density_kg_L; diesel EN 590: 820–845)
  nlohmann::json echo;          // the file's own tables, as read
};

CycleProblem load_cycle_problem(const std::string& path, const std::vector<std::string>& other_tables = {});
// The tables a cycle design problem adds (hmt simulate runs such a file's base design).
inline const std::vector<std::string> kDesignTables = {"design", "objective", "requirements", "solver"};
// `other_tables`: top-level keys another reader takes (a design problem's [design], …).
CycleProblem parse_cycle_problem(const std::string& text, const std::string& path,
                                 const std::vector<std::string>& other_tables = {});

// The engine control strategy (the command line's --strategy): the operating line (computed
// from the fuel map here, once) or the set speed. Throws std::invalid_argument without a fuel
// map or a trace for the operating line.
void set_strategy(CycleProblem& p, EngineControl::Strategy s);

// The cycle's method (the command line's --method): dynamic or quasi-static (needs a trace;
// std::invalid_argument otherwise).
void set_method(CycleProblem& p, SimulationOptions::Method m);

// The trace CSV (`t_s, v_kmh`, optional `grade_pct`, `F_kN`; '#' lines are comments) into
// the cycle's trace and its grade and load schedules. ProblemError names file, line, column.
void parse_trace_csv(const std::string& text, const std::string& path, WorkCycle& cycle);

}  // namespace hmt::io

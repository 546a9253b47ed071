#pragma once
// Engine data files for [engine] of a cycle problem (docs/simulate.md, "Engine data files"):
// a full-load curve (`speed_rpm, torque_Nm`) and a fuel map in long format (`speed_rpm,
// torque_Nm`, then `fuel_g_per_kWh` or `fuel_g_per_s`), one row per grid point, speed-major
// (every speed with the same ascending torques). '#' lines are comments. Every error is a
// ProblemError of one line naming the file and, for a row, its line and value.
#include <string>

#include "hmt/engine.hpp"

namespace hmt::io {

// ω [rad/s] → T [N·m]: speeds strictly increasing, torques finite and ≥ 0, ≥ 2 rows.
PiecewiseLinear parse_full_load_csv(const std::string& text, const std::string& path);

// The map in SI (rad/s, N·m; BSFC in kg/J or the rate in kg/s).
FuelMap parse_fuel_map_csv(const std::string& text, const std::string& path);

// The map against the engine's full-load curve: the map must cover it within 1 % (its
// speeds span the curve's, its torques reach the curve's at every speed); counts the grid
// points above the curve into map.above_full_load (they are not operating points).
void check_fuel_map(FuelMap& map, const EngineDynamics& engine, const std::string& path);

}  // namespace hmt::io

#pragma once
// Problem files with a [topology] (shared/docs/topology-format.md) -> the layout with its
// units and the vehicle's final drive, for `hmt ranges`. The machine's other tables are
// those of today: [pump], [motor] (size and losses), [fluid], [engine] (speed_rpm),
// [gears] (final_drive, wheel_radius_m only). Errors are ProblemError, one line naming the
// file and the element.
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hmt/io/problem.hpp"
#include "hmt/topology.hpp"

namespace hmt::io {

struct TopologyProblem {
  std::string path, name, description, source;
  Topology topology;
  HydrostaticUnit<double> pump, motor;
  double omega_e = 0;                     // [rad/s]
  double final_drive = 1, wheel_radius = 1;
  nlohmann::json echo;
};

TopologyProblem load_topology_problem(const std::string& path);

// The [topology] table alone (every problem kind with a layout reads it here), with the
// units' displacements [m³/rad]: idle members found, validated; `shifts = "synchronous"`
// makes a shift without a synchronous point an error. ProblemError naming file and element.
class TableReader;
Topology read_topology(TableReader tt, double D_1, double D_2);
TopologyProblem parse_topology_problem(const std::string& text, const std::string& path);

// The range analysis as JSON (`hmt ranges --format json`): ranges, shifts, control table.
nlohmann::json ranges_json(const TopologyProblem& p, const RangeAnalysis& a);
// The control table: per range, settings along the path against ratio and vehicle speed,
// `used` where the shift schedule runs the range (range_circuit.hpp), every member's speed.
void write_control_csv(std::ostream& out, const TopologyProblem& p, int points_per_range = 401);
// The control table as a diagram (PREFIX_control.png): the settings and unit speeds against
// vehicle speed where the schedule uses each range; and the speed diagram
// (PREFIX_speeds.png): every member's speed over each range's settings path, a panel per
// range. Returns both; nullopt (why) without gnuplot.
std::optional<std::vector<std::string>> plot_control(const TopologyProblem& p, const std::string& csv, const std::string& prefix, std::string& why);

}  // namespace hmt::io

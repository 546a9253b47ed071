#pragma once
// Steady-state problem files (TOML) -> validated problem data in SI.
//
// Every value is checked where it is read: unknown keys, missing keys, wrong
// types, NaN/inf, non-positive sizes, singular ratios and sweeps outside the
// reachable range raise ProblemError, whose message is one line:
//   FILE:LINE: KEY = VALUE: what is wrong
// The format is documented in README.md ("Problem files").
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hmt/steady_state.hpp"
#include "hmt/range_circuit.hpp"

namespace hmt::io {

class ProblemError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Vehicle {
  double final_drive;    // i_FR, output shaft to wheel
  double wheel_radius;   // r [m]
};

struct Engine {
  double speed;                  // ω_e [rad/s]
  std::optional<double> power;   // [W]
  std::optional<double> torque;  // [N·m]
  double torque_at_speed() const { return torque ? *torque : *power / speed; }
  double power_at_speed() const { return power ? *power : *torque * speed; }
};

enum class SweepMode { schedule, speed };
enum class SweepLoad { engine, output_torque, tractive_force };

struct Sweep {
  SweepMode mode = SweepMode::schedule;
  SweepLoad load = SweepLoad::engine;
  int points = 101;
  double eps_1_start = 0.0;  // schedule: ε_1 from here to 1 at ε_2 = 1 ...
  double eps_2_end = 1.0;    // ... then ε_2 from 1 to here at ε_1 = 1 (1: no second phase)
  double v_start = 0.0, v_end = 0.0;  // speed mode [m/s]
  double output_torque = 0.0;         // [N·m] for load = output_torque
  double tractive_force = 0.0;        // [N] for load = tractive_force
};

struct SteadyProblem {
  std::string path;          // as given
  std::string name, description;
  // With a [topology] the layout is there and transmission holds only the units, fluid and
  // limits (its circuit is unused).
  std::optional<Topology> topology;
  RangeChoice range_choice = RangeChoice::schedule;
  Transmission<double> transmission;
  Vehicle vehicle;
  Engine engine;
  Sweep sweep;
  nlohmann::json echo;       // the file's own tables, as read (units of the file)
};

// Reads and validates a problem file. Throws ProblemError.
SteadyProblem load_steady_problem(const std::string& path);

// Problem, loss-block and duty files are read whole; larger ones are refused before reading.
inline constexpr std::uintmax_t kMaxProblemFileBytes = 256u << 20;

// The whole text of a file; ProblemError "PATH: cannot open the WHAT" when it cannot be read,
// "PATH: is a directory, not a WHAT", … (input_file.hpp).
std::string read_text_file(const std::string& path, const std::string& what);

// Same, from the text of a file (path used in messages only).
SteadyProblem parse_steady_problem(const std::string& text, const std::string& path);

// The machine tables of a file — `circuit`, [gears], [pump], [motor], [fluid], [engine],
// [limits] — into p (for files that embed them, such as design problems). A [topology] in
// place of `circuit` gives the layout (topology_problem.hpp; [gears] then holds final_drive
// and wheel_radius_m only); readers of kinds that take no layout yet refuse it.
// With dynamic_engine the [engine] table is left to the caller (cycle_problem.hpp reads it
// with the dynamic engine's keys).
class TableReader;
void read_machine(TableReader& top, SteadyProblem& p, bool dynamic_engine = false);
// A [pump] or [motor] table: displacement, rated speed, loss model.
HydrostaticUnit<double> read_unit_table(TableReader r);

}  // namespace hmt::io

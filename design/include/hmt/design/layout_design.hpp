#pragma once
// Design of a multi-range layout (topology.hpp): gear ratios, sun and ring tooth counts
// (integers that must assemble) and unit sizes as variables; two objectives:
//
//   shift_targets  MathWorks' CVT_Design form (cvtObjFunGearRatios4SpdsSwash): along the first
//                  segment of the control law (ε_2 at its maximum, ε_1 free and extended past
//                  its travel), the points where range 1's output stands still, where each
//                  shift is synchronous (the on-coming clutch's slip is zero) and where the
//                  last range reaches the top target; minimise
//                    Σ (R_i − R_i*)² + Σ (ε_1,i − ε_1,i*)²
//                  with R the speed ratio output/engine. Closed forms of the range
//                  coefficients (range_coefficients), exact Jet gradients.
//   duty_loss      the duty-weighted loss power of today's design problems over the ranges
//                  (each duty point in the range its choice picks, range_circuit.hpp), with
//                  requirement points (a force at a speed: solvable within Δp_max and the
//                  units' travel) and a top speed; derivatives by central differences.
//   size           the installed size V_1 + V_2 [cm³/rev] under the same points and constraints.
//
// Constraints (both objectives, optional): every shift synchronous inside the pump's
// travel (|ε_1 at the shift| ≤ its bound), the top speed reached by the last range, each
// unit's highest speed over every range and the corners of the settings path at most its
// rated speed (the catalogue or similarity law of today's designs, duty.hpp).
//
// Integer variables are searched by enumeration (layout_search): every assembling
// combination on their lattice, the continuous variables optimised for each (optimise.hpp);
// what it guarantees is stated with the result.
#include <optional>
#include <string>
#include <vector>

#include "hmt/design/evaluator.hpp"
#include "hmt/design/optimise.hpp"
#include "hmt/range_circuit.hpp"

namespace hmt::design {

inline constexpr int kMaxLayoutFree = 8;  // continuous variables with exact (Jet) gradients

enum class LayoutKnob { gear_ratio, z_sun, z_ring, pump_displacement, motor_displacement };

struct LayoutVariable {
  Variable var;            // name ("gear.hs_out.ratio", "planetary.PG1.z_sun", …), bounds, start
  LayoutKnob knob = LayoutKnob::gear_ratio;
  int element = 0;         // the gear or planetary
  bool integer = false;    // tooth counts
  int step = 1;            // integers: multiples of this
};

enum class LayoutObjective { shift_targets, duty_loss, size };  // size: V_1 + V_2 under the duty constraints

struct LayoutDesignProblem {
  std::string path, name, description, source;
  Topology base;
  Transmission<double> units;  // units, fluid, limits (its circuit unused)
  double omega_e = 0, final_drive = 1, wheel_radius = 1;
  std::vector<LayoutVariable> vars;
  LayoutObjective objective = LayoutObjective::shift_targets;
  // shift_targets: speed ratios and ε_1 at the range-1 stand-still point, the shifts, the top.
  std::vector<double> target_ratio, target_eps_1;
  // duty_loss
  std::vector<DutyPoint> duty, requirements;  // requirement points have weight 0
  RangeChoice range_choice = RangeChoice::best_efficiency;
  double dp_max = std::numeric_limits<double>::infinity();  // [Pa]
  // false: tooth counts need not assemble (MathWorks' search: multiples of 3 only); shift
  // targets only, the kinematics do not need whole planet teeth
  bool require_assembly = true;
  // constraints
  SpeedLaw speed_law = SpeedLaw::none;  // rated unit speeds against displacement (duty.hpp)
  bool shifts_in_travel = false;
  std::optional<double> top_speed;  // [m/s] reached by the last range's ratio_max
};

// Throws std::invalid_argument naming what is wrong: the start's tooth counts do not assemble,
// too many continuous variables for exact gradients, more than 10⁷ integer combinations.
void check_layout(const LayoutDesignProblem& p);

// Values of every variable (x_all, problem units) put into the layout.
template <class T> LayoutValues<T> layout_values(const LayoutDesignProblem& p, const T* x_all);
// The layout with integer and continuous values set (tooth counts rounded).
Topology layout_with(const LayoutDesignProblem& p, const double* x_all);
// Throws std::invalid_argument when the tooth counts of x_all do not assemble (the element named).
void check_assembly(const LayoutDesignProblem& p, const double* x_all);

// The shift_targets points of a layout: (ratio, ε_1) per point; NaN where a shift's slip
// does not depend on the settings (no synchronous point on the line).
template <class T> struct TargetPoints {
  std::vector<T> ratio, eps_1;
};
template <class T> TargetPoints<T> target_points(const LayoutDesignProblem& p, const LayoutValues<T>& v);

// The evaluator over the continuous variables, the integer ones fixed at `fixed` (values for
// every variable; those of free continuous ones are ignored).
class LayoutEvaluator final : public Evaluator {
 public:
  LayoutEvaluator(const LayoutDesignProblem& p, std::vector<double> fixed, bool relax_integers = false);
  int n() const override { return int(free_.size()); }
  const std::vector<ConstraintInfo>& constraints() const override { return info_; }
  std::vector<std::string> figure_names() const override;
  ThreadSafety thread_safety() const override { return ThreadSafety::constant; }
  Evaluation evaluate(const double* x, bool derivatives) const override;
  FreeVariables variables() const;
  // duty_loss: the solved duty and requirement points of a design with their ranges ("" unsolved;
  // none when x makes no valid layout).
  std::vector<std::pair<OperatingPoint<double>, std::string>> points(const double* x) const;
  std::vector<double> all_values(const double* x) const;  // every variable, x in the free slots

 private:
  template <class T> Evaluation kinematic(const T* x) const;
  Evaluation duty(const double* x) const;
  // The layout of x and its duty and requirement points, each in the range its choice picks;
  // false when x makes no valid layout.
  bool solve_points(const double* x, Topology& t, std::vector<std::pair<OperatingPoint<double>, std::string>>& out) const;
  const LayoutDesignProblem& p_;
  std::vector<double> fixed_;
  std::vector<int> free_;  // indices into p.vars
  std::vector<ConstraintInfo> info_;
};

// The search over integer variables.
struct LayoutCandidate {
  std::vector<double> x;  // every variable
  double objective = 0;
  RunStatus status = RunStatus::solver_failure;
};
struct LayoutSearchResult {
  LayoutCandidate best;
  RunResult run;                      // the inner run of the best combination
  long combinations = 0;              // assembling integer combinations evaluated
  long skipped = 0;                   // lattice points that do not assemble
  long evaluations = 0;               // objective evaluations in all inner runs
  std::vector<LayoutCandidate> top;   // the best few, best first
  std::string guarantee;              // what the search guarantees, in words
  double wall_s = 0;
};
// Every assembling combination of the integer variables, in parallel over `threads`; for
// each the continuous ones by `spec` (from their starts). Without integer variables a single
// run. The result does not depend on the thread count. Ipopt runs on one thread (MUMPS is not
// thread-safe). Under spec.share the processes take every size-th lattice point and exchange
// their outcomes: each returns the result of one process, bit for bit.
LayoutSearchResult layout_search(const LayoutDesignProblem& p, const SolverSpec& spec, int threads = 1, int keep = 10);

}  // namespace hmt::design

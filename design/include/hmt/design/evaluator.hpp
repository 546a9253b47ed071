#pragma once
// Objective and constraints of a design problem, behind one interface that the
// solvers (optimise.hpp) use. DutyEvaluator is the steady-state one: every duty
// and requirement point is an inverse solve (notes §3) of the design; the cycle
// simulator will be another Evaluator.
//
// Constraints are normalised to g ≤ 0 (g = value/bound − 1, or 1 − value/bound for
// a lower bound) so that the solvers see them at one scale; reports show them in
// engineering units.
//
// Smoothing (design_solver_options()): the control law's corners at |s| = 1 are
// rounded with δ = 0.02 (both settings 0.01 below 1 at the corner), and the signs of
// leakage and friction are x/√(x² + w²) with w = 2 rad/s (19 rpm) and 1 bar, so that
// objective and constraints are smooth where a duty point passes the corner of the
// control law or a unit passes zero speed (lockup) — unsmoothed, the friction torque
// flips there and Δp jumps by several per cent. |·| in the constraints is left as it
// is: it is smooth wherever the constraint can be active.
#include <algorithm>
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "hmt/design/design_space.hpp"
#include "hmt/design/duty.hpp"
#include "hmt/simulation.hpp"

namespace hmt::design {

enum class Objective { loss, size, weighted };

// A design problem judged on a work cycle (simulation.hpp) instead of duty points: the
// machine around the transmission, the cycle and the run; each design replaces the
// machine's transmission (its ratios, displacements and loss models as the design space
// makes them). The final drive stays the machine's.
enum class CycleObjective { loss, engine_energy, fuel };
struct CycleDesign {
  PowertrainSpec<double> machine;
  WorkCycle cycle;
  SimulationOptions options;  // the step; no time series
  CycleObjective objective = CycleObjective::loss;  // transmission losses, engine energy, fuel
  std::optional<double> speed_error_rms, speed_error_max;  // trace following [m/s]
  bool no_relief = false;  // relief-valve energy ≤ 1e-4 of the engine's
};

// The steady-state solver settings of design evaluations (smoothing above).
SolverOptions design_solver_options();

struct DesignProblem {
  std::string path, name, description;
  Transmission<double> base;
  double wheel_radius = 0;  // [m]
  DesignSpace space;
  std::vector<DutyPoint> duty;
  Requirements req;
  Objective objective = Objective::loss;
  double size_weight = 0;  // [kW per cm³/rev] for Objective::weighted
  int pareto_points = 0;
  std::optional<CycleDesign> cycle;  // set: the cycle evaluator judges the designs (cycle_evaluator.hpp)
};

struct ConstraintInfo {
  std::string name;  // e.g. "dp[3: 8 km/h]", "lockup_speed_min"
  std::string unit;  // of value and bound
  double bound;      // NaN where it depends on the design (see Evaluation::bound)
  bool upper;        // value ≤ bound (else ≥)
};

inline constexpr double kFeasibilityTolerance = 1e-6;  // on normalised g

struct Evaluation {
  bool solved = false;      // every point has a solution (else objective and g are not numbers)
  double objective = 0;     // [kW] (loss), [cm³/rev] (size)
  double loss_kW = 0, size_cm3 = 0;  // mean loss power (steady: duty-weighted; cycle: over the cycle), V_1 + V_2
  std::vector<double> figures;       // named by Evaluator::figure_names(); figures[0] = objective
  std::vector<double> g;      // normalised, ≤ 0 feasible
  std::vector<double> value;  // in engineering units
  std::vector<double> bound;  // in engineering units (some depend on the design)
  std::vector<double> d_objective;  // ∂/∂x (x in problem units), when asked
  std::vector<double> d_g;          // ∂g_j/∂x_i at [j·n + i], when asked
  double max_violation() const;
  // Solved and every constraint met to kFeasibilityTolerance.
  bool feasible() const { return solved && max_violation() <= kFeasibilityTolerance; }
};

// d_objective and d_g of e from the Jets of the objective f and the constraints g (n free variables).
template <class J> void set_derivatives(Evaluation& e, const J& f, const std::vector<J>& g, int n) {
  e.d_objective.assign(f.v.data(), f.v.data() + n);
  e.d_g.resize(g.size() * std::size_t(n));
  for (std::size_t j = 0; j < g.size(); ++j)
    for (int i = 0; i < n; ++i) e.d_g[j * std::size_t(n) + std::size_t(i)] = g[j].v[i];
}

// How far concurrent calls on one evaluator are safe (pagmo2's thread_safety): none — one
// call at a time; constant — any number of concurrent evaluate() and evaluate_batch() calls.
enum class ThreadSafety { none, constant };

// The problem concept every evaluator implements and the solvers (optimise.hpp) use: the
// free variables of a DesignSpace (named there, in problem units), a minimised objective
// with further named figures, and named constraints g ≤ 0.
class Evaluator {
 public:
  virtual ~Evaluator() = default;
  virtual int n() const = 0;  // free variables
  virtual const std::vector<ConstraintInfo>& constraints() const = 0;
  // Names (with units) of Evaluation::figures: the objective first, then what a report shows.
  virtual std::vector<std::string> figure_names() const = 0;
  // The constraints a solver needs, as indices into constraints(), in order: one of each set
  // that are the same function of the design (a duty repeating a point repeats its rows).
  // Evaluations still carry every constraint; the others equal one of these. Default: all.
  virtual std::vector<int> distinct_constraints() const;
  virtual ThreadSafety thread_safety() const { return ThreadSafety::none; }
  // Whether an evaluation with gradients costs microseconds, so that a solver may difference
  // gradients for second derivatives (Ipopt's Hessian, optimise.hpp). Default: no.
  virtual bool cheap() const { return false; }
  // x in problem units; with derivatives, fills d_objective and d_g.
  virtual Evaluation evaluate(const double* x, bool derivatives) const = 0;
  // `count` designs, row-major (n() values each), without derivatives. The default calls
  // evaluate() for each, over `threads` threads where thread_safety() is constant (else on
  // one); evaluators with a faster batch (lanes) override it. Results are in order and do
  // not depend on the thread count.
  virtual std::vector<Evaluation> evaluate_batch(const double* x, int count, int threads = 1) const;
};

// The steady-state duty evaluator. `extra_max_size` adds V_1 + V_2 ≤ it (the
// ε-constraint of a Pareto sweep).
class DutyEvaluator final : public Evaluator {
 public:
  // `smooth = false` evaluates the exact model (for reporting an optimum found smoothed).
  DutyEvaluator(const DesignProblem& p, Objective objective, std::optional<double> extra_max_size = std::nullopt,
                bool smooth = true);
  int n() const override { return p_.space.n_free(); }
  const std::vector<ConstraintInfo>& constraints() const override { return info_; }
  std::vector<int> distinct_constraints() const override { return distinct_; }
  std::vector<std::string> figure_names() const override;
  ThreadSafety thread_safety() const override { return ThreadSafety::constant; }  // no state but the problem's
  bool cheap() const override { return true; }  // a few steady solves
  Evaluation evaluate(const double* x, bool derivatives) const override;
  // kLanes designs at once in the SIMD lanes, the packets over the threads.
  std::vector<Evaluation> evaluate_batch(const double* x, int count, int threads = 1) const override;
  // The solved duty and requirement points of a design (for reports and plots).
  std::vector<OperatingPoint<double>> points(const double* x) const;
  const DesignProblem& problem() const { return p_; }

 private:
  // The evaluations of the m designs in x (m = 1 for double and Jet; up to kLanes, one per
  // lane, for Lanes) into out[0..m).
  template <class T> void run(const T* x, Evaluation* out, int m) const;
  // Distinct points unique_[b, e) (at most chunk<T>) of transmission t with final drive
  // i_fr, solved inverse with one kernel binding into out; Jets start from the double
  // solutions (s_from, dp_from)[b, e) (one Newton step each).
  template <class T> static constexpr std::size_t chunk = std::max<std::size_t>(8, 16384 / sizeof(OperatingPoint<T>));
  template <class T>
  void solve(const Transmission<T>& t, const T& i_fr, const double* s_from, const double* dp_from, std::size_t b,
             std::size_t e, OperatingPoint<T>* out) const;
  // The distinct points (unique_) of the design with parameter values v (T not a Jet).
  template <class T> std::vector<OperatingPoint<T>> solve_unique(const std::array<T, kParameters>& v) const;
  // The engine speed, output speed and output torque of distinct points unique_[b, e) with
  // final drive i_fr.
  template <class T> void duty_inputs(const T& i_fr, std::size_t b, std::size_t e, T* w_e, T* w_o, T* M_o) const;
  // Their double solutions' (s, Δp) at parameter values v; false where one is unsolved.
  bool guesses(const std::array<double, kParameters>& v, std::vector<double>& s, std::vector<double>& dp) const;
  const DesignProblem& p_;
  Objective objective_;
  std::optional<double> max_size_;
  SolverOptions options_;
  std::vector<DutyPoint> all_;  // duty, then requirement points
  std::vector<std::size_t> unique_;  // the first of each set of equal points (ω_e, v, F), in all_
  std::vector<std::size_t> rep_;     // per point of all_: its set's position in unique_
  std::vector<ConstraintInfo> info_;
  std::vector<int> distinct_;  // constraints of the points in unique_, and the design's own
  std::size_t per_point_ = 0;  // constraints per point (rows j·per_point_ … of point j)
};

}  // namespace hmt::design

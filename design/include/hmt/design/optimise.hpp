#pragma once
// Solvers over a design problem's free variables (scaled to z ∈ [0, 1]).
//
//   "ipopt"          interior point, exact gradients and constraint Jacobians from
//                    ceres::Jet through the model; the Hessian of the Lagrangian by central
//                    differences of those gradients where Evaluator::cheap() (duty designs),
//                    else Ipopt's limited-memory approximation
//   "nlopt"          the default NLopt strategy: GN_DIRECT_L on a penalised objective
//                    (deterministic global search), then LD_SLSQP with the constraints and
//                    exact gradients (LN_COBYLA where SLSQP fails); further starts polish only
//   "nlopt:ALG"      one NLopt algorithm by name (GN_ISRES, GN_DIRECT_L, GN_CRS2_LM,
//                    GN_MLSL_LDS, LN_COBYLA, LN_BOBYQA, LD_SLSQP, LD_MMA, …). Algorithms that
//                    take inequality constraints get them; local ones that do not (BOBYQA,
//                    Nelder–Mead, …) run inside AUGLAG; global ones that do not (DIRECT,
//                    CRS2, MLSL) minimise the objective plus a quadratic penalty.
// Multi-start: start 0 is the problem's start (the base design unless the file says
// otherwise), further starts are uniform in the bounds from a fixed seed; each start k
// seeds NLopt's stochastic algorithms with seed + k and depends on no other start (so that
// SolverSpec::share can spread them over processes); the best feasible result wins, the
// earliest start on a tie. "success" means: the solver converged and every constraint
// holds to 1e-6 (relative); a run that found no feasible design reports which
// constraints it could not meet.
//
// Exceptions never cross a solver's callbacks: an exception thrown by the evaluator (or by
// anything inside a callback) is caught there and stored, the solver is stopped at once
// (NLopt's force_stop, Ipopt's callbacks failing and its intermediate callback asking to
// stop; the evaluator is never called again), the remaining starts and polishes are
// skipped, and the run ends as RunStatus::evaluation_error with the exception's message
// (RunResult::error) and the exception itself (RunResult::exception, for rethrow_if_error()).
// A set SolverSpec::cancel stops a run the same way, as RunStatus::interrupted with the best
// feasible design seen so far.
#include <atomic>
#include <exception>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "hmt/design/evaluator.hpp"

namespace hmt::design {

// Which solver: Ipopt, the default NLopt strategy, or one NLopt algorithm by name.
enum class SolverKind { ipopt, nlopt, nlopt_algorithm };
struct SolverChoice {
  SolverKind kind = SolverKind::ipopt;
  std::string algorithm;  // for nlopt_algorithm: NLopt's name without "NLOPT_" (e.g. "LN_COBYLA")
  // "ipopt", "nlopt" or "nlopt:ALGORITHM"; throws OptionError for anything else (the
  // algorithm must be one NLopt knows).
  static SolverChoice parse(std::string_view name);
  std::string name() const;  // as parse() takes it
};

// Independent pieces of a run (the starts of a multi-start; optimise_teeth's tooth pairs)
// shared by cooperating processes (MPI ranks: cli/ranks.hpp makes one). The process of `rank`
// runs pieces rank, rank + size, …; allgather(mine) must return every process's bytes in rank
// order, on every process. Each piece is independent of the others (its own seed and count),
// so every process ends with the result one process finds, bit for bit.
struct WorkShare {
  int rank = 0, size = 1;
  std::function<std::vector<std::string>(const std::string&)> allgather;
  bool shared() const { return size > 1 && bool(allgather); }
};

struct SolverSpec {
  SolverChoice solver;      // default Ipopt
  int starts = 1;           // 1…1000
  unsigned seed = 1;
  int max_evaluations = 0;  // 0: the solver's default budget; else ≥ 1 (Ipopt: iterations)
  double tolerance = 1e-8;  // relative, on the objective / step; (0, 0.01]
  std::function<void(const std::string&)> progress;  // called about once a second on long runs
  std::vector<double> start;  // first start (problem units); empty: the design space's start
  const std::atomic<bool>* cancel = nullptr;  // set to stop the run (Ctrl-C): RunStatus::interrupted
  WorkShare share;  // default: one process runs every start
  // Throws OptionError naming the field and value; optimise() calls it.
  void validate() const;
};

inline constexpr double kActiveTolerance = 1e-4;       // |g| below this: the constraint is active

// The outcome of a run (its JSON strings are those of to_string):
//   success           converged, and every constraint holds to kFeasibilityTolerance
//   infeasible        no design found that meets every constraint
//   max_evaluations   feasible, but the solver stopped at its budget
//   solver_failure    feasible, but the solver stopped without converging
//   evaluation_error  the evaluator threw: the run was stopped (RunResult::error says why)
//   interrupted       SolverSpec::cancel was set: the best feasible design so far
enum class RunStatus { success, infeasible, max_evaluations, solver_failure, evaluation_error, interrupted };
const char* to_string(RunStatus s);

// What a backend itself said at the end of one call: Ipopt's ApplicationReturnStatus,
// NLopt's nlopt_result, with their names ("Solve_Succeeded", "NLOPT_XTOL_REACHED").
struct BackendStatus {
  std::string solver;  // "ipopt", "nlopt:LD_SLSQP", …
  int code = 0;
  std::string name;
};

// One start of a multi-start run.
struct StartResult {
  int start = 0;
  RunStatus status = RunStatus::solver_failure;  // of this start alone
  std::string message;                           // the solver's own words, as in RunResult::solver_status
  std::vector<BackendStatus> backend;            // every solver call of the start, in order
  std::vector<double> x;                         // where it ended (problem units)
  double objective = 0, max_violation = 0;       // there (NaN when the design has no solution)
};

struct ConstraintResult {
  std::string name, unit;
  double value, bound;
  bool upper;  // value ≤ bound
  bool active;
  double g;    // normalised
};

struct RunResult {
  RunStatus status = RunStatus::solver_failure;
  [[nodiscard]] bool is_success() const { return status == RunStatus::success; }
  std::string solver;         // what ran, e.g. "nlopt:GN_DIRECT_L+LN_COBYLA"
  std::string solver_status;  // the best start's message
  std::string error;          // evaluation_error: the exception's message and where it was thrown
  std::exception_ptr exception;  // evaluation_error: the exception itself
  void rethrow_if_error() const {
    if (exception) std::rethrow_exception(exception);
  }
  std::vector<double> x;      // free variables, in problem units
  Evaluation eval;            // at x (not evaluated after an evaluation error)
  std::vector<ConstraintResult> constraints;
  std::vector<std::string> diagnosis;  // for infeasible runs: the constraints not met
  std::vector<StartResult> starts;     // every start that ran
  int evaluations = 0, gradient_evaluations = 0, iterations = 0;
  int best_start = 0;
  double wall_s = 0;
  // Of wall_s, the time inside the evaluator (this process's, under SolverSpec::share): the
  // rest is the solver's own work and the run's bookkeeping.
  double evaluator_s = 0;
};

// Throws OptionError for invalid options (SolverSpec::validate), std::invalid_argument for a
// design space with no free variable.
RunResult optimise(const Evaluator& ev, const FreeVariables& variables, const SolverSpec& spec);
RunResult optimise(const Evaluator& ev, const DesignSpace& space, const SolverSpec& spec);  // its free variables

std::vector<ConstraintResult> constraint_report(const Evaluator& ev, const Evaluation& e);

// The exact-model optimum of a duty design from its smoothed optimum (the smoothing of
// evaluator.hpp is a means, not the answer): SLSQP on the exact model (exact Jet gradients
// where it is smooth) from the smoothed optimum, kept when it is feasible on the exact model
// and no worse there than the smoothed optimum. `kinks` says where the result sits on a kink
// of the exact model (a unit within the smoothing width of rest — lockup —, or a duty point at
// the control law's corner |s| = 1), where first-order conditions do not apply.
struct ExactOptimum {
  std::vector<double> x;
  Evaluation eval;                   // on the exact model
  double smoothed_objective = 0;     // the smoothed run's optimum
  double start_exact_objective = 0;  // that optimum on the exact model
  bool moved = false;                // the polish improved it
  RunStatus polish_status = RunStatus::solver_failure;
  std::vector<std::string> kinks;
};
ExactOptimum exact_optimum(const DesignProblem& p, const RunResult& smoothed, const SolverSpec& spec);
// The same polish from any design `start` (smoothed_objective is then NaN), for another
// objective than the problem's, under an extra size cap V_1 + V_2 ≤ max_size_cm3 (a Pareto
// point: the loss at a size).
ExactOptimum exact_optimum_from(const DesignProblem& p, const std::vector<double>& start, const SolverSpec& spec,
                                Objective objective, std::optional<double> max_size_cm3);

// Pareto front of duty loss against installed size V_1 + V_2 by the ε-constraint
// method: the smallest feasible size, the loss optimum, and points − 2 sizes evenly
// between, each minimising loss under V_1 + V_2 ≤ size (warm-started from its neighbour's
// smoothed optimum). Each point is reported on the exact model, polished from its smoothed
// optimum under its cap as the main optimum is (exact_optimum), so that the loss optimum
// at the front's end is the optimum `hmt optimise` reports for a loss objective.
struct ParetoPoint {
  double size_cm3, loss_kW;   // exact model
  std::vector<double> x;
  RunStatus status;           // infeasible where the exact model holds no feasible design at the cap
  double loss_kW_smoothed = 0;  // the smoothed optimum's
};
// A run that ends in an evaluation error or an interruption stops the sweep: `status` and
// `error` then say so, and `points` holds the points found before.
struct ParetoFront {
  std::vector<ParetoPoint> points;
  RunStatus status = RunStatus::success;
  std::string error;
};
ParetoFront pareto_front(const DesignProblem& p, const SolverSpec& spec, int points);

// Integer tooth counts (an evaluation error or interruption in any run ends the search with
// that run as `best`) of a planetary (DesignSpace::planetary with integer = true): the
// continuous relaxation over the ratio R/S first, then the inner continuous problem (every
// other free variable) solved for each of the `candidates` assembling tooth pairs whose
// ratio lies nearest the relaxed optimum (or for every pair with `exhaustive`), warm-started
// from the relaxation; the best feasible one wins. Near the relaxed optimum the objective is
// smooth in R/S, so the nearest ratios hold the integer optimum unless the relaxation sits
// on a constraint that the integer ratios cross — the report lists every pair tried.
struct ToothCandidate {
  int sun, ring;
  double objective;  // NaN when that pair's inner problem found no feasible design
  RunStatus status;
};
struct ToothResult {
  RunResult best;                  // x: the free variables of `problem` (ratio fixed)
  DesignProblem problem;           // the design problem with the winning ratio fixed
  int sun = 0, ring = 0;
  double relaxed_ratio = 0, relaxed_objective = 0;
  RunStatus relaxed_status = RunStatus::solver_failure;
  std::vector<ToothCandidate> tried;
};
ToothResult optimise_teeth(const DesignProblem& p, const SolverSpec& spec, int candidates = 6, bool exhaustive = false);

}  // namespace hmt::design

#pragma once
// The work-cycle evaluator: each design runs the problem's cycle (simulation.hpp) with the
// machine's transmission replaced by the design's, and is judged by its totals.
//
// Objectives (DesignProblem::cycle->objective, or Objective::size):
//   loss           the transmission's losses over the cycle [kJ] (units, gear paths, relief)
//   engine_energy  the engine's positive work [kJ]
//   fuel           the fuel [g] (needs the engine's BSFC map)
// Constraints (each when asked for): trace following — RMS and max speed error [km/h];
// peak |Δp| [bar]; peak unit speeds against the rated-speed law [rpm]; relief-valve energy
// ≤ 1e-4 of the engine's [kJ]; V_1 + V_2 [cm³/rev]. A run that fails (integrator failure,
// no steady start) is a design without numbers (Evaluation::solved false).
//
// Derivatives: ceres::Jet through every step of the integration (the Newton iterations
// polished for the derivative parts: tr_bdf2.hpp). A peak's derivative is that of its value
// at the step where it is. Batch: lanes of designs (cycle_batch.hpp) over threads.
#include "hmt/design/evaluator.hpp"

namespace hmt::design {

class CycleEvaluator final : public Evaluator {
 public:
  // Throws std::invalid_argument when the problem has no cycle or frees the final drive.
  CycleEvaluator(const DesignProblem& p, Objective objective);
  int n() const override { return p_.space.n_free(); }
  const std::vector<ConstraintInfo>& constraints() const override { return info_; }
  std::vector<std::string> figure_names() const override;
  ThreadSafety thread_safety() const override { return ThreadSafety::constant; }
  Evaluation evaluate(const double* x, bool derivatives) const override;
  std::vector<Evaluation> evaluate_batch(const double* x, int count, int threads = 1) const override;
  // The machine of design x (the problem's with its transmission).
  PowertrainSpec<double> machine(const double* x) const;
  const DesignProblem& problem() const { return p_; }

 private:
  template <class T> Evaluation judge(const std::array<T, kParameters>& v, const SimulationResult<T>& r) const;
  Evaluation central_differences(const double* x) const;  // the quasi-static mode's derivatives
  const DesignProblem& p_;
  const CycleDesign& c_;
  Objective objective_;
  std::vector<ConstraintInfo> info_;
};

}  // namespace hmt::design

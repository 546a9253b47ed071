#pragma once
// The reference solution of a work-cycle run: SUNDIALS CVODE (variable-order BDF, 1…5,
// Newton with a dense difference-quotient Jacobian) at tight tolerances, on the same
// system as the production run (CycleSystem: the states and the energy quadratures, here
// integrated as extra states). It stops at every breakpoint of the trace and schedules, so
// that their kinks fall on step ends. For tests and benchmarks: it is one to two orders
// slower than TR-BDF2 and keeps no time series; the totals' peaks (dp_max, …) are taken at
// the breakpoints only. Library hmt_reference.
#include "hmt/simulation.hpp"

namespace hmt {

struct ReferenceOptions {
  double rtol = 1e-9;                 // relative tolerance of every state and energy
  double atol = 1e-9;                 // absolute, times each state's scale (CycleSystem::scale); energies: atol·1 J
  long max_steps = 10'000'000;        // internal steps in all
  void validate() const;              // throws OptionError
};

struct ReferenceStats {
  long steps = 0, rhs = 0, jacobians = 0, error_test_failures = 0, newton_failures = 0;
  int last_order = 0;
};

// The totals of the cycle by CVODE; status integrator_failure with CVODE's message when it fails.
SimulationResult<double> simulate_reference(const PowertrainSpec<double>& spec, const WorkCycle& cycle,
                                            const ReferenceOptions& o, ReferenceStats* stats = nullptr);

}  // namespace hmt

#pragma once
// Steady sweeps of a multi-range layout (a problem with a [topology]): per point the range by
// the problem's range choice (schedule, or the most efficient range that reaches the speed),
// then today's inverse solve in that range's circuit (range_circuit.hpp), with the units'
// travel checked. run_steady() calls this for such problems.
#include "hmt/io/steady_run.hpp"
#include "hmt/range_circuit.hpp"

namespace hmt::io {

SteadyRun run_topology_steady(const SteadyProblem& p, const BatchOptions& o,
                              const std::function<void(Eigen::Index, Eigen::Index)>& progress);

// One point: the inverse solve at (ω_e, ω_o) with the load in range r of the set; a
// setting outside the units' travel adds status eps_range.
OperatingPoint<double> solve_in_range(const RangeSet& s, int r, const Transmission<double>& units, double omega_e, double omega_o,
                                      Load load, double target, const SolverOptions& o);

// The point in the range the choice picks (its index in *range, −1 when none solved).
OperatingPoint<double> solve_chosen(const RangeSet& s, RangeChoice choice, const Transmission<double>& units, double omega_e,
                                    double omega_o, Load load, double target, const SolverOptions& o, int* range);

}  // namespace hmt::io

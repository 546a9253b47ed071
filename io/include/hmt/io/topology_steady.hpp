#pragma once
// Steady sweeps of a multi-range layout (a problem with a [topology]): per point the range by
// the problem's range choice and the inverse solve in it (solve_chosen, range_circuit.hpp).
// run_steady() calls this for such problems.
#include "hmt/io/steady_run.hpp"
#include "hmt/range_circuit.hpp"

namespace hmt::io {

SteadyRun run_topology_steady(const SteadyProblem& p, const BatchOptions& o,
                              const std::function<void(Eigen::Index, Eigen::Index)>& progress);

}  // namespace hmt::io

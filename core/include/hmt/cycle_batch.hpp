#pragma once
// Work-cycle runs of many machines over one cycle: the evaluation of a design search.
//
// Machines that differ only in their transmission's numbers — ratios, gear efficiencies,
// displacements, loss coefficients, unit speed limits — run kLanes at a time in lockstep
// (one SIMD value per state, P = Lanes in the powertrain); any other difference (engine,
// vehicle, circuit or loss-model kind, …) and they run one by one. Either way machine i's
// result equals its single run (simulate) to round-off. Chunks of machines go to threads
// (parallel.hpp): the result does not depend on the thread count, nor on its neighbours.
// No time series is recorded (output_interval is ignored); progress is reported as the
// fraction of machines done.
#include <vector>

#include "hmt/simulation.hpp"

namespace hmt {

struct CycleBatchOptions {
  int threads = 1;  // 0: all hardware threads; at most 1024
  void validate() const;
};

// Throws OptionError for invalid options and std::invalid_argument for an invalid machine
// (naming its index) or cycle. A machine that cannot start (start = steady without a steady
// point) gets status no_start; a failed integration, integrator_failure — the others run on.
std::vector<SimulationResult<double>> simulate_batch(const std::vector<PowertrainSpec<double>>& machines,
                                                     const WorkCycle& cycle, const SimulationOptions& o,
                                                     const CycleBatchOptions& b = {});

// kLanes machines as one lane machine, or nullopt when they differ in more than the
// transmission's numbers (see above).
std::optional<PowertrainSpec<Lanes>> pack_lanes(const PowertrainSpec<double>* const* machines);

}  // namespace hmt

#include "hmt/steady_state.hpp"

namespace hmt {

// kLanes designs at once (the design layer's batch evaluation): a translation unit of its own,
// since its kernels (every circuit and pair of loss models in P = Lanes) are costly to compile.
template void solve_inverse_points<Lanes>(const Transmission<Lanes>&, std::size_t, const Lanes*, const Lanes*, Load,
                                          const Lanes*, OperatingPoint<Lanes>*, const SolverOptions&);

}  // namespace hmt

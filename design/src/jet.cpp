#include "hmt/design/jet.hpp"

namespace hmt {
using design::Jet;
template void solve_inverse_from_points<Jet>(const Transmission<Jet>&, std::size_t, const Jet*, const Jet*, Load, const Jet*,
                                             const Jet*, const Jet*, OperatingPoint<Jet>*, const SolverOptions&, Fields);
}  // namespace hmt

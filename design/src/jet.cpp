#include "hmt/design/jet.hpp"

namespace hmt {
using design::Jet;
template OperatingPoint<Jet> solve_forward<Jet>(const Transmission<Jet>&, const Jet&, const Jet&, const Jet&, Load, const Jet&,
                                                const SolverOptions&);
template OperatingPoint<Jet> solve_inverse<Jet>(const Transmission<Jet>&, const Jet&, const Jet&, Load, const Jet&,
                                                const SolverOptions&);
template OperatingPoint<Jet> solve_inverse_from<Jet>(const Transmission<Jet>&, const Jet&, const Jet&, Load, const Jet&,
                                                     const Jet&, const Jet&, const SolverOptions&);
template void solve_inverse_from_points<Jet>(const Transmission<Jet>&, std::size_t, const Jet*, const Jet*, Load, const Jet*,
                                             const Jet*, const Jet*, OperatingPoint<Jet>*, const SolverOptions&);
}  // namespace hmt

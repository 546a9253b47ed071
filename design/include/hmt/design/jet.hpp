#pragma once
// The design layer's gradient scalar: a value and its derivatives with respect to the free
// variables (at most kMaxFree), forward mode. The evaluators' exact gradients are the Jets'
// derivative parts, so they equal the scalar path's values to round-off.
//
// The design layer solves its points in this Jet from their double solutions, one Newton
// step each (solve_inverse_from_points); that solve is compiled once, in the design library
// (design/src/jet.cpp): it instantiates a kernel for every circuit and pair of loss models,
// which no caller needs to repeat. The other steady solves are not compiled in Jets: each
// would cost as much again in build time, and nothing differentiates them. Including this
// header needs Ceres' headers.
#include <ceres/jet.h>

#include "hmt/design/design_space.hpp"
#include "hmt/steady_state.hpp"

namespace hmt::design {
using Jet = ceres::Jet<double, kMaxFree>;
}  // namespace hmt::design

namespace hmt {
extern template void solve_inverse_from_points<design::Jet>(const Transmission<design::Jet>&, std::size_t, const design::Jet*,
                                                            const design::Jet*, Load, const design::Jet*, const design::Jet*,
                                                            const design::Jet*, OperatingPoint<design::Jet>*, const SolverOptions&,
                                                            Fields);
}  // namespace hmt

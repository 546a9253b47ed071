#pragma once
// A hydrostatic unit (pump or motor) in four quadrants (notes §2).
// V per radian inside: D = V_rev/2π [m³/rad]; ideal flow ε·D·ω, ideal torque ε·D·Δp.
// Δp is seen from unit 1's delivery port. With loss magnitudes Q_l, M_l ≥ 0:
//   unit 1:  Q_1 = ε_1·D_1·ω_1 − Q_l1·sgn(Δp)     M_1 = ε_1·D_1·Δp + M_l1·sgn(ω_1)
//   unit 2:  Q_2 = ε_2·D_2·ω_2 + Q_l2·sgn(Δp)     M_2 = ε_2·D_2·Δp − M_l2·sgn(ω_2)
// Q_1 is the flow unit 1 delivers into the loop, Q_2 the flow unit 2 takes out;
// M_1 the torque its shaft must supply, M_2 the torque its shaft delivers.
// Leakage always runs from high to low pressure and friction opposes rotation,
// so pumping, motoring and both regenerative regimes need no special cases.
// The same signs give the power balance  M_1ω_1 − ΔpQ_1 = Q_l1|Δp| + M_l1|ω_1|  (and
// likewise for unit 2), which is what the loss accounting reports.
#include <limits>

#include "hmt/loss_models.hpp"

namespace hmt {

enum class UnitRole { primary, secondary };  // unit 1 ("pump"), unit 2 ("motor")

template <class P> struct HydrostaticUnit {
  P displacement;            // D [m³/rad] at ε = 1
  LossModel<P> loss_model;   // loss magnitudes
  P max_speed = num::constant<P>(std::numeric_limits<double>::infinity());  // rated |ω| [rad/s]
};

template <class V> struct UnitState {
  V Q;       // flow delivered into the loop (unit 1) or taken from it (unit 2) [m³/s]
  V M;       // shaft torque supplied to (unit 1) or delivered by (unit 2) the unit [N·m]
  V Q_loss;  // leakage magnitude [m³/s]
  V M_loss;  // torque-loss magnitude [N·m]
};

// Is the unit taking shaft power and delivering hydraulic power (ISO 4409 "pump")?
template <UnitRole role, class E, class V> HMT_INLINE num::mask_t<V> is_pumping(const E& eps, const V& omega, const V& dp) {
  const V p = eps * omega * dp;
  if constexpr (role == UnitRole::primary) return num::gt(p, num::constant<V>(0.0));
  else return num::lt(p, num::constant<V>(0.0));
}

// The signs of leakage and friction, exact (width 0) or smoothed as x/√(x² + w²) for
// gradient-based design, where a unit passing zero speed or pressure would otherwise
// make the solution jump (the friction torque flips). Widths in rad/s and Pa.
struct SignSmoothing {
  double omega = 0.0;
  double dp = 0.0;
  // Width [rad/s] of the smoothed direction of power flow in the gear meshes (circuit.hpp
  // mesh_out, mesh_in); 0: exact. The dynamic model smooths it: a mesh that carries a load
  // through zero speed (a vehicle starting on a grade) would otherwise switch between η
  // and 1/η at ω = 0, a jump no implicit step can cross.
  double mesh = 0.0;
  bool operator==(const SignSmoothing&) const = default;
};
//
// The exact sign counts |x| ≤ `still` as zero: a unit at standstill (or at zero pressure) has
// an undetermined static friction (leakage), and which side of zero the round-off of ω puts a
// standing unit on must not decide a Coulomb torque of either sign. The bands are far below
// anything measurable: 1e-9 rad/s (1e-8 rpm) and 1e-6 Pa.
inline constexpr double kStandstillSpeed = 1e-9;  // [rad/s]
inline constexpr double kZeroPressure = 1e-6;     // [Pa]
template <class V> HMT_INLINE V loss_sign(const V& x, double width, double still) {
  if (width == 0.0) {
    // sgn with the dead band: the same two comparisons as a plain sgn.
    const V one = num::constant<V>(1.0), band = num::constant<V>(still);
    return num::select(num::gt(x, band), one, num::select(num::lt(x, V(-band)), V(-one), num::constant<V>(0.0)));
  }
  return V(x / num::sqrt(V(x * x + width * width)));
}

template <UnitRole role, class B, class P, class E, class V>
HMT_INLINE UnitState<V> unit_state(const B& bound_loss, const P& D, const E& eps, const V& omega, const V& dp,
                                   const SignSmoothing& smooth = {}) {
  const LossMagnitudes<V> l = loss(bound_loss, eps, omega, dp, is_pumping<role>(eps, omega, dp));
  const E eD = eps * D;
  const V q_ideal = eD * omega, m_ideal = eD * dp;
  const V sp = loss_sign(dp, smooth.dp, kZeroPressure), sw = loss_sign(omega, smooth.omega, kStandstillSpeed);
  if constexpr (role == UnitRole::primary)
    return {V(q_ideal - l.Q * sp), V(m_ideal + l.M * sw), l.Q, l.M};
  else
    return {V(q_ideal + l.Q * sp), V(m_ideal - l.M * sw), l.Q, l.M};
}

}  // namespace hmt

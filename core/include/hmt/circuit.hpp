#pragma once
// The two basic power split circuits in the k-ratio form of the notes (§1),
// and the assembly of one operating state from given speeds, settings and Δp.
//
// Output coupled (speed split, torque summation):
//   ω_1 = k_p·ω_e − k_mp·ω_o,  ω_o = k_hm·ω_2,  lossless M_e = k_p·M_1, M_o = M_2/k_hm + k_mp·M_1,
//   lockup ratio R_tl = k_p/k_mp.
// Input coupled (torque split, speed summation):
//   ω_1 = k_p·ω_e,  ω_o = k_hm·ω_2 + k_m·ω_e,  lossless M_2 = k_hm·M_o, M_e = k_p·M_1 + k_m·M_o,
//   lockup ratio R_tl = k_m.
//
// Gear losses: each circuit has three gear paths, each with a mesh efficiency
// applied in the direction the power actually flows through it (so power that
// circulates in MR/VR pays it every time it passes):
//   eta_1     path between the planetary/engine and unit 1,
//   eta_2     path between unit 2 and the planetary/output,
//   eta_mech  the mechanical path through the planetary from engine to output.
// With all three at 1 the relations above hold exactly.
#include <limits>
#include <stdexcept>
#include <string>

#include "hmt/hydrostatic_unit.hpp"

namespace hmt {

template <class P> struct GearEfficiencies {
  P eta_1 = num::constant<P>(1.0);
  P eta_2 = num::constant<P>(1.0);
  P eta_mech = num::constant<P>(1.0);
};

template <class P> struct OutputCoupled {
  static constexpr const char* name = "output_coupled";
  P k_p, k_mp, k_hm;
  GearEfficiencies<P> eta{};
};

template <class P> struct InputCoupled {
  static constexpr const char* name = "input_coupled";
  P k_p, k_m, k_hm;
  GearEfficiencies<P> eta{};
};

template <class P> P lockup_ratio(const OutputCoupled<P>& c) { return P(c.k_p / c.k_mp); }
template <class P> P lockup_ratio(const InputCoupled<P>& c) { return c.k_m; }

// Construction from the lockup ratio: the dependent ratio is derived.
template <class P> OutputCoupled<P> output_coupled_from_lockup(P k_p, P R_tl, P k_hm) {
  return {k_p, P(k_p / R_tl), k_hm};
}
template <class P> InputCoupled<P> input_coupled_from_lockup(P k_p, P R_tl, P k_hm) {
  return {k_p, R_tl, k_hm};
}

// Throws std::invalid_argument naming the ratio when the circuit is singular
// (a zero or non-finite ratio, an efficiency outside (0, 1]).
void validate(const OutputCoupled<double>& c);
void validate(const InputCoupled<double>& c);

// ---- gear path with mesh efficiency (same speed coordinate on both sides) ----
// The direction of power flow picks η or 1/η. A path at standstill (|ω| ≤ kStandstillSpeed,
// hydrostatic_unit.hpp) counts as driven forward, as at ω = 0 exactly, so that round-off in ω
// of a standing path does not choose between η and 1/η.
template <class V> HMT_INLINE num::mask_t<V> forward_flow(const V& T, const V& omega) {
  return num::mask_or(num::ge(V(T * omega), num::constant<V>(0.0)),
                      num::le(V(num::abs(omega)), num::constant<V>(kStandstillSpeed)));
}
// Torque delivered out of the path when T_in is delivered into it. With a width w > 0 the
// direction is smoothed in ω (SignSmoothing::mesh): with c = (1/η + η)/2, d = (1/η − η)/2,
//   T_out = c·T − d·|T|·σ(ω),  T_in = c·T + d·|T|·σ(ω),  σ(ω) = ω/√(ω² + w²),
// the exact law where |ω| ≫ w, continuous through ω = 0 (and through T = 0 at any ω).
template <class V, class P> HMT_INLINE V mesh_out(const V& T_in, const V& omega, const P& eta, double width = 0.0) {
  if (width > 0.0) {
    const V sigma = V(omega / num::sqrt(V(omega * omega + width * width)));
    const P c = P(0.5 * P(1.0 / eta + eta)), d = P(0.5 * P(1.0 / eta - eta));
    return V(c * T_in - d * V(num::abs(T_in) * sigma));
  }
  return num::select(forward_flow(T_in, omega), V(T_in * eta), V(T_in / eta));
}
// Torque that must be delivered into the path for T_out to come out.
template <class V, class P> HMT_INLINE V mesh_in(const V& T_out, const V& omega, const P& eta, double width = 0.0) {
  if (width > 0.0) {
    const V sigma = V(omega / num::sqrt(V(omega * omega + width * width)));
    const P c = P(0.5 * P(1.0 / eta + eta)), d = P(0.5 * P(1.0 / eta - eta));
    return V(c * T_out + d * V(num::abs(T_out) * sigma));
  }
  return num::select(forward_flow(T_out, omega), V(T_out / eta), V(T_out * eta));
}

// ---- kinematics ----
template <class V> struct UnitSpeeds { V omega_1, omega_2; };

template <class P, class V> HMT_INLINE UnitSpeeds<V> unit_speeds(const OutputCoupled<P>& c, const V& w_e, const V& w_o) {
  return {V(c.k_p * w_e - c.k_mp * w_o), V(w_o / c.k_hm)};
}
template <class P, class V> HMT_INLINE UnitSpeeds<V> unit_speeds(const InputCoupled<P>& c, const V& w_e, const V& w_o) {
  return {V(c.k_p * w_e), V((w_o - c.k_m * w_e) / c.k_hm)};
}

// Output speed with lossless units: flow continuity ε_1D_1ω_1 = ε_2D_2ω_2 solved for ω_o
// (a = ε_1D_1, b = ε_2D_2). Settings for which no speed is defined give a non-finite value.
template <class P, class V>
HMT_INLINE V lossless_output_speed(const OutputCoupled<P>& c, const V& w_e, const V& a, const V& b) {
  return V(a * c.k_p * w_e / V(a * c.k_mp + b / c.k_hm));
}
template <class P, class V>
HMT_INLINE V lossless_output_speed(const InputCoupled<P>& c, const V& w_e, const V& a, const V& b) {
  return V(c.k_hm * a * c.k_p * w_e / b + c.k_m * w_e);
}
// Lossless Δp per unit output torque and per unit engine torque: Δp = M/den.
template <class P, class V> V output_torque_per_dp(const OutputCoupled<P>& c, const V& a, const V& b) {
  return V(b / c.k_hm + c.k_mp * a);
}
template <class P, class V> V output_torque_per_dp(const InputCoupled<P>& c, const V& a, const V& b) {
  return V(b / c.k_hm);
}
template <class P, class V> V engine_torque_per_dp(const OutputCoupled<P>& c, const V& a, const V& b) {
  return V(c.k_p * a);
}
template <class P, class V> V engine_torque_per_dp(const InputCoupled<P>& c, const V& a, const V& b) {
  return V(c.k_p * a + c.k_m * b / c.k_hm);
}

// Ideal hydrostatic power ratio from kinematics (notes §1): OC 1 − R_t/R_tl, IC 1 − R_tl/R_t.
template <class P, class V> V ideal_power_ratio(const OutputCoupled<P>& c, const V& R_t) {
  return V(num::constant<V>(1.0) - R_t / lockup_ratio(c));
}
template <class P, class V> V ideal_power_ratio(const InputCoupled<P>& c, const V& R_t) {
  return V(num::constant<V>(1.0) - lockup_ratio(c) / R_t);
}

// ---- one operating state ----
template <class V> struct CircuitState {
  V omega_1, omega_2;
  UnitState<V> unit_1, unit_2;
  V M_e, M_o;                   // engine torque supplied, output torque delivered [N·m]
  V L_gear_1, L_gear_2, L_mech; // gear path losses [W], ≥ 0
};

// Torques of the output-coupled planetary: it takes k_p·M_A from the engine and
// delivers M_A toward unit 1 and k_mp·M_A toward the output (virtual work, §1).
template <class P, class V>
HMT_INLINE void assemble_torques(const OutputCoupled<P>& c, const V& w_e, const V& w_o, CircuitState<V>& s,
                                 double mesh_width = 0.0) {
  const V M_A = mesh_in(s.unit_1.M, s.omega_1, c.eta.eta_1, mesh_width);
  const V mech_in = c.k_mp * M_A;
  const V mech_out = mesh_out(mech_in, w_o, c.eta.eta_mech, mesh_width);
  const V hyd_in = s.unit_2.M / c.k_hm;
  const V hyd_out = mesh_out(hyd_in, w_o, c.eta.eta_2, mesh_width);
  s.M_e = c.k_p * M_A;
  s.M_o = mech_out + hyd_out;
  s.L_gear_1 = (M_A - s.unit_1.M) * s.omega_1;
  s.L_mech = (mech_in - mech_out) * w_o;
  s.L_gear_2 = (hyd_in - hyd_out) * w_o;
}

// Torques of the input-coupled circuit: unit 1 hangs on the engine through k_p;
// the planetary delivers M_o' when its unit-2 member takes k_hm·M_o' and its
// engine member k_m·M_o'.
template <class P, class V>
HMT_INLINE void assemble_torques(const InputCoupled<P>& c, const V& w_e, const V& w_o, CircuitState<V>& s,
                                 double mesh_width = 0.0) {
  const V e1_out = c.k_p * s.unit_1.M;
  const V e1_in = mesh_in(e1_out, w_e, c.eta.eta_1, mesh_width);
  const V ring = mesh_out(s.unit_2.M, s.omega_2, c.eta.eta_2, mesh_width);
  const V M_o = ring / c.k_hm;
  const V mech_out = c.k_m * M_o;
  const V mech_in = mesh_in(mech_out, w_e, c.eta.eta_mech, mesh_width);
  s.M_e = e1_in + mech_in;
  s.M_o = M_o;
  s.L_gear_1 = (e1_in - e1_out) * w_e;
  s.L_gear_2 = (s.unit_2.M - ring) * s.omega_2;
  s.L_mech = (mech_in - mech_out) * w_e;
}

// The whole state for given engine and output speeds, settings and Δp.
// B1, B2 are bound loss models (loss_models.hpp); the settings E may be a plainer
// scalar than V (constant settings inside the forward Newton solve).
template <class Circuit, class B1, class B2, class P, class V, class E>
HMT_INLINE CircuitState<V> circuit_state(const Circuit& c, const B1& loss_1, const B2& loss_2, const P& D_1, const P& D_2,
                              const V& w_e, const V& w_o, const E& eps_1, const E& eps_2, const V& dp,
                              const SignSmoothing& smooth = {}) {
  CircuitState<V> s;
  const UnitSpeeds<V> w = unit_speeds(c, w_e, w_o);
  s.omega_1 = w.omega_1;
  s.omega_2 = w.omega_2;
  s.unit_1 = unit_state<UnitRole::primary>(loss_1, D_1, eps_1, w.omega_1, dp, smooth);
  s.unit_2 = unit_state<UnitRole::secondary>(loss_2, D_2, eps_2, w.omega_2, dp, smooth);
  assemble_torques(c, w_e, w_o, s, smooth.mesh);
  return s;
}

}  // namespace hmt

namespace hmt {

// Member speeds of the planetary for the thesis layouts (§3.1.3, §3.2.3), given
// its stationary ratio i = R/S: the engine drives the sun directly, the carrier
// drives the output, and the ring is geared to unit 1 (output coupled) or
// unit 2 (input coupled); the fixed ratios that reproduce the circuit's k's are
// derived. Speeds satisfy Willis, ω_s + i·ω_r = (1 + i)·ω_c.
template <class V> struct MemberSpeeds { V sun, ring, carrier; };

template <class P, class V>
MemberSpeeds<V> member_speeds(const OutputCoupled<P>& c, double i, const V& w_e, const V& w_1, const V& w_o) {
  // ω_r = −ω_1/(i·k_p), ω_c = k_mp·ω_o/(k_p·(1 + i))
  return {w_e, V(-w_1 / (i * c.k_p)), V(c.k_mp * w_o / (c.k_p * (1.0 + i)))};
}
template <class P, class V>
MemberSpeeds<V> member_speeds(const InputCoupled<P>& c, double i, const V& w_e, const V& w_2, const V& w_o) {
  // ω_r = k_hm·ω_2/(i·k_m), ω_c = ω_o/((1 + i)·k_m)
  return {w_e, V(c.k_hm * w_2 / (i * c.k_m)), V(w_o / ((1.0 + i) * c.k_m))};
}

}  // namespace hmt

#pragma once
// One range of a generic layout (topology.hpp) as a circuit of the steady-state kernel
// (steady_state.hpp), so that a range gets today's forward and inverse solves, unit losses,
// limits and status flags.
//
// Kinematics: with the range's clutches engaged the mechanism has two degrees of freedom,
// the engine and the output, and the unit speeds are linear in them:
//   ω_1 = k_1e·ω_e + k_1o·ω_o,   ω_2 = k_2e·ω_e + k_2o·ω_o.
// Lossless statics by virtual work: M_e = k_1e·M_1 − k_2e·M_2, M_o = k_2o·M_2 − k_1o·M_1
// (M_1 taken by unit 1, M_2 given by unit 2). Today's circuits are the cases
// output coupled (k_p, −k_mp, 0, 1/k_hm) and input coupled (k_p, 0, −k_m/k_hm, 1/k_hm).
//
// Mesh losses (topology.hpp: planetaries in the carrier frame, gears by the direction of
// power): for a fixed sign pattern w of the elements the torques are linear in the unit
// torques, M_e = c_e1·M_1 + c_e2·M_2, M_o = c_o1·M_1 + c_o2·M_2, and so is every element's
// torque. These coefficients are tabulated once per range for every pattern of the elements
// that carry torque in it (2^m patterns, m ≤ 16). At a point the pattern is found by
// iteration from the all-forward one: the signs of the element powers under a pattern
// select the next, until they agree. The losses are the elements' own, so the power balance
// P_in + M_2·ω_2 = M_1·ω_1 + P_out + Σ losses holds to round-off.
//
// Scalars: the coefficients are double (P = double); the point's V may be double, the
// kernel's Dual<double>, or a Jet (the pattern is chosen on values).
#include <memory>
#include <stdexcept>
#include <vector>

#include "hmt/circuit.hpp"
#include "hmt/steady_state.hpp"
#include "hmt/topology.hpp"

namespace hmt {

// An element that carries torque in the range, and its coefficients per pattern.
struct RangeElement {
  std::string name;
  // Sign speed s = s_e·ω_e + s_o·ω_o: the element's power sign is sign(sign_factor·T·s), T
  // its torque coefficient below (carrier-frame speed at the sun of a planetary; the from
  // side of a gear).
  double s_e = 0, s_o = 0, sign_factor = 1;
};
struct RangePattern {
  double c_e1 = 0, c_e2 = 0, c_o1 = 0, c_o2 = 0;
  // Per element: its torque T = g1·M_1 + g2·M_2, and its loss T·(l_e·ω_e + l_o·ω_o) ≥ 0.
  std::vector<double> g1, g2, l_e, l_o;
};
struct RangeTable {
  std::vector<RangeElement> elements;  // those that carry torque (m of them)
  std::vector<RangePattern> patterns;  // 2^m; bit j set: element j runs backwards (w = −1)
};

template <class P> struct RangeCircuit {
  static constexpr const char* name = "topology_range";
  P k_1e, k_1o, k_2e, k_2o;
  std::shared_ptr<const RangeTable> table;  // the mesh-loss patterns
};

// The circuit of range `range`. Throws std::invalid_argument naming the range when the
// engine alone fixes its output speed (a fixed-ratio range: the units do not set it) or it
// has more than 16 elements that carry torque.
RangeCircuit<double> range_circuit(const Topology& t, int range);

namespace detail {
template <class V> double scalar_value(const V& x) {
  if constexpr (std::is_floating_point_v<V>) return x;
  else if constexpr (num::is_dual_v<V>) return scalar_value(x.v);
  else {
    static_assert(!num::is_lanes_v<V>, "range circuits solve points one at a time");
    return x.a;  // ceres::Jet
  }
}
}  // namespace detail

template <class P, class V> HMT_INLINE UnitSpeeds<V> unit_speeds(const RangeCircuit<P>& c, const V& w_e, const V& w_o) {
  return {V(c.k_1e * w_e + c.k_1o * w_o), V(c.k_2e * w_e + c.k_2o * w_o)};
}
// Flow continuity a·ω_1 = b·ω_2 solved for ω_o.
template <class P, class V> HMT_INLINE V lossless_output_speed(const RangeCircuit<P>& c, const V& w_e, const V& a, const V& b) {
  return V(w_e * V(b * c.k_2e - a * c.k_1e) / V(a * c.k_1o - b * c.k_2o));
}
template <class P, class V> V output_torque_per_dp(const RangeCircuit<P>& c, const V& a, const V& b) {
  return V(b * c.k_2o - a * c.k_1o);
}
template <class P, class V> V engine_torque_per_dp(const RangeCircuit<P>& c, const V& a, const V& b) {
  return V(a * c.k_1e - b * c.k_2e);
}
// Lossless P_h/P_in at speed ratio R: ω_1·ω_2/(ω_e·(k_1e·ω_2 − k_2e·ω_1)) from the flow and
// the torques above, = (k_1e + k_1o·R)(k_2e + k_2o·R) / (R·(k_1e·k_2o − k_2e·k_1o)):
// 1 − R/R_tl output coupled, 1 − R_tl/R input coupled.
template <class P, class V> V ideal_power_ratio(const RangeCircuit<P>& c, const V& R) {
  return V(V(c.k_1e + c.k_1o * R) * V(c.k_2e + c.k_2o * R) / V(R * (c.k_1e * c.k_2o - c.k_2e * c.k_1o)));
}

// The pattern at a state with unit torques (M_1, M_2) and speeds (ω_e, ω_o): iteration from
// all forward. An element whose power is below 1e-12 of the units' keeps its sign.
int range_pattern(const RangeTable& t, double M_1, double M_2, double w_e, double w_o, double w_1, double w_2);

template <class P, class V>
HMT_INLINE void assemble_torques(const RangeCircuit<P>& c, const V& w_e, const V& w_o, CircuitState<V>& s,
                                 double /*mesh_width: the patterns are exact; no dynamic model runs a range circuit*/ = 0.0) {
  const RangeTable& t = *c.table;
  const V& M_1 = s.unit_1.M;
  const V& M_2 = s.unit_2.M;
  const int k = range_pattern(t, detail::scalar_value(M_1), detail::scalar_value(M_2), detail::scalar_value(w_e), detail::scalar_value(w_o),
                              detail::scalar_value(s.omega_1), detail::scalar_value(s.omega_2));
  const RangePattern& p = t.patterns[std::size_t(k)];
  s.M_e = V(p.c_e1 * M_1 + p.c_e2 * M_2);
  s.M_o = V(p.c_o1 * M_1 + p.c_o2 * M_2);
  V loss = num::constant<V>(0.0);
  for (std::size_t j = 0; j < t.elements.size(); ++j)
    loss = V(loss + V(p.g1[j] * M_1 + p.g2[j] * M_2) * V(p.l_e[j] * w_e + p.l_o[j] * w_o));
  s.L_gear_1 = num::constant<V>(0.0);
  s.L_gear_2 = num::constant<V>(0.0);
  s.L_mech = loss;  // every mesh loss of the range
}

// Every range of a layout ready to solve, and the shift schedule: range r serves speed ratios
// up to boundary[r] (the last one all above). The boundary is the synchronous shift point to
// range r + 1; a shift without one, or synchronous only at rest (where a Vario-like layout
// changes range), is made at the end of range r, its ratio_max.
struct RangeSet {
  std::vector<std::string> names;
  std::vector<RangeCircuit<double>> circuits;
  std::vector<double> ratio_min, ratio_max, boundary;
  TopoUnit pump, motor;  // the settings' travel
};
RangeSet range_set(const Topology& t);
// The schedule's boundaries alone (RangeSet::boundary) from a range analysis.
std::vector<double> shift_boundaries(const Topology& t, const RangeAnalysis& a);
int scheduled_range(const RangeSet& s, double ratio);
// Whether settings lie within the units' travel (to 1e-9).
bool within_travel(const RangeSet& s, double eps_1, double eps_2);

// How a multi-range sweep or design picks the range of a point: by the shift schedule
// (RangeSet::boundary), or the most efficient of the ranges that reach the speed ratio.
enum class RangeChoice { schedule, best_efficiency };

// One point: the inverse solve at (ω_e, ω_o) with the load in range r of the set (the units,
// fluid and limits from `units`; its circuit unused); a setting outside the units' travel
// adds status eps_range.
OperatingPoint<double> solve_in_range(const RangeSet& s, int r, const Transmission<double>& units, double omega_e, double omega_o,
                                      Load load, double target, const SolverOptions& o);
// The point in the range the choice picks (its index in *range, −1 when none solved): the
// scheduled one, or by best efficiency the feasible point of highest η among the ranges that
// reach the ratio (failing that a solved one with the lowest |Δp|, failing that unsolved).
OperatingPoint<double> solve_chosen(const RangeSet& s, RangeChoice choice, const Transmission<double>& units, double omega_e,
                                    double omega_o, Load load, double target, const SolverOptions& o, int* range);

// Per-element losses [W] at a solved state (for reports), in the order of table.elements.
std::vector<double> range_element_losses(const RangeCircuit<double>& c, double M_1, double M_2, double w_e, double w_o);

}  // namespace hmt

#pragma once
// The engine of the dynamic powertrain (notes §4, thesis §6.1): a full-load torque
// curve, a motoring (drag) torque, a speed governor between them, the accessory load
// and, optionally, a BSFC map for fuel.
//
// Full-load curve, either
//   model two of Ni & Henclewood (2008):  T(ω) = C3 + C2·(ω − ω_pt)²  with
//     C2 = −P_max/(2ω_pp²(ω_pp − ω_pt)),  C3 = P_max(3ω_pp − ω_pt)/(2ω_pp²),
//     so that P = Tω has P(ω_pp) = P_max and dP/dω = 0 there (thesis eqs 65–73, with
//     erratum 8 of the notes: eq 70's (ω − ω_pt) is (ω_pp − ω_pt), and eq 72's T_max is C3);
//   or a table ω → T.
// Either is held at zero where it would go negative (far above rated speed).
//
// Governor: a fuel fraction u ∈ [0, 1] sets the brake torque between motoring and full load,
//   T = u·(T_full(ω) + T_drag(ω)) − T_drag(ω),
// so u = 0 is a fuel cut (the engine drags with T_drag) and u = 1 full load. Either
//   droop:  u = clamp((ω_set − ω)/(δ·ω_set), 0, 1)   (δ the droop: full load δ·ω_set below the set speed),
//   PI:     u = clamp(k_p·(ω_set − ω) + z, 0, 1),  dz/dt = k_i·(ω_set − ω) + (u − u_raw)/τ_aw
//           (back-calculation anti-windup: z stops growing while u is held at a limit).
//
// Accessory torque (thesis eq 93): M_a = a_0 + a_1·ω  (a_0 = 20 N·m, a_1 = 0.0126 N·m·s/rad).
//
// Fuel (fuel_map.hpp): with a map, the fuel rate at (ω, T) while the brake power is positive,
// zero otherwise (fuel cut when motoring). Outside the map its edge values hold, and the
// simulator counts the fuelled time spent there (fuel_status).
#include <optional>
#include <string>
#include <type_traits>

#include "hmt/fuel_map.hpp"
#include "hmt/piecewise_linear.hpp"

namespace hmt {

struct EngineModelTwo {
  double P_max;  // [W] at ω_pp
  double w_pp;   // speed of peak power [rad/s]
  double w_pt;   // speed of peak torque [rad/s], < ω_pp
  bool operator==(const EngineModelTwo&) const = default;
  double C2() const { return -P_max / (2.0 * w_pp * w_pp * (w_pp - w_pt)); }
  double C3() const { return P_max * (3.0 * w_pp - w_pt) / (2.0 * w_pp * w_pp); }
};

enum class GovernorKind { droop, pi };

struct Governor {
  GovernorKind kind = GovernorKind::pi;
  double droop = 0.05;      // δ of the droop governor, (0, 1)
  double k_p = 0.05;        // PI: fuel fraction per rad/s of speed error
  double k_i = 0.5;         // PI: fuel fraction per rad of integrated speed error [1/(rad/s·s)]
  double t_antiwindup = 0.1;  // PI back-calculation time constant τ_aw [s]
  bool operator==(const Governor&) const = default;
};

struct EngineDynamics {
  std::optional<EngineModelTwo> model_two;  // the full-load curve: this, or
  PiecewiseLinear full_load;                //   a table ω [rad/s] → T [N·m]
  PiecewiseLinear drag;                     // motoring torque ω → T_drag ≥ 0 [N·m]
  double inertia = 1.0;                     // crank, flywheel and what turns with ω_e [kg·m²]
  double accessory_0 = 20.0;                // a_0 [N·m]
  double accessory_1 = 0.0126;              // a_1 [N·m·s/rad]
  Governor governor{};
  std::optional<FuelMap> fuel_map;          // fuel over ω × T, as BSFC or as a rate
  bool operator==(const EngineDynamics&) const = default;

  // Throws std::invalid_argument naming the field (a curve without points, ω_pt ≥ ω_pp, …).
  void validate() const;

  template <class V> V full_load_torque(const V& w) const {
    V T;
    if (model_two) {
      const V d = V(w - model_two->w_pt);
      T = num::constant<V>(model_two->C3()) + model_two->C2() * V(d * d);
    } else if constexpr (std::is_same_v<V, double>) {
      T = full_load(w);  // bisection: a measured curve has a hundred points
    } else {
      T = full_load.at(w);
    }
    return num::max(T, num::constant<V>(0.0));
  }
  template <class V> V drag_torque(const V& w) const { return num::max(drag.at(w), num::constant<V>(0.0)); }
  template <class V> V accessory_torque(const V& w) const { return V(accessory_0 + accessory_1 * w); }
  // Brake torque at fuel fraction u.
  template <class V> V torque(const V& w, const V& u) const {
    const V drag_T = drag_torque(w);
    return V(u * V(full_load_torque(w) + drag_T) - drag_T);
  }
  // Raw (unclamped) governor output and its clamp to [0, 1].
  template <class V> V governor_raw(const V& w, const V& w_set, const V& z) const {
    if (governor.kind == GovernorKind::droop) return V(V(w_set - w) / V(governor.droop * w_set));
    return V(governor.k_p * V(w_set - w) + z);
  }
  // dz/dt of the PI governor (0 for droop).
  template <class V> V governor_rate(const V& w, const V& w_set, const V& u_raw, const V& u) const {
    if (governor.kind == GovernorKind::droop) return num::constant<V>(0.0);
    return V(governor.k_i * V(w_set - w) + V(u - u_raw) / governor.t_antiwindup);
  }
  // Fuel mass rate [kg/s] at brake torque T and speed ω.
  template <class V> V fuel_rate(const V& w, const V& T) const {
    if (!fuel_map) return num::constant<V>(0.0);
    return fuel_map->rate(w, T);
  }
  // Speed of peak power (model two: ω_pp; a table: the breakpoint of highest T·ω).
  double rated_speed() const;
  double max_power() const;
};

}  // namespace hmt

#pragma once
// Final drive, wheel, tyre and vehicle of the dynamic powertrain (notes §4, thesis §6.3–6.5).
//
//   final drive   ω_w = ω_o/i_fr, mesh efficiency η_fd in the direction of power flow
//   wheel         J_w·dω_w/dt = M_fr − F_t·r_w − k_fω·ω_w − M_fω0·sgn(ω_w) − M_b·sgn(ω_w)
//                 (thesis eq 88 with erratum 9: F_t, and the Coulomb term's sign)
//   tyre          F_t = N·tanh(k·(v_r − v)/(|v| + e)),  v_r = ω_w·r_w   (eq 86), or rolling
//                 without slip (v = v_r; the vehicle's mass then turns with the wheel)
//   vehicle       M_v·dv/dt = F_t − F_roll − F_aero − k_fv·v − F_grade − F_load − F_draft
//                 F_roll = c_rr·M_v·g·cos θ·sgn(v), F_aero = ρ·c_dA·v|v|/2, F_grade = M_v·g·sin θ,
//                 F_load a given force against the direction of travel (the thesis's 5000 N,
//                 a drawbar load), F_draft an implement's draft (ASABE D497):
//                 F_draft = F_i·(A + B·S + C·S²)·W·T·sgn(v), S the speed in km/h.
// The Coulomb signs (rolling, wheel friction, brakes, draft) are smoothed as x/√(x² + w²)
// with a width of `still_speed`: a standing vehicle then holds still under a small force
// instead of chattering about zero, and the implicit integrator sees a continuous force.
#include "hmt/num.hpp"

namespace hmt {

inline constexpr double kGravity = 9.80665;  // [m/s²]

struct Draft {
  double F_i = 1.0;                 // soil texture factor (fine 1, medium 0.7, coarse 0.45)
  double A = 0.0, B = 0.0, C = 0.0; // machine parameters [N per unit width and depth], [·h/km], [·h²/km²]
  double width = 0.0;               // W: width [m] or number of rows/tools, as A, B, C are given
  double depth = 1.0;               // T: tillage depth [cm] (1 for implements without depth)
  bool operator==(const Draft&) const = default;
  bool active() const { return width > 0.0 && (A != 0.0 || B != 0.0 || C != 0.0); }
};

struct Tyre {
  bool slip = false;       // false: rolling without slip
  double normal_force = 0; // N on the driven wheels [N]
  double k = 10.0;         // slip stiffness of eq 86 [-]
  double e = 0.1;          // regularisation of eq 86 [m/s]
  bool operator==(const Tyre&) const = default;
};

struct VehicleDynamics {
  double mass;                   // M_v [kg]
  double rolling_resistance = 0; // c_rr [-]
  double cd_a = 0;               // drag area c_d·A [m²]
  double air_density = 1.2;      // ρ [kg/m³]
  double viscous = 0;            // k_fv [N·s/m] (thesis eq 89)
  double final_drive;            // i_fr, output shaft to wheel
  double final_drive_efficiency = 1.0;  // η_fd
  double wheel_radius;           // r_w [m]
  double wheel_inertia = 0;      // J_w, all wheels turning with ω_w [kg·m²]
  double wheel_viscous = 0;      // k_fω [N·m·s/rad]
  double wheel_coulomb = 0;      // M_fω0 [N·m]
  double brake_torque_max = 0;   // service brakes at the wheel [N·m]
  Tyre tyre{};
  Draft draft{};
  double still_speed = 0.01;     // width of the smoothed Coulomb signs [m/s]

  bool operator==(const VehicleDynamics&) const = default;
  void validate() const;  // throws std::invalid_argument naming the field

  // Smoothed sign of a speed v [m/s] (or a wheel speed scaled to m/s).
  template <class V> V sign(const V& v) const { return V(v / num::sqrt(V(v * v + still_speed * still_speed))); }
  template <class V> V draft_force(const V& v) const {
    if (!draft.active()) return num::constant<V>(0.0);
    const V S = V(num::abs(v) * 3.6);
    return V(draft.F_i * draft.width * draft.depth * V(draft.A + draft.B * S + draft.C * V(S * S)) * sign(v));
  }
  template <class V> V tyre_force(const V& v_r, const V& v) const {
    const V s = V(tyre.k * V(v_r - v) / V(num::abs(v) + tyre.e));
    return V(tyre.normal_force * num::tanh(s));
  }
};

}  // namespace hmt

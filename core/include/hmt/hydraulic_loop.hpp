#pragma once
// The closed hydrostatic loop between the units (notes §2, thesis §6.2):
//   (V_0/B)·dΔp/dt = Q_1 − Q_2 − Q_relief(Δp)
// Δp is seen from unit 1's delivery port; V_0 the volume of the line under pressure and
// B the oil's bulk modulus. The low-pressure side is held by the charge circuit (thesis
// assumption c). The stored energy is V_0·Δp²/(2B).
// Relief valves, one each way with the same setting: Q_relief = G·(|Δp| − p_c)·sgn(Δp)
// above the cracking pressure p_c, zero below (G the pressure–flow slope).
// Displacement actuators: first-order lags with a rate limit,
//   dε/dt = clamp((ε_cmd − ε)/τ, −r, r);  τ = 0 sets ε = ε_cmd (an ideal actuator).
#include <limits>

#include "hmt/num.hpp"

namespace hmt {

struct LoopDynamics {
  double line_volume;        // V_0 [m³]
  double relief_pressure = std::numeric_limits<double>::infinity();  // p_c [Pa]
  double relief_slope = 0;   // G [m³/(s·Pa)]
  bool operator==(const LoopDynamics&) const = default;
  void validate() const;     // throws std::invalid_argument naming the field

  template <class V> V relief_flow(const V& dp) const {
    if (!(relief_pressure < std::numeric_limits<double>::infinity())) return num::constant<V>(0.0);
    const V over = num::max(V(num::abs(dp) - relief_pressure), num::constant<V>(0.0));
    return V(relief_slope * over * num::sgn(dp));
  }
};

struct Actuator {
  double time_constant = 0;  // τ [s]; 0: ideal
  double rate_limit = std::numeric_limits<double>::infinity();  // r [1/s]
  bool operator==(const Actuator&) const = default;
  void validate(const char* which) const;
  bool ideal() const { return time_constant == 0.0; }
  template <class V> V rate(const V& eps, const V& cmd) const {
    if (ideal()) return num::constant<V>(0.0);
    const V r = V(V(cmd - eps) / time_constant);
    if (!(rate_limit < std::numeric_limits<double>::infinity())) return r;
    return num::clamp(r, num::constant<V>(-rate_limit), num::constant<V>(rate_limit));
  }
};

}  // namespace hmt

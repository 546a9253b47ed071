#pragma once
// The closed hydrostatic loop between the units (notes §2, thesis §6.2):
//   (V_0/B)·dΔp/dt = Q_1 − Q_2 − Q_relief(Δp)
// Δp is seen from unit 1's delivery port; V_0 the volume of the line under pressure and
// B the oil's bulk modulus. The low-pressure side is held by the charge circuit (thesis
// assumption c). The stored energy is V_0·Δp²/(2B).
// Relief valves, one each way with the same setting: Q_relief = G·(|Δp| − p_c)·sgn(Δp)
// above the cracking pressure p_c, zero below (G the pressure–flow slope).
// Pressure cut-off (the units' controller, with a trace's driver; simulation.hpp): as the loop
// pressure rises through the band [p_co − w, p_co] the commanded settings are taken back to the
// lossless ones at the units' speeds, so that the loop holds near p_co and the machine's
// tractive limit is its torque there — the relief valves, above p_co, stay shut but against
// pressure peaks, instead of carrying the settings' lead as flow (a slipping clutch).
// Displacement actuators: first-order lags with a rate limit,
//   dε/dt = clamp((ε_cmd − ε)/τ, −r, r);  τ = 0 sets ε = ε_cmd (an ideal actuator).
#include <limits>

#include "hmt/num.hpp"

namespace hmt {

struct LoopDynamics {
  double line_volume;        // V_0 [m³]
  double relief_pressure = std::numeric_limits<double>::infinity();  // p_c [Pa]
  double relief_slope = 0;   // G [m³/(s·Pa)]
  double cutoff_pressure = std::numeric_limits<double>::infinity();  // p_co [Pa]; ∞: none
  double cutoff_band = 0;    // w [Pa] (0: 5 % of p_co)
  bool operator==(const LoopDynamics&) const = default;
  void validate() const;     // throws std::invalid_argument naming the field

  bool has_cutoff() const { return cutoff_pressure < std::numeric_limits<double>::infinity(); }
  double band() const { return cutoff_band > 0.0 ? cutoff_band : 0.05 * cutoff_pressure; }
  // The pressure the machine's tractive limit is taken at: p_co, or the relief valves' p_c.
  double pressure_limit() const { return has_cutoff() ? cutoff_pressure : relief_pressure; }
  // The cut-off's fraction at Δp: 0 below the band, 1 at p_co and above.
  template <class V> V cutoff(const V& dp) const {
    if (!has_cutoff()) return num::constant<V>(0.0);
    const double w = band();
    return num::clamp(V(V(num::abs(dp) - (cutoff_pressure - w)) / w), num::constant<V>(0.0), num::constant<V>(1.0));
  }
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

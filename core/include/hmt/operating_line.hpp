#pragma once
// The engine's operating line: where a CVT lets the engine run for the power asked of it.
//
// The minimum-fuel line of a fuel map (fuel_map.hpp): for each brake power P, the speed
// ω ∈ [ω_lo, ω_hi] of least fuel rate among those where the engine can give P — the torque
// T = P/ω within the map and at most the full-load torque at ω. The search is a scan at
// `speed_step` together with the map's own grid speeds, and where the full-load curve
// bounds the torque, the speed at which it gives P exactly (to a bisection's round-off);
// the best is refined within a step either side (a finer scan, then golden section: inside a
// cell the bilinear map along T = P/ω has its minimum between the scan's speeds).

#include <vector>

#include "hmt/engine.hpp"
#include "hmt/piecewise_linear.hpp"

namespace hmt {

struct OperatingLine {
  // Ascending power from the line's lowest (P_max/(n − 1)) to the highest the engine gives in
  // [ω_lo, ω_hi], with the speed, torque and fuel rate of least fuel at each.
  std::vector<double> power, speed, torque, fuel_rate;  // [W], [rad/s], [N·m], [kg/s]
  // The speed for a power (interpolated; the ends held).
  double speed_at(double P) const;
};

// Throws std::invalid_argument without a fuel map or with no power in [ω_lo, ω_hi].
OperatingLine min_fuel_line(const EngineDynamics& e, double omega_lo, double omega_hi, int n_power = 201,
                            double speed_step = 0.1);

struct EngineControl {
  enum class Strategy { set_speed, operating_line } strategy = Strategy::set_speed;
  double omega_lo = 0, omega_hi = 0;  // [rad/s] the line's speed range
  double rate = 40.0;                 // [rad/s²] the plan's speed rate limit (≈ 380 rpm/s)
  double reserve = 0.1;               // the power margin the plan asks for (fraction)
  OperatingLine line;                 // min_fuel_line over [ω_lo, ω_hi]
  void validate() const;              // throws std::invalid_argument naming the field
};

}  // namespace hmt

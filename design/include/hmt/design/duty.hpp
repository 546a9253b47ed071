#pragma once
// The machine's duty and the design requirements, in SI.
//
// A duty point is a vehicle speed and tractive force at an engine speed, with a
// weight (time share; the objective is the weighted mean loss power, i.e. energy
// lost per unit time of the duty). Requirement points (top speed, maximum
// tractive force) have no weight: they only have to be feasible.
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "hmt/num.hpp"

namespace hmt::design {

struct DutyPoint {
  std::string label;
  double v;        // vehicle speed [m/s] (> 0)
  double F;        // tractive force at the wheels [N]
  double omega_e;  // engine speed [rad/s]
  double weight;   // ≥ 0; 0 for requirement points
};

// Rated speed of a unit against its displacement (a design constraint).
//   catalogue:  n = c·V^b fitted by `hmt size-laws` to the catalogue in shared/data
//               (207 units): pumps 8358·V^−0.217 rpm, motors 11430·V^−0.297 rpm (V in cm³/rev)
//   similarity: n = n_base·(V/V_base)^(−1/3) from the base design's max_speed_rpm
//   none:       no unit speed limit
enum class SpeedLaw { none, catalogue, similarity };

inline constexpr double kCataloguePumpC = 8358.0, kCataloguePumpB = -0.217;
inline constexpr double kCatalogueMotorC = 11430.0, kCatalogueMotorB = -0.297;

struct Requirements {
  double dp_max = std::numeric_limits<double>::infinity();        // [Pa]
  double engine_power = std::numeric_limits<double>::infinity();  // input power limit [W]
  SpeedLaw speed_law = SpeedLaw::none;
  double pump_base_speed = 0, motor_base_speed = 0;  // [rad/s] at the base displacements (similarity)
  double pump_base_cm3 = 0, motor_base_cm3 = 0;
  std::optional<double> lockup_low, lockup_high;     // lockup vehicle speed band [m/s] ...
  double lockup_engine_speed = 0;                    // ... at this engine speed [rad/s]
  std::optional<double> max_size_cm3;                // V_1 + V_2
  std::vector<DutyPoint> points;                     // top speed, maximum force, … (weight 0)
};

// Rated speed [rad/s] of unit 1 (pump) or 2 (motor) of displacement V [cm³/rev].
template <class T> T rated_speed(const Requirements& r, bool pump, const T& V_cm3) {
  const auto pow = [](const T& x, double e) -> T {
    if constexpr (num::is_lanes_v<T>) return num::pow(x, e);
    else {
      using std::pow;
      return T(pow(x, e));
    }
  };
  constexpr double rpm = 2.0 * 3.14159265358979323846 / 60.0;
  switch (r.speed_law) {
    case SpeedLaw::catalogue:
      return pump ? T(kCataloguePumpC * rpm * pow(V_cm3, kCataloguePumpB)) : T(kCatalogueMotorC * rpm * pow(V_cm3, kCatalogueMotorB));
    case SpeedLaw::similarity:
      return pump ? T(r.pump_base_speed * pow(V_cm3 / r.pump_base_cm3, -1.0 / 3.0))
                  : T(r.motor_base_speed * pow(V_cm3 / r.motor_base_cm3, -1.0 / 3.0));
    case SpeedLaw::none: break;
  }
  return T(std::numeric_limits<double>::infinity());
}

}  // namespace hmt::design

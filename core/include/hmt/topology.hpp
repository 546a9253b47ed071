#pragma once
// A transmission layout as data (shared/docs/topology-format.md): named shafts ("members"),
// planetary sets, fixed gears, clutches and brakes, the two hydrostatic units, the engine
// (input) and output shafts, and ranges — sets of engaged clutches in shift order.
//
// Kinematics per range: one linear system A·ω = r over the member speeds — a Willis row per
// planetary (ω_s − i0·ω_r − (1 − i0)·ω_c = 0, i0 = −z_r/z_s single planet, +z_r/z_s double),
// a row per gear (ω_to − k·ω_from = 0), per engaged clutch (ω_a − ω_b = 0) or brake (ω_a = 0),
// the engine's prescribed speed, and the loop's flow row a·ω_p − b·ω_m = 0 with
// (a, b) = (ε_1·D_1, ε_2·D_2). Only the flow row depends on the settings and det A is linear
// in it, so by Cramer's rule every speed is linear-fractional in (a, b):
//   ω_k/ω_e = (N_a[k]·a + N_b[k]·b) / (D_a·a + D_b·b),
// from which range limits, full-mechanical points (a unit at rest) and shift points (an
// on-coming clutch without slip) have closed forms.
//
// Torques: the same matrix transposed, Aᵀ·μ + τ_ext = 0 (virtual work): the multiplier of the
// engine row is the engine torque, that of the flow row −Δp (statics(), lossless).
#include <string>
#include <vector>

#include "hmt/circuit.hpp"

namespace hmt {

inline constexpr int kGround = -1;

struct TopoPlanetary {
  std::string name;
  int sun = 0, carrier = 0, ring = 0;  // member indices
  int z_sun = 0, z_ring = 0, planets = 3;
  bool double_planet = false;
  double eta0 = 1.0;  // stationary (carrier-fixed) mesh efficiency
  double i0() const { return (double_planet ? 1.0 : -1.0) * double(z_ring) / double(z_sun); }
};
struct TopoGear {
  std::string name;
  int from = 0, to = 0;
  double ratio = 1.0;  // ω_to = ratio·ω_from, signed
  double eta = 1.0;
};
struct TopoClutch {
  std::string name;
  int a = 0, b = kGround;  // b = kGround: a brake
};
struct TopoRange {
  std::string name;
  std::vector<int> engaged;  // clutch indices
};
struct TopoUnit {
  std::string name;
  int shaft = 0;
  double eps_min = 0.0, eps_max = 1.0;  // the setting's travel
};

struct Topology {
  std::vector<std::string> members;
  int input = 0, output = 0;
  std::vector<TopoPlanetary> planetaries;
  std::vector<TopoGear> gears;
  std::vector<TopoClutch> clutches;
  std::vector<TopoRange> ranges;
  TopoUnit pump{"pump", 0, -1.0, 1.0}, motor{"motor", 0, 0.0, 1.0};
  double D_1 = 0, D_2 = 0;  // displacements [m³/rad] (the [pump], [motor] tables)

  // Throws std::invalid_argument naming the element: a member index out of range, a clutch
  // joining a member to itself, tooth counts that do not assemble, a range whose engaged
  // clutches leave other than two degrees of freedom (the engine and the hydrostatic ratio).
  void validate() const;
  int member(const std::string& name) const;  // index, or −2 when unknown ("ground" is kGround)
};

// Today's circuits as one-range layouts (members e, s, r, p, m, out; one planetary with
// i0 = −2 and gears realising the k-ratios): speeds, Δp and lossless torques equal those of
// circuit.hpp. The k-form's gear-path efficiencies are not carried over (the layout is lossless).
//   output coupled: carrier = engine, the sun drives the pump by g_s, the ring is geared to
//     the output by g_r, the motor by 1/k_hm: ω_p = g_s·((1 − i0)·ω_e + i0·g_r·ω_o) = k_p·ω_e − k_mp·ω_o;
//   input coupled: the pump on the engine by k_p, the carrier is the output, the ring geared to
//     the engine, the sun to the motor: ω_o = (g_s·ω_m − i0·g_r·ω_e)/(1 − i0) = k_hm·ω_m + k_m·ω_e.
Topology one_range_topology(const OutputCoupled<double>& c, double D_1, double D_2);
Topology one_range_topology(const InputCoupled<double>& c, double D_1, double D_2);

// Member speeds of one range per unit engine speed, linear-fractional in (a, b).
struct RangeKinematics {
  std::vector<double> num_a, num_b;  // per member
  double den_a = 0, den_b = 0;
  double ratio(int member, double a, double b) const {
    return (num_a[std::size_t(member)] * a + num_b[std::size_t(member)] * b) / (den_a * a + den_b * b) + 0.0;  // no −0
  }
};
RangeKinematics range_kinematics(const Topology& t, int range);

// The member speeds [rad/s] of a range at engine speed ω_e and settings ε_1, ε_2 (a direct solve).
std::vector<double> member_speeds(const Topology& t, int range, double omega_e, double eps_1, double eps_2);

// Lossless statics of a range at settings (ε_1, ε_2) with output torque M_o taken off the
// output member: engine torque, Δp, and the torque each element carries (the multipliers).
struct RangeStatics {
  double M_e, dp;
  std::vector<double> multipliers;  // per row: planetaries, gears, engaged clutches, engine, flow
};
RangeStatics range_statics(const Topology& t, int range, double eps_1, double eps_2, double M_o);

// The same with the mesh losses of planetaries and gears (the units lossless). A planetary
// loses in the carrier-fixed frame: T_r/T_s = −i0·η0^w with w = sign(T_s·(ω_s − ω_c)) — the sign
// of the carrier-frame power at the sun, not of an absolute member power (they differ where
// power circulates); a gear T_to = −η^w·T_from/k with w = sign(T_from·ω_from). The torque rows
// are the kinematic rows with these coefficients; w is found by iteration (ideal solve, signs,
// re-solve until no sign changes). The speeds are those of member_speeds(ω_e).
struct LossyStatics {
  double M_e = 0, dp = 0;
  std::vector<double> element_loss;  // [W] per planetary, then per gear (≥ 0)
  double loss = 0;                   // their sum [W]
  int iterations = 0;
  bool converged = false;            // the signs settled
};
LossyStatics range_statics_lossy(const Topology& t, int range, double omega_e, double eps_1, double eps_2, double M_o);

// The settings path of the units: ε_1 from its minimum to its maximum at ε_2's maximum, then
// ε_2 down to its minimum at ε_1's maximum (the control law of today's circuits), by σ ∈ [0, 2].
struct Settings {
  double eps_1, eps_2;
};
Settings settings_at(const Topology& t, double sigma);

struct RangeSummary {
  std::string name;
  std::vector<std::string> engaged;
  double ratio_min = 0, ratio_max = 0;  // output/engine speed over the settings path
  bool bounded = true;                  // false: the path crosses the ratio's pole
  std::vector<double> full_mechanical_ratios;  // where a unit stands still on the path
  std::vector<std::string> full_mechanical_unit;
};
struct ShiftPoint {
  std::string from, to;
  double ratio = 0;          // at the shift (NaN when no synchronous point exists)
  bool synchronous = false;  // the on-coming clutch has no slip at a point of the path
  double eps_1 = 0, eps_2 = 0;
  std::string clutch;        // the on-coming clutch
};
struct RangeAnalysis {
  std::vector<RangeSummary> ranges;
  std::vector<ShiftPoint> shifts;
};
RangeAnalysis analyse_ranges(const Topology& t);

}  // namespace hmt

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
#include <algorithm>
#include <cmath>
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
  // Why these tooth counts cannot be built with `planets` equally spaced planets (or planet
  // pairs), the conditions Topology::validate names; none when they can. Cheap: a lattice
  // search screens every point with it.
  enum class ToothFault { none, order, planets, odd_difference, spacing, double_spacing };
  ToothFault tooth_fault() const {
    if (z_sun <= 0 || z_ring <= z_sun) return ToothFault::order;
    if (planets < 1) return ToothFault::planets;
    if (!double_planet) {
      if ((z_ring - z_sun) % 2 != 0) return ToothFault::odd_difference;
      if ((z_sun + z_ring) % planets != 0) return ToothFault::spacing;
    } else if ((z_ring - z_sun) % planets != 0) {
      return ToothFault::double_spacing;
    }
    return ToothFault::none;
  }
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
  // Members that float without load in this range (found by find_idle_members): a planetary
  // of which only one member is held, such as a range set whose clutches are all open. Their
  // speed is pinned to zero in the solve; they carry no torque, so nothing else changes.
  std::vector<int> idle;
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

// Fills each range's idle members: a member is idle when the range's rows leave it free
// while pinning it changes none of the speeds of the engine, output and unit shafts (it lies
// in a part of the layout that carries no torque). Call before validate(), which then counts
// the degrees of freedom with them pinned.
void find_idle_members(Topology& t);

// Today's circuits as one-range layouts (members e, s, r, p, m, out; one planetary with
// i0 = −2 and gears realising the k-ratios): speeds, Δp and lossless torques equal those of
// circuit.hpp. The k-form's gear-path efficiencies go to the gears of their paths (η_1 to the
// pump's gear, η_2 to the motor's, η_mech to the ring's), so that losses are equal too.
//   output coupled: carrier = engine, the sun drives the pump by g_s, the ring is geared to
//     the output by g_r, the motor by 1/k_hm: ω_p = g_s·((1 − i0)·ω_e + i0·g_r·ω_o) = k_p·ω_e − k_mp·ω_o;
//   input coupled: the pump on the engine by k_p, the carrier is the output, the ring geared to
//     the engine, the sun to the motor: ω_o = (g_s·ω_m − i0·g_r·ω_e)/(1 − i0) = k_hm·ω_m + k_m·ω_e.
Topology one_range_topology(const OutputCoupled<double>& c, double D_1, double D_2);
Topology one_range_topology(const InputCoupled<double>& c, double D_1, double D_2);

// ---- kinematics, scalar-generic (double, ceres::Jet) ----
// The values of a layout that design varies: the stationary ratio i0 of each planetary, the
// ratio of each gear, the displacements [m³/rad]. layout_values(t) gives the file's.
template <class T> struct LayoutValues {
  std::vector<T> i0, ratio;
  T D_1, D_2;
};
LayoutValues<double> layout_values(const Topology& t);

// Member speeds of one range per unit engine speed, linear-fractional in (a, b) = (ε_1·D_1, ε_2·D_2).
template <class T> struct RangeCoefficients {
  std::vector<T> num_a, num_b;  // per member
  T den_a = T(0.0), den_b = T(0.0);
  T ratio(int member, const T& a, const T& b) const {
    const std::size_t k = std::size_t(member);
    return T((num_a[k] * a + num_b[k] * b) / (den_a * a + den_b * b)) + 0.0;  // + 0.0: no −0
  }
};
using RangeKinematics = RangeCoefficients<double>;

// The coefficients from two factorisations of the range's matrix, at (a, b) = (1, φ_1) and
// (1, φ_2): det A is D_a·a + D_b·b and the solutions are N/det there, which is linear in
// (a, b), so both pairs follow (no Cramer's rule: O(n³), not O(n⁴)). Coefficients below
// 1e-12 of their vector's scale are structural zeros and set to 0.
template <class T> RangeCoefficients<T> range_coefficients(const Topology& t, int range, const LayoutValues<T>& v);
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

// ---- implementation of the templates ----
namespace detail {

// The rows of a range, m×n row-major (n members), the flow row (last) left zero:
// planetaries, gears, engaged clutches, idle pins, the engine row, the flow row. Returns m;
// a regular range has m = n (validate() reports the others).
template <class T> int range_rows(const Topology& t, int range, const LayoutValues<T>& v, std::vector<T>& A) {
  const int n = int(t.members.size());
  const TopoRange& r = t.ranges[std::size_t(range)];
  const int m = int(t.planetaries.size() + t.gears.size() + r.engaged.size() + r.idle.size()) + 2;
  A.assign(std::size_t(m) * std::size_t(n), T(0.0));
  const auto at = [&](int i, int j) -> T& { return A[std::size_t(i) * std::size_t(n) + std::size_t(j)]; };
  int row = 0;
  for (std::size_t k = 0; k < t.planetaries.size(); ++k) {  // ω_s − i0·ω_r − (1 − i0)·ω_c = 0
    const TopoPlanetary& p = t.planetaries[k];
    at(row, p.sun) += 1.0;
    at(row, p.ring) -= v.i0[k];
    at(row, p.carrier) -= T(1.0 - v.i0[k]);
    ++row;
  }
  for (std::size_t k = 0; k < t.gears.size(); ++k) {  // ω_to − k·ω_from = 0
    at(row, t.gears[k].to) += 1.0;
    at(row, t.gears[k].from) -= v.ratio[k];
    ++row;
  }
  for (int c : r.engaged) {
    const TopoClutch& k = t.clutches[std::size_t(c)];
    at(row, k.a) += 1.0;
    if (k.b != kGround) at(row, k.b) -= 1.0;
    ++row;
  }
  for (int i : r.idle) at(row++, i) = T(1.0);
  at(row, t.input) = T(1.0);
  return m;
}

// Gaussian elimination with partial pivoting (by value) of the n×n matrix A (destroyed):
// the determinant, and b overwritten with the solution of A·x = b unless singular.
template <class T> T lu_solve(std::vector<T>& A, int n, std::vector<T>& b) {
  const auto at = [&](int i, int j) -> T& { return A[std::size_t(i) * std::size_t(n) + std::size_t(j)]; };
  T det(1.0);
  for (int k = 0; k < n; ++k) {
    int p = k;
    for (int i = k + 1; i < n; ++i)
      if (std::abs(num::to_double(at(i, k))) > std::abs(num::to_double(at(p, k)))) p = i;
    if (num::to_double(at(p, k)) == 0.0) return T(0.0);
    if (p != k) {
      for (int j = 0; j < n; ++j) std::swap(at(k, j), at(p, j));
      std::swap(b[std::size_t(k)], b[std::size_t(p)]);
      det = -det;
    }
    det *= at(k, k);
    for (int i = k + 1; i < n; ++i) {
      if (num::to_double(at(i, k)) == 0.0) continue;
      const T l = at(i, k) / at(k, k);
      for (int j = k; j < n; ++j) at(i, j) -= l * at(k, j);
      b[std::size_t(i)] -= l * b[std::size_t(k)];
    }
  }
  for (int i = n - 1; i >= 0; --i) {
    T s = b[std::size_t(i)];
    for (int j = i + 1; j < n; ++j) s -= at(i, j) * b[std::size_t(j)];
    b[std::size_t(i)] = s / at(i, i);
  }
  return det;
}

template <class T> void clean_zeros(std::vector<T*> x) {
  double scale = 0.0;
  for (T* p : x) scale = std::max(scale, std::abs(num::to_double(*p)));
  for (T* p : x)
    if (std::abs(num::to_double(*p)) <= 1e-12 * scale) *p = T(0.0);
}

}  // namespace detail

template <class T> RangeCoefficients<T> range_coefficients(const Topology& t, int range, const LayoutValues<T>& v) {
  const int n = int(t.members.size());
  RangeCoefficients<T> k;
  k.num_a.assign(std::size_t(n), T(0.0));
  k.num_b.assign(std::size_t(n), T(0.0));
  std::vector<T> A;
  if (detail::range_rows(t, range, v, A) != n) return k;
  // Test points b/a = φ: two at which the matrix is regular (det A is linear in (a, b), so
  // at most one φ is singular unless det A ≡ 0).
  static constexpr double phis[] = {0.6180339887498949, -1.4142135623730951, 2.718281828459045};
  T det[2];
  std::vector<T> x[2];
  double phi[2];
  int found = 0;
  for (double f : phis) {
    if (found == 2) break;
    std::vector<T> M = A, rhs(std::size_t(n), T(0.0));
    M[std::size_t(n - 1) * std::size_t(n) + std::size_t(t.pump.shaft)] += 1.0;
    M[std::size_t(n - 1) * std::size_t(n) + std::size_t(t.motor.shaft)] -= f;
    rhs[std::size_t(n - 2)] = T(1.0);
    const T d = detail::lu_solve(M, n, rhs);
    if (num::to_double(d) == 0.0) continue;
    det[found] = d;
    x[found] = rhs;
    phi[found] = f;
    ++found;
  }
  if (found < 2) return k;  // det A ≡ 0: the units do not set this range's speeds
  const double dphi = phi[0] - phi[1];
  k.den_b = T((det[0] - det[1]) / dphi);
  k.den_a = T(det[0] - phi[0] * k.den_b);
  detail::clean_zeros<T>({&k.den_a, &k.den_b});
  std::vector<T*> nums;
  for (std::size_t j = 0; j < std::size_t(n); ++j) {
    const T n0 = det[0] * x[0][j], n1 = det[1] * x[1][j];
    k.num_b[j] = T((n0 - n1) / dphi);
    k.num_a[j] = T(n0 - phi[0] * k.num_b[j]);
    nums.push_back(&k.num_a[j]);
    nums.push_back(&k.num_b[j]);
  }
  detail::clean_zeros<T>(nums);
  return k;
}

}  // namespace hmt

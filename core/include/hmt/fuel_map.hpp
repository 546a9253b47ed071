#pragma once
// An engine's fuel map: fuel over speed × brake torque on a rectangular grid, as measured
// (or as a vendor's file gives it), either as BSFC [kg/J] or as a fuel mass rate [kg/s].
// Whichever the file gives is what is interpolated (bilinear in the cell): a rate map is
// not turned into BSFC (which diverges at zero torque) nor the other way.
//
// Outside the grid the map holds its edge values, and says so: `inside` tells whether a
// point is within the axes, and the simulator counts the fuelled time spent outside (a
// point outside the map is flagged, never silently extrapolated). Fuel is cut — zero —
// where the engine is motored (brake power ≤ 0).
//
// Grid points above the engine's full-load curve are not operating points: the reader
// counts them (`above_full_load`), and the minimum-fuel search (operating_line.hpp) never
// picks one. They stay in the grid only as the far corner of the cells the full-load curve
// crosses, where the value between the last row below the curve and the curve is the
// bilinear one — the source's own value, not one we extrapolated.
#include <algorithm>
#include <cstddef>
#include <string>
#include <vector>

#include "hmt/num.hpp"

namespace hmt {

struct FuelMap {
  enum class Basis { bsfc, rate } basis = Basis::bsfc;
  std::vector<double> speed, torque;  // axes [rad/s], [N·m], strictly increasing, ≥ 2 points each
  std::vector<double> z;              // z[i*torque.size() + j] at (speed[i], torque[j]): kg/J or kg/s
  int above_full_load = 0;            // grid points above the full-load curve (set by the reader)
  bool operator==(const FuelMap&) const = default;

  // Throws std::invalid_argument naming `what` and the first bad index (axes not strictly
  // increasing, sizes, a value negative or not finite; a BSFC must be > 0).
  void validate(const std::string& what) const;

  bool inside(double w, double T) const {
    return w >= speed.front() && w <= speed.back() && T >= torque.front() && T <= torque.back();
  }
  // Fuel mass rate [kg/s] at speed ω, brake torque T (zero for T·ω ≤ 0: fuel cut).
  template <class V> V rate(const V& w, const V& T) const;
  // The map's value (BSFC or rate) at a point, edges held.
  template <class V> V value(const V& w, const V& T) const;
};

namespace detail {
// The cell [a[i], a[i+1]] holding x (the first or last cell beyond the ends).
inline std::size_t cell_of(const std::vector<double>& a, double x) {
  const auto it = std::upper_bound(a.begin() + 1, a.end() - 1, x);
  return std::size_t(it - a.begin()) - 1;
}
}  // namespace detail

template <class V> V FuelMap::value(const V& w, const V& T) const {
  if constexpr (num::is_lanes_v<V>) {
    V r;
    for (int k = 0; k < kLanes; ++k) r.set(k, value(w[k], T[k]));
    return r;
  } else {
    // A cell found by the value (Jets: the derivative is the cell's bilinear slope).
    const std::size_t i = detail::cell_of(speed, num::to_double(w)), j = detail::cell_of(torque, num::to_double(T));
    const V wc = num::clamp(w, num::constant<V>(speed[i]), num::constant<V>(speed[i + 1]));
    const V Tc = num::clamp(T, num::constant<V>(torque[j]), num::constant<V>(torque[j + 1]));
    const V a = V(V(wc - speed[i]) / (speed[i + 1] - speed[i]));
    const V b = V(V(Tc - torque[j]) / (torque[j + 1] - torque[j]));
    const std::size_t n = torque.size();
    const double z00 = z[i * n + j], z01 = z[i * n + j + 1], z10 = z[(i + 1) * n + j], z11 = z[(i + 1) * n + j + 1];
    const V lo = V(z00 + V(b * (z01 - z00))), hi = V(z10 + V(b * (z11 - z10)));
    return V(lo + V(a * V(hi - lo)));
  }
}

template <class V> V FuelMap::rate(const V& w, const V& T) const {
  const V zero = num::constant<V>(0.0);
  const V P = V(T * w);
  const V m = value(w, T);
  const V r = basis == Basis::rate ? m : V(m * P);
  return num::select(num::gt(P, zero), num::max(r, zero), zero);
}

}  // namespace hmt

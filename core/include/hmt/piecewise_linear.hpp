#pragma once
// Piecewise-linear functions: schedules of time (a setting, a set speed, a load) and
// one-dimensional tables (a full-load torque curve), held constant beyond the ends.
// The breakpoints are plain doubles (data of the problem, never design variables);
// the argument may be any scalar of num.hpp, so a table evaluated at a Jet speed has
// the table's slope as its derivative, and lanes look up each lane's own segment.
#include <stdexcept>
#include <string>
#include <vector>

#include "hmt/num.hpp"

namespace hmt {

struct PiecewiseLinear {
  std::vector<double> x, y;  // x strictly increasing, at least one point
  bool operator==(const PiecewiseLinear&) const = default;

  // Throws std::invalid_argument naming the first offending index (sizes differ, empty,
  // x not strictly increasing, a value not finite).
  void validate(const std::string& what) const;

  bool empty() const { return x.empty(); }
  double front() const { return y.front(); }
  double back() const { return y.back(); }
  double max_value() const;
  double min_value() const;

  // y at a plain argument, by bisection (schedules: one lookup per stage time).
  double operator()(double t) const;

  // y at any scalar (interpolate() below).
  template <class V> V at(const V& v) const;
};

// The table (x[k], y[k]), k < n, at any scalar: a branchless scan over the segments
// (tables of a few dozen points); inside segment k the line through its ends.
template <class V> V interpolate(const double* x, const double* y, std::size_t n, const V& v) {
  V r = num::constant<V>(y[0]);
  for (std::size_t k = 1; k < n; ++k) {
    const double slope = (y[k] - y[k - 1]) / (x[k] - x[k - 1]);
    const V line = num::constant<V>(y[k - 1]) + slope * V(v - x[k - 1]);
    const auto past = num::gt(v, num::constant<V>(x[k - 1]));
    const auto beyond = num::ge(v, num::constant<V>(x[k]));
    r = num::select(past, num::select(beyond, num::constant<V>(y[k]), line), r);
  }
  return r;
}

template <class V> V PiecewiseLinear::at(const V& v) const { return interpolate(x.data(), y.data(), x.size(), v); }

}  // namespace hmt

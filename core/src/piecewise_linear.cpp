#include "hmt/piecewise_linear.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

namespace hmt {

void PiecewiseLinear::validate(const std::string& what) const {
  if (x.empty()) throw std::invalid_argument(what + ": no points");
  if (x.size() != y.size())
    throw std::invalid_argument(fmt::format("{}: {} abscissae but {} values", what, x.size(), y.size()));
  for (std::size_t k = 0; k < x.size(); ++k) {
    if (!std::isfinite(x[k]) || !std::isfinite(y[k]))
      throw std::invalid_argument(fmt::format("{}: point {} is not finite ({}, {})", what, k + 1, x[k], y[k]));
    if (k > 0 && !(x[k] > x[k - 1]))
      throw std::invalid_argument(
          fmt::format("{}: point {} at {} does not follow {} (must increase strictly)", what, k + 1, x[k], x[k - 1]));
  }
}

double PiecewiseLinear::max_value() const { return *std::max_element(y.begin(), y.end()); }
double PiecewiseLinear::min_value() const { return *std::min_element(y.begin(), y.end()); }

double PiecewiseLinear::operator()(double t) const {
  if (t <= x.front()) return y.front();
  if (t >= x.back()) return y.back();
  const std::size_t k = std::size_t(std::upper_bound(x.begin(), x.end(), t) - x.begin());  // x[k-1] ≤ t < x[k]
  const double w = (t - x[k - 1]) / (x[k] - x[k - 1]);
  return y[k - 1] + w * (y[k] - y[k - 1]);
}


}  // namespace hmt

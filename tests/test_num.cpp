// The scalar layer: Dual derivatives against finite differences, Lanes against double.
#include <catch2/catch.hpp>

#include "hmt/num.hpp"

using hmt::Lanes;
using hmt::num::Dual;
using Catch::Matchers::WithinRel;

namespace {
template <class T> T f(const T& x, const T& y) {
  namespace n = hmt::num;
  // Uses every Dual operation, including abs, sqrt, mixed double operands and select.
  const T a = x * y + 2.0 * x - y / 3.0;
  const T b = n::sqrt(T(n::abs(a) + 1.0)) / (1.5 + y * y);
  return n::select(n::gt(x, y), T(b * x), T(b - x / y));
}
}  // namespace

TEST_CASE("Dual numbers carry exact first derivatives", "[num]") {
  for (double x : {0.7, -1.3, 2.2})
    for (double y : {0.4, -0.9, 3.1}) {
      const auto d = f(Dual<double>::variable(x, 0), Dual<double>::variable(y, 1));
      const double h = 1e-6;
      const double fx = (f(x + h, y) - f(x - h, y)) / (2 * h);
      const double fy = (f(x, y + h) - f(x, y - h)) / (2 * h);
      CHECK_THAT(d.v, WithinRel(f(x, y), 1e-15));
      CHECK_THAT(d.d0, WithinRel(fx, 1e-7));
      CHECK_THAT(d.d1, WithinRel(fy, 1e-7));
    }
}

TEST_CASE("Lanes evaluate lane by lane as doubles", "[num]") {
  Lanes x, y;
  for (int k = 0; k < hmt::kLanes; ++k) {
    x.set(k, -2.0 + 0.55 * k);
    y.set(k, 0.3 + 0.4 * k);
  }
  const Lanes r = f(x, y);
  const Dual<Lanes> d = f(Dual<Lanes>::variable(x, 0), Dual<Lanes>(y));
  for (int k = 0; k < hmt::kLanes; ++k) {
    CHECK_THAT(r[k], WithinRel(f(x[k], y[k]), 1e-14));
    CHECK_THAT(d.d0[k], WithinRel(f(Dual<double>::variable(x[k], 0), Dual<double>(y[k])).d0, 1e-14));
  }
}

TEST_CASE("sgn, clamp and masks", "[num]") {
  namespace n = hmt::num;
  CHECK(n::sgn(-3.0) == -1.0);
  CHECK(n::sgn(0.0) == 0.0);
  CHECK(n::sgn(2.0) == 1.0);
  CHECK(n::clamp(1.7, -1.0, 1.0) == 1.0);
  Lanes x;
  for (int k = 0; k < hmt::kLanes; ++k) x.set(k, -1.0 + 2.0 * k / (hmt::kLanes - 1));
  const Lanes s = n::sgn(x);
  CHECK(s[0] == -1.0);
  CHECK(s[hmt::kLanes - 1] == 1.0);
  CHECK(n::all(n::isfinite(x)));
  x.set(hmt::kLanes / 2, std::numeric_limits<double>::quiet_NaN());
  CHECK_FALSE(n::all(n::isfinite(x)));
}

// ceres::Jet through the model: the same values as double, derivatives equal to
// finite differences (what Ipopt and Ceres will rely on).
#include <catch2/catch.hpp>

#include "helpers.hpp"
#include "hmt/design/jet.hpp"

using namespace hmt;
using namespace hmt::test;
using Catch::Matchers::WithinRel;

namespace {

constexpr int kN = 6;  // k_p, k_2 (k_mp or k_m), k_hm, D_1, D_2, C_s
using J = ceres::Jet<double, kN>;
static_assert(std::is_same_v<J, design::Jet>, "the solves in design::Jet are compiled once, in hmt_design");

template <class T>
Transmission<T> make(const std::array<T, kN>& x, bool oc, const Fluid<double>& f) {
  Transmission<T> t;
  if (oc) t.circuit = OutputCoupled<T>{x[0], x[1], x[2]};
  else t.circuit = InputCoupled<T>{x[0], x[1], x[2]};
  const Pourmovahed<T> m{x[5] * T(1e-9), T(3e-3), T(23.5e3), T(53.7e-3), T(53.6)};
  t.unit_1 = {x[3] * T(units::cm3_per_rev), m};
  t.unit_2 = {x[4] * T(units::cm3_per_rev), m};
  t.fluid = {T(f.viscosity), T(f.density), T(f.bulk_modulus)};
  return t;
}

template <class T> std::array<T, 3> outputs(const std::array<T, kN>& x, bool oc, bool inverse) {
  const Transmission<T> t = make(x, oc, Fluid<double>{0.028, 870, 1.6e9});
  const T w_e(2000 * units::rpm);
  const OperatingPoint<T> p = inverse ? solve_inverse(t, w_e, T(oc ? 80.0 : 140.0), Load::output_torque, T(900.0))
                                      : solve_forward(t, w_e, T(0.7), T(1.0), Load::engine_torque, T(420.0));
  return {inverse ? p.s : p.omega_o, p.dp, p.eta};
}

}  // namespace

TEST_CASE("Jet evaluation: same values, derivatives agree with finite differences", "[jet]") {
  const bool oc = GENERATE(true, false);
  const bool inverse = GENERATE(false, true);
  const std::array<double, kN> x0 = oc ? std::array<double, kN>{1.1, 0.9, 1.2, 110, 180, 4.3}
                                       : std::array<double, kN>{1.0, 0.55, 0.6, 90, 160, 4.3};
  std::array<J, kN> xj;
  for (int k = 0; k < kN; ++k) xj[k] = J(x0[k], k);
  const auto yj = outputs(xj, oc, inverse);
  const auto y0 = outputs(x0, oc, inverse);
  for (int o = 0; o < 3; ++o) {
    INFO((oc ? "output" : "input") << " coupled, " << (inverse ? "inverse" : "forward") << ", output " << o);
    CHECK_THAT(yj[o].a, WithinRel(y0[o], 1e-13));
    for (int k = 0; k < kN; ++k) {
      const double h = 1e-6 * std::abs(x0[k]);
      auto xp = x0, xm = x0;
      xp[k] += h;
      xm[k] -= h;
      const double fd = (outputs(xp, oc, inverse)[o] - outputs(xm, oc, inverse)[o]) / (2 * h);
      INFO("derivative w.r.t. parameter " << k << ": jet " << yj[o].v[k] << " fd " << fd);
      CHECK(std::abs(yj[o].v[k] - fd) <= 1e-6 * std::max(std::abs(fd), std::abs(y0[o]) / std::abs(x0[k]) * 1e-3));
    }
  }
}

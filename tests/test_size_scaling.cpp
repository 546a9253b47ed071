// Size laws (size_scaling.hpp): each loss mechanism scales with its own power of λ.
#include <catch2/catch.hpp>

#include <cmath>

#include "hmt/size_scaling.hpp"
#include "hmt/units.hpp"

using namespace hmt;
using Catch::Matchers::WithinRel;

namespace {
const Fluid<double> kScalingFluid{0.02784, 870.0, 1.7e9};

LossMagnitudes<double> losses(const LossModel<double>& m, double D, double eps, double w, double dp) {
  return std::visit([&](const auto& x) { return loss(bind(x, D, kScalingFluid), eps, w, dp, true); }, m);
}
}  // namespace

TEST_CASE("Size laws: each mechanism scales with its power of lambda", "[loss][scaling]") {
  const double D0 = 50 * units::cm3_per_rev, D = 8 * D0;  // λ = 2
  const double eps = 0.6, w = 1500 * units::rpm, dp = 250 * units::bar;
  const auto one_term = [](int k) {
    double c[5] = {0, 0, 0, 0, 0};
    const double published[5] = {4.26e-9, 5e-5, 23.5e3, 53.7e-3, 53.6};
    c[k] = published[k];
    return Pourmovahed<double>{c[0], c[1], c[2], c[3], c[4]};
  };
  for (double g : {1.0, 0.0, 0.5}) {
    INFO("gap exponent " << g);
    const double lam = 2.0;
    // Expected growth of each single mechanism from D0 to D at the same ε, ω, Δp.
    const double laminar = std::pow(lam, 3 * g), turbulent = std::pow(lam, 1 + g), viscous = std::pow(lam, 4 - g);
    const double coulomb = std::pow(lam, 3), hydro = std::pow(lam, 5);
    const double expect[5] = {laminar, turbulent, viscous, coulomb, hydro};
    for (int k = 0; k < 5; ++k) {
      // Pourmovahed's compressibility term is in every instance: remove it by difference with C = 0.
      const LossModel<double> m = one_term(k), zero = Pourmovahed<double>{0, 0, 0, 0, 0};
      const LossModel<double> s = scale_to(m, D0, D, SizeLaw{g}), sz = scale_to(zero, D0, D, SizeLaw{g});
      const auto l0 = losses(m, D0, eps, w, dp), z0 = losses(zero, D0, eps, w, dp);
      const auto l1 = losses(s, D, eps, w, dp), z1 = losses(sz, D, eps, w, dp);
      const double before = k < 2 ? l0.Q - z0.Q : l0.M - z0.M, after = k < 2 ? l1.Q - z1.Q : l1.M - z1.M;
      INFO("coefficient " << k);
      CHECK_THAT(after / before, WithinRel(expect[k], 1e-12));
    }
    // Compressibility ∝ D, McCandlish–Dorey's constant torque ∝ D.
    const auto z0 = losses(Pourmovahed<double>{0, 0, 0, 0, 0}, D0, eps, w, dp);
    const auto z1 = losses(scale_to(LossModel<double>(Pourmovahed<double>{0, 0, 0, 0, 0}), D0, D, SizeLaw{g}), D, eps, w, dp);
    CHECK_THAT(z1.Q / z0.Q, WithinRel(8.0, 1e-12));
    const LossModel<double> tc = McCandlishDorey<double>{0, 0, 0, 0, 3.0};
    CHECK_THAT(losses(scale_to(tc, D0, D, SizeLaw{g}), D, eps, w, dp).M, WithinRel(24.0, 1e-12));
    // Polynomial: leakage as laminar leakage, torque as Coulomb torque.
    Polynomial<double> p = zero_polynomial<double>(2, D0);
    p.flow[0] = 1.0;
    p.torque[0] = 2.0;
    const auto p0 = losses(p, D0, eps, w, dp), p1 = losses(scale_to(LossModel<double>(p), D0, D, SizeLaw{g}), D, eps, w, dp);
    CHECK_THAT(p1.Q / p0.Q, WithinRel(laminar, 1e-12));
    CHECK_THAT(p1.M / p0.M, WithinRel(coulomb, 1e-12));
  }
}

TEST_CASE("Size laws: similarity is what bind() does, and scaling there and back is the identity", "[loss][scaling]") {
  const double D0 = 107 * units::cm3_per_rev, D = 45 * units::cm3_per_rev;
  const LossModel<double> m = Schloesser<double>{4.26e-9, 5e-5, 23.5e3, 53.7e-3, 53.6};
  const auto c = coefficient_values(m), s1 = coefficient_values(scale_to(m, D0, D));
  for (std::size_t k = 0; k < c.size(); ++k) CHECK(s1[k] == Approx(c[k]).epsilon(1e-15));
  const auto back = coefficient_values(scale_to(scale_to(m, D0, D, SizeLaw{0.3}), D, D0, SizeLaw{0.3}));
  for (std::size_t k = 0; k < c.size(); ++k) CHECK_THAT(back[k], WithinRel(c[k], 1e-13));
  // At standstill only Coulomb torque remains: ∝ D under similarity.
  const double dp = 200 * units::bar;
  CHECK_THAT(losses(m, D, 0.0, 0.0, dp).M / losses(m, D0, 0.0, 0.0, dp).M, WithinRel(D / D0, 1e-12));
  CHECK_THAT(scaled_max_speed(3000, D0, 8 * D0), WithinRel(1500.0, 1e-12));
}

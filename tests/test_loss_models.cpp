// Loss models: the published Pourmovahed reference table, ISO 4409 efficiencies of the
// constant model, four-quadrant signs of the unit.
#include <catch2/catch.hpp>

#include <cmath>

#include "hmt/hydrostatic_unit.hpp"
#include "hmt/units.hpp"

using namespace hmt;
using Catch::Matchers::WithinAbs;
using Catch::Matchers::WithinRel;

namespace {
const Fluid<double> kPourmovahedFluid{0.02784, 870.0, 1.7e9};
// 107 cm³/rev = 1.70296e-5 m³/rad. The README prints D rounded to 1.703e-5; its table's
// digits (T_l 32.152 and 36.056) come from the unrounded value.
const double kD107 = 107.0 * units::cm3_per_rev;
const Pourmovahed<double> kPourmovahed107{4.26e-9, 0.0, 23.5e3, 53.7e-3, 53.6};

// Rounds to `digits` decimals, as the README table prints.
double rounded(double x, int digits) { return std::round(x * std::pow(10.0, digits)) / std::pow(10.0, digits); }
}  // namespace

TEST_CASE("Pourmovahed model reproduces the published reference table", "[loss]") {
  struct Row { double eps, n_rpm, dp_MPa, Ql_lpm, Tl_Nm, eta_v, eta_hm; };
  const Row rows[] = {{1.0, 2000, 20, 5.645, 32.152, 0.9736, 0.9137},
                      {0.5, 2000, 20, 4.386, 26.388, 0.9590, 0.8658},
                      {1.0, 1000, 35, 7.675, 36.056, 0.9283, 0.9430},
                      {0.2, 1500, 10, 1.752, 12.192, 0.9454, 0.7364}};
  const auto b = bind(kPourmovahed107, kD107, kPourmovahedFluid);
  for (const Row& r : rows) {
    const double w = r.n_rpm * units::rpm, dp = r.dp_MPa * units::MPa;
    const auto l = loss(b, r.eps, w, dp, true);
    const UnitState<double> u = unit_state<UnitRole::primary>(b, kD107, r.eps, w, dp);
    const double q_ideal = r.eps * kD107 * w, m_ideal = r.eps * kD107 * dp;
    CHECK(rounded(l.Q / units::lpm, 3) == Approx(r.Ql_lpm).margin(1e-12));
    CHECK(rounded(l.M, 3) == Approx(r.Tl_Nm).margin(1e-12));
    CHECK(rounded(u.Q / q_ideal, 4) == Approx(r.eta_v).margin(1e-12));   // pump: Q_eff/Q_ideal
    CHECK(rounded(m_ideal / u.M, 4) == Approx(r.eta_hm).margin(1e-12));  // pump: M_ideal/M_eff
  }
}

TEST_CASE("Wilson is Pourmovahed without turbulent leakage and hydrodynamic torque", "[loss]") {
  Pourmovahed<double> full{4e-9, 5e-3, 2e4, 0.05, 50.0}, wilson = full;
  wilson.C_st = 0;
  wilson.C_h = 0;
  const auto bf = bind(full, kD107, kPourmovahedFluid), bw = bind(wilson, kD107, kPourmovahedFluid);
  const double eps = 0.7, w = 150.0, dp = 2.5e7;
  const auto lf = loss(bf, eps, w, dp, true), lw = loss(bw, eps, w, dp, true);
  const double D23 = std::pow(kD107, 2.0 / 3.0);
  CHECK_THAT(lf.Q - lw.Q, WithinRel(5e-3 * D23 * std::sqrt(2 * dp / 870.0), 1e-12));
  CHECK_THAT(lf.M - lw.M, WithinRel(eps * 50.0 * 870.0 * w * w * std::pow(kD107, 5.0 / 3.0) / 2, 1e-12));
}

TEST_CASE("Constant-efficiency units show their eta_v and eta_hm in every quadrant (ISO 4409)", "[loss]") {
  const ConstantEfficiency<double> m{0.91, 0.87};
  const double D = 75 * units::cm3_per_rev;
  const auto b = bind(m, D, kPourmovahedFluid);
  for (double eps : {0.6, -0.6})
    for (double w : {180.0, -180.0})
      for (double dp : {2e7, -2e7}) {
        // Unit 1 pumps when ε·ω·Δp > 0; unit 2 pumps when ε·ω·Δp < 0.
        for (UnitRole role : {UnitRole::primary, UnitRole::secondary}) {
          const UnitState<double> u = role == UnitRole::primary ? unit_state<UnitRole::primary>(b, D, eps, w, dp)
                                                                 : unit_state<UnitRole::secondary>(b, D, eps, w, dp);
          const double q_ideal = eps * D * w, m_ideal = eps * D * dp;
          const bool pumping = (role == UnitRole::primary) == (eps * w * dp > 0);
          const double eta_v = pumping ? u.Q / q_ideal : q_ideal / u.Q;
          const double eta_hm = pumping ? m_ideal / u.M : u.M / m_ideal;
          INFO("role " << int(role) << " eps " << eps << " w " << w << " dp " << dp);
          CHECK_THAT(eta_v, WithinRel(0.91, 1e-13));
          CHECK_THAT(eta_hm, WithinRel(0.87, 1e-13));
          // Shaft power minus hydraulic power is the listed loss, and it is positive.
          const double shaft = role == UnitRole::primary ? u.M * w : -u.M * w;
          const double hyd = role == UnitRole::primary ? -dp * u.Q : dp * u.Q;
          CHECK_THAT(shaft + hyd, WithinRel(u.Q_loss * std::abs(dp) + u.M_loss * std::abs(w), 1e-12));
          CHECK(u.Q_loss * std::abs(dp) + u.M_loss * std::abs(w) > 0);
        }
      }
}

TEST_CASE("Leakage runs from high to low pressure, friction opposes rotation", "[loss]") {
  const auto b = bind(kPourmovahed107, kD107, kPourmovahedFluid);
  for (double dp : {1.5e7, -1.5e7})
    for (double w : {120.0, -120.0}) {
      const UnitState<double> u1 = unit_state<UnitRole::primary>(b, kD107, 0.8, w, dp);
      const UnitState<double> u2 = unit_state<UnitRole::secondary>(b, kD107, 0.8, w, dp);
      CHECK(u1.Q_loss > 0);
      CHECK(u1.M_loss > 0);
      // unit 1 delivers less than ideal toward the high side; unit 2 takes more from it
      CHECK((u1.Q - 0.8 * kD107 * w) * dp < 0);
      CHECK((u2.Q - 0.8 * kD107 * w) * dp > 0);
      // unit 1's shaft needs more torque along ω, unit 2's gives less along ω
      CHECK((u1.M - 0.8 * kD107 * dp) * w > 0);
      CHECK((u2.M - 0.8 * kD107 * dp) * w < 0);
    }
}

TEST_CASE("A model bound at run time (AnyBound) gives the losses of the model bound by type", "[loss]") {
  Polynomial<double> poly;
  poly.order = 2;
  poly.reference_displacement = kD107;
  poly.flow.assign(std::size_t(polynomial_flow_terms(2)), 0.0);
  poly.torque.assign(std::size_t(polynomial_terms(2)), 0.0);
  for (std::size_t t = 0; t < poly.flow.size(); ++t) poly.flow[t] = 0.4 + 0.1 * double(t);
  for (std::size_t t = 0; t < poly.torque.size(); ++t) poly.torque[t] = 1.5 - 0.05 * double(t);
  const LossModel<double> models[] = {Lossless{},
                                      ConstantEfficiency<double>{0.95, 0.9},
                                      kPourmovahed107,
                                      Schloesser<double>{4.26e-9, 1e-6, 23.5e3, 53.7e-3, 53.6},
                                      McCandlishDorey<double>{4e-9, 0.02, 2e4, 0.05, 3.0},
                                      poly};
  const double D = 0.8 * kD107;
  for (const LossModel<double>& m : models) {
    for (const bool smoothed : {false, true}) {
      INFO(model_name(m) << (smoothed ? ", smoothed" : ""));
      AnyBound<double> any = bind_any(m, D, kPourmovahedFluid);
      if (smoothed) smooth_bound(any, 0.02, 0.1, 1e3);
      for (const double eps : {-0.7, 0.0, 0.3})
        for (const double omega : {-150.0, 0.0, 210.0})
          for (const double dp : {-2e7, 1e6, 3.5e7}) {
            const LossMagnitudes<double> got = loss(any, eps, omega, dp, eps * omega * dp > 0);
            const LossMagnitudes<double> want = std::visit(
                [&](const auto& model) {
                  auto b = bind(model, D, kPourmovahedFluid);
                  if (smoothed) smooth_bound(b, 0.02, 0.1, 1e3);
                  return loss(b, eps, omega, dp, eps * omega * dp > 0);
                },
                m);
            CHECK(got.Q == want.Q);
            CHECK(got.M == want.M);
          }
      // The branch must not fall through to zero losses: every lossy model loses something here.
      if (model_name(m) != "lossless") CHECK(loss(any, 0.3, 210.0, 3.5e7, true).M > 0.0);
    }
  }
}

// The dynamic powertrain and its integrator: closed forms, the steady limit, the energy
// audit and the integrator's order.
#include <catch2/catch.hpp>

#include <cmath>

#include "dynamics_fixture.hpp"
#include "helpers.hpp"
#include "hmt/simulation.hpp"
#include "hmt/units.hpp"

using namespace hmt;
using Catch::Matchers::WithinAbs;
using Catch::Matchers::WithinRel;
using test::thesis_machine;
using test::held;
using test::options;

namespace {

// Last row of a time series, column by name.
double last(const SimulationResult<double>& r, const std::string& name) {
  const std::size_t n = r.columns.size();
  for (std::size_t j = 0; j < n; ++j)
    if (r.columns[j].name == name) return r.rows[r.rows.size() - n + j] / r.columns[j].unit;
  FAIL("no column " << name);
  return 0;
}

}  // namespace

TEST_CASE("Model two engine: P(ω_pp) = P_max, dP/dω = 0 there, peak torque at ω_pt", "[dynamics][engine]") {
  EngineDynamics e;
  e.model_two = EngineModelTwo{100e3, 2100 * units::rpm, 1300 * units::rpm};
  const double w = e.model_two->w_pp, h = 1e-3;
  CHECK_THAT(e.full_load_torque(w) * w, WithinRel(100e3, 1e-12));
  const double dP = ((w + h) * e.full_load_torque(w + h) - (w - h) * e.full_load_torque(w - h)) / (2 * h);
  CHECK(std::abs(dP) < 1e-4);
  const double wt = e.model_two->w_pt;
  CHECK(e.full_load_torque(wt) > e.full_load_torque(wt + 1.0));
  CHECK(e.full_load_torque(wt) > e.full_load_torque(wt - 1.0));
}

TEST_CASE("Blocked output, lossless units: dΔp/dt = B·Q/V_0 (notes §2)", "[dynamics][closed_form]") {
  PowertrainSpec<double> s = thesis_machine(true, Lossless{});
  with_powertrain(s, [&](const auto& pt) {
    std::array<double, kStates> x{}, dx{};
    std::array<double, kQuadratures> dq{};
    x[state::omega_e] = 200.0;
    x[state::omega_o] = 0.0;
    x[state::dp] = 50e5;
    x[state::eps_1] = 0.4;
    x[state::eps_2] = 1.0;
    Commands<double> c{0.4, 1.0, 200.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
    pt.rates(x.data(), c, dx.data(), dq.data());
    const double Q = 0.4 * s.transmission.unit_1.displacement * 200.0;  // k_p = 1, unit 2 standing
    CHECK_THAT(dx[state::dp], WithinRel(s.transmission.fluid.bulk_modulus * Q / s.loop.line_volume, 1e-12));
  });
}

TEST_CASE("Relief valve caps Δp at p_c + Q/G against a blocked output", "[dynamics][closed_form]") {
  PowertrainSpec<double> s = thesis_machine(true, Lossless{});
  s.vehicle.mass = 1e12;  // the output cannot move
  s.loop.relief_pressure = 300e5;
  s.loop.relief_slope = 100 * units::lpm / 10e5;  // 100 L/min per 10 bar
  s.engine.inertia = 1e9;  // the engine holds its speed
  s.actuator_1 = {};
  s.actuator_2 = {};
  const SimulationResult<double> r = simulate(s, held(0.3, 1.0, 2000, 0, 2.0), options(1e-3, 0.1));
  INFO(r.message);
  REQUIRE(r.ok());
  const double Q = 0.3 * s.transmission.unit_1.displacement * 2000 * units::rpm;
  CHECK_THAT(last(r, "dp_bar") * units::bar, WithinRel(300e5 + Q / s.loop.relief_slope, 1e-6));
  CHECK(r.totals.E[energy::relief_valve] > 0.0);
}

TEST_CASE("Loop natural frequency against its closed form", "[dynamics][closed_form]") {
  // Lossless, engine held: J_o·dω_o/dt = b·Δp, (V_0/B)·dΔp/dt = a − b·ω_o with b = ε_2D_2/k_hm + k_mp·ε_1D_1,
  // so ω_n = b/√(J_o·V_0/B).
  PowertrainSpec<double> s = thesis_machine(true, Lossless{});
  s.engine.inertia = 1e12;
  s.inertias = {};
  s.vehicle.wheel_inertia = 0;
  s.vehicle.mass = 2000;
  s.actuator_1 = {};
  s.actuator_2 = {};
  const double e1 = 0.5, e2 = 1.0;
  const double D1 = s.transmission.unit_1.displacement, D2 = s.transmission.unit_2.displacement;
  const double b = e2 * D2 + e1 * D1;
  const double J = s.vehicle.mass * std::pow(s.vehicle.wheel_radius / s.vehicle.final_drive, 2);
  const double C = s.loop.line_volume / s.transmission.fluid.bulk_modulus;
  const double wn = b / std::sqrt(J * C);
  const double period = 2 * units::pi / wn;
  const double h = period / 400;
  const SimulationResult<double> r = simulate(s, held(e1, e2, 2000, 0, 6 * period), options(h, h));
  INFO(r.message);
  REQUIRE(r.ok());
  // Upward zero crossings of Δp − Δp_mean (the mean of the oscillation is 0 without load).
  const std::size_t n = r.columns.size();
  std::vector<double> up;
  for (std::size_t i = 1; i < r.rows.size() / n; ++i) {
    const double p0 = r.rows[(i - 1) * n + 4], p1 = r.rows[i * n + 4];
    if (p0 < 0 && p1 >= 0) up.push_back(r.rows[(i - 1) * n] + h * (-p0) / (p1 - p0));
  }
  REQUIRE(up.size() >= 4);
  const double measured = (up.back() - up.front()) / double(up.size() - 1);
  CHECK_THAT(measured, WithinRel(period, 1e-3));
}

TEST_CASE("Held inputs settle to the steady solver's operating point", "[dynamics][steady_limit]") {
  const bool oc = GENERATE(true, false);
  const int kind = GENERATE(0, 1);
  LossModel<double> loss = kind == 0 ? LossModel<double>(ConstantEfficiency<double>{0.9, 0.92})
                                     : LossModel<double>(Pourmovahed<double>{4.26e-9, 0.0, 23.5e3, 53.7e-3, 0.0});
  PowertrainSpec<double> s = thesis_machine(oc, loss);
  s.engine.governor.kind = GovernorKind::droop;  // no integral state: settles fastest
  const double e1 = oc ? 0.7 : 0.8, e2 = oc ? 1.0 : 0.9;
  const double F = 20e3;
  const SimulationResult<double> r = simulate(s, held(e1, e2, 2000, F, 120.0), options(0.01, 1.0));
  INFO(r.message);
  REQUIRE(r.ok());
  const double w_e = last(r, "engine_rpm") * units::rpm, w_o = last(r, "output_rpm") * units::rpm;
  const double dp = last(r, "dp_bar") * units::bar;
  SolverOptions so;
  so.sign_smoothing = s.smoothing;
  // The output torque the wheel needs: F·r/i_fr (no rolling resistance, no final-drive loss),
  // the load against the motion by the vehicle's smoothed sign of v.
  const double v = last(r, "v_kmh") * units::kmh;
  const double M_o = F * s.vehicle.sign(v) * s.vehicle.wheel_radius / s.vehicle.final_drive;
  const OperatingPoint<double> op = solve_forward(s.transmission, w_e, e1, e2, Load::output_torque, M_o, so);
  REQUIRE(op.status == status::ok);
  CHECK_THAT(w_o, WithinRel(op.omega_o, 1e-6));
  CHECK_THAT(dp, WithinRel(op.dp, 1e-6));
  // And the engine delivers what the circuit takes plus the accessories.
  CHECK_THAT(last(r, "T_engine_Nm"), WithinRel(op.M_e + last(r, "M_accessory_Nm"), 1e-6));
}

TEST_CASE("Energy audit closes on the thesis scenario 1 (ε_p 0.25 → 1 → 0.6)", "[dynamics][audit]") {
  const bool oc = GENERATE(true, false);
  PowertrainSpec<double> s = thesis_machine(oc);
  s.vehicle.rolling_resistance = 0.02;
  s.vehicle.cd_a = 4.0;
  s.vehicle.final_drive_efficiency = 0.97;
  s.loop.relief_pressure = 420e5;
  s.loop.relief_slope = 50 * units::lpm / 10e5;
  WorkCycle c = held(0.25, 1.0, 2000, 5000, 60.0);
  c.schedules.eps_1 = {{0.0, 10.0, 15.0, 35.0, 40.0}, {0.25, 0.25, 1.0, 1.0, 0.6}};
  // The input-coupled thesis machine cannot stand still at ε_2 = 1 (it would need ε_1 = −2):
  // it starts moving, at the steady point of its first setting.
  if (!oc) c.start = WorkCycle::Start::steady;
  const SimulationResult<double> r = simulate(s, c, options(0.01, 0.1));
  INFO(r.message);
  REQUIRE(r.ok());
  const CycleTotals<double>& T = r.totals;
  CHECK(T.E[energy::engine] > 0);
  CHECK(std::abs(T.residual) < 1e-4 * T.E[energy::engine]);
  for (int k = kFirstLoss; k <= kLastLoss; ++k) CHECK(T.E[k] >= -1e-9 * T.E[energy::engine]);
  CHECK(T.eta_cycle > 0.5);
  CHECK(T.eta_cycle < 1.0);
}

TEST_CASE("TR-BDF2 converges with order 2 on a smooth run", "[dynamics][convergence]") {
  PowertrainSpec<double> s = thesis_machine(true);
  WorkCycle c = held(0.3, 1.0, 2000, 5000, 8.0);
  // Smooth commands: the settings ramp as a sine (no kinks inside the run).
  std::vector<double> t, e;
  for (int k = 0; k <= 800; ++k) {
    t.push_back(0.01 * k);
    e.push_back(0.5 + 0.3 * std::sin(0.5 * 0.01 * k));
  }
  c.schedules.eps_1 = {t, e};
  c.start = WorkCycle::Start::steady;  // no start transient: nothing but smooth inputs
  s.vehicle.rolling_resistance = 0.0;
  const auto run = [&](double h) {
    const SimulationResult<double> r = simulate(s, c, options(h));
    INFO(r.message);
  REQUIRE(r.ok());
    return r.totals;
  };
  const CycleTotals<double> ref = run(0.01 / 32);
  double err[3];
  const double hs[3] = {0.04, 0.02, 0.01};
  for (int k = 0; k < 3; ++k) {
    const CycleTotals<double> T = run(hs[k]);
    err[k] = std::abs(T.E[energy::engine] - ref.E[energy::engine]);
  }
  const double order_1 = std::log2(err[0] / err[1]), order_2 = std::log2(err[1] / err[2]);
  INFO("errors " << err[0] << " " << err[1] << " " << err[2]);
  CHECK(order_1 > 1.7);
  CHECK(order_2 > 1.7);
}

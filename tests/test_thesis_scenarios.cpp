// The thesis's chapter-6 scenarios (Sun 2011, §6.7–6.8) behave as the thesis says. Its
// figures are lost; what it states in words, and what its tables imply, is asserted here,
// each check naming the figure.
#include <catch2/catch.hpp>

#include <cmath>
#include <string>

#include "hmt/io/cycle_problem.hpp"
#include "hmt/steady_state.hpp"
#include "hmt/units.hpp"

using namespace hmt;

namespace {

struct Series {
  SimulationResult<double> r;
  io::CycleProblem p;
  // The value of column `name` (in its unit) at the output instant nearest t.
  double at(const std::string& name, double t) const {
    const std::size_t n = r.columns.size();
    std::size_t j = 0;
    while (j < n && r.columns[j].name != name) ++j;
    REQUIRE(j < n);
    const std::size_t i = std::size_t(std::llround(t / p.options.output_interval));
    REQUIRE((i + 1) * n <= r.rows.size());
    return r.rows[i * n + j] / r.columns[j].unit;
  }
};

Series run(const std::string& name) {
  Series s;
  s.p = io::load_cycle_problem(std::string(HMT_SOURCE_DIR) + "/problems/" + name + ".toml");
  s.r = simulate(s.p.spec, s.p.cycle, s.p.options);
  INFO(s.r.message);
  REQUIRE(s.r.ok());
  return s;
}

// The steady vehicle speed [km/h] of the problem's machine at engine speed ω_e and settings, under its load.
double steady_kmh(const io::CycleProblem& p, double rpm, double eps_1, double eps_2) {
  const double i_fr = p.spec.vehicle.final_drive, r = p.spec.vehicle.wheel_radius;
  const double M_o = p.cycle.schedules.load_force(0.0) * r / i_fr;
  const OperatingPoint<double> op = solve_forward(p.spec.transmission, rpm * units::rpm, eps_1, eps_2, Load::output_torque, M_o);
  REQUIRE(op.status == 0);
  return op.omega_o * r / i_fr / units::kmh;
}

}  // namespace

TEST_CASE("Scenario 1 (table 6.1, figures 6.7-6.8): the vehicle follows the pump setting", "[dynamics][thesis]") {
  const Series s = run("thesis_scenario_1");
  // Figure 6.8: each held setting (0.25 until 10 s, 1 from 15 to 35 s, 0.6 after 40 s) settles
  // at the steady speed of that setting at 2000 rpm under the 5000 N load.
  const double v1 = s.at("v_kmh", 9.9), v2 = s.at("v_kmh", 34.9), v3 = s.at("v_kmh", 59.9);
  CHECK_THAT(v1, Catch::Matchers::WithinRel(steady_kmh(s.p, s.at("engine_rpm", 9.9), 0.25, 1.0), 0.01));
  CHECK_THAT(v2, Catch::Matchers::WithinRel(steady_kmh(s.p, s.at("engine_rpm", 34.9), 1.0, 1.0), 0.01));
  CHECK_THAT(v3, Catch::Matchers::WithinRel(steady_kmh(s.p, s.at("engine_rpm", 59.9), 0.6, 1.0), 0.01));
  // Figure 6.8: the speed rises while ε_p rises (10–15 s) and falls while it falls (35–40 s).
  for (double t = 10.5; t < 15.5; t += 0.5) CHECK(s.at("v_kmh", t) > s.at("v_kmh", t - 0.5));
  for (double t = 36.0; t < 40.5; t += 0.5) CHECK(s.at("v_kmh", t) < s.at("v_kmh", t - 0.5));
  CHECK(v2 > v3);
  CHECK(v3 > v1);
  // Table 6.1: the engine held at 2000 rpm by its governor throughout (within 2 %).
  for (double t : {5.0, 12.5, 25.0, 37.5, 55.0}) CHECK(std::abs(s.at("engine_rpm", t) - 2000.0) < 40.0);
}

TEST_CASE("Scenario 2 (table 6.2, figures 6.9-6.10): the vehicle follows the engine set speed", "[dynamics][thesis]") {
  const Series s = run("thesis_scenario_2");
  // Figure 6.9: the engine follows its set speed 1625 → 1997 → 1800 rpm.
  CHECK(std::abs(s.at("engine_rpm", 9.9) - 1625.0) < 20.0);
  CHECK(std::abs(s.at("engine_rpm", 34.9) - 1997.0) < 20.0);
  CHECK(std::abs(s.at("engine_rpm", 59.9) - 1800.0) < 20.0);
  // Figure 6.10: at fixed settings the output-coupled HMT's speed is proportional to the
  // engine's (ω_o = ω_e·k_p·ε_p·D_p/(k_mp·ε_p·D_p + ε_m·D_m/k_hm), lossless; notes §1):
  // v/n_e is one number in every held phase, to the leakage's change with Δp.
  const double q1 = s.at("v_kmh", 9.9) / s.at("engine_rpm", 9.9), q2 = s.at("v_kmh", 34.9) / s.at("engine_rpm", 34.9),
               q3 = s.at("v_kmh", 59.9) / s.at("engine_rpm", 59.9);
  CHECK_THAT(q2, Catch::Matchers::WithinRel(q1, 0.01));
  CHECK_THAT(q3, Catch::Matchers::WithinRel(q1, 0.01));
  CHECK(s.at("v_kmh", 34.9) > s.at("v_kmh", 59.9));
  CHECK(s.at("v_kmh", 59.9) > s.at("v_kmh", 9.9));
}

TEST_CASE("Working cycle (table 6.3, figures 6.12-6.14): efficiency is higher where the hydrostatic share is smaller", "[dynamics][thesis]") {
  const Series s = run("thesis_working_cycle");
  // §6.8: "the transmission efficiency becomes higher when the portion of the hydrostatic
  // transmission becomes smaller". Held phases: ε_p = 0.75 (0–5 s), 1 (15–40 s), 0.7 (50–60 s).
  const auto share = [&](double t) { return s.at("P_h_kW", t) / s.at("P_in_kW", t); };
  const double e075 = s.at("eta", 4.9), e1 = s.at("eta", 39.9), e07 = s.at("eta", 59.9);
  CHECK(share(39.9) < share(4.9));
  CHECK(share(4.9) < share(59.9));
  CHECK(e1 > e075);
  CHECK(e075 > e07);
  // The thesis's "higher than 90 %" is not reached with its 0.88/0.88 units: with about 56 %
  // of the power through the units, the losses are at least that share times 1 − 0.88² (README).
  CHECK(e1 < 1.0 - share(39.9) * (1.0 - 0.88 * 0.88) + 1e-3);
}

// TR-BDF2 against the CVODE reference: the production step's energies on the shipped
// cycles, and the observed order of the method.
#include <catch2/catch.hpp>

#include <cmath>
#include <string>

#include "dynamics_fixture.hpp"
#include "hmt/cvode_reference.hpp"
#include "hmt/io/cycle_problem.hpp"

using namespace hmt;

namespace {

ReferenceOptions tight() {
  ReferenceOptions o;
  o.rtol = o.atol = 1e-10;
  return o;
}

}  // namespace

TEST_CASE("The production step's cycle energies are within 1e-4 of CVODE at tight tolerance", "[dynamics][reference]") {
  const std::string name = GENERATE(as<std::string>{}, "sort1_bus", "wheel_loader_short_loading", "tractor_field_pass",
                                    "thesis_scenario_1", "thesis_working_cycle");
  INFO(name);
  const io::CycleProblem p = io::load_cycle_problem(std::string(HMT_SOURCE_DIR) + "/problems/" + name + ".toml");
  SimulationOptions o = p.options;
  o.output_interval = 0.0;
  const SimulationResult<double> run = simulate(p.spec, p.cycle, o);
  ReferenceStats stats;
  const SimulationResult<double> ref = simulate_reference(p.spec, p.cycle, tight(), &stats);
  INFO(run.message << " | " << ref.message);
  REQUIRE(run.ok());
  REQUIRE(ref.ok());
  const double E = ref.totals.E[energy::engine];
  REQUIRE(E > 0);
  // CVODE closes the audit by itself (its quadratures are states at the same tolerance).
  CHECK(std::abs(ref.totals.residual) < 1e-6 * E);
  for (int k = 0; k < kQuadratures; ++k) {
    if (!is_energy(k)) continue;  // fuel, distances
    INFO(energy_name(k) << ": TR-BDF2 " << run.totals.E[k] << " J, CVODE " << ref.totals.E[k] << " J");
    CHECK(std::abs(run.totals.E[k] - ref.totals.E[k]) <= 1e-4 * E);
  }
  CHECK(std::abs(run.totals.E[energy::distance] - ref.totals.E[energy::distance]) <= 1e-4 * std::abs(ref.totals.E[energy::distance]) + 1e-6);
  CHECK(stats.steps > 100);  // a real run, not a trivial one
  // The step error estimate of `hmt simulate` (Richardson from a run at twice the step, order
  // 2) is within a factor 3 of the true error of E_engine against CVODE, above the floor of
  // 1e-6 of E where the Newton iterations' tolerance (1e-8 of each state) and not the step
  // sets the error.
  SimulationOptions o2 = o;
  o2.integrator.step *= 2.0;
  const SimulationResult<double> coarse = simulate(p.spec, p.cycle, o2);
  REQUIRE(coarse.ok());
  const double estimate = std::abs(run.totals.E[energy::engine] - coarse.totals.E[energy::engine]) / 3.0;
  const double truth = std::abs(run.totals.E[energy::engine] - E);
  INFO("step error: estimate " << estimate / E << ", true " << truth / E);
  CHECK(estimate <= 3.0 * truth + 1e-6 * E);
  CHECK(truth <= 3.0 * estimate + 1e-6 * E);
}

TEST_CASE("TR-BDF2 shows order 2 against the CVODE solution", "[dynamics][reference][convergence]") {
  PowertrainSpec<double> s = test::thesis_machine(true);
  WorkCycle c = test::held(0.3, 1.0, 2000, 5000, 8.0);
  std::vector<double> t, e;
  for (int k = 0; k <= 800; ++k) {
    t.push_back(0.01 * k);
    e.push_back(0.5 + 0.3 * std::sin(0.5 * 0.01 * k));
  }
  // Smooth commands: the settings follow a sine (CVODE stops at each of its table points).
  c.schedules.eps_1 = {t, e};
  c.start = WorkCycle::Start::steady;
  s.vehicle.rolling_resistance = 0.0;
  const SimulationResult<double> ref = simulate_reference(s, c, tight());
  REQUIRE(ref.ok());
  double err[3];
  const double hs[3] = {0.04, 0.02, 0.01};
  for (int k = 0; k < 3; ++k) {
    const SimulationResult<double> r = simulate(s, c, test::options(hs[k]));
    REQUIRE(r.ok());
    err[k] = std::abs(r.totals.E[energy::engine] - ref.totals.E[energy::engine]);
  }
  INFO("errors " << err[0] << " " << err[1] << " " << err[2] << " J of " << ref.totals.E[energy::engine]);
  CHECK(std::log2(err[0] / err[1]) > 1.7);
  CHECK(std::log2(err[1] / err[2]) > 1.7);
}

TEST_CASE("The reference refuses bad options", "[dynamics][reference]") {
  ReferenceOptions o;
  o.rtol = 0.0;
  CHECK_THROWS_AS(simulate_reference(test::thesis_machine(true), test::held(0.3, 1.0, 2000, 0, 1.0), o), OptionError);
}

TEST_CASE("A reversing machine's load works against it: W_load = F·path", "[simulate][driver]") {
  // The loader backs away at 4 km/h against 20 kN (a trace's F_kN acts against the travel).
  const std::string file = std::string(HMT_SOURCE_DIR) + "/problems/wheel_loader_short_loading.toml";
  io::CycleProblem p = io::load_cycle_problem(file);
  p.cycle.t_end = 0;
  io::parse_trace_csv("t_s,v_kmh,F_kN\n0,0,20\n3,-4,20\n10,-4,20\n12,0,20\n14,0,20\n", "reverse.csv", p.cycle);
  SimulationOptions o = p.options;
  o.output_interval = 0;
  const SimulationResult<double> r = simulate(p.spec, p.cycle, o);
  INFO(r.message);
  REQUIRE(r.ok());
  const double W = r.totals.E[energy::work_load], path = r.totals.E[energy::distance];
  CHECK(r.totals.E[energy::net_distance] < -0.9 * path);  // it moved backwards
  CHECK(path > 5.0);
  CHECK(W > 0);
  CHECK(W == Approx(20e3 * path).epsilon(0.01));
  CHECK(std::abs(r.totals.residual) < 1e-4 * r.totals.E[energy::engine]);
}

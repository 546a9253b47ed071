// Batches of work-cycle runs: lanes against single runs, thread-count independence, and
// machines that cannot share lanes.
#include <catch2/catch.hpp>

#include <cmath>

#include "dynamics_fixture.hpp"
#include "hmt/cycle_batch.hpp"

using namespace hmt;

namespace {

// n designs of the thesis machine: displacements and k_hm varied, Pourmovahed losses.
std::vector<PowertrainSpec<double>> designs(bool oc, int n) {
  const Pourmovahed<double> loss{4.26e-9, 0.0, 23.5e3, 53.7e-3, 53.6};
  std::vector<PowertrainSpec<double>> d;
  for (int i = 0; i < n; ++i) {
    PowertrainSpec<double> s = test::thesis_machine(oc, loss);
    s.transmission.unit_1.displacement *= 0.8 + 0.04 * i;
    s.transmission.unit_2.displacement *= 1.2 - 0.03 * i;
    std::visit([&](auto& c) { c.k_hm *= 1.0 + 0.01 * (i % 5); }, s.transmission.circuit);
    s.vehicle.rolling_resistance = 0.02;
    s.loop.relief_pressure = 420e5;
    s.loop.relief_slope = 50 * units::lpm / 10e5;
    d.push_back(s);
  }
  return d;
}

// A short cycle: the scenario-1 shape of the settings, or a trace for the driver.
WorkCycle short_cycle(bool trace) {
  WorkCycle c = test::held(0.3, 1.0, 2000, 3000, 6.0);
  if (trace) {
    c.trace = Trace{PiecewiseLinear{{0.0, 2.0, 4.0, 6.0}, {0.0, 2.0, 2.0, 0.5}}};
  } else {
    c.schedules.eps_1 = {{0.0, 1.0, 3.0, 6.0}, {0.3, 0.3, 1.0, 0.6}};
    c.start = WorkCycle::Start::steady;
  }
  return c;
}

void require_equal(const SimulationResult<double>& a, const SimulationResult<double>& b, double rel) {
  INFO(a.message << " | " << b.message);
  REQUIRE(a.status == b.status);
  const double scale = std::abs(b.totals.E[energy::engine]) + 1.0;
  for (int k = 0; k < kQuadratures; ++k) {
    INFO("energy " << energy_name(k));
    CHECK(std::abs(a.totals.E[k] - b.totals.E[k]) <= rel * scale);
  }
  CHECK(std::abs(a.totals.dp_max - b.totals.dp_max) <= rel * (b.totals.dp_max + 1.0));
  CHECK(a.totals.t_end == b.totals.t_end);
}

}  // namespace

TEST_CASE("Cycle batch lanes equal single runs bit for bit", "[dynamics][batch]") {
  const bool oc = GENERATE(true, false);
  const bool trace = GENERATE(false, true);
  if (!oc && trace) return;  // the input-coupled thesis machine cannot hold standstill (ε_1 = −2 at ε_2 = 1)
  const std::vector<PowertrainSpec<double>> m = designs(oc, 11);  // whole lane groups and a tail (8 + 3, 4·2 + 3, 2·5 + 1)
  const WorkCycle c = short_cycle(trace);
  const SimulationOptions o = test::options(0.01);
  const std::vector<SimulationResult<double>> batch = simulate_batch(m, c, o);
  REQUIRE(batch.size() == m.size());
  for (std::size_t i = 0; i < m.size(); ++i) {
    INFO("design " << i);
    const SimulationResult<double> single = simulate(m[i], c, o);
    REQUIRE(single.ok());
    require_equal(batch[i], single, 0.0);
  }
  // The designs differ: the lanes did not all run one design.
  CHECK(batch[0].totals.E[energy::engine] != batch[7].totals.E[energy::engine]);
}

TEST_CASE("Cycle batch results do not depend on the thread count", "[dynamics][batch][threads]") {
  const std::vector<PowertrainSpec<double>> m = designs(true, 20);
  const WorkCycle c = short_cycle(true);
  const SimulationOptions o = test::options(0.02);
  CycleBatchOptions one, two;
  two.threads = 2;
  const auto a = simulate_batch(m, c, o, one), b = simulate_batch(m, c, o, two);
  for (std::size_t i = 0; i < m.size(); ++i) {
    INFO("design " << i);
    require_equal(a[i], b[i], 0.0);
  }
}

TEST_CASE("Machines that differ beyond the transmission run alone, with the same results", "[dynamics][batch]") {
  std::vector<PowertrainSpec<double>> m = designs(true, 8);
  m[1].vehicle.mass = 12000;  // not packable: the first group (of any lane width) runs one by one
  REQUIRE_FALSE(pack_lanes(std::vector<const PowertrainSpec<double>*>{&m[0], &m[1], &m[2], &m[3], &m[4], &m[5], &m[6], &m[7]}.data()));
  const WorkCycle c = short_cycle(false);
  const SimulationOptions o = test::options(0.01);
  const auto batch = simulate_batch(m, c, o);
  // The unpackable group runs one by one; the other groups in lanes: every run equals its single run.
  for (std::size_t i = 0; i < m.size(); ++i) require_equal(batch[i], simulate(m[i], c, o), 0.0);
  CHECK(batch[1].totals.E[energy::engine] != batch[0].totals.E[energy::engine]);
}

TEST_CASE("Cycle batch input errors name the machine", "[dynamics][batch]") {
  std::vector<PowertrainSpec<double>> m = designs(true, 3);
  m[2].loop.line_volume = -1.0;
  CHECK_THROWS_WITH(simulate_batch(m, short_cycle(false), test::options(0.01)), Catch::Contains("machine 2"));
  CycleBatchOptions b;
  b.threads = -1;
  CHECK_THROWS_AS(simulate_batch(designs(true, 1), short_cycle(false), test::options(0.01), b), OptionError);
}

TEST_CASE("The cycle runs of every kernel this machine runs agree with the SSE2 ones", "[dynamics][batch][kernel]") {
  // Single runs, and the lanes of the cycle batch (groups as wide as the kernel's lanes), on
  // each instruction set against the built-in kernel's single runs: bit for bit (no kernel
  // contracts multiply-adds, and a lane equals its single run).
  const test::KernelGuard guard;
  for (const bool trace : {false, true}) {
    const std::vector<PowertrainSpec<double>> m = designs(true, 11);
    const WorkCycle c = short_cycle(trace);
    const SimulationOptions o = test::options(0.01);
    kernel::select(kernel::available().front());
    std::vector<SimulationResult<double>> ref;
    for (const auto& machine : m) ref.push_back(simulate(machine, c, o));
    for (const std::string& isa : kernel::available()) {
      INFO("kernel " << isa << (trace ? ", trace" : ", schedules"));
      kernel::select(isa);
      const auto batch = simulate_batch(m, c, o);
      for (std::size_t i = 0; i < m.size(); ++i) {
        INFO("design " << i);
        require_equal(simulate(m[i], c, o), ref[i], 0.0);
        require_equal(batch[i], ref[i], 0.0);
      }
    }
  }
}

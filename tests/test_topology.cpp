// Generic topologies: a one-range layout of each circuit equals the k-ratio model (speeds and
// lossless torques), Willis and power balance at random states, the ranges of the two-range
// tractor against closed forms, and the bad-topology classes.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "hmt/io/topology_problem.hpp"
#include "hmt/steady_state.hpp"
#include "hmt/units.hpp"

using namespace hmt;

TEST_CASE("A one-range layout of each circuit equals the k-ratio model: speeds, torques, dp", "[topology]") {
  std::mt19937_64 g(11);
  std::uniform_real_distribution<double> k(0.4, 2.5), e1(0.05, 1.0), e2(0.1, 1.0);
  for (int trial = 0; trial < 40; ++trial) {
    const bool oc = trial % 2 == 0;
    const double k_p = k(g), k_2 = k(g), k_hm = k(g), D_1 = 100 * units::cm3_per_rev * k(g), D_2 = 150 * units::cm3_per_rev * k(g);
    const double w_e = 200.0, eps_1 = e1(g), eps_2 = e2(g), a = eps_1 * D_1, b = eps_2 * D_2, M_o = 800.0;
    double w_o, w_1, w_2, dp, M_e;
    Topology t;
    const auto k_form = [&](const auto& c) {
      t = one_range_topology(c, D_1, D_2);
      w_o = lossless_output_speed(c, w_e, a, b);
      const UnitSpeeds<double> u = unit_speeds(c, w_e, w_o);
      w_1 = u.omega_1;
      w_2 = u.omega_2;
      dp = M_o / output_torque_per_dp(c, a, b);
      M_e = dp * engine_torque_per_dp(c, a, b);
    };
    if (oc) k_form(OutputCoupled<double>{k_p, k_2, k_hm});
    else k_form(InputCoupled<double>{k_p, k_2, k_hm});
    REQUIRE_NOTHROW(t.validate());
    INFO((oc ? "output" : "input") << " coupled, trial " << trial);
    const std::vector<double> w = member_speeds(t, 0, w_e, eps_1, eps_2);
    CHECK_THAT(w[std::size_t(t.output)], Catch::Matchers::WithinRel(w_o, 1e-12));
    CHECK_THAT(w[std::size_t(t.pump.shaft)], Catch::Matchers::WithinRel(w_1, 1e-12));
    CHECK_THAT(w[std::size_t(t.motor.shaft)], Catch::Matchers::WithinRel(w_2, 1e-12));
    // The linear-fractional form gives the same speeds.
    const RangeKinematics kin = range_kinematics(t, 0);
    CHECK_THAT(kin.ratio(t.output, a, b) * w_e, Catch::Matchers::WithinRel(w_o, 1e-12));
    // Torques by the transpose.
    const RangeStatics s = range_statics(t, 0, eps_1, eps_2, M_o);
    CHECK_THAT(s.dp, Catch::Matchers::WithinRel(dp, 1e-12));
    CHECK_THAT(s.M_e, Catch::Matchers::WithinRel(M_e, 1e-12));
    // Lossless power balance and Willis at the solved state.
    CHECK_THAT(s.M_e * w_e, Catch::Matchers::WithinRel(M_o * w[std::size_t(t.output)], 1e-12));
    const TopoPlanetary& pg = t.planetaries[0];
    const double willis = w[std::size_t(pg.sun)] - pg.i0() * w[std::size_t(pg.ring)] - (1 - pg.i0()) * w[std::size_t(pg.carrier)];
    CHECK(std::abs(willis) < 1e-12 * w_e);
  }
}

TEST_CASE("hmt ranges on the two-range tractor: limits, full-mechanical and shift points against closed forms", "[topology][cli]") {
  const io::TopologyProblem p = io::load_topology_problem(std::string(HMT_SOURCE_DIR) + "/problems/tractor_two_range_topology.toml");
  const RangeAnalysis r = analyse_ranges(p.topology);
  REQUIRE(r.ranges.size() == 2);
  // Closed form: ω_p = 3ω_e − 2ω_x (i0 = −2) and ε_1·D_1·ω_p = ε_2·D_2·ω_x give
  // ω_x/ω_e = 3a/(2a + b): 0 at ε_1 = 0, 1 at ε_1 = ε_2 = 1 (D_1 = D_2), 1.5 at ε_2 = 0 (pump at rest).
  for (int k = 0; k < 2; ++k) {
    const double g = k == 0 ? 0.8 : 2.03;
    CHECK(r.ranges[k].ratio_min == Approx(0.0).margin(1e-12));
    CHECK(r.ranges[k].ratio_max == Approx(1.5 * g).epsilon(1e-12));
    REQUIRE(r.ranges[k].full_mechanical_ratios.size() == 2);
    CHECK(r.ranges[k].full_mechanical_ratios[0] == Approx(1.5 * g).epsilon(1e-12));
    CHECK(r.ranges[k].full_mechanical_unit[0] == "pump");
  }
  // The on-coming clutch slips by (2.03 − 0.8)·ω_x: synchronous only at rest.
  REQUIRE(r.shifts.size() == 1);
  CHECK(r.shifts[0].clutch == "KH");
  CHECK(r.shifts[0].synchronous);
  CHECK(r.shifts[0].ratio == Approx(0.0).margin(1e-12));
}

TEST_CASE("Bad topologies exit with a message naming the element", "[topology][errors]") {
  const std::string path = std::string(HMT_SOURCE_DIR) + "/problems/tractor_two_range_topology.toml";
  const std::string text = io::read_text_file(path, "problem");
  const auto refused = [&](const std::string& from, const std::string& to, std::vector<std::string> says) {
    std::string t = text;
    const auto at = t.find(from);
    REQUIRE(at != std::string::npos);
    t.replace(at, from.size(), to);
    INFO(to);
    try {
      io::parse_topology_problem(t, path);
      FAIL("accepted");
    } catch (const io::ProblemError& e) {
      for (const auto& s : says) CHECK_THAT(e.what(), Catch::Contains(s));
    }
  };
  refused("{ name = \"road\", engaged = [\"KH\"] }", "{ name = \"road\", engaged = [\"KH\", \"KL\"] }", {"range 'road'", "1 degrees of freedom"});
  refused("{ name = \"road\", engaged = [\"KH\"] }", "{ name = \"road\", engaged = [] }", {"range 'road'", "3 degrees of freedom", "free"});
  refused("{ name = \"KL\", a = \"y1\", b = \"out\" }", "{ name = \"KL\", a = \"y9\", b = \"out\" }", {"clutch[1].a", "y9", "not one of"});
  refused("{ name = \"KL\", a = \"y1\", b = \"out\" }", "{ name = \"KL\", a = \"y1\", b = \"y1\" }", {"clutch[1].b", "itself"});
  refused("z_sun = 30, z_ring = 60", "z_sun = 31, z_ring = 60", {"planetary 'PG'", "even"});
  refused("z_sun = 30, z_ring = 60", "z_sun = 28, z_ring = 60", {"planetary 'PG'", "planets = 3"});
  refused("ratio = \"203/100\"", "ratio = \"203/0\"", {"gear[3].ratio"});
  refused("engaged = [\"KL\"]", "engaged = [\"KX\"]", {"range[1].engaged", "KX"});
}

TEST_CASE("A synchronous shift: the compound layout's on-coming clutch has no slip where the closed form says", "[topology]") {
  const io::TopologyProblem p = io::load_topology_problem(std::string(HMT_SOURCE_DIR) + "/problems/compound_two_range_topology.toml");
  const RangeAnalysis r = analyse_ranges(p.topology);
  // Range "hydro": ω_out = ω_m/2 with ω_m = (ε_1/ε_2)·ω_e (equal displacements, pump at engine speed).
  // Range "split": ω_c = (ω_s − i0·ω_r)/(1 − i0) with i0 = −2, ω_r = ω_e, ω_s = −ω_m/2.
  // K2 slips by ω_c − ω_m/2 in "hydro": zero at ω_m = ω_e, i.e. ε_1 = ε_2 = 1, ratio 1/2.
  REQUIRE(r.shifts.size() == 1);
  const ShiftPoint& s = r.shifts[0];
  CHECK(s.synchronous);
  CHECK(s.clutch == "K2");
  CHECK(s.ratio == Approx(0.5).epsilon(1e-12));
  CHECK(s.eps_1 == Approx(1.0).epsilon(1e-12));
  CHECK(s.eps_2 == Approx(1.0).epsilon(1e-12));
  // Both ranges give the same member speeds at the shift (the ratio is continuous).
  const std::vector<double> w1 = member_speeds(p.topology, 0, 1.0, 1.0, 1.0), w2 = member_speeds(p.topology, 1, 1.0, 1.0, 1.0);
  for (std::size_t k = 0; k < w1.size(); ++k) CHECK(w1[k] == Approx(w2[k]).margin(1e-12));
  // "split" is full-mechanical where the motor stands: ω_c = 2/3·ω_e. Its ratio runs from 5/6
  // (ε_1 = −1, ω_m = −ω_e) down through the shift to 1/3 at ε_2 = 0.5 (ω_m = 2ω_e).
  REQUIRE(r.ranges.size() == 2);
  const RangeSummary& sp = r.ranges[1];
  REQUIRE(sp.full_mechanical_ratios.size() == 1);
  CHECK(sp.full_mechanical_unit[0] == "motor");
  CHECK(sp.full_mechanical_ratios[0] == Approx(2.0 / 3.0).epsilon(1e-12));
  CHECK(sp.ratio_max == Approx(5.0 / 6.0).epsilon(1e-12));
  CHECK(sp.ratio_min == Approx(1.0 / 3.0).epsilon(1e-12));
  // "hydro": from −1/2 (reverse, ε_1 = −1) to 1 (ε_2 = 0.5), the motor at rest at standstill.
  CHECK(r.ranges[0].ratio_min == Approx(-0.5).epsilon(1e-12));
  CHECK(r.ranges[0].ratio_max == Approx(1.0).epsilon(1e-12));
}

TEST_CASE("Mesh losses in the carrier frame: the hand-derived case where sun power and carrier-frame power differ in sign", "[topology][losses]") {
  io::TopologyProblem p = io::load_topology_problem(std::string(HMT_SOURCE_DIR) + "/problems/tractor_two_range_topology.toml");
  Topology& t = p.topology;
  for (TopoGear& g : t.gears) g.eta = 1.0;
  const double eta = 0.98;
  t.planetaries[0].eta0 = eta;
  t.D_2 = t.D_1;
  // ε_1 = 1, ε_2 = 0.5: a = 2b, ω_x = 3a/(2a + b)·ω_e = 1.2·ω_e, ω_s = 3ω_e − 2ω_x = 0.6·ω_e.
  // The pump takes power from the sun (ω_s > 0), but in the carrier frame ω_s − ω_c = −0.4·ω_e:
  // the sun drives the set there, w = +1, T_r = −i0·η·T_s. Torque balances (T_s = a·Δp on the
  // sun, x: 2η·a·Δp + b·Δp = g·M_o, carrier M_e = (1 + 2η)·a·Δp) give
  //   M_e = 2·(1 + 2η)·g·M_o/(4η + 1);
  // the absolute-power rule (w = −1) would give M_e·ω_e < M_o·ω_o: energy from nothing.
  const double g = 0.8, M_o = 1000.0, w_e = 188.5;
  const LossyStatics s = range_statics_lossy(t, 0, w_e, 1.0, 0.5, M_o);
  REQUIRE(s.converged);
  CHECK(s.M_e == Approx(2.0 * (1.0 + 2.0 * eta) * g * M_o / (4.0 * eta + 1.0)).epsilon(1e-12));
  const double w_o = member_speeds(t, 0, w_e, 1.0, 0.5)[std::size_t(t.output)];
  CHECK(w_o == Approx(1.2 * g * w_e).epsilon(1e-12));
  CHECK(s.loss > 0);
  CHECK(std::abs(s.M_e * w_e - M_o * w_o - s.loss) < 1e-9 * s.M_e * w_e);
}

TEST_CASE("Power balance with mesh losses on every range and setting, circulating power included", "[topology][losses]") {
  for (const char* name : {"tractor_two_range_topology", "compound_two_range_topology"}) {
    const io::TopologyProblem p = io::load_topology_problem(std::string(HMT_SOURCE_DIR) + "/problems/" + name + ".toml");
    Topology t = p.topology;
    for (TopoPlanetary& pg : t.planetaries) pg.eta0 = 0.97;
    for (TopoGear& g : t.gears) g.eta = 0.98;
    for (std::size_t r = 0; r < t.ranges.size(); ++r)
      for (double sigma = 0.05; sigma < 2.0; sigma += 0.1) {
        const Settings st = settings_at(t, sigma);
        const std::vector<double> w = member_speeds(t, int(r), 200.0, st.eps_1, st.eps_2);
        const double w_o = w[std::size_t(t.output)];
        if (std::abs(w_o) < 1e-6) continue;
        for (double M_o : {800.0, -500.0}) {  // driving and braking
          INFO(name << " range " << r << " σ " << sigma << " M_o " << M_o);
          const LossyStatics s = range_statics_lossy(t, int(r), 200.0, st.eps_1, st.eps_2, M_o);
          REQUIRE(s.converged);
          for (double l : s.element_loss) CHECK(l >= -1e-9 * std::abs(M_o * w_o));
          CHECK(std::abs(s.M_e * 200.0 - M_o * w_o - s.loss) <= 1e-9 * (std::abs(s.M_e * 200.0) + std::abs(M_o * w_o)));
        }
      }
  }
}

// MathWorks' four-range layout (problems/mathworks_cvt_4range_topology.toml). The expected
// values are derived here by hand from the layout, in the source's own form: with the ring of
// set 1 at engine speed 1 and sun 1 at s, c1 = (z1·s + 99)/(z1 + 99), sun 2/3 from set 2
// (carrier at 1, ring at c1), ring 3 from set 3 (carrier c1), and the output per range:
// z4·ω_r3/(z4 + 99), z4·ω_s2/(z4 + 99), c1, ω_s2. The motor turns sun 1 through
// hs_out (motor speed = k_hs × sun speed): s = ε_1·(D_1/D_2)·(67/44)/k_hs.
TEST_CASE("The MathWorks four-range CVT: range ratios, idle set 4, fixed ratios of both-clutches states and the shift table", "[topology][mathworks]") {
  const io::TopologyProblem p = io::load_topology_problem(std::string(HMT_SOURCE_DIR) + "/problems/mathworks_cvt_4range_topology.toml");
  const Topology& t = p.topology;
  const double z1 = 39, z2 = 51, z3 = 27, z4 = 27, zr = 99, k_hs = 1.4614, D12 = 110.0 / 85.0;
  struct Speeds { double c1, s2, r3; };
  const auto speeds = [&](double s) {
    const double c1 = (z1 * s + zr) / (z1 + zr), s2 = ((z2 + zr) - zr * c1) / z2, r3 = ((z3 + zr) * c1 - z3 * s2) / zr;
    return Speeds{c1, s2, r3};
  };
  const auto out = [&](int range, double s) {
    const Speeds w = speeds(s);
    switch (range) {
      case 0: return z4 * w.r3 / (z4 + zr);
      case 1: return z4 * w.s2 / (z4 + zr);
      case 2: return w.c1;
      default: return w.s2;
    }
  };
  const auto sun_of = [&](double eps_1) { return eps_1 * D12 * (67.0 / 44.0) / k_hs; };
  // Set 4 floats in ranges 3 and 4: one of its members is idle there, none in ranges 1 and 2.
  CHECK(t.ranges[0].idle.empty());
  CHECK(t.ranges[1].idle.empty());
  CHECK(t.ranges[2].idle.size() == 1);
  CHECK(t.ranges[3].idle.size() == 1);
  for (int r = 0; r < 4; ++r) {
    const RangeKinematics k = range_kinematics(t, r);
    for (double eps_1 : {-1.0, -0.7317, -0.2, 0.0, 0.35, 0.7317, 1.0}) {
      const double a = eps_1 * t.D_1, b = t.D_2;
      INFO("range " << r + 1 << ", eps_1 = " << eps_1);
      CHECK_THAT(k.ratio(t.output, a, b), Catch::Matchers::WithinAbs(out(r, sun_of(eps_1)), 1e-12));
      const std::vector<double> w = member_speeds(t, r, 1.0, eps_1, 1.0);
      CHECK_THAT(w[std::size_t(t.member("s1"))], Catch::Matchers::WithinAbs(sun_of(eps_1), 1e-12));
    }
  }
  // Both clutches of a shift engaged: a fixed ratio. 1→2 (K1 + K2 + Kb): ring 3 = sun 3, so
  // set 3 and with it everything turns at engine speed, and the output is z4/(z4 + 99).
  // 2→3 (K2 + Kb + K3): c1 = z4·ω_s2/(z4 + 99) with ω_s2 = ((z2 + 99) − 99·c1)/z2.
  // 3→4 (K3 + K4): c1 = ω_s2, so set 2 is locked: everything at engine speed, ratio 1.
  const double q = z4 / (z4 + zr);
  const double c1_23 = q * (z2 + zr) / z2 / (1.0 + q * zr / z2);
  const RangeAnalysis an = analyse_ranges(t);
  REQUIRE(an.shifts.size() == 3);
  const double expected[] = {q, c1_23, 1.0};
  for (int s = 0; s < 3; ++s) {
    INFO("shift " << an.shifts[std::size_t(s)].from << " → " << an.shifts[std::size_t(s)].to);
    CHECK(an.shifts[std::size_t(s)].synchronous);
    CHECK_THAT(an.shifts[std::size_t(s)].ratio, Catch::Matchers::WithinAbs(expected[s], 1e-12));
    // Both ranges give that ratio at the shift's setting, and the sun speed is the hand one.
    const double e = an.shifts[std::size_t(s)].eps_1;
    CHECK_THAT(out(s, sun_of(e)), Catch::Matchers::WithinAbs(expected[s], 1e-12));
    CHECK_THAT(out(s + 1, sun_of(e)), Catch::Matchers::WithinAbs(expected[s], 1e-12));
  }
  // The full-mechanical points (motor and sun 1 at rest): the output at s = 0.
  for (int r = 0; r < 4; ++r) {
    REQUIRE(an.ranges[std::size_t(r)].full_mechanical_ratios.size() == 1);
    CHECK_THAT(an.ranges[std::size_t(r)].full_mechanical_ratios[0], Catch::Matchers::WithinAbs(out(r, 0.0), 1e-12));
  }
  // The same four ratios and three shift ratios appear (to their 4 digits) as the waypoints of
  // the source's test input (sm_cvt_power_split_pg_4range_param.m): 0.105, 0.2145, 0.33175, 0.445,
  // 0.7173, 1.0, 1.5484 — an independent check of the layout as read.
  CHECK_THAT(an.ranges[0].full_mechanical_ratios[0], Catch::Matchers::WithinAbs(0.105, 5e-4));
  CHECK_THAT(an.ranges[1].full_mechanical_ratios[0], Catch::Matchers::WithinAbs(0.33175, 5e-4));
  CHECK_THAT(an.ranges[2].full_mechanical_ratios[0], Catch::Matchers::WithinAbs(0.7173, 5e-4));
  CHECK_THAT(an.ranges[3].full_mechanical_ratios[0], Catch::Matchers::WithinAbs(1.5484, 5e-4));
  CHECK_THAT(an.shifts[0].ratio, Catch::Matchers::WithinAbs(0.2145, 5e-4));
  CHECK_THAT(an.shifts[1].ratio, Catch::Matchers::WithinAbs(0.445, 5e-4));
  // The idle member carries nothing: lossy statics balance with it pinned, in every range.
  for (int r = 0; r < 4; ++r)
    for (double eps_1 : {-0.6, 0.3, 0.9}) {
      const double w_e = 2200 * units::rpm, M_o = 900.0;
      const LossyStatics ls = range_statics_lossy(t, r, w_e, eps_1, 1.0, M_o);
      REQUIRE(ls.converged);
      const std::vector<double> w = member_speeds(t, r, w_e, eps_1, 1.0);
      // Mechanical balance: engine + motor − pump = output + mesh losses (units lossless here).
      const double P_units = ls.dp * (eps_1 * t.D_1 * w[std::size_t(t.pump.shaft)]) - ls.dp * (t.D_2 * w[std::size_t(t.motor.shaft)]);
      INFO("range " << r + 1 << ", eps_1 = " << eps_1);
      CHECK_THAT(ls.M_e * w_e - P_units, Catch::Matchers::WithinAbs(M_o * w[std::size_t(t.output)] + ls.loss, 1e-9 * std::abs(ls.M_e * w_e)));
    }
}

TEST_CASE("Willis on every planetary, every gear and every engaged clutch of the shipped layouts at random states", "[topology]") {
  std::mt19937_64 g(17);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int checked = 0;
  for (const char* name : {"tractor_two_range_topology", "compound_two_range_topology", "mathworks_cvt_4range_topology",
                           "tractor_four_range_topology", "wheel_loader_four_range_topology"}) {
    const io::TopologyProblem p = io::load_topology_problem(std::string(HMT_SOURCE_DIR) + "/problems/" + name + ".toml");
    const Topology& t = p.topology;
    for (std::size_t r = 0; r < t.ranges.size(); ++r)
      for (int trial = 0; trial < 20; ++trial) {
        const double e1 = t.pump.eps_min + (t.pump.eps_max - t.pump.eps_min) * u(g);
        const double e2 = t.motor.eps_min + (t.motor.eps_max - t.motor.eps_min) * (0.2 + 0.8 * u(g));
        const std::vector<double> w = member_speeds(t, int(r), p.omega_e, e1, e2);
        if (!std::isfinite(w[std::size_t(t.output)])) continue;
        const double scale = p.omega_e * 10;
        INFO(name << " range " << t.ranges[r].name);
        for (const TopoPlanetary& q : t.planetaries)
          CHECK(std::abs(w[std::size_t(q.sun)] - q.i0() * w[std::size_t(q.ring)] - (1 - q.i0()) * w[std::size_t(q.carrier)]) <= 1e-12 * scale);
        for (const TopoGear& q : t.gears) CHECK(std::abs(w[std::size_t(q.to)] - q.ratio * w[std::size_t(q.from)]) <= 1e-12 * scale);
        for (int c : t.ranges[r].engaged) {
          const TopoClutch& k = t.clutches[std::size_t(c)];
          CHECK(std::abs(w[std::size_t(k.a)] - (k.b == kGround ? 0.0 : w[std::size_t(k.b)])) <= 1e-12 * scale);
        }
        // The flow row, and the engine.
        CHECK(std::abs(e1 * t.D_1 * w[std::size_t(t.pump.shaft)] - e2 * t.D_2 * w[std::size_t(t.motor.shaft)]) <= 1e-12 * scale * t.D_1);
        CHECK(std::abs(w[std::size_t(t.input)] - p.omega_e) <= 1e-12 * scale);
        ++checked;
      }
  }
  CHECK(checked > 200);
}

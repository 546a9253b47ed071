// The checks of notes §7 for both circuits, over randomised designs and operating
// points (fixed seeds): conservation, Willis, closed forms, loss accounting, and
// forward and inverse solves being inverses of each other.
#include <catch2/catch.hpp>

#include "helpers.hpp"
#include "hmt/planetary.hpp"

using namespace hmt;
using namespace hmt::test;
using Catch::Matchers::WithinAbs;
using Catch::Matchers::WithinRel;

namespace {

// A forward operating point that is well inside the circuit's range: settings from the
// schedule, load as output torque, engine torque or output speed.
struct Case {
  Transmission<double> t;
  double w_e, s, target;
  Load load;
};

Case random_case(Rng& r, bool oc, LossKind k, bool gear_losses, Load load) {
  Case c{random_transmission(r, oc, k, gear_losses), r.uniform(100, 260), 0, 0, load};
  // OC: s ∈ (−0.95, 1.95); IC: s ∈ [−0.9, 0.9] ∪ (1, 1.6) — all four regimes appear between them.
  c.s = oc ? r.uniform(-0.95, 1.95) : (r.coin() ? r.uniform(-0.9, 0.9) : r.uniform(1.05, 1.6));
  c.target = r.uniform(100, 900) * (r.coin() ? 1 : -1);  // driving and braking
  return c;
}

OperatingPoint<double> forward(const Case& c) {
  return solve_forward(c.t, c.w_e, schedule_eps_1(c.s), schedule_eps_2(c.s), c.load, c.target);
}

void check_kinematics(const Transmission<double>& t, const OperatingPoint<double>& p, double i_planetary) {
  std::visit(
      [&](const auto& c) {
        using C = std::decay_t<decltype(c)>;
        const Planetary pl{1.0, i_planetary};
        if constexpr (std::is_same_v<C, OutputCoupled<double>>) {
          CHECK_THAT(p.omega_1, WithinAbs(c.k_p * p.omega_e - c.k_mp * p.omega_o, 1e-9 * p.omega_e));
          CHECK_THAT(p.omega_o, WithinAbs(c.k_hm * p.omega_2, 1e-9 * p.omega_e));
          const auto m = member_speeds(c, i_planetary, p.omega_e, p.omega_1, p.omega_o);
          CHECK_THAT(pl.willis_residual(m.sun, m.ring, m.carrier), WithinAbs(0.0, 1e-10 * p.omega_e));
        } else {
          CHECK_THAT(p.omega_1, WithinAbs(c.k_p * p.omega_e, 1e-9 * p.omega_e));
          CHECK_THAT(p.omega_o, WithinAbs(c.k_hm * p.omega_2 + c.k_m * p.omega_e, 1e-9 * p.omega_e));
          const auto m = member_speeds(c, i_planetary, p.omega_e, p.omega_2, p.omega_o);
          CHECK_THAT(pl.willis_residual(m.sun, m.ring, m.carrier), WithinAbs(0.0, 1e-10 * p.omega_e));
        }
      },
      t.circuit);
}

const char* name(Load l) {
  return l == Load::output_torque ? "output torque" : l == Load::engine_torque ? "engine torque" : "output speed";
}

}  // namespace

TEST_CASE("Lossless: P_in = P_out, Willis, P_h/P_in and regime from the closed forms", "[steady][conservation]") {
  const bool oc = GENERATE(true, false);
  const Load load = GENERATE(Load::output_torque, Load::engine_torque);
  Rng r(oc ? 11 : 12);
  int regimes[3] = {0, 0, 0};
  for (int n = 0; n < 300; ++n) {
    const Case c = random_case(r, oc, LossKind::lossless, false, load);
    const OperatingPoint<double> p = forward(c);
    INFO((oc ? "output" : "input") << " coupled, " << name(load) << ", case " << n << ", s " << c.s);
    REQUIRE(p.status == status::ok);
    CHECK(rel_err(p.P_in, p.P_out) < 1e-12);
    CHECK(p.P_loss == 0.0);
    check_kinematics(c.t, p, r.uniform(1.5, 4.0));
    // Lossless P_h/P_in equals the closed form of §1 ...
    const double R_t = p.omega_o / p.omega_e;
    const double R_tl = std::visit([](const auto& x) { return lockup_ratio(x); }, c.t.circuit);
    const double closed = oc ? 1 - R_t / R_tl : 1 - R_tl / R_t;
    CHECK_THAT(p.P_h_ratio, WithinAbs(closed, 1e-10 * std::max(1.0, std::abs(closed))));
    CHECK_THAT(p.P_h_ratio_ideal, WithinAbs(closed, 1e-12 * std::max(1.0, std::abs(closed))));
    // ... and the regime follows the table of §1.
    const int expected = oc ? (R_t < 0 ? 2 : R_t > R_tl ? 1 : 0) : (R_t < 0 ? 2 : R_t < R_tl ? 1 : 0);
    CHECK(int(p.regime) == expected);
    ++regimes[int(p.regime)];
    // Torque relations of §1 (lossless gears and units).
    std::visit(
        [&](const auto& cc) {
          using C = std::decay_t<decltype(cc)>;
          if constexpr (std::is_same_v<C, OutputCoupled<double>>) {
            CHECK_THAT(p.M_e, WithinRel(cc.k_p * p.M_1, 1e-12));
            CHECK_THAT(p.M_o, WithinRel(p.M_2 / cc.k_hm + cc.k_mp * p.M_1, 1e-11));
          } else {
            CHECK_THAT(p.M_2, WithinRel(cc.k_hm * p.M_o, 1e-12));
            CHECK_THAT(p.M_e, WithinRel(cc.k_p * p.M_1 + cc.k_m * p.M_o, 1e-11));
          }
        },
        c.t.circuit);
  }
  // The random cases visit the favourable and at least one circulating regime.
  CHECK(regimes[0] > 20);
  CHECK(regimes[1] + regimes[2] > 20);
}

TEST_CASE("With losses: every loss >= 0, P_in - P_out = sum of losses, eta < 1", "[steady][conservation]") {
  const bool oc = GENERATE(true, false);
  const LossKind kind = GENERATE(LossKind::constant, LossKind::pourmovahed, LossKind::schloesser,
                                 LossKind::mccandlish_dorey, LossKind::polynomial);
  const Load load = GENERATE(Load::output_torque, Load::engine_torque);
  Rng r(100 + 10 * oc + 3 * int(kind) + int(load));
  int solved = 0;
  for (int n = 0; n < 200; ++n) {
    const Case c = random_case(r, oc, kind, true, load);
    const OperatingPoint<double> p = forward(c);
    INFO((oc ? "output" : "input") << " coupled, loss model " << int(kind) << ", " << name(load) << ", case " << n
                                   << ", s " << c.s << ", target " << c.target);
    if (int(p.status) & status::unsolved) continue;  // e.g. friction larger than the demanded torque
    ++solved;
    for (double l : {p.L_leak_1, p.L_torque_1, p.L_leak_2, p.L_torque_2, p.L_gear_1, p.L_gear_2, p.L_mech})
      CHECK(l >= 0.0);
    CHECK(p.P_loss > 0.0);
    const double scale = std::max(std::abs(p.P_in), std::abs(p.P_out));
    CHECK(std::abs((p.P_in - p.P_out) - p.P_loss) <= 1e-9 * scale);
    CHECK(p.eta < 1.0);
    CHECK(p.eta >= 0.0);
    check_kinematics(c.t, p, 2.5);
    // The loop flow balance holds at the solution.
    const double q1 = p.Q;
    const double residual = std::visit(
        [&](const auto& circuit) {
          return std::visit(
              [&](const auto& m1, const auto& m2) {
                const auto b1 = bind(m1, c.t.unit_1.displacement, c.t.fluid);
                const auto b2 = bind(m2, c.t.unit_2.displacement, c.t.fluid);
                const auto st = circuit_state(circuit, b1, b2, c.t.unit_1.displacement, c.t.unit_2.displacement,
                                              p.omega_e, p.omega_o, p.eps_1, p.eps_2, p.dp);
                return st.unit_1.Q - st.unit_2.Q;
              },
              c.t.unit_1.loss_model, c.t.unit_2.loss_model);
        },
        c.t.circuit);
    CHECK(std::abs(residual) <= 1e-10 * std::max(std::abs(q1), 1e-6));
  }
  CHECK(solved > 150);
}

TEST_CASE("Forward and inverse solves are inverses of each other", "[steady][inverse]") {
  const bool oc = GENERATE(true, false);
  const LossKind kind = GENERATE(LossKind::lossless, LossKind::constant, LossKind::pourmovahed);
  Rng r(200 + 10 * oc + int(kind));
  int checked = 0, kept = 0, unsolved = 0;
  for (int n = 0; n < 2000 && checked < 200; ++n) {
    Case c = random_case(r, oc, kind, kind != LossKind::lossless, Load::output_torque);
    if (std::abs(std::abs(c.s) - 1.0) < 0.02) continue;  // the schedule's kink: s is not unique to round-off there
    const OperatingPoint<double> f = forward(c);
    if (int(f.status) & status::unsolved) { ++unsolved; continue; }
    // Where losses rival the transmitted power the inverse problem has several solutions
    // (leakage alone can carry the flow): the test keeps to the engineering domain.
    // Near lockup of the output-coupled circuit unit 1 barely turns and its flow is mostly
    // leakage: there, too, several settings give the same output. Keep to points where each
    // unit's ideal flow is at least four times its leakage (volumetric efficiency ≥ 75 %).
    if (f.P_loss > 0.25 * std::max(std::abs(f.P_in), std::abs(f.P_out))) continue;
    const double q_l1 = f.L_leak_1 / std::abs(f.dp), q_l2 = f.L_leak_2 / std::abs(f.dp);
    if (std::abs(f.eps_1 * c.t.unit_1.displacement * f.omega_1) < 4 * q_l1 ||
        std::abs(f.eps_2 * c.t.unit_2.displacement * f.omega_2) < 4 * q_l2)
      continue;
    ++kept;
    const OperatingPoint<double> i = solve_inverse(c.t, c.w_e, f.omega_o, Load::output_torque, f.M_o);
    INFO((oc ? "output" : "input") << " coupled, loss model " << int(kind) << ", case " << n << ", s " << c.s);
    REQUIRE(!(int(i.status) & status::unsolved));
    CHECK_THAT(i.s, WithinAbs(c.s, 1e-9));
    CHECK_THAT(i.eps_1, WithinAbs(f.eps_1, 1e-9));
    CHECK_THAT(i.eps_2, WithinAbs(f.eps_2, 1e-9));
    CHECK(rel_err(i.dp, f.dp, 1e5) < 1e-9);
    CHECK(rel_err(i.M_e, f.M_e, 1.0) < 1e-9);
    // And the other way: the inverse's settings, run forward with the engine torque it found.
    const OperatingPoint<double> g = solve_forward(c.t, c.w_e, i.eps_1, i.eps_2, Load::engine_torque, i.M_e);
    REQUIRE(!(int(g.status) & status::unsolved));
    CHECK(rel_err(g.omega_o, f.omega_o, c.w_e * 1e-3) < 1e-9);
    CHECK(rel_err(g.M_o, f.M_o, 1.0) < 1e-9);
    ++checked;
  }
  INFO("kept " << kept << " unsolved " << unsolved);
  CHECK(checked >= 100);
}

TEST_CASE("Just past lockup the inverse solve finds the setting on the schedule's other branch", "[steady][inverse]") {
  // Output-coupled circuit, ε_1 = −1 and small ε_2 > 0 (s just above −2): the lossless
  // guess for the resulting output speed is on the positive branch (ε_1 = +1, s near +2),
  // because leakage shifts the speed past lockup. Newton from there leaves the schedule at
  // s > 2 (ε_2 < 0), which is the same circuit as s − 4 with Δp reversed; the solve must
  // come back with the forward solve's setting, inside the schedule, in as few iterations
  // as elsewhere (no second solve).
  const LossKind kind = GENERATE(LossKind::pourmovahed, LossKind::polynomial);
  Rng r(230 + int(kind));
  int across = 0, same = 0;
  for (int n = 0; n < 400; ++n) {
    Case c = random_case(r, true, kind, true, Load::output_torque);
    c.s = r.uniform(-1.995, -1.9);
    c.target = r.uniform(50, 400);
    const OperatingPoint<double> f = forward(c);
    if (int(f.status) & status::unsolved) continue;
    const auto& oc = std::get<OutputCoupled<double>>(c.t.circuit);
    const UnitSpeeds<double> w = unit_speeds(oc, c.w_e, f.omega_o);
    const double s0 = schedule_of_ratio(c.t.unit_2.displacement * w.omega_2 / (c.t.unit_1.displacement * w.omega_1));
    if (s0 < 0) continue;  // the guess is on the solution's branch: the usual case
    ++across;
    const OperatingPoint<double> i = solve_inverse(c.t, c.w_e, f.omega_o, Load::output_torque, f.M_o);
    INFO("loss model " << int(kind) << ", case " << n << ", s " << c.s << ", lossless guess " << s0);
    REQUIRE(int(i.status) == status::ok);
    CHECK(i.iterations <= 10);
    // A solution (the forward solve from its settings at its engine torque gives the speed
    // and torque asked for) ...
    const OperatingPoint<double> g = solve_forward(c.t, c.w_e, i.eps_1, i.eps_2, Load::engine_torque, i.M_e);
    REQUIRE(!(int(g.status) & status::unsolved));
    CHECK(rel_err(g.omega_o, f.omega_o, c.w_e * 1e-3) < 1e-9);
    CHECK(rel_err(g.M_o, f.M_o, 1.0) < 1e-9);
    // ... and the forward solve's own, but where leakage is so large that the guess is far
    // from lockup (several settings give the same output there, as for the other test).
    if (std::abs(i.s - c.s) < 1e-9) {
      ++same;
      CHECK(rel_err(i.dp, f.dp, 1e5) < 1e-9);
      CHECK(rel_err(i.M_e, f.M_e, 1.0) < 1e-9);
    } else {
      CHECK(s0 < 1.9);
    }
  }
  INFO(across << " points past lockup with the guess on the other branch, " << same << " solved to the forward's setting");
  CHECK(same >= 0.8 * across);
  CHECK(across >= 20);
}

TEST_CASE("Forward solve for a given output speed finds the pressure the leakage needs", "[steady]") {
  Rng r(300);
  for (int n = 0; n < 100; ++n) {
    const bool oc = r.coin();
    Case c = random_case(r, oc, LossKind::pourmovahed, true, Load::output_torque);
    const OperatingPoint<double> f = forward(c);
    if (int(f.status) & status::unsolved) continue;
    const OperatingPoint<double> g =
        solve_forward(c.t, c.w_e, f.eps_1, f.eps_2, Load::output_speed, f.omega_o);
    INFO("case " << n);
    REQUIRE(!(int(g.status) & status::unsolved));
    CHECK(rel_err(g.dp, f.dp, 1e5) < 1e-8);
    CHECK(rel_err(g.M_o, f.M_o, 1.0) < 1e-8);
  }
  // Lossless units cannot hold a speed the settings do not give: no solution, flagged.
  Transmission<double> t = random_transmission(r, true, LossKind::lossless, false);
  const OperatingPoint<double> p = solve_forward(t, 200.0, 0.5, 1.0, Load::output_speed, 10.0);
  CHECK((int(p.status) & status::unsolved));
  CHECK(std::isnan(p.dp));
}

TEST_CASE("Thesis output-coupled case (table 4.2), lossless", "[steady][thesis]") {
  const Transmission<double> t = thesis_transmission(true);
  const double w_e = 2000 * units::rpm, M_e = 100e3 / w_e;
  // Start: ω_o → 0 as ε_1 → 0, all power hydrostatic.
  const auto start = solve_forward(t, w_e, 1e-7, 1.0, Load::engine_torque, M_e);
  CHECK_THAT(start.P_h_ratio, WithinAbs(1.0, 1e-6));
  CHECK_THAT(start.omega_o, WithinAbs(0.0, 1e-4));
  // ε_1 reaches 1 at ω_o = ω_e/3 with ε_2 = 1.
  const auto mid = solve_forward(t, w_e, 1.0, 1.0, Load::engine_torque, M_e);
  CHECK_THAT(mid.omega_o, WithinRel(w_e / 3, 1e-13));
  const auto inv = solve_inverse(t, w_e, w_e / 3, Load::engine_torque, M_e);
  CHECK_THAT(inv.eps_1, WithinRel(1.0, 1e-12));
  CHECK_THAT(inv.eps_2, WithinRel(1.0, 1e-12));
  CHECK_THAT(inv.P_h_ratio, WithinRel(2.0 / 3.0, 1e-12));
  // Lockup: ε_2 → 0, ω_o = ω_e, no hydrostatic power.
  const auto lock = solve_forward(t, w_e, 1.0, 0.0, Load::engine_torque, M_e);
  CHECK_THAT(lock.omega_o, WithinRel(w_e, 1e-13));
  CHECK_THAT(lock.P_h_ratio, WithinAbs(0.0, 1e-12));
  CHECK_THAT(lock.eta, WithinRel(1.0, 1e-13));
  // Above lockup unit 1 turns backwards (MR): the schedule's other branch, ε_1 = −1 with a
  // small ε_2 (the mirror of ε_1 = 1, ε_2 < 0 with Δp reversed), carries it.
  const auto beyond = solve_inverse(t, w_e, 1.1 * w_e, Load::engine_torque, M_e);
  CHECK(int(beyond.status) == status::ok);
  CHECK(beyond.eps_1 == -1.0);
  CHECK_THAT(beyond.eps_2, WithinRel(1.0 / 22.0, 1e-12));  // ε_2D_2ω_2 = ε_1D_1ω_1: 200·1.1 ε_2 = 100·0.1
  CHECK(int(beyond.regime) == int(Regime::MR));
  CHECK_THAT(beyond.P_h_ratio, WithinRel(-0.1, 1e-12));
}

TEST_CASE("Thesis input-coupled case (table 4.1), lossless: omega_o = omega_e (0.5 + 0.25 eps_1)", "[steady][thesis]") {
  const Transmission<double> t = thesis_transmission(false);
  const double w_e = 2000 * units::rpm, M_e = 100e3 / w_e;
  for (double e1 : {0.0, 0.25, 0.5, 1.0}) {
    const auto p = solve_forward(t, w_e, e1, 1.0, Load::engine_torque, M_e);
    CHECK_THAT(p.omega_o, WithinRel(w_e * (0.5 + 0.25 * e1), 1e-13));
    CHECK_THAT(p.P_h_ratio, WithinAbs(1 - 0.5 / (0.5 + 0.25 * e1), 1e-12));
    CHECK_THAT(p.P_out, WithinRel(100e3, 1e-12));
  }
}

TEST_CASE("Infeasible points are flagged with their reason, never dropped", "[steady][status]") {
  Transmission<double> t = thesis_transmission(true, ConstantEfficiency<double>{0.9, 0.9});
  t.unit_1.max_speed = 250.0;
  t.unit_2.max_speed = 100.0;
  t.limits.dp_max = 420 * units::bar;
  const double w_e = 2000 * units::rpm, M_e = 100e3 / w_e;
  // ε_1 = 0 cannot take engine torque: singular, numbers withheld, inputs kept.
  const auto p0 = solve_forward(t, w_e, 0.0, 1.0, Load::engine_torque, M_e);
  CHECK(int(p0.status) == status::singular);
  CHECK(std::isnan(p0.dp));
  CHECK(p0.eps_1 == 0.0);
  CHECK(status_text(int(p0.status)) == "singular");
  // Small ε_1: the pressure exceeds 420 bar.
  const auto p1 = solve_forward(t, w_e, 0.2, 1.0, Load::engine_torque, M_e);
  CHECK((int(p1.status) & status::dp_limit));
  CHECK(std::abs(p1.dp) > 420 * units::bar);
  // High output speed: unit 2 over its rated speed.
  const auto p2 = solve_forward(t, w_e, 1.0, 0.3, Load::engine_torque, M_e);
  CHECK((int(p2.status) & status::speed_2));
  CHECK(status_text(status::dp_limit | status::speed_2) == "dp_limit+speed_2");
}

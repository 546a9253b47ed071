// Design optimisation: gradients, solvers against brute force, infeasibility, files.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <atomic>
#include <limits>
#include <stdexcept>

#include <Eigen/Dense>

#include "helpers.hpp"
#include "hmt/design/optimise.hpp"
#include "hmt/planetary.hpp"
#include "hmt/io/design_problem.hpp"

using namespace hmt;
using namespace hmt::design;

namespace {

// A design problem built in code: the thesis circuit with the published Pourmovahed losses
// (so that unit sizes matter), a four-point duty and the usual requirements.
DesignProblem make_problem(bool oc, std::vector<int> free_vars) {
  DesignProblem p;
  const LossModel<double> loss = Pourmovahed<double>{4.26e-9, 0, 23.5e3, 53.7e-3, 53.6};
  p.base = test::thesis_transmission(oc, loss);
  p.wheel_radius = 0.905;
  DesignSpace& s = p.space;
  s.output_coupled = oc;
  s.by_lockup = true;
  const double base[] = {1.0, oc ? 1.0 : 0.5, oc ? 1.0 : 0.5, 100, 200, 36.5};
  const double lo[] = {0.5, oc ? 0.4 : 0.2, 0.3, 40, 40, 20};
  const double hi[] = {2.0, oc ? 2.0 : 0.9, 3.0, 250, 250, 60};
  const char* names[] = {"k_p", "lockup_ratio", "k_hm", "pump_displacement_cm3", "motor_displacement_cm3", "final_drive"};
  for (int k = 0; k < kParameters; ++k) s.vars[k] = {names[k], "", base[k], lo[k], hi[k], base[k], false};
  for (int k : free_vars) {
    s.vars[k].free = true;
    s.free.push_back(k);
  }
  const double w = 2000 * units::rpm;
  p.duty = {{"", 4 * units::kmh, 40e3, w, 0.2}, {"", 7 * units::kmh, 32e3, w, 0.4}, {"", 10 * units::kmh, 22e3, w, 0.3},
            {"", 15 * units::kmh, 10e3, w, 0.1}};
  p.req.dp_max = 420 * units::bar;
  p.req.engine_power = 100e3;
  p.req.speed_law = SpeedLaw::catalogue;
  p.req.lockup_engine_speed = w;
  return p;
}

std::vector<double> random_point(test::Rng& r, const DesignSpace& s) {
  std::vector<double> x;
  for (int k : s.free) {
    const auto& v = s.vars[k];
    x.push_back(v.lower + (0.2 + 0.6 * r.uniform(0, 1)) * (v.upper - v.lower));
  }
  return x;
}

}  // namespace

TEST_CASE("Design gradients and Jacobians equal central differences of the double model", "[design][jet]") {
  for (bool oc : {true, false}) {
    const DesignProblem p = make_problem(oc, {0, 1, 2, 3, 4, 5});
    const DutyEvaluator ev(p, Objective::loss);
    test::Rng r(oc ? 41 : 42);
    int checked = 0;
    for (int trial = 0; trial < 40 && checked < 8; ++trial) {
      const std::vector<double> x = random_point(r, p.space);
      const Evaluation e = ev.evaluate(x.data(), true);
      if (!e.solved) continue;
      const Evaluation e0 = ev.evaluate(x.data(), false);
      REQUIRE(e0.solved);
      CHECK(e.objective == Approx(e0.objective).epsilon(1e-13));
      bool smooth = true;  // skip designs where a difference step crosses a kink (|s| = 1, a unit at zero speed)
      std::vector<double> fd(x.size()), fdg(x.size() * e.g.size());
      for (std::size_t i = 0; i < x.size(); ++i) {
        const double h = 1e-6 * std::abs(x[i]);
        auto xp = x, xm = x, xp2 = x, xm2 = x;
        xp[i] += h;
        xm[i] -= h;
        xp2[i] += 2 * h;
        xm2[i] -= 2 * h;
        const Evaluation a = ev.evaluate(xp.data(), false), b = ev.evaluate(xm.data(), false);
        const Evaluation a2 = ev.evaluate(xp2.data(), false), b2 = ev.evaluate(xm2.data(), false);
        if (!a.solved || !b.solved || !a2.solved || !b2.solved) { smooth = false; break; }
        fd[i] = (a.objective - b.objective) / (2 * h);
        const double fd2 = (a2.objective - b2.objective) / (4 * h);
        if (std::abs(fd[i] - fd2) > 1e-5 * std::max(std::abs(fd[i]), 1e-3)) smooth = false;
        for (std::size_t j = 0; j < e.g.size(); ++j) fdg[j * x.size() + i] = (a.g[j] - b.g[j]) / (2 * h);
      }
      if (!smooth) continue;
      ++checked;
      for (std::size_t i = 0; i < x.size(); ++i) {
        INFO((oc ? "output" : "input") << " coupled, trial " << trial << ", d objective / d " << p.space.vars[p.space.free[i]].name);
        CHECK(std::abs(e.d_objective[i] - fd[i]) <= 1e-6 * std::max(std::abs(fd[i]), std::abs(e.objective) / std::abs(x[i])));
        for (std::size_t j = 0; j < e.g.size(); ++j) {
          const double an = e.d_g[j * x.size() + i], num = fdg[j * x.size() + i];
          INFO("constraint " << ev.constraints()[j].name);
          CHECK(std::abs(an - num) <= 1e-6 * std::max(std::abs(num), 1.0 / std::abs(x[i])));
        }
      }
    }
    CHECK(checked >= 5);
  }
}

TEST_CASE("Each solver's optimum matches a brute-force grid of a two-variable problem", "[design][solvers]") {
  // Free: lockup ratio and motor displacement of the output-coupled design.
  DesignProblem p = make_problem(true, {1, 4});
  p.req.lockup_low = 6 * units::kmh;
  p.req.lockup_high = 14 * units::kmh;
  const DutyEvaluator ev(p, Objective::loss);
  // The grid: 161 × 161 over the box.
  const int N = 161;
  double best = std::numeric_limits<double>::infinity();
  std::vector<double> x_best;
  const auto& a = p.space.vars[1];
  const auto& b = p.space.vars[4];
  for (int i = 0; i < N; ++i)
    for (int j = 0; j < N; ++j) {
      const std::vector<double> x{a.lower + (a.upper - a.lower) * i / (N - 1.0), b.lower + (b.upper - b.lower) * j / (N - 1.0)};
      const Evaluation e = ev.evaluate(x.data(), false);
      if (e.solved && e.max_violation() <= 0 && e.objective < best) {
        best = e.objective;
        x_best = x;
      }
    }
  REQUIRE(std::isfinite(best));
  // The grid's resolution in objective: the largest change between neighbours around its optimum.
  double resolution = 0;
  for (int di : {-1, 1})
    for (int k = 0; k < 2; ++k) {
      std::vector<double> x = x_best;
      x[k] += di * (k == 0 ? (a.upper - a.lower) : (b.upper - b.lower)) / (N - 1.0);
      const Evaluation e = ev.evaluate(x.data(), false);
      if (e.solved) resolution = std::max(resolution, std::abs(e.objective - best));
    }
  for (const char* solver : {"ipopt", "nlopt", "nlopt:LN_COBYLA", "nlopt:LD_SLSQP", "nlopt:LD_MMA", "nlopt:LN_BOBYQA",
                             "nlopt:GN_ISRES"}) {
    SolverSpec spec;
    spec.solver = SolverChoice::parse(solver);
    spec.starts = 3;
    const RunResult r = optimise(ev, p.space, spec);
    INFO(solver << ": " << to_string(r.status) << " (" << r.solver_status << "), objective " << r.eval.objective << ", grid " << best
                << " ± " << resolution << " at " << x_best[0] << ", " << x_best[1] << "; solver at " << r.x[0] << ", " << r.x[1]);
    const bool global_budget = std::string(solver) == "nlopt:GN_ISRES";
    // MMA can stop on FTOL_REACHED or XTOL_REACHED short of the optimum (its conservative
    // approximations stall there: perturbing the gradients by 1e-14 moved its end from within
    // one grid resolution to 0.5 % above the grid optimum, contracted multiply-adds in a kernel
    // to 1.6 %; the kernels now give the same bits): it is held to 1 % of the optimum, the
    // others to the grid.
    const bool stalls = std::string(solver) == "nlopt:LD_MMA";
    CHECK((r.status == RunStatus::success || (global_budget && r.status == RunStatus::max_evaluations)));
    REQUIRE(r.eval.solved);
    for (const auto& c : r.constraints) CHECK(c.g <= kFeasibilityTolerance);
    // Never worse than the grid by more than its resolution, and not better than the grid
    // by more than it either (the grid point next to the optimum is within one resolution).
    CHECK(r.eval.objective <= (stalls ? 1.01 * best : best + (global_budget ? 2.0 : 1.0) * resolution + 1e-9));
    CHECK(r.eval.objective >= best - resolution - 1e-9);
  }
}

TEST_CASE("An infeasible problem is diagnosed, never reported as an optimum", "[design][errors]") {
  DesignProblem p = make_problem(true, {1, 3, 4});
  p.req.dp_max = 60 * units::bar;  // far below what the 40 kN point needs in any unit within the bounds
  const DutyEvaluator ev(p, Objective::loss);
  for (const char* solver : {"ipopt", "nlopt"}) {
    SolverSpec spec;
    spec.solver = SolverChoice::parse(solver);
    const RunResult r = optimise(ev, p.space, spec);
    INFO(solver << ": " << to_string(r.status));
    CHECK(r.status == RunStatus::infeasible);
    REQUIRE_FALSE(r.diagnosis.empty());
    bool names_dp = false;
    for (const auto& d : r.diagnosis) names_dp = names_dp || d.rfind("dp[", 0) == 0;
    CHECK(names_dp);
  }
}

TEST_CASE("The Pareto front of loss against size is monotone", "[design][pareto]") {
  DesignProblem p = make_problem(true, {1, 3, 4});
  SolverSpec spec;
  spec.solver = SolverChoice::parse("ipopt");
  spec.starts = 2;
  const std::vector<ParetoPoint> front = pareto_front(p, spec, 5).points;
  REQUIRE(front.size() >= 4);
  for (std::size_t i = 1; i < front.size(); ++i) {
    INFO("point " << i << ": size " << front[i].size_cm3 << ", loss " << front[i].loss_kW);
    CHECK(front[i].size_cm3 >= front[i - 1].size_cm3 - 1e-6);
    CHECK(front[i].loss_kW <= front[i - 1].loss_kW + 1e-6 * front[i - 1].loss_kW);
  }
  CHECK(front.back().loss_kW < front.front().loss_kW);
  // Every point on the exact model: feasible there within its size, its loss the exact one,
  // and the front's end the loss optimum's exact polish (what `hmt optimise` reports).
  const DutyEvaluator exact(p, Objective::loss, std::nullopt, false);
  for (const ParetoPoint& q : front) {
    INFO("size " << q.size_cm3);
    const Evaluation e = exact.evaluate(q.x.data(), false);
    REQUIRE(e.solved);
    CHECK(e.max_violation() <= kFeasibilityTolerance);
    CHECK(e.objective == q.loss_kW);
    CHECK(e.size_cm3 == q.size_cm3);
  }
  const RunResult best = optimise(DutyEvaluator(p, Objective::loss), p.space, spec);
  CHECK(front.back().loss_kW == exact_optimum_from(p, best.x, spec, Objective::loss, std::nullopt).eval.objective);
}

TEST_CASE("A planetary by members and teeth makes k-ratios that satisfy Willis", "[design][planetary]") {
  test::Rng r(77);
  const Member members[3] = {Member::sun, Member::ring, Member::carrier};
  int layouts = 0;
  for (bool oc : {true, false})
    for (Member e : members)
      for (Member o : members)
        for (Member u : members) {
          if (e == o || e == u || o == u) continue;
          PlanetarySpec ps;
          ps.engine = e;
          ps.output = o;
          ps.unit = u;
          ps.a = r.uniform(0.5, 2);
          ps.b = r.uniform(0.5, 2);
          ps.c = r.uniform(0.5, 2);
          const int S = 24, R = 66;
          const Planetary g{double(S), double(R)};
          const auto [r1, r2] = planetary_ratios<double>(ps, oc, g.ratio());
          ++layouts;
          for (int k = 0; k < 5; ++k) {
            const double w_e = r.uniform(50, 250), w_o = r.uniform(-50, 150);
            double n[3];  // member speeds: sun, ring, carrier
            const auto set = [&](Member m, double v) { n[m == Member::sun ? 0 : m == Member::ring ? 1 : 2] = v; };
            set(e, ps.a * w_e);
            if (oc) {
              // ω_1 = k_p ω_e − k_mp ω_o, the unit member turns at ω_1/c.
              set(o, ps.b * w_o);
              set(u, (r1 * w_e - r2 * w_o) / ps.c);
            } else {
              // ω_o = k_hm ω_2 + k_m ω_e, the unit member turns at ω_2/c, the output member at ω_o/b.
              const double w_2 = r.uniform(-300, 300);
              set(u, w_2 / ps.c);
              set(o, (r2 * w_2 + r1 * w_e) / ps.b);
            }
            INFO((oc ? "output" : "input") << " coupled layout " << int(e) << int(o) << int(u));
            CHECK(std::abs(g.willis_residual(n[0], n[1], n[2])) <= 1e-12 * (std::abs(n[0]) + std::abs(n[1]) + std::abs(n[2])));
          }
        }
  CHECK(layouts == 12);
  // Assembly: every pair listed assembles, and none that assembles is missing.
  PlanetarySpec ps;
  ps.sun_min = 18;
  ps.sun_max = 30;
  ps.ring_min = 50;
  ps.ring_max = 80;
  ps.planets = 3;
  ps.planet_min = 13;
  const auto pairs = tooth_pairs(ps);
  int expected = 0;
  for (int S = 18; S <= 30; ++S)
    for (int R = 50; R <= 80; ++R) {
      const bool ok = (R - S) % 2 == 0 && (R - S) / 2 >= 13 && Planetary{double(S), double(R)}.assembles_with(3);
      expected += ok;
    }
  CHECK(int(pairs.size()) == expected);
  for (const auto& [S, R] : pairs) CHECK(Planetary{double(S), double(R)}.assembles_with(3));
}

TEST_CASE("Integer tooth counts: the nearest-ratio search finds the exhaustive optimum", "[design][planetary]") {
  DesignProblem p = make_problem(true, {2, 3, 4});
  PlanetarySpec ps;
  ps.engine = Member::carrier;
  ps.output = Member::ring;
  ps.unit = Member::sun;
  ps.b = 1.5;
  ps.c = 1.0 / 3.0;
  ps.sun_min = 20;
  ps.sun_max = test::kSanitized ? 28 : 34;
  ps.ring_min = 54;
  ps.ring_max = test::kSanitized ? 70 : 80;
  p.space.planetary = ps;
  p.space.by_lockup = false;
  p.space.vars[kPlanetaryRatio] = {"planetary_ratio", "", 2.0, double(ps.ring_min) / ps.sun_max, double(ps.ring_max) / ps.sun_min, 2.0, true};
  p.space.free.push_back(kPlanetaryRatio);
  SolverSpec spec;
  spec.solver = SolverChoice::parse("ipopt");
  spec.starts = test::kSanitized ? 1 : 2;
  const ToothResult near = optimise_teeth(p, spec, 6, false);
  const ToothResult all = optimise_teeth(p, spec, 0, true);
  REQUIRE(near.best.status == RunStatus::success);
  REQUIRE(all.best.status == RunStatus::success);
  INFO("nearest: " << near.sun << "/" << near.ring << " " << near.best.eval.objective << "; exhaustive (" << all.tried.size()
                   << " ratios): " << all.sun << "/" << all.ring << " " << all.best.eval.objective << "; relaxed "
                   << near.relaxed_ratio << " " << near.relaxed_objective);
  CHECK(all.tried.size() > near.tried.size());
  CHECK(near.best.eval.objective == Approx(all.best.eval.objective).epsilon(1e-6));
  CHECK(double(near.ring) / near.sun == Approx(double(all.ring) / all.sun).epsilon(1e-12));
  // The relaxation is a lower bound of every integer design.
  CHECK(near.relaxed_objective <= near.best.eval.objective + 1e-9);
  for (const auto& c : all.tried)
    if (std::isfinite(c.objective)) CHECK(c.objective >= near.relaxed_objective - 1e-6 * std::abs(near.relaxed_objective));
}

namespace {
// The duty evaluator of a problem, throwing at its k-th call (counted with and without
// gradients); it counts the calls made after it threw, which must be none.
class ThrowingEvaluator final : public Evaluator {
 public:
  ThrowingEvaluator(const Evaluator& inner, int k) : inner_(inner), k_(k) {}
  int n() const override { return inner_.n(); }
  const std::vector<ConstraintInfo>& constraints() const override { return inner_.constraints(); }
  std::vector<std::string> figure_names() const override { return inner_.figure_names(); }
  Evaluation evaluate(const double* x, bool derivatives) const override {
    ++calls;
    if (calls == k_) throw std::runtime_error("injected failure at call " + std::to_string(k_));
    if (calls > k_) ++after;
    return inner_.evaluate(x, derivatives);
  }
  mutable int calls = 0, after = 0;

 private:
  const Evaluator& inner_;
  int k_;
};
}  // namespace

TEST_CASE("An evaluator that throws inside any solver ends the run as evaluation_error with its message", "[design][errors]") {
  DesignProblem p = make_problem(true, {1, 4});
  p.req.lockup_low = 6 * units::kmh;
  p.req.lockup_high = 14 * units::kmh;
  const DutyEvaluator duty(p, Objective::loss);
  // Every solver class: Ipopt, the default NLopt strategy (global, then local, then COBYLA),
  // local gradient, local derivative-free, AUGLAG-wrapped (BOBYQA, L-BFGS), global with and
  // without constraints, MLSL.
  const char* solvers[] = {"ipopt",          "nlopt",           "nlopt:LD_SLSQP",    "nlopt:LD_MMA",      "nlopt:LN_COBYLA",
                           "nlopt:LN_BOBYQA", "nlopt:LD_LBFGS", "nlopt:GN_DIRECT_L", "nlopt:GN_ISRES", "nlopt:GN_MLSL_LDS"};
  for (const char* solver : solvers)
    for (int k : {1, 2, 7, 60}) {
      const ThrowingEvaluator ev(duty, k);
      SolverSpec spec;
      spec.solver = SolverChoice::parse(solver);
      spec.starts = 3;
      const RunResult r = optimise(ev, p.space, spec);
      INFO(solver << ", throwing at call " << k << ": " << to_string(r.status) << " (" << r.solver_status << "), " << ev.calls
                  << " calls; error: " << r.error);
      REQUIRE(ev.calls >= k);  // every solver gets that far
      CHECK(r.status == RunStatus::evaluation_error);
      CHECK_FALSE(r.is_success());
      CHECK(r.error.find("injected failure at call " + std::to_string(k)) != std::string::npos);
      CHECK(r.error.find("at evaluation " + std::to_string(k)) != std::string::npos);
      CHECK(ev.after == 0);  // stopped at once: never evaluated again, no polish, no further start
      CHECK(ev.calls == k);
      REQUIRE_FALSE(r.starts.empty());
      CHECK(r.starts.back().status == RunStatus::evaluation_error);
      CHECK_THROWS_WITH(r.rethrow_if_error(), "injected failure at call " + std::to_string(k));
    }
}

TEST_CASE("A cancelled run ends as interrupted with the best feasible design seen", "[design][errors]") {
  DesignProblem p = make_problem(true, {1, 4});
  const DutyEvaluator duty(p, Objective::loss);
  std::atomic<bool> cancel{true};
  SolverSpec spec;
  spec.cancel = &cancel;
  const RunResult r = optimise(duty, p.space, spec);
  CHECK(r.status == RunStatus::interrupted);
  CHECK(r.evaluations + r.gradient_evaluations == 0);
  CHECK(std::string(to_string(r.status)) == "interrupted");
}

TEST_CASE("Solver options are validated by optimise(), naming field and value", "[design][errors]") {
  const DesignProblem p = make_problem(true, {1, 4});
  const DutyEvaluator ev(p, Objective::loss);
  CHECK_THROWS_WITH(SolverChoice::parse("Ipopt"), Catch::Contains("solver = \"Ipopt\": one of \"ipopt\", \"nlopt\""));
  CHECK_THROWS_WITH(SolverChoice::parse("nlopt:LN_COBYLAX"), Catch::Contains("\"nlopt:LN_COBYLAX\": not an NLopt algorithm"));
  CHECK(SolverChoice::parse("nlopt:LN_COBYLA").name() == "nlopt:LN_COBYLA");
  const auto with = [](auto change) {
    SolverSpec s;
    change(s);
    return s;
  };
  CHECK_THROWS_WITH(optimise(ev, p.space, with([](SolverSpec& s) { s.starts = 0; })), "SolverSpec.starts = 0: must be 1 to 1000");
  CHECK_THROWS_WITH(optimise(ev, p.space, with([](SolverSpec& s) { s.tolerance = -1; })),
                    "SolverSpec.tolerance = -1: must be in (0, 0.01]");
  CHECK_THROWS_WITH(optimise(ev, p.space, with([](SolverSpec& s) { s.max_evaluations = -3; })),
                    Catch::StartsWith("SolverSpec.max_evaluations = -3"));
  CHECK_THROWS_WITH(optimise(ev, p.space, with([](SolverSpec& s) { s.start = {1.0}; })),
                    "SolverSpec.start has 1 values for 2 free variables");
  CHECK(std::string(to_string(RunStatus::success)) == "success");
  CHECK(std::string(to_string(RunStatus::infeasible)) == "infeasible");
  CHECK(std::string(to_string(RunStatus::max_evaluations)) == "max_evaluations");
  CHECK(std::string(to_string(RunStatus::solver_failure)) == "solver_failure");
  CHECK(std::string(to_string(RunStatus::evaluation_error)) == "evaluation_error");
}

TEST_CASE("Every start keeps its status, message and the backend's own status", "[design][solvers]") {
  const DesignProblem p = make_problem(true, {1, 4});
  const DutyEvaluator ev(p, Objective::loss);
  for (const char* solver : {"ipopt", "nlopt:LD_SLSQP"}) {
    SolverSpec spec;
    spec.solver = SolverChoice::parse(solver);
    spec.starts = 3;
    const RunResult r = optimise(ev, p.space, spec);
    INFO(solver);
    REQUIRE(r.is_success());
    REQUIRE(r.starts.size() == 3);
    for (const StartResult& s : r.starts) {
      REQUIRE_FALSE(s.backend.empty());
      if (std::string(solver) == "ipopt") {
        // The first start's global phase (DIRECT-L), then Ipopt; the other starts Ipopt alone.
        const std::size_t first = s.start == 0 ? 1 : 0;
        if (s.start == 0) CHECK(s.backend.front().solver == "nlopt:GN_DIRECT_L");
        REQUIRE(s.backend.size() > first);
        CHECK(s.backend[first].solver.rfind("ipopt", 0) == 0);
        // A start that says Ipopt succeeded has the backend's own code 0 for that call.
        if (s.status == RunStatus::success && s.message.find("Solve_Succeeded") != std::string::npos)
          CHECK(std::any_of(s.backend.begin(), s.backend.end(), [](const BackendStatus& b) { return b.solver.rfind("ipopt", 0) == 0 && b.code == 0; }));
      } else {
        CHECK(s.backend.front().solver == "nlopt:LD_SLSQP");
        CHECK(s.backend.front().name.rfind("NLOPT_", 0) == 0);
      }
    }
    CHECK(r.starts[std::size_t(r.best_start)].status == RunStatus::success);
  }
}

namespace {

// The three two- and three-variable problems built here that the exact-optimum tests share.
std::vector<DesignProblem> made_problems() {
  std::vector<DesignProblem> problems;
  for (const std::vector<int>& f : {std::vector<int>{1, 4}, std::vector<int>{1, 2}, std::vector<int>{2, 3, 4}}) problems.push_back(make_problem(true, f));
  return problems;
}

// Ipopt's smoothed optimum of p, polished on the exact model (as hmt optimise reports it).
ExactOptimum ipopt_exact_optimum(const DesignProblem& p) {
  SolverSpec spec;
  spec.solver = SolverChoice::parse("ipopt");
  const RunResult r = optimise(DutyEvaluator(p, p.objective), p.space, spec);
  REQUIRE(r.is_success());
  ExactOptimum e = exact_optimum(p, r, spec);
  REQUIRE(e.eval.solved);
  return e;
}

}  // namespace

TEST_CASE("The exact-model optimum: feasible on the exact model and no worse there than the smoothed optimum", "[design][exact]") {
  // Problems built here, and the shipped thesis design.
  std::vector<DesignProblem> problems = made_problems();
  const io::DesignFile shipped = io::load_design_problem(std::string(HMT_SOURCE_DIR) + "/problems/thesis_output_coupled_design.toml");
  problems.push_back(shipped.problem);
  int moved = 0;
  for (const DesignProblem& p : problems) {
    const ExactOptimum e = ipopt_exact_optimum(p);
    CHECK(e.eval.max_violation() <= kFeasibilityTolerance);
    CHECK(e.eval.objective <= e.start_exact_objective * (1 + 1e-12));
    // Its evaluation is the exact model's at its design.
    const Evaluation again = DutyEvaluator(p, p.objective, std::nullopt, false).evaluate(e.x.data(), false);
    CHECK(again.objective == e.eval.objective);
    moved += e.moved;
  }
  CHECK(moved >= 1);  // the smoothed optimum is not the exact one
}

namespace {

// Non-negative least squares, min ‖A λ − b‖ over λ ≥ 0 (Lawson–Hanson): the multipliers of the
// active constraints and bounds. Columns that are dependent on the passive set are left at 0.
Eigen::VectorXd nnls(const Eigen::MatrixXd& A, const Eigen::VectorXd& b) {
  const Eigen::Index m = A.cols();
  Eigen::VectorXd x = Eigen::VectorXd::Zero(m);
  std::vector<bool> passive(std::size_t(m), false);
  for (int outer = 0; outer < 3 * int(m) + 10; ++outer) {
    const Eigen::VectorXd w = A.transpose() * (b - A * x);
    Eigen::Index best = -1;
    for (Eigen::Index j = 0; j < m; ++j)
      if (!passive[std::size_t(j)] && w[j] > 1e-14 && (best < 0 || w[j] > w[best])) best = j;
    if (best < 0) break;
    passive[std::size_t(best)] = true;
    for (int inner = 0; inner < 3 * int(m) + 10; ++inner) {
      std::vector<Eigen::Index> P;
      for (Eigen::Index j = 0; j < m; ++j)
        if (passive[std::size_t(j)]) P.push_back(j);
      Eigen::MatrixXd AP(A.rows(), Eigen::Index(P.size()));
      for (std::size_t k = 0; k < P.size(); ++k) AP.col(Eigen::Index(k)) = A.col(P[k]);
      const Eigen::VectorXd zP = AP.completeOrthogonalDecomposition().solve(b);  // rank-revealing
      bool feasible = true;
      for (Eigen::Index k = 0; k < zP.size(); ++k) feasible = feasible && zP[k] > 0;
      if (feasible) {
        x.setZero();
        for (std::size_t k = 0; k < P.size(); ++k) x[P[k]] = zP[Eigen::Index(k)];
        break;
      }
      double alpha = 1;
      for (std::size_t k = 0; k < P.size(); ++k)
        if (zP[Eigen::Index(k)] <= 0) alpha = std::min(alpha, x[P[k]] / (x[P[k]] - zP[Eigen::Index(k)]));
      for (std::size_t k = 0; k < P.size(); ++k) {
        x[P[k]] += alpha * (zP[Eigen::Index(k)] - x[P[k]]);
        if (x[P[k]] <= 1e-15) {
          x[P[k]] = 0;
          passive[std::size_t(P[k])] = false;
        }
      }
    }
  }
  return x;
}

}  // namespace

TEST_CASE("The exact-model optimum satisfies the first-order conditions of the exact model where it is smooth", "[design][exact]") {
  // KKT in the solvers' scaled variables z ∈ [0, 1]: ∇f + Σ λ_j ∇g_j − Σ μ_lo e_i + Σ μ_hi e_i = 0
  // with λ, μ ≥ 0 on the active constraints (g_j ≥ −kActiveTolerance) and bounds; the residual
  // of the best such multipliers (NNLS) is the projected gradient.
  std::vector<DesignProblem> problems = made_problems();
  for (const char* name : {"thesis_output_coupled_design", "thesis_input_coupled_design", "tractor_output_coupled_design",
                           "wheel_loader_design", "rice_transplanter_design", "city_bus_design"})
    problems.push_back(io::load_design_problem(std::string(HMT_SOURCE_DIR) + "/problems/" + name + ".toml").problem);
  int smooth = 0;
  for (std::size_t k = 0; k < problems.size(); ++k) {
    const DesignProblem& p = problems[k];
    INFO("problem " << k);
    const ExactOptimum e = ipopt_exact_optimum(p);
    if (!e.kinks.empty()) continue;  // first-order conditions do not apply on a kink
    ++smooth;
    const int n = p.space.n_free();
    const Evaluation ev = DutyEvaluator(p, p.objective, std::nullopt, false).evaluate(e.x.data(), true);
    REQUIRE(ev.d_objective.size() == std::size_t(n));
    Eigen::VectorXd grad(n), z(n), width(n);
    for (int i = 0; i < n; ++i) {
      const Variable& v = p.space.vars[std::size_t(p.space.free[std::size_t(i)])];
      width[i] = v.upper - v.lower;
      z[i] = (e.x[std::size_t(i)] - v.lower) / width[i];
      grad[i] = ev.d_objective[std::size_t(i)] * width[i];
    }
    std::vector<Eigen::VectorXd> cols;
    for (std::size_t j = 0; j < ev.g.size(); ++j)
      if (ev.g[j] >= -kActiveTolerance) {
        Eigen::VectorXd c(n);
        for (int i = 0; i < n; ++i) c[i] = ev.d_g[j * std::size_t(n) + std::size_t(i)] * width[i];
        cols.push_back(c);
      }
    for (int i = 0; i < n; ++i) {
      if (z[i] <= 1e-6) cols.push_back(-Eigen::VectorXd::Unit(n, i));
      if (z[i] >= 1 - 1e-6) cols.push_back(Eigen::VectorXd::Unit(n, i));
    }
    Eigen::MatrixXd A(n, Eigen::Index(cols.size()));
    for (std::size_t c = 0; c < cols.size(); ++c) A.col(Eigen::Index(c)) = cols[c];
    const Eigen::VectorXd lambda = cols.empty() ? Eigen::VectorXd() : nnls(A, -grad);
    const Eigen::VectorXd residual = cols.empty() ? grad : Eigen::VectorXd(grad + A * lambda);
    const double scale = std::max(1.0, std::abs(ev.objective));
    INFO("objective " << ev.objective << ", |grad| " << grad.lpNorm<Eigen::Infinity>() << ", active " << cols.size()
                      << ", projected gradient " << residual.lpNorm<Eigen::Infinity>());
    CHECK(residual.lpNorm<Eigen::Infinity>() <= 1e-6 * scale);
  }
  CHECK(smooth >= 2);  // measured: the thesis OC and wheel-loader designs, projected gradients 1e-12 and 7e-10
}

TEST_CASE("Every shipped design problem: the batch evaluation equals single evaluations on 1 and 2 threads", "[design][batch][problems]") {
  namespace fs = std::filesystem;
  int files = 0;
  for (const auto& entry : fs::directory_iterator(std::string(HMT_SOURCE_DIR) + "/problems")) {
    const std::string name = entry.path().filename().string();
    if (entry.path().extension() != ".toml" || name.find("_design") == std::string::npos) continue;
    INFO(name);
    const io::DesignFile f = io::load_design_problem(entry.path().string());
    const io::ExactEvaluator ex = io::exact_evaluator(f);
    const Evaluator& ev = *ex.evaluator;
    const int n = ev.n(), count = f.problem.cycle ? 9 : 12;  // a cycle batch of 9: one full lane group and a tail
    if (n == 0) continue;
    std::vector<double> xs;
    test::Rng rng(17);
    for (int d = 0; d < count; ++d)
      for (const Variable& v : ex.variables.vars) xs.push_back(v.lower + (v.upper - v.lower) * rng.uniform(0.05, 0.95));
    const std::vector<Evaluation> b1 = ev.evaluate_batch(xs.data(), count, 1), b2 = ev.evaluate_batch(xs.data(), count, 2);
    ++files;
    for (int d = 0; d < count; ++d) {
      INFO("design " << d);
      const Evaluation one = ev.evaluate(xs.data() + std::size_t(d * n), false);
      REQUIRE(b1[std::size_t(d)].solved == one.solved);
      REQUIRE(b2[std::size_t(d)].solved == one.solved);
      if (!one.solved) continue;
      // The cycle batch runs lanes in lockstep (its own step sequence), the duty batch solves
      // in lanes (a Lanes/double division is a multiplication by the reciprocal): equal to
      // round-off. The layout evaluator has no batch of its own: equal.
      const bool lanes = f.problem.cycle || !f.layout;
      const double tol = f.problem.cycle ? 1e-9 : lanes ? 1e-12 : 0.0;
      CHECK(std::abs(b1[std::size_t(d)].objective - one.objective) <= tol * std::max(1.0, std::abs(one.objective)));
      CHECK(b2[std::size_t(d)].objective == b1[std::size_t(d)].objective);
      REQUIRE(b1[std::size_t(d)].g.size() == one.g.size());
      for (std::size_t j = 0; j < one.g.size(); ++j) {
        CHECK(std::abs(b1[std::size_t(d)].g[j] - one.g[j]) <= (f.problem.cycle ? 1e-8 : tol));
        CHECK(b2[std::size_t(d)].g[j] == b1[std::size_t(d)].g[j]);
      }
      if (!f.problem.cycle && !f.layout) {
        // A duty design's lanes do not depend on their neighbours: alone, it gives the same bits.
        const Evaluation alone = ev.evaluate_batch(xs.data() + std::size_t(d * n), 1, 1)[0];
        CHECK(alone.objective == b1[std::size_t(d)].objective);
        CHECK(alone.g == b1[std::size_t(d)].g);
        CHECK(alone.value == b1[std::size_t(d)].value);
      }
    }
  }
  CHECK(files >= 10);
}

TEST_CASE("A duty that repeats a point: solved once, its constraint rows given to the solvers once, the same optimum", "[design][duty]") {
  // The four-point duty with its second point repeated three more times (a cycle's samples at
  // one cruise speed), against the same duty with that point's weight summed.
  DesignProblem merged = make_problem(true, {1, 3, 4});
  DesignProblem repeated = merged;
  const DutyPoint twice = repeated.duty[1];
  merged.duty[1].weight = 4 * twice.weight;
  for (int k = 0; k < 3; ++k) repeated.duty.push_back(twice);
  const DutyEvaluator a(merged, Objective::loss), b(repeated, Objective::loss);
  const int per_point = int(b.constraints().size() / 7);
  REQUIRE(int(a.constraints().size()) == 4 * per_point);
  REQUIRE(int(b.constraints().size()) == 7 * per_point);
  // Distinct rows: the first four points' (the repeats are rows 4·c … 7·c − 1).
  const std::vector<int> distinct = b.distinct_constraints();
  REQUIRE(int(distinct.size()) == 4 * per_point);
  for (int j = 0; j < 4 * per_point; ++j) CHECK(distinct[std::size_t(j)] == j);
  test::Rng rng(7);
  for (int trial = 0; trial < 5; ++trial) {
    const std::vector<double> x = random_point(rng, merged.space);
    for (const bool grad : {false, true}) {
      const Evaluation ea = a.evaluate(x.data(), grad), eb = b.evaluate(x.data(), grad);
      REQUIRE(ea.solved == eb.solved);
      if (!ea.solved) continue;
      CHECK_THAT(eb.objective, Catch::Matchers::WithinRel(ea.objective, 1e-13));
      for (int j = 0; j < 4 * per_point; ++j) CHECK(eb.g[std::size_t(j)] == ea.g[std::size_t(j)]);
      // A repeat's rows equal the first occurrence's, values and derivatives.
      for (int k = 0; k < 3; ++k)
        for (int c = 0; c < per_point; ++c) {
          const std::size_t r = std::size_t((4 + k) * per_point + c), f = std::size_t(per_point + c);
          CHECK(eb.g[r] == eb.g[f]);
          CHECK(eb.value[r] == eb.value[f]);
          if (grad)
            for (int i = 0; i < b.n(); ++i) CHECK(eb.d_g[r * 3 + std::size_t(i)] == eb.d_g[f * 3 + std::size_t(i)]);
        }
      if (grad)
        for (int i = 0; i < b.n(); ++i) CHECK_THAT(eb.d_objective[std::size_t(i)], Catch::Matchers::WithinRel(ea.d_objective[std::size_t(i)], 1e-11));
    }
  }
  // The reported points: every repeat solved (equal to its first occurrence).
  const std::vector<double> x0 = merged.space.start();
  const auto pts = b.points(x0.data());
  REQUIRE(pts.size() == 7);
  for (int k = 4; k < 7; ++k) CHECK(pts[std::size_t(k)].P_loss == pts[1].P_loss);
  // The same optimum (the solvers see the same constraint set).
  SolverSpec spec;
  spec.solver = SolverChoice::parse("ipopt");
  spec.starts = 2;
  const RunResult ra = optimise(a, merged.space, spec), rb = optimise(b, repeated.space, spec);
  REQUIRE(ra.is_success());
  REQUIRE(rb.is_success());
  CHECK_THAT(rb.eval.objective, Catch::Matchers::WithinRel(ra.eval.objective, 1e-7));
  CHECK(rb.eval.g.size() == b.constraints().size());  // the result still carries every row
}

TEST_CASE("The design evaluations of every kernel this machine runs agree with the SSE2 scalar ones", "[design][kernel]") {
  // The lanes (evaluate_batch: designs in the SIMD lanes) and the gradients (Jets) on each
  // instruction set, against the SSE2 kernel's and the one-by-one evaluations: bit for bit (no
  // kernel contracts multiply-adds, a lane does what the double does, and AVX-512 solves a
  // duty's points in lanes where the narrower kernels solve them one by one).
  const test::KernelGuard guard;
  for (bool oc : {true, false}) {
    const DesignProblem p = make_problem(oc, {0, 1, 2, 3, 4, 5});
    const DutyEvaluator ev(p, Objective::loss);
    const int n = ev.n(), count = 37;  // whole packets of every width and a tail
    test::Rng r(4400 + oc);
    std::vector<double> x;
    for (int d = 0; d < count; ++d) {
      const std::vector<double> xd = random_point(r, p.space);
      x.insert(x.end(), xd.begin(), xd.end());
    }
    kernel::select(kernel::available().front());
    std::vector<Evaluation> one, grad;
    const std::vector<Evaluation> ref = ev.evaluate_batch(x.data(), count, 2);
    for (int d = 0; d < count; ++d) {
      one.push_back(ev.evaluate(&x[std::size_t(d * n)], false));
      grad.push_back(ev.evaluate(&x[std::size_t(d * n)], true));
    }
    const auto close = [](double a, double b, double tol) {
      return (std::isnan(a) && std::isnan(b)) || std::abs(a - b) <= tol * std::max(1.0, std::max(std::abs(a), std::abs(b)));
    };
    for (const std::string& isa : kernel::available()) {
      kernel::select(isa);
      const std::vector<Evaluation> lanes = ev.evaluate_batch(x.data(), count, 2);
      for (int d = 0; d < count; ++d) {
        INFO("kernel " << isa << (oc ? ", output" : ", input") << " coupled, design " << d);
        const Evaluation& a = lanes[std::size_t(d)];
        const Evaluation& b = ref[std::size_t(d)];
        REQUIRE(a.solved == b.solved);
        REQUIRE(b.solved == one[std::size_t(d)].solved);
        if (!b.solved) continue;
        CHECK(close(a.objective, b.objective, 0.0));
        CHECK(close(a.objective, one[std::size_t(d)].objective, 0.0));
        REQUIRE(a.g.size() == b.g.size());
        for (std::size_t j = 0; j < b.g.size(); ++j) CHECK(close(a.g[j], b.g[j], 0.0));
        const Evaluation j = ev.evaluate(&x[std::size_t(d * n)], true);
        const Evaluation& jr = grad[std::size_t(d)];
        REQUIRE(j.d_g.size() == jr.d_g.size());
        for (std::size_t i = 0; i < jr.d_objective.size(); ++i) CHECK(close(j.d_objective[i], jr.d_objective[i], 0.0));
        for (std::size_t i = 0; i < jr.d_g.size(); ++i) CHECK(close(j.d_g[i], jr.d_g[i], 0.0));
      }
    }
  }
}

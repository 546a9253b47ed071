// Design on a work cycle: the cycle evaluator's Jet gradients against central differences,
// its batch against single evaluations, an Ipopt solve of the shipped loader problem; and
// the problem concept's batch for the steady evaluator.
#include <catch2/catch.hpp>

#include <cmath>
#include <string>

#include "hmt/design/cycle_evaluator.hpp"
#include "hmt/design/optimise.hpp"
#include "hmt/io/design_problem.hpp"

using namespace hmt;

namespace {

io::DesignFile loader() { return io::load_design_problem(std::string(HMT_SOURCE_DIR) + "/problems/wheel_loader_cycle_design.toml"); }

// The middle of the bounds: an interior design.
std::vector<double> middle(const design::DesignSpace& s) {
  std::vector<double> x;
  for (int k : s.free) x.push_back(0.5 * (s.vars[k].lower + s.vars[k].upper));
  return x;
}

}  // namespace

TEST_CASE("Cycle objective and constraints: Jet gradients through the time steps match central differences", "[design][cycle]") {
  const io::DesignFile f = loader();
  const design::DesignProblem& p = f.problem;
  const design::CycleEvaluator ev(p, p.objective);
  const std::vector<double> x = middle(p.space);
  const design::Evaluation e = ev.evaluate(x.data(), true);
  REQUIRE(e.solved);
  const int n = ev.n();
  const std::size_t m = e.g.size();
  REQUIRE(e.d_objective.size() == std::size_t(n));
  REQUIRE(e.d_g.size() == m * std::size_t(n));
  const auto& info = ev.constraints();
  for (int i = 0; i < n; ++i) {
    const auto& v = p.space.vars[p.space.free[i]];
    const double h = 1e-4 * (v.upper - v.lower);
    std::vector<double> xp = x, xm = x;
    xp[i] += h;
    xm[i] -= h;
    const design::Evaluation ep = ev.evaluate(xp.data(), false), em = ev.evaluate(xm.data(), false);
    REQUIRE(ep.solved);
    REQUIRE(em.solved);
    const double fd = (ep.objective - em.objective) / (2 * h);
    INFO(v.name << ": Jet " << e.d_objective[i] << ", central difference " << fd);
    CHECK(std::abs(e.d_objective[i] - fd) <= 2e-3 * std::abs(fd) + 1e-6 * std::abs(e.objective) / h * 1e-4);
    for (std::size_t j = 0; j < m; ++j) {
      // A peak's derivative holds while the peak stays at one step: use the constraints whose
      // one-sided differences agree (the peak did not move to another step within ±h).
      const double fwd = (ep.g[j] - e.g[j]) / h, bwd = (e.g[j] - em.g[j]) / h, cd = (ep.g[j] - em.g[j]) / (2 * h);
      if (std::abs(fwd - bwd) > 0.02 * std::abs(cd) + 1e-9) continue;
      INFO(info[j].name << ": Jet " << e.d_g[j * std::size_t(n) + std::size_t(i)] << ", central difference " << cd);
      CHECK(std::abs(e.d_g[j * std::size_t(n) + std::size_t(i)] - cd) <= 5e-3 * std::abs(cd) + 1e-7);
    }
  }
  // The smooth figures: the RMS speed error constraint is always comparable.
  CHECK(info.front().name == "speed_error_rms");
}

TEST_CASE("Cycle evaluator: the batch equals single evaluations and does not depend on threads", "[design][cycle][batch]") {
  const io::DesignFile f = loader();
  const design::CycleEvaluator ev(f.problem, f.problem.objective);
  const int n = ev.n(), count = 10;
  std::vector<double> xs;
  const design::DesignSpace& s = f.problem.space;
  for (int d = 0; d < count; ++d)
    for (int i = 0; i < n; ++i) {
      const auto& v = s.vars[s.free[i]];
      xs.push_back(v.lower + (v.upper - v.lower) * (0.1 + 0.08 * d + 0.01 * i));
    }
  const std::vector<design::Evaluation> b1 = ev.evaluate_batch(xs.data(), count, 1), b2 = ev.evaluate_batch(xs.data(), count, 2);
  for (int d = 0; d < count; ++d) {
    INFO("design " << d);
    const design::Evaluation one = ev.evaluate(xs.data() + d * n, false);
    REQUIRE(b1[d].solved == one.solved);
    if (!one.solved) continue;
    CHECK(std::abs(b1[d].objective - one.objective) <= 0.0);
    REQUIRE(b1[d].g.size() == one.g.size());
    for (std::size_t j = 0; j < one.g.size(); ++j) CHECK(std::abs(b1[d].g[j] - one.g[j]) <= 0.0);
    CHECK(b2[d].objective == b1[d].objective);
  }
}

TEST_CASE("The shipped loader cycle design solves with Ipopt: feasible, below the base design's loss", "[design][cycle][problems]") {
  const io::DesignFile f = loader();
  const design::CycleEvaluator ev(f.problem, f.problem.objective);
  design::SolverSpec spec;
  const design::RunResult r = design::optimise(ev, f.problem.space, spec);
  INFO(r.solver_status << " " << r.error);
  REQUIRE(r.is_success());
  const design::Evaluation base = ev.evaluate(f.problem.space.base_point().data(), false);
  REQUIRE(base.solved);
  CHECK(r.eval.objective < base.objective);
  CHECK(r.eval.max_violation() <= design::kFeasibilityTolerance);
  CHECK(r.gradient_evaluations > 0);
}

TEST_CASE("Cycle design files: bad combinations are refused with the key named", "[design][cycle][errors]") {
  const std::string text = io::read_text_file(std::string(HMT_SOURCE_DIR) + "/problems/wheel_loader_cycle_design.toml", "problem");
  const std::string path = std::string(HMT_SOURCE_DIR) + "/problems/x.toml";
  const auto refused = [&](const std::string& from, const std::string& to, const std::string& says) {
    std::string t = text;
    const auto at = t.find(from);
    REQUIRE(at != std::string::npos);
    t.replace(at, from.size(), to);
    INFO(to);
    CHECK_THROWS_WITH(io::parse_design_problem(t, path), Catch::Contains(says));
  };
  refused("[objective]\nminimise = \"cycle_loss\"", "[objective]\nminimise = \"fuel\"", "fuel map");
  refused("[objective]\nminimise = \"cycle_loss\"", "[objective]\nminimise = \"loss\"", "minimise");
  refused("speed_error_rms_kmh = 0.5", "top_speed_kmh = 20", "top_speed_kmh");
  refused("[design]\n", "[design]\nfinal_drive = { min = 30, max = 40 }\n", "final_drive");
  refused("[solver]", "[duty]\npoints = [ { v_kmh = 5, F_kN = 35, weight = 1 } ]\n[solver]", "duty");
}

TEST_CASE("Duty evaluator: the batch of the problem concept equals single evaluations on any thread count", "[design][batch]") {
  const io::DesignFile f = io::load_design_problem(std::string(HMT_SOURCE_DIR) + "/problems/wheel_loader_design.toml");
  const design::DutyEvaluator ev(f.problem, f.problem.objective);
  CHECK(ev.thread_safety() == design::ThreadSafety::constant);
  CHECK(ev.figure_names().size() == 3);
  const int n = ev.n(), count = 12;
  std::vector<double> xs;
  const design::DesignSpace& s = f.problem.space;
  for (int d = 0; d < count; ++d)
    for (int i = 0; i < n; ++i) {
      const auto& v = s.vars[s.free[i]];
      xs.push_back(v.lower + (v.upper - v.lower) * (0.2 + 0.05 * d + 0.02 * i));
    }
  const auto b1 = ev.evaluate_batch(xs.data(), count, 1), b2 = ev.evaluate_batch(xs.data(), count, 2);
  for (int d = 0; d < count; ++d) {
    const design::Evaluation one = ev.evaluate(xs.data() + d * n, false);
    CHECK(b1[d].solved == one.solved);
    CHECK(b2[d].solved == one.solved);
    if (one.solved) {
      // Solved in lanes, one design a lane: to round-off, and the same on any thread count.
      CHECK(std::abs(b1[d].objective - one.objective) <= 1e-12 * std::abs(one.objective));
      CHECK(b2[d].objective == b1[d].objective);
      CHECK(b1[d].figures.size() == 3);
    }
  }
}

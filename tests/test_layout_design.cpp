// Layout design (layout_design.hpp): the integer search against a brute force written here
// from the MathWorks layout's own formulas, and gradients through the range analysis and the
// shift constraints against central differences.
#include <catch2/catch.hpp>

#include <cmath>
#include <condition_variable>
#include <limits>
#include <mutex>
#include <thread>

#include "hmt/design/layout_design.hpp"
#include "hmt/io/design_problem.hpp"
#include "hmt/units.hpp"

using namespace hmt;

namespace {

io::DesignFile mathworks() { return io::load_design_problem(std::string(HMT_SOURCE_DIR) + "/problems/mathworks_cvt_design.toml"); }

// The MathWorks layout with its four suns on lower…upper (multiples of 3).
design::LayoutDesignProblem mathworks_lattice(double lower, double upper) {
  io::DesignFile f = mathworks();
  REQUIRE(f.layout);
  design::LayoutDesignProblem p = *f.layout;
  for (auto& v : p.vars)
    if (v.integer) {
      v.var.lower = lower;
      v.var.upper = upper;
    }
  return p;
}

design::SolverSpec slsqp() {
  design::SolverSpec spec;
  spec.solver = design::SolverChoice::parse("nlopt:LD_SLSQP");
  return spec;
}

// The MathWorks objective for suns z[4] and motor/sun-1 ratio k, by hand: with the engine at 1
// and sun 1 at s every output is affine in s (test_topology.cpp derives them); the points
// are range 1 at rest, the crossings of consecutive ranges, range 4 at the top target; the
// pump setting of a sun speed s is s·k/(D_1/D_2 · 67/44). The objective is quadratic in k
// (the ratios at the points do not depend on k, the settings are proportional to it), so
// the best k is closed form.
struct Hand {
  double objective, k;
};
Hand hand_optimum(const int z[4], const std::vector<double>& R_t, const std::vector<double>& e_t) {
  const double zr = 99, D12 = 110.0 / 85.0, g = 67.0 / 44.0;
  const auto out = [&](int range, double s) {
    const double c1 = (z[0] * s + zr) / (z[0] + zr), s2 = ((z[1] + zr) - zr * c1) / z[1], r3 = ((z[2] + zr) * c1 - z[2] * s2) / zr;
    switch (range) {
      case 0: return z[3] * r3 / (z[3] + zr);
      case 1: return z[3] * s2 / (z[3] + zr);
      case 2: return c1;
      default: return s2;
    }
  };
  const auto affine = [&](int range) {  // out = a·s + b
    const double b = out(range, 0.0);
    return std::pair<double, double>{out(range, 1.0) - b, b};
  };
  std::vector<double> s_pts, R_pts;
  const auto [a0, b0] = affine(0);
  s_pts.push_back(-b0 / a0);
  R_pts.push_back(0.0);
  for (int r = 0; r < 3; ++r) {
    const auto [a, b] = affine(r);
    const auto [c, d] = affine(r + 1);
    const double s = (d - b) / (a - c);
    s_pts.push_back(s);
    R_pts.push_back(a * s + b);
  }
  const auto [a3, b3] = affine(3);
  s_pts.push_back((R_t.back() - b3) / a3);
  R_pts.push_back(R_t.back());
  // ε_i = c_i·k with c_i = s_i/(D12·g): minimise Σ (c_i k − e_i)² on [0.1, 5].
  double num = 0, den = 0, fixed = 0;
  std::vector<double> c;
  for (std::size_t i = 0; i < s_pts.size(); ++i) {
    c.push_back(s_pts[i] / (D12 * g));
    num += c.back() * e_t[i];
    den += c.back() * c.back();
    fixed += (R_pts[i] - R_t[i]) * (R_pts[i] - R_t[i]);
  }
  const double k = std::clamp(num / den, 0.1, 5.0);
  double f = fixed;
  for (std::size_t i = 0; i < c.size(); ++i) f += (c[i] * k - e_t[i]) * (c[i] * k - e_t[i]);
  return {f, k};
}

}  // namespace

TEST_CASE("The integer search finds the brute-force optimum of the MathWorks problem on a small lattice", "[design][layout]") {
  // Suns 27…51 (multiples of 3), all four: 9^4 lattice points.
  const design::LayoutDesignProblem p = mathworks_lattice(27, 51);
  const design::SolverSpec spec = slsqp();
  const design::LayoutSearchResult res = design::layout_search(p, spec, 2);
  // Brute force: every assembling combination (z_ring − z_sun even: odd suns; (z + 99) % 3 = 0).
  double best = std::numeric_limits<double>::infinity(), best_k = 0;
  int best_z[4] = {0, 0, 0, 0}, combos = 0;
  int z[4];
  for (z[0] = 27; z[0] <= 51; z[0] += 3)
    for (z[1] = 27; z[1] <= 51; z[1] += 3)
      for (z[2] = 27; z[2] <= 51; z[2] += 3)
        for (z[3] = 27; z[3] <= 51; z[3] += 3) {
          bool ok = true;
          for (int i : z) ok = ok && (99 - i) % 2 == 0;
          if (!ok) continue;
          ++combos;
          const Hand h = hand_optimum(z, p.target_ratio, p.target_eps_1);
          if (h.objective < best) {
            best = h.objective;
            best_k = h.k;
            std::copy(z, z + 4, best_z);
          }
        }
  CHECK(res.combinations == combos);
  CHECK(res.skipped == 9 * 9 * 9 * 9 - combos);
  REQUIRE(res.best.x.size() == 5);
  CHECK_THAT(res.best.objective, Catch::Matchers::WithinRel(best, 1e-8));
  CHECK_THAT(res.best.x[0], Catch::Matchers::WithinRel(best_k, 1e-6));
  for (int i = 0; i < 4; ++i) CHECK(res.best.x[std::size_t(i + 1)] == best_z[i]);
  // The published optimum is inside this lattice and is the best.
  CHECK(best_z[0] == 39);
  CHECK(best_z[1] == 51);
  CHECK(best_z[2] == 27);
  CHECK(best_z[3] == 27);
  CHECK_THAT(best_k, Catch::Matchers::WithinAbs(1.4614, 5e-4));
  // The same result on one thread.
  const design::LayoutSearchResult one = design::layout_search(p, spec, 1);
  CHECK(one.best.x == res.best.x);
  CHECK(one.best.objective == res.best.objective);
}

namespace {
// WorkShare::allgather among `n` threads standing in for MPI ranks: each waits for all and
// gets every message in rank order.
class Rendezvous {
 public:
  explicit Rendezvous(int n) : got_(std::size_t(n)) {}
  std::vector<std::string> allgather(int rank, const std::string& mine) {
    std::unique_lock<std::mutex> l(m_);
    got_[std::size_t(rank)] = mine;
    if (++arrived_ == int(got_.size())) cv_.notify_all();
    cv_.wait(l, [&] { return arrived_ == int(got_.size()); });
    return got_;
  }

 private:
  std::mutex m_;
  std::condition_variable cv_;
  std::vector<std::string> got_;
  int arrived_ = 0;
};
}  // namespace

TEST_CASE("The integer search shared over processes gives the result of one process", "[design][layout][mpi]") {
  const design::LayoutDesignProblem p = mathworks_lattice(27, 45);
  const design::SolverSpec spec = slsqp();
  const design::LayoutSearchResult one = design::layout_search(p, spec, 1);
  REQUIRE(one.combinations > 0);
  // Three "processes" (an odd count against the lattice's strides), two threads each.
  constexpr int kRanks = 3;
  Rendezvous meet(kRanks);
  std::vector<design::LayoutSearchResult> res(kRanks);
  std::vector<std::thread> ranks;
  for (int r = 0; r < kRanks; ++r)
    ranks.emplace_back([&, r] {
      design::SolverSpec s = spec;
      s.share = {r, kRanks, [&meet, r](const std::string& mine) { return meet.allgather(r, mine); }};
      res[std::size_t(r)] = design::layout_search(p, s, 2);
    });
  for (std::thread& t : ranks) t.join();
  for (const design::LayoutSearchResult& x : res) {
    CHECK(x.combinations == one.combinations);
    CHECK(x.skipped == one.skipped);
    CHECK(x.evaluations == one.evaluations);
    CHECK(x.best.x == one.best.x);
    CHECK(x.best.objective == one.best.objective);  // bit for bit
    REQUIRE(x.top.size() == one.top.size());
    for (std::size_t k = 0; k < x.top.size(); ++k) {
      CHECK(x.top[k].x == one.top[k].x);
      CHECK(x.top[k].objective == one.top[k].objective);
    }
    CHECK(x.run.x == one.run.x);
    CHECK(x.guarantee == one.guarantee);
  }
}

TEST_CASE("Layout-design gradients through the range analysis and the shift constraints equal central differences", "[design][layout][jet]") {
  io::DesignFile f = mathworks();
  design::LayoutDesignProblem p = *f.layout;
  p.shifts_in_travel = true;
  p.top_speed = 34.0 * units::kmh;
  std::vector<double> start;
  for (const auto& v : p.vars) start.push_back(v.var.start);
  // Every variable continuous (the relaxation): the ratio and four tooth counts.
  const design::LayoutEvaluator ev(p, start, true);
  REQUIRE(ev.n() == 5);
  REQUIRE(ev.constraints().size() == 4);
  for (const std::vector<double>& x : {std::vector<double>{1.4614, 39, 51, 27, 27}, std::vector<double>{1.2, 42.5, 47.3, 30.2, 24.8},
                                       std::vector<double>{2.1, 33.0, 55.0, 21.5, 36.0}}) {
    const design::Evaluation e = ev.evaluate(x.data(), true);
    REQUIRE(e.solved);
    REQUIRE(e.d_objective.size() == 5);
    REQUIRE(e.d_g.size() == 4 * 5);
    for (int i = 0; i < 5; ++i) {
      const double h = 1e-6 * std::max(1.0, std::abs(x[std::size_t(i)]));
      std::vector<double> xp = x, xm = x;
      xp[std::size_t(i)] += h;
      xm[std::size_t(i)] -= h;
      const design::Evaluation a = ev.evaluate(xp.data(), false), b = ev.evaluate(xm.data(), false);
      INFO("x" << i << " at " << x[0] << ", " << x[1]);
      const double fd = (a.objective - b.objective) / (2 * h);
      CHECK(std::abs(e.d_objective[std::size_t(i)] - fd) <= 1e-6 * (std::abs(fd) + 1e-3));
      for (std::size_t j = 0; j < 4; ++j) {
        const double gd = (a.g[j] - b.g[j]) / (2 * h);
        CHECK(std::abs(e.d_g[j * 5 + std::size_t(i)] - gd) <= 1e-6 * (std::abs(gd) + 1e-3));
      }
    }
  }
}

// benchmarks/cycle: the work-cycle simulator's speed.
//   1. real-time factor of one design on one core, for each cycle problem given
//      (default: the SORT 1 bus and the wheel-loader cycle);
//   2. design-seconds per wall second for batches of 1, 8, 64 and 1024 designs around the
//      first problem's machine (displacements and the unit-side ratio varied, fixed seed),
//      on 1 and 2 threads;
//   3. the same cycles through CVODE (BDF) side by side: wall time, ratio, and how far each
//      run's energies are from CVODE at tight tolerance;
//   4. the convergence study that chooses the step: TR-BDF2 at steps 0.04 … 0.0025 s against
//      CVODE at rtol 1e-10, the error in the engine energy and the largest in any component
//      (relative to the engine energy), and the observed order;
//   5. a design problem on a work cycle (problems/wheel_loader_cycle_design.toml) solved by
//      Ipopt (exact Jet gradients through the time steps) and NLopt: wall time, evaluations.
//
//   cycle [--problems A.toml,B.toml] [--max-batch N] [--check]
//
// --check: the first problem only, batches up to 8, and exit non-zero unless every lane of
// the batch equals its single run (registered with CTest so the benchmark cannot rot).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "hmt/kernel.hpp"
#include "hmt/cvode_reference.hpp"
#include "hmt/cycle_batch.hpp"
#include "hmt/design/cycle_evaluator.hpp"
#include "hmt/design/optimise.hpp"
#include "hmt/io/cycle_problem.hpp"
#include "hmt/io/design_problem.hpp"

using namespace hmt;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// The best wall time of `reps` runs of the problem as its options say, and the last result.
double best_of(int reps, const io::CycleProblem& cp, SimulationResult<double>& r) {
  double best = 1e300;
  for (int k = 0; k < reps; ++k) {
    const auto t0 = Clock::now();
    r = simulate(cp.spec, cp.cycle, cp.options);
    best = std::min(best, seconds_since(t0));
  }
  return best;
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> r;
  std::stringstream in(s);
  for (std::string x; std::getline(in, x, ',');) r.push_back(x);
  return r;
}

// n designs around the machine: V_1, V_2 × U(0.85, 1.2), k_hm × U(0.95, 1.05); design 0 is the machine.
std::vector<PowertrainSpec<double>> designs_around(const PowertrainSpec<double>& m, std::size_t n, unsigned seed) {
  std::mt19937_64 g(seed);
  std::uniform_real_distribution<double> size(0.85, 1.2), ratio(0.95, 1.05);
  std::vector<PowertrainSpec<double>> d(n, m);
  for (std::size_t i = 1; i < n; ++i) {
    d[i].transmission.unit_1.displacement *= size(g);
    d[i].transmission.unit_2.displacement *= size(g);
    std::visit([&](auto& c) { c.k_hm *= ratio(g); }, d[i].transmission.circuit);
  }
  return d;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string dir = HMT_PROBLEMS_DIR;
  std::vector<std::string> problems = {dir + "/sort1_bus.toml", dir + "/wheel_loader_short_loading.toml"};
  std::size_t max_batch = 1024;
  bool check = false;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--problems") && i + 1 < argc) problems = split(argv[++i]);
    else if (!std::strcmp(argv[i], "--max-batch") && i + 1 < argc) max_batch = std::stoul(argv[++i]);
    else if (!std::strcmp(argv[i], "--check")) check = true;
    else {
      std::fprintf(stderr, "usage: cycle [--problems A.toml,B.toml] [--max-batch N] [--check]\n");
      return 2;
    }
  }
  if (check) {
    problems.resize(1);
    max_batch = std::min<std::size_t>(max_batch, 8);
  }
  problems.erase(std::remove_if(problems.begin(), problems.end(),
                                [](const std::string& p) {
                                  if (std::filesystem::exists(p)) return false;
                                  std::fprintf(stderr, "cycle: %s not found, skipped\n", p.c_str());
                                  return true;
                                }),
                 problems.end());
  if (problems.empty()) return 2;
  bool ok = true;

  std::printf("hmtkit cycle benchmark (TR-BDF2 at each problem's step; no time series)\n");
  std::printf("kernel: %s\n\n", hmt::kernel::describe().c_str());
  std::printf("1. one design, one core\n");
  std::printf("%-34s %9s %8s %9s %10s %12s %11s %10s\n", "problem", "cycle s", "step s", "steps", "wall s", "real time ×",
              "rhs/step", "jac/step");
  std::vector<io::CycleProblem> loaded;
  for (const std::string& p : problems) {
    io::CycleProblem cp = io::load_cycle_problem(p);
    cp.options.output_interval = 0.0;
    SimulationResult<double> r;
    const double best = best_of(check ? 1 : 3, cp, r);
    if (!r.ok()) {
      std::fprintf(stderr, "cycle: %s: %s\n", p.c_str(), r.message.c_str());
      ok = false;
    }
    const double steps = double(r.stats.steps);
    std::printf("%-34s %9.1f %8.4f %9.0f %10.4f %12.0f %11.2f %10.3f\n", cp.name.substr(0, 34).c_str(), r.totals.t_end,
                cp.options.integrator.step, steps, best, r.totals.t_end / best, double(r.stats.rhs) / steps,
                double(r.stats.jacobians) / steps);
    loaded.push_back(std::move(cp));
  }

  {
    // The quasi-static mode (quasi_static.hpp): one design on one core on each problem with a
    // trace, at the trace's own grid, and batches of designs around the first.
    std::printf("\n1q. quasi-static mode, one design, one core (the trace's grid; no time series)\n");
    std::printf("%-34s %9s %10s %12s %14s %12s\n", "problem", "cycle s", "intervals", "wall s", "real time ×", "ΔE_e vs dyn");
    for (const io::CycleProblem& cp0 : loaded) {
      if (!cp0.cycle.trace) continue;
      io::CycleProblem cp = cp0;
      cp.options.method = SimulationOptions::Method::quasi_static;
      cp.options.quasi_static_step = 0.0;
      SimulationResult<double> r;
      const double best = best_of(check ? 1 : 200, cp, r);
      const SimulationResult<double> d = simulate(cp0.spec, cp0.cycle, cp0.options);
      std::printf("%-34s %9.1f %10lld %12.6f %14.3g %+11.2f%%\n", cp.name.substr(0, 34).c_str(), r.totals.t_end,
                  (long long)r.stats.steps, best, r.totals.t_end / best,
                  100.0 * (r.totals.E[energy::engine] / d.totals.E[energy::engine] - 1.0));
      if (!r.ok()) ok = false;
    }
    const io::CycleProblem& b = loaded.front();
    if (b.cycle.trace) {
      std::printf("\n2q. quasi-static batches of designs around '%s'\n", b.name.c_str());
      std::printf("%8s %8s %10s %18s\n", "designs", "threads", "wall s", "design-s per s");
      SimulationOptions o = b.options;
      o.method = SimulationOptions::Method::quasi_static;
      o.quasi_static_step = 0.0;
      o.output_interval = 0.0;
      for (std::size_t n : {std::size_t(64), std::size_t(1024)}) {
        if (n > max_batch) continue;
        const std::vector<PowertrainSpec<double>> ds = designs_around(b.spec, n, 11);
        for (int threads : {1, 2}) {
          CycleBatchOptions bo;
          bo.threads = threads;
          const auto t0 = Clock::now();
          const auto rs = simulate_batch(ds, b.cycle, o, bo);
          const double wall = seconds_since(t0);
          std::printf("%8zu %8d %10.4f %18.3g\n", n, threads, wall, double(n) * b.cycle.t_end / wall);
          for (const auto& r : rs)
            if (!r.ok()) ok = false;
        }
      }
    }
  }

  const io::CycleProblem& base = loaded.front();
  std::printf("\n2. batches of designs around '%s' (%.0f s cycle)\n", base.name.c_str(), base.cycle.t_end);
  std::printf("%8s %8s %10s %18s %10s\n", "designs", "threads", "wall s", "design-s per s", "failed");
  const std::vector<PowertrainSpec<double>> all = designs_around(base.spec, max_batch, 7);
  std::vector<SimulationResult<double>> single;
  if (check)
    for (const auto& d : all) single.push_back(simulate(d, base.cycle, base.options));
  for (std::size_t n : {std::size_t(1), std::size_t(8), std::size_t(64), std::size_t(1024)}) {
    if (n > max_batch) break;
    const std::vector<PowertrainSpec<double>> batch(all.begin(), all.begin() + std::ptrdiff_t(n));
    for (int threads : {1, 2}) {
      CycleBatchOptions b;
      b.threads = threads;
      const auto t0 = Clock::now();
      const std::vector<SimulationResult<double>> r = simulate_batch(batch, base.cycle, base.options, b);
      const double wall = seconds_since(t0);
      int failed = 0;
      double seconds = 0;
      for (std::size_t i = 0; i < n; ++i) {
        seconds += r[i].totals.t_end;
        if (!r[i].ok()) ++failed;
        if (check) {
          const double a = r[i].totals.E[energy::engine], s = single[i].totals.E[energy::engine];
          if (r[i].status != single[i].status || !(std::abs(a - s) <= 1e-9 * std::abs(s))) {
            std::fprintf(stderr, "cycle: design %zu of %zu: batch E_engine %.12g J, single %.12g J\n", i, n, a, s);
            ok = false;
          }
        }
      }
      std::printf("%8zu %8d %10.3f %18.0f %10d\n", n, threads, wall, seconds / wall, failed);
    }
  }
  // 3. CVODE side by side.
  std::printf("\n3. CVODE (BDF, dense Jacobian by differences) on the same cycles\n");
  std::printf("%-34s %-18s %10s %9s %10s %14s\n", "problem", "integrator", "wall s", "steps", "× TR-BDF2", "max |ΔE|/E_e");
  const auto max_diff = [](const CycleTotals<double>& a, const CycleTotals<double>& b) {
    double m = 0;
    for (int k = 0; k < kQuadratures; ++k)
      if (is_energy(k)) m = std::max(m, std::abs(a.E[k] - b.E[k]));
    return m / std::abs(b.E[energy::engine]);
  };
  for (const io::CycleProblem& cp : loaded) {
    ReferenceOptions tight;
    tight.rtol = tight.atol = 1e-10;
    auto t0 = Clock::now();
    const SimulationResult<double> ref = simulate_reference(cp.spec, cp.cycle, tight);
    const double w_ref = seconds_since(t0);
    if (!ref.ok()) {
      std::fprintf(stderr, "cycle: CVODE on %s: %s\n", cp.name.c_str(), ref.message.c_str());
      ok = false;
      continue;
    }
    t0 = Clock::now();
    const SimulationResult<double> prod = simulate(cp.spec, cp.cycle, cp.options);
    const double w_prod = seconds_since(t0);
    const std::string name = cp.name.substr(0, 34);
    std::printf("%-34s %-18s %10.4f %9lld %10.2f %14.2e\n", name.c_str(), "TR-BDF2", w_prod, (long long)prod.stats.steps, 1.0,
                max_diff(prod.totals, ref.totals));
    if (max_diff(prod.totals, ref.totals) > 1e-4) ok = false;
    for (double rtol : {1e-4, 1e-6, 1e-8}) {
      ReferenceOptions o;
      o.rtol = o.atol = rtol;
      t0 = Clock::now();
      const SimulationResult<double> r = simulate_reference(cp.spec, cp.cycle, o);
      const double w = seconds_since(t0);
      char label[32];
      std::snprintf(label, sizeof label, "CVODE rtol %.0e", rtol);
      std::printf("%-34s %-18s %10.4f %9lld %10.2f %14.2e\n", name.c_str(), label, w, (long long)r.stats.steps, w / w_prod,
                  r.ok() ? max_diff(r.totals, ref.totals) : NAN);
    }
    std::printf("%-34s %-18s %10.4f %9lld %10.2f %14s\n", name.c_str(), "CVODE rtol 1e-10", w_ref, (long long)ref.stats.steps,
                w_ref / w_prod, "(reference)");
    if (check) break;
  }

  // 4. Convergence study on each problem.
  for (const io::CycleProblem& cp : loaded) {
    if (check) break;
    ReferenceOptions tight;
    tight.rtol = tight.atol = 1e-10;
    const SimulationResult<double> ref = simulate_reference(cp.spec, cp.cycle, tight);
    std::printf("\n4. convergence of TR-BDF2 against CVODE rtol 1e-10 on '%s'\n", cp.name.c_str());
    std::printf("%8s %14s %8s %16s %12s\n", "step s", "|ΔE_e|/E_e", "order", "max |ΔE_k|/E_e", "real time ×");
    double last = NAN;
    for (double h : {0.04, 0.02, 0.01, 0.005, 0.0025}) {
      SimulationOptions o = cp.options;
      o.integrator.step = h;
      o.output_interval = 0.0;
      const auto t0 = Clock::now();
      const SimulationResult<double> r = simulate(cp.spec, cp.cycle, o);
      const double w = seconds_since(t0);
      const double e = std::abs(r.totals.E[energy::engine] - ref.totals.E[energy::engine]) / ref.totals.E[energy::engine];
      std::printf("%8.4f %14.2e %8.2f %16.2e %12.0f\n", h, e, std::isfinite(last) ? std::log2(last / e) : NAN,
                  max_diff(r.totals, ref.totals), r.totals.t_end / w);
      last = e;
    }
  }
  // 5. A cycle-objective design problem.
  {
    const io::DesignFile f = io::load_design_problem(dir + "/wheel_loader_cycle_design.toml");
    const design::CycleEvaluator ev(f.problem, f.problem.objective);
    const std::vector<double> x0 = f.problem.space.base_point();
    std::printf("\n5. '%s' (%d free variables, %.0f s cycle)\n", f.problem.name.c_str(), ev.n(), f.problem.cycle->cycle.t_end);
    const auto rate = [&](bool derivatives) {
      int k = 0;
      const auto t0 = Clock::now();
      while (seconds_since(t0) < (check ? 0.05 : 0.5)) {
        ev.evaluate(x0.data(), derivatives);
        ++k;
      }
      return k / seconds_since(t0);
    };
    std::printf("   evaluations per second: %.1f (double), %.1f (with Jet gradients)\n", rate(false), rate(true));
    std::printf("%-20s %-16s %14s %14s %8s %8s %9s\n", "solver", "status", "objective kJ", "base kJ", "evals", "grads", "wall s");
    const design::Evaluation base = ev.evaluate(x0.data(), false);
    for (const char* s : {"ipopt", "nlopt"}) {
      if (check && std::string(s) == "nlopt") break;
      design::SolverSpec spec;
      spec.solver = design::SolverChoice::parse(s);
      const design::RunResult r = design::optimise(ev, f.problem.space, spec);
      std::printf("%-20s %-16s %14.3f %14.3f %8d %8d %9.3f\n", r.solver.c_str(), design::to_string(r.status), r.eval.objective,
                  base.objective, r.evaluations, r.gradient_evaluations, r.wall_s);
      if (!r.is_success()) ok = false;
    }
  }
  return ok ? 0 : 1;
}

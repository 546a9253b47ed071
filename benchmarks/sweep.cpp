// benchmarks/sweep: designs per second of a sweep's evaluation (what `hmt sweep` runs: Sobol'
// points of a design problem's free variables through its evaluator's batch, exact model) on
// 1 and 2 threads, and the scaling efficiency, for shipped design problems of each kind; beside
// them the scalar loop (evaluate() design by design on one thread), so that the lanes' gain shows.
//
//   sweep [--designs N] [--check]      --check: few designs; non-zero exit unless 1 and 2 threads
//                                      agree and the batch equals the scalar loop to 1e-9
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "hmt/kernel.hpp"
#include "hmt/design/sampling.hpp"
#include "hmt/io/design_problem.hpp"

using namespace hmt;
using Clock = std::chrono::steady_clock;

int main(int argc, char** argv) {
  long n = 20000;
  bool check = false;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--designs") && i + 1 < argc) n = std::stol(argv[++i]);
    else if (!std::strcmp(argv[i], "--check")) check = true;
    else {
      std::fprintf(stderr, "usage: sweep [--designs N] [--check]\n");
      return 2;
    }
  }
  if (check) n = 64;
  bool ok = true;
  std::printf("hmtkit sweep benchmark: %ld Sobol' designs per problem, exact model\n", n);
  std::printf("kernel: %s\n\n", hmt::kernel::describe().c_str());
  std::printf("%-40s %4s %8s %14s %14s %14s %10s\n", "problem", "free", "feasible", "scalar /s", "1 thread /s", "2 threads /s",
              "scaling");
  for (const char* name : {"thesis_output_coupled_design", "tractor_output_coupled_design", "city_bus_design", "tractor_two_range_design"}) {
    const io::DesignFile f = io::load_design_problem(std::string(HMT_PROBLEMS_DIR) + "/" + name + ".toml");
    const io::ExactEvaluator exact = io::exact_evaluator(f);
    const design::Evaluator* ev = exact.evaluator.get();
    const design::FreeVariables& vars = exact.variables;
    const int d = vars.n_free();
    const design::SamplePlan plan(design::SampleMethod::sobol, d, n, 1);
    std::vector<double> x(std::size_t(n) * std::size_t(d)), z(static_cast<std::size_t>(d));
    for (long i = 0; i < n; ++i) {
      plan.point(i, z.data());
      const std::vector<double> xi = vars.from_unit(z);
      std::copy(xi.begin(), xi.end(), x.begin() + std::ptrdiff_t(i * d));
    }
    double rate[2];
    std::vector<design::Evaluation> e[2];
    for (int t = 0; t < 2; ++t) {
      const auto t0 = Clock::now();
      e[t] = ev->evaluate_batch(x.data(), int(n), t + 1);
      rate[t] = double(n) / std::chrono::duration<double>(Clock::now() - t0).count();
    }
    // The scalar loop, on a share of the designs where it is slow (cycle designs).
    const long ns = f.problem.cycle ? std::min(n, 64L) : n;
    std::vector<design::Evaluation> es(static_cast<std::size_t>(ns));
    const auto t0 = Clock::now();
    for (long i = 0; i < ns; ++i) es[std::size_t(i)] = ev->evaluate(x.data() + i * d, false);
    const double scalar = double(ns) / std::chrono::duration<double>(Clock::now() - t0).count();
    int feasible = 0;
    for (long i = 0; i < n; ++i) {
      const design::Evaluation &a = e[0][std::size_t(i)], &b = e[1][std::size_t(i)];
      feasible += a.solved && a.max_violation() <= design::kFeasibilityTolerance;
      if (a.solved != b.solved || (a.solved && !(a.objective == b.objective))) ok = false;
      if (i < ns) {
        const design::Evaluation& c = es[std::size_t(i)];
        if (c.solved != a.solved || (a.solved && !(std::abs(a.objective - c.objective) <= 1e-9 * std::max(1.0, std::abs(c.objective)))))
          ok = false;
      }
    }
    std::printf("%-40s %4d %8d %14.4g %14.4g %14.4g %10.2f\n", name, d, feasible, scalar, rate[0], rate[1], rate[1] / rate[0] / 2.0);
  }
  if (!ok) std::fprintf(stderr, "sweep: 1 and 2 threads, or the batch and the scalar loop, disagree\n");
  return ok ? 0 : 1;
}

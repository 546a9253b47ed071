// benchmarks/cycle: the work-cycle simulator's speed.
//   1. real-time factor of one design on one core, for each cycle problem given
//      (default: the SORT 1 bus and the wheel-loader cycle);
//   2. design-seconds per wall second for batches of 1, 8, 64 and 1024 designs around the
//      first problem's machine (displacements and the unit-side ratio varied, fixed seed),
//      on 1 and 2 threads;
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

#include "hmt/cycle_batch.hpp"
#include "hmt/io/cycle_problem.hpp"

using namespace hmt;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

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

  std::printf("hmtkit cycle benchmark (TR-BDF2 at each problem's step; no time series)\n\n");
  std::printf("1. one design, one core\n");
  std::printf("%-34s %9s %8s %9s %10s %12s %11s %10s\n", "problem", "cycle s", "step s", "steps", "wall s", "real time ×",
              "rhs/step", "jac/step");
  std::vector<io::CycleProblem> loaded;
  for (const std::string& p : problems) {
    io::CycleProblem cp = io::load_cycle_problem(p);
    cp.options.output_interval = 0.0;
    const int reps = check ? 1 : 3;
    double best = 1e300;
    SimulationResult<double> r;
    for (int k = 0; k < reps; ++k) {
      const auto t0 = Clock::now();
      r = simulate(cp.spec, cp.cycle, cp.options);
      best = std::min(best, seconds_since(t0));
    }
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
  return ok ? 0 : 1;
}

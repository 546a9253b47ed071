// benchmarks/optimise: every shipped design problem (problems/*_design.toml) with each
// solver — objective, status, evaluations, wall time and its part in the model — and the rate of whole-duty
// objective evaluations (double, and with Jet gradients).
//
//   optimise [--problems DIR] [--check] [--solver NAME] [--rates | --no-rates]
//     --check: one problem, two solvers; non-zero exit on failure
//     --solver: that solver only (e.g. ipopt)
//     --rates: the evaluation rates only (no solver runs); --no-rates: the solver runs only
// The rates are the best of five alternating windows of value and gradient evaluations, so
// that a slow phase of a shared machine does not fall on one of the two only.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <string>
#include <vector>

#include "hmt/kernel.hpp"
#include "hmt/design/optimise.hpp"
#include "hmt/io/design_problem.hpp"

using namespace hmt;
using Clock = std::chrono::steady_clock;

namespace {
int run(int argc, char** argv) {
  std::string dir = HMT_PROBLEMS_DIR;
  bool check = false, rates_only = false, no_rates = false;
  std::string only;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--problems") && i + 1 < argc) dir = argv[++i];
    else if (!std::strcmp(argv[i], "--check")) check = true;
    else if (!std::strcmp(argv[i], "--rates")) rates_only = true;
    else if (!std::strcmp(argv[i], "--no-rates")) no_rates = true;
    else if (!std::strcmp(argv[i], "--solver") && i + 1 < argc) only = argv[++i];
    else {
      std::fprintf(stderr, "usage: optimise [--problems DIR] [--check] [--solver NAME] [--rates | --no-rates]\n");
      return 2;
    }
  }
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    const std::string n = e.path().filename().string();
    if (n.size() > 12 && n.substr(n.size() - 12) == "_design.toml") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  if (check) files.resize(std::min<std::size_t>(files.size(), 1));
  const std::vector<std::string> solvers =
      rates_only      ? std::vector<std::string>{}
      : !only.empty() ? std::vector<std::string>{only}
      : check         ? std::vector<std::string>{"ipopt", "nlopt"}
            : std::vector<std::string>{"ipopt", "nlopt", "nlopt:LD_SLSQP", "nlopt:LD_MMA", "nlopt:LN_COBYLA", "nlopt:LN_BOBYQA", "nlopt:GN_ISRES"};
  std::printf("hmtkit optimise benchmark: each problem with its own starts and seed; wall time of the whole run\n");
  std::printf("kernel: %s\n", hmt::kernel::describe().c_str());
  std::printf("(model s: of the wall time, inside the model; the rest is the solver's own work.\n"
              " tooth-count problems: relaxation plus six tooth pairs; evaluations and model time are the winning pair's run's)\n\n");
  std::printf("%-36s %-18s %-16s %12s %8s %8s %9s %9s\n", "problem", "solver", "status", "objective", "evals", "grads", "wall s",
              "model s");
  bool ok = true;
  struct Rate {
    std::string name;
    int points;
    double per_s, per_s_grad;
  };
  std::vector<Rate> rates;
  for (const auto& f : files) {
    const io::DesignFile file = io::load_design_problem(f.string());
    const design::DesignProblem& p = file.problem;
    if (p.cycle || file.layout) continue;  // designs on a work cycle: benchmarks/cycle; layouts: benchmarks/topology
    const design::DutyEvaluator ev(p, p.objective);
    for (const std::string& s : solvers) {
      design::SolverSpec spec;
      spec.solver = design::SolverChoice::parse(s);
      spec.starts = file.solver.starts;
      spec.seed = file.solver.seed;
      // A planetary by integer teeth: the relaxation, then the nearest tooth pairs (as hmt optimise).
      const auto t0 = Clock::now();
      design::RunResult r;
      if (p.space.planetary && p.space.planetary->integer) {
        r = design::optimise_teeth(p, spec).best;
        r.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
      } else {
        r = design::optimise(ev, p.space, spec);
      }
      std::printf("%-36s %-18s %-16s %12.6g %8d %8d %9.3f %9.3f\n", f.stem().string().c_str(), s.c_str(), design::to_string(r.status),
                  r.eval.objective, r.evaluations, r.gradient_evaluations, r.wall_s, r.evaluator_s);
      if ((s == "ipopt" || s == "nlopt") && !r.is_success()) ok = false;
    }
    if (no_rates) continue;
    // Evaluation rates at the start design: the best of alternating windows.
    const std::vector<double> x = p.space.start();
    const double window = check ? 0.02 : 0.08;
    const auto rate = [&](bool derivatives) {
      int k = 0;
      const auto t0 = Clock::now();
      double dt = 0;
      do {
        ev.evaluate(x.data(), derivatives);
        ++k;
      } while ((dt = std::chrono::duration<double>(Clock::now() - t0).count()) < window);
      return k / dt;
    };
    double per_s = 0, per_s_grad = 0;
    for (int rep = 0; rep < 5; ++rep) {
      per_s = std::max(per_s, rate(false));
      per_s_grad = std::max(per_s_grad, rate(true));
    }
    rates.push_back({f.stem().string(), int(p.duty.size() + p.req.points.size()), per_s, per_s_grad});
  }
  std::printf("\n%-36s %7s %16s %22s %16s\n", "whole-duty evaluations", "points", "objective /s", "with gradients /s",
              "gradient cost");
  for (const auto& r : rates)
    std::printf("%-36s %7d %16.0f %22.0f %14.2f x\n", r.name.c_str(), r.points, r.per_s, r.per_s_grad, r.per_s / r.per_s_grad);
  return ok ? 0 : 1;
}
}  // namespace

// A problem that does not load (or a solver that throws) ends the benchmark with its message.
int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "optimise: %s\n", e.what());
    return 2;
  }
}

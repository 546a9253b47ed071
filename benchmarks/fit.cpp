// benchmarks/fit: time of fitting a 2000-point map for each loss model
// (synthetic four-quadrant map of the published 107 cm³/rev Pourmovahed unit with
// a turbulent term and Gaussian noise, fixed seed). Prints wall time, Ceres
// iterations, final cost and the RMS total-efficiency error per model.
//
//   fit [--points N] [--check]     --check: exit non-zero unless every fit succeeded
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "hmt/kernel.hpp"
#include "hmt/fitting/fit.hpp"
#include "hmt/hydrostatic_unit.hpp"
#include "hmt/units.hpp"

using namespace hmt;
using namespace hmt::fitting;

int main(int argc, char** argv) {
  int n = 2000;
  bool check = false;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--points") && i + 1 < argc) n = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--check")) check = true;
    else {
      std::fprintf(stderr, "usage: fit [--points N] [--check]\n");
      return 2;
    }
  }
  if (check) n = 200;
  const Fluid<double> fluid{0.02784, 870.0, 1.7e9};
  const double D = 107 * units::cm3_per_rev;
  const Pourmovahed<double> truth{4.26e-9, 5e-5, 23.5e3, 53.7e-3, 53.6};
  const auto b = bind(truth, D, fluid);
  std::mt19937_64 g(7);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> noise(0, 1);
  EfficiencyMap map;
  map.path = "synthetic";
  for (int i = 0; i < n; ++i) {
    const double w = (2 * u(g) - 1) * 3000 * units::rpm, dp = (2 * u(g) - 1) * 400 * units::bar, eps = 0.2 + 0.8 * u(g);
    const UnitState<double> s = unit_state<UnitRole::primary>(b, D, eps, w, dp);
    map.rows.push_back({i + 2, w, dp, eps, s.Q + 0.1 * units::lpm * noise(g), s.M + 0.3 * noise(g), eps * w * dp > 0});
  }
  std::printf("hmtkit fit benchmark: %d-point synthetic four-quadrant map (Pourmovahed truth, noise 0.1 L/min, 0.3 N·m)\n", n);
  std::printf("kernel: %s\n", hmt::kernel::describe().c_str());
  std::printf("fit s: one fit (3 starts, 2 passes, covariance); +CV s: the same with 5-fold cross-validation\n\n");
  std::printf("%-18s %6s %9s %9s %8s %12s %12s %12s\n", "model", "coeffs", "fit s", "+CV s", "iters", "final cost",
              "rmse eta_t", "cv eta_t");
  bool ok = true;
  struct Case {
    ModelKind kind;
    int order;
  };
  std::vector<Case> cases;
  for (ModelKind k : all_models())
    if (k != ModelKind::polynomial) cases.push_back({k, 0});
  for (int order : {2, 3, 4}) cases.push_back({ModelKind::polynomial, order});
  for (const Case& c : cases) {
    FitOptions o;
    o.order = c.order ? c.order : 3;
    const std::string name = c.order ? std::string(model_name(c.kind)) + " " + std::to_string(c.order) : model_name(c.kind);
    FitResult r, rcv;
    double t_fit = 0, t_cv = 0;
    try {
      FitOptions no_cv = o;
      no_cv.folds = 0;
      auto t0 = std::chrono::steady_clock::now();
      r = fit(map, c.kind, D, fluid, no_cv);
      t_fit = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      t0 = std::chrono::steady_clock::now();
      rcv = fit(map, c.kind, D, fluid, o);
      t_cv = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    } catch (const std::exception& e) {
      std::printf("%-18s failed: %s\n", name.c_str(), e.what());
      ok = false;
      continue;
    }
    std::printf("%-18s %6zu %9.3f %9.3f %8d %12.4g %12.4g %12.4g\n", name.c_str(), r.coefficients.size(), t_fit, t_cv,
                r.iterations, r.final_cost, r.rmse.eta_total, rcv.cv_rmse.eta_total);
    ok = ok && std::isfinite(r.final_cost) && std::isfinite(r.rmse.eta_total);
  }
  return ok ? 0 : 1;
}

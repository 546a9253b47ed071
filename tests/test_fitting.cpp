// Loss-model fitting: recovery of known coefficients, the public A6VM map, bad rows.
// Ceres (and glog, whose CHECK Catch must override) before Catch.
#include <ceres/ceres.h>

#include <catch2/catch.hpp>

#include <ceres/jet.h>

#include <algorithm>
#include <filesystem>
#include <random>
#include <sstream>

#include "helpers.hpp"
#include "hmt/fitting/ceres_guard.hpp"
#include "hmt/batch.hpp"
#include "hmt/fitting/fit.hpp"
#include "hmt/hydrostatic_unit.hpp"
#include "hmt/units.hpp"

using namespace hmt;
using namespace hmt::fitting;
using Catch::Matchers::WithinRel;

namespace {

const Fluid<double> kFluid{0.02784, 870.0, 1.7e9};
const double kD = 107.0 * units::cm3_per_rev;

// A four-quadrant map generated from a loss model, optionally with Gaussian noise on Q and M.
EfficiencyMap synthetic_map(const LossModel<double>& m, double sigma_Q_lpm, double sigma_M, unsigned seed) {
  std::mt19937_64 g(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  EfficiencyMap map;
  map.path = "synthetic";
  int line = 2;
  for (double rpm : {300.0, 800.0, 1400.0, 2000.0, 2600.0})
    for (double bar : {20.0, 80.0, 160.0, 250.0, 350.0})
      for (double eps : {0.25, 0.6, 1.0})
        for (double sw : {1.0, -1.0})
          for (double sp : {1.0, -1.0}) {
            MapRow r{line++, sw * rpm * units::rpm, sp * bar * units::bar, eps, 0, 0, sw * sp > 0};
            std::visit(
                [&](const auto& model) {
                  const auto b = bind(model, kD, kFluid);
                  const UnitState<double> u = unit_state<UnitRole::primary>(b, kD, r.eps, r.omega, r.dp);
                  r.Q = u.Q + sigma_Q_lpm * units::lpm * n(g);
                  r.M = u.M + sigma_M * n(g);
                },
                m);
            map.rows.push_back(r);
          }
  return map;
}

const Coefficient& coefficient(const FitResult& r, const std::string& name) {
  for (const auto& c : r.coefficients)
    if (c.name == name) return c;
  FAIL("no coefficient " << name);
  return r.coefficients.front();
}

std::string shared_map(const char* name) {
  return std::string(HMT_SHARED_DATA_DIR) + "/efficiency-maps/" + name;
}

}  // namespace

TEST_CASE("Noise-free maps are fitted back to near round-off", "[fitting]") {
  // The published 107 cm³/rev set, with a turbulent term added so that every coefficient is seen.
  const Pourmovahed<double> truth{4.26e-9, 5e-5, 23.5e3, 53.7e-3, 53.6};
  const FitResult r = fit(synthetic_map(truth, 0, 0, 1), ModelKind::pourmovahed, kD, kFluid);
  CHECK_THAT(coefficient(r, "C_s").value, WithinRel(truth.C_s, 1e-7));
  CHECK_THAT(coefficient(r, "C_st").value, WithinRel(truth.C_st, 1e-6));
  CHECK_THAT(coefficient(r, "C_v").value, WithinRel(truth.C_v, 1e-7));
  CHECK_THAT(coefficient(r, "C_f").value, WithinRel(truth.C_f, 1e-7));
  CHECK_THAT(coefficient(r, "C_h").value, WithinRel(truth.C_h, 1e-7));
  CHECK(r.rmse.eta_total < 1e-9);
  CHECK(r.cv_rmse.eta_total < 1e-9);

  const ConstantEfficiency<double> c{0.93, 0.91};
  const FitResult rc = fit(synthetic_map(c, 0, 0, 2), ModelKind::constant, kD, kFluid);
  CHECK_THAT(coefficient(rc, "eta_v").value, WithinRel(0.93, 1e-8));
  CHECK_THAT(coefficient(rc, "eta_hm").value, WithinRel(0.91, 1e-8));
}

TEST_CASE("Noisy maps: the true coefficients lie within 3 standard errors", "[fitting]") {
  const Pourmovahed<double> truth{4.26e-9, 5e-5, 23.5e3, 53.7e-3, 53.6};
  for (unsigned seed : {11u, 12u, 13u}) {
    const FitResult r = fit(synthetic_map(truth, 0.08, 0.3, seed), ModelKind::pourmovahed, kD, kFluid);
    const double t[] = {truth.C_s, truth.C_st, truth.C_v, truth.C_f, truth.C_h};
    for (int k = 0; k < 5; ++k) {
      const Coefficient& c = r.coefficients[k];
      INFO("seed " << seed << " " << c.name << " = " << c.value << " ± " << c.std_error << ", true " << t[k]);
      REQUIRE(std::isfinite(c.std_error));
      CHECK(c.std_error > 0);
      CHECK(std::abs(c.value - t[k]) <= 3 * c.std_error);
    }
    // The noise level comes back as the RMS error.
    CHECK_THAT(r.rmse.Q_lpm, WithinRel(0.08, 0.15));
    CHECK_THAT(r.rmse.M_Nm, WithinRel(0.3, 0.15));
  }
}

namespace {
// One instance of every loss model, with every term active.
std::vector<LossModel<double>> every_model() {
  Polynomial<double> poly = zero_polynomial<double>(3, kD);
  for (std::size_t t = 0; t < poly.flow.size(); ++t) poly.flow[t] = 0.8 / double(t + 1);
  for (std::size_t t = 0; t < poly.torque.size(); ++t) poly.torque[t] = 2.0 / double(t + 1);
  return {ConstantEfficiency<double>{0.93, 0.91},
          Pourmovahed<double>{4.26e-9, 5e-5, 23.5e3, 53.7e-3, 53.6},
          Schloesser<double>{4.26e-9, 5e-5, 23.5e3, 53.7e-3, 53.6},
          McCandlishDorey<double>{4.26e-9, 1.3, 23.5e3, 53.7e-3, 2.5},
          poly};
}

template <class T> UnitState<T> unit_of(const LossModel<double>& shape, const T* c, double eps, double w, double dp) {
  const Fluid<T> f{T(kFluid.viscosity), T(kFluid.density), T(kFluid.bulk_modulus)};
  const T D(kD);
  return std::visit(
      [&](const auto& m) { return unit_state<UnitRole::primary>(bind(m, D, f), D, T(eps), T(w), T(dp)); },
      with_values<T>(shape, c));
}
}  // namespace

TEST_CASE("Jet and double evaluations of every model agree, derivatives match differences", "[fitting][jet]") {
  using J = ceres::Jet<double, 1>;
  for (const LossModel<double>& m : every_model()) {
    const std::vector<double> x = coefficient_values(m);
    const auto names = coefficient_names(m);
    REQUIRE(names.size() == x.size());
    for (double dp : {2.5e7, -1.2e7, 0.0})
      for (std::size_t k = 0; k < x.size(); ++k) {
        std::vector<J> xj;
        for (std::size_t i = 0; i < x.size(); ++i) xj.push_back(i == k ? J(x[i], 0) : J(x[i]));  // d/dx_k
        const auto uj = unit_of<J>(m, xj.data(), 0.7, 150.0, dp);
        const auto ud = unit_of<double>(m, x.data(), 0.7, 150.0, dp);
        INFO("model " << model_name(m) << " dp " << dp << " coefficient " << names[k]);
        CHECK(uj.Q.a == Approx(ud.Q).epsilon(1e-15));
        CHECK(uj.M.a == Approx(ud.M).epsilon(1e-15));
        auto xp = x, xm = x;
        const double h = 1e-6 * std::abs(x[k]);
        xp[k] += h;
        xm[k] -= h;
        const double fq = (unit_of<double>(m, xp.data(), 0.7, 150.0, dp).Q - unit_of<double>(m, xm.data(), 0.7, 150.0, dp).Q) / (2 * h);
        const double fm = (unit_of<double>(m, xp.data(), 0.7, 150.0, dp).M - unit_of<double>(m, xm.data(), 0.7, 150.0, dp).M) / (2 * h);
        CHECK(std::abs(uj.Q.v[0] - fq) <= 1e-6 * std::max(std::abs(fq), 1e-12 / x[k]));
        CHECK(std::abs(uj.M.v[0] - fm) <= 1e-6 * std::max(std::abs(fm), 1e-9 / x[k]));
      }
  }
}

TEST_CASE("Every model is recovered from a noise-free map of itself", "[fitting]") {
  const std::pair<ModelKind, LossModel<double>> cases[] = {
      {ModelKind::wilson, Pourmovahed<double>{4.26e-9, 0, 23.5e3, 53.7e-3, 0}},
      {ModelKind::schloesser, Schloesser<double>{4.26e-9, 5e-5, 23.5e3, 53.7e-3, 53.6}},
      {ModelKind::mccandlish_dorey, McCandlishDorey<double>{4.26e-9, 1.3, 23.5e3, 53.7e-3, 2.5}},
  };
  for (const auto& [kind, truth] : cases) {
    const FitResult r = fit(synthetic_map(truth, 0, 0, 3), kind, kD, kFluid);
    INFO(model_name(kind));
    const std::vector<double> t = coefficient_values(truth), f = coefficient_values(r.loss);
    for (std::size_t k = 0; k < t.size(); ++k)
      if (t[k] != 0.0) CHECK_THAT(f[k], WithinRel(t[k], 1e-6));
      else CHECK(f[k] == 0.0);
    CHECK(r.rmse.eta_total < 1e-8);
  }
  // A positive second-order polynomial: fitted at order 2 it comes back exactly; at order 3
  // the map (three settings only) cannot tell e³ from 1, e, e², so only the fit is exact.
  Polynomial<double> truth = zero_polynomial<double>(2, kD);
  truth.flow = {1.2, 0.15, 0.4, 0.3};
  truth.torque = {3.0, 2.0, 1.0, 0.5, 0.2, 0.1, 0.3, 0.4, 0.05, 0.6};
  for (int order : {2, 3}) {
    FitOptions o;
    o.order = order;
    const FitResult r = fit(synthetic_map(truth, 0, 0, 4), ModelKind::polynomial, kD, kFluid, o);
    INFO("polynomial fitted at order " << order);
    const auto names = coefficient_names(ModelKind::polynomial, order);
    REQUIRE(r.coefficients.size() == names.size());
    const auto truth_names = coefficient_names(LossModel<double>(truth));
    const auto truth_values = coefficient_values(LossModel<double>(truth));
    for (const auto& c : r.coefficients) {
      if (order > 2) break;
      const auto it = std::find(truth_names.begin(), truth_names.end(), c.name);
      const double want = it == truth_names.end() ? 0.0 : truth_values[std::size_t(it - truth_names.begin())];
      INFO(c.name);
      CHECK(std::abs(c.value - want) <= 1e-7 * (1.0 + std::abs(want)));
    }
    CHECK(r.rmse.eta_total < 1e-8);
  }
}

TEST_CASE("The public A6VM four-quadrant map is fitted within the stated error", "[fitting][data]") {
  const std::string path = shared_map("a6vm28_4q_map.csv");
  if (!std::filesystem::exists(path)) {
    WARN("skipped: " << path << " not found (CI always has ../shared/data)");
    return;
  }
  EfficiencyMap map = read_efficiency_map(path, 28.1 * units::cm3_per_rev, UnitMode::automatic);
  CHECK(map.rows.size() == 1763);
  CHECK(map.rejected.empty());
  if (test::kSanitized) {  // every 4th row: the thresholds below hold with room on the subsample
    std::vector<MapRow> some;
    for (std::size_t i = 0; i < map.rows.size(); i += 4) some.push_back(map.rows[i]);
    map.rows = some;
  }
  // Measured (README): Pourmovahed η_total RMSE 0.0390, Wilson 0.0426, constant 0.197.
  // The thresholds are twice those.
  const FitResult p = fit(map, ModelKind::pourmovahed, 28.1 * units::cm3_per_rev, kFluid);
  CHECK(p.rmse.eta_total < 0.078);
  CHECK(p.rmse.Q_lpm < 0.39);
  CHECK(p.cv_rmse.eta_total < 0.078);
  const FitResult w = fit(map, ModelKind::wilson, 28.1 * units::cm3_per_rev, kFluid);
  CHECK(w.rmse.eta_total < 0.085);
  CHECK(p.rmse.eta_total <= w.rmse.eta_total);  // the extra terms can only help on the same data
  const FitResult c = fit(map, ModelKind::constant, 28.1 * units::cm3_per_rev, kFluid);
  CHECK(c.rmse.eta_total < 0.40);
  // Measured: Schlösser 0.0411, McCandlish–Dorey 0.0428, polynomial (order 3) 0.0555.
  CHECK(fit(map, ModelKind::schloesser, 28.1 * units::cm3_per_rev, kFluid).rmse.eta_total < 0.083);
  CHECK(fit(map, ModelKind::mccandlish_dorey, 28.1 * units::cm3_per_rev, kFluid).rmse.eta_total < 0.086);
  const FitResult poly = fit(map, ModelKind::polynomial, 28.1 * units::cm3_per_rev, kFluid);
  CHECK(poly.rmse.eta_total < 0.111);
  CHECK(poly.rmse.M_Nm < p.rmse.M_Nm);  // 30 terms fit the torque better than 5 ...
  // ... but the efficiencies only when they are what is fitted. Measured with efficiency
  // residuals: Pourmovahed 0.0314, polynomial 0.0234.
  FitOptions eff;
  eff.residuals = fitting::Residuals::efficiency;
  const FitResult pe = fit(map, ModelKind::pourmovahed, 28.1 * units::cm3_per_rev, kFluid, eff);
  CHECK(pe.rmse.eta_total < 0.063);
  CHECK(pe.rmse.eta_total < p.rmse.eta_total);
  const FitResult polye = fit(map, ModelKind::polynomial, 28.1 * units::cm3_per_rev, kFluid, eff);
  CHECK(polye.rmse.eta_total < 0.047);
  CHECK(polye.cv_rmse.eta_total < 0.047);
}

TEST_CASE("Map rows that are malformed or impossible are rejected with their line", "[fitting][errors]") {
  const double D = 28.1 * units::cm3_per_rev;
  const std::string text =
      "# comment\n"
      "speed_rpm,dp_bar,eps,eta_v,eta_hm\n"
      "1000,200,1,0.95,0.92\n"   // line 3: good
      "1000,200,1,1.2,0.92\n"    // line 4: η_v > 1
      "1000,200,1,nan,0.92\n"    // line 5: not finite
      "1000,200,1,0.95\n"        // line 6: short
      "1000,abc,1,0.95,0.9\n"    // line 7: not a number
      "-1000,200,1,0.95,0.92\n"  // line 8: motoring under --unit pump
      "1000,200,1.5,0.95,0.92\n" // line 9: eps out of range
      "1000,0,1,0.95,0.92\n";    // line 10: no pressure for an efficiency
  const EfficiencyMap m = parse_efficiency_map(text, "m.csv", D, UnitMode::pump);
  REQUIRE(m.rows.size() == 1);
  CHECK(m.rows[0].line == 3);
  CHECK_THAT(m.rows[0].Q, WithinRel(0.95 * D * 1000 * units::rpm, 1e-14));   // pump: Q = η_v·Q_i
  CHECK_THAT(m.rows[0].M, WithinRel(D * 200 * units::bar / 0.92, 1e-14));    // pump: M = M_i/η_hm
  REQUIRE(m.rejected.size() == 7);
  const int lines[] = {4, 5, 6, 7, 8, 9, 10};
  const char* words[] = {"eta_v = 1.2", "not finite", "4 cells", "not a number", "motoring", "eps = 1.5", "non-zero"};
  for (int i = 0; i < 7; ++i) {
    INFO(m.rejected[i].reason);
    CHECK(m.rejected[i].line == lines[i]);
    CHECK(m.rejected[i].reason.find(words[i]) != std::string::npos);
  }
  CHECK_THROWS_WITH(fit(m, ModelKind::wilson, D, kFluid), Catch::Contains("1 valid rows") && Catch::Contains("needs at least"));
  CHECK_THROWS_WITH(parse_efficiency_map("speed_rpm,dp_bar,eps,Q_lpm\n", "h.csv", D, UnitMode::pump),
                    Catch::Contains("h.csv:1") && Catch::Contains("either Q_lpm and M_Nm or eta_v and eta_hm"));
  CHECK_THROWS_WITH(parse_efficiency_map("speed_rpm,dp_bar,eps,Q_lpm,M_Nm,T_C\n", "h.csv", D, UnitMode::pump),
                    Catch::Contains("column 'T_C'"));
  CHECK_THROWS_WITH(parse_efficiency_map("# only a comment\n", "e.csv", D, UnitMode::pump), Catch::Contains("no header"));
}

TEST_CASE("Cells outside the physical ranges are rejected with their line", "[fitting][errors]") {
  const double D = 28.1 * units::cm3_per_rev;
  const std::string text =
      "speed_rpm,dp_bar,eps,Q_lpm,M_Nm\n"
      "1000,200,1,27,95\n"         // line 2: good
      "1e300,200,1,27,95\n"        // line 3: speed
      "1000,-9000,1,27,95\n"       // line 4: pressure
      "1000,200,1,1e9,95\n"        // line 5: flow
      "1000,200,1,27,-5e7\n"       // line 6: torque
      "1000,200,1,27,9\x1b[2J\n";  // line 7: a terminal escape in a cell: echoed escaped
  const EfficiencyMap m = parse_efficiency_map(text, "m.csv", D, UnitMode::automatic);
  REQUIRE(m.rows.size() == 1);
  REQUIRE(m.rejected.size() == 5);
  const char* words[] = {"speed_rpm = 1e300 outside the physical range [-60000, 60000]", "dp_bar = -9000 outside",
                         "Q_lpm = 1e9 outside", "M_Nm = -5e7 outside", "M_Nm = '9\\x1b[2J' is not a number"};
  for (int i = 0; i < 5; ++i) {
    INFO(m.rejected[i].reason);
    CHECK(m.rejected[i].line == i + 3);
    CHECK(m.rejected[i].reason.find(words[i]) != std::string::npos);
  }
}

TEST_CASE("Fit options are validated by fit(), and names select their enums", "[fitting][errors]") {
  const EfficiencyMap map = synthetic_map(Pourmovahed<double>{4.26e-9, 0, 23.5e3, 53.7e-3, 53.6}, 0, 0, 1);
  const auto bad = [&](auto change, const char* message) {
    FitOptions o;
    change(o);
    CHECK_THROWS_WITH(fit(map, ModelKind::wilson, kD, kFluid, o), message);
  };
  bad([](FitOptions& o) { o.folds = 1; }, "FitOptions.folds = 1: must be 0 (none) or 2 to 50");
  bad([](FitOptions& o) { o.robust_scale = 0; }, "FitOptions.robust_scale = 0: must be positive");
  bad([](FitOptions& o) { o.max_iterations = 0; }, "FitOptions.max_iterations = 0: must be 1 to 100000");
  bad([](FitOptions& o) { o.order = 7; }, "FitOptions.order = 7: must be 1 to 4");
  bad([](FitOptions& o) { o.robust = RobustLoss(9); }, "FitOptions.robust = 9: not a RobustLoss");
  CHECK_THROWS_WITH(fit(map, ModelKind::wilson, -kD, kFluid), Catch::StartsWith("fit: displacement D [m³/rad] = -"));
  CHECK_THROWS_WITH(robust_loss("Huber"), "FitOptions.robust = \"Huber\": one of \"none\", \"huber\", \"cauchy\"");
  CHECK_THROWS_WITH(residuals_kind("efficiencies"),
                    "FitOptions.residuals = \"efficiencies\": one of \"flow_torque\", \"efficiency\"");
  CHECK(robust_loss("cauchy") == RobustLoss::cauchy);
  CHECK(residuals_kind("efficiency") == Residuals::efficiency);
  CHECK(std::string(name_of(Residuals::flow_torque)) == "flow_torque");
  // The fit keeps Ceres' termination type.
  const FitResult r = fit(map, ModelKind::wilson, kD, kFluid);
  CHECK((r.termination_type == ceres::CONVERGENCE || r.termination_type == ceres::NO_CONVERGENCE));
}

namespace {
// (x − 3)² as an autodiff cost that throws at its k-th evaluation.
struct ThrowingSquare {
  int k;
  int* calls;
  int* after;
  template <class T> bool operator()(const T* x, T* r) const {
    ++*calls;
    if (*calls == k) throw std::runtime_error("cost threw at call " + std::to_string(k));
    if (*calls > k) ++*after;
    r[0] = x[0] - 3.0;
    return true;
  }
};
}  // namespace

TEST_CASE("A cost function that throws inside Ceres stops the solve; the exception surfaces after it", "[fitting][errors]") {
  for (int k : {1, 2, 4}) {
    int calls = 0, after = 0;
    double x = 10.0;
    CeresGuard guard;
    ceres::Problem problem;
    problem.AddResidualBlock(
        guard.wrap(new ceres::AutoDiffCostFunction<ThrowingSquare, 1, 1>(new ThrowingSquare{k, &calls, &after})), nullptr, &x);
    ceres::Solver::Options o;
    o.logging_type = ceres::SILENT;
    o.callbacks.push_back(guard.callback());
    ceres::Solver::Summary s;
    ceres::Solve(o, &problem, &s);
    INFO("k = " << k << ": " << s.message);
    CHECK(guard.caught());
    CHECK(after == 0);
    CHECK(s.termination_type != ceres::CONVERGENCE);
    CHECK_THROWS_WITH(guard.rethrow_if_caught(), "cost threw at call " + std::to_string(k));
  }
  // Without a throw the guard is invisible.
  int calls = 0, after = 0;
  double x = 10.0;
  CeresGuard guard;
  ceres::Problem problem;
  problem.AddResidualBlock(
      guard.wrap(new ceres::AutoDiffCostFunction<ThrowingSquare, 1, 1>(new ThrowingSquare{1000, &calls, &after})), nullptr, &x);
  ceres::Solver::Options o;
  o.callbacks.push_back(guard.callback());
  ceres::Solver::Summary s;
  ceres::Solve(o, &problem, &s);
  CHECK_FALSE(guard.caught());
  CHECK(x == Approx(3.0).epsilon(1e-6));
}

TEST_CASE("Ceres covariance runs in a process whose widest kernel has run", "[fitting][kernel]") {
  // The kernel modules are built for 32- and 64-byte registers but keep Eigen at the 16 bytes
  // Debian's Ceres is built for, and never call it: a fit with its covariance after the widest
  // kernel has run gives the same standard errors as before (a 64-byte Eigen crossing into
  // Ceres once ended in a double free).
  const test::KernelGuard guard;
  const Pourmovahed<double> truth{4.26e-9, 5e-5, 23.5e3, 53.7e-3, 53.6};
  const FitResult before = fit(synthetic_map(truth, 0.08, 0.3, 11), ModelKind::pourmovahed, kD, kFluid);
  kernel::select(kernel::available().back());
  test::Rng r(5);
  const Transmission<double> t = test::random_transmission(r, true, test::LossKind::pourmovahed, true);
  InverseBatch in;
  in.omega_e = Eigen::ArrayXd::Constant(1000, 2000 * units::rpm);
  in.omega_o = Eigen::ArrayXd::LinSpaced(1000, 5.0, 180.0);
  in.target = Eigen::ArrayXd::LinSpaced(1000, 900.0, 150.0);
  PointTable out;
  evaluate(t, in, out);
  CHECK((out.status == 0.0).count() > 500);
  const FitResult after = fit(synthetic_map(truth, 0.08, 0.3, 11), ModelKind::pourmovahed, kD, kFluid);
  REQUIRE(after.coefficients.size() == before.coefficients.size());
  for (std::size_t k = 0; k < before.coefficients.size(); ++k) {
    INFO(before.coefficients[k].name);
    CHECK(after.coefficients[k].value == before.coefficients[k].value);
    CHECK(std::isfinite(after.coefficients[k].std_error));
    CHECK(after.coefficients[k].std_error == before.coefficients[k].std_error);
  }
}

#include "hmt/fitting/fit.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <stdexcept>

#include <ceres/ceres.h>
#include <fmt/format.h>

#include "hmt/fitting/ceres_guard.hpp"

#include "hmt/hydrostatic_unit.hpp"
#include "hmt/units.hpp"

namespace hmt::fitting {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct Scales {
  double Q, M;
};

Scales full_scale(const std::vector<MapRow>& rows, double D) {
  double w = 0, p = 0;
  for (const MapRow& r : rows) {
    w = std::max(w, std::abs(r.eps * r.omega));
    p = std::max(p, std::abs(r.eps * r.dp));
  }
  return {std::max(D * w, 1e-12), std::max(D * p, 1e-12)};
}

bool constant_setting(const std::vector<MapRow>& rows) {
  if (rows.empty()) return false;
  for (const MapRow& r : rows)
    if (std::abs(std::abs(r.eps) - std::abs(rows.front().eps)) > 1e-12) return false;
  return true;
}

// What the solver needs of a model: the shape (kind, polynomial order, size), the
// searched coefficients with their typical magnitudes (c = scale·θ), bounds on θ,
// the first start, and coefficients the data cannot identify (held at 0).
struct ModelInfo {
  ModelKind kind;
  LossModel<double> shape;
  std::vector<std::string> names;
  std::vector<double> scales, lower, upper, start;
  std::vector<int> fixed;
};

ModelInfo info(ModelKind k, int order, double D, const std::vector<MapRow>& rows) {
  ModelInfo mi;
  mi.kind = k;
  constexpr double big = 1e6;
  const auto physical = [&](std::vector<std::string> names, std::vector<double> scales) {
    mi.names = std::move(names);
    mi.scales = std::move(scales);
    mi.lower.assign(mi.scales.size(), 0.0);
    mi.upper.assign(mi.scales.size(), big);
    mi.start.assign(mi.scales.size(), 1.0);
  };
  switch (k) {
    case ModelKind::constant:
      mi.shape = ConstantEfficiency<double>{1, 1};
      mi.names = {"eta_v", "eta_hm"};
      mi.scales = {1.0, 1.0};
      mi.lower = {0.05, 0.05};
      mi.upper = {1.0, 1.0};
      mi.start = {0.9, 0.9};
      break;
    case ModelKind::wilson:
      mi.shape = Pourmovahed<double>{};
      physical({"C_s", "C_v", "C_f"}, {4.26e-9, 23.5e3, 53.7e-3});
      break;
    case ModelKind::pourmovahed:
      mi.shape = Pourmovahed<double>{};
      physical({"C_s", "C_st", "C_v", "C_f", "C_h"}, {4.26e-9, 1e-4, 23.5e3, 53.7e-3, 53.6});
      break;
    case ModelKind::schloesser:
      mi.shape = Schloesser<double>{};
      physical({"C_s", "C_st", "C_v", "C_f", "C_h"}, {4.26e-9, 1e-4, 23.5e3, 53.7e-3, 53.6});
      break;
    case ModelKind::mccandlish_dorey: {
      mi.shape = McCandlishDorey<double>{};
      const Scales fs = full_scale(rows, D);
      physical({"C_s", "V_r", "C_v", "C_f", "T_c"}, {4.26e-9, 1.0, 23.5e3, 53.7e-3, 0.01 * fs.M});
      mi.upper[1] = 20.0;  // dead volume up to 20 full displacements
      break;
    }
    case ModelKind::polynomial: {
      if (order < 1 || order > kPolynomialMaxOrder)
        throw std::invalid_argument("--order " + std::to_string(order) + ": the polynomial order must be 1 to 4");
      const Polynomial<double> poly = zero_polynomial<double>(order, D);
      mi.shape = poly;
      mi.names = coefficient_names(mi.shape);
      const Scales fs = full_scale(rows, D);
      // Coefficients may have either sign; typical magnitude 2 % of the full-scale flow or torque.
      const std::size_t nf = poly.flow.size();
      const bool no_eps = constant_setting(rows);
      for (std::size_t t = 0; t < mi.names.size(); ++t) {
        const bool flow = t < nf;
        const int x = flow ? polynomial_flow_term(int(t)) : int(t - nf);
        mi.scales.push_back(0.02 * (flow ? fs.Q / units::lpm : fs.M));
        mi.lower.push_back(-big);
        mi.upper.push_back(big);
        const PolyTerm& pt = kPolyTerms[x];
        const bool linear = pt.i + pt.j + pt.k <= 1;  // start from positive losses
        mi.start.push_back(linear && (flow ? pt.i == 1 : pt.k == 0) ? 1.0 : 0.0);
        if (no_eps && pt.k > 0) mi.fixed.push_back(int(t));
      }
      break;
    }
  }
  return mi;
}

// The model of scalar T with searched coefficients c (Wilson: C_st = C_h = 0).
template <class T> LossModel<T> make_model(const ModelInfo& mi, const T* c) {
  if (mi.kind == ModelKind::wilson) {
    const T full[5] = {c[0], T(0.0), c[1], c[2], T(0.0)};
    return with_values<T>(mi.shape, full);
  }
  return with_values<T>(mi.shape, c);
}

// Effective flow and shaft torque of the unit at a map row (unit 1's signs: Δp from the
// delivery port when pumping), for a loss model of scalar T.
template <class T>
std::pair<T, T> predict(const LossModel<T>& m, const MapRow& r, double D, const Fluid<double>& f) {
  const Fluid<T> ft{T(f.viscosity), T(f.density), T(f.bulk_modulus)};
  const T DT(D);
  return std::visit(
      [&](const auto& model) {
        const auto b = bind(model, DT, ft);
        const UnitState<T> u = unit_state<UnitRole::primary>(b, DT, T(r.eps), T(r.omega), T(r.dp));
        return std::pair<T, T>(u.Q, u.M);
      },
      m);
}

// Rows whose ideal flow and ideal torque are both ≥ 5 % of the map's largest: where
// efficiencies are meaningful (the efficiency residuals and errors use only these).
bool efficiency_row(const MapRow& r, const Scales& fs, double D) {
  return std::abs(r.eps * D * r.omega) >= 0.05 * fs.Q && std::abs(r.eps * D * r.dp) >= 0.05 * fs.M;
}

// The two residuals of a row, unweighted: flow and torque [m³/s, N·m], or, with
// `efficiency`, the ISO 4409 η_v and η_hm (pump η_v = Q/Q_i, η_hm = M_i/M; motor the inverses).
template <class T>
std::pair<T, T> row_residuals(const LossModel<T>& m, const MapRow& r, double D, const Fluid<double>& f, bool efficiency) {
  const auto [Q, M] = predict<T>(m, r, D, f);
  if (!efficiency) return {T(Q - r.Q), T(M - r.M)};
  const double qi = r.eps * D * r.omega, mi = r.eps * D * r.dp;
  if (r.pumping) return {T(Q / qi - r.Q / qi), T(mi / M - mi / r.M)};
  return {T(qi / Q - qi / r.Q), T(M / mi - r.M / mi)};
}

struct RowCost {
  const ModelInfo* mi;  // owned by fit(), which outlives every problem
  const MapRow* row;
  double D;
  Fluid<double> fluid;
  double wQ, wM;
  bool efficiency;
  template <class T> bool operator()(T const* const* theta, T* residual) const {
    std::vector<T> c(mi->scales.size());
    for (std::size_t k = 0; k < c.size(); ++k) c[k] = theta[0][k] * mi->scales[k];
    const auto [a, b] = row_residuals<T>(make_model<T>(*mi, c.data()), *row, D, fluid, efficiency);
    residual[0] = a * wQ;
    residual[1] = b * wM;
    return true;
  }
};

struct Solve {
  std::vector<double> theta;
  double cost = std::numeric_limits<double>::infinity();
  int iterations = 0;
  std::string message;
  ceres::TerminationType termination = ceres::FAILURE;
  bool usable = false;
  CeresGuard guard;  // of the cost functions of the kept problem (the covariance evaluates them too)
};

// One weighted solve from theta0; the problem is kept for the covariance when wanted.
Solve solve(const ModelInfo& mi, const std::vector<const MapRow*>& rows, double D, const Fluid<double>& fluid,
            const std::vector<double>& theta0, double wQ, double wM, const FitOptions& o, bool robust,
            std::unique_ptr<ceres::Problem>* keep = nullptr) {
  Solve s;
  s.theta = theta0;
  const CeresGuard& guard = s.guard;
  auto problem = std::make_unique<ceres::Problem>();
  for (const MapRow* r : rows) {
    auto* cost = new ceres::DynamicAutoDiffCostFunction<RowCost, 8>(
        new RowCost{&mi, r, D, fluid, wQ, wM, o.residuals == Residuals::efficiency});
    cost->AddParameterBlock(int(mi.scales.size()));
    cost->SetNumResiduals(2);
    ceres::LossFunction* loss = nullptr;
    if (robust && o.robust == RobustLoss::huber) loss = new ceres::HuberLoss(o.robust_scale);
    if (robust && o.robust == RobustLoss::cauchy) loss = new ceres::CauchyLoss(o.robust_scale);
    problem->AddResidualBlock(guard.wrap(cost), loss, s.theta.data());
  }
  for (int k = 0; k < int(mi.scales.size()); ++k) {
    problem->SetParameterLowerBound(s.theta.data(), k, mi.lower[k]);
    problem->SetParameterUpperBound(s.theta.data(), k, mi.upper[k]);
  }
  if (!mi.fixed.empty()) problem->SetManifold(s.theta.data(), new ceres::SubsetManifold(int(s.theta.size()), mi.fixed));
  ceres::Solver::Options opt;
  opt.max_num_iterations = o.max_iterations;
  opt.function_tolerance = 1e-15;
  opt.gradient_tolerance = 1e-15;
  opt.parameter_tolerance = 1e-14;
  opt.linear_solver_type = ceres::DENSE_QR;
  opt.num_threads = 1;  // deterministic
  opt.logging_type = ceres::SILENT;
  opt.callbacks.push_back(guard.callback());
  ceres::Solver::Summary sum;
  ceres::Solve(opt, problem.get(), &sum);
  guard.rethrow_if_caught();  // a cost evaluation threw: that, not Ceres' words, is the reason
  s.cost = sum.final_cost;
  s.iterations = int(sum.iterations.size());
  s.message = sum.message;
  s.termination = sum.termination_type;
  s.usable = sum.IsSolutionUsable() && std::isfinite(sum.final_cost);
  if (keep) *keep = std::move(problem);
  return s;
}

double rms(const std::vector<double>& x) {
  if (x.empty()) return kNaN;
  double s = 0;
  for (double v : x) s += v * v;
  return std::sqrt(s / double(x.size()));
}

struct FitCore {
  std::vector<double> theta;
  std::vector<double> std_error_theta;
  double wQ, wM, cost;
  int iterations;
  std::string message;
  ceres::TerminationType termination;
};

FitCore fit_rows(const ModelInfo& mi, const std::vector<const MapRow*>& all_rows, double D, const Fluid<double>& fluid,
                 const FitOptions& o, const std::vector<std::vector<double>>& starts, bool covariance) {
  std::vector<MapRow> plain;
  for (const MapRow* r : all_rows) plain.push_back(*r);
  const Scales fs = full_scale(plain, D);
  const bool eff = o.residuals == Residuals::efficiency;
  std::vector<const MapRow*> rows;
  for (const MapRow* r : all_rows)
    if (!eff || efficiency_row(*r, fs, D)) rows.push_back(r);
  if (rows.size() < mi.scales.size())
    throw std::invalid_argument(std::to_string(rows.size()) + " rows with efficiencies: too few for the " +
                                std::to_string(mi.scales.size()) + " coefficients");
  // Pass 1: flow and torque residuals as fractions of full scale (efficiencies as they are),
  // several starts.
  const double w1Q = eff ? 1.0 : 1.0 / fs.Q, w1M = eff ? 1.0 : 1.0 / fs.M;
  Solve best;
  std::string why;  // of the failed starts
  for (const auto& t0 : starts) {
    Solve s = solve(mi, rows, D, fluid, t0, w1Q, w1M, o, false);
    if (!s.usable) {
      const std::string w = fmt::format("Ceres {}: {}", ceres::TerminationTypeToString(s.termination), s.message);
      if (why.find(w) == std::string::npos) why += (why.empty() ? "" : "; ") + w;
      continue;
    }
    if (s.cost < best.cost) best = s;
  }
  if (!best.usable) {
    // Say what is known of the cause: rows whose efficiencies are infinite.
    std::string lines;
    int zero = 0;
    if (eff)
      for (const MapRow* r : rows)
        if (r->Q == 0.0 || r->M == 0.0) {
          if (++zero <= 5) lines += fmt::format("{}{}", lines.empty() ? "" : ", ", r->line);
        }
    const std::string hint = zero ? fmt::format("; {} rows have a measured flow or torque of 0, so their efficiencies are "
                                                "infinite (lines {}{})",
                                                zero, lines, zero > 5 ? ", …" : "")
                                  : "";
    throw FitError(fmt::format("the fit failed from every one of its {} starts ({}){}", starts.size(), why, hint), ceres::FAILURE);
  }
  // Pass 2: standardise each residual kind by its RMS from pass 1.
  std::vector<double> c(mi.scales.size());
  for (std::size_t k = 0; k < c.size(); ++k) c[k] = best.theta[k] * mi.scales[k];
  const LossModel<double> m1 = make_model<double>(mi, c.data());
  std::vector<double> rq, rm;
  for (const MapRow* r : rows) {
    const auto [a, b] = row_residuals<double>(m1, *r, D, fluid, eff);
    rq.push_back(a);
    rm.push_back(b);
  }
  const double sQ = std::max(rms(rq), 1e-9 / w1Q), sM = std::max(rms(rm), 1e-9 / w1M);
  std::unique_ptr<ceres::Problem> problem;
  Solve s2 = solve(mi, rows, D, fluid, best.theta, 1.0 / sQ, 1.0 / sM, o, true, covariance ? &problem : nullptr);
  if (!s2.usable)
    throw FitError(fmt::format("the standardised second pass failed (Ceres {}: {})", ceres::TerminationTypeToString(s2.termination),
                               s2.message),
                   s2.termination);
  FitCore out{s2.theta, std::vector<double>(mi.scales.size(), kNaN), 1.0 / sQ, 1.0 / sM, s2.cost,
              best.iterations + s2.iterations, s2.message, s2.termination};
  if (covariance && problem) {
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::DENSE_SVD;
    co.null_space_rank = -1;  // a coefficient the data cannot see gets no standard error
    co.num_threads = 1;
    ceres::Covariance cov(co);
    std::vector<std::pair<const double*, const double*>> blocks{{s2.theta.data(), s2.theta.data()}};
    // The covariance must see the same parameter pointer the problem holds.
    const bool computed = cov.Compute(blocks, problem.get());
    s2.guard.rethrow_if_caught();
    if (computed) {
      const int p = int(mi.scales.size());
      std::vector<double> C(p * p);
      cov.GetCovarianceBlock(s2.theta.data(), s2.theta.data(), C.data());
      const double dof = std::max(1.0, 2.0 * double(rows.size()) - p);
      const double s2var = 2.0 * s2.cost / dof;  // ≈ 1 for standardised residuals
      for (int k = 0; k < p; ++k) out.std_error_theta[k] = std::sqrt(std::max(C[k * p + k], 0.0) * s2var);
    }
    for (int k : mi.fixed) out.std_error_theta[k] = kNaN;  // held at 0: not identified by the data
  }
  return out;
}

}  // namespace

namespace {
constexpr std::pair<ModelKind, const char*> kModelNames[] = {
    {ModelKind::constant, "constant"},     {ModelKind::wilson, "wilson"},
    {ModelKind::pourmovahed, "pourmovahed"}, {ModelKind::schloesser, "schloesser"},
    {ModelKind::mccandlish_dorey, "mccandlish_dorey"}, {ModelKind::polynomial, "polynomial"}};
}

constexpr EnumNames<RobustLoss> kRobustNames[] = {
    {RobustLoss::none, "none"}, {RobustLoss::huber, "huber"}, {RobustLoss::cauchy, "cauchy"}};
constexpr EnumNames<Residuals> kResidualNames[] = {{Residuals::flow_torque, "flow_torque"}, {Residuals::efficiency, "efficiency"}};

RobustLoss robust_loss(const std::string& name) { return parse_enum(name, kRobustNames, "FitOptions.robust"); }
Residuals residuals_kind(const std::string& name) { return parse_enum(name, kResidualNames, "FitOptions.residuals"); }
const char* name_of(RobustLoss r) { return enum_name(r, kRobustNames); }
const char* name_of(Residuals r) { return enum_name(r, kResidualNames); }

void FitOptions::validate() const {
  require_option(name_of(robust) != std::string("?"), "FitOptions.robust", double(int(robust)), "not a RobustLoss");
  require_option(name_of(residuals) != std::string("?"), "FitOptions.residuals", double(int(residuals)), "not a Residuals kind");
  require_option(std::isfinite(robust_scale) && robust_scale > 0, "FitOptions.robust_scale", robust_scale, "must be positive");
  require_option(folds == 0 || (folds >= 2 && folds <= 50), "FitOptions.folds", folds, "must be 0 (none) or 2 to 50");
  require_option(max_iterations >= 1 && max_iterations <= 100000, "FitOptions.max_iterations", max_iterations, "must be 1 to 100000");
  require_option(order >= 1 && order <= kPolynomialMaxOrder, "FitOptions.order", order, "must be 1 to 4");
}

ModelKind model_kind(const std::string& name) {
  std::string list;
  for (const auto& [k, n] : kModelNames) {
    if (name == n) return k;
    list += std::string(list.empty() ? "" : ", ") + n;
  }
  throw std::invalid_argument("--model " + name + ": unknown (one of " + list + ")");
}

const char* model_name(ModelKind k) {
  for (const auto& [kk, n] : kModelNames)
    if (kk == k) return n;
  return "?";
}

std::vector<ModelKind> all_models() {
  std::vector<ModelKind> v;
  for (const auto& [k, n] : kModelNames) v.push_back(k);
  return v;
}

std::vector<std::string> coefficient_names(ModelKind k, int order) { return info(k, order, 1.0, {}).names; }

std::pair<double, double> predict_row(const LossModel<double>& m, const MapRow& r, double D, const Fluid<double>& fluid) {
  return predict<double>(m, r, D, fluid);
}

double total_efficiency(const MapRow& r, double Q, double M, double D) {
  const double qi = r.eps * D * r.omega, mi = r.eps * D * r.dp;
  if (qi == 0.0 || mi == 0.0) return kNaN;
  return r.pumping ? (Q / qi) * (mi / M) : (qi / Q) * (M / mi);
}

ErrorStats error_stats(const std::vector<MapRow>& rows, const LossModel<double>& m, double D, const Fluid<double>& fluid,
                       bool max_instead_of_rms, int* n_eff) {
  const Scales fs = full_scale(rows, D);
  std::vector<double> eq, em, ev, eh, et;
  for (const MapRow& r : rows) {
    const auto [Q, M] = predict<double>(m, r, D, fluid);
    eq.push_back((Q - r.Q) / units::lpm);
    em.push_back(M - r.M);
    const double qi = r.eps * D * r.omega, mi = r.eps * D * r.dp;
    if (!efficiency_row(r, fs, D)) continue;
    // ISO 4409: pump η_v = Q/Q_i, η_hm = M_i/M; motor η_v = Q_i/Q, η_hm = M/M_i.
    const auto eff = [&](double q, double t) {
      return r.pumping ? std::pair<double, double>(q / qi, mi / t) : std::pair<double, double>(qi / q, t / mi);
    };
    const auto [pv, ph] = eff(Q, M);
    const auto [mv, mh] = eff(r.Q, r.M);
    ev.push_back(pv - mv);
    eh.push_back(ph - mh);
    et.push_back(pv * ph - mv * mh);
  }
  if (n_eff) *n_eff = int(ev.size());
  const auto agg = [&](const std::vector<double>& x) {
    if (!max_instead_of_rms) return rms(x);
    double mx = 0;
    for (double v : x) mx = std::max(mx, std::abs(v));
    return x.empty() ? kNaN : mx;
  };
  return {agg(eq), agg(em), agg(ev), agg(eh), agg(et)};
}

FitResult fit(const EfficiencyMap& map, ModelKind kind, double D, const Fluid<double>& fluid, const FitOptions& o) {
  o.validate();
  require_option(std::isfinite(D) && D > 0, "fit: displacement D [m³/rad]", D, "must be positive");
  require_option(std::isfinite(fluid.viscosity) && fluid.viscosity > 0, "fit: fluid.viscosity", fluid.viscosity, "must be positive");
  require_option(std::isfinite(fluid.density) && fluid.density > 0, "fit: fluid.density", fluid.density, "must be positive");
  require_option(std::isfinite(fluid.bulk_modulus) && fluid.bulk_modulus > 0, "fit: fluid.bulk_modulus", fluid.bulk_modulus,
                 "must be positive");
  const ModelInfo mi = info(kind, o.order, D, map.rows);
  const int p = int(mi.scales.size());
  // Two residuals a row; at least two rows per coefficient and a few more for the errors.
  const int needed = 2 * p + 2;
  if (int(map.rows.size()) < needed)
    throw std::invalid_argument(map.path + ": " + std::to_string(map.rows.size()) + " valid rows (" +
                                std::to_string(map.rejected.size()) + " rejected); the " + model_name(kind) +
                                " model needs at least " + std::to_string(needed));
  std::vector<const MapRow*> all;
  for (const MapRow& r : map.rows) all.push_back(&r);
  // Starts: the model's own and two spread by a factor of 3 either way (the polynomial is
  // linear in its coefficients: one start).
  std::vector<std::vector<double>> starts{mi.start};
  if (kind != ModelKind::polynomial)
    for (double f : {1.0 / 3.0, 3.0}) {
      std::vector<double> t = mi.start;
      for (int k = 0; k < p; ++k) t[k] = std::clamp(t[k] * f, mi.lower[k], mi.upper[k]);
      starts.push_back(t);
    }
  const FitCore core = fit_rows(mi, all, D, fluid, o, starts, true);

  FitResult res;
  res.model = kind;
  std::vector<double> c(p);
  for (int k = 0; k < p; ++k) {
    c[k] = core.theta[k] * mi.scales[k];
    res.coefficients.push_back({mi.names[k], c[k], core.std_error_theta[k] * mi.scales[k]});
  }
  res.loss = make_model<double>(mi, c.data());
  res.rmse = error_stats(map.rows, res.loss, D, fluid, false, &res.n_efficiency_points);
  res.max_error = error_stats(map.rows, res.loss, D, fluid, true);
  res.n_points = int(map.rows.size());
  res.n_rejected = int(map.rejected.size());
  res.iterations = core.iterations;
  res.final_cost = core.cost;
  res.termination = core.message;
  res.termination_type = core.termination;
  {
    const double n = double(map.rows.size()), k = double(p + 2);
    const double sq = res.rmse.Q_lpm * units::lpm, sm = res.rmse.M_Nm;
    const double two_pi = 2.0 * units::pi;
    const double log_l = -0.5 * n * (std::log(two_pi * sq * sq) + 1.0) - 0.5 * n * (std::log(two_pi * sm * sm) + 1.0);
    res.aic = 2.0 * k - 2.0 * log_l;
    res.bic = k * std::log(2.0 * n) - 2.0 * log_l;
  }

  if (o.folds >= 2 && int(map.rows.size()) >= o.folds * needed) {
    std::vector<int> order(map.rows.size());
    std::iota(order.begin(), order.end(), 0);
    std::mt19937_64 g(o.seed);
    std::shuffle(order.begin(), order.end(), g);
    // Squared held-out errors summed over folds, then one RMS over all held-out rows.
    ErrorStats sum{};
    double nq = 0, ne = 0;
    for (int f = 0; f < o.folds; ++f) {
      std::vector<const MapRow*> train;
      std::vector<MapRow> test;
      for (std::size_t i = 0; i < order.size(); ++i)
        (int(i) % o.folds == f ? (void)test.push_back(map.rows[order[i]]) : train.push_back(&map.rows[order[i]]));
      const FitCore fc = fit_rows(mi, train, D, fluid, o, {core.theta}, false);
      std::vector<double> cf(p);
      for (int k = 0; k < p; ++k) cf[k] = fc.theta[k] * mi.scales[k];
      const LossModel<double> mf = make_model<double>(mi, cf.data());
      int n_eff = 0;
      const ErrorStats e = error_stats(test, mf, D, fluid, false, &n_eff);
      const auto acc = [](double& s, double rms_value, double n) {
        if (n > 0) s += rms_value * rms_value * n;
      };
      acc(sum.Q_lpm, e.Q_lpm, double(test.size()));
      acc(sum.M_Nm, e.M_Nm, double(test.size()));
      acc(sum.eta_v, e.eta_v, n_eff);
      acc(sum.eta_hm, e.eta_hm, n_eff);
      acc(sum.eta_total, e.eta_total, n_eff);
      nq += double(test.size());
      ne += n_eff;
    }
    res.cv_rmse = {std::sqrt(sum.Q_lpm / nq), std::sqrt(sum.M_Nm / nq), ne > 0 ? std::sqrt(sum.eta_v / ne) : kNaN,
                   ne > 0 ? std::sqrt(sum.eta_hm / ne) : kNaN, ne > 0 ? std::sqrt(sum.eta_total / ne) : kNaN};
  } else {
    res.cv_rmse = {kNaN, kNaN, kNaN, kNaN, kNaN};
  }
  return res;
}

}  // namespace hmt::fitting

#include "hmt/design/evaluator.hpp"
#include "hmt/detail/kernel_table.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "hmt/design/jet.hpp"
#include "hmt/parallel.hpp"

namespace hmt::design {
namespace {

std::string point_label(const DutyPoint& p, std::size_t i) {
  return p.label.empty() ? fmt::format("{}: {:.3g} km/h", i, p.v / units::kmh) : fmt::format("{}: {}", i, p.label);
}

}  // namespace

SolverOptions design_solver_options() {
  SolverOptions o;
  o.schedule_rounding = 0.02;
  o.sign_smoothing = {2.0, 1e5};
  return o;
}

std::vector<Evaluation> Evaluator::evaluate_batch(const double* x, int count, int threads) const {
  std::vector<Evaluation> out(std::size_t(std::max(count, 0)));
  const std::size_t n = std::size_t(this->n());
  parallel_for(out.size(), thread_safety() == ThreadSafety::constant ? threads : 1, 1, [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) out[i] = evaluate(x + i * n, false);
  });
  return out;
}

std::vector<std::string> DutyEvaluator::figure_names() const {
  const char* obj = objective_ == Objective::loss ? "objective: duty loss [kW]"
                    : objective_ == Objective::size ? "objective: size [cm3/rev]"
                                                    : "objective: loss + weight·size [kW]";
  return {obj, "duty loss [kW]", "size V_1 + V_2 [cm3/rev]"};
}

double Evaluation::max_violation() const {
  double m = 0;
  for (double x : g) m = std::max(m, x);
  return m;
}

DutyEvaluator::DutyEvaluator(const DesignProblem& p, Objective objective, std::optional<double> extra_max_size, bool smooth)
    : p_(p), objective_(objective), max_size_(extra_max_size), options_(smooth ? design_solver_options() : SolverOptions{}) {
  all_ = p.duty;
  all_.insert(all_.end(), p.req.points.begin(), p.req.points.end());
  const Requirements& r = p.req;
  // A duty that repeats a point (a cycle's samples at one cruise speed) solves it once; its
  // constraints are the same rows, which the solvers need once (distinct_constraints()).
  rep_.resize(all_.size());
  for (std::size_t i = 0; i < all_.size(); ++i) {
    const auto same = [&](std::size_t u) {
      return all_[u].omega_e == all_[i].omega_e && all_[u].v == all_[i].v && all_[u].F == all_[i].F;
    };
    const auto it = std::find_if(unique_.begin(), unique_.end(), same);
    rep_[i] = std::size_t(it - unique_.begin());
    if (it == unique_.end()) unique_.push_back(i);
  }
  for (std::size_t i = 0; i < all_.size(); ++i) {
    const std::string at = point_label(all_[i], i);
    const bool first = unique_[rep_[i]] == i;
    const std::size_t before = info_.size();
    if (std::isfinite(r.dp_max)) info_.push_back({"dp[" + at + "]", "bar", r.dp_max / units::bar, true});
    if (r.speed_law != SpeedLaw::none) {
      // The bound depends on the displacement: Evaluation::bound has it per design.
      info_.push_back({"pump_speed[" + at + "]", "rpm", std::nan(""), true});
      info_.push_back({"motor_speed[" + at + "]", "rpm", std::nan(""), true});
    }
    info_.push_back({"schedule[" + at + "]", "|s|", 2.0, true});
    if (std::isfinite(r.engine_power)) info_.push_back({"engine_power[" + at + "]", "kW", r.engine_power / units::kW, true});
    if (first)
      for (std::size_t j = before; j < info_.size(); ++j) distinct_.push_back(int(j));
  }
  const std::size_t per_point_end = info_.size();
  per_point_ = all_.empty() ? 0 : per_point_end / all_.size();
  if (r.lockup_low) info_.push_back({"lockup_speed_min", "km/h", *r.lockup_low / units::kmh, false});
  if (r.lockup_high) info_.push_back({"lockup_speed_max", "km/h", *r.lockup_high / units::kmh, true});
  if (r.max_size_cm3) info_.push_back({"size", "cm3/rev", *r.max_size_cm3, true});
  if (max_size_) info_.push_back({"size_pareto", "cm3/rev", *max_size_, true});
  for (std::size_t j = per_point_end; j < info_.size(); ++j) distinct_.push_back(int(j));
}

std::vector<int> Evaluator::distinct_constraints() const {
  std::vector<int> all(constraints().size());
  for (std::size_t j = 0; j < all.size(); ++j) all[j] = int(j);
  return all;
}

template <class T>
void DutyEvaluator::duty_inputs(const T& i_fr, std::size_t b, std::size_t e, T* w_e, T* w_o, T* M_o) const {
  const T radius(p_.wheel_radius);
  for (std::size_t j = 0; j < e - b; ++j) {
    const DutyPoint& d = all_[unique_[b + j]];
    w_e[j] = T(d.omega_e);
    w_o[j] = T(d.v) * i_fr / radius;
    M_o[j] = T(d.F) * radius / i_fr;
  }
}

template <class T>
void DutyEvaluator::solve(const Transmission<T>& t, const T& i_fr, const double* s_from, const double* dp_from, std::size_t b,
                          std::size_t e, OperatingPoint<T>* out) const {
  const std::size_t np = e - b;
  std::array<T, chunk<T>> w_e, w_o, M_o;
  duty_inputs<T>(i_fr, b, e, w_e.data(), w_o.data(), M_o.data());
  if constexpr (std::is_same_v<T, Jet>) {
    std::array<T, chunk<T>> s0, p0;
    for (std::size_t j = 0; j < np; ++j) {
      s0[j] = T(s_from[b + j]);
      p0[j] = T(dp_from[b + j]);
    }
    solve_inverse_from_points<T>(t, np, w_e.data(), w_o.data(), Load::output_torque, M_o.data(), s0.data(), p0.data(), out,
                                 options_, Fields::design);
  } else if constexpr (std::is_same_v<T, double>) {
    solve_inverse_points_in_lanes(t, np, w_e.data(), w_o.data(), Load::output_torque, M_o.data(), out, options_);
  } else {
    solve_inverse_points<T>(t, np, w_e.data(), w_o.data(), Load::output_torque, M_o.data(), out, options_);
  }
}

template <class T> std::vector<OperatingPoint<T>> DutyEvaluator::solve_unique(const std::array<T, kParameters>& v) const {
  // solve() in Jets starts from double solutions, which this does not have (run() makes them).
  static_assert(!std::is_same_v<T, Jet>, "solve_unique solves in double");
  const Transmission<T> t = make_transmission<T>(p_.space, p_.base, v);
  std::vector<OperatingPoint<T>> ops(unique_.size());
  for (std::size_t b = 0; b < ops.size(); b += chunk<T>)
    solve<T>(t, v[5], nullptr, nullptr, b, std::min(ops.size(), b + chunk<T>), ops.data() + b);
  return ops;
}

bool DutyEvaluator::guesses(const std::array<double, kParameters>& v, std::vector<double>& s, std::vector<double>& dp) const {
  const std::size_t nu = unique_.size();
  std::vector<double> w_e(nu), w_o(nu), M_o(nu);
  duty_inputs<double>(v[5], 0, nu, w_e.data(), w_o.data(), M_o.data());
  s.resize(nu);
  dp.resize(nu);
  return solve_inverse_guesses(make_transmission<double>(p_.space, p_.base, v), nu, w_e.data(), w_o.data(),
                               Load::output_torque, M_o.data(), s.data(), dp.data(), options_);
}

namespace {
// What the objective and the constraints take of a solved point.
template <class T> struct PointFigures {
  T P_loss, dp, omega_1, omega_2, s, P_in, status;
};
}  // namespace

template <class T> void DutyEvaluator::run(const T* x, Evaluation* out, int m) const {
  const DesignSpace& s = p_.space;
  const Requirements& r = p_.req;
  const std::array<T, kParameters> v = s.values(x);
  const T i_fr = v[5], radius(p_.wheel_radius);
  const T size = v[3] + v[4];
  const std::size_t np = all_.size();
  // The points chunk by chunk, keeping what the figures take: an evaluation's memory stays
  // small (in Jets a whole OperatingPoint per point is 1.8 kB; past malloc's trim threshold,
  // freeing it returns pages the next evaluation faults in again).
  const std::size_t nu = unique_.size();
  std::vector<PointFigures<T>> figures(nu);
  {
    std::vector<double> s_from, dp_from;
    if constexpr (std::is_same_v<T, Jet>) {
      // Each point solved in double first, then Newton in Jets from that solution (one step:
      // the derivatives of the implicit solution at a fraction of the cost). A point whose
      // Newton converges but whose figures are not finite is unsolved in the Jet finish.
      std::array<double, kParameters> vd{};
      for (int k = 0; k < kParameters; ++k) vd[k] = v[k].a;
      if (!guesses(vd, s_from, dp_from)) {
        out[0] = Evaluation{};
        return;
      }
    }
    const Transmission<T> t = make_transmission<T>(s, p_.base, v);
    std::array<OperatingPoint<T>, chunk<T>> part;
    for (std::size_t b = 0; b < nu; b += chunk<T>) {
      const std::size_t e = std::min(nu, b + chunk<T>);
      solve<T>(t, i_fr, s_from.data(), dp_from.data(), b, e, part.data());
      for (std::size_t j = b; j < e; ++j) {
        const OperatingPoint<T>& o = part[j - b];
        figures[j] = {o.P_loss, o.dp, o.omega_1, o.omega_2, o.s, o.P_in, o.status};
      }
    }
  }
  // A design with a point not solved has no numbers (lane by lane).
  std::array<bool, kLanes> unsolved{};
  for (const PointFigures<T>& op : figures)
    for (int k = 0; k < m; ++k) unsolved[k] = unsolved[k] || (int(num::to_double(op.status, k)) & status::unsolved);
  // Constraint values and bounds are reported, not differentiated: in Jets only their value
  // parts are computed (R = double), the constraints g themselves carry the derivatives.
  using R = decltype(num::dpart(std::declval<T>()));
  const auto val = [](const T& y) { return num::dpart(y); };
  // Rows written in place (push_back is a call per row here, a sixth of an evaluation): c per
  // point, a repeated point's copied from its first occurrence.
  const std::size_t rows = info_.size(), c = np > 0 ? per_point_ : 0;
  std::vector<T> g(rows);
  std::vector<R> value(rows), bound(rows);
  T loss(0.0);
  double weight = 0;
  const T n1 = rated_speed<T>(r, true, v[3]), n2 = rated_speed<T>(r, false, v[4]);
  for (std::size_t j = 0; j < np; ++j) {
    const DutyPoint& d = all_[j];
    const PointFigures<T>& op = figures[rep_[j]];
    loss = loss + d.weight * op.P_loss;
    weight += d.weight;
    std::size_t q = j * c;
    if (const std::size_t first = unique_[rep_[j]]; first != j) {
      std::copy_n(g.begin() + std::ptrdiff_t(first * c), c, g.begin() + std::ptrdiff_t(q));
      std::copy_n(value.begin() + std::ptrdiff_t(first * c), c, value.begin() + std::ptrdiff_t(q));
      std::copy_n(bound.begin() + std::ptrdiff_t(first * c), c, bound.begin() + std::ptrdiff_t(q));
      continue;
    }
    const auto row = [&](const R& x, const R& bnd, const T& gj) {
      value[q] = x;
      bound[q] = bnd;
      g[q++] = gj;
    };
    if (std::isfinite(r.dp_max)) row(R(num::abs(val(op.dp)) / units::bar), R(r.dp_max / units::bar), T(num::abs(op.dp) / r.dp_max - 1.0));
    if (r.speed_law != SpeedLaw::none) {
      row(R(num::abs(val(op.omega_1)) / units::rpm), R(val(n1) / units::rpm), T(num::abs(op.omega_1) / n1 - 1.0));
      row(R(num::abs(val(op.omega_2)) / units::rpm), R(val(n2) / units::rpm), T(num::abs(op.omega_2) / n2 - 1.0));
    }
    row(R(num::abs(val(op.s))), R(2.0), T(num::abs(op.s) / 2.0 - 1.0));
    if (std::isfinite(r.engine_power)) row(R(val(op.P_in) / units::kW), R(r.engine_power / units::kW), T(op.P_in / r.engine_power - 1.0));
  }
  // Lockup vehicle speed at the duty's engine speed.
  const T v_lock = lockup_ratio_of<T>(s, v) * T(r.lockup_engine_speed) * radius / i_fr;
  std::size_t q = np * c;
  const auto add = [&](const T& x, double bnd, const T& gj) {
    value[q] = val(x);
    bound[q] = R(bnd);
    g[q++] = gj;
  };
  if (r.lockup_low) add(T(v_lock / units::kmh), *r.lockup_low / units::kmh, T(1.0 - v_lock / *r.lockup_low));
  if (r.lockup_high) add(T(v_lock / units::kmh), *r.lockup_high / units::kmh, T(v_lock / *r.lockup_high - 1.0));
  if (r.max_size_cm3) add(size, *r.max_size_cm3, T(size / *r.max_size_cm3 - 1.0));
  if (max_size_) add(size, *max_size_, T(size / *max_size_ - 1.0));
  const T loss_kW = weight > 0 ? T(loss / weight / units::kW) : T(0.0);
  const T f = objective_ == Objective::loss ? loss_kW : objective_ == Objective::size ? size : T(loss_kW + p_.size_weight * size);
  for (int k = 0; k < m; ++k) {
    Evaluation& e = out[k];
    e = Evaluation{};
    if (unsolved[k]) continue;
    const auto at = [k](const auto& y) { return num::to_double(y, k); };
    e.solved = true;
    e.objective = at(f);
    e.loss_kW = at(loss_kW);
    e.size_cm3 = at(size);
    e.figures = {e.objective, e.loss_kW, e.size_cm3};
    e.g.resize(rows);
    e.value.resize(rows);
    e.bound.resize(rows);
    for (std::size_t j = 0; j < rows; ++j) {
      e.g[j] = at(g[j]);
      e.value[j] = at(value[j]);
      e.bound[j] = at(bound[j]);
    }
    if constexpr (std::is_same_v<T, Jet>) set_derivatives(e, f, g, s.n_free());
  }
}

Evaluation DutyEvaluator::evaluate(const double* x, bool derivatives) const {
  HMT_DISPATCH(duty_evaluate, *this, x, derivatives);
  Evaluation e;
  if (!derivatives) run<double>(x, &e, 1);
  else {
    std::array<Jet, kMaxFree> xj;
    for (int i = 0; i < n(); ++i) xj[i] = Jet(x[i], i);
    run<Jet>(xj.data(), &e, 1);
  }
  return e;
}

// Packets of kLanes designs in the lanes (the last one filled up with its last design), the
// packets over the threads. A lane's result does not depend on its neighbours (newton2 stops
// each lane where the scalar loop stops), so neither the packing nor the thread count changes
// a value; the values equal evaluate()'s to round-off.
std::vector<Evaluation> DutyEvaluator::evaluate_batch(const double* x, int count, int threads) const {
  HMT_DISPATCH(duty_evaluate_batch, *this, x, count, threads);
  std::vector<Evaluation> out(std::size_t(std::max(count, 0)));
  const int n = this->n();
  const std::size_t packets = (out.size() + kLanes - 1) / kLanes;
  parallel_for(packets, threads, 1, [&](std::size_t b, std::size_t e) {
    std::array<Lanes, kMaxFree> xl;
    for (std::size_t q = b; q < e; ++q) {
      const int i0 = int(q) * kLanes, m = std::min(kLanes, count - i0);
      for (int i = 0; i < n; ++i)
        for (int k = 0; k < kLanes; ++k) xl[i].set(k, x[std::size_t(i0 + std::min(k, m - 1)) * std::size_t(n) + std::size_t(i)]);
      run<Lanes>(xl.data(), out.data() + i0, m);
    }
  });
  return out;
}

std::vector<OperatingPoint<double>> DutyEvaluator::points(const double* x) const {
  const std::vector<OperatingPoint<double>> u = solve_unique<double>(p_.space.values(x));
  std::vector<OperatingPoint<double>> ops(all_.size());
  for (std::size_t j = 0; j < ops.size(); ++j) ops[j] = u[rep_[j]];
  return ops;
}

}  // namespace hmt::design

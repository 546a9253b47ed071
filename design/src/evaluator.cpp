#include "hmt/design/evaluator.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "hmt/design/jet.hpp"
#include "hmt/parallel.hpp"

namespace hmt::design {
namespace {

double value_of(double x) { return x; }
double value_of(const Jet& x) { return x.a; }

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
  for (std::size_t i = 0; i < all_.size(); ++i) {
    const std::string at = point_label(all_[i], i);
    if (std::isfinite(r.dp_max)) info_.push_back({"dp[" + at + "]", "bar", r.dp_max / units::bar, true});
    if (r.speed_law != SpeedLaw::none) {
      // The bound depends on the displacement: Evaluation::bound has it per design.
      info_.push_back({"pump_speed[" + at + "]", "rpm", std::nan(""), true});
      info_.push_back({"motor_speed[" + at + "]", "rpm", std::nan(""), true});
    }
    info_.push_back({"schedule[" + at + "]", "|s|", 2.0, true});
    if (std::isfinite(r.engine_power)) info_.push_back({"engine_power[" + at + "]", "kW", r.engine_power / units::kW, true});
  }
  if (r.lockup_low) info_.push_back({"lockup_speed_min", "km/h", *r.lockup_low / units::kmh, false});
  if (r.lockup_high) info_.push_back({"lockup_speed_max", "km/h", *r.lockup_high / units::kmh, true});
  if (r.max_size_cm3) info_.push_back({"size", "cm3/rev", *r.max_size_cm3, true});
  if (max_size_) info_.push_back({"size_pareto", "cm3/rev", *max_size_, true});
}

template <class T> Evaluation DutyEvaluator::run(const T* x) const {
  const DesignSpace& s = p_.space;
  const Requirements& r = p_.req;
  const std::array<T, kParameters> v = s.values(x);
  const Transmission<T> t = make_transmission<T>(s, p_.base, v);
  const T i_fr = v[5], radius(p_.wheel_radius);
  const T size = v[3] + v[4];
  std::vector<T> g, value;
  std::vector<double> bound;
  T loss(0.0), weight(0.0);
  Evaluation e;
  const T n1 = rated_speed<T>(r, true, v[3]), n2 = rated_speed<T>(r, false, v[4]);
  // Jets: each point solved in double first, then Newton in Jets from that solution (one
  // step and a polish: the derivatives of the implicit solution at a fraction of the cost).
  Transmission<double> td;
  std::array<double, kParameters> vd{};
  if constexpr (std::is_same_v<T, Jet>) {
    for (int k = 0; k < kParameters; ++k) vd[k] = v[k].a;
    td = make_transmission<double>(s, p_.base, vd);
  }
  for (const DutyPoint& d : all_) {
    const T w_o = T(d.v) * i_fr / radius, M_o = T(d.F) * radius / i_fr;
    OperatingPoint<T> op;
    if constexpr (std::is_same_v<T, Jet>) {
      const OperatingPoint<double> od =
          solve_inverse<double>(td, d.omega_e, d.v * vd[5] / p_.wheel_radius, Load::output_torque, d.F * p_.wheel_radius / vd[5], options_);
      if (int(od.status) & status::unsolved) return e;
      op = solve_inverse_from<T>(t, T(d.omega_e), w_o, Load::output_torque, M_o, T(od.s), T(od.dp), options_);
    } else {
      op = solve_inverse<T>(t, T(d.omega_e), w_o, Load::output_torque, M_o, options_);
    }
    if (int(value_of(op.status)) & status::unsolved) return e;  // not solved: no numbers
    loss = loss + d.weight * op.P_loss;
    weight = weight + d.weight;
    if (std::isfinite(r.dp_max)) {
      value.push_back(T(num::abs(op.dp) / units::bar));
      bound.push_back(r.dp_max / units::bar);
      g.push_back(T(num::abs(op.dp) / r.dp_max - 1.0));
    }
    if (r.speed_law != SpeedLaw::none) {
      value.push_back(T(num::abs(op.omega_1) / units::rpm));
      bound.push_back(value_of(n1) / units::rpm);
      g.push_back(T(num::abs(op.omega_1) / n1 - 1.0));
      value.push_back(T(num::abs(op.omega_2) / units::rpm));
      bound.push_back(value_of(n2) / units::rpm);
      g.push_back(T(num::abs(op.omega_2) / n2 - 1.0));
    }
    value.push_back(T(num::abs(op.s)));
    bound.push_back(2.0);
    g.push_back(T(num::abs(op.s) / 2.0 - 1.0));
    if (std::isfinite(r.engine_power)) {
      value.push_back(T(op.P_in / units::kW));
      bound.push_back(r.engine_power / units::kW);
      g.push_back(T(op.P_in / r.engine_power - 1.0));
    }
  }
  // Lockup vehicle speed at the duty's engine speed.
  const T v_lock = lockup_ratio_of<T>(s, v) * T(r.lockup_engine_speed) * radius / i_fr;
  if (r.lockup_low) {
    value.push_back(T(v_lock / units::kmh));
    bound.push_back(*r.lockup_low / units::kmh);
    g.push_back(T(1.0 - v_lock / *r.lockup_low));
  }
  if (r.lockup_high) {
    value.push_back(T(v_lock / units::kmh));
    bound.push_back(*r.lockup_high / units::kmh);
    g.push_back(T(v_lock / *r.lockup_high - 1.0));
  }
  if (r.max_size_cm3) {
    value.push_back(size);
    bound.push_back(*r.max_size_cm3);
    g.push_back(T(size / *r.max_size_cm3 - 1.0));
  }
  if (max_size_) {
    value.push_back(size);
    bound.push_back(*max_size_);
    g.push_back(T(size / *max_size_ - 1.0));
  }
  const T loss_kW = weight > T(0.0) ? T(loss / weight / units::kW) : T(0.0);
  const T f = objective_ == Objective::loss ? loss_kW : objective_ == Objective::size ? size : T(loss_kW + p_.size_weight * size);
  e.solved = true;
  e.objective = value_of(f);
  e.loss_kW = value_of(loss_kW);
  e.size_cm3 = value_of(size);
  e.figures = {e.objective, e.loss_kW, e.size_cm3};
  const int n = s.n_free();
  for (const T& x_ : g) e.g.push_back(value_of(x_));
  for (const T& x_ : value) e.value.push_back(value_of(x_));
  e.bound = std::move(bound);
  if constexpr (std::is_same_v<T, Jet>) set_derivatives(e, f, g, n);
  return e;
}

Evaluation DutyEvaluator::evaluate(const double* x, bool derivatives) const {
  Evaluation e;
  if (!derivatives) e = run<double>(x);
  else {
    std::array<Jet, kMaxFree> xj;
    for (int i = 0; i < n(); ++i) xj[i] = Jet(x[i], i);
    e = run<Jet>(xj.data());
  }
  return e;
}

std::vector<OperatingPoint<double>> DutyEvaluator::points(const double* x) const {
  const std::array<double, kParameters> v = p_.space.values(x);
  const Transmission<double> t = make_transmission<double>(p_.space, p_.base, v);
  std::vector<OperatingPoint<double>> out;
  for (const DutyPoint& d : all_) {
    const double w_o = d.v * v[5] / p_.wheel_radius, M_o = d.F * p_.wheel_radius / v[5];
    out.push_back(solve_inverse<double>(t, d.omega_e, w_o, Load::output_torque, M_o, options_));
  }
  return out;
}

}  // namespace hmt::design

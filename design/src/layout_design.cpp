#include "hmt/design/layout_design.hpp"
#include "hmt/detail/kernel_table.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include <ceres/jet.h>
#include <fmt/format.h>

#include "hmt/parallel.hpp"
#include "hmt/units.hpp"
#include "wire.hpp"

namespace hmt::design {
namespace {

using Jet = ceres::Jet<double, kMaxLayoutFree>;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double value_of(double x) { return x; }
double value_of(const Jet& x) { return x.a; }

// The on-coming clutch of the shift from range r to r + 1 (the first engaged in r + 1 only).
int oncoming(const Topology& t, std::size_t r) {
  const TopoRange &a = t.ranges[r], &b = t.ranges[r + 1];
  for (int c : b.engaged)
    if (std::find(a.engaged.begin(), a.engaged.end(), c) == a.engaged.end()) return c;
  return -1;
}

}  // namespace

template <class T> LayoutValues<T> layout_values(const LayoutDesignProblem& p, const T* x) {
  const Topology& t = p.base;
  LayoutValues<T> v;
  std::vector<T> zs, zr;
  for (const TopoPlanetary& g : t.planetaries) {
    zs.push_back(T(double(g.z_sun)));
    zr.push_back(T(double(g.z_ring)));
  }
  for (const TopoGear& g : t.gears) v.ratio.push_back(T(g.ratio));
  v.D_1 = T(t.D_1);
  v.D_2 = T(t.D_2);
  for (std::size_t k = 0; k < p.vars.size(); ++k) {
    const LayoutVariable& lv = p.vars[k];
    const std::size_t e = std::size_t(lv.element);
    switch (lv.knob) {
      case LayoutKnob::gear_ratio: v.ratio[e] = x[k]; break;
      case LayoutKnob::z_sun: zs[e] = x[k]; break;
      case LayoutKnob::z_ring: zr[e] = x[k]; break;
      case LayoutKnob::pump_displacement: v.D_1 = x[k] * units::cm3_per_rev; break;
      case LayoutKnob::motor_displacement: v.D_2 = x[k] * units::cm3_per_rev; break;
    }
  }
  for (std::size_t k = 0; k < t.planetaries.size(); ++k)
    v.i0.push_back(T((t.planetaries[k].double_planet ? 1.0 : -1.0) * zr[k] / zs[k]));
  return v;
}
template LayoutValues<double> layout_values(const LayoutDesignProblem&, const double*);
template LayoutValues<Jet> layout_values(const LayoutDesignProblem&, const Jet*);

Topology layout_with(const LayoutDesignProblem& p, const double* x) {
  Topology t = p.base;
  for (std::size_t k = 0; k < p.vars.size(); ++k) {
    const LayoutVariable& lv = p.vars[k];
    const std::size_t e = std::size_t(lv.element);
    switch (lv.knob) {
      case LayoutKnob::gear_ratio: t.gears[e].ratio = x[k]; break;
      case LayoutKnob::z_sun: t.planetaries[e].z_sun = int(std::lround(x[k])); break;
      case LayoutKnob::z_ring: t.planetaries[e].z_ring = int(std::lround(x[k])); break;
      case LayoutKnob::pump_displacement: t.D_1 = x[k] * units::cm3_per_rev; break;
      case LayoutKnob::motor_displacement: t.D_2 = x[k] * units::cm3_per_rev; break;
    }
  }
  return t;
}

void check_assembly(const LayoutDesignProblem& p, const double* x) {
  const Topology t = layout_with(p, x);
  t.validate();  // names the planetary whose teeth do not assemble
}

void check_layout(const LayoutDesignProblem& p) {
  std::vector<double> x;
  double combos = 1;
  int continuous = 0;
  for (const LayoutVariable& v : p.vars) {
    x.push_back(v.var.start);
    if (v.integer) combos *= std::floor(v.var.upper / v.step) - std::ceil(v.var.lower / v.step) + 1;
    else ++continuous;
  }
  if (combos > 1e7)
    throw std::invalid_argument(fmt::format("design.variables: {:.3g} combinations of tooth counts; at most 10^7 are enumerated", combos));
  if (p.objective == LayoutObjective::shift_targets && continuous > kMaxLayoutFree)
    throw std::invalid_argument(fmt::format("design.variables: {} continuous variables; at most {}", continuous, kMaxLayoutFree));
  if (p.require_assembly) try {
      check_assembly(p, x.data());
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(std::string("design.variables: the start does not assemble: ") + e.what());
    }
}

template <class T> TargetPoints<T> target_points(const LayoutDesignProblem& p, const LayoutValues<T>& v) {
  const Topology& t = p.base;
  const std::size_t nr = t.ranges.size();
  TargetPoints<T> out;
  const T b = T(t.motor.eps_max) * v.D_2;  // the first segment: ε_2 at its maximum
  std::vector<RangeCoefficients<T>> k;
  for (std::size_t r = 0; r < nr; ++r) k.push_back(range_coefficients(t, int(r), v));
  const std::size_t o = std::size_t(t.output);
  const auto push = [&](const T& a, const RangeCoefficients<T>& c) {
    out.eps_1.push_back(T(a / v.D_1));
    out.ratio.push_back(c.ratio(t.output, a, b));
  };
  const auto nan = [&] {
    out.eps_1.push_back(T(kNaN));
    out.ratio.push_back(T(kNaN));
  };
  // Range 1 at rest: N_a·a + N_b·b = 0 for the output.
  if (value_of(k[0].num_a[o]) != 0.0) push(T(-k[0].num_b[o] * b / k[0].num_a[o]), k[0]);
  else nan();
  // Shifts: the on-coming clutch's slip c_a·a + c_b·b = 0 in the range before.
  for (std::size_t r = 0; r + 1 < nr; ++r) {
    const int c = oncoming(t, r);
    if (c < 0) {
      nan();
      continue;
    }
    const TopoClutch& cl = t.clutches[std::size_t(c)];
    T ca = k[r].num_a[std::size_t(cl.a)], cb = k[r].num_b[std::size_t(cl.a)];
    if (cl.b != kGround) {
      ca -= k[r].num_a[std::size_t(cl.b)];
      cb -= k[r].num_b[std::size_t(cl.b)];
    }
    if (value_of(ca) != 0.0) push(T(-cb * b / ca), k[r]);
    else nan();
  }
  // The last range at the top target: N_a·a + N_b·b = R*·(D_a·a + D_b·b).
  const RangeCoefficients<T>& l = k.back();
  const double R = p.target_ratio.empty() ? kNaN : p.target_ratio.back();
  const T den = T(l.num_a[o] - R * l.den_a);
  if (std::isfinite(R) && value_of(den) != 0.0) push(T(b * T(R * l.den_b - l.num_b[o]) / den), l);
  else nan();
  return out;
}
template TargetPoints<double> target_points(const LayoutDesignProblem&, const LayoutValues<double>&);

LayoutEvaluator::LayoutEvaluator(const LayoutDesignProblem& p, std::vector<double> fixed, bool relax_integers)
    : p_(p), fixed_(std::move(fixed)) {
  for (std::size_t k = 0; k < p.vars.size(); ++k)
    if (!p.vars[k].integer || relax_integers) free_.push_back(int(k));
  if (p.objective == LayoutObjective::shift_targets && int(free_.size()) > kMaxLayoutFree)
    throw std::invalid_argument(fmt::format("{} continuous design variables; exact gradients take at most {}", free_.size(), kMaxLayoutFree));
  const Topology& t = p.base;
  if (p.shifts_in_travel)
    for (std::size_t r = 0; r + 1 < t.ranges.size(); ++r)
      info_.push_back({fmt::format("shift {} → {}: |eps_1| in travel", t.ranges[r].name, t.ranges[r + 1].name), "", kNaN, true});
  if (p.top_speed) info_.push_back({"top speed (last range)", "km/h", *p.top_speed / units::kmh, false});
  if (p.speed_law != SpeedLaw::none) {
    info_.push_back({"pump speed over the ranges", "rpm", kNaN, true});
    info_.push_back({"motor speed over the ranges", "rpm", kNaN, true});
  }
  if (p.objective != LayoutObjective::shift_targets) {
    std::size_t i = 0;
    for (const auto* pts : {&p.duty, &p.requirements})
      for (const DutyPoint& d : *pts) {
        const std::string at = d.label.empty() ? fmt::format("{}: {:.3g} km/h, {:.3g} kN", i, d.v / units::kmh, d.F / units::kN)
                                               : fmt::format("{}: {}", i, d.label);
        info_.push_back({"dp[" + at + "]", "bar", p.dp_max / units::bar, true});
        ++i;
      }
  }
}

FreeVariables LayoutEvaluator::variables() const {
  FreeVariables f;
  for (int k : free_) f.vars.push_back(p_.vars[std::size_t(k)].var);
  return f;
}

std::vector<double> LayoutEvaluator::all_values(const double* x) const {
  std::vector<double> a = fixed_;
  for (std::size_t i = 0; i < free_.size(); ++i) a[std::size_t(free_[i])] = x[i];
  return a;
}

std::vector<std::string> LayoutEvaluator::figure_names() const {
  if (p_.objective == LayoutObjective::shift_targets)
    return {"objective: shift-target error (ratio² + eps_1²)", "largest ratio error", "largest eps_1 error"};
  if (p_.objective == LayoutObjective::size) return {"objective: size V_1 + V_2 [cm3/rev]", "duty loss [kW]", "size V_1 + V_2 [cm3/rev]"};
  return {"objective: duty loss [kW]", "duty loss [kW]", "size V_1 + V_2 [cm3/rev]"};
}

template <class T> Evaluation LayoutEvaluator::kinematic(const T* x) const {
  std::vector<T> all(fixed_.begin(), fixed_.end());
  for (std::size_t i = 0; i < free_.size(); ++i) all[std::size_t(free_[i])] = x[i];
  const LayoutValues<T> v = layout_values(p_, all.data());
  const TargetPoints<T> tp = target_points(p_, v);
  Evaluation e;
  e.solved = true;
  T f(0.0);
  double err_r = 0, err_e = 0;
  const Topology& t = p_.base;
  if (p_.objective == LayoutObjective::shift_targets)
    for (std::size_t i = 0; i < tp.ratio.size(); ++i) {
      if (!std::isfinite(value_of(tp.ratio[i])) || !std::isfinite(value_of(tp.eps_1[i]))) {
        e.solved = false;
        return e;
      }
      const T dr = T(tp.ratio[i] - p_.target_ratio[i]), de = T(tp.eps_1[i] - p_.target_eps_1[i]);
      f += dr * dr + de * de;
      err_r = std::max(err_r, std::abs(value_of(dr)));
      err_e = std::max(err_e, std::abs(value_of(de)));
    }
  std::vector<T> g;
  if (p_.shifts_in_travel)
    for (std::size_t s = 1; s + 1 < tp.eps_1.size(); ++s) {
      const T& eps = tp.eps_1[s];
      const double bound = value_of(eps) >= 0 ? t.pump.eps_max : -t.pump.eps_min;
      e.value.push_back(std::abs(value_of(eps)));
      e.bound.push_back(bound);
      // (ε/bound)² − 1: smooth where |ε| is not, the same sign.
      g.push_back(std::isfinite(value_of(eps)) ? T(eps * eps / (bound * bound) - 1.0) : T(1.0));
    }
  if (p_.top_speed) {
    // The last range's highest ratio over the settings path's corners (σ = 0, 1, 2).
    const RangeCoefficients<T> k = range_coefficients(t, int(t.ranges.size()) - 1, v);
    T best(-std::numeric_limits<double>::infinity());
    for (double sigma : {0.0, 1.0, 2.0}) {
      const Settings st = settings_at(t, sigma);
      const T R = k.ratio(t.output, T(st.eps_1 * v.D_1), T(st.eps_2 * v.D_2));
      if (std::isfinite(value_of(R)) && value_of(R) > value_of(best)) best = R;
    }
    const double R_top = *p_.top_speed * p_.final_drive / p_.wheel_radius / p_.omega_e;
    e.value.push_back(value_of(best) * p_.omega_e * p_.wheel_radius / p_.final_drive / units::kmh);
    e.bound.push_back(*p_.top_speed / units::kmh);
    g.push_back(T(1.0 - best / R_top));
  }
  if (p_.speed_law != SpeedLaw::none) {
    // Each unit's highest speed over the ranges at the corners of the settings path, where
    // a linear-fractional speed has its extremes on each segment (no pole on a bounded path).
    Requirements q;
    q.speed_law = p_.speed_law;
    for (const TopoUnit* u : {&t.pump, &t.motor}) {
      T top(0.0);
      for (std::size_t r = 0; r < t.ranges.size(); ++r) {
        const RangeCoefficients<T> k = range_coefficients(t, int(r), v);
        for (double sigma : {0.0, 1.0, 2.0}) {
          const Settings st = settings_at(t, sigma);
          const T w = T(k.ratio(u->shaft, T(st.eps_1 * v.D_1), T(st.eps_2 * v.D_2)) * p_.omega_e);
          const double aw = std::abs(value_of(w));
          if (std::isfinite(aw) && aw > std::abs(value_of(top))) top = value_of(w) < 0 ? T(-w) : w;
        }
      }
      const bool pump = u == &t.pump;
      const T rated = rated_speed(q, pump, T((pump ? v.D_1 : v.D_2) / units::cm3_per_rev));
      e.value.push_back(value_of(top) / units::rpm);
      e.bound.push_back(value_of(rated) / units::rpm);
      g.push_back(T(top / rated - 1.0));
    }
  }
  e.objective = value_of(f);
  e.figures = {e.objective, err_r, err_e};
  for (const T& gi : g) e.g.push_back(value_of(gi));
  if constexpr (!std::is_same_v<T, double>) set_derivatives(e, f, g, n());
  return e;
}

bool LayoutEvaluator::solve_points(const double* x, Topology& t, std::vector<std::pair<OperatingPoint<double>, std::string>>& out) const {
  const std::vector<double> all = all_values(x);
  RangeSet set;
  try {
    t = layout_with(p_, all.data());
    t.validate();
    set = range_set(t);
  } catch (const std::invalid_argument&) {
    return false;  // not a layout: no solution
  }
  Transmission<double> u = p_.units;
  u.unit_1.displacement = t.D_1;
  u.unit_2.displacement = t.D_2;
  out.clear();
  for (const auto* pts : {&p_.duty, &p_.requirements})
    for (const DutyPoint& d : *pts) {
      int r = -1;
      const OperatingPoint<double> op = solve_chosen(set, p_.range_choice, u, d.omega_e > 0 ? d.omega_e : p_.omega_e,
                                                     d.v * p_.final_drive / p_.wheel_radius, Load::output_torque,
                                                     d.F * p_.wheel_radius / p_.final_drive, SolverOptions{}, &r);
      out.push_back({op, r < 0 ? "" : set.names[std::size_t(r)]});
    }
  return true;
}

Evaluation LayoutEvaluator::duty(const double* x) const {
  Evaluation e;
  Topology t;
  std::vector<std::pair<OperatingPoint<double>, std::string>> pts;
  if (!solve_points(x, t, pts)) return e;
  double loss = 0, weight = 0;
  std::vector<double> g_dp;
  std::size_t i = 0;
  for (const auto* list : {&p_.duty, &p_.requirements})
    for (const DutyPoint& d : *list) {
      const OperatingPoint<double>& op = pts[i++].first;
      const int st = int(op.status);
      if (st & status::unsolved) return Evaluation{};
      loss += d.weight * (op.P_in - op.P_out);
      weight += d.weight;
      e.value.push_back(std::abs(op.dp) / units::bar);
      e.bound.push_back(p_.dp_max / units::bar);
      // Beyond the units' travel the point is not reachable: violated by 0.05 plus ten times
      // the settings' excess (graded, so that a solver sees the way back).
      double excess = 0;
      if (st & status::eps_range) {
        const TopoUnit &a = t.pump, &b = t.motor;
        excess = std::max({op.eps_1 - a.eps_max, a.eps_min - op.eps_1, op.eps_2 - b.eps_max, b.eps_min - op.eps_2, std::abs(op.s) - 2.0, 0.0});
      }
      const double g_p = std::abs(op.dp) / p_.dp_max - 1.0;
      g_dp.push_back((st & status::eps_range) ? std::max(g_p, 0.0) + 0.05 + 10.0 * excess : g_p);
    }
  e.solved = true;
  e.loss_kW = weight > 0 ? loss / weight / units::kW : 0.0;
  e.size_cm3 = (t.D_1 + t.D_2) / units::cm3_per_rev;
  e.objective = p_.objective == LayoutObjective::size ? e.size_cm3 : e.loss_kW;
  e.figures = {e.objective, e.loss_kW, e.size_cm3};
  // The kinematic constraints first (their order in info_), then Δp.
  const Evaluation k = kinematic(x);
  e.g = k.g;
  e.g.insert(e.g.end(), g_dp.begin(), g_dp.end());
  e.value.insert(e.value.begin(), k.value.begin(), k.value.end());
  e.bound.insert(e.bound.begin(), k.bound.begin(), k.bound.end());
  return e;
}

std::vector<std::pair<OperatingPoint<double>, std::string>> LayoutEvaluator::points(const double* x) const {
  Topology t;
  std::vector<std::pair<OperatingPoint<double>, std::string>> out;
  solve_points(x, t, out);
  return out;
}

Evaluation LayoutEvaluator::evaluate(const double* x, bool derivatives) const {
  HMT_DISPATCH(layout_evaluate, *this, x, derivatives);
  if (p_.objective == LayoutObjective::shift_targets) {
    if (!derivatives) return kinematic(x);
    std::vector<Jet> xj(free_.size());
    for (std::size_t i = 0; i < free_.size(); ++i) xj[i] = Jet(x[i], int(i));
    return kinematic(xj.data());
  }
  Evaluation e = duty(x);
  if (!derivatives || !e.solved) return e;
  // Central differences: the range choice and the loss patterns make the duty loss
  // piecewise smooth; steps of 1e-6 relative.
  const int n = this->n();
  std::vector<double> xp(x, x + n);
  e.d_objective.assign(std::size_t(n), 0.0);
  e.d_g.assign(e.g.size() * std::size_t(n), 0.0);
  for (int i = 0; i < n; ++i) {
    const double h = 1e-6 * std::max(1.0, std::abs(x[i]));
    xp[std::size_t(i)] = x[i] + h;
    const Evaluation a = duty(xp.data());
    xp[std::size_t(i)] = x[i] - h;
    const Evaluation b = duty(xp.data());
    xp[std::size_t(i)] = x[i];
    if (!a.solved || !b.solved) continue;
    e.d_objective[std::size_t(i)] = (a.objective - b.objective) / (2 * h);
    for (std::size_t j = 0; j < e.g.size(); ++j) e.d_g[j * std::size_t(n) + std::size_t(i)] = (a.g[j] - b.g[j]) / (2 * h);
  }
  return e;
}

}  // namespace hmt::design


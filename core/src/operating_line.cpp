// Fuel maps, the minimum-fuel operating line and the engine speed plan of a trace
// (fuel_map.hpp, operating_line.hpp, engine_speed_plan.hpp).
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>

#include "hmt/engine_speed_plan.hpp"
#include "hmt/options.hpp"
#include "hmt/steady_state.hpp"
#include "hmt/units.hpp"

namespace hmt {

void FuelMap::validate(const std::string& what) const {
  const auto axis = [&](const std::vector<double>& a, const char* name) {
    if (a.size() < 2) throw std::invalid_argument(fmt::format("{}: the {} axis needs at least two points", what, name));
    for (std::size_t k = 0; k < a.size(); ++k) {
      if (!std::isfinite(a[k])) throw std::invalid_argument(fmt::format("{}: {} point {} is not finite", what, name, k + 1));
      if (k > 0 && !(a[k] > a[k - 1]))
        throw std::invalid_argument(fmt::format("{}: {} point {} at {} does not follow {}", what, name, k + 1, a[k], a[k - 1]));
    }
  };
  axis(speed, "speed");
  axis(torque, "torque");
  if (z.size() != speed.size() * torque.size())
    throw std::invalid_argument(fmt::format("{}: {} values for a {}×{} grid", what, z.size(), speed.size(), torque.size()));
  for (std::size_t k = 0; k < z.size(); ++k) {
    const bool ok = std::isfinite(z[k]) && (basis == Basis::bsfc ? z[k] > 0.0 : z[k] >= 0.0);
    if (!ok)
      throw std::invalid_argument(fmt::format("{}: value {} ({}) must be finite and {}", what, k + 1, z[k],
                                              basis == Basis::bsfc ? "> 0 (a BSFC)" : "≥ 0 (a fuel rate)"));
  }
}

double OperatingLine::speed_at(double P) const {
  if (power.empty()) return 0.0;
  if (P <= power.front()) return speed.front();
  if (P >= power.back()) return speed.back();
  const std::size_t k = std::size_t(std::upper_bound(power.begin(), power.end(), P) - power.begin());
  const double a = (P - power[k - 1]) / (power[k] - power[k - 1]);
  return speed[k - 1] + a * (speed[k] - speed[k - 1]);
}

OperatingLine min_fuel_line(const EngineDynamics& e, double omega_lo, double omega_hi, int n_power, double speed_step) {
  if (!e.fuel_map) throw std::invalid_argument("the operating line needs the engine's fuel map");
  if (!(omega_lo < omega_hi) || !(speed_step > 0.0) || n_power < 3)
    throw std::invalid_argument(fmt::format("operating line: speed range [{}, {}] rad/s, step {}, {} powers", omega_lo,
                                            omega_hi, speed_step, n_power));
  const FuelMap& m = *e.fuel_map;
  const double lo = std::max(omega_lo, m.speed.front()), hi = std::min(omega_hi, m.speed.back());
  if (!(lo < hi))
    throw std::invalid_argument(fmt::format("operating line: the speed range {:.0f}–{:.0f} rpm is outside the fuel map's "
                                            "{:.0f}–{:.0f} rpm",
                                            omega_lo / units::rpm, omega_hi / units::rpm, m.speed.front() / units::rpm,
                                            m.speed.back() / units::rpm));
  // The scan by count (a step below the speeds' round-off would not advance), at most 10⁵ speeds.
  const double steps = std::min(std::ceil((hi - lo) / speed_step), 1e5);
  std::vector<double> w;
  for (int i = 0; i < int(steps); ++i) w.push_back(lo + (hi - lo) * double(i) / steps);
  w.push_back(hi);
  for (double x : m.speed)
    if (x > lo && x < hi) w.push_back(x);
  std::sort(w.begin(), w.end());
  w.erase(std::unique(w.begin(), w.end()), w.end());
  const double T_min = m.torque.front(), T_top = m.torque.back();
  const auto T_max = [&](double x) { return std::min(e.full_load_torque(x), T_top); };
  double P_top = 0.0;
  for (double x : w) P_top = std::max(P_top, T_max(x) * x);
  if (!(P_top > T_min * lo)) throw std::invalid_argument("operating line: the engine gives no power within its fuel map");
  OperatingLine line;
  std::vector<double> cand;
  for (int k = 1; k < n_power; ++k) {
    const double P = P_top * double(k) / double(n_power - 1);
    cand.clear();
    for (std::size_t i = 0; i < w.size(); ++i) {
      cand.push_back(w[i]);
      // Where the full-load bound (T_max(ω)·ω = P) falls between two scan speeds, its speed.
      if (i + 1 < w.size()) {
        const double g0 = T_max(w[i]) * w[i] - P, g1 = T_max(w[i + 1]) * w[i + 1] - P;
        if ((g0 < 0.0) != (g1 < 0.0)) {
          double a = w[i], b = w[i + 1];
          for (int it = 0; it < 60; ++it) {
            const double c = 0.5 * (a + b);
            ((T_max(c) * c - P < 0.0) == (g0 < 0.0) ? a : b) = c;
          }
          cand.push_back(g0 < 0.0 ? b : a);  // the feasible side
        }
      }
    }
    const double w_Tmin = P / T_min;  // where T = P/ω reaches the map's lowest row
    if (w_Tmin > lo && w_Tmin < hi) cand.push_back(w_Tmin);
    double best = std::numeric_limits<double>::infinity(), best_w = 0.0;
    for (double x : cand) {
      const double T = P / x;
      if (T < T_min * (1 - 1e-12) || T > T_max(x) * (1 + 1e-12)) continue;
      const double f = m.rate(x, T);
      if (f < best) {
        best = f;
        best_w = x;
      }
    }
    if (!std::isfinite(best)) continue;
    // Refine within the scan's step on either side: a finer scan, then golden section (the
    // map is bilinear in a cell, so along T = P/ω its minimum may lie between scan speeds).
    const auto fuel_at = [&](double x) {
      const double T = P / x;
      if (x < lo || x > hi || T < T_min * (1 - 1e-12) || T > T_max(x) * (1 + 1e-12)) return std::numeric_limits<double>::infinity();
      return m.rate(x, T);
    };
    double a = best_w - speed_step, b = best_w + speed_step;
    const double fine = (b - a) / 64;
    for (int i = 0; i <= 64; ++i)
      if (const double f = fuel_at(a + fine * i); f < best) {
        best = f;
        best_w = a + fine * i;
      }
    a = best_w - fine;
    b = best_w + fine;
    const double g = 0.5 * (std::sqrt(5.0) - 1.0);
    for (int it = 0; it < 40; ++it) {
      const double c = b - g * (b - a), d = a + g * (b - a);
      (fuel_at(c) < fuel_at(d) ? b : a) = (fuel_at(c) < fuel_at(d) ? d : c);
    }
    if (const double f = fuel_at(0.5 * (a + b)); f < best) {
      best = f;
      best_w = 0.5 * (a + b);
    }
    line.power.push_back(P);
    line.speed.push_back(best_w);
    line.torque.push_back(P / best_w);
    line.fuel_rate.push_back(best);
  }
  if (line.power.size() < 2) throw std::invalid_argument("operating line: fewer than two powers are feasible");
  return line;
}

void EngineControl::validate() const {
  if (strategy == Strategy::set_speed) return;
  require_option(std::isfinite(omega_lo) && omega_lo > 0.0, "control.omega_lo", omega_lo, "must be finite and > 0");
  require_option(std::isfinite(omega_hi) && omega_hi > omega_lo, "control.omega_hi", omega_hi, "must be above omega_lo");
  require_option(std::isfinite(rate) && rate > 0.0, "control.rate", rate, "must be finite and > 0");
  require_option(std::isfinite(reserve) && reserve >= 0.0 && reserve <= 1.0, "control.reserve", reserve, "must be in [0, 1]");
  require_option(line.power.size() >= 2, "control.line", double(line.power.size()), "needs the operating line (≥ 2 powers)");
}

PiecewiseLinear plan_engine_speed(const PowertrainSpec<double>& machine, const WorkCycle& cycle, const EngineControl& control) {
  if (!cycle.trace) throw std::invalid_argument("the engine speed plan follows a trace");
  control.validate();
  constexpr double dt = 0.1;
  const std::size_t n = std::size_t(std::ceil(cycle.t_end / dt - 1e-9)) + 1;
  PiecewiseLinear plan;
  plan.x.resize(n);
  plan.y.resize(n);
  with_powertrain(machine, [&](const auto& pt) {
    SolverOptions so;
    so.sign_smoothing = pt.smoothing;
    const SteadyStateKernel<std::decay_t<decltype(pt.circuit)>, std::decay_t<decltype(pt.loss_1)>,
                            std::decay_t<decltype(pt.loss_2)>, double>
        k{pt.circuit, pt.loss_1, pt.loss_2, pt.D_1, pt.D_2, std::numeric_limits<double>::infinity(),
          std::numeric_limits<double>::infinity(), {}, so};
    const double i_fr = pt.vehicle.final_drive, r_w = pt.vehicle.wheel_radius;
    // The inertia the output shaft accelerates (the vehicle's mass is in m_oo unless the tyre slips).
    const double J_out = pt.m_oo + (pt.vehicle.tyre.slip ? pt.vehicle.mass * r_w * r_w / (i_fr * i_fr) : 0.0);
    // The output speed per unit engine speed at the top of the settings' travel less the
    // driver's margin (ε_1 = 1, ε_2 = 0.1; lossless), and 3 % for the losses: ω_e ≥ |ω_o|/R_top.
    const double R_top = std::abs(lossless_output_speed(pt.circuit, 1.0, pt.D_1, 0.1 * pt.D_2)) / 1.03;
    const double p_relief = pt.loop.relief_pressure;
    const EngineDynamics& e = pt.engine;
    const double w_lo = control.omega_lo, w_hi = control.omega_hi;
    const double P_acc_idle = e.accessory_torque(w_lo) * w_lo;
    for (std::size_t j = 0; j < n; ++j) {
      const double t = std::min(double(j) * dt, cycle.t_end);
      const double t_ff = t + cycle.driver.preview;
      const double v = cycle.trace->speed(t_ff);
      const double a = (cycle.trace->speed(t_ff + 0.25) - cycle.trace->speed(t_ff - 0.25)) / 0.5;
      const double w_o = v * i_fr / r_w;
      const double w_min = std::min(std::max(std::abs(w_o) / R_top, w_lo), w_hi);
      Commands<double> c{};
      c.grade = cycle.schedules.grade(t);
      c.load_force = cycle.schedules.load_force(t);
      const double M_load = pt.steady_load_torque(v, c) + J_out * a * i_fr / r_w;
      const double P_out = M_load * w_o;
      double w = std::max(control.line.speed_at(P_acc_idle), w_min);
      if (P_out > 0.0 && std::abs(v) > pt.vehicle.still_speed) {
        double P_e = P_out / 0.85 + P_acc_idle;
        for (int it = 0; it < 3; ++it) {
          w = std::clamp(std::max(control.line.speed_at(P_e * (1.0 + control.reserve)), w_min), w_lo, w_hi);
          const OperatingPoint<double> op = k.inverse(w, w_o, Load::output_torque, M_load);
          const double P_acc = e.accessory_torque(w) * w;
          P_e = (op.status == 0.0 && std::isfinite(op.M_e) ? op.M_e * w : P_out / 0.8) + P_acc;
        }
        w = std::clamp(std::max(control.line.speed_at(P_e * (1.0 + control.reserve)), w_min), w_lo, w_hi);
        // With its losses the transmission may need more: a steady point, and the loop below
        // its relief setting.
        // Where no speed keeps the loop below it (a launch on its torque limit), the line's.
        const double w_line = w;
        for (; w < w_hi; w += 20.0 * units::rpm) {
          const OperatingPoint<double> op = k.inverse(w, w_o, Load::output_torque, M_load);
          if (op.status == 0.0 && std::abs(op.dp) <= 0.9 * p_relief) break;
        }
        if (w >= w_hi) w = w_line;
      }
      plan.x[j] = double(j) * dt;
      plan.y[j] = std::clamp(w, w_lo, w_hi);
    }
  });
  // Rate limits: rise early enough (backwards), fall no faster than the rate (forwards).
  const double dw = control.rate * dt;
  for (std::size_t j = n - 1; j-- > 0;) plan.y[j] = std::max(plan.y[j], plan.y[j + 1] - dw);
  for (std::size_t j = 1; j < n; ++j) plan.y[j] = std::max(plan.y[j], plan.y[j - 1] - dw);
  return plan;
}

WorkCycle with_engine_plan(const PowertrainSpec<double>& machine, const WorkCycle& cycle) {
  if (cycle.control.strategy != EngineControl::Strategy::operating_line) return cycle;
  WorkCycle c = cycle;
  c.schedules.engine_speed = plan_engine_speed(machine, cycle, cycle.control);
  return c;
}

}  // namespace hmt

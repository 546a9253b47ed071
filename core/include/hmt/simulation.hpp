#pragma once
// Time simulation of the dynamic powertrain (powertrain.hpp) over a work cycle
// (work_cycle.hpp) with TR-BDF2 (tr_bdf2.hpp) at a fixed step, and the energy audit.
//
// Templated on the scalar: double for runs, ceres::Jet for exact gradients of cycle
// totals with respect to the design (the Jets go through every step). The run returns
// the totals and, at every output interval, a row of the time series.
#include <algorithm>
#include <atomic>
#include <functional>
#include <string>
#include <vector>

#include "hmt/options.hpp"
#include "hmt/powertrain.hpp"
#include "hmt/steady_state.hpp"
#include "hmt/tr_bdf2.hpp"
#include "hmt/work_cycle.hpp"

namespace hmt {

inline constexpr double kInfinity = std::numeric_limits<double>::infinity();

struct SimulationOptions {
  // dynamic: the forward-facing model integrated in time (below); quasi_static: the trace
  // worked back to the engine on its own grid (quasi_static.hpp). The data runs (simulate of
  // a PowertrainSpec, simulate_batch) dispatch on it.
  enum class Method { dynamic, quasi_static } method = Method::dynamic;
  double quasi_static_step = 0.0;  // [s] the quasi-static grid; 0: the trace's own
  IntegratorOptions integrator{};
  double output_interval = 0.1;   // [s], a whole number of steps; 0: no time series
  std::function<void(double)> progress;  // called with the fraction done (about 100 times a run)
  const std::atomic<bool>* cancel = nullptr;
  void validate() const;  // throws OptionError
};

// The time-series columns, in order: name with its unit, and the SI value of one unit
// (a row holds SI values; a writer divides by `unit`).
struct SeriesColumn {
  std::string name;
  double unit;
};
std::vector<SeriesColumn> series_columns();
std::string integration_failure_message(double t, double h, int halvings);

// no_start: start = steady and the commands at t = 0 have no steady point (batch runs; a
// single run throws std::invalid_argument instead).
enum class SimulationStatus { ok, integrator_failure, interrupted, no_start };
const char* to_string(SimulationStatus s);

// What keeps a machine from following its trace, at a step end where it lags the trace
// (in the trace's direction) by more than kLagThreshold: the engine at full load (the
// governor's raw output ≥ 1), the relief valve open, the driver's setting at the end of its
// travel, a unit above its rated speed (max_speed_rpm, where the machine states one), the
// loop in its pressure cut-off's band (hydraulic_loop.hpp).
namespace limit {
enum : int { engine_full_load, relief_valve, settings_travel, unit_overspeed, pressure_cutoff, count };
}
inline constexpr int kLimits = limit::count;
inline constexpr double kLagThreshold = 0.5 / 3.6;  // [m/s]
const char* limit_name(int k);

// Totals of a run (SI). E[k] are the integrals of powertrain.hpp's energy list.
template <class V> struct CycleTotals {
  double t_end = 0;
  std::array<V, kQuadratures> E{};
  V kinetic_start{}, kinetic_end{}, hydraulic_start{}, hydraulic_end{};
  V loss_total{}, loss_transmission{};
  V residual{};          // E_engine − (ΔKE + ΔE_hyd + W + Σ losses)
  V eta_cycle{};         // 1 − transmission losses / energy into the transmission (from either end)
  V speed_error_sq{};    // ∫ (v − v_ref)² dt (trace only)
  V trace_distance{};    // ∫ |v_ref| dt: the trace's path length
  // Trace only, at step ends (each counts its step): time lagging the trace by more than
  // kLagThreshold, and within it the time each cause of limit::… holds; the path rolled
  // against the trace's direction (|v| above the vehicle's still speed).
  double lag_time = 0;
  std::array<double, kLimits> limited_time{};
  double rollback = 0;   // [m]
  // At step ends where no limit holds (where the machine can follow): their time and Σ e²·dt.
  double free_time = 0, free_error_sq = 0;
  // With a fuel map, at step ends: the time the engine is fuelled (brake power > 0), and within
  // it the time at a point outside the map (its edge values then stand in: fuel_status).
  double fuelled_time = 0, fuel_outside_time = 0;
  double dp_max = 0, omega_1_max = 0, omega_2_max = 0, relief_flow_max = 0;  // at step ends
  double speed_error_max = 0;  // [m/s]
  double omega_e_min = 0;
  // The same peaks as V, taken at the step end where each double peak is (a Jet's derivative
  // of a peak is that of its value there; for lanes, the doubles above).
  V peak_dp{}, peak_speed_error{}, peak_omega_1{}, peak_omega_2{};
};

template <class V> struct SimulationResult {
  SimulationStatus status = SimulationStatus::ok;
  std::string message;  // what failed, and when
  CycleTotals<V> totals;
  IntegratorStats stats;
  std::vector<SeriesColumn> columns;  // of the time series
  std::vector<double> rows;          // row-major, columns.size() per row
  bool ok() const { return status == SimulationStatus::ok; }
};



// The cycle's time functions at one instant (NaN v_ref, v_ff without a trace; v_ff the
// trace's speed the driver's preview ahead).
struct CycleInputs {
  double omega_set, load_force, grade, brake, eps_1, eps_2, v_ref, v_ff;
};
inline CycleInputs cycle_inputs(const WorkCycle& c, double t) {
  const Schedules& s = c.schedules;
  const bool trace = bool(c.trace);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  return {s.engine_speed(t), s.load_force(t), s.grade(t), s.brake(t), trace ? 0.0 : s.eps_1(t), trace ? 0.0 : s.eps_2(t),
          trace ? c.trace->speed(t) : nan, trace ? c.trace->speed(t + c.driver.preview) : nan};
}

// The commands of a cycle with inputs `in` in state y.
template <class PT, class V> Commands<V> cycle_commands(const PT& pt, const WorkCycle& c, const CycleInputs& in, const V* y) {
  using num::constant;
  Commands<V> m;
  m.omega_set = constant<V>(in.omega_set);
  m.load_force = constant<V>(in.load_force);
  m.grade = constant<V>(in.grade);
  m.driver_rate = constant<V>(0.0);
  m.travel = constant<V>(0.0);
  m.cutoff = constant<V>(0.0);
  if (!c.trace) {
    m.eps_1 = constant<V>(in.eps_1);
    m.eps_2 = constant<V>(in.eps_2);
    m.brake = constant<V>(in.brake);
    return m;
  }
  // The driver of work_cycle.hpp: one PI demand, split between driveline and brakes.
  const Driver& d = c.driver;
  const double v_ref = in.v_ref;
  // The direction of travel the driver heads for: the previewed trace's, so that it turns
  // where the previewed trace leaves a standstill, with the vehicle held (the switch then
  // moves no command).
  const double dir = in.v_ff < 0.0 || (in.v_ff == 0.0 && v_ref < 0.0) ? -1.0 : 1.0;
  const V zero = constant<V>(0.0), one = constant<V>(1.0);
  const V v = y[state::v], w_e = y[state::omega_e];
  const V err = V(v_ref - v);
  // Lossless feed-forward at the engine's speed, or its set speed while it droops below it.
  const double i_fr = pt.vehicle.final_drive, r_w = pt.vehicle.wheel_radius;
  const V w_ff = num::max(w_e, m.omega_set);
  const auto lossless = [&](const V& w_o) { return pt.lossless_schedule(w_ff, w_o); };
  const V s_ff = lossless(constant<V>(in.v_ff * i_fr / r_w));
  // The demand in the direction of travel; the integral z_v is kept in that direction too, so
  // that what it has learnt (the leakage to make up) carries over a reversal.
  const V e_t = V(dir * err);
  const V demand = V(e_t + y[state::driver] / d.k_p);
  // The driveline's braking band, fading as the back-driven engine overspeeds.
  const V over = V(V(w_e - m.omega_set) / V(d.overspeed * m.omega_set));
  const V fade = num::clamp(V(one - over), zero, one);
  const V band = V(d.brake_tolerance * fade);
  // Holding: where the trace, now and previewed, and the vehicle are slower than v_hold; and
  // against rolling back (full at 0.5·v_hold against the trace's direction).
  const double trace_still = std::clamp(1.0 - std::max(std::abs(v_ref), std::abs(in.v_ff)) / d.hold_speed, 0.0, 1.0);
  const V hold_stop = V(num::clamp(V(one - V(num::abs(v) / d.hold_speed)), zero, one) * trace_still);
  const V hold_back = num::clamp(V(V(-dir * v) / (0.5 * d.hold_speed)), zero, one);
  const V hold = num::max(hold_stop, hold_back);
  V drive = num::max(demand, V(-band));
  drive = V(drive - hold * num::max(drive, zero));
  V s_raw = V(s_ff + V(dir * d.k_p) * drive);
  const V brake_raw = V(d.k_brake * num::max(V(V(-demand) - band), zero));
  // No drive while braking: as the demand falls through the band the setting is capped, fully
  // where the brakes come on, at the zero-drive one — the lossless setting at the vehicle's own
  // speed (the feed-forward's preview may lead it) less 0.01, the margin its losses need to
  // be sure of carrying power back — a margin that fades with the band, so that an engine at
  // its motoring limit is driven back no harder than the losses of the zero-drive setting.
  const V s_lossless = lossless(V(v * (i_fr / r_w)));
  const V s_zero = V(s_lossless - V((dir * 0.01) * fade));
  const V cap = num::clamp(V(V(-demand) / num::max(band, constant<V>(1e-3))), zero, one);
  s_raw = V(s_raw - V(dir * cap) * num::max(V(dir * V(s_raw - s_zero)), zero));
  // And no harder engine braking than the engine takes: as it overspeeds the setting's floor
  // rises to the lossless one at the vehicle's speed (0.5 below it at the set speed), so that
  // the feed-forward of a decelerating trace cannot drive the engine past its motoring limit.
  const V s_floor = V(s_lossless - V((dir * 0.5) * fade));
  s_raw = V(s_raw + dir * num::max(V(dir * V(s_floor - s_raw)), zero));
  // The pressure cut-off takes the setting's lead over the lossless one at the units' speeds
  // back as the loop pressure rises through its band (hydraulic_loop.hpp) — the lead that
  // would raise the pressure further (its flow mismatch Q_1 − Q_2 of the pressure's sign),
  // not one that lowers it. (Both meet at the lossless setting: the command stays continuous.)
  if (pt.loop.has_cutoff()) {
    const UnitSpeeds<V> w = unit_speeds(pt.circuit, w_e, y[state::omega_o]);
    const V s_units = pt.lossless_schedule(w);
    const V s_c = num::clamp(s_raw, constant<V>(-2.0), constant<V>(2.0));
    const V mismatch = V(V(pt.D_1 * V(schedule_eps_1(s_c) * w.omega_1)) - V(pt.D_2 * V(schedule_eps_2(s_c) * w.omega_2)));
    m.cutoff = num::select(num::ge(V(mismatch * y[state::dp]), zero), pt.loop.cutoff(y[state::dp]), zero);
    s_raw = V(s_raw - m.cutoff * V(s_raw - s_units));
  }
  const V s_cmd = num::clamp(s_raw, constant<V>(d.s_min), constant<V>(2.0));
  m.eps_1 = schedule_eps_1(s_cmd);
  m.eps_2 = schedule_eps_2(s_cmd);
  m.travel = V(s_raw - s_cmd);
  // Anti-windup: no growth while the engine is at full load or the loop at its relief
  // setting or its cut-off (σ), back-calculation at the ends of the travel and of the brakes, none holding.
  const V u_raw = pt.engine.governor_raw(w_e, m.omega_set, y[state::governor]);
  V sigma = num::clamp(V(V(u_raw - 1.0) / 0.05), zero, one);
  const double p_c = pt.loop.relief_pressure;
  if (p_c < kInfinity)
    sigma = num::max(sigma, num::clamp(V(V(num::abs(y[state::dp]) - p_c) / (0.02 * p_c)), zero, one));
  sigma = num::max(sigma, num::min(V(10.0 * m.cutoff), one));  // stopped a tenth into the cut-off's band
  V rate = V(d.k_i * V(V(e_t - sigma * num::max(e_t, zero)) * V(one - hold)));
  rate = V(rate + V(dir * V(s_cmd - s_raw)) / d.t_antiwindup);
  if (d.k_brake > 0.0) rate = V(rate + (d.k_p / (d.k_brake * d.t_antiwindup)) * num::max(V(brake_raw - one), zero));
  m.driver_rate = rate;
  // The brakes wait for the actuators: full once the actual settings are at the zero-drive
  // one (s = ε_1 + sgn(ε_1)·(1 − ε_2), the control law inverted), none 0.05 above it; so does
  // the standstill hold but where the vehicle is at rest (below 0.5·v_hold), and not the hold
  // against rolling back (the vehicle then runs backwards: the transmission cannot drive it).
  const V e_1 = pt.actuator_1.ideal() ? m.eps_1 : y[state::eps_1];
  const V e_2 = pt.actuator_2.ideal() ? m.eps_2 : y[state::eps_2];
  const V s_act = V(e_1 + V(num::sgn(e_1) * V(one - e_2)));
  const V gate = num::clamp(V(one - V(dir * V(s_act - s_zero)) / 0.05), zero, one);
  const V rest = num::clamp(V(one - V(num::abs(v) / (0.5 * d.hold_speed))), zero, one);
  const V held = V(hold_stop * num::max(gate, rest));
  m.brake = num::max(num::max(num::max(V(num::min(brake_raw, one) * gate), held), hold_back), constant<V>(in.brake));
  return m;
}
template <class PT, class V> Commands<V> cycle_commands(const PT& pt, const WorkCycle& c, double t, const V* y) {
  return cycle_commands(pt, c, cycle_inputs(c, t), y);
}

// The powertrain and its cycle as the integrator's system.
template <class PT> struct CycleSystem {
  static constexpr int kN = kStates, kQ = kQuadratures + 2;  // + ∫(v − v_ref)², ∫v_ref
  const PT& pt;
  const WorkCycle& cycle;
  double scale(int i) const {
    switch (i) {
      case state::omega_e: case state::omega_o: return 100.0;
      case state::v: return 10.0;
      case state::dp: return 1e7;
      default: return 1.0;
    }
  }
  // The inputs at the last time asked for: the integrator evaluates each stage time many times.
  mutable double cached_t = std::numeric_limits<double>::quiet_NaN();
  mutable CycleInputs cached{};
  const CycleInputs& inputs(double t) const {
    if (!(t == cached_t)) {
      cached = cycle_inputs(cycle, t);
      cached_t = t;
    }
    return cached;
  }
  template <class V> void f(double t, const V* y, V* dy, V* dq) const {
    const CycleInputs& in = inputs(t);
    const Commands<V> c = cycle_commands(pt, cycle, in, y);
    pt.rates(y, c, dy, dq);
    if (!dq) return;
    if (cycle.trace) {
      const double v_ref = in.v_ref;
      const V e = V(y[state::v] - v_ref);
      dq[kQuadratures] = V(e * e);
      dq[kQuadratures + 1] = num::constant<V>(std::abs(v_ref));
    } else {
      dq[kQuadratures] = dq[kQuadratures + 1] = num::constant<V>(0.0);
    }
  }
};

// The initial state: engine at the set speed with the governor holding it unloaded,
// vehicle at its start speed with the output shaft rolling with it, no pressure,
// settings at their commands. With start = steady, the operating point of the commands
// at t = 0 instead; a lane without one throws std::invalid_argument.
template <class PT, class V> std::array<V, kStates> initial_state(const PT& pt, const WorkCycle& c) {
  using num::constant;
  constexpr int L = detail::lanes_of<V>;
  std::array<V, kStates> y{};
  const double w_set = c.schedules.engine_speed(0.0);
  const double v0 = c.trace ? c.trace->speed(0.0) : c.v_start;
  for (auto& v : y) v = constant<V>(0.0);
  y[state::omega_e] = constant<V>(w_set);
  y[state::v] = constant<V>(v0);
  y[state::omega_o] = constant<V>(v0 * pt.vehicle.final_drive / pt.vehicle.wheel_radius);
  const Commands<V> m = cycle_commands(pt, c, 0.0, y.data());
  y[state::eps_1] = m.eps_1;
  y[state::eps_2] = m.eps_2;
  const EngineDynamics& e = pt.engine;
  // Fuel fraction that holds engine speed w with the circuit taking M_in.
  const auto fuel_for = [&](const V& w, const V& M_in) {
    const V need = V(M_in + e.accessory_torque(w) + e.drag_torque(w));
    const V span = V(e.full_load_torque(w) + e.drag_torque(w));
    return num::clamp(V(need / span), constant<V>(0.0), constant<V>(1.0));
  };
  V u0 = fuel_for(y[state::omega_e], constant<V>(0.0));
  if (c.start == WorkCycle::Start::steady) {
    // Fixed point over the load (which depends on the speed) and the governor's droop.
    SolverOptions so;
    so.sign_smoothing = pt.smoothing;
    using P = decltype(pt.D_1);
    const SteadyStateKernel<decltype(pt.circuit), decltype(pt.loss_1), decltype(pt.loss_2), P> k{
        pt.circuit, pt.loss_1, pt.loss_2, pt.D_1, pt.D_2, constant<P>(kInfinity), constant<P>(kInfinity), {}, so};
    const double i_fr = pt.vehicle.final_drive, r_w = pt.vehicle.wheel_radius;
    V w_e = y[state::omega_e];
    V v = V(lossless_output_speed(pt.circuit, constant<V>(w_set), V(m.eps_1 * pt.D_1), V(m.eps_2 * pt.D_2)) * (r_w / i_fr));
    OperatingPoint<V> op;
    for (int it = 0; it < 30; ++it) {
      op = k.forward(w_e, m.eps_1, m.eps_2, Load::output_torque, pt.steady_load_torque(v, m));
      for (int l = 0; l < L; ++l)
        if (const double st = num::to_double(op.status, l); st != 0.0)
          throw std::invalid_argument("start = steady: the commands at t = 0 have no steady operating point (" +
                                      status_text(int(st)) + ")");
      v = V(op.omega_o * (r_w / i_fr));
      u0 = fuel_for(w_e, op.M_e);
      if (e.governor.kind == GovernorKind::droop) w_e = V(w_set * V(1.0 - e.governor.droop * u0));
    }
    y[state::omega_e] = w_e;
    y[state::omega_o] = op.omega_o;
    y[state::v] = v;
    y[state::dp] = op.dp;
    if (pt.vehicle.tyre.slip) {
      // The slip that carries the resistances: F = N·tanh(k·s/(|v| + e)).
      const V F = V(pt.steady_load_torque(v, m) * (i_fr / r_w));
      const double N = pt.vehicle.tyre.normal_force;
      for (int l = 0; l < L; ++l)
        if (std::abs(num::to_double(F, l)) >= N) throw std::invalid_argument("start = steady: the tyres cannot carry the load at t = 0");
      const V slip = V(num::atanh(V(F / N)) * V(V(num::abs(v) + pt.vehicle.tyre.e) / pt.vehicle.tyre.k));
      y[state::v] = V(v - slip);
    }
  }
  if (e.governor.kind == GovernorKind::pi) y[state::governor] = u0;
  return y;
}

// The scalar of one lane's results: double for Lanes, V itself otherwise.
template <class V> using lane_scalar_t = std::conditional_t<num::is_lanes_v<V>, double, V>;
template <class V> lane_scalar_t<V> lane_of(const V& x, int k) {
  if constexpr (num::is_lanes_v<V>) return x[k];
  else return x;
}

// The sums of a run's totals from its energies and its start and end states: losses, the
// transmission's losses, the audit's residual and the cycle efficiency.
template <class R> void close_totals(CycleTotals<R>& T) {
  R losses = num::constant<R>(0.0), trans = num::constant<R>(0.0);
  for (int i = kFirstLoss; i <= kLastLoss; ++i) {
    losses = losses + T.E[i];
    if (is_transmission_loss(i)) trans = trans + T.E[i];
  }
  T.loss_total = losses;
  T.loss_transmission = trans;
  const R work = T.E[energy::work_load] + T.E[energy::work_draft] + T.E[energy::work_grade];
  T.residual = R(T.E[energy::engine] - (T.kinetic_end - T.kinetic_start) - (T.hydraulic_end - T.hydraulic_start) - work - losses);
  const R through = R(T.E[energy::trans_in] + T.E[energy::trans_back]);
  T.eta_cycle = num::select(num::gt(through, num::constant<R>(0.0)), R(num::constant<R>(1.0) - trans / through),
                            num::constant<R>(0.0));
}

// Runs a cycle for every lane of the powertrain (one lane for double and Jets; kLanes
// designs in lockstep for Lanes, each with its own result equal to its single run: a lane
// that fails stops, the others go on). The time series is recorded for a single lane only.
// Throws OptionError for invalid options, std::invalid_argument for an invalid cycle or a
// steady start that does not exist; a failed or interrupted integration is a status, with
// the totals so far.
template <class PT, class V>
std::array<SimulationResult<lane_scalar_t<V>>, detail::lanes_of<V>> simulate_lanes(const PT& pt, const WorkCycle& cycle,
                                                                                   const SimulationOptions& o) {
  o.validate();
  cycle.validate();
  constexpr int L = detail::lanes_of<V>;
  using R = lane_scalar_t<V>;
  using Sys = CycleSystem<PT>;
  std::array<SimulationResult<R>, L> res;
  const double h = o.integrator.step;
  const std::int64_t n = std::int64_t(std::ceil(cycle.t_end / h - 1e-9));
  const std::int64_t every = (L == 1 && o.output_interval > 0) ? std::int64_t(std::llround(o.output_interval / h)) : 0;
  const Sys sys{pt, cycle};  // one per run: it caches the inputs of the last time
  TrBdf2<Sys, V> integrator(sys, o.integrator);
  std::array<V, kStates> y = initial_state<PT, V>(pt, cycle);
  std::array<V, Sys::kQ> q{};
  for (auto& v : q) v = num::constant<V>(0.0);
  const V kinetic_start = pt.kinetic_energy(y.data()), hydraulic_start = pt.hydraulic_energy(y.data());
  std::array<bool, L> alive{};
  alive.fill(true);
  for (auto& r : res) {
    CycleTotals<R>& T = r.totals;
    T.peak_dp = T.peak_speed_error = T.peak_omega_1 = T.peak_omega_2 = num::constant<R>(0.0);
  }
  std::array<double, L> t_stop{};
  for (int k = 0; k < L; ++k) res[k].totals.omega_e_min = num::to_double(y[state::omega_e], k);
  if (every > 0) res[0].columns = series_columns();
  const auto record = [&](double t) {
    if (every == 0) return;
    std::array<V, kStates> dy;
    std::array<V, Sys::kQ> dq;
    Signals<V> s;
    const Commands<V> c = cycle_commands(pt, cycle, t, y.data());
    pt.rates(y.data(), c, dy.data(), dq.data(), &s);
    const double v_ref = cycle.trace ? cycle.trace->speed(t) : std::numeric_limits<double>::quiet_NaN();
    std::vector<double>& rows = res[0].rows;
    const auto put = [&](const V& x) { rows.push_back(num::to_double(x)); };
    rows.push_back(t);
    for (int i = 0; i < kStates; ++i) put(y[i]);
    rows.push_back(v_ref);
    put(s.eps_1_cmd); put(s.eps_2_cmd); put(s.omega_set); put(s.T_engine); put(s.u_fuel); put(s.M_acc);
    put(s.omega_1); put(s.omega_2); put(s.M_1); put(s.M_2); put(s.Q_1); put(s.Q_2); put(s.Q_relief);
    put(s.M_e); put(s.M_o); put(s.P_in); put(s.P_out); put(s.P_h); put(s.eta);
    put(s.omega_w); put(s.F_t); put(s.F_resist); put(s.F_brake); put(s.slip); put(s.load_force); put(s.grade);
    for (int k = kFirstLoss; k <= kLastLoss; ++k) put(dq[k]);
    put(dq[energy::engine]);
  };
  double last_dir = 1.0;  // the trace's direction when it last moved (rollback at its standstills)
  const auto track = [&](double t, double dt) {
    const UnitSpeeds<V> w = unit_speeds(pt.circuit, y[state::omega_e], y[state::omega_o]);
    // The commands at the step end, for the fuel map's bounds and the lag's causes (once).
    std::optional<Commands<V>> commands;
    if ((pt.engine.fuel_map || cycle.trace) && dt > 0.0) commands = cycle_commands(pt, cycle, t, y.data());
    if (pt.engine.fuel_map && dt > 0.0) {
      const Commands<V>& c = *commands;
      const V u = num::clamp(pt.engine.governor_raw(y[state::omega_e], c.omega_set, y[state::governor]), num::constant<V>(0.0),
                             num::constant<V>(1.0));
      const V T_e = pt.engine.torque(y[state::omega_e], u);
      for (int k = 0; k < L; ++k) {
        if (!alive[k]) continue;
        const double we = num::to_double(y[state::omega_e], k), Te = num::to_double(T_e, k);
        if (!(we * Te > 0.0)) continue;
        res[k].totals.fuelled_time += dt;
        if (!pt.engine.fuel_map->inside(we, Te)) res[k].totals.fuel_outside_time += dt;
      }
    }
    const V relief = pt.loop.relief_flow(y[state::dp]);
    const double v_ref = cycle.trace ? cycle.trace->speed(t) : 0.0;
    if (cycle.trace && dt > 0.0) {
      // Where the machine lags the trace, why.
      const double dir = v_ref < 0.0 ? -1.0 : 1.0;
      const Commands<V>& c = *commands;
      const V u_raw = pt.engine.governor_raw(y[state::omega_e], c.omega_set, y[state::governor]);
      for (int k = 0; k < L; ++k) {
        if (!alive[k]) continue;
        CycleTotals<R>& T = res[k].totals;
        const double v = num::to_double(y[state::v], k);
        if (std::abs(v) > pt.vehicle.still_speed && v * (v_ref == 0.0 ? last_dir : dir) < 0.0) T.rollback += std::abs(v) * dt;
        const bool cause[kLimits] = {
            num::to_double(u_raw, k) >= 1.0, num::to_double(relief, k) != 0.0,
            num::to_double(c.travel, k) * dir > 0.0,
            std::abs(num::to_double(w.omega_1, k)) > num::to_double(pt.max_speed_1, k) ||
                std::abs(num::to_double(w.omega_2, k)) > num::to_double(pt.max_speed_2, k),
            num::to_double(c.cutoff, k) > 0.0};
        if (std::none_of(std::begin(cause), std::end(cause), [](bool b) { return b; })) {
          T.free_time += dt;
          T.free_error_sq += (v - v_ref) * (v - v_ref) * dt;
        }
        if (dir * (v_ref - v) <= kLagThreshold) continue;
        T.lag_time += dt;
        for (int i = 0; i < kLimits; ++i)
          if (cause[i]) T.limited_time[i] += dt;
      }
      if (v_ref != 0.0) last_dir = dir;
    }
    if constexpr (L == 1) {
      CycleTotals<R>& T = res[0].totals;
      const auto peak = [](V& p, const V& x, double now) {
        if (now > std::abs(num::to_double(p))) p = num::to_double(x) < 0 ? V(-x) : x;
      };
      peak(T.peak_dp, y[state::dp], std::abs(num::to_double(y[state::dp])));
      peak(T.peak_omega_1, w.omega_1, std::abs(num::to_double(w.omega_1)));
      peak(T.peak_omega_2, w.omega_2, std::abs(num::to_double(w.omega_2)));
      if (cycle.trace) {
        const V e = V(y[state::v] - v_ref);
        peak(T.peak_speed_error, e, std::abs(num::to_double(e)));
      }
    }
    for (int k = 0; k < L; ++k) {
      if (!alive[k]) continue;
      CycleTotals<R>& T = res[k].totals;
      T.dp_max = std::max(T.dp_max, std::abs(num::to_double(y[state::dp], k)));
      T.omega_1_max = std::max(T.omega_1_max, std::abs(num::to_double(w.omega_1, k)));
      T.omega_2_max = std::max(T.omega_2_max, std::abs(num::to_double(w.omega_2, k)));
      T.omega_e_min = std::min(T.omega_e_min, num::to_double(y[state::omega_e], k));
      if (cycle.trace) T.speed_error_max = std::max(T.speed_error_max, std::abs(num::to_double(y[state::v], k) - v_ref));
      T.relief_flow_max = std::max(T.relief_flow_max, std::abs(num::to_double(relief, k)));
    }
  };
  record(0.0);
  track(0.0, 0.0);
  double t = 0.0;
  const std::int64_t report_every = std::max<std::int64_t>(1, n / 100);
  bool interrupted = false;
  for (std::int64_t step = 0; step < n; ++step) {
    const double t_next = std::min(cycle.t_end, double(step + 1) * h);
    const std::array<bool, L> ok = integrator.step(t, t_next - t, y.data(), q.data(), alive);
    bool any = false;
    for (int k = 0; k < L; ++k) {
      if (alive[k] && !ok[k]) {
        alive[k] = false;
        t_stop[k] = t;
        res[k].status = SimulationStatus::integrator_failure;
        res[k].message = integration_failure_message(t, t_next - t, o.integrator.max_halvings);
      } else if (alive[k]) {
        t_stop[k] = t_next;
      }
      any = any || alive[k];
    }
    const double dt = t_next - t;
    t = t_next;
    track(t, dt);
    if (!any) break;
    if (every > 0 && (step + 1) % every == 0) record(t);
    if (o.progress && (step + 1) % report_every == 0) o.progress(double(step + 1) / double(n));
    if (o.cancel && o.cancel->load(std::memory_order_relaxed)) {
      interrupted = true;
      break;
    }
  }
  const V kinetic_end = pt.kinetic_energy(y.data()), hydraulic_end = pt.hydraulic_energy(y.data());
  for (int k = 0; k < L; ++k) {
    SimulationResult<R>& r = res[k];
    if (interrupted && alive[k]) {
      r.status = SimulationStatus::interrupted;
      r.message = "interrupted";
    }
    CycleTotals<R>& T = r.totals;
    if constexpr (L > 1) {
      // A lane's peaks are doubles: the tracked maxima.
      T.peak_dp = T.dp_max;
      T.peak_omega_1 = T.omega_1_max;
      T.peak_omega_2 = T.omega_2_max;
      T.peak_speed_error = T.speed_error_max;
    }
    T.t_end = t_stop[k];
    for (int i = 0; i < kQuadratures; ++i) T.E[i] = lane_of(q[i], k);
    T.speed_error_sq = lane_of(q[kQuadratures], k);
    T.trace_distance = lane_of(q[kQuadratures + 1], k);
    T.kinetic_start = lane_of(kinetic_start, k);
    T.kinetic_end = lane_of(kinetic_end, k);
    T.hydraulic_start = lane_of(hydraulic_start, k);
    T.hydraulic_end = lane_of(hydraulic_end, k);
    close_totals(T);
    r.stats = integrator.stats();
    if (r.ok() && !std::isfinite(num::to_double(T.residual))) {
      // Finite states with powers beyond what a double integrates (a machine far outside physics).
      r.status = SimulationStatus::integrator_failure;
      r.message = "the energy totals overflowed (non-finite): the machine's powers are beyond a double's range";
    }
  }
  return res;
}

// One run (double or Jets) with its time series.
template <class PT, class V = double>
SimulationResult<V> simulate(const PT& pt, const WorkCycle& cycle, const SimulationOptions& o) {
  static_assert(!num::is_lanes_v<V>, "lanes run through simulate_lanes");
  return std::move(simulate_lanes<PT, V>(pt, cycle, o)[0]);
}

}  // namespace hmt

namespace hmt {

// The memory the time series of a run will hold [bytes] (rows × columns × 8).
double series_bytes(const WorkCycle& cycle, const SimulationOptions& o);

// A run of a machine given as data (double), for the command line and the tests.
SimulationResult<double> simulate(const PowertrainSpec<double>& spec, const WorkCycle& cycle, const SimulationOptions& o);

}  // namespace hmt

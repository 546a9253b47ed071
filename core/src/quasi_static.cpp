// The quasi-static cycle mode (quasi_static.hpp).
#include "hmt/quasi_static.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "hmt/engine_speed_plan.hpp"
#include "hmt/options.hpp"
#include "hmt/units.hpp"

namespace hmt {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// One interval's demand worked back to the transmission's output (before the inverse solve).
struct Interval {
  double t, dt;             // midpoint, length
  double v, a, v_r;         // vehicle speed, acceleration, rim speed (slip) [m/s]
  double w_e, dw_e;         // engine speed and its rate
  double w_o, dw_o;         // output speed and its rate
  double grade, load;
  double brake = 0;         // brake torque at the wheel [N·m] (≥ 0, against the motion)
  bool held = false;        // the trace stands still over the interval: the brakes hold the vehicle
  double relief = 0;        // power over the relief valve [W] where the loop is at its setting
  double M_o = 0;           // the output torque the transmission must give
  // What the wheel side dissipates or works at this brake torque (for the totals).
  double T_d = 0, M_load = 0, F_t = 0, F_resist = 0, friction = 0;
  double rolling = 0, aero = 0, viscous = 0, work_grade = 0, work_draft = 0, work_load = 0;
};

}  // namespace

SimulationResult<double> simulate_quasi_static(const PowertrainSpec<double>& spec, const WorkCycle& cycle_in,
                                               const SimulationOptions& o) {
  require_option(std::isfinite(o.quasi_static_step) && o.quasi_static_step >= 0.0, "SimulationOptions.quasi_static_step",
                 o.quasi_static_step, "must be finite and ≥ 0 (0: the trace's grid)");
  require_option(std::isfinite(o.output_interval) && o.output_interval >= 0.0, "SimulationOptions.output_interval",
                 o.output_interval, "must be finite and ≥ 0");
  spec.validate();
  cycle_in.validate();
  if (!cycle_in.trace) throw std::invalid_argument("the quasi-static mode works a trace back to the engine: the cycle needs a trace");
  const WorkCycle cycle = with_engine_plan(spec, cycle_in);
  const Trace& tr = *cycle.trace;
  // The grid: the trace's breakpoints within [0, t_end] (and t_end), or a uniform step.
  std::vector<double> grid;
  if (o.quasi_static_step > 0.0) {
    const std::int64_t n = std::int64_t(std::ceil(cycle.t_end / o.quasi_static_step - 1e-9));
    for (std::int64_t k = 0; k <= n; ++k) grid.push_back(std::min(cycle.t_end, double(k) * o.quasi_static_step));
  } else {
    // The trace's breakpoints, a sparse trace's long ramps cut into even parts of at most
    // kMaxInterval (the losses are not linear in the speed along a ramp; a 1 Hz trace is kept).
    constexpr double kMaxInterval = 1.0;  // [s]
    grid.push_back(0.0);
    const auto to = [&](double x) {
      const double t0 = grid.back();
      const int parts = int(std::ceil((x - t0) / kMaxInterval - 1e-9));
      for (int i = 1; i < parts; ++i) grid.push_back(t0 + (x - t0) * i / parts);
      grid.push_back(x);
    };
    for (double x : tr.speed.x)
      if (x > grid.back() && x < cycle.t_end) to(x);
    if (cycle.t_end > grid.back()) to(cycle.t_end);
  }
  const std::size_t n = grid.size() - 1;
  SimulationResult<double> res;
  CycleTotals<double>& T = res.totals;
  const bool series = o.output_interval > 0.0;
  if (series) res.columns = series_columns();
  return with_powertrain(spec, [&](const auto& pt) -> SimulationResult<double> {
    const VehicleDynamics& veh = pt.vehicle;
    const EngineDynamics& eng = pt.engine;
    const double i_fr = veh.final_drive, r_w = veh.wheel_radius, eta_fd = veh.final_drive_efficiency;
    const double c_fd = 0.5 * (1.0 / eta_fd + eta_fd), d_fd = 0.5 * (1.0 / eta_fd - eta_fd);
    const double w_fd = pt.smoothing.mesh > 0.0 ? pt.smoothing.mesh : kStandstillSpeed;
    const bool slip = veh.tyre.slip;
    const double m_up = pt.m_oo - pt.m_od;  // the output's inertia before the final drive
    // The rim speed of the tyre carrying F_t at vehicle speed v (eq 86 inverted; beyond its
    // grip, at 0.999 of it — the interval is then at the tyre's limit).
    const auto rim = [&](double v, double F_t) {
      if (!slip) return v;
      const double r = std::clamp(F_t / veh.tyre.normal_force, -0.999, 0.999);
      return v + std::atanh(r) * (std::abs(v) + veh.tyre.e) / veh.tyre.k;
    };
    std::vector<Interval> iv(n);
    // The wheel-to-output chain at brake torque B (the road's forces, set by kinematics, fixed).
    const auto wheel_side = [&](Interval& x, double B) {
      const double w_w = x.v_r / r_w;
      const auto wheel = pt.wheel_torques(x.v_r, w_w, 0.0);
      x.friction = wheel.friction;
      x.brake = B;
      double T_wheel = x.F_t * r_w + wheel.friction + B * veh.sign(x.v_r);
      if (x.held) {  // standing still, as the driver holds it: the brakes carry the grade (up to their maximum)
        const double hold = std::clamp(T_wheel, -veh.brake_torque_max, veh.brake_torque_max);
        x.brake = std::abs(hold);
        T_wheel -= hold;
      }
      x.T_d = T_wheel / i_fr + pt.m_od * x.dw_o;
      const double sigma = x.w_o / std::sqrt(x.w_o * x.w_o + w_fd * w_fd);
      const double k = x.T_d > 0.0 ? c_fd + d_fd * sigma : c_fd - d_fd * sigma;
      x.M_load = k * x.T_d;
      x.M_o = x.M_load + m_up * x.dw_o + pt.m_eo * x.dw_e;
    };
    // An interval's kinematics from the vehicle's speeds at its ends, and its demand unbraked.
    const auto kinematics = [&](Interval& x, std::size_t k, double v0, double v1) {
      const double t0 = grid[k], t1 = grid[k + 1];
      x.dt = t1 - t0;
      x.t = 0.5 * (t0 + t1);
      x.v = 0.5 * (v0 + v1);
      x.a = (v1 - v0) / x.dt;
      const double we0 = cycle.schedules.engine_speed(t0), we1 = cycle.schedules.engine_speed(t1);
      x.w_e = 0.5 * (we0 + we1);
      x.dw_e = (we1 - we0) / x.dt;
      x.grade = cycle.schedules.grade(x.t);
      x.load = cycle.schedules.load_force(x.t);
      // The road's forces; the slip follows the tractive force; the output's rate is the rim's.
      const auto road = pt.road_forces(x.v, x.grade, x.load);
      x.F_resist = road.total();
      x.F_t = slip ? x.F_resist + veh.mass * x.a : x.F_resist;
      x.rolling = road.rolling;
      x.aero = road.aero;
      x.viscous = road.viscous;
      x.work_grade = road.grade;
      x.work_draft = road.draft;
      x.work_load = road.load;
      x.held = std::abs(v0) <= veh.still_speed && std::abs(v1) <= veh.still_speed;
      x.v_r = rim(x.v, x.F_t);
      x.w_o = x.v_r * i_fr / r_w;
      x.dw_o = x.a * i_fr / r_w;
      wheel_side(x, 0.0);
    };
    std::vector<double> v_end(n + 1);  // the vehicle's speed at the grid points (the trace's, until it misses)
    for (std::size_t k = 0; k <= n; ++k) v_end[k] = tr.speed(grid[k]);
    for (std::size_t k = 0; k < n; ++k) kinematics(iv[k], k, v_end[k], v_end[k + 1]);
    // The inverse solves, intervals in the lanes.
    SolverOptions so;
    so.sign_smoothing = pt.smoothing;
    std::vector<double> we(n), wo(n), M(n);
    std::vector<OperatingPoint<double>> op(n);
    const auto solve = [&](const std::vector<std::size_t>& which) {
      const std::size_t m = which.size();
      if (m == 0) return;
      std::vector<double> a(m), b(m), c(m);
      std::vector<OperatingPoint<double>> out(m);
      for (std::size_t j = 0; j < m; ++j) {
        a[j] = iv[which[j]].w_e;
        b[j] = iv[which[j]].w_o;
        c[j] = iv[which[j]].M_o;
      }
      solve_inverse_points_in_lanes(spec.transmission, m, a.data(), b.data(), Load::output_torque, c.data(), out.data(), so);
      for (std::size_t j = 0; j < m; ++j) op[which[j]] = out[j];
      res.stats.rhs += std::int64_t(m);
    };
    std::vector<std::size_t> all(n);
    for (std::size_t k = 0; k < n; ++k) all[k] = k;
    solve(all);
    const auto engine_torque = [&](const Interval& x, const OperatingPoint<double>& p) {
      return p.M_e + x.relief / x.w_e + eng.accessory_torque(x.w_e) * veh.sign(x.w_e * 0.01) + pt.m_ee * x.dw_e +
             pt.m_eo * x.dw_o;
    };
    // Braking: where the engine would be driven back beyond its motoring torque, or the loop
    // carry the braking beyond its pressure limit, the brakes take the rest — the least brake
    // torque that brings both within (brake_excess ≤ 0, falling with it), by a secant.
    const double p_limit = pt.loop.pressure_limit();
    const auto brake_excess = [&](const Interval& x, const OperatingPoint<double>& p) {
      const double floor = -eng.drag_torque(x.w_e);
      const double e = (floor - engine_torque(x, p)) / std::max(eng.full_load_torque(x.w_e), 1.0);
      const bool braking = x.T_d * veh.sign(x.v_r) < 0.0;
      return braking ? std::max(e, std::abs(p.dp) / p_limit - 1.0) : e;
    };
    const auto brakeable = [&](const Interval& x, const OperatingPoint<double>& p) {
      return p.status == 0.0 && veh.brake_torque_max > 0.0 && std::abs(x.v_r) > veh.still_speed && brake_excess(x, p) > 0.0;
    };
    // A first guess: the brake torque that would take the excess off the wheel, the engine's
    // through the lossless ratio of wheel to engine speed, the pressure's in proportion.
    const auto brake_guess = [&](const Interval& x, const OperatingPoint<double>& p) {
      const double floor = -eng.drag_torque(x.w_e);
      const double ratio = std::abs(x.w_o / i_fr) / std::max(std::abs(x.w_e), 1.0);
      double B = std::max(floor - engine_torque(x, p), 0.0) / std::max(ratio, 1e-6);
      if (std::abs(p.dp) > p_limit) B = std::max(B, std::abs(x.T_d) * i_fr * (1.0 - p_limit / std::abs(p.dp)));
      return std::clamp(x.brake + B, 0.0, veh.brake_torque_max);
    };
    // One secant step from (B0, g0), (B1, g1) to the brake torque where the excess is 0.
    const auto secant = [&](double B0, double g0, double B1, double g1) {
      const double slope = (g1 - g0) / (B1 - B0);
      return std::clamp(std::isfinite(slope) && slope < 0.0 ? B1 - g1 / slope : B1, 0.0, veh.brake_torque_max);
    };
    // Trace misses, as the vehicle simulators count them: where an interval asks more than the
    // machine gives (the engine beyond full load, the loop beyond its pressure limit, no steady
    // point), the vehicle accelerates as far as it can (regula falsi on its end speed), and the
    // intervals after it start from the speed it reached, catching up as fast as the machine
    // allows; the rest of the trace, once rejoined, keeps the batch's solves. Scalar solves.
    // How far an interval is over the machine's limits (≤ 0 within them; 1 without a steady point).
    const auto excess = [&](const Interval& x, const OperatingPoint<double>& p) {
      if (!(p.status == 0.0 && std::isfinite(p.M_e))) return 1.0;
      return std::max(engine_torque(x, p) / std::max(eng.full_load_torque(x.w_e), 1e-9) - 1.0, std::abs(p.dp) / p_limit - 1.0);
    };
    const auto over = [&](const Interval& x, const OperatingPoint<double>& p) { return excess(x, p) > 1e-9; };
    std::vector<char> missed(n, 0);
    with_kernel(spec.transmission, so, [&](const auto& kern) {
    // (A solve started from a neighbour's (s, Δp) can converge to another branch of the
    // schedule: every solve here starts from the lossless point.)
    const auto solve_one = [&](Interval& x) {
      ++res.stats.rhs;
      return kern.inverse(x.w_e, x.w_o, Load::output_torque, x.M_o);
    };
    // The driver's blending (work_cycle.hpp): while it brakes, the transmission's setting is
    // its feed-forward (the lossless one at the trace's speed `preview` ahead) less k_p·b, kept
    // between its floor (0.5 below the lossless one at the vehicle's speed) and its zero-drive
    // setting (0.01 below); where the trace decelerates harder than the transmission at that
    // setting brakes it, the brakes take the rest. The least brake torque that does so (M_o is
    // linear in it).
    const Driver& drv = cycle.driver;
    const auto zero_drive_brake = [&](Interval& x) {
      const double dir = x.v_r < 0.0 ? -1.0 : 1.0;
      const auto lossless = [&](double v) { return pt.lossless_schedule(x.w_e, v * i_fr / r_w); };
      const double s_l = lossless(x.v), s_ff = lossless(tr.speed(x.t + drv.preview));
      const double B_was = x.brake;
      double B = 0.0;
      if (std::isfinite(s_l) && std::isfinite(s_ff) && x.T_d * dir < 0.0) {
        const double s_b = std::clamp(std::min(dir * (s_ff - s_l) - drv.k_p * drv.brake_tolerance, -0.01), -0.5, -0.01);
        const double s_0 = std::clamp(s_l + dir * s_b, drv.s_min, 2.0);
        ++res.stats.rhs;
        const OperatingPoint<double> z = kern.forward(x.w_e, schedule_eps_1(s_0), schedule_eps_2(s_0), Load::output_speed, x.w_o);
        wheel_side(x, 0.0);
        const double m0 = x.M_o;
        wheel_side(x, 1e3);
        const double slope = (x.M_o - m0) * 1e-3 * dir;
        if (z.status == 0.0 && std::isfinite(z.M_o) && slope > 0.0 && (z.M_o - m0) * dir > 0.0)
          B = std::min((z.M_o - m0) * dir / slope, veh.brake_torque_max);
      }
      wheel_side(x, B_was);
      return B;
    };
    std::vector<double> B_min(n, 0.0);
    constexpr int kBrakeRounds = 5;
    {
      std::vector<std::size_t> need;
      for (std::size_t k = 0; k < n; ++k) {
        if (!(op[k].status == 0.0 && veh.brake_torque_max > 0.0 && std::abs(iv[k].v_r) > veh.still_speed)) continue;
        B_min[k] = zero_drive_brake(iv[k]);
        if (B_min[k] > 0.0 || brakeable(iv[k], op[k])) need.push_back(k);
      }
      std::vector<double> B0(need.size(), 0.0), g0(need.size()), B1(need.size());
      for (std::size_t j = 0; j < need.size(); ++j) {
        Interval& x = iv[need[j]];
        g0[j] = brake_excess(x, op[need[j]]);
        B1[j] = std::max(brake_guess(x, op[need[j]]), B_min[need[j]]);
        wheel_side(x, B1[j]);
      }
      // (An interval leaves the rounds once its brake torque stands: at its zero-drive bound
      // with the excess within, or converged.)
      for (int round = 0; round < kBrakeRounds && !need.empty(); ++round) {
        solve(need);
        std::size_t kept = 0;
        for (std::size_t j = 0; j < need.size(); ++j) {
          Interval& x = iv[need[j]];
          const double g1 = op[need[j]].status == 0.0 ? brake_excess(x, op[need[j]]) : g0[j];
          const double next = std::max(secant(B0[j], g0[j], B1[j], g1), B_min[need[j]]);
          if (std::abs(next - B1[j]) <= 1e-12 * std::max(1.0, B1[j]) || round + 1 == kBrakeRounds) continue;
          B0[kept] = B1[j];
          g0[kept] = g1;
          B1[kept] = next;
          need[kept++] = need[j];
          wheel_side(x, next);
        }
        need.resize(kept);
      }
    }
    for (std::size_t k = 0; k < n; ++k) {
      const bool on_trace = v_end[k] == tr.speed(grid[k]);
      if (on_trace && !over(iv[k], op[k])) continue;
      const double want = tr.speed(grid[k + 1]);
      // On the trace, the batch's solve of this interval stands as the first try.
      Interval x = iv[k];
      OperatingPoint<double> p = op[k];
      if (!on_trace) {
        kinematics(x, k, v_end[k], want);
        p = solve_one(x);
      }
      if (over(x, p) && x.a * (want >= 0 ? 1.0 : -1.0) > 0.0) {
        // The highest end speed the machine reaches: the root of the excess between the start's
        // speed (no acceleration) and the trace's, by regula falsi (Illinois), kept bracketed.
        double lo = v_end[k], hi = want, g_hi = excess(x, p);
        Interval y;
        kinematics(y, k, v_end[k], lo);
        OperatingPoint<double> p_lo = solve_one(y);  // the bracket's feasible end, kept
        double g_lo = excess(y, p_lo);
        Interval x_lo = y;
        int side = 0;
        // (Converged tightly: a design's finite-difference gradient sees this end speed.)
        for (int it = 0; it < 40 && g_lo < 0.0 && std::abs(hi - lo) > 1e-13 * std::max(1.0, std::abs(hi)); ++it) {
          const double mid = g_hi >= 1.0 ? 0.5 * (lo + hi) : lo + (hi - lo) * g_lo / (g_lo - g_hi);
          kinematics(y, k, v_end[k], mid);
          const OperatingPoint<double> q = solve_one(y);
          const double g = excess(y, q);
          if (g <= 0.0) {
            x_lo = y;
            p_lo = q;
          }
          if (std::abs(g) < 1e-12) {
            lo = mid;
            break;
          }
          if (g < 0.0) {
            lo = mid;
            g_lo = g;
            if (side == -1) g_hi *= 0.5;
            side = -1;
          } else {
            hi = mid;
            g_hi = g;
            if (side == 1) g_lo *= 0.5;
            side = 1;
          }
        }
        x = x_lo;
        p = p_lo;
        missed[k] = 1;
      } else if (!on_trace) {
        missed[k] = 1;  // catching up
      }
      // Without a cut-off, at the relief setting the driver still asks for the trace's speed: the settings it
      // commands (the lossless ones for the trace's speed `preview` ahead, as its feed-forward)
      // displace more than the motor takes at the speeds reached, and the excess flows over the
      // relief valve at its setting — power the engine gives (as far as it has it to spare).
      // (With a pressure cut-off the relief valves stay shut: the settings' lead is taken back.)
      if (missed[k] && !pt.loop.has_cutoff() && p.status == 0.0 && std::abs(p.dp) >= 0.999 * p_limit) {
        const double w_o_c = tr.speed(x.t + cycle.driver.preview) * i_fr / r_w;
        const double s_c = pt.lossless_schedule(x.w_e, w_o_c);
        if (std::isfinite(s_c)) {
          const double e1 = schedule_eps_1(std::clamp(s_c, -2.0, 2.0)), e2 = schedule_eps_2(std::clamp(s_c, -2.0, 2.0));
          const double Q_r = pt.D_1 * p.omega_1 * (e1 - p.eps_1) - pt.D_2 * p.omega_2 * (e2 - p.eps_2);
          const double spare = std::max(eng.full_load_torque(x.w_e) - engine_torque(x, p), 0.0) * x.w_e;
          x.relief = std::clamp(Q_r * p.dp, 0.0, spare);
        }
      }
      // Braking while catching up (a deceleration from where it reached): as above, scalar.
      const double b_min = p.status == 0.0 && veh.brake_torque_max > 0.0 && std::abs(x.v_r) > veh.still_speed ? zero_drive_brake(x) : 0.0;
      if (b_min > 0.0 || brakeable(x, p)) {
        double b0 = x.brake, g0 = brake_excess(x, p), b1 = std::max(brake_guess(x, p), b_min);
        for (int it = 0; it < kBrakeRounds; ++it) {
          wheel_side(x, b1);
          p = solve_one(x);
          if (p.status != 0.0) break;
          const double g1 = brake_excess(x, p), next = std::max(secant(b0, g0, b1, g1), b_min);
          if (std::abs(next - b1) <= 1e-12 * std::max(1.0, b1)) break;
          b0 = b1;
          g0 = g1;
          b1 = next;
        }
      }
      iv[k] = x;
      op[k] = p;
      v_end[k + 1] = v_end[k] + x.a * x.dt;
      if (std::abs(v_end[k + 1] - want) <= 1e-12 * std::max(1.0, std::abs(want))) v_end[k + 1] = want;
    }
    return 0;
    });

    // The totals and the series.
    const double nan = kNaN;
    const auto col = [&](const char* name) {
      for (std::size_t j = 0; j < res.columns.size(); ++j)
        if (res.columns[j].name == name) return int(j);
      return -1;
    };
    const int nc = int(res.columns.size());
    const int c_t = col("t_s"), c_we = col("engine_rpm"), c_wo = col("output_rpm"), c_v = col("v_kmh"), c_dp = col("dp_bar"),
              c_e1 = col("eps_1"), c_e2 = col("eps_2"), c_vref = col("v_ref_kmh"), c_set = col("engine_set_rpm"),
              c_Te = col("T_engine_Nm"), c_u = col("fuel_fraction"), c_acc = col("M_accessory_Nm"), c_w1 = col("pump_rpm"),
              c_w2 = col("motor_rpm"), c_M1 = col("M_pump_Nm"), c_M2 = col("M_motor_Nm"), c_Me = col("M_in_Nm"),
              c_Mo = col("M_out_Nm"), c_Pin = col("P_in_kW"), c_Pout = col("P_out_kW"), c_Ph = col("P_h_kW"), c_eta = col("eta"),
              c_ww = col("wheel_rpm"), c_Ft = col("F_t_kN"), c_Fr = col("F_resist_kN"), c_Fb = col("F_brake_kN"),
              c_slip = col("slip"), c_Fl = col("F_load_kN"), c_gr = col("grade"), c_Pe = col("P_engine_kW");
    const int c_loss0 = col("P_engine_motoring_kW");
    double next_row = 0.0;
    std::array<double, kQuadratures> rate{};
    T.omega_e_min = iv.empty() ? 0.0 : iv[0].w_e;
    for (std::size_t k = 0; k < n; ++k) {
      const Interval& x = iv[k];
      const OperatingPoint<double>& p = op[k];
      const bool solved = p.status == 0.0 && std::isfinite(p.M_e);
      const double T_e = solved ? engine_torque(x, p) : nan;
      const double M_acc = eng.accessory_torque(x.w_e) * veh.sign(x.w_e * 0.01);
      // A limit holds where the interval asks beyond it or, where the vehicle missed the trace,
      // at it (within 0.1 %).
      const double at = missed[k] ? 0.999 : 1.0 + 1e-9;
      bool cause[kLimits] = {false, false, !solved, false, false};
      if (solved) {
        cause[limit::engine_full_load] = T_e > eng.full_load_torque(x.w_e) * at;
        cause[pt.loop.has_cutoff() ? limit::pressure_cutoff : limit::relief_valve] = std::abs(p.dp) > p_limit * at;
        cause[limit::unit_overspeed] = std::abs(p.omega_1) > num::to_double(pt.max_speed_1) ||
                                       std::abs(p.omega_2) > num::to_double(pt.max_speed_2);
      }
      const bool limited = std::any_of(std::begin(cause), std::end(cause), [](bool b) { return b; });
      const double v_ref = 0.5 * (tr.speed(grid[k]) + tr.speed(grid[k + 1]));
      const double err = x.v - v_ref;
      // Lagging as the dynamic run counts it: behind the trace (in its direction) by more than
      // kLagThreshold; or, where the machine never left the trace, where the interval is over a limit.
      const bool lag = missed[k] ? (v_ref < 0 ? -1.0 : 1.0) * (v_ref - x.v) > kLagThreshold : limited;
      if (lag) {
        T.lag_time += x.dt;
        for (int c = 0; c < kLimits; ++c)
          if (cause[c]) T.limited_time[c] += x.dt;
      }
      if (!limited) {
        T.free_time += x.dt;
        T.free_error_sq += err * err * x.dt;
      }
      T.speed_error_sq += err * err * x.dt;
      T.speed_error_max = std::max(T.speed_error_max, std::abs(err));
      T.trace_distance += std::abs(v_ref) * x.dt;
      rate.fill(0.0);
      if (solved) {
        const double w_w = x.v_r / r_w;
        const double P_e = T_e * x.w_e, P_in = p.M_e * x.w_e, P_out = p.M_o * x.w_o;
        const double brake_P = x.brake * veh.sign(x.v_r) * w_w;
        rate[energy::engine] = std::max(P_e, 0.0);
        rate[energy::engine_motoring] = std::max(-P_e, 0.0);
        rate[energy::accessories] = M_acc * x.w_e;
        rate[energy::pump_leakage] = p.L_leak_1;
        rate[energy::pump_torque] = p.L_torque_1;
        rate[energy::motor_leakage] = p.L_leak_2;
        rate[energy::motor_torque] = p.L_torque_2;
        rate[energy::gear_1] = p.L_gear_1;
        rate[energy::gear_2] = p.L_gear_2;
        rate[energy::mech_path] = p.L_mech;
        rate[energy::relief_valve] = x.relief;
        rate[energy::final_drive] = (x.M_load - x.T_d) * x.w_o;
        rate[energy::wheel_friction] = x.friction * w_w;
        rate[energy::brakes] = brake_P;
        rate[energy::tyre_slip] = slip ? x.F_t * (x.v_r - x.v) : 0.0;
        rate[energy::rolling] = x.rolling * x.v;
        rate[energy::aero] = x.aero * x.v;
        rate[energy::vehicle_viscous] = x.viscous * x.v;
        rate[energy::work_load] = x.work_load * x.v;
        rate[energy::work_draft] = x.work_draft * x.v;
        rate[energy::work_grade] = x.work_grade * x.v;
        rate[energy::trans_in] = std::max(P_in, 0.0);
        rate[energy::trans_back] = std::max(-P_out, 0.0);
        rate[energy::trans_out] = std::max(P_out, 0.0);
        rate[energy::fuel] = eng.fuel_rate(x.w_e, T_e);
        rate[energy::engine_back] = std::max(-P_in, 0.0);
        rate[energy::brake_driving] = P_out > 0.0 ? brake_P : 0.0;
        if (eng.fuel_map && P_e > 0.0) {
          T.fuelled_time += x.dt;
          if (!eng.fuel_map->inside(x.w_e, T_e)) T.fuel_outside_time += x.dt;
        }
        T.dp_max = std::max(T.dp_max, std::abs(p.dp));
        T.omega_1_max = std::max(T.omega_1_max, std::abs(p.omega_1));
        T.omega_2_max = std::max(T.omega_2_max, std::abs(p.omega_2));
      }
      rate[energy::distance] = std::abs(x.v);
      rate[energy::net_distance] = x.v;
      for (int q = 0; q < kQuadratures; ++q) T.E[q] += rate[q] * x.dt;
      T.omega_e_min = std::min(T.omega_e_min, x.w_e);
      if (series && x.t + 1e-9 >= next_row) {
        next_row += o.output_interval;
        std::vector<double>& r = res.rows;
        const std::size_t at = r.size();
        r.resize(at + std::size_t(nc), nan);
        double* row = r.data() + at;
        const auto put = [&](int c, double value) {
          if (c >= 0) row[c] = value;
        };
        put(c_t, x.t);
        put(c_we, x.w_e);
        put(c_wo, x.w_o);
        put(c_v, x.v);
        put(c_vref, v_ref);
        put(c_set, x.w_e);
        put(c_ww, x.v_r / r_w);
        put(c_Ft, x.F_t);
        put(c_Fr, x.F_resist);
        put(c_Fb, x.brake / r_w);
        put(c_slip, slip ? (x.v_r - x.v) / (std::abs(x.v) + veh.tyre.e) : 0.0);
        put(c_Fl, x.work_load);
        put(c_gr, x.grade);
        put(c_acc, M_acc);
        if (solved) {
          put(c_dp, p.dp);
          put(c_e1, p.eps_1);
          put(c_e2, p.eps_2);
          put(c_Te, T_e);
          const double span = eng.full_load_torque(x.w_e) + eng.drag_torque(x.w_e);
          put(c_u, span > 0 ? std::clamp((T_e + eng.drag_torque(x.w_e)) / span, 0.0, 1.0) : nan);
          put(c_w1, p.omega_1);
          put(c_w2, p.omega_2);
          put(c_M1, p.M_1);
          put(c_M2, p.M_2);
          put(c_Me, p.M_e);
          put(c_Mo, p.M_o);
          put(c_Pin, p.P_in);
          put(c_Pout, p.P_out);
          put(c_Ph, p.P_h);
          put(c_eta, p.eta);
          put(c_Pe, T_e * x.w_e);
          if (c_loss0 >= 0)
            for (int q = kFirstLoss; q <= kLastLoss; ++q) row[c_loss0 + (q - kFirstLoss)] = rate[q];
        }
      }
    }
    // The kinetic energies at the grid's ends (the midpoint scheme makes Σ inertia power·Δt
    // their difference exactly); no stored hydraulic energy.
    const auto kinetic = [&](std::size_t k) {
      const double v = v_end[k], w_e = cycle.schedules.engine_speed(grid[k]);
      const double w_o = v * i_fr / r_w;
      double K = 0.5 * (pt.m_ee * w_e * w_e + 2.0 * pt.m_eo * w_e * w_o + pt.m_oo * w_o * w_o);
      if (slip) K += 0.5 * veh.mass * v * v;
      return K;
    };
    T.t_end = grid.back();
    T.kinetic_start = kinetic(0);
    T.kinetic_end = kinetic(n);
    T.peak_speed_error = T.speed_error_max;
    T.peak_dp = T.dp_max;
    T.peak_omega_1 = T.omega_1_max;
    T.peak_omega_2 = T.omega_2_max;
    close_totals(T);
    res.stats.steps = std::int64_t(n);
    return res;
  });
}

}  // namespace hmt

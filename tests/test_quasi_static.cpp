// The quasi-static mode against closed forms: at a steady cruise each interval is the steady
// inverse solve of `hmt steady` at that point; on an acceleration the inertia's work is exactly
// its change of kinetic energy; the schema and the flags of a trace the machine cannot follow.
#include <catch2/catch.hpp>

#include <filesystem>

#include "hmt/io/cycle_problem.hpp"
#include "hmt/quasi_static.hpp"
#include "hmt/units.hpp"

using namespace hmt;
namespace fs = std::filesystem;

namespace {

io::CycleProblem bus() {
  io::CycleProblem p = io::load_cycle_problem((fs::path(HMT_SOURCE_DIR) / "problems" / "sort1_bus.toml").string());
  p.options.method = SimulationOptions::Method::quasi_static;
  p.options.quasi_static_step = 0.0;
  p.options.output_interval = 0.0;
  return p;
}

// A trace of (t, v [km/h]) points.
Trace trace(std::vector<std::pair<double, double>> pts) {
  Trace t;
  for (const auto& [x, v] : pts) {
    t.speed.x.push_back(x);
    t.speed.y.push_back(v * units::kmh);
  }
  return t;
}

}  // namespace

TEST_CASE("Quasi-static at a steady cruise: the steady inverse solve's losses and engine power", "[quasi_static][closed_form]") {
  io::CycleProblem p = bus();
  const double v = 30.0 * units::kmh;
  p.cycle.trace = trace({{0.0, 30.0}, {100.0, 30.0}});
  p.cycle.t_end = 100.0;
  const SimulationResult<double> r = simulate(p.spec, p.cycle, p.options);
  REQUIRE(r.ok());
  const CycleTotals<double>& T = r.totals;
  // The same point by hand: the load torque at the output through the final drive, the
  // inverse solve at the set speed.
  const double w_e = p.cycle.schedules.engine_speed(0.0);
  const double i_fr = p.spec.vehicle.final_drive, r_w = p.spec.vehicle.wheel_radius;
  const double M_o = with_powertrain(p.spec, [&](const auto& pt) {
    Commands<double> c{};
    return pt.steady_load_torque(v, c);
  });
  SolverOptions so;
  so.sign_smoothing = p.spec.smoothing;
  const OperatingPoint<double> op = solve_inverse(p.spec.transmission, w_e, v * i_fr / r_w, Load::output_torque, M_o, so);
  REQUIRE(op.status == 0.0);
  const double loss = op.L_leak_1 + op.L_torque_1 + op.L_leak_2 + op.L_torque_2 + op.L_gear_1 + op.L_gear_2 + op.L_mech;
  CHECK(T.loss_transmission / T.t_end == Approx(loss).epsilon(1e-10));
  CHECK(T.E[energy::trans_in] / T.t_end == Approx(op.P_in).epsilon(1e-10));
  // η_cycle is the steady efficiency there; the audit closes; the path is the trace's.
  CHECK(T.eta_cycle == Approx(op.P_out / op.P_in).epsilon(1e-10));
  CHECK(std::abs(T.residual) <= 1e-9 * T.E[energy::engine]);
  CHECK(T.E[energy::distance] == Approx(v * 100.0).epsilon(1e-12));
  CHECK(T.lag_time == 0.0);
}

TEST_CASE("Quasi-static on an acceleration: the inertias' work is the kinetic energy gained", "[quasi_static][closed_form]") {
  io::CycleProblem p = bus();
  p.cycle.trace = trace({{0.0, 10.0}, {10.0, 30.0}});
  p.cycle.t_end = 10.0;
  p.spec.vehicle.rolling_resistance = 0.0;
  p.spec.vehicle.cd_a = 0.0;
  const SimulationResult<double> r = simulate(p.spec, p.cycle, p.options);
  REQUIRE(r.ok());
  const CycleTotals<double>& T = r.totals;
  // ΔKE of the vehicle and everything turning with the output, from the reduced inertias at the
  // end speeds (the engine's speed ω_e held): M_eo·ω_e·(ω_1 − ω_0) + M_oo·(ω_1² − ω_0²)/2.
  const double i_fr = p.spec.vehicle.final_drive, r_w = p.spec.vehicle.wheel_radius;
  const auto [m_eo, m_oo] = with_powertrain(p.spec, [](const auto& pt) { return std::pair<double, double>(pt.m_eo, pt.m_oo); });
  const double w_e = p.cycle.schedules.engine_speed(0.0);
  const double w0 = 10.0 * units::kmh * i_fr / r_w, w1 = 30.0 * units::kmh * i_fr / r_w;
  CHECK(T.kinetic_end - T.kinetic_start == Approx(m_eo * w_e * (w1 - w0) + 0.5 * m_oo * (w1 * w1 - w0 * w0)).epsilon(1e-9));
  // What the engine gave went into that, the losses and nothing else.
  CHECK(std::abs(T.residual) <= 1e-9 * T.E[energy::engine]);
  CHECK(T.E[energy::engine] > T.kinetic_end - T.kinetic_start);
}

TEST_CASE("Quasi-static: a trace beyond the machine is flagged, followed as far as it can, and caught up", "[quasi_static]") {
  io::CycleProblem p = bus();
  // 0 → 50 km/h in 3 s: beyond the relief setting's torque; then held at 50 km/h.
  p.cycle.trace = trace({{0.0, 0.0}, {1.0, 0.0}, {4.0, 50.0}, {60.0, 50.0}});
  p.cycle.t_end = 60.0;
  p.options.quasi_static_step = 0.5;
  p.options.output_interval = 0.5;
  // The shipped bus's loop is limited by its pressure cut-off; without one, by its relief valves.
  const bool cutoff = GENERATE(true, false);
  INFO((cutoff ? "pressure cut-off" : "relief valves only"));
  REQUIRE(p.spec.loop.has_cutoff());
  if (!cutoff) p.spec.loop.cutoff_pressure = std::numeric_limits<double>::infinity();
  const int cause = cutoff ? limit::pressure_cutoff : limit::relief_valve;
  const SimulationResult<double> r = simulate(p.spec, p.cycle, p.options);
  REQUIRE(r.ok());
  const CycleTotals<double>& T = r.totals;
  CHECK(T.lag_time > 0.0);
  CHECK(T.limited_time[cause] > 0.0);
  CHECK(T.limited_time[cause] <= T.lag_time + 1e-12);
  CHECK(T.limited_time[cutoff ? limit::relief_valve : limit::pressure_cutoff] == 0.0);
  // Never beyond the limit where it missed, and the path short of the trace's but caught up.
  CHECK(T.dp_max <= p.spec.loop.pressure_limit() * (1 + 1e-9));
  // The relief valves open only without a cut-off.
  CHECK((T.E[energy::relief_valve] > 0.0) == !cutoff);
  CHECK(T.E[energy::distance] < T.trace_distance);
  CHECK(T.E[energy::distance] > 0.85 * T.trace_distance);
  // It is back on the trace at the end (the last row's speed is the trace's).
  const std::size_t nc = r.columns.size();
  REQUIRE(r.rows.size() >= nc);
  std::size_t c_v = 0, c_ref = 0;
  for (std::size_t j = 0; j < nc; ++j) {
    if (r.columns[j].name == "v_kmh") c_v = j;
    if (r.columns[j].name == "v_ref_kmh") c_ref = j;
  }
  const double* last = r.rows.data() + r.rows.size() - nc;
  CHECK(last[c_v] == Approx(last[c_ref]).epsilon(1e-9));
  CHECK(last[c_v] == Approx(50.0 * units::kmh).epsilon(1e-9));
  CHECK(std::abs(T.residual) <= 1e-9 * T.E[energy::engine]);
  // Without a trace: refused.
  io::CycleProblem s = io::load_cycle_problem((fs::path(HMT_SOURCE_DIR) / "problems" / "thesis_scenario_1.toml").string());
  s.options.method = SimulationOptions::Method::quasi_static;
  CHECK_THROWS_AS(simulate(s.spec, s.cycle, s.options), std::invalid_argument);
}

TEST_CASE("The pressure cut-off: the dynamic loop holds at it, the relief valves stay shut, the limit is reported", "[dynamics][quasi_static]") {
  io::CycleProblem p = bus();
  p.options.method = SimulationOptions::Method::dynamic;
  p.options.output_interval = 0.1;
  // 0 → 50 km/h in 3 s, beyond the machine's traction at its loop pressure limit; then held.
  p.cycle.trace = trace({{0.0, 0.0}, {1.0, 0.0}, {4.0, 50.0}, {40.0, 50.0}});
  p.cycle.t_end = 40.0;
  const bool cutoff = GENERATE(true, false);
  INFO((cutoff ? "pressure cut-off" : "relief valves only"));
  REQUIRE(p.spec.loop.has_cutoff());
  const double p_co = p.spec.loop.cutoff_pressure, p_c = p.spec.loop.relief_pressure;
  if (!cutoff) p.spec.loop.cutoff_pressure = std::numeric_limits<double>::infinity();
  const SimulationResult<double> r = simulate(p.spec, p.cycle, p.options);
  REQUIRE(r.ok());
  const CycleTotals<double>& T = r.totals;
  CHECK(std::abs(T.residual) <= 1e-6 * T.E[energy::engine]);
  CHECK(T.lag_time > 1.0);
  if (cutoff) {
    // Held within the cut-off's band; the valves take no more than the launch's pressure peak
    // (the loop's pressure moves in milliseconds, the actuators in 50 ms), 10⁻⁴ of the work.
    CHECK(T.dp_max <= 1.01 * p_c);
    CHECK(T.dp_max >= p_co - p.spec.loop.band());
    CHECK(T.E[energy::relief_valve] <= 1e-4 * T.E[energy::engine]);
    CHECK(T.limited_time[limit::pressure_cutoff] > 0.9 * T.lag_time);
    CHECK(T.limited_time[limit::relief_valve] <= 0.02 * T.lag_time);
  } else {
    // The settings' lead flows over the valves (the valve as a slipping clutch).
    CHECK(T.dp_max > p_c);
    CHECK(T.E[energy::relief_valve] > 0.01 * T.E[energy::engine]);
    CHECK(T.limited_time[limit::relief_valve] > 0.5 * T.lag_time);
    CHECK(T.limited_time[limit::pressure_cutoff] == 0.0);
  }
  // No overshoot once the machine rejoins the plateau: the driver's integral did not wind up
  // while the cut-off held the loop.
  const std::size_t nc = r.columns.size();
  std::size_t c_v = 0, c_t = 0;
  for (std::size_t j = 0; j < nc; ++j) {
    if (r.columns[j].name == "v_kmh") c_v = j;
    if (r.columns[j].name == "t_s") c_t = j;
  }
  double v_max = 0;
  for (std::size_t i = 0; i + nc <= r.rows.size(); i += nc) v_max = std::max(v_max, r.rows[i + c_v]);
  if (cutoff) CHECK(v_max <= 50.0 + 0.5);
  CHECK(r.rows[r.rows.size() - nc + c_t] == Approx(40.0));
}

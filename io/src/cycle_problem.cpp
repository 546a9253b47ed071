#include "hmt/io/cycle_problem.hpp"

#include <cmath>
#include <filesystem>

#include <fmt/format.h>

#include "hmt/io/csv_rows.hpp"
#include "hmt/io/engine_maps.hpp"
#include "hmt/input_file.hpp"
#include "hmt/io/toml_reader.hpp"
#include "hmt/options.hpp"
#include "hmt/units.hpp"

namespace hmt::io {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

double nonnegative(TableReader& r, const std::string& key, double fallback) {
  const auto v = r.optional_number(key);
  if (!v) return fallback;
  if (*v < 0.0) r.fail(key, "must not be negative");
  if (*v > 1e12) r.fail(key, "must be at most 1e12 (its physical range)");
  return *v;
}
// An optional number in [lo, hi] (its physical range), or the fallback.
double within(TableReader& r, const std::string& key, double fallback, double lo, double hi) {
  const auto v = r.optional_number(key);
  if (!v) return fallback;
  if (!(*v >= lo && *v <= hi)) r.fail(key, fmt::format("must be in [{}, {}]", lo, hi));
  return *v;
}

double efficiency(TableReader& r, const std::string& key, double fallback) {
  const auto v = r.optional_number(key);
  if (!v) return fallback;
  if (*v <= 0.0 || *v > 1.0) r.fail(key, "must be an efficiency in (0, 1]");
  return *v;
}

// A table given as two arrays of equal length (x strictly increasing), scaled to SI.
PiecewiseLinear read_table(TableReader& r, const std::string& x_key, double x_unit, const std::string& y_key, double y_unit) {
  const auto x = r.optional_numbers(x_key);
  const auto y = r.optional_numbers(y_key);
  if (!x) r.fail(x_key, fmt::format("missing (an array, with {} beside it)", y_key));
  if (!y) r.fail(y_key, fmt::format("missing (an array, with {} beside it)", x_key));
  if (x->empty()) r.fail(x_key, "needs at least one point");
  if (x->size() != y->size()) r.fail(y_key, fmt::format("has {} values but {} has {}", y->size(), x_key, x->size()));
  PiecewiseLinear t;
  for (std::size_t k = 0; k < x->size(); ++k) {
    if (k > 0 && !((*x)[k] > (*x)[k - 1]))
      r.fail(x_key, fmt::format("element {} ({}) does not follow {} (must increase strictly)", k + 1, (*x)[k], (*x)[k - 1]));
    t.x.push_back((*x)[k] * x_unit);
    t.y.push_back((*y)[k] * y_unit);
  }
  return t;
}

// A schedule: a number (held) or [[t_s, value], ...] with strictly increasing times.
PiecewiseLinear read_schedule(TableReader& r, const std::string& key, double unit, double lo, double hi, double fallback) {
  PiecewiseLinear s;
  if (!r.has(key)) return PiecewiseLinear{{0.0}, {fallback * unit}};
  const auto check = [&](double v, std::size_t k) {
    if (v < lo || v > hi)
      r.fail(key, k == 0 ? fmt::format("must be in [{}, {}]", lo, hi)
                         : fmt::format("element {}: value {} outside [{}, {}]", k, v, lo, hi));
  };
  if (r.is_array(key)) {
    const auto pts = *r.optional_pairs(key);
    if (pts.empty()) r.fail(key, "needs at least one [time, value] pair");
    for (std::size_t k = 0; k < pts.size(); ++k) {
      const auto [t, v] = pts[k];
      if (t < 0.0) r.fail(key, fmt::format("element {}: time {} s is negative", k + 1, t));
      if (k > 0 && !(t > pts[k - 1].first))
        r.fail(key, fmt::format("element {}: time {} s does not follow {} s (times must increase strictly)", k + 1, t,
                                pts[k - 1].first));
      check(v, k + 1);
      s.x.push_back(t);
      s.y.push_back(v * unit);
    }
    return s;
  }
  const double v = r.number(key);
  check(v, 0);
  return PiecewiseLinear{{0.0}, {v * unit}};
}

// A data file named by `key`, relative to the problem file.
std::string read_data_file(TableReader& r, const std::string& key, const char* what, std::string& path) {
  const std::string name = r.string(key);
  path = (std::filesystem::path(r.file()).parent_path() / name).string();
  std::string text, why;
  if (!read_input_file(path, what, kMaxProblemFileBytes, text, why)) r.fail(key, why);
  return text;
}

void read_engine(TableReader e, CycleProblem& p) {
  EngineDynamics& d = p.spec.engine;
  if (e.has("full_load_file")) {
    if (e.has("full_load")) e.fail("full_load", "give full_load or full_load_file, not both");
    for (const char* k : {"full_load_rpm", "full_load_Nm", "max_power_kW", "max_power_rpm", "max_torque_rpm"})
      if (e.has(k)) e.fail(k, "the full-load curve is in full_load_file");
    std::string path;
    const std::string text = read_data_file(e, "full_load_file", "full-load file", path);
    d.full_load = parse_full_load_csv(text, path);
    p.full_load_file = path;
  } else if (e.choice("full_load", {"model_two", "table"}, "model_two") == "model_two") {
    EngineModelTwo m;
    m.P_max = e.positive("max_power_kW", 1e5) * units::kW;
    m.w_pp = e.positive("max_power_rpm", 1e5) * units::rpm;
    m.w_pt = e.positive("max_torque_rpm", 1e5) * units::rpm;
    if (!(m.w_pt < m.w_pp)) e.fail("max_torque_rpm", "must be below max_power_rpm (model two peaks torque before power)");
    d.model_two = m;
  } else {
    d.full_load = read_table(e, "full_load_rpm", units::rpm, "full_load_Nm", 1.0);
    for (double T : d.full_load.y)
      if (T < 0) e.fail("full_load_Nm", "a full-load torque must not be negative");
  }
  if (e.has("motoring_rpm")) {
    d.drag = read_table(e, "motoring_rpm", units::rpm, "motoring_Nm", 1.0);
    for (double T : d.drag.y)
      if (T < 0) e.fail("motoring_Nm", "the motoring torque is a magnitude (≥ 0)");
  } else {
    d.drag = PiecewiseLinear{{0.0}, {nonnegative(e, "motoring_Nm", 0.0)}};
  }
  d.inertia = e.optional_positive("inertia_kgm2", 1e6).value_or(1.0);
  d.accessory_0 = within(e, "accessory_Nm", d.accessory_0, 0.0, 1e5);  // a load on the engine (≥ 0)
  d.accessory_1 = within(e, "accessory_Nm_per_rad_s", d.accessory_1, 0.0, 1e3);
  const std::string gov = e.choice("governor", {"pi", "droop"}, "pi");
  d.governor.kind = gov == "pi" ? GovernorKind::pi : GovernorKind::droop;
  if (d.governor.kind == GovernorKind::droop) {
    d.governor.droop = e.optional_positive("droop", 1.0).value_or(0.05);
    if (d.governor.droop >= 1.0) e.fail("droop", "must be below 1 (a fraction of the set speed)");
    for (const char* k : {"governor_kp_per_rpm", "governor_ki_per_rev"})
      if (e.has(k)) e.fail(k, "a PI gain, but governor = \"droop\"");
  } else {
    // Gains in fuel fraction per rpm of speed error and per revolution of integrated error.
    d.governor.k_p = nonnegative(e, "governor_kp_per_rpm", 0.05 * units::rpm) / units::rpm;
    d.governor.k_i = nonnegative(e, "governor_ki_per_rev", 0.5 * 2 * units::pi) / (2 * units::pi);
    if (e.has("droop")) e.fail("droop", "a droop governor's key, but governor = \"pi\"");
  }
  // The steady keys: the set speed (unless a schedule gives it) and the rated power.
  p.machine.engine.speed = e.optional_positive("speed_rpm", 1e5).value_or(d.rated_speed() / units::rpm) * units::rpm;
  if (e.has("power_kW") || e.has("torque_Nm"))
    e.fail(e.has("power_kW") ? "power_kW" : "torque_Nm",
           "a steady problem's key: a dynamic engine is given by its full-load curve (full_load, max_power_kW, …)");
  p.machine.engine.power = d.max_power();
  if (e.has("fuel_map")) {
    for (const char* k : {"bsfc_rpm", "bsfc_Nm", "bsfc_g_kWh"})
      if (e.has(k)) e.fail(k, "the fuel map is in fuel_map (give the file or the inline bsfc_… keys, not both)");
    std::string path;
    const std::string text = read_data_file(e, "fuel_map", "fuel map", path);
    FuelMap m = parse_fuel_map_csv(text, path);
    check_fuel_map(m, d, path);
    d.fuel_map = m;
    p.fuel_map_file = path;
  } else if (e.has("bsfc_rpm")) {
    FuelMap g;
    const auto w = e.optional_numbers("bsfc_rpm");
    const auto T = e.optional_numbers("bsfc_Nm");
    if (!T) e.fail("bsfc_Nm", "missing (the torque axis of the BSFC map)");
    if (!e.has("bsfc_g_kWh")) e.fail("bsfc_g_kWh", "missing (rows of g/kWh, one per bsfc_rpm)");
    for (double x : *w) g.speed.push_back(x * units::rpm);
    g.torque = *T;
    const auto rows = e.optional_numbers("bsfc_g_kWh");  // flattened row by row
    if (rows->size() != w->size() * T->size())
      e.fail("bsfc_g_kWh", fmt::format("has {} values; a {}×{} map needs {} (row by row, one row per bsfc_rpm)",
                                       rows->size(), w->size(), T->size(), w->size() * T->size()));
    for (double b : *rows) {
      if (!(b > 0)) e.fail("bsfc_g_kWh", "every BSFC must be positive");
      g.z.push_back(b * 1e-3 / 3.6e6);  // g/kWh → kg/J
    }
    try {
      g.validate("BSFC map");
    } catch (const std::invalid_argument& x) {
      e.fail("bsfc_rpm", x.what());
    }
    d.fuel_map = g;
  }
  p.fuel_density = within(e, "fuel_density_kg_L", p.fuel_density / 1e3, 0.6, 1.1) * 1e3;
  e.done();
  try {
    d.validate();
  } catch (const std::invalid_argument& x) {
    e.fail_table(x.what());
  }
}

void read_inertia(TableReader r, Inertias& in, double& engine, double& wheels) {
  if (auto v = r.optional_positive("engine_kgm2", 1e6)) engine = *v;
  in.unit_1 = nonnegative(r, "pump_kgm2", 0.0);
  in.unit_2 = nonnegative(r, "motor_kgm2", 0.0);
  in.output = nonnegative(r, "output_kgm2", 0.0);
  wheels = nonnegative(r, "wheels_kgm2", wheels);
  in.sun = nonnegative(r, "sun_kgm2", 0.0);
  in.ring = nonnegative(r, "ring_kgm2", 0.0);
  in.carrier = nonnegative(r, "carrier_kgm2", 0.0);
  in.planetary_ratio = nonnegative(r, "planetary_ratio", 0.0);
  if ((in.sun > 0 || in.ring > 0 || in.carrier > 0) && !(in.planetary_ratio > 0))
    r.fail("planetary_ratio", "missing: member inertias need the planetary's stationary ratio R/S");
  r.done();
}

void read_vehicle(TableReader r, CycleProblem& p) {
  VehicleDynamics& v = p.spec.vehicle;
  v.mass = r.positive("mass_kg", 1e7);
  v.rolling_resistance = nonnegative(r, "rolling_resistance", 0.0);
  v.cd_a = nonnegative(r, "cd_A_m2", 0.0);
  v.air_density = nonnegative(r, "air_density_kgm3", 1.2);
  v.viscous = nonnegative(r, "viscous_Ns_m", 0.0);
  v.final_drive_efficiency = efficiency(r, "final_drive_efficiency", 1.0);
  v.wheel_viscous = nonnegative(r, "wheel_viscous_Nms", 0.0);
  v.wheel_coulomb = nonnegative(r, "wheel_coulomb_Nm", 0.0);
  v.brake_torque_max = nonnegative(r, "brake_torque_Nm", 0.0);
  v.still_speed = r.optional_positive("still_speed_kmh", 10.0).value_or(0.036) * units::kmh;
  const std::string tyre = r.choice("tyre", {"rolling", "slip"}, "rolling");
  v.tyre.slip = tyre == "slip";
  if (v.tyre.slip) {
    v.tyre.normal_force = r.optional_positive("tyre_normal_force_kN", 1e6).value_or(v.mass * kGravity / units::kN) * units::kN;
    v.tyre.k = r.optional_positive("tyre_k", 1e4).value_or(10.0);
    v.tyre.e = r.optional_positive("tyre_e_kmh", 100.0).value_or(0.36) * units::kmh;
  } else {
    for (const char* k : {"tyre_normal_force_kN", "tyre_k", "tyre_e_kmh"})
      if (r.has(k)) r.fail(k, "a slip-tyre key, but tyre = \"rolling\"");
  }
  if (r.has("draft")) {
    TableReader d = r.table("draft");
    v.draft.F_i = d.optional_positive("F_i", 100.0).value_or(1.0);
    v.draft.A = nonnegative(d, "A_N", 0.0);
    v.draft.B = nonnegative(d, "B_N_h_km", 0.0);
    v.draft.C = nonnegative(d, "C_N_h2_km2", 0.0);
    v.draft.width = d.positive("width", 1e3);
    v.draft.depth = d.optional_positive("depth_cm", 1e3).value_or(1.0);
    d.done();
  }
  r.done();
}

void read_hydraulics(TableReader r, CycleProblem& p) {
  LoopDynamics& l = p.spec.loop;
  l.line_volume = r.positive("line_volume_L", 1e4) * 1e-3;
  if (auto pc = r.optional_positive("relief_bar", 1e4)) {
    l.relief_pressure = *pc * units::bar;
    l.relief_slope = r.optional_positive("relief_slope_Lmin_per_bar", 1e6).value_or(10.0) * units::lpm / units::bar;
  } else if (r.has("relief_slope_Lmin_per_bar")) {
    r.fail("relief_slope_Lmin_per_bar", "needs relief_bar (the cracking pressure)");
  }
  if (auto co = r.optional_positive("pressure_cutoff_bar", 1e4)) {
    l.cutoff_pressure = *co * units::bar;
    if (!(l.cutoff_pressure < l.relief_pressure)) r.fail("pressure_cutoff_bar", "must be below relief_bar");
    if (auto w = r.optional_positive("pressure_cutoff_band_bar", 1e4)) {
      if (!(*w < *co)) r.fail("pressure_cutoff_band_bar", "must be below pressure_cutoff_bar");
      l.cutoff_band = *w * units::bar;
    }
  } else if (r.has("pressure_cutoff_band_bar")) {
    r.fail("pressure_cutoff_band_bar", "needs pressure_cutoff_bar");
  }
  const auto actuator = [&](const char* tau_key, const char* rate_key, Actuator& a) {
    a.time_constant = nonnegative(r, tau_key, nonnegative(r, "actuator_time_s", 0.1));
    a.rate_limit = r.optional_positive(rate_key, 1e6).value_or(r.optional_positive("actuator_rate_per_s", 1e6).value_or(kInf));
  };
  actuator("pump_actuator_time_s", "pump_actuator_rate_per_s", p.spec.actuator_1);
  actuator("motor_actuator_time_s", "motor_actuator_rate_per_s", p.spec.actuator_2);
  p.spec.smoothing.omega = r.optional_positive("sign_width_rpm", 1e3).value_or(1.0) * units::rpm;
  p.spec.smoothing.mesh = p.spec.smoothing.omega;
  p.spec.smoothing.dp = r.optional_positive("sign_width_bar", 100.0).value_or(0.01) * units::bar;
  r.done();
}

void read_simulation(TableReader r, CycleProblem& p, bool has_trace) {
  const auto t_end = r.optional_positive("t_end_s", 1e10);
  if (t_end) p.cycle.t_end = *t_end;
  else if (!has_trace) r.fail("t_end_s", "missing (the run's length; a trace gives its own)");
  const std::string method = r.choice("method", {"dynamic", "quasi_static"}, "dynamic");
  if (method == "quasi_static" && !has_trace)
    r.fail("method", "the quasi-static mode works a trace back to the engine: give [cycle] trace");
  p.options.method = method == "dynamic" ? SimulationOptions::Method::dynamic : SimulationOptions::Method::quasi_static;
  IntegratorOptions& i = p.options.integrator;
  // The quasi-static grid: step_s where given, else the trace's own.
  if (method == "quasi_static" && r.has("step_s")) p.options.quasi_static_step = r.positive("step_s", 1.0);
  i.step = r.optional_positive("step_s", 1e6).value_or(0.02);
  if (i.step > 1.0) r.fail("step_s", "must be at most 1 s (the loop pressure moves in milliseconds)");
  p.options.output_interval = nonnegative(r, "output_interval_s", std::max(0.1, i.step));
  if (p.options.output_interval > 0) {
    const double k = p.options.output_interval / i.step;
    if (k < 1.0 - 1e-9 || std::abs(k - std::round(k)) > 1e-6 * k)
      r.fail("output_interval_s", fmt::format("must be a whole number of steps (step_s = {})", i.step));
  }
  if (auto tol = r.optional_positive("newton_tolerance", 1.0)) {
    if (*tol > 1e-3) r.fail("newton_tolerance", "must be at most 0.001");
    i.newton_tolerance = *tol;
  }
  const long long halvings = r.integer("max_halvings", 12);
  if (halvings < 0 || halvings > 30) r.fail("max_halvings", "must be 0 to 30");
  i.max_halvings = int(halvings);
  p.error_estimate = r.boolean("error_estimate", true);
  const std::string start = r.choice("start", {"rest", "steady"}, "rest");
  p.cycle.start = start == "rest" ? WorkCycle::Start::at_rest : WorkCycle::Start::steady;
  p.cycle.v_start = nonnegative(r, "v_start_kmh", 0.0) * units::kmh;
  if (has_trace && r.has("v_start_kmh")) r.fail("v_start_kmh", "a trace starts at its own first speed");
  r.done();
}

// [control]: how the engine's speed is chosen. The operating line's speed range defaults to
// what both the fuel map and the full-load curve cover.
void read_control(TableReader r, CycleProblem& p, bool engine_schedule) {
  EngineControl& c = p.cycle.control;
  const std::string s = r.choice("strategy", {"set_speed", "operating_line"}, "set_speed");
  const EngineDynamics& e = p.spec.engine;
  double lo = 0.0, hi = 0.0;
  if (e.fuel_map) {
    lo = e.fuel_map->speed.front();
    hi = e.fuel_map->speed.back();
    if (!e.model_two) {
      lo = std::max(lo, e.full_load.x.front());
      hi = std::min(hi, e.full_load.x.back());
    }
  }
  c.omega_lo = within(r, "min_speed_rpm", lo / units::rpm, 1.0, 1e5) * units::rpm;
  c.omega_hi = within(r, "max_speed_rpm", hi / units::rpm, 1.0, 1e5) * units::rpm;
  c.rate = within(r, "speed_rate_rpm_per_s", c.rate / units::rpm, 1.0, 1e5) * units::rpm;
  c.reserve = within(r, "power_reserve_pct", c.reserve * 100.0, 0.0, 100.0) / 100.0;
  if (s == "operating_line") {
    if (!e.fuel_map) r.fail("strategy", "the operating line is the fuel map's: give [engine] fuel_map = \"FILE.csv\"");
    if (!p.cycle.trace) r.fail("strategy", "the operating line plans the engine's speed for a trace: give [cycle] trace");
    if (engine_schedule) r.fail("strategy", "the operating line plans the engine's speed: [cycle] engine_rpm is set_speed's");
    if (!(c.omega_hi > c.omega_lo))
      r.fail("max_speed_rpm", fmt::format("must be above min_speed_rpm ({:.0f} rpm)", c.omega_lo / units::rpm));
  }
  r.done();
  try {
    set_strategy(p, s == "operating_line" ? EngineControl::Strategy::operating_line : EngineControl::Strategy::set_speed);
  } catch (const std::invalid_argument& x) {
    r.fail("strategy", x.what());
  }
}

void read_cycle(TableReader r, CycleProblem& p) {
  Schedules& s = p.cycle.schedules;
  const double w_default = p.machine.engine.speed;
  s.engine_speed = read_schedule(r, "engine_rpm", units::rpm, 1.0, 1e5, w_default / units::rpm);
  s.brake = read_schedule(r, "brake", 1.0, 0.0, 1.0, 0.0);
  if (r.has("trace")) {
    const std::string name = r.string("trace");
    const std::filesystem::path path = std::filesystem::path(r.file()).parent_path() / name;
    for (const char* k : {"eps_1", "eps_2", "load_kN", "grade_pct"})
      if (r.has(k)) r.fail(k, "a trace gives the settings (by the driver), its load and grade (F_kN, grade_pct columns)");
    std::string text, why;
    if (!read_input_file(path.string(), "trace file", kMaxProblemFileBytes, text, why)) r.fail("trace", why);
    p.trace_file = path.string();
    parse_trace_csv(text, path.string(), p.cycle);
    if (r.has("driver")) {
      TableReader d = r.table("driver");
      Driver& g = p.cycle.driver;
      // Ranges: a setting's whole travel for 0.1 km/h of error at most, and as physical.
      g.k_p = within(d, "k_p_per_kmh", g.k_p * units::kmh, 1e-6, 20.0) / units::kmh;
      g.k_i = within(d, "k_i_per_km", g.k_i * 1e3, 0.0, 1e5) / 1e3;
      g.brake_tolerance = within(d, "brake_tolerance_kmh", g.brake_tolerance / units::kmh, 0.0, 20.0) * units::kmh;
      g.k_brake = within(d, "k_brake_per_kmh", g.k_brake * units::kmh, 0.0, 100.0) / units::kmh;
      g.overspeed = within(d, "engine_overspeed_pct", g.overspeed * 100.0, 0.1, 100.0) / 100.0;
      g.hold_speed = within(d, "hold_speed_kmh", g.hold_speed / units::kmh, 0.01, 10.0) * units::kmh;
      g.preview = within(d, "preview_s", g.preview, 0.0, 10.0);
      if (d.boolean("reverse", false)) g.s_min = -2.0;
      d.done();
    }
    if (p.cycle.driver.s_min >= 0.0 && p.cycle.trace->speed.min_value() < 0.0)
      r.fail("trace", fmt::format("{}: the trace reverses (v_kmh down to {:.1f}); set reverse = true in [cycle.driver]",
                                  one_line(path.string()), p.cycle.trace->speed.min_value() / units::kmh));
  } else {
    if (r.has("driver")) r.fail("driver", "the driver follows a trace: give trace = \"FILE.csv\"");
    s.eps_1 = read_schedule(r, "eps_1", 1.0, -1.0, 1.0, 0.0);
    s.eps_2 = read_schedule(r, "eps_2", 1.0, -1.0, 1.0, 1.0);
    s.load_force = read_schedule(r, "load_kN", units::kN, -1e6, 1e6, 0.0);
    s.grade = read_schedule(r, "grade_pct", 0.01, -100.0, 100.0, 0.0);
    if (!r.has("eps_1")) r.fail("eps_1", "missing (a setting or [[t_s, ε_1], …]), or give trace = \"FILE.csv\"");
  }
  r.done();
}

}  // namespace

void set_method(CycleProblem& p, SimulationOptions::Method m) {
  if (m == SimulationOptions::Method::quasi_static && !p.cycle.trace)
    throw std::invalid_argument("the quasi-static mode works a trace back to the engine: the problem has no [cycle] trace");
  p.options.method = m;
}

void set_strategy(CycleProblem& p, EngineControl::Strategy s) {
  EngineControl& c = p.cycle.control;
  c.strategy = s;
  if (s == EngineControl::Strategy::set_speed) return;
  if (!p.spec.engine.fuel_map) throw std::invalid_argument("the operating line needs the engine's fuel map ([engine] fuel_map)");
  if (!p.cycle.trace) throw std::invalid_argument("the operating line plans the engine's speed for a trace");
  if (c.line.power.empty()) c.line = min_fuel_line(p.spec.engine, c.omega_lo, c.omega_hi);
}

void parse_trace_csv(const std::string& text, const std::string& path, WorkCycle& cycle) {
  CsvRows rows(text, path);
  Trace tr;
  PiecewiseLinear grade, load;
  int c_g = -1, c_f = -1;
  if (rows.read_header()) {
    const std::vector<int> c = rows.columns({"t_s", "v_kmh", "grade_pct", "F_kN"});
    const int c_t = c[0], c_v = c[1];
    c_g = c[2];
    c_f = c[3];
    if (c_t < 0 || c_v < 0) rows.fail("the header needs t_s and v_kmh");
    while (rows.next()) {
      const double t = rows.number(c_t), v = rows.number(c_v);
      if (t < 0) rows.fail(fmt::format("t_s = {}: negative time", t));
      if (t > 1e9) rows.fail(fmt::format("t_s = {}: beyond 1e9 s (its physical range)", t));
      if (!tr.speed.x.empty() && !(t > tr.speed.x.back()))
        rows.fail(fmt::format("t_s = {}: does not follow {} (times must increase strictly)", t, tr.speed.x.back()));
      if (!(std::abs(v) <= 400)) rows.fail(fmt::format("v_kmh = {}: must be in [-400, 400] (negative: reversing)", v));
      tr.speed.x.push_back(t);
      tr.speed.y.push_back(v * units::kmh);
      if (c_g >= 0) {
        const double g = rows.number(c_g);
        if (std::abs(g) > 100) rows.fail(fmt::format("grade_pct = {}: must be in [-100, 100]", g));
        grade.x.push_back(t);
        grade.y.push_back(g * 0.01);
      }
      if (c_f >= 0) {
        const double F = rows.number(c_f);
        if (!(std::abs(F) <= 1e5)) rows.fail(fmt::format("F_kN = {}: must be in [-100000, 100000] (its physical range)", F));
        load.x.push_back(t);
        load.y.push_back(F * units::kN);
      }
    }
  }
  if (tr.speed.x.size() < 2) throw ProblemError(fmt::format("{}: a trace needs at least two rows (t_s, v_kmh)", rows.shown()));
  cycle.trace = tr;
  if (c_g >= 0) cycle.schedules.grade = grade;
  if (c_f >= 0) cycle.schedules.load_force = load;
  if (!(cycle.t_end > 0)) cycle.t_end = tr.speed.x.back();
}

CycleProblem parse_cycle_problem(const std::string& text, const std::string& path, const std::vector<std::string>& other_tables) {
  const toml::table doc = parse_toml(text, path);
  CycleProblem p;
  p.path = path;
  p.echo = to_json(doc);
  TableReader top(doc, path, "");
  for (const std::string& k : other_tables) top.skip(k);
  p.name = top.optional_string("name").value_or("");
  p.description = top.optional_string("description").value_or("");
  p.source = top.optional_string("source").value_or("");
  p.machine.path = path;
  read_machine(top, p.machine, true);
  p.spec.transmission = p.machine.transmission;
  read_engine(top.table("engine"), p);
  p.spec.vehicle.final_drive = p.machine.vehicle.final_drive;
  p.spec.vehicle.wheel_radius = p.machine.vehicle.wheel_radius;
  double wheels = 0.0;
  if (top.has("inertia")) read_inertia(top.table("inertia"), p.spec.inertias, p.spec.engine.inertia, wheels);
  read_vehicle(top.table("vehicle"), p);
  p.spec.vehicle.wheel_inertia = wheels;
  if (p.spec.vehicle.tyre.slip && !(wheels > 0))
    top.table("vehicle").fail("tyre", "a slipping tyre needs the wheels' inertia: give [inertia] wheels_kgm2");
  read_hydraulics(top.table("hydraulics"), p);
  // [cycle] before [simulation]: a trace sets the run's length.
  const bool has_trace = top.table("cycle").has("trace");
  read_cycle(top.table("cycle"), p);
  const double t_trace = p.cycle.t_end;
  p.cycle.t_end = 0;
  static const toml::table empty;
  read_simulation(top.has("simulation") ? top.table("simulation") : TableReader(empty, path, "simulation"), p, has_trace);
  if (!(p.cycle.t_end > 0)) p.cycle.t_end = t_trace;
  read_control(top.has("control") ? top.table("control") : TableReader(empty, path, "control"), p,
               top.table("cycle").has("engine_rpm"));
  top.done();
  try {
    p.spec.validate();
    p.cycle.validate();
  } catch (const std::invalid_argument& e) {
    throw ProblemError(fmt::format("{}: {}", one_line(path), one_line(e.what())));
  }
  if (p.cycle.trace) {
    // A trace the vehicle cannot reach at all: above the lossless top speed at the set speed.
    const auto& c = p.spec.transmission.circuit;
    if (auto oc = std::get_if<OutputCoupled<double>>(&c)) {
      const double w_set = p.cycle.control.strategy == EngineControl::Strategy::operating_line
                               ? p.cycle.control.omega_hi
                               : p.cycle.schedules.engine_speed.max_value();
      const double v_top = std::abs(lockup_ratio(*oc)) * w_set * p.spec.vehicle.wheel_radius / p.spec.vehicle.final_drive;
      const double v_max = std::max(p.cycle.trace->speed.max_value(), -p.cycle.trace->speed.min_value());
      if (v_max > v_top * 1.0001)
        throw ProblemError(fmt::format("{}: the trace reaches {:.1f} km/h; this transmission's top speed (lockup, ε_2 = 0, "
                                       "at {:.0f} rpm) is {:.1f} km/h",
                                       one_line(p.trace_file), v_max / units::kmh, w_set / units::rpm, v_top / units::kmh));
    }
  }
  return p;
}

CycleProblem load_cycle_problem(const std::string& path, const std::vector<std::string>& other_tables) {
  return parse_cycle_problem(read_text_file(path, "problem file"), path, other_tables);
}

}  // namespace hmt::io

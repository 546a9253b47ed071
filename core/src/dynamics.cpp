// Validation, names and small helpers of the dynamic powertrain (engine.hpp, vehicle.hpp,
// hydraulic_loop.hpp, powertrain.hpp, work_cycle.hpp, tr_bdf2.hpp, simulation.hpp).
#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "hmt/simulation.hpp"
#include "hmt/units.hpp"

namespace hmt {
namespace {

void require_positive(const char* field, double v) {
  require_option(std::isfinite(v) && v > 0.0, field, v, "must be finite and > 0");
}
void require_nonnegative(const char* field, double v) {
  require_option(std::isfinite(v) && v >= 0.0, field, v, "must be finite and ≥ 0");
}

}  // namespace

void EngineDynamics::validate() const {
  if (model_two) {
    require_positive("engine.P_max", model_two->P_max);
    require_positive("engine.w_pp", model_two->w_pp);
    require_nonnegative("engine.w_pt", model_two->w_pt);
    require_option(model_two->w_pt < model_two->w_pp, "engine.w_pt", model_two->w_pt,
                   "the speed of peak torque must be below the speed of peak power");
  } else {
    full_load.validate("engine full-load curve");
  }
  drag.validate("engine motoring curve");
  require_positive("engine.inertia", inertia);
  require_option(std::isfinite(accessory_0), "engine.accessory_0", accessory_0, "must be finite");
  require_option(std::isfinite(accessory_1), "engine.accessory_1", accessory_1, "must be finite");
  if (governor.kind == GovernorKind::droop) {
    require_option(governor.droop > 0.0 && governor.droop < 1.0, "engine.governor.droop", governor.droop, "must be in (0, 1)");
  } else {
    require_nonnegative("engine.governor.k_p", governor.k_p);
    require_nonnegative("engine.governor.k_i", governor.k_i);
    require_positive("engine.governor.t_antiwindup", governor.t_antiwindup);
  }
  if (fuel_map) fuel_map->validate("engine fuel map");
}

double EngineDynamics::rated_speed() const {
  if (model_two) return model_two->w_pp;
  double best = full_load.x.front(), p = -1.0;
  for (std::size_t k = 0; k < full_load.x.size(); ++k)
    if (full_load.x[k] * full_load.y[k] > p) {
      p = full_load.x[k] * full_load.y[k];
      best = full_load.x[k];
    }
  return best;
}

double EngineDynamics::max_power() const {
  if (model_two) return model_two->P_max;
  double p = 0.0;
  for (std::size_t k = 0; k < full_load.x.size(); ++k) p = std::max(p, full_load.x[k] * full_load.y[k]);
  return p;
}

void VehicleDynamics::validate() const {
  require_positive("vehicle.mass", mass);
  require_nonnegative("vehicle.rolling_resistance", rolling_resistance);
  require_nonnegative("vehicle.cd_a", cd_a);
  require_nonnegative("vehicle.air_density", air_density);
  require_nonnegative("vehicle.viscous", viscous);
  require_positive("vehicle.final_drive", final_drive);
  require_option(final_drive_efficiency > 0.0 && final_drive_efficiency <= 1.0, "vehicle.final_drive_efficiency",
                 final_drive_efficiency, "must be an efficiency in (0, 1]");
  require_positive("vehicle.wheel_radius", wheel_radius);
  require_nonnegative("vehicle.wheel_inertia", wheel_inertia);
  require_nonnegative("vehicle.wheel_viscous", wheel_viscous);
  require_nonnegative("vehicle.wheel_coulomb", wheel_coulomb);
  require_nonnegative("vehicle.brake_torque_max", brake_torque_max);
  require_positive("vehicle.still_speed", still_speed);
  if (tyre.slip) {
    require_positive("vehicle.tyre.normal_force", tyre.normal_force);
    require_positive("vehicle.tyre.k", tyre.k);
    require_positive("vehicle.tyre.e", tyre.e);
    require_option(wheel_inertia > 0.0, "vehicle.wheel_inertia", wheel_inertia,
                   "a slipping tyre needs the wheel's inertia (> 0)");
  }
  if (draft.active()) {
    require_nonnegative("vehicle.draft.F_i", draft.F_i);
    require_nonnegative("vehicle.draft.width", draft.width);
    require_nonnegative("vehicle.draft.depth", draft.depth);
  }
}

void LoopDynamics::validate() const {
  require_positive("hydraulics.line_volume", line_volume);
  require_option(relief_pressure > 0.0, "hydraulics.relief_pressure", relief_pressure, "must be > 0");
  require_nonnegative("hydraulics.relief_slope", relief_slope);
  if (std::isfinite(relief_pressure))
    require_option(relief_slope > 0.0, "hydraulics.relief_slope", relief_slope, "a relief valve needs a slope > 0");
  require_option(cutoff_pressure > 0.0, "hydraulics.cutoff_pressure", cutoff_pressure, "must be > 0");
  if (has_cutoff()) {
    require_option(cutoff_pressure < relief_pressure, "hydraulics.cutoff_pressure", cutoff_pressure,
                   "must be below the relief valves' setting");
    require_option(std::isfinite(cutoff_band) && cutoff_band >= 0.0 && cutoff_band < cutoff_pressure, "hydraulics.cutoff_band",
                   cutoff_band, "must be ≥ 0 and below the cut-off pressure");
  }
}

void Actuator::validate(const char* which) const {
  require_nonnegative(which, time_constant);
  require_option(rate_limit > 0.0, which, rate_limit, "the rate limit must be > 0");
}

void Inertias::validate() const {
  for (auto [name, v] : {std::pair{"inertia.unit_1", unit_1}, {"inertia.unit_2", unit_2}, {"inertia.output", output},
                         {"inertia.sun", sun}, {"inertia.ring", ring}, {"inertia.carrier", carrier}})
    require_nonnegative(name, v);
  require_nonnegative("inertia.planetary_ratio", planetary_ratio);
  if ((sun > 0 || ring > 0 || carrier > 0) && !(planetary_ratio > 0))
    require_option(false, "inertia.planetary_ratio", planetary_ratio,
                   "planetary member inertias need the stationary ratio R/S (> 0)");
}

void WorkCycle::validate() const {
  require_positive("cycle.t_end", t_end);
  schedules.eps_1.validate("eps_1 schedule");
  schedules.eps_2.validate("eps_2 schedule");
  schedules.engine_speed.validate("engine speed schedule");
  schedules.load_force.validate("load schedule");
  schedules.grade.validate("grade schedule");
  schedules.brake.validate("brake schedule");
  for (const PiecewiseLinear* s : {&schedules.eps_1, &schedules.eps_2})
    for (double e : s->y) require_option(e >= -1.0 && e <= 1.0, "cycle.eps schedule", e, "a setting must be in [-1, 1]");
  for (double b : schedules.brake.y) require_option(b >= 0.0 && b <= 1.0, "cycle.brake schedule", b, "must be in [0, 1]");
  for (double w : schedules.engine_speed.y) require_positive("cycle.engine speed schedule", w);
  control.validate();
  require_option(control.strategy == EngineControl::Strategy::set_speed || bool(trace), "cycle.control.strategy", 1.0,
                 "the operating line plans the engine's speed for a trace");
  require_option(std::isfinite(v_start), "cycle.v_start", v_start, "must be finite");
  if (trace) trace->speed.validate("speed trace");
  require_positive("driver.k_p", driver.k_p);
  require_nonnegative("driver.k_i", driver.k_i);
  require_positive("driver.t_antiwindup", driver.t_antiwindup);
  require_in("driver.s_min", driver.s_min, -2.0, 2.0);
  require_nonnegative("driver.k_brake", driver.k_brake);
  require_nonnegative("driver.brake_tolerance", driver.brake_tolerance);
  require_option(std::isfinite(driver.overspeed) && driver.overspeed > 0.0 && driver.overspeed <= 1.0, "driver.overspeed",
                 driver.overspeed, "must be in (0, 1]");
  require_positive("driver.hold_speed", driver.hold_speed);
  require_in("driver.preview", driver.preview, 0.0, 10.0);
}

void IntegratorOptions::validate() const {
  require_option(std::isfinite(step) && step > 0.0 && step <= 10.0, "IntegratorOptions.step", step, "must be in (0, 10] s");
  require_option(max_newton >= 2 && max_newton <= 100, "IntegratorOptions.max_newton", max_newton, "must be 2 to 100");
  require_option(newton_tolerance > 0.0 && newton_tolerance <= 1e-3, "IntegratorOptions.newton_tolerance",
                 newton_tolerance, "must be in (0, 0.001]");
  require_option(max_halvings >= 0 && max_halvings <= 30, "IntegratorOptions.max_halvings", max_halvings,
                 "must be 0 to 30");
}

void SimulationOptions::validate() const {
  integrator.validate();
  require_option(std::isfinite(output_interval) && output_interval >= 0.0, "SimulationOptions.output_interval",
                 output_interval, "must be finite and ≥ 0");
  if (output_interval > 0.0) {
    const double k = output_interval / integrator.step;
    require_option(k >= 1.0 - 1e-9 && std::abs(k - std::round(k)) <= 1e-6 * k, "SimulationOptions.output_interval",
                   output_interval, "must be a whole number of steps (step " + number_text(integrator.step) + " s)");
  }
}

const char* to_string(SimulationStatus s) {
  switch (s) {
    case SimulationStatus::ok: return "ok";
    case SimulationStatus::integrator_failure: return "integrator_failure";
    case SimulationStatus::interrupted: return "interrupted";
    case SimulationStatus::no_start: return "no_start";
  }
  return "?";
}

const char* energy_name(int k) {
  static const char* names[] = {"engine",         "engine_motoring", "accessories",    "pump_leakage",
                                "pump_torque",    "motor_leakage",   "motor_torque",   "gear_1",
                                "gear_2",         "mech_path",       "relief_valve",   "final_drive",
                                "wheel_friction", "brakes",          "tyre_slip",      "rolling",
                                "aero",           "vehicle_viscous", "work_load",      "work_draft",
                                "work_grade",     "trans_in",        "trans_back",     "trans_out",
                                "fuel",           "distance",        "engine_back",    "brake_driving",
                                "net_distance"};
  static_assert(sizeof(names) / sizeof(names[0]) == kQuadratures);
  return k >= 0 && k < kQuadratures ? names[k] : "?";
}

const char* limit_name(int k) {
  static const char* names[] = {"engine_full_load", "relief_valve", "settings_travel", "unit_overspeed", "pressure_cutoff"};
  static_assert(sizeof(names) / sizeof(names[0]) == kLimits);
  return k >= 0 && k < kLimits ? names[k] : "?";
}

std::vector<SeriesColumn> series_columns() {
  using namespace units;
  std::vector<SeriesColumn> c = {
      {"t_s", 1.0},          {"engine_rpm", rpm},      {"output_rpm", rpm},     {"v_kmh", kmh},
      {"dp_bar", bar},       {"eps_1", 1.0},           {"eps_2", 1.0},          {"governor_z", 1.0},
      {"driver_z", 1.0},     {"v_ref_kmh", kmh},       {"eps_1_cmd", 1.0},      {"eps_2_cmd", 1.0},
      {"engine_set_rpm", rpm}, {"T_engine_Nm", 1.0},   {"fuel_fraction", 1.0},  {"M_accessory_Nm", 1.0},
      {"pump_rpm", rpm},     {"motor_rpm", rpm},       {"M_pump_Nm", 1.0},      {"M_motor_Nm", 1.0},
      {"Q_pump_Lmin", lpm},  {"Q_motor_Lmin", lpm},    {"Q_relief_Lmin", lpm},  {"M_in_Nm", 1.0},
      {"M_out_Nm", 1.0},     {"P_in_kW", kW},          {"P_out_kW", kW},        {"P_h_kW", kW},
      {"eta", 1.0},          {"wheel_rpm", rpm},       {"F_t_kN", kN},          {"F_resist_kN", kN},
      {"F_brake_kN", kN},    {"slip", 1.0},            {"F_load_kN", kN},       {"grade", 1.0}};
  for (int k = kFirstLoss; k <= kLastLoss; ++k) c.push_back({fmt::format("P_{}_kW", energy_name(k)), kW});
  c.push_back({"P_engine_kW", kW});
  return c;
}

std::string integration_failure_message(double t, double h, int halvings) {
  return fmt::format("the integrator did not converge in the step from t = {} s (step {} s, even halved {} times)",
                     number_text(t), number_text(h), halvings);
}

}  // namespace hmt

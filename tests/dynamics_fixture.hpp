#pragma once
// The dynamic runs the tests share: the thesis machine, held commands, run options.
#include "helpers.hpp"
#include "hmt/simulation.hpp"
#include "hmt/units.hpp"

namespace hmt::test {

// The thesis machine (tables 4.1/4.2 and chapter 6) with an engine of our choosing:
// model two with 110 kW at 2200 rpm, peak torque at 1400 rpm; a 10 t vehicle.
inline PowertrainSpec<double> thesis_machine(bool output_coupled, LossModel<double> loss = ConstantEfficiency<double>{0.88, 0.88}) {
  PowertrainSpec<double> s;
  s.transmission = thesis_transmission(output_coupled, loss);
  s.engine.model_two = EngineModelTwo{110e3, 2200 * units::rpm, 1400 * units::rpm};
  s.engine.drag = PiecewiseLinear{{0.0, 300.0}, {20.0, 60.0}};
  s.engine.inertia = 1.5;
  s.inertias.unit_1 = 0.02;
  s.inertias.unit_2 = 0.04;
  s.inertias.output = 0.1;
  s.vehicle.mass = 10000;
  s.vehicle.final_drive = 36.5;
  s.vehicle.wheel_radius = 0.905;
  s.vehicle.wheel_inertia = 20;
  s.loop.line_volume = 1e-3;
  s.actuator_1 = {0.1, 2.0};
  s.actuator_2 = {0.1, 2.0};
  return s;
}

inline WorkCycle held(double eps_1, double eps_2, double rpm, double load_N, double t_end) {
  WorkCycle c;
  c.schedules.eps_1 = {{0.0}, {eps_1}};
  c.schedules.eps_2 = {{0.0}, {eps_2}};
  c.schedules.engine_speed = {{0.0}, {rpm * units::rpm}};
  c.schedules.load_force = {{0.0}, {load_N}};
  c.t_end = t_end;
  return c;
}

inline SimulationOptions options(double step, double output = 0.0) {
  SimulationOptions o;
  o.integrator.step = step;
  o.output_interval = output;
  return o;
}

}  // namespace hmt::test

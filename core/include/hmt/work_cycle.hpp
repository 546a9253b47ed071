#pragma once
// What the powertrain is asked to do over time: schedules of the commands, or a speed
// trace and a driver that follows it.
//
// Schedules (piecewise-linear in time, held beyond their ends): ε_1, ε_2, engine set
// speed, load force, grade, brake fraction. With a trace, the driver sets ε_1, ε_2 from
//   s = clamp(s_ff(t) + k_p·(v_ref − v) + z_v, s_min, 2),   dz_v/dt = k_i·(v_ref − v) + (s − s_raw)/τ_aw
// through the control law of the steady inverse solve (ε_1 = clamp(s, −1, 1),
// ε_2 = 1 − max(|s| − 1, 0); steady_state.hpp), where s_ff is the lossless feed-forward: the
// schedule parameter whose settings give the trace's output speed at the set engine speed
// (ε_1·D_1·ω_1 = ε_2·D_2·ω_2). The feedback makes up for leakage and for the engine's droop.
// The service brakes come on when the vehicle runs faster than the trace (in the trace's
// direction) by more than `brake_tolerance`: brake = clamp(k_b·(±(v − v_ref) − tol), 0, 1).
#include <optional>

#include "hmt/piecewise_linear.hpp"

namespace hmt {

struct Schedules {
  PiecewiseLinear eps_1{{0.0}, {0.0}}, eps_2{{0.0}, {1.0}};
  PiecewiseLinear engine_speed{{0.0}, {0.0}};  // set speed [rad/s]
  PiecewiseLinear load_force{{0.0}, {0.0}};    // [N]
  PiecewiseLinear grade{{0.0}, {0.0}};         // tan θ
  PiecewiseLinear brake{{0.0}, {0.0}};         // [0, 1]
};

struct Driver {
  double k_p = 0.1;      // schedule parameter per m/s of speed error
  double k_i = 0.05;     // per m of integrated speed error
  double t_antiwindup = 0.5;  // [s]
  double s_min = 0.0;    // lowest schedule parameter the driver asks for (0: no reverse; −2: full reverse)
  double k_brake = 1.0;  // brake fraction per m/s beyond the tolerance
  double brake_tolerance = 0.1;  // [m/s]
};

struct Trace {
  PiecewiseLinear speed;  // v_ref [m/s]
};

struct WorkCycle {
  Schedules schedules;            // with a trace, its ε schedules are not used
  std::optional<Trace> trace;
  Driver driver;
  double t_end = 0;               // [s]
  double v_start = 0;             // initial vehicle speed [m/s] (a trace starts at its own)
  // How the run starts: at_rest — vehicle at v_start, no loop pressure, engine at its set
  // speed; steady — at the steady operating point of the commands at t = 0 (the vehicle's
  // speed, Δp, engine speed and governor state that hold without acceleration).
  enum class Start { at_rest, steady } start = Start::at_rest;
  void validate() const;          // throws std::invalid_argument naming the field
};

}  // namespace hmt

#pragma once
// What the powertrain is asked to do over time: schedules of the commands, or a speed
// trace and a driver that follows it.
//
// Schedules (piecewise-linear in time, held beyond their ends): ε_1, ε_2, engine set
// speed, load force, grade, brake fraction. With a trace, a driver follows it (below).
//
// The driver (simulation.hpp cycle_commands) is one PI loop on the speed error whose
// output, the demand a = (v_ref − v) + z_v/k_p [m/s of speed error], is split without
// overlap between the driveline and the service brakes. With d = dir·a the demand in the
// trace's direction of travel (dir = −1 on a reversing leg):
//   transmission  s = clamp(s_ff + dir·k_p·max(d, −b), s_min, 2)
//   brakes        brake = clamp(k_b·(−d − b), 0, 1)
// where s_ff is the lossless feed-forward — the schedule parameter whose settings give the
// trace's speed `preview` ahead (for the actuators' lag and the vehicle's response, as a
// driver looks ahead) at the engine speed max(ω_e, ω_set), the setting at which the transmission
// carries no power but its losses — and b the driveline's braking band: `brake_tolerance`
// while the engine runs at or below its set speed, fading linearly to 0 as the back-driven
// engine overspeeds to (1 + `overspeed`)·ω_set (the engine at its motoring limit). So the
// transmission alone decelerates the vehicle for a demand down to −b, below that it sits at
// b's setting and the brakes take the rest; the brakes are never on while the driver asks the
// transmission for drive. ε_1, ε_2 follow s by the control law of the steady inverse solve
// (ε_1 = clamp(s, −1, 1), ε_2 = 1 − max(|s| − 1, 0); steady_state.hpp).
// Integral, with anti-windup:
//   dz_v/dt = k_i·dir·(e − σ·max(e, 0))·(1 − h) + (s − s_raw)/τ_aw + dir·k_p·max(brake_raw − 1, 0)/(k_b·τ_aw)
// with e = dir·(v_ref − v): the integral stops growing while the machine cannot give more
// (σ → 1 as the engine's governor reaches full load or the loop pressure its relief
// setting), while the transmission is at the end of its travel or the brakes at full
// application (back-calculation), and while the driver holds the vehicle at a standstill.
// Hold: where the trace stands still (v_ref = 0), the brakes hold the vehicle, h = clamp(1 −
// |v|/v_hold, 0, 1), and the transmission is asked for no drive (but the feed-forward's, when
// the trace moves within the preview); where the trace moves the brakes hold against rolling
// back, h = clamp(−dir·v/(0.1·v_hold), 0, 1) — a hill start. On a grade steeper than the
// brakes can hold the vehicle rolls back (reported by the run).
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
  double k_p = 0.3;      // schedule parameter per m/s of speed error (> 0)
  double k_i = 0.2;      // per m of integrated speed error
  double t_antiwindup = 0.5;  // [s]
  double s_min = 0.0;    // lowest schedule parameter the driver asks for (0: no reverse; −2: full reverse)
  double k_brake = 1.0;  // brake fraction per m/s of demand beyond the driveline's band
  double brake_tolerance = 0.1;  // b: the driveline's braking band [m/s of demand]
  double overspeed = 0.1;        // engine overspeed (fraction of ω_set) at which driveline braking ends
  double hold_speed = 0.3;       // v_hold [m/s]: below it the brakes hold where the trace stands still
  double preview = 0.3;          // [s]: the feed-forward takes the trace's speed this far ahead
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

#pragma once
// What the powertrain is asked to do over time: schedules of the commands, or a speed
// trace and a driver that follows it.
//
// Schedules (piecewise-linear in time, held beyond their ends): ε_1, ε_2, engine set
// speed, load force, grade, brake fraction. With a trace, a driver follows it (below).
//
// The driver (simulation.hpp cycle_commands) is one PI loop on the speed error whose
// output, the demand d = e + z_v/k_p [m/s], e = dir·(v_ref − v) the error in the direction
// of travel (dir = −1 on a reversing leg; the previewed trace's, so that the driver turns
// while it holds the vehicle at the standstill before a reversal), is split without overlap
// between the driveline and the service brakes:
//   transmission  s = clamp(s_ff + dir·k_p·max(d, −b), s_min, 2), capped at s_0 while braking
//   brakes        brake = clamp(k_b·(−d − b), 0, 1)·g
// s_ff is the lossless feed-forward: the schedule parameter whose settings give the trace's
// speed `preview` ahead (for the actuators' lag and the vehicle's response, as a driver looks
// ahead) at the engine speed max(ω_e, ω_set). b is the driveline's braking band:
// `brake_tolerance` while the engine runs at or below its set speed, fading linearly to 0 as
// the back-driven engine overspeeds to (1 + `overspeed`)·ω_set (its motoring limit). So the
// transmission alone slows the vehicle for a demand down to −b, driving the engine back.
// As the demand falls through the band, s is capped (fully at −b) at the zero-drive setting
// s_0, the lossless one at the vehicle's own speed less 0.01 (the margin its losses need to
// carry power back for certain; the margin fades with b), and below −b the brakes take the
// rest. The setting's floor, 0.5·(b/brake_tolerance) below the lossless setting at the
// vehicle's speed, rises to it as the engine reaches its motoring limit, so that neither the
// demand nor the feed-forward of a decelerating trace drives the engine past it; g, from 0 to 1 as the
// actual settings come within 0.05 of s_0, holds the brakes back until the actuators are there.
// With a pressure cut-off (hydraulic_loop.hpp) the lead of s over the lossless setting at the
// units' speeds that would raise |Δp| further is then taken back through the cut-off's band.
// So the brakes never work against the drive. ε_1, ε_2 follow s by the control law of the
// steady inverse solve (ε_1 = clamp(s, −1, 1), ε_2 = 1 − max(|s| − 1, 0); steady_state.hpp).
// Integral (in the direction of travel, so that the leakage it has learnt to make up carries
// over a reversal), with anti-windup:
//   dz_v/dt = k_i·(e − σ·max(e, 0))·(1 − h) + dir·(s − s_raw)/τ_aw + k_p·max(brake_raw − 1, 0)/(k_b·τ_aw)
// It stops growing while the machine cannot give more (σ → 1 as the engine's governor reaches
// full load or the loop pressure its relief setting or a tenth into its cut-off's band), while the transmission is at the end of
// its travel or the brakes at full application (back-calculation), and while the driver holds.
// Hold h: where the trace, now and previewed, and the vehicle are slower than v_hold, the
// brakes hold, h = clamp(1 − |v|/v_hold, 0, 1)·clamp(1 − max(|v_ref|, |v_ff|)/v_hold, 0, 1)
// (gated by g but near rest, by clamp(1 − |v|/(0.5·v_hold), 0, 1)), and the transmission is
// asked for no drive beyond the feed-forward's; against rolling back the brakes hold at any
// trace speed, h = clamp(−dir·v/(0.5·v_hold), 0, 1) — a hill start. On a grade steeper than
// the brakes hold the vehicle rolls back (reported).
#include <optional>

#include "hmt/operating_line.hpp"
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
  // How the engine's set speed is chosen: schedules.engine_speed (set_speed), or planned from
  // the trace on the operating line (engine_speed_plan.hpp; with_engine_plan fills the schedule).
  EngineControl control;
  double t_end = 0;               // [s]
  double v_start = 0;             // initial vehicle speed [m/s] (a trace starts at its own)
  // How the run starts: at_rest — vehicle at v_start, no loop pressure, engine at its set
  // speed; steady — at the steady operating point of the commands at t = 0 (the vehicle's
  // speed, Δp, engine speed and governor state that hold without acceleration).
  enum class Start { at_rest, steady } start = Start::at_rest;
  void validate() const;          // throws std::invalid_argument naming the field
};

}  // namespace hmt

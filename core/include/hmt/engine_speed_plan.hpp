#pragma once
// The engine speed plan of a trace (`plan_engine_speed`): the set speed the governor is
// given over a cycle, under strategy "operating_line" ([control] of the problem files). At
// each point of a 0.1 s grid the power the trace asks of the engine is
//   the wheel's road load and the acceleration of every inertia (the vehicle and what turns
//   with the output; the engine's own is left to the reserve) at the previewed trace's speed,
//   through the steady inverse solve of the transmission with its losses at the line's
//   speed (iterated: the losses depend on the speed), plus the accessories,
// and raised by `reserve` (the governor needs headroom to follow). The line's speed for it
// is held at or above the lowest speed at which the transmission's settings reach the
// trace's speed (schedule parameter within its travel), then rate-limited both ways in time
// (`rate`, rad/s²: what the engine's inertia and its governor make of a speed change) —
// rising early enough to be there when the power is asked, falling no faster than `rate`.
// A deceleration or standstill asks only the accessories of the engine: the line's speed
// at idle power.
#include "hmt/operating_line.hpp"
#include "hmt/powertrain.hpp"
#include "hmt/work_cycle.hpp"

namespace hmt {

// The engine set speed of `cycle`'s trace for `machine` under `control` (above), as a
// schedule on a 0.1 s grid. Throws std::invalid_argument without a trace.
PiecewiseLinear plan_engine_speed(const PowertrainSpec<double>& machine, const WorkCycle& cycle, const EngineControl& control);

// `cycle` with its engine set speed planned for `machine` where the cycle's control is the
// operating line; the cycle itself otherwise.
WorkCycle with_engine_plan(const PowertrainSpec<double>& machine, const WorkCycle& cycle);

}  // namespace hmt

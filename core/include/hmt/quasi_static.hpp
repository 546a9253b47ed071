#pragma once
// The quasi-static (backward-facing) cycle mode: a trace's demand worked back from the wheel
// to the engine on the trace's own time grid, as the vehicle simulators engineers screen
// designs with do — with the whole transmission, not one efficiency.
//
// Per interval [t_k, t_k+1] of the grid (the trace's breakpoints, ramps longer than 1 s cut into
// even parts; or a uniform `step`), at its
// midpoint speeds and with the accelerations Δv/Δt, Δω_e/Δt (so that Σ power·Δt of every
// inertia is exactly its change of kinetic energy, and the audit closes to the steady
// solves' tolerance):
//   wheel    F_t = road load + M_v·a with a slipping tyre (the slip from F_t, eq 86 inverted),
//            T_wheel = F_t·r_w + wheel friction + brake torque;
//   final    T_d = T_wheel/i_fr + J_d·ω̇_o, M_load = k·T_d (1/η_fd driving, η_fd back), as the
//   drive    dynamic model's final drive on its whole torque;
//   output   M_o = M_load + (M_oo − J_d)·ω̇_o + M_eo·ω̇_e (the reduced inertias of powertrain.hpp);
//   circuit  the steady inverse solve at (ω̄_e, ω̄_o, M_o) with its losses, in the SIMD lanes of
//            the steady batch kernel (intervals kLanes at a time);
//   engine   T_e = M_e + M_acc + M_ee·ω̇_e + M_eo·ω̇_o at the strategy's speed (the set speed,
//            or the operating line's plan, engine_speed_plan.hpp), fuel from its map.
// Braking, blended as the dynamic driver blends it (work_cycle.hpp): the transmission brakes
// the vehicle no harder than at the driver's braking setting, nor the engine beyond its
// motoring torque (fuel cut), nor the loop beyond its pressure limit; the service brakes take
// the rest (a secant on the brake torque, up to the brakes' maximum). Standing still, the
// brakes hold the vehicle.
// An interval the machine cannot deliver — the engine beyond full load, the loop beyond its
// pressure limit (its cut-off's, or the relief setting), a unit above its rated speed, or no steady point (the settings out of their
// travel) — is flagged and counted in `limited` as the dynamic run counts its lag, never
// dropped silently; one without a steady point adds no energies (the audit's residual then
// shows what it lacked). The loop's stored energy is not modelled (Δp is steady).
//
// The result has the dynamic run's schema (SimulationResult): the same totals, and a time
// series of the same columns at the interval midpoints (states the mode has not, NaN).
#include "hmt/simulation.hpp"

namespace hmt {

// Throws std::invalid_argument without a trace; OptionError for invalid options.
// o.integrator.step is ignored; o.quasi_static_step (0: the trace's grid) sets the grid.
SimulationResult<double> simulate_quasi_static(const PowertrainSpec<double>& machine, const WorkCycle& cycle,
                                               const SimulationOptions& o);

}  // namespace hmt

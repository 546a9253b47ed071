#pragma once
// The dynamic powertrain (notes §4, thesis chapter 6) as one system of ODEs, for either
// circuit, every loss model and any scalar: engine with governor, the power split circuit
// (circuit.hpp) with the loop pressure as a state, final drive, wheel, tyre and vehicle.
//
// States x (kStates):
//   ω_e   engine speed          ω_o   transmission output speed    v   vehicle speed
//   Δp    loop pressure         ε_1, ε_2  actual unit settings     z   governor integral
//   z_v   driver integral (trace following)
// Mechanics by virtual work on the two shaft coordinates q = (ω_e, ω_o): every inertia J_k
// turns at ω_k = a_k·ω_e + b_k·ω_o (unit speeds, planetary members, wheel, and with rolling
// without slip the vehicle's mass at r_w/i_fr), so the kinetic energy is ½qᵀMq with the
// lossless reduced mass matrix M = Σ J_k·(a_k, b_k)ᵀ(a_k, b_k), and
//   M·dq/dt = (T_engine − M_acc − M_e,  M_o − M_load)
// where M_e, M_o are the torques the circuit takes and delivers at (ω_e, ω_o, ε, Δp) with
// its gear paths' efficiencies by the direction of power flow (circuit_state), and M_load
// the torque the final drive takes from the output shaft. Inside the transmission the
// inertial torques pass the gears without mesh loss, as in the steady model; the final drive
// loses on the whole torque it carries: M_load = mesh_in(T_wheel/i_fr + J_d·dω_o/dt), J_d
// the inertia beyond it (wheels, and the vehicle's mass when rolling) at output speed, so the
// output row of M·dq/dt = G is solved with the final drive's efficiency by the direction of
// the torque it carries (one linear solve per branch; the branch follows from the sign of
// that torque at the root, the equation being monotone in dω_o/dt).
// Loop pressure, actuators, governor: hydraulic_loop.hpp, engine.hpp.
//
// Energy: every loss and every external work is a rate (kQuadratures) integrated with the
// states, so that over any run
//   E_engine = Δ(kinetic) + Δ(hydraulic) + W_load + W_draft + W_grade + Σ losses
// holds up to the integrator's error (the audit of simulation.hpp reports the residual).
#include <array>
#include <cmath>
#include <limits>
#include <utility>
#include <variant>

#include "hmt/circuit.hpp"
#include "hmt/engine.hpp"
#include "hmt/hydraulic_loop.hpp"
#include "hmt/piecewise_linear.hpp"
#include "hmt/steady_state.hpp"
#include "hmt/vehicle.hpp"

namespace hmt {

namespace state {
inline constexpr int omega_e = 0, omega_o = 1, v = 2, dp = 3, eps_1 = 4, eps_2 = 5, governor = 6, driver = 7;
}
inline constexpr int kStates = 8;

// The integrated energies [J] (and a few other integrals), in this order.
namespace energy {
enum : int {
  engine,          // ∫ max(T_e·ω_e, 0): what the engine delivers at its crank
  engine_motoring, // ∫ max(−T_e·ω_e, 0): absorbed by the dragging engine (a loss)
  accessories,
  pump_leakage, pump_torque, motor_leakage, motor_torque,
  gear_1, gear_2, mech_path, relief_valve,
  final_drive, wheel_friction, brakes, tyre_slip, rolling, aero, vehicle_viscous,
  work_load, work_draft, work_grade,  // external work (grade: potential energy gained)
  trans_in,        // ∫ max(M_e·ω_e, 0)   into the transmission from the engine
  trans_back,      // ∫ max(−M_o·ω_o, 0)  into the transmission from the wheels
  trans_out,       // ∫ max(M_o·ω_o, 0)   out of the transmission to the final drive
  fuel,            // [kg]
  distance,        // ∫ |v|: path length [m]
  engine_back,     // ∫ max(−M_e·ω_e, 0): driven back into the engine by the transmission
  brake_driving,   // ∫ brake power while the transmission's output power M_o·ω_o is positive
  net_distance,    // ∫ v: net displacement [m]
  count
};
}
inline constexpr int kQuadratures = energy::count;
// Names of the loss entries (energy::engine_motoring … vehicle_viscous) as reported.
const char* energy_name(int k);
inline constexpr int kFirstLoss = energy::engine_motoring, kLastLoss = energy::vehicle_viscous;
inline constexpr bool is_transmission_loss(int k) { return k >= energy::pump_leakage && k <= energy::relief_valve; }
// Whether entry k is an energy [J] (fuel is a mass, the distances are lengths).
inline constexpr bool is_energy(int k) {
  return k != energy::fuel && k != energy::distance && k != energy::net_distance;
}

// Inertias besides the engine's [kg·m²]. Planetary members are reduced with the thesis
// layout (circuit.hpp member_speeds: sun on the engine, carrier to the output, ring geared
// to unit 1 (output coupled) or unit 2 (input coupled)); they need the stationary ratio.
struct Inertias {
  double unit_1 = 0, unit_2 = 0, output = 0;
  double sun = 0, ring = 0, carrier = 0;
  double planetary_ratio = 0;  // i0 = R/S; 0 when no member inertia is given
  bool operator==(const Inertias&) const = default;
  void validate() const;
};

// What the commands are at one instant: unit settings, engine set speed, external load,
// grade, brake fraction. Given by schedules or computed by a driver from the state.
template <class V> struct Commands {
  V eps_1, eps_2;  // wanted settings, [−1, 1]
  V omega_set;     // engine set speed [rad/s]
  V load_force;    // F_load [N], against the direction of travel
  V grade;         // tan θ (rise over run)
  V brake;         // fraction of the brake torque, [0, 1]
  V driver_rate;   // dz_v/dt of the driver's integral (0 without a driver)
  V travel;        // how far the driver's setting is clipped at the end of its travel (0 without a driver)
  V cutoff;        // the pressure cut-off's fraction on the driver's setting (0 without a driver or cut-off)
};

// Everything the powertrain shows at one instant, for the time series.
template <class V> struct Signals {
  V T_engine, u_fuel, M_acc;
  V omega_1, omega_2, M_1, M_2, Q_1, Q_2, Q_relief;
  V M_e, M_o, P_in, P_out, P_h, eta;
  V omega_w, F_t, F_resist, F_brake, slip;
  V eps_1_cmd, eps_2_cmd, omega_set, load_force, grade, brake;
};

template <class Circuit, class B1, class B2, class P> struct Powertrain {
  Circuit circuit;
  B1 loss_1;
  B2 loss_2;
  P D_1, D_2;  // [m³/rad]
  EngineDynamics engine;
  Inertias inertias;
  VehicleDynamics vehicle;
  LoopDynamics loop;
  double bulk_modulus;
  Actuator actuator_1, actuator_2;
  SignSmoothing smoothing{0.1, 1e3, 0.1};  // unit friction and leakage signs: 0.1 rad/s, 0.01 bar; meshes 0.1 rad/s
  P max_speed_1 = num::constant<P>(std::numeric_limits<double>::infinity());  // the units' rated |ω| [rad/s]
  P max_speed_2 = num::constant<P>(std::numeric_limits<double>::infinity());
  // Reduced mass matrix entries M_ee, M_eo, M_oo (set by reduce()); m_od the part of M_oo
  // beyond the final drive (J_d), m_os = M_oo − J_d − M_eo²/M_ee the output's own Schur complement.
  P m_ee{}, m_eo{}, m_oo{};
  P m_od{}, m_os{};

  // Reduces the inertias onto (ω_e, ω_o) (call after setting the parameters).
  void reduce();

  // The rates dx/dt and dq/dt (dq may be null) at time t in state x under commands c.
  // sig (may be null) receives the signals.
  template <class V>
  HMT_INLINE void rates(const V* x, const Commands<V>& c, V* dx, V* dq, Signals<V>* sig = nullptr) const {
    using num::constant;
    const V zero = constant<V>(0.0), one = constant<V>(1.0);
    const V w_e = x[state::omega_e], w_o = x[state::omega_o], v = x[state::v], dp = x[state::dp];
    const V e_1 = actuator_1.ideal() ? c.eps_1 : x[state::eps_1];
    const V e_2 = actuator_2.ideal() ? c.eps_2 : x[state::eps_2];

    // Engine, governor, accessories.
    const V u_raw = engine.governor_raw(w_e, c.omega_set, x[state::governor]);
    const V u = num::clamp(u_raw, zero, one);
    const V T_e = engine.torque(w_e, u);
    const V M_acc = V(engine.accessory_torque(w_e) * vehicle.sign(V(w_e * 0.01)));

    // The circuit at the current speeds, settings and pressure.
    const CircuitState<V> st = circuit_state(circuit, loss_1, loss_2, D_1, D_2, w_e, w_o, e_1, e_2, dp, smoothing);
    const V Q_r = loop.relief_flow(dp);

    // Wheel and vehicle.
    const double i_fr = vehicle.final_drive, r_w = vehicle.wheel_radius;
    const V w_w = V(w_o / i_fr);
    const V v_r = V(w_w * r_w);
    const RoadForces<V> road = road_forces(v, c.grade, c.load_force);
    const V F_resist = road.total();
    const WheelTorques<V> wheel = wheel_torques(v_r, w_w, c.brake);
    V F_t;
    if (vehicle.tyre.slip) F_t = vehicle.tyre_force(v_r, v);
    else F_t = F_resist;  // rolling without slip: the tyre carries the resistances, inertia is in M
    const V T_wheel = V(F_t * r_w + wheel.friction + wheel.brake);  // torque the wheel shaft must be supplied

    // Shaft accelerations, M·dq/dt = G with the final drive's loss on the torque T_d =
    // T_wheel/i_fr + J_d·dω_o/dt it carries, M_load = mesh_in(T_d) = k·T_d (smoothed in ω_o
    // as the transmission's meshes; k = c ± d·σ(ω_o) by the sign of T_d, both > 0): with
    // R = M_o − M_eo·G_e/M_ee the output row m_os·dω_o = R − k·T_d is monotone in dω_o, and
    // T_d > 0 at its root where R·J_d + m_os·T_0 > 0.
    const double eta_fd = vehicle.final_drive_efficiency;
    const V G_e = V(T_e - M_acc - st.M_e);
    const V T_0 = V(T_wheel / i_fr);
    const V R = V(st.M_o - V(m_eo * G_e) / m_ee);
    const double c_fd = 0.5 * (1.0 / eta_fd + eta_fd), d_fd = 0.5 * (1.0 / eta_fd - eta_fd);
    const double w_fd = smoothing.mesh > 0.0 ? smoothing.mesh : kStandstillSpeed;
    const V sigma_fd = V(w_o / num::sqrt(V(w_o * w_o + w_fd * w_fd)));
    const V k_fd = num::select(num::gt(V(V(R * m_od) + V(m_os * T_0)), zero), V(c_fd + d_fd * sigma_fd),
                               V(c_fd - d_fd * sigma_fd));
    const V dw_o = V(V(R - k_fd * T_0) / V(m_os + k_fd * m_od));
    const V T_d = V(T_0 + m_od * dw_o);
    const V M_load = V(k_fd * T_d);
    const V dw_e = V(V(G_e - m_eo * dw_o) / m_ee);
    dx[state::omega_e] = dw_e;
    dx[state::omega_o] = dw_o;
    if (vehicle.tyre.slip) dx[state::v] = V(V(F_t - F_resist) / vehicle.mass);
    else dx[state::v] = V(dw_o * (r_w / i_fr));
    dx[state::dp] = V(V(st.unit_1.Q - st.unit_2.Q - Q_r) * (bulk_modulus / loop.line_volume));
    dx[state::eps_1] = actuator_1.rate(x[state::eps_1], c.eps_1);
    dx[state::eps_2] = actuator_2.rate(x[state::eps_2], c.eps_2);
    dx[state::governor] = engine.governor_rate(w_e, c.omega_set, u_raw, u);
    dx[state::driver] = c.driver_rate;

    const V P_in = V(st.M_e * w_e), P_out = V(st.M_o * w_o);
    if (dq) {
      const V P_e = V(T_e * w_e);
      const SignSmoothing& sm = smoothing;
      const V pdp = V(dp * loss_sign(dp, sm.dp, kZeroPressure));
      dq[energy::engine] = num::max(P_e, zero);
      dq[energy::engine_motoring] = num::max(V(-P_e), zero);
      dq[energy::accessories] = V(M_acc * w_e);
      dq[energy::pump_leakage] = V(st.unit_1.Q_loss * pdp);
      dq[energy::pump_torque] = V(st.unit_1.M_loss * V(st.omega_1 * loss_sign(st.omega_1, sm.omega, kStandstillSpeed)));
      dq[energy::motor_leakage] = V(st.unit_2.Q_loss * pdp);
      dq[energy::motor_torque] = V(st.unit_2.M_loss * V(st.omega_2 * loss_sign(st.omega_2, sm.omega, kStandstillSpeed)));
      dq[energy::gear_1] = st.L_gear_1;
      dq[energy::gear_2] = st.L_gear_2;
      dq[energy::mech_path] = st.L_mech;
      dq[energy::relief_valve] = V(Q_r * dp);
      dq[energy::final_drive] = V(V(M_load - T_d) * w_o);
      dq[energy::wheel_friction] = V(wheel.friction * w_w);
      dq[energy::brakes] = V(wheel.brake * w_w);
      dq[energy::tyre_slip] = vehicle.tyre.slip ? V(F_t * V(v_r - v)) : zero;
      dq[energy::rolling] = V(road.rolling * v);
      dq[energy::aero] = V(road.aero * v);
      dq[energy::vehicle_viscous] = V(road.viscous * v);
      dq[energy::work_load] = V(road.load * v);
      dq[energy::work_draft] = V(road.draft * v);
      dq[energy::work_grade] = V(road.grade * v);
      dq[energy::trans_in] = num::max(P_in, zero);
      dq[energy::trans_back] = num::max(V(-P_out), zero);
      dq[energy::trans_out] = num::max(P_out, zero);
      dq[energy::fuel] = engine.fuel_rate(w_e, T_e);
      dq[energy::distance] = num::abs(v);
      dq[energy::engine_back] = num::max(V(-P_in), zero);
      dq[energy::brake_driving] = num::select(num::gt(P_out, zero), V(wheel.brake * w_w), zero);
      dq[energy::net_distance] = v;
    }
    if (sig) {
      Signals<V>& s = *sig;
      s.T_engine = T_e;
      s.u_fuel = u;
      s.M_acc = M_acc;
      s.omega_1 = st.omega_1;
      s.omega_2 = st.omega_2;
      s.M_1 = st.unit_1.M;
      s.M_2 = st.unit_2.M;
      s.Q_1 = st.unit_1.Q;
      s.Q_2 = st.unit_2.Q;
      s.Q_relief = Q_r;
      s.M_e = st.M_e;
      s.M_o = st.M_o;
      s.P_in = P_in;
      s.P_out = P_out;
      s.P_h = V(dp * st.unit_1.Q);
      s.eta = num::select(num::gt(P_in, zero), V(num::max(P_out, zero) / P_in),
                          num::select(num::lt(P_out, zero), V(num::max(V(-P_in), zero) / V(-P_out)), zero));
      s.omega_w = w_w;
      s.F_t = F_t;
      s.F_resist = F_resist;
      s.F_brake = V(wheel.brake / r_w);
      s.slip = vehicle.tyre.slip ? V(V(v_r - v) / V(num::abs(v) + vehicle.tyre.e)) : zero;
      s.eps_1_cmd = c.eps_1;
      s.eps_2_cmd = c.eps_2;
      s.omega_set = c.omega_set;
      s.load_force = road.load;
      s.grade = c.grade;
      s.brake = c.brake;
    }
  }

  // The forces on the vehicle at speed v [m/s], grade tan θ and load force F_load, each
  // against the motion (grade: against climbing; the load, as rolling resistance, by the
  // smoothed sign of v, so that it resists a reversing machine too), and the torques on the
  // wheel at rim speed v_r and speed ω_w.
  template <class V> struct RoadForces {
    V rolling, aero, viscous, grade, draft, load;
    V total() const { return V(rolling + aero + viscous + grade + load + draft); }
  };
  template <class V> RoadForces<V> road_forces(const V& v, const V& grade, const V& load) const {
    const V one = num::constant<V>(1.0);
    const V cos_t = V(one / num::sqrt(V(one + grade * grade))), sin_t = V(grade * cos_t);
    const V s = vehicle.sign(v);
    return {V(vehicle.rolling_resistance * vehicle.mass * kGravity * cos_t * s),
            V(0.5 * vehicle.air_density * vehicle.cd_a * v * num::abs(v)), V(vehicle.viscous * v),
            V(vehicle.mass * kGravity * sin_t), vehicle.draft_force(v), V(load * s)};
  }
  template <class V> struct WheelTorques { V friction, brake; };
  template <class V> WheelTorques<V> wheel_torques(const V& v_r, const V& w_w, const V& brake) const {
    const V s_w = vehicle.sign(v_r);
    return {V(vehicle.wheel_viscous * w_w + vehicle.wheel_coulomb * s_w), V(vehicle.brake_torque_max * brake * s_w)};
  }

  // The schedule parameter of the lossless settings at engine and output speeds (w_e, w_o):
  // the units' flows equal, D_1·ε_1·ω_1 = D_2·ε_2·ω_2 (steady_state.hpp's control law).
  template <class V> V lossless_schedule(const V& w_e, const V& w_o) const { return lossless_schedule(unit_speeds(circuit, w_e, w_o)); }
  // The same at the units' speeds w.
  template <class V> V lossless_schedule(const UnitSpeeds<V>& w) const {
    return schedule_of_ratio(V(V(D_2 * w.omega_2) / V(D_1 * w.omega_1)));
  }

  // The torque the output shaft must supply to hold the vehicle at speed v [m/s] against its
  // resistances, with no acceleration (the load of a steady operating point).
  template <class V> V steady_load_torque(const V& v, const Commands<V>& c) const {
    const double i_fr = vehicle.final_drive, r_w = vehicle.wheel_radius;
    const V w_w = V(v / r_w);
    const WheelTorques<V> wheel = wheel_torques(v, w_w, c.brake);
    const V T_wheel = V(road_forces(v, c.grade, c.load_force).total() * r_w + wheel.friction + wheel.brake);
    return mesh_in(V(T_wheel / i_fr), V(w_w * i_fr), vehicle.final_drive_efficiency, smoothing.mesh);
  }

  // Kinetic energy of the state [J] (shafts, wheel, vehicle) and the loop's stored energy.
  template <class V> V kinetic_energy(const V* x) const {
    const V w_e = x[state::omega_e], w_o = x[state::omega_o];
    V T = V(0.5 * V(m_ee * w_e * w_e + 2.0 * m_eo * w_e * w_o + m_oo * w_o * w_o));
    if (vehicle.tyre.slip) T = T + 0.5 * vehicle.mass * x[state::v] * x[state::v];
    return T;
  }
  template <class V> V hydraulic_energy(const V* x) const {
    return V(0.5 * loop.line_volume / bulk_modulus * x[state::dp] * x[state::dp]);
  }
};

template <class Circuit, class B1, class B2, class P> void Powertrain<Circuit, B1, B2, P>::reduce() {
  const P zero = num::constant<P>(0.0), one = num::constant<P>(1.0);
  m_ee = num::constant<P>(engine.inertia);
  m_eo = zero;
  m_oo = num::constant<P>(inertias.output);
  const auto add = [&](double J, const P& a, const P& b) {
    if (J == 0.0) return;
    m_ee = m_ee + J * a * a;
    m_eo = m_eo + J * a * b;
    m_oo = m_oo + J * b * b;
  };
  // Unit speeds are linear in (ω_e, ω_o): their coefficients are the speeds at the unit vectors.
  const UnitSpeeds<P> ue = unit_speeds(circuit, one, zero), uo = unit_speeds(circuit, zero, one);
  add(inertias.unit_1, ue.omega_1, uo.omega_1);
  add(inertias.unit_2, ue.omega_2, uo.omega_2);
  if (inertias.planetary_ratio > 0.0) {
    const double i = inertias.planetary_ratio;
    // member_speeds takes the unit speed of the member's unit: unit 1 (OC) or unit 2 (IC).
    const auto members = [&](const P& w_e, const P& w_o, const UnitSpeeds<P>& u) {
      if constexpr (requires { circuit.k_mp; }) return member_speeds(circuit, i, w_e, u.omega_1, w_o);
      else return member_speeds(circuit, i, w_e, u.omega_2, w_o);
    };
    const MemberSpeeds<P> me = members(one, zero, ue), mo = members(zero, one, uo);
    add(inertias.sun, me.sun, mo.sun);
    add(inertias.ring, me.ring, mo.ring);
    add(inertias.carrier, me.carrier, mo.carrier);
  }
  const double i_fr = vehicle.final_drive, r_w = vehicle.wheel_radius;
  const P m_up = m_oo;
  add(vehicle.wheel_inertia, zero, P(one / i_fr));
  if (!vehicle.tyre.slip) add(vehicle.mass * r_w * r_w, zero, P(one / i_fr));
  m_od = P(m_oo - m_up);
  m_os = P(m_up - m_eo * m_eo / m_ee);
}

}  // namespace hmt

namespace hmt {

// The machine of a dynamic run as data: the steady transmission plus what moves it.
template <class P> struct PowertrainSpec {
  Transmission<P> transmission;
  EngineDynamics engine;
  Inertias inertias;
  VehicleDynamics vehicle;
  LoopDynamics loop;
  Actuator actuator_1, actuator_2;
  SignSmoothing smoothing{0.1, 1e3, 0.1};
  void validate() const;  // throws OptionError / std::invalid_argument naming the field
};

namespace detail {
template <class C, class B1, class B2, class P, class F>
decltype(auto) call_powertrain(const PowertrainSpec<P>& s, const C& circuit, B1 b1, B2 b2, F&& f) {
  const Transmission<P>& t = s.transmission;
  Powertrain<C, B1, B2, P> pt{circuit, std::move(b1), std::move(b2), t.unit_1.displacement, t.unit_2.displacement,
                              s.engine, s.inertias, s.vehicle, s.loop, num::to_double(t.fluid.bulk_modulus),
                              s.actuator_1, s.actuator_2, s.smoothing, t.unit_1.max_speed, t.unit_2.max_speed};
  pt.reduce();
  return f(pt);
}
}  // namespace detail

// Calls f(powertrain) with the powertrain of this spec's circuit (one dispatch per run, none
// per step), its loss models bound at run time (AnyBound) as with_kernel binds them for the
// steady solve: f is instantiated once per circuit, not once per circuit and pair of bound
// kinds (18), which had made the cycle translation units the slowest of the build.
template <class P, class F> decltype(auto) with_powertrain(const PowertrainSpec<P>& s, F&& f) {
  const Transmission<P>& t = s.transmission;
  return std::visit(
      [&](const auto& circuit) -> decltype(auto) {
        return detail::call_powertrain(s, circuit, bind_any(t.unit_1.loss_model, t.unit_1.displacement, t.fluid),
                                       bind_any(t.unit_2.loss_model, t.unit_2.displacement, t.fluid), f);
      },
      t.circuit);
}

}  // namespace hmt

#pragma once
// Steady-state operating points of a power split transmission (notes §3).
//
// Forward solve: engine speed ω_e, settings ε_1, ε_2 and one load — output
// torque, engine torque, or output speed — give the operating point. Unknowns
// are the output speed ω_o and Δp (for a given output speed: Δp alone), found
// by Newton's method from the lossless closed form, on the flow balance
// Q_1 = Q_2 and the load equation.
//
// Inverse solve (what design needs): ω_e, a required output speed ω_o and a
// required output torque (or engine torque) give the settings by the control
// law — raise ε_1 at ε_2 = 1, then lower ε_2 at ε_1 = 1 — written with one
// schedule parameter s ∈ [−2, 2]:  ε_1 = clamp(s, −1, 1),  ε_2 = 1 − max(|s| − 1, 0).
// Unknowns s and Δp; |s| > 2 means the speed is outside the range.
//
// All of it is templated: P is the parameter scalar (double, Jet, Lanes for a
// batch of designs), V the variable scalar (double, Jet, Lanes). The Newton
// Jacobian comes from num::Dual<V>, so every loss model gets it for free.
// Results carry a status (bit flags below); a point that did not converge or
// has no solution has status singular/no_convergence and NaN values, and is
// never to be read as a number.
#include <limits>
#include <string>
#include <type_traits>
#include <utility>
#include <variant>

#include "hmt/circuit.hpp"
#include "hmt/options.hpp"

namespace hmt {

enum class Load { output_torque, engine_torque, output_speed };

namespace status {
inline constexpr int ok = 0;
inline constexpr int singular = 1;        // no finite solution: the settings cannot carry the load
inline constexpr int no_convergence = 2;  // Newton did not converge
inline constexpr int dp_limit = 4;        // |Δp| above limits.dp_max
inline constexpr int speed_1 = 8;         // |ω_1| above unit 1's rated speed
inline constexpr int speed_2 = 16;        // |ω_2| above unit 2's rated speed
inline constexpr int eps_range = 32;      // a setting outside [−1, 1] would be needed
inline constexpr int engine_power = 64;   // input power above limits.power_in_max
inline constexpr int unsolved = singular | no_convergence;  // values are NaN
}  // namespace status

// "ok", or the flags joined by '+' ("dp_limit+speed_2").
std::string status_text(int code);

enum class Regime { NR = 0, MR = 1, VR = 2 };
const char* regime_name(int regime);

template <class P> struct Limits {
  P dp_max = num::constant<P>(std::numeric_limits<double>::infinity());        // [Pa]
  P power_in_max = num::constant<P>(std::numeric_limits<double>::infinity());  // [W]
};

struct SolverOptions {
  int max_iterations = 40;   // Newton from the lossless guess needs 3–8 with realistic losses; 1…1000
  double schedule_rounding = 0.0;  // δ of the inverse solve's control law (schedule_eps_1/2); 0…0.5
  SignSmoothing sign_smoothing;    // of leakage and friction signs (hydrostatic_unit.hpp); widths ≥ 0
  double tolerance = 1e-10;  // relative Newton step at which a point counts as converged (the error
                             // left after such a step is its square: round-off); (0, 1e-3]
  // Throws OptionError naming the field and value (options.hpp). The solve_* functions and
  // the batch evaluators call it.
  void validate() const;
};

// One operating point (or a lane set of them). SI throughout.
template <class V> struct OperatingPoint {
  V omega_e, omega_1, omega_2, omega_o;  // [rad/s]
  V M_e, M_1, M_2, M_o;                  // [N·m] engine supplies, unit 1 takes, unit 2 gives, output gives
  V eps_1, eps_2, s;                     // settings and schedule parameter
  V dp, Q;                               // [Pa], [m³/s] loop flow (Q_1 = Q_2)
  V P_in, P_out, P_h, P_m;               // [W] engine, output, hydrostatic Δp·Q, mechanical path
  V P_h_ratio, P_h_ratio_ideal;          // P_h/P_in, and its lossless closed form (§1)
  V R_t;                                 // ω_o/ω_e
  V regime;                              // Regime, from the ideal ratio
  V eta;                                 // P_out/P_in driving, P_in/P_out overrunning
  V L_leak_1, L_torque_1, L_leak_2, L_torque_2, L_gear_1, L_gear_2, L_mech, P_loss;  // [W], ≥ 0
  V status;                              // status flags (exact small integers)
  V iterations;                          // Newton iterations taken
};

// Which fields a solve fills: all, or (for a design's derivatives, where every field of a
// Jet point costs seven doubles) those a duty evaluation takes (for_each_design_field, and
// ω_e, status, iterations); the others are then zero.
enum class Fields { all, design };

// Calls f(name, a.field, b.field...) for every field, in the order above.
template <class F, class... Ops> void for_each_field(F&& f, Ops&&... o) {
#define HMT_FIELD(x) f(#x, o.x...);
  HMT_FIELD(omega_e) HMT_FIELD(omega_1) HMT_FIELD(omega_2) HMT_FIELD(omega_o)
  HMT_FIELD(M_e) HMT_FIELD(M_1) HMT_FIELD(M_2) HMT_FIELD(M_o)
  HMT_FIELD(eps_1) HMT_FIELD(eps_2) HMT_FIELD(s) HMT_FIELD(dp) HMT_FIELD(Q)
  HMT_FIELD(P_in) HMT_FIELD(P_out) HMT_FIELD(P_h) HMT_FIELD(P_m)
  HMT_FIELD(P_h_ratio) HMT_FIELD(P_h_ratio_ideal) HMT_FIELD(R_t) HMT_FIELD(regime) HMT_FIELD(eta)
  HMT_FIELD(L_leak_1) HMT_FIELD(L_torque_1) HMT_FIELD(L_leak_2) HMT_FIELD(L_torque_2)
  HMT_FIELD(L_gear_1) HMT_FIELD(L_gear_2) HMT_FIELD(L_mech) HMT_FIELD(P_loss)
  HMT_FIELD(status) HMT_FIELD(iterations)
#undef HMT_FIELD
}
// Calls f(field) for the fields of Fields::design besides ω_e, status and iterations.
template <class V, class F> void for_each_design_field(F&& f, OperatingPoint<V>& o) {
  for (V* x : {&o.omega_1, &o.omega_2, &o.omega_o, &o.M_e, &o.M_o, &o.eps_1, &o.eps_2, &o.s, &o.dp, &o.P_in, &o.L_leak_1,
               &o.L_torque_1, &o.L_leak_2, &o.L_torque_2, &o.L_gear_1, &o.L_gear_2, &o.L_mech, &o.P_loss})
    f(*x);
}

// The control law of the inverse solve.
// With rounding δ > 0 the corners at |s| = 1 are rounded (max(x, 0) → (x + √(x² + δ²))/2),
// so that the settings, and every loss, are smooth in s: at the corner both settings
// are δ/2 below 1. Gradient-based design uses this; steady sweeps use δ = 0.
template <class V> HMT_INLINE V schedule_eps_1(const V& s, double rounding = 0.0) {
  if (rounding == 0.0) return num::clamp(s, num::constant<V>(-1.0), num::constant<V>(1.0));
  const auto smax = [&](const V& x) { return V(0.5 * (x + num::sqrt(V(x * x + rounding * rounding)))); };
  const V one = num::constant<V>(1.0);
  return V(s - smax(V(s - one)) + smax(V(-s - one)));
}
template <class V> HMT_INLINE V schedule_eps_2(const V& s, double rounding = 0.0) {
  const V x = V(num::abs(s) - num::constant<V>(1.0));
  if (rounding == 0.0) return V(num::constant<V>(1.0) - num::max(x, num::constant<V>(0.0)));
  return V(num::constant<V>(1.0) - 0.5 * (x + num::sqrt(V(x * x + rounding * rounding))));
}

// The schedule parameter whose settings (δ = 0) have ε_1/ε_2 = ρ: s = ρ for |ρ| ≤ 1 (ε_2 = 1),
// else sgn(ρ)·(2 − 1/|ρ|) (ε_1 = ±1). Lossless flow continuity ε_1·D_1·ω_1 = ε_2·D_2·ω_2 gives
// ρ = D_2·ω_2/(D_1·ω_1) for wanted unit speeds.
template <class V> HMT_INLINE V schedule_of_ratio(const V& rho) {
  const V one = num::constant<V>(1.0), two = num::constant<V>(2.0);
  const V arho = num::abs(rho);
  return num::select(num::le(arho, one), rho, V(num::sgn(rho) * V(two - one / arho)));
}

namespace detail {

template <class V> struct NewtonResult {
  V x, p, iterations;
  num::mask_t<V> converged;
};

// The Newton step J⁻¹r of two residuals with their derivatives in (x, p) (the Jacobian J;
// its entries V, or doubles for Jets).
template <class V> HMT_INLINE std::pair<V, V> newton_step(const num::Dual<V>& r1, const num::Dual<V>& r2) {
  const auto det = r1.d0 * r2.d1 - r1.d1 * r2.d0;
  return {V((r1.v * r2.d1 - r2.v * r1.d1) / det), V((r2.v * r1.d0 - r1.v * r2.d0) / det)};
}

// Newton's method on two unknowns (x, p); residual(Dual x, Dual p) -> pair of Duals.
// x_scale, p_scale: absolute parts of the convergence test; x_step: largest step in x.
// Iterations first..last (last 0: o.max_iterations). An iteration depends on (x, p) alone, so
// a solve stopped after iteration k and resumed from its (x, p) with first = k + 1 ends
// exactly where the uninterrupted one does (the batch resumes slow lanes packed together).
// wrap(x, p) maps each new iterate onto an equivalent one (the inverse solve's schedule
// symmetry); the forward solve's is the identity.
struct NoWrap {
  template <class V> HMT_INLINE void operator()(V&, V&) const {}
};
template <class V, class R, class W = NoWrap>
NewtonResult<V> newton2(V x, V p, const V& x_scale, const V& x_step, const V& p_scale, const R& residual,
                        const SolverOptions& o, int first = 1, int last = 0, const W& wrap = {}) {
  using D = num::Dual<V>;
  const V zero = num::constant<V>(0.0), tol = num::constant<V>(o.tolerance);
  num::mask_t<V> conv = num::lt(num::constant<V>(1.0), zero);  // all false
  num::mask_t<V> done = conv;
  V iters = zero;
  // Jets need no step after the values converge: a Newton step's derivative part is
  // −J⁻¹·∂r/∂θ at the point it starts from (whatever derivatives that point had), i.e. the
  // implicit function's derivative there, up to the tolerance-sized step and the residual left.
  // So a Jet solve from the double solution (solve_inverse_from) costs one residual in Jets,
  // with the Jacobian J in doubles (Dual<Jet>'s derivative parts are its value parts, num.hpp).
  if (last <= 0) last = o.max_iterations;
  for (int it = first; it <= last; ++it) {
    const std::pair<D, D> r = residual(D::variable(x, 0), D::variable(p, 1));
    const std::pair<V, V> step = newton_step(r.first, r.second);
    const V& dx = step.first;
    const V& dq = step.second;
    // Damped step: at most x_step in x and half of |p| (plus ten p_scale) in p, so that
    // Newton stays on the branch of the lossless guess instead of jumping to a mirror
    // solution (−ε, −Δp) or to one where leakage alone carries the flow.
    const V one = num::constant<V>(1.0);
    const V p_step = V(0.5 * num::abs(p) + 10.0 * p_scale);
    // (The divisions only where a lane is damped: once Newton closes in, none is, and two
    // vector divisions an iteration were a tenth of the forward solve's time.)
    const V adx = num::abs(dx), adq = num::abs(dq);
    const num::mask_t<V> damp_x = num::gt(adx, x_step), damp_p = num::gt(adq, p_step);
    V lam = one;
    if (num::any(damp_x)) lam = num::select(damp_x, V(x_step / adx), one);
    if (num::any(damp_p)) lam = num::min(lam, num::select(damp_p, V(p_step / adq), one));
    // Lanes that are done keep their values: each lane then ends where the scalar loop for
    // it stops, bit for bit, whatever its neighbours need (batch = scalar, and a lane's result
    // does not depend on which points share its packet).
    V x_new = x - lam * dx, p_new = p - lam * dq;
    wrap(x_new, p_new);
    if constexpr (num::is_lanes_v<V>) {
      x = num::select(done, x, x_new);
      p = num::select(done, p, p_new);
    } else {
      x = x_new;
      p = p_new;
    }
    const num::mask_t<V> small =
        num::mask_and(num::le(V(num::abs(dx)), V(tol * (num::abs(x) + x_scale))),
                      num::le(V(num::abs(dq)), V(tol * (num::abs(p) + p_scale))));
    // A lane's count stops when it converges or fails, so lanes and scalars agree.
    iters = num::select(done, iters, num::constant<V>(double(it)));
    conv = num::mask_or(conv, small);
    const num::mask_t<V> bad = num::mask_not(num::mask_and(num::isfinite(x), num::isfinite(p)));
    done = num::mask_or(conv, bad);
    if (num::all(done)) break;
  }
  return {x, p, iters, conv};
}

}  // namespace detail

// A circuit with both units' loss models bound: the object the hot loops call.
template <class Circuit, class B1, class B2, class P> struct SteadyStateKernel {
  Circuit circuit;
  B1 loss_1;
  B2 loss_2;
  P D_1, D_2;               // displacements [m³/rad]
  P omega_1_max, omega_2_max;  // rated unit speeds [rad/s]
  Limits<P> limits;
  SolverOptions options;

  template <class V> OperatingPoint<V> forward(const V& w_e, const V& e_1, const V& e_2, Load load, const V& target) const {
    using D = num::Dual<V>;
    const V a = e_1 * D_1, b = e_2 * D_2;
    V x0 = lossless_output_speed(circuit, w_e, a, b), p0 = num::constant<V>(0.0);
    switch (load) {
      case Load::output_torque: p0 = target / output_torque_per_dp(circuit, a, b); break;
      case Load::engine_torque: p0 = target / engine_torque_per_dp(circuit, a, b); break;
      case Load::output_speed: {
        x0 = target;
        const UnitSpeeds<V> w = unit_speeds(circuit, w_e, target);
        const V mismatch = a * w.omega_1 - b * w.omega_2;  // pressure builds where unit 1 over-delivers
        p0 = num::select(num::ge(mismatch, num::constant<V>(0.0)), num::constant<V>(1e5), num::constant<V>(-1e5));
        break;
      }
    }
    const auto residual = [&](const D& x, const D& p) HMT_INLINE_LAMBDA {
      const CircuitState<D> st = circuit_state(circuit, loss_1, loss_2, D_1, D_2, D(w_e), x, e_1, e_2, p, options.sign_smoothing);
      const D r1 = st.unit_1.Q - st.unit_2.Q;
      const D r2 = load == Load::output_torque ? D(st.M_o - target)
                   : load == Load::engine_torque ? D(st.M_e - target)
                                                 : D(x - target);
      return std::pair<D, D>(r1, r2);
    };
    const detail::NewtonResult<V> n =
        detail::newton2(x0, p0, V(num::abs(w_e) + num::constant<V>(1.0)),
                        V(0.25 * (num::abs(w_e) + num::constant<V>(1.0))), num::constant<V>(1e5), residual, options);
    OperatingPoint<V> op = finish(w_e, n.x, e_1, e_2, schedule_of(e_1, e_2), n, num::constant<V>(0.0));
    op.eps_1 = e_1;  // inputs stay readable on unsolved points
    op.eps_2 = e_2;
    op.s = schedule_of(e_1, e_2);
    if (load == Load::output_speed) op.omega_o = target;
    return op;
  }

  // The inverse solve from a given (s, Δp): for derivatives (Jets) started from the double
  // solution, so that Newton takes one step in Jets instead of iterating in them. No retries:
  // the guess is taken to be on the wanted branch.
  template <class V>
  OperatingPoint<V> inverse_from(const V& w_e, const V& w_o, Load load, const V& target, const V& s_guess,
                                 const V& p_guess) const {
    return finish_inverse(w_e, w_o, newton_inverse(inverse_residual(w_e, w_o, load, target), s_guess, p_guess));
  }

  // The same from a converged (s, Δp), for derivatives (one scalar type: double or Jet): one
  // circuit state in Dual<V> gives the state, its Jacobian J in (s, Δp) and its derivatives in
  // the parameters. The Newton step δ = J⁻¹r carries the implicit function's derivative
  // (newton2), and every state quantity q follows it to first order, q − q_s·δs − q_Δp·δΔp:
  // the state at the stepped point up to δ² (round-off, the point having converged), for one
  // circuit state in Jets instead of two (the step's and the finish's). Where the step is not
  // within the tolerance (the guess had not converged) this is inverse_from.
  template <Fields F = Fields::all, class V>
  OperatingPoint<V> inverse_linearised(const V& w_e, const V& w_o, Load load, const V& target, const V& s_guess,
                                       const V& p_guess) const {
    static_assert(!num::is_lanes_v<V>, "one point at a time");
    using D = num::Dual<V>;
    const D s = D::variable(s_guess, 0), p = D::variable(p_guess, 1);
    const D e_1 = schedule_eps_1(s, options.schedule_rounding), e_2 = schedule_eps_2(s, options.schedule_rounding);
    const CircuitState<D> st = inverse_state(w_e, w_o, e_1, e_2, p);
    const std::pair<D, D> r = inverse_residual_of(st, load, target);
    const std::pair<V, V> step = detail::newton_step(r.first, r.second);
    const V& ds = step.first;
    const V& dq = step.second;
    // newton_inverse's convergence test
    const double tol = options.tolerance;
    const bool small = std::isfinite(num::to_double(ds)) && std::isfinite(num::to_double(dq)) &&
                       std::abs(num::to_double(ds)) <= tol * (std::abs(num::to_double(s_guess)) + kInverseSScale) &&
                       std::abs(num::to_double(dq)) <= tol * (std::abs(num::to_double(p_guess)) + kInversePScale);
    if (!small) return inverse_from(w_e, w_o, load, target, s_guess, p_guess);
    const auto lin = [&](const D& q) { return V(q.v - q.d0 * ds - q.d1 * dq); };
    const auto lin_unit = [&](const UnitState<D>& u) { return UnitState<V>{lin(u.Q), lin(u.M), lin(u.Q_loss), lin(u.M_loss)}; };
    const CircuitState<V> sv{lin(st.omega_1), lin(st.omega_2), lin_unit(st.unit_1), lin_unit(st.unit_2),
                             lin(st.M_e),     lin(st.M_o),     lin(st.L_gear_1),    lin(st.L_gear_2), lin(st.L_mech)};
    detail::NewtonResult<V> n{V(s_guess - ds), V(p_guess - dq), num::constant<V>(1.0), true};
    return finish_inverse<F>(w_e, w_o, n, lin(e_1), lin(e_2), &sv);
  }

  template <class V> OperatingPoint<V> inverse(const V& w_e, const V& w_o, Load load, const V& target) const {
    return finish_inverse(w_e, w_o, inverse_solution(w_e, w_o, load, target));
  }
  // inverse()'s Newton result (s, Δp), without the operating point: Newton from the lossless
  // guess, its iterates kept inside the schedule (ScheduleReflection). Where it does not
  // converge (typically a load beyond what the losses allow at that speed, or just past
  // lockup at high torque, where unit 1's Coulomb friction reverses as it passes standstill and
  // the speeds in that step are reached by no setting near lockup) the point has no numbers.
  // No other starts are tried: with the reflection, none of the benchmark's points nor the
  // tests' random transmissions (every loss model, with and without rounding) converges
  // outside the schedule, where a retry from other starts was once needed for half the
  // points near lockup. A solution outside it would be reported as eps_range.
  template <class V> detail::NewtonResult<V> inverse_solution(const V& w_e, const V& w_o, Load load, const V& target) const {
    return inverse_begin(w_e, w_o, load, target, 0);
  }
  // inverse_solution in parts: Newton for iterations 1..last only (0: all); the lanes still
  // iterating (pending()) are resumed by inverse_resume, from iteration last + 1, and end
  // where the whole solve does. The batch resumes a packet's slow lanes, which would hold
  // the packet for up to max_iterations, packed with other packets' (near lockup, the
  // lanes that do not converge: 1.2 % of the benchmark's points, in one packet in nine).
  template <class V> detail::NewtonResult<V> inverse_begin(const V& w_e, const V& w_o, Load load, const V& target, int last) const {
    const UnitSpeeds<V> w = unit_speeds(circuit, w_e, w_o);
    // Lossless settings: ε_1/ε_2 = D_2ω_2/(D_1ω_1), mapped onto the schedule.
    const V s0 = schedule_of_ratio(V((D_2 * w.omega_2) / (D_1 * w.omega_1)));
    return solve_inverse_from_guess(w_e, w_o, load, target, s0, last);
  }
  template <class V> static num::mask_t<V> pending(const detail::NewtonResult<V>& n) {
    return num::mask_and(num::mask_not(n.converged), num::mask_and(num::isfinite(n.x), num::isfinite(n.p)));
  }
  template <class V> void inverse_resume(const V& w_e, const V& w_o, Load load, const V& target, int first,
                                         detail::NewtonResult<V>& n) const {
    n = newton_inverse(inverse_residual(w_e, w_o, load, target), n.x, n.p, first);
  }
  // The operating point of an inverse solve's Newton result (s, Δp); |s| > 2 is eps_range.
  template <class V> OperatingPoint<V> finish_inverse(const V& w_e, const V& w_o, const detail::NewtonResult<V>& n) const {
    return finish_inverse(w_e, w_o, n, schedule_eps_1(n.x, options.schedule_rounding),
                          schedule_eps_2(n.x, options.schedule_rounding), static_cast<const CircuitState<V>*>(nullptr));
  }

 private:
  // The circuit state of an inverse point at settings (e_1, e_2) and Δp (D: a Dual). Inlined
  // into the Newton loop for doubles and lanes (+20–35 % on the inverse solves, which GCC had
  // left as calls); for Jets a call, as inlining it into each caller slowed the gradients.
  template <class V, class D>
    requires(std::is_floating_point_v<V> || num::is_lanes_v<V>)
  HMT_INLINE CircuitState<D> inverse_state(const V& w_e, const V& w_o, const D& e_1, const D& e_2, const D& p) const {
    return circuit_state(circuit, loss_1, loss_2, D_1, D_2, D(w_e), D(w_o), e_1, e_2, p, options.sign_smoothing);
  }
  template <class V, class D>
  CircuitState<D> inverse_state(const V& w_e, const V& w_o, const D& e_1, const D& e_2, const D& p) const {
    return circuit_state(circuit, loss_1, loss_2, D_1, D_2, D(w_e), D(w_o), e_1, e_2, p, options.sign_smoothing);
  }
  // Residual of the inverse solve in (s, Δp): flow balance and the load (notes §3).
  template <class D, class V> static std::pair<D, D> inverse_residual_of(const CircuitState<D>& st, Load load, const V& target) {
    return {D(st.unit_1.Q - st.unit_2.Q), load == Load::engine_torque ? D(st.M_e - target) : D(st.M_o - target)};
  }
  template <class V> auto inverse_residual(const V& w_e, const V& w_o, Load load, const V& target) const {
    using D = num::Dual<V>;
    return [=, this](const D& s, const D& p) HMT_INLINE_LAMBDA {
      return inverse_residual_of(
          inverse_state(w_e, w_o, schedule_eps_1(s, options.schedule_rounding), schedule_eps_2(s, options.schedule_rounding), p),
          load, target);
    };
  }

  // Newton on the inverse residual: s steps of at most 0.25, s converged to kInverseSScale and
  // Δp to kInversePScale absolute (with the relative tolerance), iterates reflected into the
  // schedule (ScheduleReflection).
  static constexpr double kInverseSScale = 1.0, kInverseSStep = 0.25, kInversePScale = 1e5;
  // Not inlined into its callers: where GCC did (the scalar loop, once the inverse had one
  // call site), the scalar inverse ran 20 % slower.
  template <class V, class R>
  [[gnu::noinline]] detail::NewtonResult<V> newton_inverse(const R& residual, const V& s, const V& p, int first = 1,
                                                           int last = 0) const {
    return detail::newton2(s, p, num::constant<V>(kInverseSScale), num::constant<V>(kInverseSStep),
                           num::constant<V>(kInversePScale), residual, options, first, last, ScheduleReflection{});
  }
  // The circuit is unchanged by (ε_1, ε_2, Δp) → (−ε_1, −ε_2, −Δp): the ideal flows and the
  // leakage change sign together, the torques and the loss magnitudes do not
  // (hydrostatic_unit.hpp: every loss model takes |ε|, |ω|, |Δp|). Just past lockup Newton
  // from the lossless guess steps to 2 < |s| < 4 (ε_1 = ±1, ε_2 < 0), the settings of
  // s ∓ 4 (exactly so at δ = 0) with Δp negated. Reflecting the iterate there keeps Newton
  // inside the schedule: its iterates are those of the unreflected solve, mirrored (the
  // Jacobian transforms with the variables, and s ∓ 4 is exact in floating point for
  // 2 ≤ |s| ≤ 4), so it converges at the same speed to the solution inside the schedule
  // (instead of converging outside it and solving again from the mirrored guess: 4–6 more
  // iterations for half the points near lockup).
  struct ScheduleReflection {
    template <class V> HMT_INLINE void operator()(V& s, V& p) const {
      const V two = num::constant<V>(2.0), four = num::constant<V>(4.0);
      const V as = num::abs(s);
      const num::mask_t<V> out = num::mask_and(num::gt(as, two), num::lt(as, four));
      if (!num::any(out)) return;
      s = num::select(out, V(s - num::sgn(s) * four), s);
      p = num::select(out, V(-p), p);
    }
  };

  // Newton from schedule parameter s_guess and the pressure its lossless settings carry.
  template <class V>
  detail::NewtonResult<V> solve_inverse_from_guess(const V& w_e, const V& w_o, Load load, const V& target, const V& s_guess,
                                                   int last = 0) const {
    const V a = schedule_eps_1(s_guess, options.schedule_rounding) * D_1, b = schedule_eps_2(s_guess, options.schedule_rounding) * D_2;
    const V p_guess = load == Load::engine_torque ? V(target / engine_torque_per_dp(circuit, a, b))
                                                  : V(target / output_torque_per_dp(circuit, a, b));
    return newton_inverse(inverse_residual(w_e, w_o, load, target), s_guess, p_guess, 1, last);
  }
  // With the settings, and the circuit state where the caller has it (else it is computed).
  template <Fields F = Fields::all, class V>
  OperatingPoint<V> finish_inverse(const V& w_e, const V& w_o, const detail::NewtonResult<V>& n, const V& e_1, const V& e_2,
                                   const CircuitState<V>* state) const {
    const V s = n.x;
    const V out_of_range =
        num::select(num::gt(V(num::abs(s)), num::constant<V>(2.0)), num::constant<V>(status::eps_range), num::constant<V>(0.0));
    detail::NewtonResult<V> m = n;
    m.x = w_o;
    OperatingPoint<V> op = finish<F>(w_e, w_o, e_1, e_2, s, m, out_of_range, state);
    op.omega_o = w_o;
    return op;
  }

  // Schedule parameter of given settings (for reporting forward points on the same axis).
  template <class V> static V schedule_of(const V& e_1, const V& e_2) {
    const V one = num::constant<V>(1.0);
    const V past = V(num::sgn(e_1) * (one + (one - e_2)));
    return num::select(num::ge(V(num::abs(e_1)), one), past, e_1);
  }

  template <Fields F = Fields::all, class V>
  OperatingPoint<V> finish(const V& w_e, const V& w_o, const V& e_1, const V& e_2, const V& s,
                           const detail::NewtonResult<V>& n, const V& extra_status,
                           const CircuitState<V>* state = nullptr) const {
    const V zero = num::constant<V>(0.0), nan = num::constant<V>(std::numeric_limits<double>::quiet_NaN());
    const CircuitState<V> st =
        state ? *state : circuit_state(circuit, loss_1, loss_2, D_1, D_2, w_e, w_o, e_1, e_2, n.p, options.sign_smoothing);
    OperatingPoint<V> op;
    if constexpr (F == Fields::design) op = OperatingPoint<V>{};  // the fields not filled are zero
    op.omega_e = w_e;
    op.omega_o = w_o;
    op.omega_1 = st.omega_1;
    op.omega_2 = st.omega_2;
    op.M_e = st.M_e;
    op.M_o = st.M_o;
    op.eps_1 = e_1;
    op.eps_2 = e_2;
    op.s = s;
    op.dp = n.p;
    op.P_in = st.M_e * w_e;
    if constexpr (F == Fields::all) {
      op.M_1 = st.unit_1.M;
      op.M_2 = st.unit_2.M;
      op.Q = st.unit_1.Q;
      op.P_out = st.M_o * w_o;
      op.P_h = n.p * st.unit_1.Q;
      op.P_m = op.P_out - st.unit_2.M * st.omega_2;
      op.P_h_ratio = op.P_h / op.P_in;
      op.R_t = w_o / w_e;
      op.P_h_ratio_ideal = ideal_power_ratio(circuit, op.R_t);
      const V one = num::constant<V>(1.0);
      op.regime = num::select(num::lt(op.P_h_ratio_ideal, zero), num::constant<V>(1.0),
                              num::select(num::gt(op.P_h_ratio_ideal, one), num::constant<V>(2.0), zero));
      const V eta_drive = num::max(op.P_out, zero) / op.P_in;
      const V eta_overrun = num::max(V(-op.P_in), zero) / V(-op.P_out);
      op.eta = num::select(num::gt(op.P_in, zero), eta_drive, num::select(num::lt(op.P_out, zero), eta_overrun, zero));
    }
    const V adp = num::abs(n.p);
    // Loss powers with the signs the unit applied (|x| when the signs are exact).
    const SignSmoothing& sm = options.sign_smoothing;
    const V pdp = V(n.p * loss_sign(n.p, sm.dp, kZeroPressure));
    op.L_leak_1 = st.unit_1.Q_loss * pdp;
    op.L_torque_1 = st.unit_1.M_loss * V(st.omega_1 * loss_sign(st.omega_1, sm.omega, kStandstillSpeed));
    op.L_leak_2 = st.unit_2.Q_loss * pdp;
    op.L_torque_2 = st.unit_2.M_loss * V(st.omega_2 * loss_sign(st.omega_2, sm.omega, kStandstillSpeed));
    op.L_gear_1 = st.L_gear_1;
    op.L_gear_2 = st.L_gear_2;
    op.L_mech = st.L_mech;
    op.P_loss = op.L_leak_1 + op.L_torque_1 + op.L_leak_2 + op.L_torque_2 + op.L_gear_1 + op.L_gear_2 + op.L_mech;

    const auto flag = [&](const num::mask_t<V>& m, int bit) {
      return num::select(m, num::constant<V>(double(bit)), zero);
    };
    const num::mask_t<V> finite = num::mask_and(num::isfinite(n.p), num::mask_and(num::isfinite(n.x), num::isfinite(op.P_loss)));
    const num::mask_t<V> unsolved = num::mask_or(num::mask_not(finite), num::mask_not(n.converged));
    const V unsolved_code = flag(num::mask_not(finite), status::singular) +
                            flag(num::mask_and(finite, num::mask_not(n.converged)), status::no_convergence);
    const V limit_code = flag(num::gt(adp, num::lift<V>(limits.dp_max)), status::dp_limit) +
                         flag(num::gt(V(num::abs(st.omega_1)), num::lift<V>(omega_1_max)), status::speed_1) +
                         flag(num::gt(V(num::abs(st.omega_2)), num::lift<V>(omega_2_max)), status::speed_2) +
                         flag(num::gt(op.P_in, num::lift<V>(limits.power_in_max)), status::engine_power) + extra_status;
    // An unsolved point carries no numbers, only its status.
    const V code = num::select(unsolved, unsolved_code, limit_code);
    if constexpr (F == Fields::all) {
      for_each_field([&](const char*, V& f) { f = num::select(unsolved, nan, f); }, op);
    } else if (num::any(unsolved)) {
      for_each_design_field([&](V& f) { f = num::select(unsolved, nan, f); }, op);
    }
    op.omega_e = w_e;
    op.status = code;
    op.iterations = n.iterations;
    return op;
  }
};

// ---- a transmission as data, and binding it to a kernel ----
template <class P> using Circuit = std::variant<OutputCoupled<P>, InputCoupled<P>>;

template <class P> struct Transmission {
  Circuit<P> circuit;
  HydrostaticUnit<P> unit_1, unit_2;
  Fluid<P> fluid;
  Limits<P> limits{};
};

// Calls f(kernel) with the kernel of a circuit and the two units' bound loss models (one
// dispatch per call, none per point). Any circuit type with the functions of circuit.hpp.
// The models are bound at run time (AnyBound): one kernel per circuit, not one per circuit
// and pair of bound kinds (nine), at the cost of a predicted branch per loss evaluation —
// measured no slower, batch and Jets alike, and saving most of the compile time of every
// solving translation unit (docs/benchmarks/steady_state-native-xeon-2core-stop20.txt at 6b9e496).
template <class Circuit, class P, class F>
decltype(auto) with_circuit_kernel(const Circuit& circuit, const HydrostaticUnit<P>& unit_1, const HydrostaticUnit<P>& unit_2,
                                   const Fluid<P>& fluid, const Limits<P>& limits, const SolverOptions& o, F&& f) {
  AnyBound<P> b1 = bind_any(unit_1.loss_model, unit_1.displacement, fluid);
  AnyBound<P> b2 = bind_any(unit_2.loss_model, unit_2.displacement, fluid);
  if (o.schedule_rounding != 0.0 || o.sign_smoothing.omega != 0.0 || o.sign_smoothing.dp != 0.0) {
    smooth_bound(b1, o.schedule_rounding, o.sign_smoothing.omega, o.sign_smoothing.dp);
    smooth_bound(b2, o.schedule_rounding, o.sign_smoothing.omega, o.sign_smoothing.dp);
  }
  using K = SteadyStateKernel<Circuit, AnyBound<P>, AnyBound<P>, P>;
  const K k{circuit, std::move(b1), std::move(b2), unit_1.displacement, unit_2.displacement, unit_1.max_speed,
            unit_2.max_speed, limits, o};
  return f(k);
}

// The same for a transmission's concrete circuit.
template <class P, class F> decltype(auto) with_kernel(const Transmission<P>& t, const SolverOptions& o, F&& f) {
  return std::visit(
      [&](const auto& circuit) -> decltype(auto) {
        return with_circuit_kernel(circuit, t.unit_1, t.unit_2, t.fluid, t.limits, o, std::forward<F>(f));
      },
      t.circuit);
}

// Scalar solves (any scalar T: double, ceres::Jet).
template <class T>
OperatingPoint<T> solve_forward(const Transmission<T>& t, const T& omega_e, const T& eps_1, const T& eps_2, Load load,
                                const T& target, const SolverOptions& o = {}) {
  o.validate();
  return with_kernel(t, o, [&](const auto& k) { return k.forward(omega_e, eps_1, eps_2, load, target); });
}
template <class T>
OperatingPoint<T> solve_inverse(const Transmission<T>& t, const T& omega_e, const T& omega_o, Load load,
                                const T& target, const SolverOptions& o = {}) {
  o.validate();
  return with_kernel(t, o, [&](const auto& k) { return k.inverse(omega_e, omega_o, load, target); });
}
// The inverse solve started from (s, Δp) — typically the double solution, for Jets.
template <class T>
OperatingPoint<T> solve_inverse_from(const Transmission<T>& t, const T& omega_e, const T& omega_o, Load load,
                                     const T& target, const T& s_guess, const T& dp_guess, const SolverOptions& o = {}) {
  o.validate();
  return with_kernel(t, o, [&](const auto& k) { return k.inverse_from(omega_e, omega_o, load, target, s_guess, dp_guess); });
}

// Inverse solves of one transmission at n points (a design's duty points) with the kernel
// bound once: out[j] = solve_inverse(t, omega_e[j], omega_o[j], load, target[j], o). With
// T = Lanes every lane is a design of its own (Transmission<Lanes>), so kLanes designs are
// solved at once.
template <class T>
void solve_inverse_points(const Transmission<T>& t, std::size_t n, const T* omega_e, const T* omega_o, Load load,
                          const T* target, OperatingPoint<T>* out, const SolverOptions& o = {}) {
  o.validate();
  with_kernel(t, o, [&](const auto& k) {
    for (std::size_t j = 0; j < n; ++j) out[j] = k.inverse(omega_e[j], omega_o[j], load, target[j]);
    return 0;
  });
}

// Inverse solves from given guesses at n points with the kernel bound once (for Jets: a
// design's duty points from their double solutions, without binding the loss models in Jets
// per point): out[j] = solve_inverse_from(t, omega_e[j], omega_o[j], load, target[j], s[j], dp[j], o), to
// round-off where the guess has converged, at one circuit state in T per point (the kernel's
// inverse_linearised; T a scalar: double or Jet).
template <class T>
void solve_inverse_from_points(const Transmission<T>& t, std::size_t n, const T* omega_e, const T* omega_o, Load load,
                               const T* target, const T* s_guess, const T* dp_guess, OperatingPoint<T>* out,
                               const SolverOptions& o = {}, Fields fields = Fields::all) {
  o.validate();
  with_kernel(t, o, [&](const auto& k) {
    if (fields == Fields::design)
      for (std::size_t j = 0; j < n; ++j)
        out[j] = k.template inverse_linearised<Fields::design>(omega_e[j], omega_o[j], load, target[j], s_guess[j], dp_guess[j]);
    else
      for (std::size_t j = 0; j < n; ++j)
        out[j] = k.inverse_linearised(omega_e[j], omega_o[j], load, target[j], s_guess[j], dp_guess[j]);
    return 0;
  });
}

// solve_inverse_points of one transmission with its points in the SIMD lanes, kLanes at a
// time (a short last packet repeats its last point; one of fewer than six points is solved
// point by point): a design's duty evaluates 30-40 % faster from 7 points. Lanes do not
// depend on each other, so each point's numbers are its scalar solve's to round-off.
void solve_inverse_points_in_lanes(const Transmission<double>& t, std::size_t n, const double* omega_e, const double* omega_o,
                                   Load load, const double* target, OperatingPoint<double>* out, const SolverOptions& o = {});

// The converged (s, Δp) of inverse solves at n points, as solve_inverse_points_in_lanes finds
// them (to round-off; in lanes from seven points a packet), without the operating points: a
// design gradient's double pre-solve, whose one Newton step in Jets computes those (the
// finish was a tenth of a value evaluation). False where a point did not converge to finite
// numbers (it would be unsolved); s and dp are then unusable.
bool solve_inverse_guesses(const Transmission<double>& t, std::size_t n, const double* omega_e, const double* omega_o,
                           Load load, const double* target, double* s, double* dp, const SolverOptions& o = {});

// The double solves are compiled once, in the core library (core/src/steady_state.cpp), and
// the inverse in lanes of designs (core/src/steady_state_lanes.cpp), which callers need not
// instantiate again.
extern template OperatingPoint<double> solve_forward<double>(const Transmission<double>&, const double&, const double&,
                                                             const double&, Load, const double&, const SolverOptions&);
extern template OperatingPoint<double> solve_inverse<double>(const Transmission<double>&, const double&, const double&, Load,
                                                             const double&, const SolverOptions&);
extern template OperatingPoint<double> solve_inverse_from<double>(const Transmission<double>&, const double&, const double&,
                                                                  Load, const double&, const double&, const double&,
                                                                  const SolverOptions&);
extern template void solve_inverse_points<double>(const Transmission<double>&, std::size_t, const double*, const double*,
                                                  Load, const double*, OperatingPoint<double>*, const SolverOptions&);
extern template void solve_inverse_points<Lanes>(const Transmission<Lanes>&, std::size_t, const Lanes*, const Lanes*, Load,
                                                 const Lanes*, OperatingPoint<Lanes>*, const SolverOptions&);

}  // namespace hmt

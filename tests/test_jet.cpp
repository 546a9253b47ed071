// ceres::Jet through the model: the same values as double, derivatives equal to
// finite differences (what Ipopt and Ceres will rely on).
#include <set>
#include <string>

#include <catch2/catch.hpp>

#include "helpers.hpp"
#include "hmt/design/jet.hpp"

using namespace hmt;
using namespace hmt::test;
using Catch::Matchers::WithinRel;

namespace {

constexpr int kN = 6;  // k_p, k_2 (k_mp or k_m), k_hm, D_1, D_2, C_s
using J = ceres::Jet<double, kN>;
static_assert(std::is_same_v<J, design::Jet>, "the solves in design::Jet are compiled once, in hmt_design");

template <class T>
Transmission<T> make(const std::array<T, kN>& x, bool oc, const Fluid<double>& f) {
  Transmission<T> t;
  if (oc) t.circuit = OutputCoupled<T>{x[0], x[1], x[2]};
  else t.circuit = InputCoupled<T>{x[0], x[1], x[2]};
  const Pourmovahed<T> m{x[5] * T(1e-9), T(3e-3), T(23.5e3), T(53.7e-3), T(53.6)};
  t.unit_1 = {x[3] * T(units::cm3_per_rev), m};
  t.unit_2 = {x[4] * T(units::cm3_per_rev), m};
  t.fluid = {T(f.viscosity), T(f.density), T(f.bulk_modulus)};
  return t;
}

// The forward solve through one kernel (circuit × the two Pourmovahed units): the forward
// solve is not compiled for every pair of models in Jets (design/jet.hpp), and one pair shows
// the kernel is generic over the scalar.
template <class T>
OperatingPoint<T> forward_one_kernel(const Transmission<T>& t, const T& w_e, const T& e_1, const T& e_2, Load load, const T& target) {
  const auto b1 = bind(std::get<Pourmovahed<T>>(t.unit_1.loss_model), t.unit_1.displacement, t.fluid);
  const auto b2 = bind(std::get<Pourmovahed<T>>(t.unit_2.loss_model), t.unit_2.displacement, t.fluid);
  return std::visit(
      [&](const auto& c) {
        using K = SteadyStateKernel<std::decay_t<decltype(c)>, std::decay_t<decltype(b1)>, std::decay_t<decltype(b2)>, T>;
        const K k{c, b1, b2, t.unit_1.displacement, t.unit_2.displacement, t.unit_1.max_speed, t.unit_2.max_speed, t.limits, {}};
        return k.forward(w_e, e_1, e_2, load, target);
      },
      t.circuit);
}

// The inverse solve as the design layer differentiates it: in double, then, for Jets, one
// Newton step in Jets from the double solution (solve_inverse_from_points).
template <class T> std::array<T, 3> outputs(const std::array<T, kN>& x, bool oc, bool inverse) {
  const Fluid<double> fluid{0.028, 870, 1.6e9};
  const Transmission<T> t = make(x, oc, fluid);
  const T w_e(2000 * units::rpm);
  if (!inverse) {
    const OperatingPoint<T> p = forward_one_kernel(t, w_e, T(0.7), T(1.0), Load::engine_torque, T(420.0));
    return {p.omega_o, p.dp, p.eta};
  }
  const T w_o(oc ? 80.0 : 140.0), M_o(900.0);
  std::array<double, kN> xd;
  for (int k = 0; k < kN; ++k) xd[k] = num::to_double(x[k]);
  const OperatingPoint<double> p0 = solve_inverse(make(xd, oc, fluid), num::to_double(w_e), num::to_double(w_o), Load::output_torque, num::to_double(M_o));
  OperatingPoint<T> p;
  if constexpr (std::is_same_v<T, double>) {
    p = p0;
  } else {
    const T s0(p0.s), dp0(p0.dp);
    solve_inverse_from_points(t, 1, &w_e, &w_o, Load::output_torque, &M_o, &s0, &dp0, &p);
  }
  return {p.s, p.dp, p.eta};
}

}  // namespace

TEST_CASE("Jet evaluation: same values, derivatives agree with finite differences", "[jet]") {
  const bool oc = GENERATE(true, false);
  const bool inverse = GENERATE(false, true);
  const std::array<double, kN> x0 = oc ? std::array<double, kN>{1.1, 0.9, 1.2, 110, 180, 4.3}
                                       : std::array<double, kN>{1.0, 0.55, 0.6, 90, 160, 4.3};
  std::array<J, kN> xj;
  for (int k = 0; k < kN; ++k) xj[k] = J(x0[k], k);
  const auto yj = outputs(xj, oc, inverse);
  const auto y0 = outputs(x0, oc, inverse);
  for (int o = 0; o < 3; ++o) {
    INFO((oc ? "output" : "input") << " coupled, " << (inverse ? "inverse" : "forward") << ", output " << o);
    CHECK_THAT(yj[o].a, WithinRel(y0[o], 1e-13));
    for (int k = 0; k < kN; ++k) {
      const double h = 1e-6 * std::abs(x0[k]);
      auto xp = x0, xm = x0;
      xp[k] += h;
      xm[k] -= h;
      const double fd = (outputs(xp, oc, inverse)[o] - outputs(xm, oc, inverse)[o]) / (2 * h);
      INFO("derivative w.r.t. parameter " << k << ": jet " << yj[o].v[k] << " fd " << fd);
      CHECK(std::abs(yj[o].v[k] - fd) <= 1e-6 * std::max(std::abs(fd), std::abs(y0[o]) / std::abs(x0[k]) * 1e-3));
    }
  }
}

// The design layer's Jet step (the kernel's inverse_linearised: one circuit state in Jets,
// the state followed to first order along the Newton step) against Newton iterated in Jets
// from the same guess (inverse_from): the same values and derivatives, every field; and from
// a guess that has not converged, inverse_from itself.
TEST_CASE("Linearised Jet step equals Newton in Jets from the double solution", "[jet]") {
  const bool oc = GENERATE(true, false);
  const std::array<double, kN> x0 = oc ? std::array<double, kN>{1.1, 0.9, 1.2, 110, 180, 4.3}
                                       : std::array<double, kN>{1.0, 0.55, 0.6, 90, 160, 4.3};
  const Fluid<double> fluid{0.028, 870, 1.6e9};
  std::array<J, kN> xj;
  for (int k = 0; k < kN; ++k) xj[k] = J(x0[k], k);
  const Transmission<J> t = make(xj, oc, fluid);
  SolverOptions o;  // as design evaluations smooth (design_solver_options)
  o.schedule_rounding = 0.02;
  o.sign_smoothing = {2.0, 1e5};
  const double w_e = 2000 * units::rpm, M_o = 900.0;
  for (const double w_o : {oc ? 80.0 : 140.0, oc ? 30.0 : 60.0}) {
    const OperatingPoint<double> p0 = solve_inverse(make(x0, oc, fluid), w_e, w_o, Load::output_torque, M_o, o);
    REQUIRE((int(p0.status) & status::unsolved) == 0);
    const auto b1 = bind(std::get<Pourmovahed<J>>(t.unit_1.loss_model), t.unit_1.displacement, t.fluid);
    const auto b2 = bind(std::get<Pourmovahed<J>>(t.unit_2.loss_model), t.unit_2.displacement, t.fluid);
    const auto both = [&](double s_guess, double p_guess) {
      return std::visit(
          [&](const auto& c) {
            using K = SteadyStateKernel<std::decay_t<decltype(c)>, std::decay_t<decltype(b1)>, std::decay_t<decltype(b2)>, J>;
            const K k{c, b1, b2, t.unit_1.displacement, t.unit_2.displacement, t.unit_1.max_speed, t.unit_2.max_speed, t.limits, o};
            return std::pair(k.inverse_linearised(J(w_e), J(w_o), Load::output_torque, J(M_o), J(s_guess), J(p_guess)),
                             k.inverse_from(J(w_e), J(w_o), Load::output_torque, J(M_o), J(s_guess), J(p_guess)));
          },
          t.circuit);
    };
    const auto [lin, newton] = both(p0.s, p0.dp);
    // The design's fields only (Fields::design, as a duty evaluation's gradient asks): those
    // bit for bit as in the whole point, the rest zero.
    {
      OperatingPoint<J> part;
      const J wj(w_e), woj(w_o), mj(M_o), sj(p0.s), pj(p0.dp);
      solve_inverse_from_points<J>(t, 1, &wj, &woj, Load::output_torque, &mj, &sj, &pj, &part, o, Fields::design);
      const std::set<std::string> design{"omega_e", "omega_1", "omega_2", "omega_o", "M_e", "M_o", "eps_1", "eps_2",
                                         "s", "dp", "P_in", "L_leak_1", "L_torque_1", "L_leak_2", "L_torque_2",
                                         "L_gear_1", "L_gear_2", "L_mech", "P_loss", "status", "iterations"};
      for_each_field(
          [&](const char* name, const J& a, const J& whole) {
            INFO(name);
            if (design.count(name)) {
              CHECK(a.a == whole.a);
              for (int k = 0; k < kN; ++k) CHECK(a.v[k] == whole.v[k]);
            } else {
              CHECK(a.a == 0.0);
              CHECK(a.v.isZero());
            }
          },
          part, lin);
    }
    for_each_field(
        [&](const char* name, const J& a, const J& b) {
          if (std::string(name) == "iterations") return;
          INFO(name << " at w_o = " << w_o << ": " << a.a << " vs " << b.a);
          CHECK(std::abs(a.a - b.a) <= 1e-9 * std::max(1.0, std::abs(b.a)));
          for (int k = 0; k < kN; ++k) {
            INFO("derivative " << k << ": " << a.v[k] << " vs " << b.v[k]);
            CHECK(std::abs(a.v[k] - b.v[k]) <= 1e-7 * std::max(1.0, std::abs(b.v[k])));
          }
        },
        lin, newton);
    // Not converged: the step is not small, and Newton iterates (the same as inverse_from).
    const auto [lin2, newton2] = both(p0.s + 0.05, 0.9 * p0.dp);
    CHECK(lin2.dp.a == newton2.dp.a);
    CHECK(lin2.iterations.a == newton2.iterations.a);
    CHECK(newton2.iterations.a > 1);
    for (int k = 0; k < kN; ++k) CHECK(lin2.dp.v[k] == newton2.dp.v[k]);
  }
}

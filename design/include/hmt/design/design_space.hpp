#pragma once
// The design vector: which of a transmission's parameters a search may change.
//
// Six parameters, always in this order, each fixed at the base design's value
// or free within bounds:
//   k_p                      engine-side ratio
//   k_mp | k_m | lockup_ratio the dependent ratio, or the lockup ratio R_tl it is derived
//                            from (output coupled k_mp = k_p/R_tl, input coupled k_m = R_tl)
//   k_hm                     unit-2-side ratio
//   pump_displacement_cm3    V_1 [cm³/rev]
//   motor_displacement_cm3   V_2 [cm³/rev]
//   final_drive              i_FR
// Values are in the units of the problem file. Solvers see the free variables
// scaled to z ∈ [0, 1] (z = (x − lower)/(upper − lower)), so every direction has
// the same size; loss models keep their fitted behaviour at every displacement
// through the size laws of size_scaling.hpp (bind() applies full similarity).
#include <array>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "hmt/steady_state.hpp"
#include "hmt/units.hpp"

namespace hmt::design {

inline constexpr int kParameters = 6;
inline constexpr int kMaxFree = kParameters;
inline constexpr int kPlanetaryRatio = kParameters;  // index of the planetary's ratio in DesignSpace::vars

// A planetary given by its members and tooth counts instead of the k-ratios it makes.
// Willis: n_s + i·n_r − (1 + i)·n_c = 0 with the stationary ratio i = R/S. Output coupled:
// the planetary links the engine (member speed a·ω_e), the output (b·ω_o) and unit 1
// (ω_1 = c·n), so k_p = −c·a·α_E/α_U and k_mp = c·b·α_O/α_U (α_s = 1, α_r = i, α_c = −(1 + i)).
// Input coupled: it links the engine (a·ω_e), unit 2 (n = ω_2/c) and the output (ω_o = b·n),
// so k_m = −b·a·α_E/α_O and k_hm = −b·α_U/(c·α_O). Layouts giving a non-positive ratio are refused.
enum class Member { sun, ring, carrier };
struct PlanetarySpec {
  Member engine = Member::carrier, output = Member::ring, unit = Member::sun;
  double a = 1, b = 1, c = 1;  // fixed ratios of the engine, output and unit connections
  int planets = 3;
  int sun_min = 0, sun_max = 0, ring_min = 0, ring_max = 0;
  int planet_min = 13;         // fewest planet teeth
  bool integer = true;         // tooth counts are integers (else the ratio is continuous)
};

template <class T> T willis_alpha(Member m, const T& i) {
  return m == Member::sun ? T(1.0) : m == Member::ring ? i : T(-(1.0 + i));
}

// The two ratios the planetary gives: (k_p, k_mp) output coupled, (k_m, k_hm) input coupled.
template <class T> std::pair<T, T> planetary_ratios(const PlanetarySpec& p, bool output_coupled, const T& i) {
  const T aE = willis_alpha(p.engine, i), aO = willis_alpha(p.output, i), aU = willis_alpha(p.unit, i);
  if (output_coupled) return {T(-p.c * p.a * aE / aU), T(p.c * p.b * aO / aU)};
  return {T(-p.b * p.a * aE / aO), T(-p.b * aU / (p.c * aO))};
}

// Tooth pairs (S, R) within the ranges that assemble: R − S even with (R − S)/2 planet
// teeth ≥ planet_min, and (S + R)/planets integral.
std::vector<std::pair<int, int>> tooth_pairs(const PlanetarySpec& p);

struct Variable {
  std::string name;  // as in the problem file
  std::string unit;  // for reports ("" for ratios)
  double base = 0;   // the base design's value
  double lower = 0, upper = 0, start = 0;
  bool free = false;
};

// The free variables a solver works on (optimise.hpp), in problem units, with their bounds
// and starts: a DesignSpace's free parameters, or any other evaluator's variables (a
// layout's gear ratios and tooth counts).
struct FreeVariables {
  std::vector<Variable> vars;
  int n_free() const { return int(vars.size()); }
  std::vector<double> start() const;
  std::vector<double> to_unit(const std::vector<double>& x) const;    // x → z ∈ [0, 1]
  std::vector<double> from_unit(const std::vector<double>& z) const;  // z → x
};

struct DesignSpace {
  bool output_coupled = true;
  bool by_lockup = false;                      // parameter 1 is the lockup ratio
  std::array<Variable, kParameters + 1> vars;  // the six parameters, then the planetary's ratio R/S
  std::vector<int> free;                       // indices of the free ones
  std::optional<PlanetarySpec> planetary;      // the planetary by members and teeth (vars[6] its ratio)

  int n_free() const { return int(free.size()); }
  // All six values from the free ones (x in problem units); with a planetary, the two
  // ratios it makes replace parameters 0, 1 (output coupled) or 1, 2 (input coupled).
  template <class T> std::array<T, kParameters> values(const T* x) const {
    std::array<T, kParameters + 1> w;
    for (int k = 0; k <= kParameters; ++k) w[k] = T(vars[k].base);
    for (int i = 0; i < n_free(); ++i) w[free[i]] = x[i];
    std::array<T, kParameters> v;
    for (int k = 0; k < kParameters; ++k) v[k] = w[k];
    if (planetary) {
      const auto [r1, r2] = planetary_ratios<T>(*planetary, output_coupled, w[kPlanetaryRatio]);
      if (output_coupled) { v[0] = r1; v[1] = r2; }
      else { v[1] = r1; v[2] = r2; }
    }
    return v;
  }
  std::vector<double> start() const;           // free values at the start
  std::vector<double> base_point() const;      // free values of the base design
  std::vector<double> to_unit(const std::vector<double>& x) const;    // x → z
  std::vector<double> from_unit(const std::vector<double>& z) const;  // z → x
  FreeVariables free_variables() const;
};

// The base transmission with the parameters replaced (loss models cast to T).
template <class T>
Transmission<T> make_transmission(const DesignSpace& s, const Transmission<double>& base, const std::array<T, kParameters>& v) {
  Transmission<T> t;
  const auto c = [](double x) { return num::constant<T>(x); };
  std::visit(
      [&](const auto& circuit) {
        const GearEfficiencies<T> eta{c(circuit.eta.eta_1), c(circuit.eta.eta_2), c(circuit.eta.eta_mech)};
        if (s.output_coupled) {
          OutputCoupled<T> oc = s.by_lockup ? output_coupled_from_lockup<T>(v[0], v[1], v[2]) : OutputCoupled<T>{v[0], v[1], v[2]};
          oc.eta = eta;
          t.circuit = oc;
        } else {
          InputCoupled<T> ic = s.by_lockup ? input_coupled_from_lockup<T>(v[0], v[1], v[2]) : InputCoupled<T>{v[0], v[1], v[2]};
          ic.eta = eta;
          t.circuit = ic;
        }
      },
      base.circuit);
  t.unit_1 = {T(v[3] * units::cm3_per_rev), cast_model<T>(base.unit_1.loss_model), c(base.unit_1.max_speed)};
  t.unit_2 = {T(v[4] * units::cm3_per_rev), cast_model<T>(base.unit_2.loss_model), c(base.unit_2.max_speed)};
  t.fluid = {c(base.fluid.viscosity), c(base.fluid.density), c(base.fluid.bulk_modulus)};
  t.limits = {c(base.limits.dp_max), c(base.limits.power_in_max)};
  return t;
}

// Lockup ratio R_tl of a design (parameter values as from DesignSpace::values).
template <class T> T lockup_ratio_of(const DesignSpace& s, const std::array<T, kParameters>& v) {
  if (s.by_lockup) return v[1];
  return s.output_coupled ? T(v[0] / v[1]) : v[1];
}

}  // namespace hmt::design

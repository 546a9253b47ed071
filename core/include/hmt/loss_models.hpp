#pragma once
// Loss models of hydrostatic units (notes §2). Every model returns loss
// MAGNITUDES — leakage Q_l ≥ 0 [m³/s] and torque loss M_l ≥ 0 [N·m] — for a
// unit of displacement D [m³/rad] at setting ε, speed ω [rad/s] and pressure
// difference Δp [Pa]. The four-quadrant signs are applied by the unit
// (hydrostatic_unit.hpp), never here.
//
// Each model M<P> (coefficients of scalar P) is first bound to a unit and a
// fluid with bind(), which folds D, μ, ρ, B into a few constants; the bound
// model's loss() is the hot-loop call, generic in the variable scalar V (the
// setting may be of a plainer type E, e.g. a constant inside a Newton solve).
#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "hmt/num.hpp"

namespace hmt {

template <class P> struct Fluid {
  P viscosity;      // μ [Pa·s]
  P density;        // ρ [kg/m³]
  P bulk_modulus;   // B [Pa]
};

template <class V> struct LossMagnitudes {
  V Q;  // leakage [m³/s], ≥ 0
  V M;  // torque loss [N·m], ≥ 0
};

// ---- lossless ----
// Bound as a physical model with every coefficient zero (below): one bound kind fewer for
// AnyBound to branch over; the losses are exactly zero either way.
struct Lossless {
  static constexpr std::string_view name = "lossless";
};

// ---- constant volumetric and hydro-mechanical efficiency (ISO 4409 definitions) ----
// The losses are set so that the unit shows exactly η_v and η_hm in either mode:
//   pumping:  Q_l = (1 − η_v)·|εDω|,      M_l = (1/η_hm − 1)·|εDΔp|
//   motoring: Q_l = (1/η_v − 1)·|εDω|,    M_l = (1 − η_hm)·|εDΔp|
template <class P> struct ConstantEfficiency {
  static constexpr std::string_view name = "constant";
  P eta_v;
  P eta_hm;
};
template <class P> struct ConstantEfficiencyBound {
  P D;
  P q_pump, q_motor, m_pump, m_motor;
  // Widths of the smoothed |ε|, |ω|, |Δp| (0: exact). The model's |·| make the loss power
  // kinked where a unit stops or its setting passes zero; gradient-based design smooths
  // them as √(x² + w²) (smooth_bound(), set by with_kernel from the solver options).
  double w_eps = 0, w_omega = 0, w_dp = 0;
};
// Smoothing of a bound model's kinks, for gradient-based design (no-op for the other models).
template <class B> void smooth_bound(B&, double, double, double) {}
template <class P> void smooth_bound(ConstantEfficiencyBound<P>& b, double w_eps, double w_omega, double w_dp) {
  b.w_eps = w_eps;
  b.w_omega = w_omega;
  b.w_dp = w_dp;
}
namespace detail {
template <class T> HMT_INLINE T smooth_abs(const T& x, double w) {
  if (w == 0.0) return num::abs(x);
  return T(num::sqrt(T(x * x + w * w)));
}
}  // namespace detail
template <class P>
ConstantEfficiencyBound<P> bind(const ConstantEfficiency<P>& m, const P& D, const Fluid<P>&) {
  const P one = num::constant<P>(1.0);
  return {D, P(one - m.eta_v), P(one / m.eta_v - one), P(one / m.eta_hm - one), P(one - m.eta_hm)};
}
template <class P, class E, class V>
HMT_INLINE LossMagnitudes<V> loss(const ConstantEfficiencyBound<P>& b, const E& eps, const V& omega, const V& dp,
                       const num::mask_t<V>& pumping) {
  const E eD = detail::smooth_abs(eps, b.w_eps) * b.D;
  const V q_ideal = eD * detail::smooth_abs(omega, b.w_omega);
  const V m_ideal = eD * detail::smooth_abs(dp, b.w_dp);
  const V qp = q_ideal * b.q_pump, qm = q_ideal * b.q_motor;
  const V mp = m_ideal * b.m_pump, mm = m_ideal * b.m_motor;
  return {num::select(pumping, qp, qm), num::select(pumping, mp, mm)};
}

// ---- physical (coefficient) models: Wilson/Pourmovahed, Schlösser, McCandlish–Dorey ----
// All three are sums of loss mechanisms with dimensionless coefficients (D in
// m³/rad), bound to one common form:
//   Q_l = |Δp|·(laminar + |ω|·(compress_0 + compress_ε·|ε|)) + turbulent·√|Δp|
//   M_l = |ω|·(viscous + |ω|·(hydro_0 + hydro_ε·|ε|)) + coulomb·|Δp| + constant
// Sources and coefficient bounds: docs/loss-models.md.
template <class P> struct PhysicalBound {
  P laminar, compress_0, compress_eps, turbulent;
  P viscous, hydro_0, hydro_eps, coulomb, constant;
  bool has_turbulent;  // skip the square root where it cannot contribute
};

namespace detail {
// √|Δp| costs a vector sqrt per point: skip it for a plain zero coefficient (never for a
// Jet, whose derivative with respect to the coefficient is wanted even at 0).
template <class P> bool needs_term(const P& c) {
  return !(std::is_floating_point_v<P> || num::is_lanes_v<P>) || num::to_double(c) != 0.0;
}
}  // namespace detail

template <class P, class E, class V>
HMT_INLINE LossMagnitudes<V> loss(const PhysicalBound<P>& b, const E& eps, const V& omega, const V& dp,
                                  const num::mask_t<V>&) {
  const V adp = num::abs(dp), aw = num::abs(omega);
  const E ae = num::abs(eps);
  V Q = adp * (b.laminar + aw * (b.compress_0 + ae * b.compress_eps));
  if (b.has_turbulent) Q = Q + b.turbulent * num::sqrt(adp);
  const V M = aw * (b.viscous + aw * (b.hydro_0 + ae * b.hydro_eps)) + adp * b.coulomb + b.constant;
  return {Q, M};
}

template <class P> PhysicalBound<P> bind(const Lossless&, const P&, const Fluid<P>&) {
  const P z = num::constant<P>(0.0);
  return {z, z, z, z, z, z, z, z, z, false};
}

// Wilson with the Pourmovahed extension (Pourmovahed et al. 1992). Exactly the
// equations of shared/data/efficiency-maps/README.md, with magnitudes:
//   Q_l = C_s·D·|Δp|/μ + |ε|·D·|ω|·|Δp|/B + C_st·D^(2/3)·√(2|Δp|/ρ)
//   M_l = C_v·μ·D·|ω| + C_f·D·|Δp| + |ε|·C_h·ρ·ω²·D^(5/3)/2
// C_s laminar leakage, second term compressibility, C_st turbulent leakage;
// C_v viscous, C_f Coulomb, C_h hydrodynamic torque loss. Wilson's model is
// C_st = C_h = 0.
template <class P> struct Pourmovahed {
  static constexpr std::string_view name = "pourmovahed";
  P C_s, C_st, C_v, C_f, C_h;
};
template <class P> PhysicalBound<P> bind(const Pourmovahed<P>& m, const P& D, const Fluid<P>& f) {
  const P zero = num::constant<P>(0.0);
  const P D23 = num::pow(D, 2.0 / 3.0);
  return {P(m.C_s * D / f.viscosity), zero, P(D / f.bulk_modulus),
          P(m.C_st * D23 * num::sqrt(P(num::constant<P>(2.0) / f.density))),
          P(m.C_v * f.viscosity * D), zero, P(0.5 * m.C_h * f.density * D * D23), P(m.C_f * D), zero,
          detail::needs_term(m.C_st)};
}

// Schlösser (1961): laminar and turbulent leakage; viscous, Coulomb and
// hydrodynamic (churning) torque loss, the latter independent of the setting:
//   Q_l = C_s·D·|Δp|/μ + C_st·D^(2/3)·√(2|Δp|/ρ)
//   M_l = C_v·μ·D·|ω| + C_f·D·|Δp| + C_h·ρ·ω²·D^(5/3)/2
template <class P> struct Schloesser {
  static constexpr std::string_view name = "schloesser";
  P C_s, C_st, C_v, C_f, C_h;
};
// Pourmovahed's terms without compressibility, and churning that does not scale with |ε|.
template <class P> PhysicalBound<P> bind(const Schloesser<P>& m, const P& D, const Fluid<P>& f) {
  PhysicalBound<P> b = bind(Pourmovahed<P>{m.C_s, m.C_st, m.C_v, m.C_f, m.C_h}, D, f);
  b.compress_eps = num::constant<P>(0.0);
  b.hydro_0 = b.hydro_eps;
  b.hydro_eps = num::constant<P>(0.0);
  return b;
}

// McCandlish & Dorey (1984): laminar leakage plus the compressibility loss of the
// dead volume (V_r = clearance volume / full displacement) and of the compressed
// stroke, viscous and Coulomb torque and a constant torque loss T_c [N·m]:
//   Q_l = C_s·D·|Δp|/μ + D·|ω|·|Δp|·(V_r + (1 + |ε|)/2)/B
//   M_l = C_v·μ·D·|ω| + C_f·D·|Δp| + T_c
template <class P> struct McCandlishDorey {
  static constexpr std::string_view name = "mccandlish_dorey";
  P C_s, V_r, C_v, C_f, T_c;
};
template <class P> PhysicalBound<P> bind(const McCandlishDorey<P>& m, const P& D, const Fluid<P>& f) {
  const P zero = num::constant<P>(0.0);
  const P k = D / f.bulk_modulus;
  return {P(m.C_s * D / f.viscosity), P(k * (m.V_r + 0.5)), P(0.5 * k), zero,
          P(m.C_v * f.viscosity * D), zero, zero, P(m.C_f * D), m.T_c, false};
}

// ---- polynomial model of the Ivantysyn & Ivantysynova kind ----
// Each loss is a regression polynomial of total degree ≤ order (1…4) in the
// normalised magnitudes  p = |Δp|/100 bar,  n = |ω|/1000 rpm,  e = |ε|:
//   Q_l [L/min] = max(0, Σ Q_ijk·p^i·n^j·e^k)   over terms with i ≥ 1
//   M_l [N·m]   = max(0, Σ M_ijk·p^i·n^j·e^k)   over all terms
// Leakage keeps a factor p so that it vanishes with Δp (no flow jump where Δp
// changes sign); the torque may keep a constant (Coulomb-like) term. The
// coefficients are absolute, for a unit of `reference_displacement` [m³/rad].
inline constexpr int kPolynomialMaxOrder = 4;
inline constexpr int kPolynomialMaxTerms = 35;  // (4+3 choose 3)

struct PolyTerm {
  int i, j, k;  // powers of p, n, e
};
// All monomials of degree ≤ 4, by degree then by descending powers of p and n, so
// that the terms of degree ≤ order are a prefix.
inline constexpr std::array<PolyTerm, kPolynomialMaxTerms> kPolyTerms = [] {
  std::array<PolyTerm, kPolynomialMaxTerms> t{};
  int c = 0;
  for (int d = 0; d <= kPolynomialMaxOrder; ++d)
    for (int i = d; i >= 0; --i)
      for (int j = d - i; j >= 0; --j) t[c++] = {i, j, d - i - j};
  return t;
}();
constexpr int polynomial_terms(int order) { return (order + 1) * (order + 2) * (order + 3) / 6; }
constexpr int polynomial_flow_terms(int order) { return polynomial_terms(order) - (order + 1) * (order + 2) / 2; }

template <class P> struct Polynomial {
  static constexpr std::string_view name = "polynomial";
  int order = 2;
  double reference_displacement = 0;  // D [m³/rad] of the unit the coefficients describe
  std::vector<P> flow;    // Q_ijk [L/min], terms with i ≥ 1 in kPolyTerms order
  std::vector<P> torque;  // M_ijk [N·m], all terms in kPolyTerms order
};
// Name of coefficient t ("Q_100", "M_021", …) and the kPolyTerms index of flow term t.
inline int polynomial_flow_term(int t) {
  int c = -1;
  for (int x = 0; x < kPolynomialMaxTerms; ++x)
    if (kPolyTerms[x].i >= 1 && ++c == t) return x;
  return -1;
}
inline std::string polynomial_term_name(char loss, int x) {
  const PolyTerm& p = kPolyTerms[x];
  return std::string{loss, '_', char('0' + p.i), char('0' + p.j), char('0' + p.k)};
}

template <class P> struct PolynomialBound {
  int n_flow, n_torque;
  std::array<P, kPolynomialMaxTerms> flow, torque;  // SI: m³/s and N·m per unit monomial
  std::array<std::uint8_t, kPolynomialMaxTerms> flow_term;
};
// Bound to a unit of displacement D, both losses scale by D/reference_displacement:
// geometric similarity at the same ω and Δp (size_scaling.hpp).
template <class P> PolynomialBound<P> bind(const Polynomial<P>& m, const P& D, const Fluid<P>&) {
  PolynomialBound<P> b{};
  const P size = m.reference_displacement > 0 ? P(D / m.reference_displacement) : num::constant<P>(1.0);
  b.n_flow = int(m.flow.size());
  b.n_torque = int(m.torque.size());
  for (int t = 0; t < b.n_flow; ++t) {
    b.flow[t] = P(m.flow[t] * size * (1e-3 / 60.0));
    b.flow_term[t] = std::uint8_t(polynomial_flow_term(t));
  }
  for (int t = 0; t < b.n_torque; ++t) b.torque[t] = P(m.torque[t] * size);
  return b;
}
template <class P, class E, class V>
HMT_INLINE LossMagnitudes<V> loss(const PolynomialBound<P>& b, const E& eps, const V& omega, const V& dp,
                                  const num::mask_t<V>&) {
  constexpr double p_unit = 1.0 / 1e7, n_unit = 60.0 / (2.0 * 3.14159265358979323846 * 1000.0);
  V pp[kPolynomialMaxOrder + 1], pn[kPolynomialMaxOrder + 1];
  E pe[kPolynomialMaxOrder + 1];
  pp[0] = pn[0] = num::constant<V>(1.0);
  pe[0] = num::constant<E>(1.0);
  const V p = num::abs(dp) * p_unit, n = num::abs(omega) * n_unit;
  const E e = num::abs(eps);
  for (int d = 1; d <= kPolynomialMaxOrder; ++d) {
    pp[d] = pp[d - 1] * p;
    pn[d] = pn[d - 1] * n;
    pe[d] = pe[d - 1] * e;
  }
  const auto term = [&](int x) {
    const PolyTerm& t = kPolyTerms[x];
    return V(pp[t.i] * pn[t.j] * pe[t.k]);
  };
  V Q = num::constant<V>(0.0), M = num::constant<V>(0.0);
  for (int t = 0; t < b.n_flow; ++t) Q = Q + b.flow[t] * term(b.flow_term[t]);
  for (int t = 0; t < b.n_torque; ++t) M = M + b.torque[t] * term(t);
  const V zero = num::constant<V>(0.0);
  return {num::max(Q, zero), num::max(M, zero)};
}

template <class P>
using LossModel = std::variant<Lossless, ConstantEfficiency<P>, Pourmovahed<P>, Schloesser<P>, McCandlishDorey<P>,
                             Polynomial<P>>;

// Name of the model held ("lossless", "constant", "pourmovahed", …).
template <class P> std::string_view model_name(const LossModel<P>& m) {
  return std::visit([](const auto& x) { return x.name; }, m);
}

// A bound model of any kind, chosen at run time: a predicted branch per loss() call, and the
// kernels and powertrains that hold two of them are one per circuit instead of one per
// circuit and pair of bound kinds (with_kernel, with_powertrain: measured no slower, and most
// of the build's compile time saved). The numbers are those of the bound model it holds.
template <class P> struct AnyBound {
  std::variant<ConstantEfficiencyBound<P>, PhysicalBound<P>, PolynomialBound<P>> bound;
};
template <class P> AnyBound<P> bind_any(const LossModel<P>& m, const P& D, const Fluid<P>& f) {
  return std::visit([&](const auto& x) { return AnyBound<P>{bind(x, D, f)}; }, m);
}
namespace detail {
template <class P, class E, class V>
[[gnu::noinline]] LossMagnitudes<V> polynomial_loss(const PolynomialBound<P>& b, const E& eps, const V& omega, const V& dp,
                                                    const num::mask_t<V>& pumping) {
  return loss(b, eps, omega, dp, pumping);
}
}  // namespace detail
template <class P, class E, class V>
HMT_INLINE LossMagnitudes<V> loss(const AnyBound<P>& b, const E& eps, const V& omega, const V& dp,
                                  const num::mask_t<V>& pumping) {
  // A branch, not std::visit's table of calls: the two short models' loss() inline here; the
  // polynomial's, twenty terms long, is called (inlined, it slowed the others' scalar solves).
  if (const auto* x = std::get_if<PhysicalBound<P>>(&b.bound)) return loss(*x, eps, omega, dp, pumping);
  if (const auto* x = std::get_if<ConstantEfficiencyBound<P>>(&b.bound)) return loss(*x, eps, omega, dp, pumping);
  return detail::polynomial_loss(std::get<PolynomialBound<P>>(b.bound), eps, omega, dp, pumping);
}
template <class P> void smooth_bound(AnyBound<P>& b, double w_eps, double w_omega, double w_dp) {
  std::visit([&](auto& x) { smooth_bound(x, w_eps, w_omega, w_dp); }, b.bound);
}


// ---- coefficients by name (for files, fitting and conversions between scalars) ----
namespace detail {
template <class P> auto members(const ConstantEfficiency<P>&) {
  return std::array{&ConstantEfficiency<P>::eta_v, &ConstantEfficiency<P>::eta_hm};
}
template <class P> auto members(const Pourmovahed<P>&) {
  using M = Pourmovahed<P>;
  return std::array{&M::C_s, &M::C_st, &M::C_v, &M::C_f, &M::C_h};
}
template <class P> auto members(const Schloesser<P>&) {
  using M = Schloesser<P>;
  return std::array{&M::C_s, &M::C_st, &M::C_v, &M::C_f, &M::C_h};
}
template <class P> auto members(const McCandlishDorey<P>&) {
  using M = McCandlishDorey<P>;
  return std::array{&M::C_s, &M::V_r, &M::C_v, &M::C_f, &M::T_c};
}
template <class M> std::vector<std::string> member_names() {
  if constexpr (std::is_same_v<M, ConstantEfficiency<double>>) return {"eta_v", "eta_hm"};
  else if constexpr (std::is_same_v<M, McCandlishDorey<double>>) return {"C_s", "V_r", "C_v", "C_f", "T_c"};
  else return {"C_s", "C_st", "C_v", "C_f", "C_h"};
}
}  // namespace detail

// Names of a model's coefficients, in the order of coefficient_values().
template <class P> std::vector<std::string> coefficient_names(const LossModel<P>& m) {
  return std::visit(
      [](const auto& x) -> std::vector<std::string> {
        using M = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<M, Lossless>) return {};
        else if constexpr (std::is_same_v<M, Polynomial<P>>) {
          std::vector<std::string> n;
          for (std::size_t t = 0; t < x.flow.size(); ++t) n.push_back(polynomial_term_name('Q', polynomial_flow_term(int(t))));
          for (std::size_t t = 0; t < x.torque.size(); ++t) n.push_back(polynomial_term_name('M', int(t)));
          return n;
        } else {
          if constexpr (std::is_same_v<M, ConstantEfficiency<P>>) return detail::member_names<ConstantEfficiency<double>>();
          else if constexpr (std::is_same_v<M, McCandlishDorey<P>>) return detail::member_names<McCandlishDorey<double>>();
          else return detail::member_names<Pourmovahed<double>>();
        }
      },
      m);
}

template <class P> std::vector<P> coefficient_values(const LossModel<P>& m) {
  return std::visit(
      [](const auto& x) -> std::vector<P> {
        using M = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<M, Lossless>) return {};
        else if constexpr (std::is_same_v<M, Polynomial<P>>) {
          std::vector<P> v = x.flow;
          v.insert(v.end(), x.torque.begin(), x.torque.end());
          return v;
        } else {
          std::vector<P> v;
          for (auto mp : detail::members(x)) v.push_back(x.*mp);
          return v;
        }
      },
      m);
}

// A model of the same kind (and, for the polynomial, order and reference size) as
// `shape`, with coefficients values[0 … coefficient_names(shape).size()) of scalar Q.
template <class Q, class P> LossModel<Q> with_values(const LossModel<P>& shape, const Q* values) {
  return std::visit(
      [&](const auto& x) -> LossModel<Q> {
        using M = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<M, Lossless>) return Lossless{};
        else if constexpr (std::is_same_v<M, Polynomial<P>>) {
          Polynomial<Q> y;
          y.order = x.order;
          y.reference_displacement = x.reference_displacement;
          y.flow.assign(values, values + x.flow.size());
          y.torque.assign(values + x.flow.size(), values + x.flow.size() + x.torque.size());
          return y;
        } else {
          auto build = [&](auto y) {
            const auto dst = detail::members(y);
            for (std::size_t k = 0; k < dst.size(); ++k) y.*dst[k] = values[k];
            return y;
          };
          if constexpr (std::is_same_v<M, ConstantEfficiency<P>>) return build(ConstantEfficiency<Q>{});
          else if constexpr (std::is_same_v<M, Pourmovahed<P>>) return build(Pourmovahed<Q>{});
          else if constexpr (std::is_same_v<M, Schloesser<P>>) return build(Schloesser<Q>{});
          else return build(McCandlishDorey<Q>{});
        }
      },
      shape);
}

// The same model with its coefficients converted to scalar Q (num::constant).
template <class Q> LossModel<Q> cast_model(const LossModel<double>& m) {
  std::vector<Q> v;
  for (double c : coefficient_values(m)) v.push_back(num::constant<Q>(c));
  return with_values<Q>(m, v.data());
}

// A polynomial of the given order (1…4) with all coefficients zero.
template <class P> Polynomial<P> zero_polynomial(int order, double reference_displacement) {
  Polynomial<P> y;
  y.order = order;
  y.reference_displacement = reference_displacement;
  y.flow.assign(std::size_t(polynomial_flow_terms(order)), num::constant<P>(0.0));
  y.torque.assign(std::size_t(polynomial_terms(order)), num::constant<P>(0.0));
  return y;
}

}  // namespace hmt

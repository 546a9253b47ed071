#pragma once
// Scalar-generic arithmetic. The model code in hmt is written once, templated on
// its scalar, and runs unchanged on
//   double             — the plain scalar path,
//   ceres::Jet<double,N> — exact derivatives for fitting and design (found by ADL;
//                        this header does not include Ceres),
//   Lanes              — kLanes operating points at once (one SIMD value),
//   Dual<V>            — the two-direction dual number the Newton solvers use for
//                        their own Jacobians, on top of any of the above.
// Model code names its types, and uses the free functions below instead of
// std:: ones, and select() instead of if/else on values.
#include <cmath>
#include <limits>
#include <type_traits>

namespace hmt {

// Forced inlining of the kernels (the hot loops depend on it). Sanitizer builds define
// HMT_NO_FORCE_INLINE: instrumenting the fully inlined kernels is what makes them compile slowly.
#ifdef HMT_NO_FORCE_INLINE
#define HMT_INLINE inline
#define HMT_INLINE_LAMBDA
#else
#define HMT_INLINE [[gnu::always_inline]] inline
#define HMT_INLINE_LAMBDA __attribute__((always_inline))
#endif

// Lanes per SIMD value: the widest vector of the instruction set compiled for (AVX-512: 8,
// AVX: 4, else SSE2's 2). A portable build gets real SSE2 vectors, not 64-byte values split
// into pieces, which ran slower than the scalar loop. Results do not depend on it (every lane
// is evaluated as the double would be), except the cycle batch's lockstep groups.
#if defined(__AVX512F__)
inline constexpr int kLanes = 8;
#elif defined(__AVX__)
inline constexpr int kLanes = 4;
#else
inline constexpr int kLanes = 2;
#endif

// Lanes: kLanes doubles in one SIMD value (GCC/Clang vector extension; the compiler
// maps it onto AVX-512, AVX or SSE registers). Only what the model code needs.
struct Lanes {
  using raw = double __attribute__((vector_size(8 * kLanes)));
  raw v;
  HMT_INLINE Lanes() : v{} {}
  HMT_INLINE Lanes(raw x) : v(x) {}
  HMT_INLINE explicit Lanes(double c) : v(raw{} + c) {}
  // Unaligned whole-vector moves (a memcpy of the 64 bytes became two 32-byte moves under
  // GCC's preferred vector width, and a table store a fifth of the forward batch's time).
  using unaligned = double __attribute__((vector_size(8 * kLanes), aligned(8), may_alias));
  HMT_INLINE static Lanes load(const double* p) { return Lanes(raw(*reinterpret_cast<const unaligned*>(p))); }
  HMT_INLINE void store(double* p) const { *reinterpret_cast<unaligned*>(p) = v; }
  HMT_INLINE double operator[](int k) const { return v[k]; }
  HMT_INLINE void set(int k, double x) { v[k] = x; }
};

struct LaneMask {
  using raw = decltype(Lanes::raw{} < Lanes::raw{});
  raw m;
};

HMT_INLINE Lanes operator-(const Lanes& a) { return Lanes(-a.v); }
HMT_INLINE Lanes operator+(const Lanes& a, const Lanes& b) { return Lanes(a.v + b.v); }
HMT_INLINE Lanes operator-(const Lanes& a, const Lanes& b) { return Lanes(a.v - b.v); }
HMT_INLINE Lanes operator*(const Lanes& a, const Lanes& b) { return Lanes(a.v * b.v); }
HMT_INLINE Lanes operator/(const Lanes& a, const Lanes& b) { return Lanes(a.v / b.v); }
HMT_INLINE Lanes operator+(const Lanes& a, double b) { return Lanes(a.v + b); }
HMT_INLINE Lanes operator-(const Lanes& a, double b) { return Lanes(a.v - b); }
HMT_INLINE Lanes operator*(const Lanes& a, double b) { return Lanes(a.v * b); }
// A true division, not a product with 1/b: a lane gives the double's number bit for bit, so
// that the kernels of every width agree (hmt/kernel.hpp); it cost 3 % of the forward batch.
HMT_INLINE Lanes operator/(const Lanes& a, double b) { return Lanes(a.v / b); }
HMT_INLINE Lanes operator+(double a, const Lanes& b) { return Lanes(a + b.v); }
HMT_INLINE Lanes operator-(double a, const Lanes& b) { return Lanes(a - b.v); }
HMT_INLINE Lanes operator*(double a, const Lanes& b) { return Lanes(a * b.v); }
HMT_INLINE Lanes operator/(double a, const Lanes& b) { return Lanes(a / b.v); }

namespace num {

template <class V> struct Dual;

template <class T> struct is_lanes : std::false_type {};
template <> struct is_lanes<Lanes> : std::true_type {};
template <class T> inline constexpr bool is_lanes_v = is_lanes<T>::value;

template <class T> struct is_dual : std::false_type {};
template <class V> struct is_dual<Dual<V>> : std::true_type {};
template <class T> inline constexpr bool is_dual_v = is_dual<T>::value;

// Mask type of a scalar: bool for double and Jet, LaneMask for Lanes.
template <class T> struct mask_of { using type = bool; };
template <> struct mask_of<Lanes> { using type = LaneMask; };
template <class V> struct mask_of<Dual<V>> { using type = typename mask_of<V>::type; };
template <class T> using mask_t = typename mask_of<T>::type;

// Derivative parts of a Dual<V>: V for double and Lanes; double for a ceres::Jet (anything
// with a value part `.a`). The Newton solvers need the Jacobian in (x, p) only at the value:
// a Jet step x − J⁻¹r with J from the value parts has the derivative part −J⁻¹∂r/∂θ at the
// point it starts from, the implicit function's derivative (newton2), and its Jacobian costs
// doubles instead of Jets.
template <class V, class = void> struct deriv_of { using type = V; };
template <class V> struct deriv_of<V, std::void_t<decltype(std::declval<const V&>().a)>> { using type = double; };
template <class V> using deriv_t = typename deriv_of<V>::type;
// The value part of x as a derivative coefficient (a Jet's .a; anything else itself).
template <class S> HMT_INLINE auto dpart(const S& x) {
  if constexpr (std::is_floating_point_v<S> || !std::is_same_v<deriv_t<S>, double>) return x;
  else return double(x.a);
}

// Underlying "value" type: Dual<V> -> V, everything else itself.
template <class T> struct value_type_of { using type = T; };
template <class V> struct value_type_of<Dual<V>> { using type = V; };
template <class T> using value_t = typename value_type_of<T>::type;

template <class T> HMT_INLINE T constant(double c) {
  if constexpr (is_lanes_v<T>) return Lanes(c);
  else if constexpr (is_dual_v<T>) return T{constant<value_t<T>>(c)};
  else return T(c);
}

// A parameter (double, or already of the variable's type) as a variable of type V.
template <class V, class P> V lift(const P& p) {
  if constexpr (std::is_same_v<V, P>) return p;
  else if constexpr (std::is_floating_point_v<P>) return constant<V>(p);
  else return V(p);
}

// ---- comparisons (on values; derivatives never change a branch) ----
template <class T> HMT_INLINE mask_t<T> lt(const T& a, const T& b) {
  if constexpr (is_lanes_v<T>) return LaneMask{a.v < b.v};
  else if constexpr (is_dual_v<T>) return lt(a.v, b.v);
  else return a < b;
}
template <class T> HMT_INLINE mask_t<T> gt(const T& a, const T& b) { return lt(b, a); }
template <class T> HMT_INLINE mask_t<T> le(const T& a, const T& b) {
  if constexpr (is_lanes_v<T>) return LaneMask{a.v <= b.v};
  else if constexpr (is_dual_v<T>) return le(a.v, b.v);
  else return a <= b;
}
template <class T> HMT_INLINE mask_t<T> ge(const T& a, const T& b) { return le(b, a); }

inline bool all(bool m) { return m; }
inline bool any(bool m) { return m; }
HMT_INLINE bool all(const LaneMask& m) {
  bool r = true;
  for (int k = 0; k < kLanes; ++k) r = r && m.m[k] != 0;
  return r;
}
HMT_INLINE bool any(const LaneMask& m) {
  bool r = false;
  for (int k = 0; k < kLanes; ++k) r = r || m.m[k] != 0;
  return r;
}
inline bool mask_and(bool a, bool b) { return a && b; }
HMT_INLINE LaneMask mask_and(const LaneMask& a, const LaneMask& b) { return {a.m & b.m}; }
inline bool mask_or(bool a, bool b) { return a || b; }
HMT_INLINE LaneMask mask_or(const LaneMask& a, const LaneMask& b) { return {a.m | b.m}; }
inline bool mask_not(bool a) { return !a; }
HMT_INLINE LaneMask mask_not(const LaneMask& a) { return {~a.m}; }

// select(m, a, b): a where m holds, else b.
template <class T> HMT_INLINE T select(const mask_t<T>& m, const T& a, const T& b) {
  if constexpr (is_lanes_v<T>) return Lanes(m.m ? a.v : b.v);
  else if constexpr (is_dual_v<T>) return T{select(m, a.v, b.v), select(m, a.d0, b.d0), select(m, a.d1, b.d1)};
  else return m ? a : b;
}

// Plain double of a scalar's value (lane k for Lanes).
inline double to_double(double x, int = 0) { return x; }
inline double to_double(const Lanes& x, int k = 0) { return x[k]; }
template <class T> double to_double(const T& x, int = 0) { return x.a; }  // ceres::Jet

// ---- elementary functions ----
template <class T> HMT_INLINE T abs(const T& x) {
  if constexpr (std::is_floating_point_v<T>) return std::abs(x);
  else if constexpr (is_lanes_v<T>) return Lanes(x.v < 0.0 ? -x.v : x.v);
  else if constexpr (is_dual_v<T>) return select(lt(x.v, constant<value_t<T>>(0.0)), -x, x);
  else { using std::abs; return abs(x); }   // ceres::Jet by ADL
}

template <class T> HMT_INLINE T sqrt(const T& x) {
  if constexpr (std::is_floating_point_v<T>) return std::sqrt(x);
  else if constexpr (is_lanes_v<T>) {
    // A plain loop: with -fno-math-errno (set by hmt_core) the compiler emits one vector sqrt.
    Lanes r;
    for (int k = 0; k < kLanes; ++k) r.set(k, __builtin_sqrt(x[k]));
    return r;
  }
  else if constexpr (is_dual_v<T>) {
    using V = value_t<T>;
    using Dv = deriv_t<V>;
    const V s = num::sqrt(x.v);  // qualified: ADL would pick ceres::sqrt for a Jet, NaN slope at 0
    // d sqrt = dx / (2 sqrt x); at x = 0 the slope is infinite: use 0 (Newton only).
    const Dv two_s = constant<Dv>(2.0) * dpart(s);
    const auto pos = gt(two_s, constant<Dv>(0.0));
    const Dv zero = constant<Dv>(0.0);
    return T{s, select(pos, Dv(x.d0 / two_s), zero), select(pos, Dv(x.d1 / two_s), zero)};
  } else {
    // ceres::Jet: at x = 0 its slope dx/(2√x) is 0/0 even for a constant x; use 0 as above.
    if (to_double(x) == 0.0) return T(0.0);
    using std::sqrt;
    return sqrt(x);
  }
}

// pow with a constant double exponent (only used on parameters, not in hot loops).
template <class T> T pow(const T& x, double e) {
  if constexpr (std::is_floating_point_v<T>) return std::pow(x, e);
  else if constexpr (is_lanes_v<T>) {
    Lanes r;
    for (int k = 0; k < kLanes; ++k) r.set(k, std::pow(x[k], e));
    return r;
  }
  else { using std::pow; return pow(x, T(e)); }
}

// tanh and log (Lanes: lane by lane; Jets by ADL).
template <class T> HMT_INLINE T tanh(const T& x) {
  if constexpr (std::is_floating_point_v<T>) return std::tanh(x);
  else if constexpr (is_lanes_v<T>) {
    Lanes r;
    for (int k = 0; k < kLanes; ++k) r.set(k, std::tanh(x[k]));
    return r;
  } else { using std::tanh; return tanh(x); }
}
template <class T> T log(const T& x) {
  if constexpr (std::is_floating_point_v<T>) return std::log(x);
  else if constexpr (is_lanes_v<T>) {
    Lanes r;
    for (int k = 0; k < kLanes; ++k) r.set(k, std::log(x[k]));
    return r;
  } else { using std::log; return log(x); }
}
template <class T> T atanh(const T& x) {
  const T one = constant<T>(1.0);
  return T(0.5 * num::log(T(T(one + x) / T(one - x))));
}

// Sign: -1, 0, +1 (derivative zero everywhere).
template <class T> HMT_INLINE T sgn(const T& x) {
  const T zero = constant<T>(0.0);
  return select(gt(x, zero), constant<T>(1.0), select(lt(x, zero), constant<T>(-1.0), zero));
}

template <class T> HMT_INLINE T max(const T& a, const T& b) { return select(lt(a, b), b, a); }
template <class T> HMT_INLINE T min(const T& a, const T& b) { return select(lt(a, b), a, b); }
template <class T> T clamp(const T& x, const T& lo, const T& hi) { return max(lo, min(x, hi)); }

// Finite test on values (NaN and inf are not).
template <class T> HMT_INLINE mask_t<T> isfinite(const T& x) {
  if constexpr (std::is_floating_point_v<T>) return std::isfinite(x);
  else if constexpr (is_lanes_v<T>) return LaneMask{(x.v - x.v) == 0.0};  // inf − inf and NaN are NaN
  else if constexpr (is_dual_v<T>) return isfinite(x.v);
  else { using std::isfinite; return isfinite(x); }
}

// ---- Dual<V>: value and two directional derivatives (of type deriv_t<V>) ----
template <class V> struct Dual {
  using Dv = deriv_t<V>;
  V v;
  Dv d0, d1;
  Dual() : v(constant<V>(0.0)), d0(constant<Dv>(0.0)), d1(constant<Dv>(0.0)) {}
  explicit Dual(const V& value) : v(value), d0(constant<Dv>(0.0)), d1(constant<Dv>(0.0)) {}
  Dual(const V& value, const Dv& a, const Dv& b) : v(value), d0(a), d1(b) {}
  static Dual variable(const V& value, int direction) {
    Dual r(value);
    (direction == 0 ? r.d0 : r.d1) = constant<Dv>(1.0);
    return r;
  }
};

template <class V> using dv_t = typename Dual<V>::Dv;
template <class V> HMT_INLINE Dual<V> operator-(const Dual<V>& a) { return {V(-a.v), dv_t<V>(-a.d0), dv_t<V>(-a.d1)}; }
template <class V> HMT_INLINE Dual<V> operator+(const Dual<V>& a, const Dual<V>& b) {
  return {V(a.v + b.v), dv_t<V>(a.d0 + b.d0), dv_t<V>(a.d1 + b.d1)};
}
template <class V> HMT_INLINE Dual<V> operator-(const Dual<V>& a, const Dual<V>& b) {
  return {V(a.v - b.v), dv_t<V>(a.d0 - b.d0), dv_t<V>(a.d1 - b.d1)};
}
template <class V> HMT_INLINE Dual<V> operator*(const Dual<V>& a, const Dual<V>& b) {
  const auto av = dpart(a.v), bv = dpart(b.v);
  return {V(a.v * b.v), dv_t<V>(a.d0 * bv + av * b.d0), dv_t<V>(a.d1 * bv + av * b.d1)};
}
template <class V> HMT_INLINE Dual<V> operator/(const Dual<V>& a, const Dual<V>& b) {
  const V inv = constant<V>(1.0) / b.v;
  const V q = a.v * inv;
  const auto qv = dpart(q), iv = dpart(inv);
  return {q, dv_t<V>((a.d0 - qv * b.d0) * iv), dv_t<V>((a.d1 - qv * b.d1) * iv)};
}
// Mixed with a non-dual scalar S (a parameter: double, Lanes or Jet).
template <class V, class S, class = std::enable_if_t<!is_dual_v<S>>>
HMT_INLINE Dual<V> operator+(const Dual<V>& a, const S& s) { return {V(a.v + s), a.d0, a.d1}; }
template <class V, class S, class = std::enable_if_t<!is_dual_v<S>>>
HMT_INLINE Dual<V> operator+(const S& s, const Dual<V>& a) { return {V(s + a.v), a.d0, a.d1}; }
template <class V, class S, class = std::enable_if_t<!is_dual_v<S>>>
HMT_INLINE Dual<V> operator-(const Dual<V>& a, const S& s) { return {V(a.v - s), a.d0, a.d1}; }
template <class V, class S, class = std::enable_if_t<!is_dual_v<S>>>
HMT_INLINE Dual<V> operator-(const S& s, const Dual<V>& a) { return {V(s - a.v), dv_t<V>(-a.d0), dv_t<V>(-a.d1)}; }
template <class V, class S, class = std::enable_if_t<!is_dual_v<S>>>
HMT_INLINE Dual<V> operator*(const Dual<V>& a, const S& s) {
  const auto sv = dpart(s);
  return {V(a.v * s), dv_t<V>(a.d0 * sv), dv_t<V>(a.d1 * sv)};
}
template <class V, class S, class = std::enable_if_t<!is_dual_v<S>>>
HMT_INLINE Dual<V> operator*(const S& s, const Dual<V>& a) {
  const auto sv = dpart(s);
  return {V(s * a.v), dv_t<V>(sv * a.d0), dv_t<V>(sv * a.d1)};
}
template <class V, class S, class = std::enable_if_t<!is_dual_v<S>>>
HMT_INLINE Dual<V> operator/(const Dual<V>& a, const S& s) {
  const S inv = constant<S>(1.0) / s;  // one division, three products
  const auto iv = dpart(inv);
  return {V(a.v * inv), dv_t<V>(a.d0 * iv), dv_t<V>(a.d1 * iv)};
}
template <class V, class S, class = std::enable_if_t<!is_dual_v<S>>>
HMT_INLINE Dual<V> operator/(const S& s, const Dual<V>& a) {
  const V q = s / a.v;
  const V f = -q / a.v;
  const auto fv = dpart(f);
  return {q, dv_t<V>(fv * a.d0), dv_t<V>(fv * a.d1)};
}

}  // namespace num
}  // namespace hmt

#pragma once
// TR-BDF2 (Bank et al. 1985; Hosea & Shampine 1996): a one-step, two-stage, second-order,
// L-stable implicit method for stiff ODEs — here the loop pressure (milliseconds) against
// the vehicle (seconds), and the tyre's slip law near standstill.
//   stage 1 (trapezoidal rule to t + γh):  y_γ = y_n + d·h·(f_n + f_γ)
//   stage 2 (BDF2 over y_n, y_γ, y_{n+1}):  y_{n+1} = a_1·y_γ − a_0·y_n + d·h·f_{n+1}
//   γ = 2 − √2,  d = γ/2 = (1 − γ)/(2 − γ),  a_1 = 1/(γ(2 − γ)),  a_0 = (1 − γ)²/(γ(2 − γ)).
// With this γ both stages have the same iteration matrix I − d·h·J: one Jacobian and one LU
// per step. The Jacobian is by forward differences on the value part (Newton needs it only
// approximately; the converged solution, and a Jet's derivatives after the polishing
// iteration, do not depend on it). Quadratures q' = g(t, y) — the energies — are integrated
// by the same two stages with g at the converged stage values, so that the energy audit
// measures the method's error and nothing else.
//
// A step whose Newton iteration does not converge is retried as two half steps, down to
// 2^-max_halvings of the step. Lanes (num.hpp) advance in lockstep: each lane keeps its own
// convergence, its own Jacobian, and takes half steps only where it failed itself, so that
// a lane's result equals its single run.
//
// System: static constexpr int kN, kQ; double scale(int i) const (the size of state i,
// for the convergence test); template <class V> void f(double t, const V* y, V* dy, V* dq) const,
// with dq null where only dy is wanted (the Jacobian and the Newton iterations).
#include <array>
#include <cmath>
#include <cstdint>
#include <type_traits>

#include "hmt/num.hpp"

namespace hmt {

struct IntegratorOptions {
  double step = 0.02;             // h [s]
  int max_newton = 10;            // iterations per stage before the step is halved; 2…100
  double newton_tolerance = 1e-8;   // Newton stops when every |Δy_i| ≤ tol·(scale_i + |y_i|); (0, 1e-3]
  int max_halvings = 12;          // a step may be split down to h/2^12; 0…30
  // Keep the iteration matrix from step to step while the step size is unchanged and Newton
  // contracts fast (a slow lane gets a new one at once). Jets always take a fresh one: their
  // derivative parts converge only as fast as the matrix is exact (one polishing iteration).
  bool reuse_jacobian = true;
  void validate() const;          // throws OptionError naming the field
};

struct IntegratorStats {
  std::int64_t steps = 0, rhs = 0, jacobians = 0, newton = 0, halvings = 0;
};

namespace detail {

template <class V> inline constexpr int lanes_of = num::is_lanes_v<V> ? kLanes : 1;

// The value part: the Jet's a, else the scalar itself (num::to_double(x, k): lane k of it).
template <class V> auto value_of(const V& x) {
  if constexpr (std::is_floating_point_v<V> || num::is_lanes_v<V>) return x;
  else return x.a;
}
// d added to lane k of x (to the value part of a Jet).
template <class V> void add_to_lane(V& x, int k, double d) {
  if constexpr (std::is_floating_point_v<V>) x += d;
  else if constexpr (num::is_lanes_v<V>) x.set(k, x[k] + d);
  else x.a += d;
}
template <class V> num::mask_t<V> lane_mask(const bool* b) {
  if constexpr (num::is_lanes_v<V>) {
    LaneMask m{};
    for (int k = 0; k < kLanes; ++k) m.m[k] = b[k] ? -1 : 0;
    return m;
  } else {
    return b[0];
  }
}

// LU with partial pivoting of a small dense matrix (row-major), in place.
template <int N> struct SmallLu {
  std::array<double, N * N> a{};
  std::array<int, N> perm{};
  std::array<double, N> inv_diag{};
  bool factor() {
    for (int i = 0; i < N; ++i) perm[i] = i;
    for (int k = 0; k < N; ++k) {
      int p = k;
      for (int i = k + 1; i < N; ++i)
        if (std::abs(a[i * N + k]) > std::abs(a[p * N + k])) p = i;
      if (!(std::abs(a[p * N + k]) > 0.0) || !std::isfinite(a[p * N + k])) return false;
      if (p != k) {
        for (int j = 0; j < N; ++j) std::swap(a[k * N + j], a[p * N + j]);
        std::swap(perm[k], perm[p]);
      }
      const double inv = 1.0 / a[k * N + k];
      for (int i = k + 1; i < N; ++i) {
        const double l = a[i * N + k] *= inv;
        if (l != 0.0)
          for (int j = k + 1; j < N; ++j) a[i * N + j] -= l * a[k * N + j];
      }
    }
    for (int i = 0; i < N; ++i) inv_diag[i] = 1.0 / a[i * N + i];
    return true;
  }
  // x = A⁻¹·b for any scalar whose arithmetic with doubles is defined.
  template <class T> void solve(const T* b, T* x) const {
    // Unrolled: N is small and fixed, and the triangular loops do not unroll by themselves.
#pragma GCC unroll 16
    for (int i = 0; i < N; ++i) {
      T s = b[perm[i]];
#pragma GCC unroll 16
      for (int j = 0; j < i; ++j) s = s - a[i * N + j] * x[j];
      x[i] = s;
    }
#pragma GCC unroll 16
    for (int i = N - 1; i >= 0; --i) {
      T s = x[i];
#pragma GCC unroll 16
      for (int j = i + 1; j < N; ++j) s = s - a[i * N + j] * x[j];
      x[i] = T(s * inv_diag[i]);
    }
  }
};

// The factors of kLanes matrices interleaved, so that the substitutions run on all lanes
// at once (each lane keeps its own row permutation, applied to the right-hand side).
template <int N> struct LaneLu {
  std::array<Lanes, N * N> a;
  std::array<Lanes, N> inv_diag;
  std::array<std::array<int, N>, kLanes> perm;
  void pack(const std::array<SmallLu<N>, kLanes>& lu) {
    for (int k = 0; k < kLanes; ++k) {
      for (int i = 0; i < N * N; ++i) a[i].set(k, lu[k].a[i]);
      for (int i = 0; i < N; ++i) inv_diag[i].set(k, lu[k].inv_diag[i]);
      perm[k] = lu[k].perm;
    }
  }
  void solve(const Lanes* b, Lanes* x) const {
    for (int i = 0; i < N; ++i)
      for (int k = 0; k < kLanes; ++k) x[i].set(k, b[perm[k][i]][k]);
#pragma GCC unroll 16
    for (int i = 0; i < N; ++i)
#pragma GCC unroll 16
      for (int j = 0; j < i; ++j) x[i] = x[i] - a[i * N + j] * x[j];
#pragma GCC unroll 16
    for (int i = N - 1; i >= 0; --i) {
      Lanes s = x[i];
#pragma GCC unroll 16
      for (int j = i + 1; j < N; ++j) s = s - a[i * N + j] * x[j];
      x[i] = s * inv_diag[i];
    }
  }
};

}  // namespace detail

template <class System, class V> class TrBdf2 {
 public:
  static constexpr int N = System::kN, Q = System::kQ;
  static constexpr int L = detail::lanes_of<V>;
  static constexpr double gamma = 2.0 - 1.41421356237309504880;
  static constexpr double d = gamma / 2.0;
  static constexpr double a1 = 1.0 / (gamma * (2.0 - gamma));
  static constexpr double a0 = (1.0 - gamma) * (1.0 - gamma) / (gamma * (2.0 - gamma));

  TrBdf2(const System& s, const IntegratorOptions& o) : sys_(s), opt_(o) {}

  // Advances (y, q) from t by h. Returns, per lane, whether the step succeeded (a lane that
  // failed even at the smallest half step keeps its state at t and reports false).
  std::array<bool, L> step(double t, double h, V* y, V* q) {
    std::array<bool, L> all{};
    all.fill(true);
    return step(t, h, y, q, all);
  }
  // Only the lanes in `active` advance; the others keep their state (and report true).
  std::array<bool, L> step(double t, double h, V* y, V* q, const std::array<bool, L>& active) {
    ++stats_.steps;
    return attempt(t, h, y, q, 0, active);
  }

  const IntegratorStats& stats() const { return stats_; }

 private:
  using Lu = detail::SmallLu<N>;
  using W = std::conditional_t<num::is_lanes_v<V>, Lanes, double>;  // the value part of V
  // The iteration matrices of the lanes, and for Lanes their interleaved copy.
  struct Matrices {
    struct None {};
    std::array<Lu, L> lu;
    std::conditional_t<num::is_lanes_v<V>, detail::LaneLu<N>, None> packed;
    void update() {
      if constexpr (num::is_lanes_v<V>) packed.pack(lu);
    }
    void solve(const V* r, V* x) const {
      if constexpr (num::is_lanes_v<V>) packed.solve(r, x);
      else lu[0].solve(r, x);
    }
  };

  void eval(double t, const V* y, V* f, V* g) {
    ++stats_.rhs;
    sys_.f(t, y, f, g);
  }

  // Iteration matrices I − d·h·J, one per lane, from forward differences about (t, y).
  std::array<bool, L> jacobian(double t, const V* y, const V* f0, double h, std::array<Lu, L>& lu) {
    ++stats_.jacobians;
    std::array<V, N> yp, fp;
    for (int j = 0; j < N; ++j) {
      for (int i = 0; i < N; ++i) yp[i] = y[i];
      std::array<double, L> delta{};
      for (int k = 0; k < L; ++k) {
        const double yj = num::to_double(y[j], k);
        delta[k] = 1e-7 * (std::abs(yj) + sys_.scale(j));
        detail::add_to_lane(yp[j], k, delta[k]);
      }
      eval(t, yp.data(), fp.data(), nullptr);
      for (int k = 0; k < L; ++k) {
        // The perturbation actually applied (round-off of y + δ).
        const double dj = num::to_double(yp[j], k) - num::to_double(y[j], k);
        for (int i = 0; i < N; ++i) {
          const double J = (num::to_double(fp[i], k) - num::to_double(f0[i], k)) / dj;
          lu[k].a[i * N + j] = (i == j ? 1.0 : 0.0) - d * h * J;
        }
      }
    }
    std::array<bool, L> ok{};
    for (int k = 0; k < L; ++k) ok[k] = lu[k].factor();
    return ok;
  }

  // Solves y = c + d·h·f(t, y) from the guess in y; per lane, converged[k]. A lane whose
  // iteration contracts slowly (the Jacobian from the start of the step is far from the one
  // at the solution, as across the leakage's sign change at Δp = 0) gets a new Jacobian at
  // its current iterate, at most max_refresh times per stage.
  void newton(double t, double h, const V* c, V* y, Matrices& mat, std::array<bool, L>& converged) {
    constexpr int max_refresh = 3;
    std::array<V, N> f, r, dy;
    std::array<bool, L> done{}, refresh{}, success{};
    bool polish_pass = false;
    std::array<double, L> last_norm{};
    std::array<int, L> refreshes{};
    for (int k = 0; k < L; ++k) done[k] = !converged[k];  // lanes not asked for stay as they are
    constexpr bool polish = !std::is_floating_point_v<V> && !num::is_lanes_v<V>;  // Jets
    int polishing = polish ? 1 : 0;
    const int max_it = opt_.max_newton * (1 + max_refresh) + (polish ? 1 : 0);
    for (int it = 0; it < max_it; ++it) {
      ++stats_.newton;
      eval(t, y, f.data(), nullptr);
      bool any_refresh = false;
      for (int k = 0; k < L; ++k) any_refresh = any_refresh || refresh[k];
      if (any_refresh) {
        std::array<Lu, L> fresh;
        const std::array<bool, L> factored = jacobian(t, y, f.data(), h, fresh);
        for (int k = 0; k < L; ++k)
          if (refresh[k] && factored[k]) mat.lu[k] = fresh[k];
        mat.update();
        refresh.fill(false);
      }
      for (int i = 0; i < N; ++i) r[i] = V(y[i] - c[i] - d * h * f[i]);
      mat.solve(r.data(), dy.data());
      // Scaled size of the update, max over the states; a non-finite value anywhere makes
      // `poison` NaN (inf·0 and NaN·0 are NaN).
      W m = num::constant<W>(0.0), poison = num::constant<W>(0.0);
      for (int i = 0; i < N; ++i) {
        const W di = detail::value_of(dy[i]), yi = detail::value_of(y[i]);
        m = num::max(m, W(num::abs(di) / W(opt_.newton_tolerance * W(sys_.scale(i) + num::abs(yi)))));
        poison = poison + W(di * 0.0) + W(yi * 0.0);
      }
      // Converged when the error left after this update is within the tolerance: the update
      // itself within it, or (Hairer & Wanner's test) η·|Δy| ≤ κ with η = θ/(1 − θ) from the
      // contraction θ of the last two updates — or, at the first iteration, the η the previous
      // stage ended with, while the kept matrix contracts as fast (a Jet's derivative parts
      // need the plain test: they converge only as fast as the matrix is exact).
      // κ = 0.1: the error left a tenth of the tolerance, so that the iteration's error stays
      // below the step's at the finest steps of the convergence study (order 2 down to 0.0025 s).
      constexpr double kappa = 0.1;
      std::array<bool, L> ok{};
      std::array<double, L> norm{};
      for (int k = 0; k < L; ++k) {
        const bool finite = std::isfinite(num::to_double(poison, k));
        norm[k] = num::to_double(m, k);
        double eta = eta_[k];
        if (it > 0 && last_norm[k] > 0.0) {
          const double theta = norm[k] / last_norm[k];
          eta = theta < 1.0 ? theta / (1.0 - theta) : 1e300;
        }
        const bool rate_test = !polish && eta < 1.0 && eta * norm[k] <= kappa;
        ok[k] = (norm[k] <= 1.0 || rate_test) && finite;
        if (ok[k] && it > 0 && !done[k]) eta_[k] = std::max(eta, 1e-3);  // (a lane done before is frozen)
        if (!finite) done[k] = true;  // a diverged lane stops (and is not converged)
      }
      std::array<bool, L> hold{};
      for (int k = 0; k < L; ++k) hold[k] = polish_pass ? !success[k] : done[k];
      const num::mask_t<V> frozen = detail::lane_mask<V>(hold.data());
      for (int i = 0; i < N; ++i) y[i] = num::select(frozen, y[i], V(y[i] - dy[i]));
      if (polish_pass) break;
      bool all_done = true;
      for (int k = 0; k < L; ++k) {
        if (done[k]) continue;
        if (ok[k]) {
          done[k] = true;
          success[k] = true;
          continue;
        }
        if (it > 0 && norm[k] > 0.25 * last_norm[k]) {
          if (refreshes[k] < max_refresh) {
            refresh[k] = true;
            ++refreshes[k];
          } else if (norm[k] > last_norm[k]) {
            done[k] = true;  // diverging with a fresh Jacobian: give up (half steps follow)
            continue;
          }
        }
        last_norm[k] = norm[k];
        all_done = false;
      }
      if (all_done) {
        if (polishing-- > 0) {
          polish_pass = true;  // one more iteration for the derivative parts
          continue;
        }
        break;
      }
    }
    converged = success;
  }

  std::array<bool, L> attempt(double t, double h, V* y, V* q, int depth, const std::array<bool, L>& active) {
    std::array<V, N> f0, f1, f2, c, y1, y2;
    std::array<V, Q> g0, g1, g2;
    // First same as last: a step that starts where the last full one ended (the same time and
    // state, bit for bit) takes that step's final evaluation.
    bool fsal = fsal_valid_ && depth == 0 && t == fsal_t_;
    for (int i = 0; i < N && fsal; ++i)
      for (int k = 0; k < L && fsal; ++k) fsal = num::to_double(y[i], k) == num::to_double(fsal_y_[i], k);
    if constexpr (!std::is_floating_point_v<V> && !num::is_lanes_v<V>) fsal = fsal && jet_equal(y, fsal_y_.data());
    if (fsal) {
      f0 = fsal_f_;
      g0 = fsal_g_;
    } else {
      eval(t, y, f0.data(), g0.data());
    }
    fsal_valid_ = false;
    constexpr bool is_jet = !std::is_floating_point_v<V> && !num::is_lanes_v<V>;
    // Steps of one size differ by round-off (t_{n+1} − t_n): the same size to 1e-9.
    const bool reuse = opt_.reuse_jacobian && !is_jet && depth == 0 && std::abs(h - saved_h_) <= 1e-9 * h;
    std::array<bool, L> ok = active;
    bool need = false;
    for (int k = 0; k < L; ++k) need = need || (active[k] && !(reuse && saved_[k]));
    // Every active lane keeps its matrix: the kept ones in place (no copy, no repacking of the
    // lanes' interleaved form); else a fresh set with the kept lanes copied in.
    Matrices local;
    Matrices& mat = need ? local : saved_mat_;
    if (need) {
      std::array<Lu, L>& lu = mat.lu;
      const std::array<bool, L> factored = jacobian(t, y, f0.data(), h, lu);
      for (int k = 0; k < L; ++k) {
        const bool kept = reuse && saved_[k];
        if (kept) lu[k] = saved_mat_.lu[k];
        ok[k] = ok[k] && (kept || factored[k]);  // a singular matrix: half steps
      }
      mat.update();
    }
    // Stage 1: trapezoidal rule to t + γh, from the explicit Euler guess.
    for (int i = 0; i < N; ++i) {
      c[i] = V(y[i] + d * h * f0[i]);
      y1[i] = V(y[i] + gamma * h * f0[i]);
    }
    std::array<bool, L> conv1 = ok;
    newton(t + gamma * h, h, c.data(), y1.data(), mat, conv1);
    eval(t + gamma * h, y1.data(), f1.data(), g1.data());
    // Stage 2: BDF2 to t + h, from the extrapolation of the stage-1 slope.
    for (int i = 0; i < N; ++i) {
      c[i] = V(a1 * y1[i] - a0 * y[i]);
      y2[i] = V(c[i] + d * h * f1[i]);
    }
    std::array<bool, L> conv2 = conv1;
    newton(t + h, h, c.data(), y2.data(), mat, conv2);
    if (depth == 0 && !is_jet && opt_.reuse_jacobian) {
      // Keep the matrix (refreshed in Newton where it was slow) of each lane that converged.
      if (!(std::abs(h - saved_h_) <= 1e-9 * h)) saved_.fill(false);
      saved_h_ = h;
      bool copied = false;
      for (int k = 0; k < L; ++k)
        if (active[k]) {
          saved_[k] = conv2[k];
          if (conv2[k] && &mat != &saved_mat_) {
            saved_mat_.lu[k] = mat.lu[k];
            copied = true;
          }
        }
      if (copied) saved_mat_.update();
    }
    eval(t + h, y2.data(), f2.data(), g2.data());

    std::array<bool, L> good{}, retry{};
    bool any_retry = false;
    for (int k = 0; k < L; ++k) {
      bool finite = true;
      for (int i = 0; i < N; ++i) finite = finite && std::isfinite(num::to_double(y2[i], k));
      for (int i = 0; i < Q; ++i) finite = finite && std::isfinite(num::to_double(g2[i], k));
      good[k] = ok[k] && conv2[k] && finite;
      retry[k] = active[k] && !good[k];
      any_retry = any_retry || retry[k];
    }
    std::array<V, Q> q_new;
    for (int i = 0; i < Q; ++i) {
      const V q1 = V(q[i] + d * h * V(g0[i] + g1[i]));
      q_new[i] = V(a1 * q1 - a0 * q[i] + d * h * g2[i]);
    }
    std::array<V, N> y_half;
    std::array<V, Q> q_half;
    std::array<bool, L> half_ok{};
    if (any_retry && depth < opt_.max_halvings) {
      ++stats_.halvings;
      for (int i = 0; i < N; ++i) y_half[i] = y[i];
      for (int i = 0; i < Q; ++i) q_half[i] = q[i];
      std::array<bool, L> r1 = attempt(t, 0.5 * h, y_half.data(), q_half.data(), depth + 1, retry);
      std::array<bool, L> r2 = attempt(t + 0.5 * h, 0.5 * h, y_half.data(), q_half.data(), depth + 1, r1);
      for (int k = 0; k < L; ++k) half_ok[k] = retry[k] && r1[k] && r2[k];
    }
    const num::mask_t<V> take_full = detail::lane_mask<V>(good.data());
    const num::mask_t<V> take_half = detail::lane_mask<V>(half_ok.data());
    for (int i = 0; i < N; ++i)
      y[i] = num::select(take_full, y2[i], any_retry ? num::select(take_half, y_half[i], y[i]) : y[i]);
    for (int i = 0; i < Q; ++i)
      q[i] = num::select(take_full, q_new[i], any_retry ? num::select(take_half, q_half[i], q[i]) : q[i]);
    std::array<bool, L> result{};
    for (int k = 0; k < L; ++k) result[k] = active[k] ? (good[k] || half_ok[k]) : true;
    if (depth == 0 && !any_retry) {
      bool all = true;
      for (int k = 0; k < L; ++k) all = all && (!active[k] || good[k]);
      if (all) {
        fsal_valid_ = true;
        fsal_t_ = t + h;
        fsal_y_ = y2;
        fsal_f_ = f2;
        fsal_g_ = g2;
      }
    }
    return result;
  }

  // A Jet's derivative parts too (the value parts compared above).
  static bool jet_equal(const V* a, const V* b) {
    if constexpr (!std::is_floating_point_v<V> && !num::is_lanes_v<V>) {
      for (int i = 0; i < N; ++i)
        if (!(a[i].a == b[i].a) || !(a[i].v == b[i].v)) return false;
    }
    return true;
  }
  bool fsal_valid_ = false;
  double fsal_t_ = 0.0;
  std::array<V, N> fsal_y_{}, fsal_f_{};
  std::array<V, Q> fsal_g_{};

  const System& sys_;
  IntegratorOptions opt_;
  IntegratorStats stats_;
  // Per lane, the Newton iteration's last rate estimate η = θ/(1 − θ) (θ the contraction of
  // successive updates), carried from stage to stage: the stopping test below.
  std::array<double, detail::lanes_of<V>> eta_ = [] {
    std::array<double, detail::lanes_of<V>> e{};
    e.fill(1.0);
    return e;
  }();
  Matrices saved_mat_{};  // the iteration matrices of the last full step, per lane (and packed)
  std::array<bool, L> saved_{};
  double saved_h_ = 0.0;
};

}  // namespace hmt

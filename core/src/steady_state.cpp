#include "hmt/steady_state.hpp"

#include <algorithm>
#include <cmath>

namespace hmt {

template OperatingPoint<double> solve_forward<double>(const Transmission<double>&, const double&, const double&,
                                                      const double&, Load, const double&, const SolverOptions&);
template OperatingPoint<double> solve_inverse<double>(const Transmission<double>&, const double&, const double&, Load,
                                                      const double&, const SolverOptions&);
template OperatingPoint<double> solve_inverse_from<double>(const Transmission<double>&, const double&, const double&, Load,
                                                           const double&, const double&, const double&, const SolverOptions&);
template void solve_inverse_points<double>(const Transmission<double>&, std::size_t, const double*, const double*, Load,
                                           const double*, OperatingPoint<double>*, const SolverOptions&);

namespace {
// A packet of fewer points than these is solved point by point: a packet of inverse solves
// costs about six scalar ones (benchmarks/optimise: a 5-point duty 7 % slower in lanes,
// 6 points even, 7-8 points 30-40 % faster), a packet of Newton solves alone (without the
// finish, whose lanes are all gain) about seven (6-point duties' gradients 2-9 % slower).
constexpr std::size_t kMinLanes = 6, kMinLanesNewton = 7;

// Points [j, j + m) of a column in the lanes, the last one repeated past m.
Lanes lanes_of(const double* a, std::size_t j, std::size_t m) {
  Lanes v;
  for (int l = 0; l < kLanes; ++l) v.set(l, a[j + std::min<std::size_t>(std::size_t(l), m - 1)]);
  return v;
}
// Lane l of a packet's result (a single point's is itself).
double lane(double v, std::size_t) { return v; }
double lane(const Lanes& v, std::size_t l) { return v[int(l)]; }
bool lane(bool b, std::size_t) { return b; }
bool lane(const num::mask_t<Lanes>& b, std::size_t l) { return b.m[l]; }

// f(omega_e, omega_o, target, j, m) for points [j, j + m): packet by packet in the lanes, and
// point by point (doubles, m = 1) where the last packet has fewer than min_lanes points.
template <class F>
void by_packets(std::size_t n, std::size_t min_lanes, const double* omega_e, const double* omega_o, const double* target, F&& f) {
  for (std::size_t j = 0; j < n; j += kLanes) {
    const std::size_t m = std::min<std::size_t>(kLanes, n - j);
    if (m < min_lanes) {
      for (std::size_t l = j; l < n; ++l) f(omega_e[l], omega_o[l], target[l], l, std::size_t(1));
      return;
    }
    f(lanes_of(omega_e, j, m), lanes_of(omega_o, j, m), lanes_of(target, j, m), j, m);
  }
}
}  // namespace

void solve_inverse_points_in_lanes(const Transmission<double>& t, std::size_t n, const double* omega_e, const double* omega_o,
                                   Load load, const double* target, OperatingPoint<double>* out, const SolverOptions& o) {
  o.validate();
  with_kernel(t, o, [&](const auto& k) {
    const auto solve = [&](const auto& w_e, const auto& w_o, const auto& tg, std::size_t j, std::size_t m) {
      const auto op = k.inverse(w_e, w_o, load, tg);
      for (std::size_t l = 0; l < m; ++l)
        for_each_field([l](const char*, double& to, const auto& v) { to = lane(v, l); }, out[j + l], op);
    };
    by_packets(n, kMinLanes, omega_e, omega_o, target, solve);
    return 0;
  });
}

bool solve_inverse_guesses(const Transmission<double>& t, std::size_t n, const double* omega_e, const double* omega_o,
                           Load load, const double* target, double* s, double* dp, const SolverOptions& o) {
  o.validate();
  return with_kernel(t, o, [&](const auto& k) {
    bool all = true;
    const auto solve = [&](const auto& w_e, const auto& w_o, const auto& tg, std::size_t j, std::size_t m) {
      const auto r = k.inverse_solution(w_e, w_o, load, tg);
      for (std::size_t l = 0; l < m; ++l) {
        s[j + l] = lane(r.x, l);
        dp[j + l] = lane(r.p, l);
        all = all && lane(r.converged, l) && std::isfinite(s[j + l]) && std::isfinite(dp[j + l]);
      }
    };
    by_packets(n, kMinLanesNewton, omega_e, omega_o, target, solve);
    return all;
  });
}

void SolverOptions::validate() const {
  require_option(max_iterations >= 1 && max_iterations <= 1000, "SolverOptions.max_iterations", max_iterations,
                 "must be 1 to 1000");
  require_option(tolerance > 0 && tolerance <= 1e-3, "SolverOptions.tolerance", tolerance, "must be in (0, 0.001]");
  require_in("SolverOptions.schedule_rounding", schedule_rounding, 0.0, 0.5);
  require_option(std::isfinite(sign_smoothing.omega) && sign_smoothing.omega >= 0, "SolverOptions.sign_smoothing.omega",
                 sign_smoothing.omega, "must be a finite width ≥ 0 [rad/s]");
  require_option(std::isfinite(sign_smoothing.dp) && sign_smoothing.dp >= 0, "SolverOptions.sign_smoothing.dp",
                 sign_smoothing.dp, "must be a finite width ≥ 0 [Pa]");
}

std::string status_text(int code) {
  if (code == status::ok) return "ok";
  static const std::pair<int, const char*> names[] = {
      {status::singular, "singular"},   {status::no_convergence, "no_convergence"},
      {status::dp_limit, "dp_limit"},   {status::speed_1, "speed_1"},
      {status::speed_2, "speed_2"},     {status::eps_range, "eps_range"},
      {status::engine_power, "engine_power"}};
  std::string s;
  for (const auto& [bit, name] : names)
    if (code & bit) s += (s.empty() ? "" : "+") + std::string(name);
  return s;
}

const char* regime_name(int regime) {
  switch (regime) {
    case int(Regime::NR): return "NR";
    case int(Regime::MR): return "MR";
    case int(Regime::VR): return "VR";
    default: return "none";
  }
}

}  // namespace hmt

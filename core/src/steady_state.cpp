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
}  // namespace

void solve_inverse_points_in_lanes(const Transmission<double>& t, std::size_t n, const double* omega_e, const double* omega_o,
                                   Load load, const double* target, OperatingPoint<double>* out, const SolverOptions& o) {
  o.validate();
  with_kernel(t, o, [&](const auto& k) {
    for (std::size_t j = 0; j < n; j += kLanes) {
      const std::size_t m = std::min<std::size_t>(kLanes, n - j);
      if (m < kMinLanes) {
        for (std::size_t l = j; l < n; ++l) out[l] = k.inverse(omega_e[l], omega_o[l], load, target[l]);
        break;
      }
      const OperatingPoint<Lanes> op = k.inverse(lanes_of(omega_e, j, m), lanes_of(omega_o, j, m), load, lanes_of(target, j, m));
      for (std::size_t l = 0; l < m; ++l)
        for_each_field([l](const char*, double& to, const Lanes& v) { to = v[int(l)]; }, out[j + l], op);
    }
    return 0;
  });
}

bool solve_inverse_guesses(const Transmission<double>& t, std::size_t n, const double* omega_e, const double* omega_o,
                           Load load, const double* target, double* s, double* dp, const SolverOptions& o) {
  o.validate();
  return with_kernel(t, o, [&](const auto& k) {
    bool all = true;
    for (std::size_t j = 0; j < n; j += kLanes) {
      const std::size_t m = std::min<std::size_t>(kLanes, n - j);
      if (m < kMinLanesNewton) {
        for (std::size_t l = j; l < n; ++l) {
          const detail::NewtonResult<double> r = k.inverse_solution(omega_e[l], omega_o[l], load, target[l]);
          s[l] = r.x;
          dp[l] = r.p;
          all = all && r.converged && std::isfinite(r.x) && std::isfinite(r.p);
        }
        break;
      }
      const detail::NewtonResult<Lanes> r =
          k.inverse_solution(lanes_of(omega_e, j, m), lanes_of(omega_o, j, m), load, lanes_of(target, j, m));
      for (std::size_t l = 0; l < m; ++l) {
        const int q = int(l);
        s[j + l] = r.x[q];
        dp[j + l] = r.p[q];
        all = all && r.converged.m[q] && std::isfinite(r.x[q]) && std::isfinite(r.p[q]);
      }
    }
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

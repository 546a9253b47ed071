#include "hmt/steady_state.hpp"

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

bool solve_inverse_guesses(const Transmission<double>& t, std::size_t n, const double* omega_e, const double* omega_o,
                           Load load, const double* target, double* s, double* dp, const SolverOptions& o) {
  o.validate();
  return with_kernel(t, o, [&](const auto& k) {
    bool all = true;
    for (std::size_t j = 0; j < n; ++j) {
      const detail::NewtonResult<double> r = k.inverse_solution(omega_e[j], omega_o[j], load, target[j]);
      s[j] = r.x;
      dp[j] = r.p;
      all = all && r.converged && std::isfinite(r.x) && std::isfinite(r.p);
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

// The output-coupled circuit of the thesis, built in code, solved forward on a batch of
// settings at 400 N·m of engine torque; every point is checked against the power balance P_in = P_out + P_loss.
#include <cmath>
#include <cstdio>

#include <hmt/batch.hpp>
#include <hmt/units.hpp>
#include <hmt/version.hpp>

int main() {
  using namespace hmt;
  Transmission<double> t;
  t.circuit = OutputCoupled<double>{1.0, 1.0, 1.0};  // k_p, k_mp, k_hm (thesis table 4.2)
  const Pourmovahed<double> losses{1e-9, 3e-3, 23.5e3, 53.7e-3, 53.6};
  t.unit_1 = {100 * units::cm3_per_rev, losses};
  t.unit_2 = {200 * units::cm3_per_rev, losses};
  t.fluid = {0.028, 870, 1.6e9};

  const int n = 64;
  ForwardBatch in;
  in.load = Load::engine_torque;
  in.omega_e = Eigen::ArrayXd::Constant(n, 2000 * units::rpm);
  in.eps_1 = Eigen::ArrayXd::LinSpaced(n, 0.05, 1.0);
  in.eps_2 = Eigen::ArrayXd::Ones(n);
  in.target = Eigen::ArrayXd::Constant(n, 400.0);  // engine torque [N·m]
  PointTable out;
  evaluate(t, in, out);

  int solved = 0;
  double worst = 0;
  for (int i = 0; i < n; ++i) {
    if (int(out.status[i]) & status::unsolved) continue;
    ++solved;
    worst = std::max(worst, std::abs(out.P_in[i] - out.P_out[i] - out.P_loss[i]) / std::abs(out.P_in[i]));
  }
  std::printf("hmtkit %s: %d of %d points solved, worst power balance residual %.1e\n", version, solved, n, worst);
  return solved > n / 2 && worst < 1e-9 ? 0 : 1;
}

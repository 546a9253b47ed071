// Reads a steady-state problem file, runs its sweep on the batch and prints the summary that
// `hmt steady` prints; fails when a solved point breaks the power balance.
#include <cmath>
#include <cstdio>
#include <exception>
#include <iostream>

#include <hmt/io/problem.hpp>
#include <hmt/io/steady_run.hpp>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: steady_check PROBLEM.toml\n");
    return 2;
  }
  try {
    const hmt::io::SteadyProblem p = hmt::io::load_steady_problem(argv[1]);
    const hmt::io::SteadyRun run = hmt::io::run_steady(p);
    std::cout << hmt::io::steady_summary(p, run);
    const hmt::PointTable& t = run.points;
    double worst = 0;
    for (Eigen::Index i = 0; i < t.P_in.size(); ++i)
      if (!(int(t.status[i]) & hmt::status::unsolved))
        worst = std::max(worst, std::abs(t.P_in[i] - t.P_out[i] - t.P_loss[i]) / std::max(std::abs(t.P_in[i]), 1.0));
    std::printf("worst power balance residual %.1e\n", worst);
    return worst < 1e-9 ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
}

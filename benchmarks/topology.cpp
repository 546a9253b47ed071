// benchmarks/topology: kinematics of a generic layout against the k-form, points per second.
//   1. the k-form (lossless_output_speed, unit_speeds) of the thesis output-coupled circuit;
//   2. the same circuit as a one-range topology: a direct solve of its linear system per
//      point (member_speeds), and the linear-fractional coefficients of the range computed
//      once (range_kinematics) and evaluated per point;
//   3. the range analysis of the shipped two-range layouts (limits, full-mechanical and shift
//      points) and their lossy statics per point.
//
//   topology [--points N] [--check]      --check: few points; non-zero exit unless the forms agree
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "hmt/io/topology_problem.hpp"
#include "hmt/steady_state.hpp"
#include "hmt/units.hpp"

using namespace hmt;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

}  // namespace

int main(int argc, char** argv) {
  std::size_t n = 1'000'000;
  bool check = false;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--points") && i + 1 < argc) n = std::stoul(argv[++i]);
    else if (!std::strcmp(argv[i], "--check")) check = true;
    else {
      std::fprintf(stderr, "usage: topology [--points N] [--check]\n");
      return 2;
    }
  }
  if (check) n = 2000;
  const double D_1 = 100 * units::cm3_per_rev, D_2 = 200 * units::cm3_per_rev, w_e = 2000 * units::rpm;
  const OutputCoupled<double> c{1.0, 1.0, 1.0};
  const Topology t = one_range_topology(c, D_1, D_2);
  t.validate();
  std::mt19937_64 g(3);
  std::uniform_real_distribution<double> e1(0.05, 1.0), e2(0.1, 1.0);
  std::vector<double> eps_1(n), eps_2(n);
  for (std::size_t i = 0; i < n; ++i) {
    eps_1[i] = e1(g);
    eps_2[i] = e2(g);
  }
  std::vector<double> ref(n), out(n);
  bool ok = true;
  std::printf("hmtkit topology benchmark: %zu operating points of the thesis output-coupled circuit\n\n", n);
  std::printf("%-52s %16s %10s\n", "kinematics (output, pump and motor speeds)", "points per s", "time × k-form");
  auto t0 = Clock::now();
  for (std::size_t i = 0; i < n; ++i) {
    const double a = eps_1[i] * D_1, b = eps_2[i] * D_2;
    const double w_o = lossless_output_speed(c, w_e, a, b);
    const UnitSpeeds<double> u = unit_speeds(c, w_e, w_o);
    ref[i] = w_o + 1e-30 * (u.omega_1 + u.omega_2);
  }
  const double t_k = seconds_since(t0);
  std::printf("%-52s %16.3g %10.2f\n", "k-form (closed form of the circuit)", n / t_k, 1.0);
  t0 = Clock::now();
  const std::size_t m = std::min<std::size_t>(n, check ? n : 200'000);  // the direct solve is slow: a subset
  for (std::size_t i = 0; i < m; ++i) {
    const std::vector<double> w = member_speeds(t, 0, w_e, eps_1[i], eps_2[i]);
    out[i] = w[std::size_t(t.output)] + 1e-30 * (w[std::size_t(t.pump.shaft)] + w[std::size_t(t.motor.shaft)]);
  }
  const double t_d = seconds_since(t0) * double(n) / double(m);
  std::printf("%-52s %16.3g %10.2f\n", "topology, direct solve per point", n / t_d, t_d / t_k);
  for (std::size_t i = 0; i < m; ++i)
    if (!(std::abs(out[i] - ref[i]) <= 1e-12 * std::abs(ref[i]))) ok = false;
  t0 = Clock::now();
  const RangeKinematics k = range_kinematics(t, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const double a = eps_1[i] * D_1, b = eps_2[i] * D_2;
    out[i] = k.ratio(t.output, a, b) * w_e + 1e-30 * (k.ratio(t.pump.shaft, a, b) + k.ratio(t.motor.shaft, a, b)) * w_e;
  }
  const double t_l = seconds_since(t0);
  std::printf("%-52s %16.3g %10.2f\n", "topology, linear-fractional coefficients per range", n / t_l, t_l / t_k);
  for (std::size_t i = 0; i < n; ++i)
    if (!(std::abs(out[i] - ref[i]) <= 1e-12 * std::abs(ref[i]))) ok = false;

  std::printf("\n%-40s %14s %22s\n", "shipped layout", "analysis ms", "lossy statics per s");
  for (const char* name : {"tractor_two_range_topology", "compound_two_range_topology"}) {
    const io::TopologyProblem p = io::load_topology_problem(std::string(HMT_PROBLEMS_DIR) + "/" + name + ".toml");
    t0 = Clock::now();
    const int reps = check ? 3 : 200;
    for (int r = 0; r < reps; ++r) (void)analyse_ranges(p.topology);
    const double ta = seconds_since(t0) / reps;
    const int pts = check ? 200 : 20000;
    t0 = Clock::now();
    double sum = 0;
    for (int i = 0; i < pts; ++i) {
      const Settings s = settings_at(p.topology, 2.0 * (i + 0.5) / pts);
      sum += range_statics_lossy(p.topology, i % int(p.topology.ranges.size()), p.omega_e, s.eps_1, s.eps_2, 500.0).loss;
    }
    const double ts = seconds_since(t0);
    std::printf("%-40s %14.3f %22.3g\n", name, 1e3 * ta, pts / ts);
    if (!std::isfinite(sum)) ok = false;
  }
  if (!ok) std::fprintf(stderr, "topology: the generic kinematics disagree with the k-form\n");
  return ok ? 0 : 1;
}

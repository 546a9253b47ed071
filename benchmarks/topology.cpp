// benchmarks/topology: kinematics of a generic layout against the k-form, points per second.
//   1. the k-form (lossless_output_speed, unit_speeds) of the thesis output-coupled circuit;
//   2. the same circuit as a one-range topology: a direct solve of its linear system per
//      point (member_speeds), and the linear-fractional coefficients of the range computed
//      once (range_kinematics) and evaluated per point;
//   3. the range analysis of the shipped two-range layouts (limits, full-mechanical and shift
//      points) and their lossy statics per point;
//   4. steady solves with unit and mesh losses (forward and inverse, Pourmovahed units, gear
//      efficiencies): today's kernel on the k-form against the kernel on the range circuit of
//      the same one-range layout (range_circuit.hpp), both one point at a time;
//   5. the four-range sweep of tractor_four_range_topology (range by the schedule and by best
//      efficiency) on 1 and 2 threads;
//   6. the MathWorks CVT_Design problem solved whole: the exhaustive search over its assembling
//      tooth counts, and over every multiple of 3 as the source's ga searched.
//
//   topology [--points N] [--check]      --check: few points; non-zero exit unless the forms agree
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "hmt/kernel.hpp"
#include "hmt/design/layout_design.hpp"
#include "hmt/io/design_problem.hpp"
#include "hmt/io/topology_problem.hpp"
#include "hmt/io/topology_steady.hpp"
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
  std::printf("hmtkit topology benchmark: %zu operating points of the thesis output-coupled circuit\n", n);
  std::printf("kernel: %s\n\n", hmt::kernel::describe().c_str());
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

  // 4. Lossy steady solves, one point at a time.
  {
    Transmission<double> tr;
    OutputCoupled<double> oc{1.0, 1.0, 1.0, {0.98, 0.985, 0.99}};
    tr.circuit = oc;
    const LossModel<double> loss = Pourmovahed<double>{4.26e-9, 0, 23.5e3, 53.7e-3, 53.6};
    tr.unit_1 = {D_1, loss};
    tr.unit_2 = {D_2, loss};
    tr.fluid = {0.0278, 870, 1.5e9};
    const RangeCircuit<double> rc = range_circuit(one_range_topology(oc, D_1, D_2), 0);
    const std::size_t np = check ? 200 : 100'000;
    std::vector<double> ref_o(np), got_o(np);
    std::printf("\n%-52s %16s %10s\n", "steady solves with unit and mesh losses", "points per s", "time × k-form");
    for (int inverse = 0; inverse < 2; ++inverse) {
      const auto run = [&](const auto& k, std::vector<double>& o) {
        const auto t1 = Clock::now();
        for (std::size_t i = 0; i < np; ++i) {
          const double e_1 = 0.15 + 0.85 * double(i % 997) / 997.0, e_2 = 0.4 + 0.6 * double(i % 101) / 101.0;
          if (!inverse) o[i] = k.forward(w_e, e_1, e_2, Load::output_torque, 900.0).omega_o;
          else o[i] = k.inverse(w_e, 0.05 * w_e + 0.9 * w_e * double(i % 991) / 991.0, Load::output_torque, 900.0).eps_1;
        }
        return seconds_since(t1);
      };
      const double tk = with_kernel(tr, SolverOptions{}, [&](const auto& k) { return run(k, ref_o); });
      const double tg = with_circuit_kernel(rc, tr.unit_1, tr.unit_2, tr.fluid, tr.limits, SolverOptions{}, [&](const auto& k) { return run(k, got_o); });
      std::printf("%-52s %16.3g %10.2f\n", inverse ? "inverse, k-form kernel" : "forward, k-form kernel", np / tk, 1.0);
      std::printf("%-52s %16.3g %10.2f\n", inverse ? "inverse, range circuit of the one-range layout" : "forward, range circuit of the one-range layout",
                  np / tg, tg / tk);
      for (std::size_t i = 0; i < np; ++i)
        if (std::isfinite(ref_o[i]) && !(std::abs(got_o[i] - ref_o[i]) <= 1e-9 * (std::abs(ref_o[i]) + 1.0))) ok = false;
    }
  }

  // 5. The four-range sweep.
  {
    io::SteadyProblem sp = io::load_steady_problem(std::string(HMT_PROBLEMS_DIR) + "/tractor_four_range_topology.toml");
    sp.sweep.points = check ? 200 : 200000;
    std::printf("\n%-52s %16s\n", "four-range sweep (tractor_four_range_topology)", "points per s");
    for (RangeChoice rc : {RangeChoice::schedule, RangeChoice::best_efficiency}) {
      sp.range_choice = rc;
      for (int th : {1, 2}) {
        BatchOptions o;
        o.threads = th;
        const auto t1 = Clock::now();
        const io::SteadyRun run = io::run_steady(sp, o);
        const double ts = seconds_since(t1);
        int solved = 0;
        for (Eigen::Index i = 0; i < run.points.status.size(); ++i) solved += !(int(run.points.status[i]) & status::unsolved);
        std::printf("%-52s %16.3g\n",
                    fmt::format("{}, {} thread{} ({} of {} solved)", rc == RangeChoice::schedule ? "schedule" : "best efficiency", th,
                                th > 1 ? "s" : "", solved, run.points.status.size()).c_str(),
                    sp.sweep.points / ts);
        if (solved < sp.sweep.points * 9 / 10) ok = false;
      }
    }
  }

  // 6. The MathWorks problem solved whole.
  if (!check) {
    io::DesignFile f = io::load_design_problem(std::string(HMT_PROBLEMS_DIR) + "/mathworks_cvt_design.toml");
    design::SolverSpec spec;
    spec.solver = design::SolverChoice::parse(f.solver.name);
    std::printf("\n%-40s %8s %12s %12s %10s %10s\n", "MathWorks CVT_Design, exhaustive", "threads", "combinations", "evaluations",
                "wall s", "objective");
    for (bool assembly : {true, false}) {
      design::LayoutDesignProblem p = *f.layout;
      p.require_assembly = assembly;
      for (int th : {1, 2}) {
        const design::LayoutSearchResult r = design::layout_search(p, spec, th);
        std::printf("%-40s %8d %12ld %12ld %10.2f %10.6f\n", assembly ? "assembling suns (odd multiples of 3)" : "every multiple of 3 (the source's set)",
                    th, r.combinations, r.evaluations, r.wall_s, r.best.objective);
        if (!(std::abs(r.best.x[0] - 1.4614) < 5e-4)) ok = false;
      }
    }
    std::printf("(the source's ga: population 50 for 5 variables, at most 100·5 generations; its published run\n"
                " reports the optimum 1.4614, suns 39, 51, 27, 27, not its evaluation count)\n");
  }
  if (!ok) std::fprintf(stderr, "topology: the generic kinematics disagree with the k-form\n");
  return ok ? 0 : 1;
}

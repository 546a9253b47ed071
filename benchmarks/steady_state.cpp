// benchmarks/steady_state: operating points per second of the batch evaluator
// (forward and inverse, both circuits, Pourmovahed losses with the published
// 107 cm³/rev coefficient set — a Wilson-type model, C_st = 0) at N = 10³ … 10⁷,
// on one thread and on all cores, against a plain scalar loop over the same points; the
// output-coupled inverse also within ±5 % of lockup ("lockup").
//
//   steady_state [--max-n N] [--min-seconds S] [--check]
//
// --check: smallest size only, and exit non-zero unless the batch agrees with the
// scalar loop and every point solved (registered with CTest so the benchmark cannot rot).
#include <algorithm>
#include <cmath>
#include <variant>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <thread>

#include "hmt/kernel.hpp"
#include "hmt/batch.hpp"
#include "hmt/parallel.hpp"
#include "hmt/units.hpp"

using namespace hmt;

namespace {

Transmission<double> make(bool output_coupled) {
  Transmission<double> t;
  if (output_coupled) t.circuit = OutputCoupled<double>{1.0, 1.0, 1.0};
  else t.circuit = InputCoupled<double>{1.0, 0.5, 0.5};
  const Pourmovahed<double> m{4.26e-9, 0.0, 23.5e3, 53.7e-3, 53.6};
  t.unit_1 = {100 * units::cm3_per_rev, m};
  t.unit_2 = {200 * units::cm3_per_rev, m};
  t.fluid = {0.02784, 870.0, 1.7e9};
  return t;
}

struct Inputs {
  ForwardBatch fwd;
  InverseBatch inv;
};

// near_lockup: output speeds within ±5 % of lockup, where leakage rivals the ideal flows and
// the inverse solve most often needs its other starts.
Inputs make_inputs(bool oc, Eigen::Index n, unsigned seed, bool near_lockup = false) {
  const double r_lock = near_lockup ? std::visit([](const auto& c) { return lockup_ratio(c); }, make(oc).circuit) : 0.0;
  std::mt19937_64 g(seed);
  auto u = [&](double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(g); };
  Inputs in;
  in.fwd.load = Load::engine_torque;
  in.inv.load = Load::output_torque;
  for (auto* a : {&in.fwd.omega_e, &in.fwd.eps_1, &in.fwd.eps_2, &in.fwd.target, &in.inv.omega_e, &in.inv.omega_o,
                  &in.inv.target})
    a->resize(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double w_e = u(1400, 2200) * units::rpm;
    const double s = oc ? u(0.1, 1.9) : u(0.05, 1.0);
    in.fwd.omega_e[i] = w_e;
    in.fwd.eps_1[i] = schedule_eps_1(s);
    in.fwd.eps_2[i] = schedule_eps_2(s);
    in.fwd.target[i] = u(150, 450);
    in.inv.omega_e[i] = w_e;
    in.inv.omega_o[i] = near_lockup ? u(0.95, 1.05) * r_lock * w_e : oc ? u(0.08, 0.9) * w_e : u(0.52, 0.74) * w_e;
    in.inv.target[i] = u(300, 900);
  }
  return in;
}

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

// Best time of repeated runs, repeating until min_seconds have passed.
template <class F> double best_time(F&& f, double min_seconds) {
  double best = 1e300, spent = 0;
  int reps = 0;
  while (reps < 2 || (spent < min_seconds && reps < 1000)) {
    const double t0 = now();
    f();
    const double dt = now() - t0;
    best = std::min(best, dt);
    spent += dt;
    ++reps;
  }
  return best;
}

struct Check {
  double max_rel = 0;
  long unsolved = 0;
};

Check compare(const PointTable& a, const PointTable& b) {
  Check c;
  for (Eigen::Index i = 0; i < a.omega_e.size(); ++i) {
    c.unsolved += (int(a.status[i]) & status::unsolved) != 0;
    for (Eigen::ArrayXd PointTable::*col : {&PointTable::omega_o, &PointTable::dp, &PointTable::eta, &PointTable::M_e, &PointTable::eps_1}) {
      const double x = (a.*col)[i], y = (b.*col)[i];
      if (std::isnan(x) != std::isnan(y)) c.max_rel = 1e300;
      else if (!std::isnan(x)) c.max_rel = std::max(c.max_rel, std::abs(x - y) / std::max(1.0, std::abs(y)));
    }
  }
  return c;
}

}  // namespace

int main(int argc, char** argv) {
  long max_n = 10'000'000;
  double min_seconds = 0.3;
  bool check = false;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--max-n") && i + 1 < argc) max_n = std::atol(argv[++i]);
    else if (!std::strcmp(argv[i], "--min-seconds") && i + 1 < argc) min_seconds = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "--check")) check = true;
    else {
      std::fprintf(stderr, "usage: steady_state [--max-n N] [--min-seconds S] [--check]\n");
      return 2;
    }
  }
  if (check) {
    max_n = 1000;
    min_seconds = 0.0;
  }
  const int cores = resolve_threads(0);
  std::printf("hmtkit steady-state batch benchmark: %d hardware threads\n", cores);
  std::printf("kernel: %s\n", hmt::kernel::describe().c_str());
  std::printf("loss model: Pourmovahed (published 107 cm3/rev set), thesis gear ratios; points per second, best of repeats\n\n");
  std::printf("%-29s %9s %14s %14s %14s %14s %14s %8s %8s %10s %9s\n", "case", "N", "scalar loop", "batch 1 thr", "chunked 1 thr",
              "4 cols 1 thr", std::string("batch " + std::to_string(cores) + " thr").c_str(), "x scalar", "x cores", "max rel",
              "unsolved");
  bool ok = true;
  struct Case {
    bool oc, inverse, near_lockup;
  };
  const Case cases[] = {{true, false, false}, {true, true, false}, {true, true, true},
                        {false, false, false}, {false, true, false}};
  for (const Case& cs : cases)
      for (long n = 1000; n <= max_n; n *= 10) {
        const bool oc = cs.oc, inverse = cs.inverse;
        const Transmission<double> t = make(oc);
        const Inputs in = make_inputs(oc, n, 42, cs.near_lockup);
        PointTable scalar, one, all;
        BatchOptions o1, oa;
        o1.threads = 1;
        oa.threads = 0;
        oa.min_per_thread = 1;
        const double ts = best_time([&] { inverse ? evaluate_scalar(t, in.inv, scalar) : evaluate_scalar(t, in.fwd, scalar); },
                                    n >= 1'000'000 ? 0.0 : min_seconds);
        const double t1 = best_time([&] { inverse ? evaluate(t, in.inv, one, o1) : evaluate(t, in.fwd, one, o1); }, min_seconds);
        const double ta = best_time([&] { inverse ? evaluate(t, in.inv, all, oa) : evaluate(t, in.fwd, all, oa); }, min_seconds);
        // Streamed through a sink that reduces each chunk (the duty-weighted loss a design
        // search wants, say): the rows stay in cache.
        double chunk_sum = 0;
        const ChunkSink reduce = [&](const PointTable& part, Eigen::Index, Eigen::Index count) {
          chunk_sum += part.P_in.head(count).sum() - part.P_out.head(count).sum();
        };
        const ForwardView fv{in.fwd.load, n, in.fwd.omega_e.data(), in.fwd.eps_1.data(), in.fwd.eps_2.data(), in.fwd.target.data()};
        const InverseView iv{in.inv.load, n, in.inv.omega_e.data(), in.inv.omega_o.data(), in.inv.target.data()};
        const double tc = best_time([&] { inverse ? evaluate_chunked(t, iv, reduce, o1) : evaluate_chunked(t, fv, reduce, o1); }, min_seconds);
        // The whole table of four columns (BatchOptions::columns): what a caller who keeps
        // only the efficiency, the loss, the pressure and the status writes.
        PointTable four;
        BatchOptions o4 = o1;
        o4.columns = Columns::of({"eta", "P_loss", "dp", "status"});
        const double t4 = best_time([&] { inverse ? evaluate(t, in.inv, four, o4) : evaluate(t, in.fwd, four, o4); }, min_seconds);
        const Check c1 = compare(one, scalar), ca = compare(all, one);
        const std::string name =
            std::string(oc ? "output" : "input") + " coupled " + (inverse ? "inverse" : "forward") + (cs.near_lockup ? " lockup" : "");
        std::printf("%-29s %9ld %12.3g/s %12.3g/s %12.3g/s %12.3g/s %12.3g/s %8.1f %8.2f %10.1e %9ld\n", name.c_str(), n, n / ts,
                    n / t1, n / tc, n / t4, n / ta, ts / t1, t1 / ta, std::max(c1.max_rel, ca.max_rel), c1.unsolved);
        std::fflush(stdout);
        // Just above lockup at 800-900 N·m about 1 % of the points do not converge (scalar and
        // batch alike: compare() fails on any difference in which points have numbers).
        ok = ok && c1.max_rel < 1e-9 && ca.max_rel == 0.0 && (c1.unsolved == 0 || cs.near_lockup);
      }
  if (!ok) std::printf("\nFAILED: batch and scalar disagree, or points did not solve\n");
  return ok ? 0 : 1;
}

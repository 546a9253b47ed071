// The search over a layout's integer variables, each combination's continuous ones by a
// solver: apart from the evaluator (layout_design.cpp), which the kernel modules carry and
// this does not (it runs the solvers).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>

#include <fmt/format.h>

#include "hmt/design/layout_design.hpp"
#include "hmt/parallel.hpp"
#include "process_share.hpp"
#include "wire.hpp"

namespace hmt::design {
namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}  // namespace

LayoutSearchResult layout_search(const LayoutDesignProblem& p, const SolverSpec& spec, int threads, int keep) {
  // Ipopt's linear solver (MUMPS) keeps global state, so its runs go one at a time in a
  // process: with more threads than one, and not already shared among MPI ranks, the lattice
  // is shared among as many processes (the result is that of one process, bit for bit).
  if (spec.solver.kind == SolverKind::ipopt && threads > 1 && !spec.share.shared() &&
      std::any_of(p.vars.begin(), p.vars.end(), [](const LayoutVariable& v) { return v.integer; })) {
    ProcessShare processes(threads);
    SolverSpec s = spec;
    s.share = processes.share();
    if (processes.worker()) {
      s.progress = nullptr;
      try {
        (void)layout_search(p, s, 1, keep);
      } catch (const std::exception& e) {
        processes.finish(std::string("worker process: ") + e.what());
      }
      processes.finish();
    }
    return layout_search(p, s, 1, keep);
  }
  const auto t0 = std::chrono::steady_clock::now();
  LayoutSearchResult res;
  std::vector<int> ints;
  std::vector<std::vector<double>> lattice;
  std::vector<double> base;
  for (std::size_t k = 0; k < p.vars.size(); ++k) {
    base.push_back(p.vars[k].var.start);
    if (!p.vars[k].integer) continue;
    ints.push_back(int(k));
    const LayoutVariable& v = p.vars[k];
    std::vector<double> values;
    for (long z = long(std::ceil(v.var.lower / v.step)) * v.step; z <= v.var.upper + 1e-9; z += v.step) values.push_back(double(z));
    lattice.push_back(values);
  }
  std::size_t total = 1;
  for (const auto& l : lattice) total *= std::max<std::size_t>(l.size(), 1);
  if (ints.empty()) total = 1;
  struct Outcome {
    bool ran = false;        // (an interrupted search leaves some not run)
    bool assembles = true;   // false: the layout check failed where the teeth passed
    LayoutCandidate c;
    int evaluations = 0;
  };
  std::vector<Outcome> out(total);
  SolverSpec inner = spec;
  inner.progress = nullptr;
  inner.share = {};  // each combination's run is whole in the process that has it
  const auto point = [&](std::size_t i) {
    std::vector<double> x = base;
    for (std::size_t j = 0; j < ints.size(); ++j) {
      x[std::size_t(ints[j])] = lattice[j][i % lattice[j].size()];
      i /= lattice[j].size();
    }
    return x;
  };
  // The lattice points whose planetaries assemble: every process screens them all (most fail
  // the tooth conditions), so that the runs can be shared out evenly. The whole check (the
  // layout built and validated) runs before each run.
  std::vector<std::array<int, 2>> teeth_var(p.base.planetaries.size(), {-1, -1});  // z_sun's, z_ring's variable
  for (std::size_t k = 0; k < p.vars.size(); ++k) {
    const LayoutVariable& lv = p.vars[k];
    if (lv.knob == LayoutKnob::z_sun) teeth_var[std::size_t(lv.element)][0] = int(k);
    if (lv.knob == LayoutKnob::z_ring) teeth_var[std::size_t(lv.element)][1] = int(k);
  }
  const auto teeth_assemble = [&](const std::vector<double>& x) {
    for (std::size_t k = 0; k < teeth_var.size(); ++k) {
      const TopoPlanetary& b = p.base.planetaries[k];
      TopoPlanetary q;
      q.planets = b.planets;
      q.double_planet = b.double_planet;
      q.z_sun = teeth_var[k][0] < 0 ? b.z_sun : int(std::lround(x[std::size_t(teeth_var[k][0])]));
      q.z_ring = teeth_var[k][1] < 0 ? b.z_ring : int(std::lround(x[std::size_t(teeth_var[k][1])]));
      if (q.tooth_fault() != TopoPlanetary::ToothFault::none) return false;
    }
    return true;
  };
  std::vector<std::uint8_t> assembles(total, 1);
  if (p.require_assembly)
    parallel_for(total, threads, 4096, [&](std::size_t b, std::size_t e) {
      for (std::size_t i = b; i < e; ++i) {
        if (!teeth_assemble(point(i))) assembles[i] = 0;
      }
    });
  std::vector<std::size_t> todo;
  for (std::size_t i = 0; i < total; ++i)
    if (assembles[i]) todo.push_back(i);
  res.skipped = long(total - todo.size());
  // Ipopt's linear solver (MUMPS) keeps global state: its runs go one at a time.
  if (spec.solver.kind == SolverKind::ipopt) threads = 1;
  // This process's share of the assembling points (all of them in one process): every
  // size-th, so that the costly regions of the lattice spread evenly too.
  const bool shared = spec.share.shared();
  const std::size_t first = shared ? std::size_t(spec.share.rank) : 0, step = shared ? std::size_t(spec.share.size) : 1;
  const std::size_t mine = todo.size() > first ? (todo.size() - first + step - 1) / step : 0;
  std::mutex progress_lock;
  std::atomic<std::size_t> done{0};
  parallel_for(
      mine, threads, 16,
      [&](std::size_t b, std::size_t e) {
        for (std::size_t k = b; k < e; ++k) {
          const std::size_t i = todo[first + k * step];
          const std::vector<double> x = point(i);
          Outcome& o = out[i];
          o.ran = true;
          if (p.require_assembly) try {
              check_assembly(p, x.data());
            } catch (const std::invalid_argument&) {
              o.assembles = false;
              continue;
            }
          const LayoutEvaluator ev(p, x);
          if (ev.n() == 0) {
            const Evaluation ee = ev.evaluate(nullptr, false);
            o.c = {x, ee.solved ? ee.objective : kNaN, ee.feasible() ? RunStatus::success : RunStatus::infeasible};
            o.evaluations = 1;
          } else {
            SolverSpec s = inner;
            s.start.clear();
            for (int q = 0; q < ev.n(); ++q) s.start.push_back(ev.variables().vars[std::size_t(q)].start);
            const RunResult r = optimise(ev, ev.variables(), s);
            o.c = {ev.all_values(r.x.data()), r.eval.solved ? r.eval.objective : kNaN, r.status};
            o.evaluations = r.evaluations;
          }
          const std::size_t d = ++done;
          if (spec.progress && d % 2000 == 0) {
            std::lock_guard<std::mutex> l(progress_lock);
            spec.progress(fmt::format("{} combinations evaluated{}", d, shared ? " by this process" : ""));
          }
        }
      },
      spec.cancel);
  if (shared) {
    // Every process's runs (what an interrupted one did not reach stays not run).
    wire::Writer w;
    for (std::size_t k = 0; k < mine; ++k) {
      const std::size_t i = todo[first + k * step];
      const Outcome& o = out[i];
      if (!o.ran) continue;
      w.put(std::uint64_t(i));
      w.put(std::uint8_t(o.assembles));
      if (!o.assembles) continue;
      w.put(o.c.x);
      w.put(o.c.objective);
      w.put(std::int32_t(o.c.status));
      w.put(std::int32_t(o.evaluations));
    }
    const std::vector<std::string> all = spec.share.allgather(w.out);
    for (std::size_t from = 0; from < all.size(); ++from) {
      if (from == std::size_t(spec.share.rank)) continue;
      wire::Reader r(all[from], "layout_search");
      while (!r.done()) {
        const std::uint64_t i = r.get<std::uint64_t>();
        if (i >= total || !assembles[std::size_t(i)])
          throw std::runtime_error("layout_search: a process sent a lattice point that does not assemble");
        Outcome& o = out[std::size_t(i)];
        o.ran = true;
        o.assembles = r.get<std::uint8_t>() != 0;
        if (!o.assembles) continue;
        o.c.x = r.get_vector();
        o.c.objective = r.get<double>();
        o.c.status = RunStatus(r.get<std::int32_t>());
        o.evaluations = r.get<std::int32_t>();
      }
    }
  }
  std::vector<std::size_t> order;
  for (std::size_t i = 0; i < total; ++i) {
    if (!out[i].ran) continue;
    if (!out[i].assembles) {
      ++res.skipped;
      continue;
    }
    ++res.combinations;
    res.evaluations += out[i].evaluations;
    const RunStatus s = out[i].c.status;
    if ((s == RunStatus::success || s == RunStatus::max_evaluations || s == RunStatus::solver_failure) && std::isfinite(out[i].c.objective))
      order.push_back(i);
  }
  // Best first; ties by lattice order (deterministic).
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return out[a].c.objective < out[b].c.objective; });
  for (std::size_t k = 0; k < order.size() && int(k) < keep; ++k) res.top.push_back(out[order[k]].c);
  if (!order.empty()) {
    res.best = out[order[0]].c;
    const LayoutEvaluator ev(p, res.best.x);
    SolverSpec s = inner;
    s.start.clear();
    std::vector<double> xf;
    for (std::size_t k = 0; k < p.vars.size(); ++k)
      if (!p.vars[k].integer) xf.push_back(res.best.x[k]);
    if (ev.n() > 0) {
      s.start = xf;
      res.run = optimise(ev, ev.variables(), s);
    } else {
      res.run.status = res.best.status;
      res.run.eval = ev.evaluate(nullptr, false);
    }
  } else {
    res.best.status = RunStatus::infeasible;
    res.run.status = RunStatus::infeasible;
  }
  std::string solver = ints.size() == p.vars.size() ? "no continuous variable" : "the continuous variables by " + spec.solver.name() + " from their starts";
  res.guarantee = ints.empty()
                      ? "no integer variables: one run of " + spec.solver.name()
                      : fmt::format("exhaustive over the {} {}combinations of the {} integer variables ({} lattice points, {} that "
                                    "cannot assemble skipped); {} for each: the best combination is global over the lattice as far as "
                                    "each inner optimum is global",
                                    res.combinations, p.require_assembly ? "assembling " : "", ints.size(), total, res.skipped, solver);
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}
}  // namespace hmt::design

#include "hmt/design/optimise.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <optional>
#include <random>
#include <stdexcept>

#include <IpIpoptApplication.hpp>
#include <IpTNLP.hpp>
#include <fmt/format.h>

#include "hmt/units.hpp"
#include <nlopt.hpp>

#include "hmt/options.hpp"
#include "wire.hpp"

namespace hmt::design {
namespace {

using Clock = std::chrono::steady_clock;

// Thrown inside this file to unwind to the nearest solver callback (or to optimise())
// once the evaluator has thrown or the run was cancelled; never leaves this file.
struct Stop {};

// Adds the time since `from` to `to` when it goes out of scope (an evaluation that throws too).
struct Timed {
  double& to;
  Clock::time_point from;
  ~Timed() { to += std::chrono::duration<double>(Clock::now() - from).count(); }
};

// The evaluator in z-space, counting calls and remembering the best feasible point. After
// the evaluator throws (or the run is cancelled) it is never called again: every further
// eval() throws Stop.
class Scaled {
 public:
  // The solvers see the evaluator's distinct constraints only (Evaluator::distinct_constraints).
  Scaled(const Evaluator& ev, const FreeVariables& s, const SolverSpec& spec)
      : ev_(ev), s_(s), spec_(spec), rows_(ev.distinct_constraints()), t0_(Clock::now()) {
    all_rows_ = rows_.size() == ev.constraints().size();
  }
  int n() const { return ev_.n(); }
  int m() const { return int(rows_.size()); }
  bool cheap() const { return ev_.cheap(); }
  std::vector<double> x_of(const double* z) const { return s_.from_unit(std::vector<double>(z, z + n())); }
  double range(int i) const { const Variable& v = s_.vars[std::size_t(i)]; return v.upper - v.lower; }
  bool stopped() const { return bool(error) || interrupted; }

  Evaluation eval(const double* z, bool derivatives) {
    if (stopped()) throw Stop{};
    if (spec_.cancel && spec_.cancel->load(std::memory_order_relaxed)) {
      interrupted = true;
      throw Stop{};
    }
    const std::vector<double> x = x_of(z);
    Evaluation e;
    const Timed timed{eval_s, Clock::now()};
    try {
      e = ev_.evaluate(x.data(), derivatives);
    } catch (...) {
      error = std::current_exception();
      error_message = fmt::format("the evaluator threw at evaluation {}{}{}: {}", counted + evaluations + gradient_evaluations + 1,
                                  in_start >= 0 ? fmt::format(" of start {}", in_start) : "",
                                  derivatives ? " (with gradients)" : "", message_of(error));
      throw Stop{};
    }
    ++(derivatives ? gradient_evaluations : evaluations);
    if (!all_rows_ && e.solved) keep_rows(e);
    if (derivatives && e.solved) {
      // d/dz = d/dx · (upper − lower)
      for (int i = 0; i < n(); ++i) e.d_objective[i] *= range(i);
      for (int j = 0; j < m(); ++j)
        for (int i = 0; i < n(); ++i) e.d_g[std::size_t(j) * n() + i] *= range(i);
    }
    if (e.feasible() && e.objective < best_f) {
      best_f = e.objective;
      best_z.assign(z, z + n());
    }
    if (spec_.progress && std::chrono::duration<double>(Clock::now() - last_).count() > 1.0 &&
        std::chrono::duration<double>(Clock::now() - t0_).count() > 1.0) {
      last_ = Clock::now();
      spec_.progress(fmt::format("{} evaluations, best feasible objective {}", evaluations + gradient_evaluations,
                                 std::isfinite(best_f) ? fmt::format("{:.6g}", best_f) : "none yet"));
    }
    return e;
  }

  // Inside a catch block of a solver callback: keep the exception unless it is our Stop
  // (whose cause is already stored).
  void capture() {
    try {
      throw;
    } catch (const Stop&) {
    } catch (...) {
      if (!error) {
        error = std::current_exception();
        error_message = "a solver callback threw: " + message_of(error);
      }
    }
  }

  static std::string message_of(const std::exception_ptr& p) {
    try {
      std::rethrow_exception(p);
    } catch (const std::exception& e) {
      return e.what();
    } catch (...) {
      return "an exception not derived from std::exception";
    }
  }

  int evaluations = 0, gradient_evaluations = 0;
  int counted = 0;     // calls before these counts began (for messages)
  int in_start = -1;   // the start a shared run counts from zero (for messages)
  double eval_s = 0;   // wall time inside the evaluator, this process's
  double best_f = std::numeric_limits<double>::infinity();
  std::vector<double> best_z;
  std::exception_ptr error;
  std::string error_message;
  bool interrupted = false;

 private:
  // e's constraints reduced to rows_ (in place: rows_ is increasing): g, value and bound one
  // entry per constraint, d_g n per constraint.
  void keep_rows(Evaluation& e) const {
    const auto keep = [&](std::vector<double>& a, std::size_t width) {
      if (a.empty()) return;
      for (std::size_t k = 0; k < rows_.size(); ++k)
        std::copy_n(a.begin() + std::ptrdiff_t(std::size_t(rows_[k]) * width), width, a.begin() + std::ptrdiff_t(k * width));
      a.resize(rows_.size() * width);
    };
    keep(e.g, 1);
    keep(e.value, 1);
    keep(e.bound, 1);
    keep(e.d_g, std::size_t(n()));
  }
  const Evaluator& ev_;
  const FreeVariables& s_;
  const SolverSpec& spec_;
  std::vector<int> rows_;
  bool all_rows_ = true;
  Clock::time_point t0_, last_ = Clock::now();
};

struct Attempt {
  std::vector<double> z;
  bool converged = false;
  bool max_evaluations = false;
  std::string message;
  int iterations = 0;
  std::vector<BackendStatus> backend;  // every solver call, in order
  bool second_order = false;           // Ipopt with the differenced Hessian
};

// ---------------- Ipopt ----------------
// Step of the Hessian's central differences in z ∈ [0, 1]: truncation ~h² (1e-8 of the
// curvature), round-off of the Jet gradients ~1e-15/h.
constexpr double kHessianStep = 1e-4;

class DesignNlp final : public Ipopt::TNLP {
 public:
  // hessian: the Lagrangian's Hessian by differences of the exact gradients (else Ipopt's L-BFGS).
  DesignNlp(Scaled& f, std::vector<double> z0, bool hessian) : f_(f), z0_(std::move(z0)), z_(z0_), hessian_(hessian) {}
  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_j, Ipopt::Index& nnz_h, IndexStyleEnum& s) override {
    n = f_.n();
    m = f_.m();
    nnz_j = n * m;
    nnz_h = hessian_ ? n * (n + 1) / 2 : 0;
    s = C_STYLE;
    return true;
  }
  // σ∇²f + Σ λ_j ∇²g_j, the lower triangle, by central differences of the Lagrangian's exact
  // gradient along each z_i (2n gradients; one-sided beside a point without a solution, and no
  // curvature along z_i when neither side has one: Ipopt's inertia correction copes).
  bool eval_h(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number obj_factor, Ipopt::Index m,
              const Ipopt::Number* lambda, bool, Ipopt::Index, Ipopt::Index* row, Ipopt::Index* col,
              Ipopt::Number* v) override {
    if (!v) {
      for (int i = 0, k = 0; i < n; ++i)
        for (int j = 0; j <= i; ++j, ++k) { row[k] = i; col[k] = j; }
      return true;
    }
    return guarded([&] {
      const std::size_t N = std::size_t(n);
      std::vector<double> z(x, x + n), H(N * N, 0.0), up(N), down(N), mid(N);
      const auto gradient = [&](std::vector<double>& out) {
        const Evaluation e = f_.eval(z.data(), true);
        if (!e.solved) return false;
        for (std::size_t i = 0; i < N; ++i) {
          out[i] = obj_factor * e.d_objective[i];
          for (int j = 0; j < m; ++j) out[i] += lambda[j] * e.d_g[std::size_t(j) * N + i];
        }
        return true;
      };
      bool have_mid = false, mid_ok = false;
      for (std::size_t i = 0; i < N; ++i) {
        z[i] = x[i] + kHessianStep;
        const bool u = gradient(up);
        z[i] = x[i] - kHessianStep;
        const bool d = gradient(down);
        z[i] = x[i];
        if (!(u && d) && !have_mid) {
          mid_ok = gradient(mid);
          have_mid = true;
        }
        for (std::size_t r = 0; r < N; ++r)
          H[r * N + i] = u && d      ? (up[r] - down[r]) / (2 * kHessianStep)
                         : u && mid_ok ? (up[r] - mid[r]) / kHessianStep
                         : d && mid_ok ? (mid[r] - down[r]) / kHessianStep
                                       : 0.0;
      }
      for (std::size_t i = 0, k = 0; i < N; ++i)
        for (std::size_t j = 0; j <= i; ++j, ++k) v[k] = 0.5 * (H[i * N + j] + H[j * N + i]);
      return true;
    });
  }
  bool get_bounds_info(Ipopt::Index n, Ipopt::Number* xl, Ipopt::Number* xu, Ipopt::Index m, Ipopt::Number* gl,
                       Ipopt::Number* gu) override {
    for (int i = 0; i < n; ++i) { xl[i] = 0.0; xu[i] = 1.0; }
    for (int j = 0; j < m; ++j) { gl[j] = -2e19; gu[j] = 0.0; }
    return true;
  }
  bool get_starting_point(Ipopt::Index n, bool, Ipopt::Number* x, bool, Ipopt::Number*, Ipopt::Number*, Ipopt::Index, bool,
                          Ipopt::Number*) override {
    std::copy(z0_.begin(), z0_.begin() + n, x);
    return true;
  }
  // Every callback that evaluates catches everything (exceptions never cross into Ipopt):
  // the cause is kept by Scaled and the callback fails; intermediate_callback then stops Ipopt.
  bool eval_f(Ipopt::Index, const Ipopt::Number* x, bool new_x, Ipopt::Number& v) override {
    return guarded([&] {
      if (!value_at(x, new_x)) return false;
      v = e_.objective;
      return true;
    });
  }
  bool eval_grad_f(Ipopt::Index n, const Ipopt::Number* x, bool new_x, Ipopt::Number* g) override {
    return guarded([&] {
      if (!gradient_at(x, new_x)) return false;
      std::copy(de_.d_objective.begin(), de_.d_objective.begin() + n, g);
      return true;
    });
  }
  bool eval_g(Ipopt::Index, const Ipopt::Number* x, bool new_x, Ipopt::Index m, Ipopt::Number* g) override {
    return guarded([&] {
      if (!value_at(x, new_x)) return false;
      std::copy(e_.g.begin(), e_.g.begin() + m, g);
      return true;
    });
  }
  bool eval_jac_g(Ipopt::Index n, const Ipopt::Number* x, bool new_x, Ipopt::Index m, Ipopt::Index, Ipopt::Index* row,
                  Ipopt::Index* col, Ipopt::Number* v) override {
    if (!v) {
      for (int j = 0, k = 0; j < m; ++j)
        for (int i = 0; i < n; ++i, ++k) { row[k] = j; col[k] = i; }
      return true;
    }
    return guarded([&] {
      if (!gradient_at(x, new_x)) return false;
      std::copy(de_.d_g.begin(), de_.d_g.end(), v);
      return true;
    });
  }
  bool intermediate_callback(Ipopt::AlgorithmMode, Ipopt::Index iter, Ipopt::Number, Ipopt::Number, Ipopt::Number,
                             Ipopt::Number, Ipopt::Number, Ipopt::Number, Ipopt::Number, Ipopt::Number, Ipopt::Index,
                             const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    iterations = iter;
    return !f_.stopped();  // false: User_Requested_Stop
  }
  void finalize_solution(Ipopt::SolverReturn, Ipopt::Index n, const Ipopt::Number* x, const Ipopt::Number*,
                         const Ipopt::Number*, Ipopt::Index, const Ipopt::Number*, const Ipopt::Number*, Ipopt::Number,
                         const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    if (x) z_.assign(x, x + n);
  }
  const std::vector<double>& z() const { return z_; }
  int iterations = 0;

 private:
  template <class F> bool guarded(F&& f) {
    if (f_.stopped()) return false;
    try {
      return f();
    } catch (...) {
      f_.capture();
      return false;
    }
  }
  bool same(const Ipopt::Number* x, const std::vector<double>& at) const {
    return !at.empty() && std::equal(at.begin(), at.end(), x);
  }
  bool value_at(const Ipopt::Number* x, bool) {
    if (!same(x, ex_)) {
      e_ = f_.eval(x, false);
      ex_.assign(x, x + f_.n());
    }
    return e_.solved;
  }
  bool gradient_at(const Ipopt::Number* x, bool) {
    if (!same(x, dx_)) {
      de_ = f_.eval(x, true);
      dx_.assign(x, x + f_.n());
    }
    return de_.solved;
  }
  Scaled& f_;
  std::vector<double> z0_, z_, ex_, dx_;
  Evaluation e_, de_;
  bool hessian_;
};

std::string ipopt_status_name(Ipopt::ApplicationReturnStatus st) {
  switch (st) {
    case Ipopt::Solve_Succeeded: return "Solve_Succeeded";
    case Ipopt::Solved_To_Acceptable_Level: return "Solved_To_Acceptable_Level";
    case Ipopt::Infeasible_Problem_Detected: return "Infeasible_Problem_Detected";
    case Ipopt::Search_Direction_Becomes_Too_Small: return "Search_Direction_Becomes_Too_Small";
    case Ipopt::Diverging_Iterates: return "Diverging_Iterates";
    case Ipopt::User_Requested_Stop: return "User_Requested_Stop";
    case Ipopt::Feasible_Point_Found: return "Feasible_Point_Found";
    case Ipopt::Maximum_Iterations_Exceeded: return "Maximum_Iterations_Exceeded";
    case Ipopt::Restoration_Failed: return "Restoration_Failed";
    case Ipopt::Error_In_Step_Computation: return "Error_In_Step_Computation";
    case Ipopt::Maximum_CpuTime_Exceeded: return "Maximum_CpuTime_Exceeded";
    case Ipopt::Not_Enough_Degrees_Of_Freedom: return "Not_Enough_Degrees_Of_Freedom";
    case Ipopt::Invalid_Problem_Definition: return "Invalid_Problem_Definition";
    case Ipopt::Invalid_Option: return "Invalid_Option";
    case Ipopt::Invalid_Number_Detected: return "Invalid_Number_Detected";
    case Ipopt::Unrecoverable_Exception: return "Unrecoverable_Exception";
    case Ipopt::NonIpopt_Exception_Thrown: return "NonIpopt_Exception_Thrown";
    case Ipopt::Insufficient_Memory: return "Insufficient_Memory";
    case Ipopt::Internal_Error: return "Internal_Error";
  }
  return fmt::format("Ipopt status {}", int(st));
}

// A new IpoptApplication a run. One kept a thread and reused saved the registration of Ipopt's
// few hundred options (7 % of a layout search's thousands of small runs), but a run then
// depended on the runs before it in the process: a layout lattice shared among two processes
// counted 88 more evaluations of 2.45 million than in one. (Ipopt runs one at a time in a
// process: MUMPS keeps global state.)
Ipopt::SmartPtr<Ipopt::IpoptApplication> ipopt_application() {
  Ipopt::SmartPtr<Ipopt::IpoptApplication> a = IpoptApplicationFactory();
  auto o = a->Options();
  o->SetIntegerValue("print_level", 0);
  o->SetStringValue("sb", "yes");
  // Monotone barrier from μ = 0.01 (Ipopt's default start is 0.1): the starts lie inside the
  // box, and on the shipped problems this takes 40 % less wall time than the adaptive rule
  // (docs/benchmarks/optimise-epyc-2core-stop18.txt at 6b9e496).
  o->SetStringValue("mu_strategy", "monotone");
  o->SetNumericValue("mu_init", 0.01);
  // MUMPS for a KKT system of a few hundred rows: its default workspace (ten times its
  // estimate) is allocated and faulted in at every factorisation, and its automatic ordering
  // costs more than AMD saves here: 25-30 % of the wall time on the shipped problems
  // (docs/benchmarks/optimise-epyc-2core-stop19.txt at 6b9e496). Ipopt enlarges the workspace itself
  // when MUMPS asks for more.
  o->SetIntegerValue("mumps_mem_percent", 10);
  o->SetIntegerValue("mumps_pivot_order", 0);
  // No iterative-refinement step where the first solve's residual already meets Ipopt's test
  // (it still refines where it does not): each MUMPS call, a solve included, ends by
  // computing the memory its save/restore feature would need (MUMPS 5.5 does so whatever the
  // caller asks), and on these KKT systems that and the extra solve were a sixth of the wall
  // time. Same optima, 15-23 % less wall time on every shipped problem
  // (docs/benchmarks/optimise-xeon-2core-stop21.txt at 6b9e496).
  o->SetIntegerValue("min_refinement_steps", 0);
  o->SetNumericValue("constr_viol_tol", 1e-8);
  o->SetNumericValue("acceptable_tol", 1e-6);
  if (a->Initialize() != Ipopt::Solve_Succeeded) return nullptr;
  return a;
}

// Ipopt with second derivatives by differences where the evaluator says gradients are cheap
// (Newton steps: a fraction of L-BFGS's iterations, and Ipopt's own work per iteration — MUMPS,
// its timers — outweighs a steady evaluation's microseconds); else its L-BFGS approximation.
// second_order = false: L-BFGS whatever the evaluator (named "ipopt:limited-memory").
Attempt run_ipopt(Scaled& f, const std::vector<double>& z0, const SolverSpec& spec, bool second_order = true) {
  const bool hessian = second_order && f.cheap() && f.n() <= kMaxFree;
  Ipopt::SmartPtr<DesignNlp> nlp = new DesignNlp(f, z0, hessian);
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = ipopt_application();
  Attempt a;
  if (!Ipopt::IsValid(app)) {
    a.message = "Ipopt did not initialise";
    a.z = z0;
    return a;
  }
  auto o = app->Options();
  o->SetStringValue("hessian_approximation", hessian ? "exact" : "limited-memory");
  o->SetNumericValue("tol", spec.tolerance);
  o->SetIntegerValue("max_iter", spec.max_evaluations > 0 ? spec.max_evaluations : 300);
  const Ipopt::ApplicationReturnStatus st = app->OptimizeTNLP(nlp);
  a.z = nlp->z();
  a.iterations = nlp->iterations;
  a.converged = !f.stopped() && (st == Ipopt::Solve_Succeeded || st == Ipopt::Solved_To_Acceptable_Level);
  a.max_evaluations = st == Ipopt::Maximum_Iterations_Exceeded;
  a.message = ipopt_status_name(st);
  a.backend.push_back({second_order ? "ipopt" : "ipopt:limited-memory", int(st), a.message});
  a.second_order = hessian;
  return a;
}

// ---------------- NLopt ----------------
bool takes_constraints(nlopt::algorithm a) {
  switch (a) {
    case nlopt::LN_COBYLA: case nlopt::LD_SLSQP: case nlopt::LD_MMA: case nlopt::LD_CCSAQ: case nlopt::GN_ISRES:
    case nlopt::GN_ORIG_DIRECT: case nlopt::GN_ORIG_DIRECT_L: case nlopt::AUGLAG: case nlopt::LN_AUGLAG:
    case nlopt::LD_AUGLAG: case nlopt::AUGLAG_EQ: case nlopt::LN_AUGLAG_EQ: case nlopt::LD_AUGLAG_EQ:
      return true;
    default: return false;
  }
}

struct NloptContext {
  Scaled* f;
  nlopt::opt* opt;  // to force a stop from a callback
  bool penalty;
  double penalty_weight;
  double fail_value;
  Evaluation last;  // of the last objective call, for the constraint call at the same point
  std::vector<double> last_z;
};

// NLopt callbacks: everything is caught here (exceptions never cross into NLopt's C code);
// the cause is kept by Scaled, NLopt is stopped at once with force_stop (which reaches the
// subsidiary optimiser of AUGLAG and MLSL), and nothing is evaluated again.
double nlopt_objective(unsigned n, const double* z, double* grad, void* data) {
  auto* c = static_cast<NloptContext*>(data);
  try {
    Evaluation e = c->f->eval(z, grad != nullptr);
    c->last = e;
    c->last_z.assign(z, z + n);
    if (!e.solved) {
      if (grad) std::fill(grad, grad + n, 0.0);
      return c->fail_value;
    }
    double v = e.objective;
    if (grad) std::copy(e.d_objective.begin(), e.d_objective.end(), grad);
    if (c->penalty)
      for (std::size_t j = 0; j < e.g.size(); ++j)
        if (e.g[j] > 0) {
          v += c->penalty_weight * e.g[j] * e.g[j];
          if (grad)
            for (unsigned i = 0; i < n; ++i) grad[i] += 2 * c->penalty_weight * e.g[j] * e.d_g[j * n + i];
        }
    return v;
  } catch (...) {
    c->f->capture();
    c->opt->force_stop();
    if (grad) std::fill(grad, grad + n, 0.0);
    return HUGE_VAL;
  }
}

void nlopt_constraints(unsigned m, double* result, unsigned n, const double* z, double* grad, void* data) {
  auto* c = static_cast<NloptContext*>(data);
  try {
    const bool same = c->last_z.size() == n && std::equal(c->last_z.begin(), c->last_z.end(), z) &&
                      (!grad || !c->last.d_g.empty() || !c->last.solved);
    const Evaluation e = same ? c->last : c->f->eval(z, grad != nullptr);
    for (unsigned j = 0; j < m; ++j) {
      result[j] = e.solved ? e.g[j] : 1.0;
      if (grad)
        for (unsigned i = 0; i < n; ++i) grad[j * n + i] = e.solved ? e.d_g[j * n + i] : 0.0;
    }
  } catch (...) {
    c->f->capture();
    c->opt->force_stop();
    std::fill(result, result + m, 1.0);
    if (grad) std::fill(grad, grad + std::size_t(m) * n, 0.0);
  }
}

nlopt::algorithm algorithm_named(const std::string& name) {
  const int a = nlopt_algorithm_from_string(name.c_str());
  if (a < 0)
    throw OptionError("solver = " + quote_value("nlopt:" + name) + ": not an NLopt algorithm (e.g. GN_ISRES, LN_COBYLA, LD_SLSQP)");
  return nlopt::algorithm(a);
}

bool is_global(const std::string& name) { return name.size() > 1 && name[0] == 'G'; }
bool uses_gradient(const std::string& name) { return name.size() > 1 && name[1] == 'D'; }

Attempt run_nlopt_one(Scaled& f, const std::string& name, const std::vector<double>& z0, const SolverSpec& spec,
                      double f_scale, int budget) {
  const unsigned n = unsigned(f.n()), m = unsigned(f.m());
  const nlopt::algorithm alg = algorithm_named(name);
  const bool global = is_global(name), constraints = takes_constraints(alg);
  nlopt::opt inner;
  nlopt::opt opt;
  NloptContext ctx{&f, &opt, !constraints && global, 1e3 * std::max(1.0, f_scale), 1e3 * std::max(1.0, f_scale) + 1e6, {}, {}};
  if (!constraints && !global) {
    // A local algorithm without constraints runs inside the augmented Lagrangian.
    opt = nlopt::opt(uses_gradient(name) ? nlopt::LD_AUGLAG : nlopt::LN_AUGLAG, n);
    inner = nlopt::opt(alg, n);
    inner.set_xtol_rel(spec.tolerance);
    inner.set_ftol_rel(spec.tolerance);
    opt.set_local_optimizer(inner);
  } else {
    opt = nlopt::opt(alg, n);
  }
  if (name.find("MLSL") != std::string::npos) {
    nlopt::opt local(uses_gradient(name) ? nlopt::LD_LBFGS : nlopt::LN_BOBYQA, n);
    local.set_xtol_rel(1e-6);
    opt.set_local_optimizer(local);
  }
  opt.set_lower_bounds(std::vector<double>(n, 0.0));
  opt.set_upper_bounds(std::vector<double>(n, 1.0));
  opt.set_min_objective(nlopt_objective, &ctx);
  if (constraints || !global) opt.add_inequality_mconstraint(nlopt_constraints, &ctx, std::vector<double>(m, 1e-9));
  opt.set_maxeval(budget);
  if (!global) {
    opt.set_xtol_rel(spec.tolerance);
    opt.set_ftol_rel(spec.tolerance);
  }
  Attempt a;
  std::vector<double> z = z0;
  double fv = 0;
  try {
    opt.optimize(z, fv);
  } catch (const std::exception&) {
    // NLopt throws for its failure codes (roundoff_limited, forced_stop, …): the code is kept below.
  }
  const nlopt::result r = opt.last_optimize_result();
  const char* word = nlopt_result_to_string(nlopt_result(r));
  a.z = z;
  a.converged = !f.stopped() && (r == nlopt::SUCCESS || r == nlopt::STOPVAL_REACHED || r == nlopt::FTOL_REACHED ||
                                 r == nlopt::XTOL_REACHED || r == nlopt::ROUNDOFF_LIMITED);
  a.max_evaluations = r == nlopt::MAXEVAL_REACHED || r == nlopt::MAXTIME_REACHED;
  a.message = fmt::format("{}: {}", name, word ? word : "?");
  a.backend.push_back({"nlopt:" + name, int(r), fmt::format("NLOPT_{}", word ? word : "?")});
  return a;
}

// A start at which the design cannot carry its duty (no steady solution at some point) gives
// a gradient-based solver nothing to start from (Ipopt stops at once with
// Invalid_Number_Detected): such a start is pulled halfway toward the problem's own start,
// up to six times, and kept as it is if none of those solves. Deterministic: the same
// points for any process.
std::vector<double> solvable_start(Scaled& f, const std::vector<double>& home, const std::vector<double>& z) {
  if (f.eval(z.data(), false).solved) return z;
  std::vector<double> y(z.size());
  double t = 1.0;
  for (int halving = 0; halving < 6; ++halving) {
    t *= 0.5;
    for (std::size_t i = 0; i < z.size(); ++i) y[i] = home[i] + t * (z[i] - home[i]);
    if (f.eval(y.data(), false).solved) return y;
  }
  return z;
}

// COBYLA from z, restarted from its own result while that still improves: a
// derivative-free polish that also settles on kinks (an optimum where a duty point sits
// exactly at lockup is one with constant-efficiency units).
Attempt polish(Scaled& f, const std::vector<double>& z, const SolverSpec& spec_in, double f_scale) {
  // COBYLA's linear models creep along flat valleys: stop it at 1e-7 relative (a tighter
  // tolerance spends thousands of evaluations for the 7th digit).
  SolverSpec spec = spec_in;
  spec.tolerance = std::max(spec.tolerance, 1e-7);
  Attempt a = run_nlopt_one(f, "LN_COBYLA", z, spec, f_scale, 4000);
  for (int k = 0; k < 3 && !f.stopped(); ++k) {
    const Evaluation before = f.eval(a.z.data(), false);
    Attempt b = run_nlopt_one(f, "LN_COBYLA", a.z, spec, f_scale, 4000);
    a.backend.insert(a.backend.end(), b.backend.begin(), b.backend.end());
    const Evaluation after = f.eval(b.z.data(), false);
    const bool improved = after.feasible() &&
                          (!before.solved || after.objective < before.objective - 1e-9 * std::max(1.0, std::abs(before.objective)));
    if (!improved) break;
    b.backend = a.backend;
    a = b;
  }
  return a;
}

}  // namespace

ExactOptimum exact_optimum(const DesignProblem& p, const RunResult& smoothed, const SolverSpec& spec) {
  ExactOptimum out = exact_optimum_from(p, smoothed.x, spec, p.objective, std::nullopt);
  out.smoothed_objective = smoothed.eval.objective;
  return out;
}

ExactOptimum exact_optimum_from(const DesignProblem& p, const std::vector<double>& start, const SolverSpec& spec,
                                Objective objective, std::optional<double> max_size_cm3) {
  const DutyEvaluator exact(p, objective, max_size_cm3, false);
  ExactOptimum out;
  out.x = start;
  out.smoothed_objective = std::numeric_limits<double>::quiet_NaN();
  out.eval = exact.evaluate(out.x.data(), false);
  out.start_exact_objective = out.eval.solved ? out.eval.objective : std::numeric_limits<double>::quiet_NaN();
  if (out.x.size() != std::size_t(p.space.n_free()) || !out.eval.solved) return out;
  SolverSpec s = spec;
  s.starts = 1;
  s.progress = nullptr;
  s.tolerance = std::min(spec.tolerance, 1e-10);
  // SLSQP first (gradients), then COBYLA from the best so far: where the exact model has a
  // kink near the optimum SLSQP may stop, and COBYLA does not need the gradient there.
  for (const char* algorithm : {"nlopt:LD_SLSQP", "nlopt:LN_COBYLA"}) {
    s.solver = SolverChoice::parse(algorithm);
    s.start = out.x;
    const RunResult r = optimise(exact, p.space, s);
    if (out.polish_status != RunStatus::success) out.polish_status = r.status;
    const bool feasible = r.eval.feasible();
    const bool now_feasible = out.eval.feasible();
    if (feasible && (!now_feasible || r.eval.objective < out.eval.objective)) {
      out.x = r.x;
      out.eval = r.eval;
      out.moved = true;
    }
  }
  const std::vector<OperatingPoint<double>> pts = exact.points(out.x.data());
  const double w_kink = design_solver_options().sign_smoothing.omega;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const OperatingPoint<double>& op = pts[i];
    if (std::abs(op.omega_1) < w_kink) out.kinks.push_back(fmt::format("point {}: unit 1 within {:.0f} rpm of rest (lockup)", i, w_kink / units::rpm));
    if (std::abs(op.omega_2) < w_kink) out.kinks.push_back(fmt::format("point {}: unit 2 within {:.0f} rpm of rest", i, w_kink / units::rpm));
    if (std::abs(std::abs(op.s) - 1.0) < 0.01) out.kinks.push_back(fmt::format("point {}: at the control law's corner (|s| = {:.4f})", i, std::abs(op.s)));
  }
  return out;
}

std::vector<ConstraintResult> constraint_report(const Evaluator& ev, const Evaluation& e) {
  std::vector<ConstraintResult> out;
  const auto& info = ev.constraints();
  for (std::size_t j = 0; j < info.size() && e.solved; ++j)
    out.push_back({info[j].name, info[j].unit, e.value[j], e.bound[j], info[j].upper, std::abs(e.g[j]) <= kActiveTolerance,
                   e.g[j]});
  return out;
}

namespace {
constexpr EnumNames<RunStatus> kRunStatusNames[] = {
    {RunStatus::success, "success"},
    {RunStatus::infeasible, "infeasible"},
    {RunStatus::max_evaluations, "max_evaluations"},
    {RunStatus::solver_failure, "solver_failure"},
    {RunStatus::evaluation_error, "evaluation_error"},
    {RunStatus::interrupted, "interrupted"}};

// The status of one attempt at its end point.
RunStatus status_of(const Attempt& a, const Evaluation& e) {
  if (!e.feasible()) return RunStatus::infeasible;
  if (a.converged) return RunStatus::success;
  return a.max_evaluations ? RunStatus::max_evaluations : RunStatus::solver_failure;
}
}  // namespace

const char* to_string(RunStatus s) { return enum_name(s, kRunStatusNames); }

SolverChoice SolverChoice::parse(std::string_view name) {
  if (name == "ipopt") return {SolverKind::ipopt, ""};
  if (name == "nlopt") return {SolverKind::nlopt, ""};
  if (name.substr(0, 6) == "nlopt:") {
    SolverChoice c{SolverKind::nlopt_algorithm, std::string(name.substr(6))};
    (void)algorithm_named(c.algorithm);
    return c;
  }
  throw OptionError("solver = " + quote_value(name) + ": one of \"ipopt\", \"nlopt\", \"nlopt:ALGORITHM\"");
}

std::string SolverChoice::name() const {
  switch (kind) {
    case SolverKind::ipopt: return "ipopt";
    case SolverKind::nlopt: return "nlopt";
    case SolverKind::nlopt_algorithm: return "nlopt:" + algorithm;
  }
  return "?";
}

void SolverSpec::validate() const {
  if (solver.kind == SolverKind::nlopt_algorithm) (void)algorithm_named(solver.algorithm);
  require_option(starts >= 1 && starts <= 1000, "SolverSpec.starts", starts, "must be 1 to 1000");
  require_option(max_evaluations >= 0 && max_evaluations <= 100'000'000, "SolverSpec.max_evaluations", max_evaluations,
                 "must be 0 (the solver's default) to 100000000");
  require_option(tolerance > 0 && tolerance <= 1e-2, "SolverSpec.tolerance", tolerance, "must be in (0, 0.01]");
}

namespace {

// What one start found, all that the merge of the starts needs.
struct StartOutcome {
  StartResult sr;
  Attempt a;
  bool solved = false;
  double objective = 0, violation = std::numeric_limits<double>::infinity();
  int evaluations = 0, gradient_evaluations = 0;
  int counted = 0;     // calls before these counts began (for messages)
  int in_start = -1;   // the start a shared run counts from zero (for messages)
  double best_f = std::numeric_limits<double>::infinity();  // the start's best feasible point
  std::vector<double> best_z;
  int stop = 0;              // 1: the evaluator threw, 2: interrupted
  std::exception_ptr error;  // this process's own (another's arrives as its message)
  std::string error_message;
};

void write(wire::Writer& w, const StartOutcome& o) {
  w.put(std::int32_t(o.sr.start));
  w.put(std::int32_t(o.sr.status));
  w.put(o.sr.message);
  w.put(std::uint64_t(o.sr.backend.size()));
  for (const BackendStatus& b : o.sr.backend) {
    w.put(b.solver);
    w.put(std::int32_t(b.code));
    w.put(b.name);
  }
  w.put(o.sr.x);
  w.put(o.sr.objective);
  w.put(o.sr.max_violation);
  w.put(o.a.z);
  w.put(std::uint8_t(o.a.converged));
  w.put(std::uint8_t(o.a.max_evaluations));
  w.put(o.a.message);
  w.put(std::int32_t(o.a.iterations));
  w.put(std::uint8_t(o.solved));
  w.put(o.objective);
  w.put(o.violation);
  w.put(std::int32_t(o.evaluations));
  w.put(std::int32_t(o.gradient_evaluations));
  w.put(o.best_f);
  w.put(o.best_z);
  w.put(std::int32_t(o.stop));
  w.put(o.error_message);
}

StartOutcome read(wire::Reader& r) {
  StartOutcome o;
  o.sr.start = r.get<std::int32_t>();
  o.sr.status = RunStatus(r.get<std::int32_t>());
  o.sr.message = r.get_string();
  const std::uint64_t nb = r.get<std::uint64_t>();
  for (std::uint64_t i = 0; i < nb; ++i) {
    BackendStatus b;
    b.solver = r.get_string();
    b.code = r.get<std::int32_t>();
    b.name = r.get_string();
    o.sr.backend.push_back(b);
  }
  o.sr.x = r.get_vector();
  o.sr.objective = r.get<double>();
  o.sr.max_violation = r.get<double>();
  o.a.z = r.get_vector();
  o.a.converged = r.get<std::uint8_t>() != 0;
  o.a.max_evaluations = r.get<std::uint8_t>() != 0;
  o.a.message = r.get_string();
  o.a.iterations = r.get<std::int32_t>();
  o.a.backend = o.sr.backend;
  o.solved = r.get<std::uint8_t>() != 0;
  o.objective = r.get<double>();
  o.violation = r.get<double>();
  o.evaluations = r.get<std::int32_t>();
  o.gradient_evaluations = r.get<std::int32_t>();
  o.best_f = r.get<double>();
  o.best_z = r.get_vector();
  o.stop = r.get<std::int32_t>();
  o.error_message = r.get_string();
  return o;
}

// Runs this process's share of pieces 0..n−1 (all of them in one process) and returns every
// piece's outcome in order, up to the first stopped one: a process stops at its first stopped
// piece, and pieces after the first stopped one are dropped, as one process would not have run them.
template <class Run> std::vector<StartOutcome> run_starts(std::size_t n, const WorkShare& share, Run&& run) {
  const bool shared = share.shared();
  const std::size_t first = shared ? std::size_t(share.rank) : 0, step = shared ? std::size_t(share.size) : 1;
  wire::Writer w;
  std::vector<StartOutcome> mine;
  for (std::size_t k = first; k < n; k += step) {
    mine.push_back(run(k));
    if (shared) write(w, mine.back());
    if (mine.back().stop) break;
  }
  std::vector<std::optional<StartOutcome>> by_start(n);
  if (shared)
    for (const std::string& bytes : share.allgather(w.out)) {
      wire::Reader r(bytes, "optimise");
      while (!r.done()) {
        StartOutcome o = read(r);
        if (o.sr.start < 0 || std::size_t(o.sr.start) >= n) throw std::runtime_error("optimise: a process sent an unknown start");
        by_start[std::size_t(o.sr.start)] = std::move(o);
      }
    }
  // This process's own outcomes keep their exceptions (the others' arrive as messages).
  for (StartOutcome& o : mine) by_start[std::size_t(o.sr.start)] = std::move(o);
  std::vector<StartOutcome> all;
  for (std::size_t k = 0; k < n; ++k) {
    if (!by_start[k]) break;  // its process stopped before it: so did the run
    all.push_back(std::move(*by_start[k]));
    if (all.back().stop) break;
  }
  return all;
}

}  // namespace

RunResult optimise(const Evaluator& ev, const DesignSpace& space, const SolverSpec& spec) {
  return optimise(ev, space.free_variables(), spec);
}

RunResult optimise(const Evaluator& ev, const FreeVariables& space, const SolverSpec& spec) {
  spec.validate();
  const auto t0 = Clock::now();
  RunResult res;
  const SolverKind kind = spec.solver.kind;
  const std::string& algorithm = spec.solver.algorithm;
  if (space.n_free() == 0) throw std::invalid_argument("the design has no free variable");
  if (!spec.start.empty() && int(spec.start.size()) != space.n_free())
    throw std::invalid_argument(fmt::format("SolverSpec.start has {} values for {} free variables", spec.start.size(), space.n_free()));
  res.solver = kind == SolverKind::ipopt ? "ipopt" : kind == SolverKind::nlopt ? "nlopt:GN_DIRECT_L+LD_SLSQP" : "nlopt:" + algorithm;
  Scaled f(ev, space, spec);
  // Starts: the problem's start, then uniform in the box.
  std::vector<std::vector<double>> starts{space.to_unit(spec.start.empty() ? space.start() : spec.start)};
  for (double& z : starts[0]) z = std::clamp(z, 0.0, 1.0);
  std::mt19937_64 rng(spec.seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int k = 1; k < std::max(1, spec.starts); ++k) {
    std::vector<double> z(space.n_free());
    for (double& zi : z) zi = u(rng);
    starts.push_back(z);
  }
  std::vector<StartOutcome> outcomes;
  double f_scale = 1.0;
  int e0_evaluations = 0;
  // The start design, if feasible: the run never reports a worse point (the incumbent below).
  double start_f = std::numeric_limits<double>::infinity();
  try {
    const Evaluation e0 = f.eval(starts[0].data(), false);
    f_scale = e0.solved ? std::abs(e0.objective) : 1.0;
    e0_evaluations = f.evaluations;
    if (e0.feasible()) start_f = e0.objective;
  } catch (const Stop&) {
  }
  int calls_before = e0_evaluations;
  // Start k: its own NLopt seed, its own count and best point, so that it does not depend on
  // the starts before it and any process can run it (SolverSpec::share).
  const auto run_start = [&](std::size_t k) {
    StartOutcome o;
    o.sr.start = int(k);
    // Messages count calls over the run; a shared run's process knows only its own starts.
    f.counted = spec.share.shared() ? e0_evaluations : calls_before;
    f.in_start = spec.share.shared() ? int(k) : -1;
    f.evaluations = f.gradient_evaluations = 0;
    f.best_f = std::numeric_limits<double>::infinity();
    f.best_z.clear();
    nlopt::srand(spec.seed + k);
    Attempt& a = o.a;
    try {
      if (spec.progress && starts.size() > 1 && std::chrono::duration<double>(Clock::now() - t0).count() > 1.0)
        spec.progress(fmt::format("start {}/{}", k + 1, starts.size()));
      const std::vector<double> z0 = k == 0 ? starts[k] : solvable_start(f, starts[0], starts[k]);
      if (kind == SolverKind::ipopt) {
        // As the NLopt strategy: the first start begins with a global search (DIRECT-L, which
        // ignores the start), and Ipopt starts from the best feasible point it saw — a local
        // method from one start stops in whichever basin holds it (the two-range tractor's
        // 14.9 kW against 6.96).
        std::vector<double> from = z0;
        std::string global_message;
        std::vector<BackendStatus> global_backend;
        if (k == 0) {
          const Attempt g = run_nlopt_one(f, "GN_DIRECT_L", starts[k], spec, f_scale, 300 * space.n_free());
          if (!f.best_z.empty()) from = f.best_z;
          for (double& zi : from) zi = std::clamp(zi, 0.0, 1.0);
          global_message = g.message + "; ";
          global_backend = g.backend;
        }
        a = run_ipopt(f, from, spec);
        if (!a.converged && !f.stopped() && a.second_order) {
          // Far from an optimum the differenced Hessian of the smoothed model can lead Ipopt
          // astray (into restoration, or round the iteration limit) where its L-BFGS
          // approximation does not: L-BFGS from the same start before anything slower.
          Attempt b = run_ipopt(f, from, spec, false);
          b.backend.insert(b.backend.begin(), a.backend.begin(), a.backend.end());
          b.message = a.message + "; limited-memory: " + b.message;
          a = std::move(b);
        }
        if (!a.converged && !f.stopped()) {
          // Ipopt stops short of an optimum on a kink (Restoration_Failed and the like): a
          // derivative-free polish from its point decides, and is named in the status.
          const Evaluation e = f.eval(a.z.data(), false);
          if (e.solved && e.max_violation() <= 1e-3) {
            const Attempt p = polish(f, a.z, spec, f_scale);
            a.backend.insert(a.backend.end(), p.backend.begin(), p.backend.end());
            const Evaluation ep = f.eval(p.z.data(), false);
            if (ep.feasible() && p.converged) {
              a.z = p.z;
              a.converged = true;
              a.message += "; polished by " + p.message;
            }
          }
        }
        a.message = global_message + a.message;
        a.backend.insert(a.backend.begin(), global_backend.begin(), global_backend.end());
      } else if (kind == SolverKind::nlopt) {
        // DIRECT-L is deterministic and ignores the start: one global search, polished from
        // the best feasible point it saw; further starts are polished from where they are.
        std::vector<double> from = z0;
        std::string global_message;
        std::vector<BackendStatus> global_backend;
        if (k == 0) {
          const Attempt g = run_nlopt_one(f, "GN_DIRECT_L", starts[k], spec, f_scale,
                                          spec.max_evaluations > 0 ? spec.max_evaluations : 300 * space.n_free());
          from = f.best_z.empty() ? g.z : f.best_z;
          global_message = g.message + "; ";
          global_backend = g.backend;
        }
        // Polish with SLSQP on the exact gradients; where it fails (a kink), with COBYLA.
        if (!f.stopped()) {
          a = run_nlopt_one(f, "LD_SLSQP", from, spec, f_scale, 2000);
          const Evaluation es = f.eval(a.z.data(), false);
          if (!a.converged || !es.feasible()) {
            const Attempt c = polish(f, es.solved ? a.z : from, spec, f_scale);
            a.message += "; " + c.message;
            a.z = c.z;
            a.converged = c.converged;
            a.max_evaluations = c.max_evaluations;
            a.backend.insert(a.backend.end(), c.backend.begin(), c.backend.end());
          }
        }
        a.message = global_message + a.message;
        a.backend.insert(a.backend.begin(), global_backend.begin(), global_backend.end());
      } else {
        a = run_nlopt_one(f, algorithm, z0, spec, f_scale,
                          spec.max_evaluations > 0 ? spec.max_evaluations : (is_global(algorithm) ? 4000 : 3000));
      }
      o.sr.message = a.message;
      o.sr.backend = a.backend;
      o.sr.x = space.from_unit(a.z);
      if (!f.stopped()) {
        const Evaluation e = f.eval(a.z.data(), false);
        o.solved = e.solved;
        o.objective = e.objective;
        o.violation = e.solved ? e.max_violation() : std::numeric_limits<double>::infinity();
        o.sr.status = status_of(a, e);
        o.sr.objective = e.solved ? e.objective : std::numeric_limits<double>::quiet_NaN();
        o.sr.max_violation = e.solved ? o.violation : std::numeric_limits<double>::quiet_NaN();
      }
    } catch (const Stop&) {
      // The evaluator threw (or the run was cancelled) outside a solver call: as inside one.
    }
    if (f.stopped()) {
      o.stop = f.error ? 1 : 2;
      o.error = f.error;
      o.error_message = f.error_message;
      if (o.sr.x.empty()) o.sr.x = space.from_unit(a.z.empty() ? starts[k] : a.z);
      o.sr.status = f.error ? RunStatus::evaluation_error : RunStatus::interrupted;
      o.sr.objective = o.sr.max_violation = std::numeric_limits<double>::quiet_NaN();
      o.sr.message = a.message;
    }
    o.evaluations = f.evaluations;
    o.gradient_evaluations = f.gradient_evaluations;
    calls_before += o.evaluations + o.gradient_evaluations;
    o.best_f = f.best_f;
    o.best_z = f.best_z;
    return o;
  };
  if (!f.stopped()) outcomes = run_starts(starts.size(), spec.share, run_start);

  // The starts in order, as one process runs them: the first stopped one ends the run.
  struct Best {
    double f = std::numeric_limits<double>::infinity();
    double violation = std::numeric_limits<double>::infinity();
    Attempt a;
    int start = -1;
  } best;
  std::vector<std::string> messages;
  // How the run stopped is the merged starts' to say (this process may have stopped on a
  // start after the first stopped one), unless the first evaluation stopped it.
  if (!outcomes.empty()) {
    f.error = nullptr;
    f.error_message.clear();
    f.interrupted = false;
  }
  f.evaluations = e0_evaluations;
  f.gradient_evaluations = 0;
  f.best_f = std::numeric_limits<double>::infinity();
  f.best_z.clear();
  for (StartOutcome& o : outcomes) {
    res.iterations += o.a.iterations;
    f.evaluations += o.evaluations;
    f.gradient_evaluations += o.gradient_evaluations;
    if (o.best_f < f.best_f) {
      f.best_f = o.best_f;
      f.best_z = o.best_z;
    }
    res.starts.push_back(o.sr);
    messages.push_back(o.a.message);
    if (o.stop) {
      if (o.stop == 1) {
        f.error = o.error ? o.error : std::make_exception_ptr(std::runtime_error(o.error_message));
        f.error_message = o.error_message;
      } else {
        f.interrupted = true;
      }
      break;
    }
    const bool feasible = o.violation <= kFeasibilityTolerance;
    const bool better = feasible ? (best.violation > kFeasibilityTolerance || o.objective < best.f)
                                 : (best.violation > kFeasibilityTolerance && o.violation < best.violation);
    if (better) {
      best.f = o.solved ? o.objective : best.f;
      best.violation = o.violation;
      best.a = o.a;
      best.start = o.sr.start;
    }
  }
  res.evaluations = f.evaluations;
  res.gradient_evaluations = f.gradient_evaluations;
  res.best_start = std::max(0, best.start);
  res.solver_status = best.start >= 0 ? messages[std::size_t(best.start)] : (messages.empty() ? "" : messages.back());
  if (f.error) {
    // No answer, and the evaluator is not called again: the start it stopped is the result.
    res.status = RunStatus::evaluation_error;
    res.error = f.error_message;
    res.exception = f.error;
    res.x = space.from_unit(starts[0]);
    if (!res.starts.empty() && !res.starts.back().x.empty()) res.x = res.starts.back().x;
    if (res.starts.empty() || res.starts.back().status != RunStatus::evaluation_error) {
      StartResult sr;
      sr.start = int(res.starts.size());
      sr.status = RunStatus::evaluation_error;
      sr.message = f.error_message;
      sr.x = res.x;
      sr.objective = sr.max_violation = std::numeric_limits<double>::quiet_NaN();
      res.starts.push_back(sr);
    }
    res.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
    res.evaluator_s = f.eval_s;
    return res;
  }
  // The incumbent: the best feasible design evaluated in any start, the start design included.
  // A run reports no worse point, and calls itself a success only at a point at least as good
  // (a solver may converge to a worse local optimum than one it passed, or, on a kink, move
  // uphill from a good start).
  if (start_f < f.best_f) {
    f.best_f = start_f;
    f.best_z = starts[0];
  }
  // Beaten by less than 1e-4 relative, the solver's point stands: it converged within its own
  // tolerance of one it passed (which may be a trial point within the feasibility tolerance,
  // not a better design). Beyond, the solver stopped in a worse basin than one it saw, and the
  // incumbent is polished.
  const bool infeasible = best.violation > kFeasibilityTolerance;
  const bool passed = !f.best_z.empty() && (infeasible || f.best_f < best.f - 1e-12 * std::abs(best.f));
  const bool beaten = passed && (infeasible || best.f - f.best_f > 1e-4 * std::max(1.0, std::abs(best.f)));
  if (passed && (f.interrupted || (kind == SolverKind::nlopt_algorithm && is_global(algorithm)))) {
    // A global search's best point is its answer; an interrupted run keeps what it had.
    best.a.z = f.best_z;
    best.violation = 0;
  } else if (beaten) {
    // Polished from the incumbent (derivative-free: it is where the gradients misled), kept
    // if no worse; else the incumbent stands, and the run did not converge there.
    // (Ipopt evaluates within its bound relaxation, 1e-8 outside the box: polished from inside.)
    std::vector<double> z_inc = f.best_z;
    for (double& zi : z_inc) zi = std::clamp(zi, 0.0, 1.0);
    const double f_inc = f.best_f;
    const bool from_start = z_inc == starts[0];
    std::string why = fmt::format("the best design evaluated ({}, {:.6g}) beat the solver's {}", from_start ? "the start" : "on the way",
                                  f_inc, infeasible ? "infeasible point" : fmt::format("{:.6g}", best.f));
    try {
      Attempt p = polish(f, z_inc, spec, f_scale);
      const Evaluation ep = f.eval(p.z.data(), false);
      const bool held = ep.feasible() && ep.objective <= f_inc + 1e-12 * std::max(1.0, std::abs(f_inc));
      // Where the polish converged without improving on the incumbent, the incumbent is as
      // good as its neighbourhood holds: a converged point too.
      best.a.z = held ? p.z : z_inc;
      best.a.converged = p.converged;
      best.a.max_evaluations = false;
      best.a.backend.insert(best.a.backend.end(), p.backend.begin(), p.backend.end());
      why += held ? "; polished from it by " + p.message : "; kept (its polish, " + p.message + ", did not improve on it)";
    } catch (const Stop&) {
      best.a.z = z_inc;
      best.a.converged = false;
    }
    best.violation = 0;
    best.f = f_inc;
    res.solver_status += (res.solver_status.empty() ? "" : "; ") + why;
    res.evaluations = f.evaluations;
    if (f.error) {
      // The evaluator threw in the polish: as in a start, the run ends there, with no answer.
      res.status = RunStatus::evaluation_error;
      res.error = f.error_message;
      res.exception = f.error;
      res.x = space.from_unit(z_inc);
      res.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
      res.evaluator_s = f.eval_s;
      return res;
    }
  }
  const std::vector<double> z = best.a.z.empty() ? (f.best_z.empty() ? starts[0] : f.best_z) : best.a.z;
  res.x = space.from_unit(z);
  {
    const Timed timed{f.eval_s, Clock::now()};
    res.eval = ev.evaluate(res.x.data(), false);
  }
  res.constraints = constraint_report(ev, res.eval);
  const bool feasible = res.eval.feasible();
  if (!feasible) {
    if (!res.eval.solved) res.diagnosis.push_back("a duty or requirement point has no solution at the best design found");
    for (const auto& c : res.constraints)
      if (c.g > kFeasibilityTolerance)
        res.diagnosis.push_back(fmt::format("{} = {:.4g} {} {} {:.4g} {}", c.name, c.value, c.unit, c.upper ? ">" : "<", c.bound, c.unit));
  }
  if (f.interrupted) res.status = RunStatus::interrupted;
  else if (!feasible) res.status = RunStatus::infeasible;
  else if (best.a.converged) res.status = RunStatus::success;
  else if (best.a.max_evaluations) res.status = RunStatus::max_evaluations;
  else res.status = RunStatus::solver_failure;
  res.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  res.evaluator_s = f.eval_s;
  return res;
}

ParetoFront pareto_front(const DesignProblem& p, const SolverSpec& spec, int points) {
  ParetoFront out;
  // A point on the exact model: its smoothed optimum polished under the same cap, and the
  // previous point's exact design polished there too (it meets the smaller cap, so the better
  // of the two keeps the exact front monotone where a kink stops the first polish). The loss
  // optimum at the end (no cap) is polished as `hmt optimise` polishes it, so the two agree.
  std::vector<double> previous;
  const auto point = [&](const RunResult& r, std::optional<double> cap) {
    ParetoPoint q{r.eval.size_cm3, r.eval.loss_kW, r.x, r.status, r.eval.loss_kW};
    if (r.x.size() != std::size_t(p.space.n_free()) || !r.eval.solved) return q;
    ExactOptimum e = exact_optimum_from(p, r.x, spec, Objective::loss, cap);
    if (!previous.empty() && cap) {
      const ExactOptimum e2 = exact_optimum_from(p, previous, spec, Objective::loss, cap);
      if (e2.eval.feasible() && (!e.eval.feasible() || e2.eval.objective < e.eval.objective)) e = e2;
    }
    if (!e.eval.feasible()) {
      q.status = RunStatus::infeasible;
      return q;
    }
    q.size_cm3 = e.eval.size_cm3;
    q.loss_kW = e.eval.loss_kW;
    q.x = e.x;
    previous = e.x;
    return q;
  };
  // An evaluation error or an interruption ends the sweep.
  const auto stopped = [&](const RunResult& r) {
    if (r.status != RunStatus::evaluation_error && r.status != RunStatus::interrupted) return false;
    out.status = r.status;
    out.error = r.error;
    return true;
  };
  const DutyEvaluator by_size(p, Objective::size), by_loss(p, Objective::loss);
  const RunResult small = optimise(by_size, p.space, spec);
  if (stopped(small)) return out;
  const RunResult best = optimise(by_loss, p.space, spec);
  if (stopped(best)) return out;
  if (!small.is_success() || !best.is_success()) {
    if (small.is_success()) out.points.push_back(point(small, small.eval.size_cm3 * (1.0 + 1e-9)));
    if (best.is_success()) out.points.push_back(point(best, std::nullopt));
    out.status = small.is_success() ? best.status : small.status;
    return out;
  }
  // The loss at the smallest size: minimise loss with the size held there.
  std::vector<double> from = small.x;
  const double s0 = small.eval.size_cm3, s1 = best.eval.size_cm3;
  // The exact model's smallest feasible size may lie a little above the smoothed one's: its
  // points are polished under caps no smaller.
  const ExactOptimum smallest = exact_optimum_from(p, small.x, spec, Objective::size, std::nullopt);
  const double s0_exact = smallest.eval.feasible()
                              ? std::max(s0, smallest.eval.size_cm3)
                              : s0;
  for (int k = 0; k < points - 1; ++k) {
    const double cap = s0 + (s1 - s0) * double(k) / double(points - 1);
    const DutyEvaluator ev(p, Objective::loss, cap * (1.0 + 1e-9));
    SolverSpec s = spec;
    s.start = from;
    const RunResult r = optimise(ev, p.space, s);
    if (stopped(r)) return out;
    if (r.is_success()) {
      out.points.push_back(point(r, std::max(cap, s0_exact) * (1.0 + 1e-9)));
      from = r.x;
    }
    if (spec.progress) spec.progress(fmt::format("pareto point {}/{}: size ≤ {:.1f} cm³/rev", k + 1, points, cap));
  }
  out.points.push_back(point(best, std::nullopt));
  return out;
}

ToothResult optimise_teeth(const DesignProblem& p, const SolverSpec& spec, int candidates, bool exhaustive) {
  ToothResult out;
  const PlanetarySpec& ps = *p.space.planetary;
  const auto pos = std::find(p.space.free.begin(), p.space.free.end(), kPlanetaryRatio);
  const std::size_t at = std::size_t(pos - p.space.free.begin());
  const DutyEvaluator relaxed_ev(p, p.objective);
  const RunResult relaxed = optimise(relaxed_ev, p.space, spec);
  if (relaxed.status == RunStatus::evaluation_error || relaxed.status == RunStatus::interrupted) {
    out.best = relaxed;
    out.problem = p;
    out.relaxed_status = relaxed.status;
    return out;
  }
  out.relaxed_ratio = pos != p.space.free.end() ? relaxed.x[at] : p.space.vars[kPlanetaryRatio].base;
  out.relaxed_objective = relaxed.eval.objective;
  out.relaxed_status = relaxed.status;
  std::vector<std::pair<int, int>> pairs = tooth_pairs(ps);
  std::stable_sort(pairs.begin(), pairs.end(), [&](const auto& x, const auto& y) {
    return std::abs(double(x.second) / x.first - out.relaxed_ratio) < std::abs(double(y.second) / y.first - out.relaxed_ratio);
  });
  // One pair per ratio (the smallest teeth), the nearest ratios first.
  std::vector<std::pair<int, int>> pick;
  for (const auto& pr : pairs) {
    const double r = double(pr.second) / pr.first;
    bool seen = false;
    for (const auto& q : pick) seen = seen || std::abs(double(q.second) / q.first - r) < 1e-12;
    if (!seen) pick.push_back(pr);
    if (!exhaustive && int(pick.size()) >= candidates) break;
  }
  std::vector<double> warm = relaxed.x;
  if (pos != p.space.free.end()) warm.erase(warm.begin() + std::ptrdiff_t(at));
  // Pair i's inner problem: the ratio fixed, every other free variable from the relaxation.
  // Its starts run in one process (the pairs are what SolverSpec::share spreads).
  const auto problem_of = [&](std::size_t i) {
    DesignProblem q = p;
    q.space.vars[kPlanetaryRatio].base = double(pick[i].second) / pick[i].first;
    q.space.vars[kPlanetaryRatio].free = false;
    q.space.free.erase(std::remove(q.space.free.begin(), q.space.free.end(), kPlanetaryRatio), q.space.free.end());
    return q;
  };
  const auto stops = [](RunStatus st) { return st == RunStatus::evaluation_error || st == RunStatus::interrupted; };
  const auto solve_pair = [&](std::size_t i) {
    const DesignProblem q = problem_of(i);
    const DutyEvaluator ev(q, q.objective);
    RunResult r;
    if (q.space.n_free() == 0) {
      r.eval = ev.evaluate(nullptr, false);
      r.constraints = constraint_report(ev, r.eval);
      r.status = r.eval.feasible() ? RunStatus::success : RunStatus::infeasible;
      r.solver = spec.solver.name();
    } else {
      SolverSpec s2 = spec;
      s2.share = {};
      if (relaxed.eval.solved) {
        // The relaxation's starts searched globally; a pair's problem is the relaxed one with
        // R/S moved to a nearby ratio, so its optimum is where the relaxed optimum leads
        // (continuation). The problem's own starts run only where that start does not succeed
        // (the teeth problems' time: 28 Ipopt runs → 10).
        s2.start = warm;
        s2.starts = 1;
        r = optimise(ev, q.space, s2);
        if (!r.is_success() && spec.starts > 1 && !stops(r.status)) {
          s2.start.clear();
          s2.starts = spec.starts;
          const RunResult warm_run = r;
          r = optimise(ev, q.space, s2);
          r.evaluations += warm_run.evaluations;
          r.gradient_evaluations += warm_run.gradient_evaluations;
          r.iterations += warm_run.iterations;
          r.wall_s += warm_run.wall_s;
          r.evaluator_s += warm_run.evaluator_s;
        }
      } else {
        r = optimise(ev, q.space, s2);
      }
    }
    if (spec.progress)
      spec.progress(fmt::format("teeth {}/{}: {}", pick[i].first, pick[i].second,
                                r.is_success() ? fmt::format("{:.6g}", r.eval.objective) : to_string(r.status)));
    return r;
  };
  // This process's share of the pairs (all of them in one process), its runs kept whole.
  std::vector<std::optional<RunResult>> runs(pick.size());
  const bool shared = spec.share.shared();
  const std::size_t first = shared ? std::size_t(spec.share.rank) : 0, step = shared ? std::size_t(spec.share.size) : 1;
  std::vector<std::optional<ToothCandidate>> by_pair(pick.size());
  wire::Writer w;
  for (std::size_t i = first; i < pick.size(); i += step) {
    runs[i] = solve_pair(i);
    const double objective = runs[i]->is_success() ? runs[i]->eval.objective : std::numeric_limits<double>::quiet_NaN();
    by_pair[i] = ToothCandidate{pick[i].first, pick[i].second, objective, runs[i]->status};
    if (shared) {
      w.put(std::uint64_t(i));
      w.put(std::int32_t(runs[i]->status));
      w.put(objective);
    }
    if (stops(runs[i]->status)) break;
  }
  if (shared)
    for (const std::string& bytes : spec.share.allgather(w.out)) {
      wire::Reader r(bytes, "optimise_teeth");
      while (!r.done()) {
        const std::uint64_t i = r.get<std::uint64_t>();
        const RunStatus st = RunStatus(r.get<std::int32_t>());
        const double obj = r.get<double>();
        if (i >= pick.size()) throw std::runtime_error("optimise_teeth: a process sent an unknown tooth pair");
        by_pair[i] = ToothCandidate{pick[i].first, pick[i].second, obj, st};
      }
    }
  // Every pair's status and objective in order, up to the first run that stopped.
  std::vector<ToothCandidate> cand;
  for (std::size_t i = 0; i < pick.size() && by_pair[i]; ++i) {
    cand.push_back(*by_pair[i]);
    if (stops(by_pair[i]->status)) break;
  }
  // The winner as one process picks it; a pair another process ran is solved again here
  // (deterministic: the same result).
  const auto take = [&](std::size_t i) {
    out.best = runs[i] ? *runs[i] : solve_pair(i);
    out.problem = problem_of(i);
    out.sun = pick[i].first;
    out.ring = pick[i].second;
  };
  double best = std::numeric_limits<double>::infinity();
  std::optional<std::size_t> winner;
  for (std::size_t i = 0; i < cand.size(); ++i) {
    const ToothCandidate& c = cand[i];
    out.tried.push_back(c);
    if (stops(c.status)) {
      take(i);
      return out;
    }
    const bool success = c.status == RunStatus::success;
    if (success ? (c.objective < best) : (!std::isfinite(best) && !winner)) {
      if (success) best = c.objective;
      winner = i;
    }
  }
  if (winner) take(*winner);
  if (pick.empty()) {
    out.best.status = RunStatus::infeasible;
    out.best.diagnosis.push_back("no tooth pair within the ranges assembles with the number of planets");
    out.problem = p;
  }
  return out;
}

}  // namespace hmt::design

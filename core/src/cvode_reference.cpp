#include "hmt/cvode_reference.hpp"

#include <algorithm>
#include <memory>
#include <string>

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include "hmt/options.hpp"

namespace hmt {
namespace {

template <class Sys> int rhs(realtype t, N_Vector y, N_Vector ydot, void* user) {
  const Sys& sys = *static_cast<const Sys*>(user);
  const double* x = N_VGetArrayPointer(y);
  double* dx = N_VGetArrayPointer(ydot);
  sys.f(t, x, dx, dx + Sys::kN);
  for (int i = 0; i < Sys::kN + Sys::kQ; ++i)
    if (!std::isfinite(dx[i])) return 1;  // recoverable: CVODE retries with a smaller step
  return 0;
}

// Owners of the SUNDIALS objects (freed in reverse order of creation).
struct Cvode {
  SUNContext ctx = nullptr;
  N_Vector y = nullptr, atol = nullptr;
  SUNMatrix A = nullptr;
  SUNLinearSolver ls = nullptr;
  void* mem = nullptr;
  ~Cvode() {
    if (mem) CVodeFree(&mem);
    if (ls) SUNLinSolFree(ls);
    if (A) SUNMatDestroy(A);
    if (atol) N_VDestroy(atol);
    if (y) N_VDestroy(y);
    if (ctx) SUNContext_Free(&ctx);
  }
};

// The times at which a trace or a schedule has a breakpoint, in (0, t_end), sorted.
std::vector<double> breakpoints(const WorkCycle& c) {
  std::vector<double> t;
  const auto add = [&](const PiecewiseLinear& p) {
    for (double x : p.x)
      if (x > 0.0 && x < c.t_end) t.push_back(x);
  };
  const Schedules& s = c.schedules;
  for (const PiecewiseLinear* p : {&s.eps_1, &s.eps_2, &s.engine_speed, &s.load_force, &s.grade, &s.brake}) add(*p);
  if (c.trace) {
    add(c.trace->speed);
    for (double x : c.trace->speed.x)  // the driver's preview: the trace's kinks, ahead
      if (x - c.driver.preview > 0.0 && x - c.driver.preview < c.t_end) t.push_back(x - c.driver.preview);
  }
  t.push_back(c.t_end);
  std::sort(t.begin(), t.end());
  t.erase(std::unique(t.begin(), t.end()), t.end());
  return t;
}

template <class PT>
SimulationResult<double> run(const PT& pt, const WorkCycle& cycle, const ReferenceOptions& o, ReferenceStats* stats) {
  using Sys = CycleSystem<PT>;
  constexpr int n = Sys::kN + Sys::kQ;
  SimulationResult<double> res;
  const Sys sys{pt, cycle};
  const std::array<double, kStates> y0 = initial_state<PT, double>(pt, cycle);
  Cvode cv;
  const auto fail = [&](const std::string& what, double t) {
    res.status = SimulationStatus::integrator_failure;
    res.message = "CVODE: " + what + " at t = " + std::to_string(t) + " s";
    return res;
  };
  if (SUNContext_Create(nullptr, &cv.ctx) != 0) return fail("no context", 0.0);
  cv.y = N_VNew_Serial(n, cv.ctx);
  cv.atol = N_VNew_Serial(n, cv.ctx);
  double* y = N_VGetArrayPointer(cv.y);
  double* atol = N_VGetArrayPointer(cv.atol);
  for (int i = 0; i < n; ++i) {
    y[i] = i < Sys::kN ? y0[i] : 0.0;
    atol[i] = o.atol * (i < Sys::kN ? sys.scale(i) : 1.0);
  }
  cv.mem = CVodeCreate(CV_BDF, cv.ctx);
  if (!cv.mem || CVodeInit(cv.mem, rhs<Sys>, 0.0, cv.y) != CV_SUCCESS) return fail("CVodeInit failed", 0.0);
  CVodeSVtolerances(cv.mem, o.rtol, cv.atol);
  CVodeSetUserData(cv.mem, const_cast<Sys*>(&sys));
  CVodeSetMaxNumSteps(cv.mem, o.max_steps);
  cv.A = SUNDenseMatrix(n, n, cv.ctx);
  cv.ls = SUNLinSol_Dense(cv.y, cv.A, cv.ctx);
  if (CVodeSetLinearSolver(cv.mem, cv.ls, cv.A) != CV_SUCCESS) return fail("no linear solver", 0.0);
  CycleTotals<double>& T = res.totals;
  T.kinetic_start = pt.kinetic_energy(y);
  T.hydraulic_start = pt.hydraulic_energy(y);
  T.omega_e_min = y[state::omega_e];
  double t = 0.0;
  for (double stop : breakpoints(cycle)) {
    CVodeSetStopTime(cv.mem, stop);
    while (t < stop) {
      const int flag = CVode(cv.mem, stop, cv.y, &t, CV_NORMAL);
      if (flag < 0) return fail(CVodeGetReturnFlagName(flag), t);
    }
    T.dp_max = std::max(T.dp_max, std::abs(y[state::dp]));
    T.omega_e_min = std::min(T.omega_e_min, y[state::omega_e]);
    if (cycle.trace) T.speed_error_max = std::max(T.speed_error_max, std::abs(y[state::v] - cycle.trace->speed(t)));
  }
  T.t_end = t;
  for (int i = 0; i < kQuadratures; ++i) T.E[i] = y[Sys::kN + i];
  T.speed_error_sq = y[Sys::kN + kQuadratures];
  T.trace_distance = y[Sys::kN + kQuadratures + 1];
  T.kinetic_end = pt.kinetic_energy(y);
  T.hydraulic_end = pt.hydraulic_energy(y);
  close_totals(T);
  long v = 0;
  CVodeGetNumSteps(cv.mem, &v);
  res.stats.steps = v;
  CVodeGetNumRhsEvals(cv.mem, &v);
  res.stats.rhs = v;
  if (stats) {
    stats->steps = res.stats.steps;
    stats->rhs = res.stats.rhs;
    CVodeGetNumJacEvals(cv.mem, &stats->jacobians);
    CVodeGetNumErrTestFails(cv.mem, &stats->error_test_failures);
    CVodeGetNumNonlinSolvConvFails(cv.mem, &stats->newton_failures);
    CVodeGetLastOrder(cv.mem, &stats->last_order);
  }
  return res;
}

}  // namespace

void ReferenceOptions::validate() const {
  require_option(rtol > 0.0 && rtol <= 1e-3, "ReferenceOptions.rtol", rtol, "must be in (0, 0.001]");
  require_option(atol > 0.0 && atol <= 1e-3, "ReferenceOptions.atol", atol, "must be in (0, 0.001]");
  require_option(max_steps > 0, "ReferenceOptions.max_steps", double(max_steps), "must be positive");
}

SimulationResult<double> simulate_reference(const PowertrainSpec<double>& spec, const WorkCycle& cycle,
                                            const ReferenceOptions& o, ReferenceStats* stats) {
  o.validate();
  cycle.validate();
  spec.validate();
  return with_powertrain(spec, [&](const auto& pt) { return run(pt, cycle, o, stats); });
}

}  // namespace hmt

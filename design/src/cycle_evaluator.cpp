#include "hmt/design/cycle_evaluator.hpp"
#include "hmt/detail/kernel_table.hpp"

#include <cmath>
#include <stdexcept>

#include <ceres/jet.h>

#include "hmt/cycle_batch.hpp"
#include "hmt/engine_speed_plan.hpp"

namespace hmt::design {
namespace {

using Jet = ceres::Jet<double, kMaxFree>;

double value_of(double x) { return x; }
double value_of(const Jet& x) { return x.a; }

template <class T> PowertrainSpec<T> spec_of(const CycleDesign& c, const Transmission<T>& t) {
  return PowertrainSpec<T>{t, c.machine.engine, c.machine.inertias, c.machine.vehicle, c.machine.loop,
                           c.machine.actuator_1, c.machine.actuator_2, c.machine.smoothing};
}

}  // namespace

CycleEvaluator::CycleEvaluator(const DesignProblem& p, Objective objective)
    : p_(p), c_(p.cycle ? *p.cycle : throw std::invalid_argument("the design problem has no [cycle]")), objective_(objective) {
  if (p.space.vars[5].free)
    throw std::invalid_argument("a cycle design keeps the machine's final drive: fix final_drive in [design]");
  if (objective == Objective::weighted) throw std::invalid_argument("a cycle design minimises loss, engine energy, fuel or size");
  if (c_.objective == CycleObjective::fuel && !c_.machine.engine.fuel_map)
    throw std::invalid_argument("minimising fuel needs the engine's fuel map ([engine] fuel_map = \"FILE.csv\", or the inline bsfc_… keys)");
  const Requirements& r = p.req;
  if (c_.speed_error_rms) info_.push_back({"speed_error_rms", "km/h", *c_.speed_error_rms / units::kmh, true});
  if (c_.speed_error_max) info_.push_back({"speed_error_max", "km/h", *c_.speed_error_max / units::kmh, true});
  if (std::isfinite(r.dp_max)) info_.push_back({"dp_peak", "bar", r.dp_max / units::bar, true});
  if (r.speed_law != SpeedLaw::none) {
    info_.push_back({"pump_speed_peak", "rpm", std::nan(""), true});
    info_.push_back({"motor_speed_peak", "rpm", std::nan(""), true});
  }
  if (c_.no_relief) info_.push_back({"relief_energy", "kJ", std::nan(""), true});
  if (r.max_size_cm3) info_.push_back({"size", "cm3/rev", *r.max_size_cm3, true});
}

std::vector<std::string> CycleEvaluator::figure_names() const {
  const char* obj = objective_ == Objective::size                   ? "objective: size [cm3/rev]"
                    : c_.objective == CycleObjective::loss          ? "objective: transmission loss [kJ]"
                    : c_.objective == CycleObjective::engine_energy ? "objective: engine energy [kJ]"
                                                                    : "objective: fuel [g]";
  return {obj, "transmission loss [kJ]", "engine energy [kJ]", "fuel [g]", "eta_cycle", "speed error RMS [km/h]",
          "size V_1 + V_2 [cm3/rev]"};
}

PowertrainSpec<double> CycleEvaluator::machine(const double* x) const {
  return spec_of(c_, make_transmission<double>(p_.space, p_.base, p_.space.values(x)));
}

template <class T> Evaluation CycleEvaluator::judge(const std::array<T, kParameters>& v, const SimulationResult<T>& r) const {
  Evaluation e;
  if (!r.ok()) return e;
  const CycleTotals<T>& t = r.totals;
  const Requirements& q = p_.req;
  const T size = v[3] + v[4];
  const T loss_kJ = T(t.loss_transmission / 1e3), engine_kJ = T(t.E[energy::engine] / 1e3);
  const T fuel_g = T(t.E[energy::fuel] * 1e3);
  const T f = objective_ == Objective::size ? size
              : c_.objective == CycleObjective::loss ? loss_kJ
              : c_.objective == CycleObjective::engine_energy ? engine_kJ
                                                              : fuel_g;
  std::vector<T> g;
  const auto add = [&](const T& value, double bound, const T& gj) {
    e.value.push_back(value_of(value));
    e.bound.push_back(bound);
    g.push_back(gj);
  };
  const double duration = std::max(t.t_end, 1e-9);
  const T rms = T(sqrt(T(num::max(t.speed_error_sq, T(0.0)) / duration + 1e-18)));
  if (c_.speed_error_rms) add(T(rms / units::kmh), *c_.speed_error_rms / units::kmh, T(rms / *c_.speed_error_rms - 1.0));
  if (c_.speed_error_max)
    add(T(t.peak_speed_error / units::kmh), *c_.speed_error_max / units::kmh, T(t.peak_speed_error / *c_.speed_error_max - 1.0));
  if (std::isfinite(q.dp_max)) add(T(t.peak_dp / units::bar), q.dp_max / units::bar, T(t.peak_dp / q.dp_max - 1.0));
  if (q.speed_law != SpeedLaw::none) {
    const T n1 = rated_speed<T>(q, true, v[3]), n2 = rated_speed<T>(q, false, v[4]);
    add(T(t.peak_omega_1 / units::rpm), value_of(n1) / units::rpm, T(t.peak_omega_1 / n1 - 1.0));
    add(T(t.peak_omega_2 / units::rpm), value_of(n2) / units::rpm, T(t.peak_omega_2 / n2 - 1.0));
  }
  if (c_.no_relief) {
    const T allowed = T(1e-4 * t.E[energy::engine]);
    add(T(t.E[energy::relief_valve] / 1e3), value_of(allowed) / 1e3, T(t.E[energy::relief_valve] / allowed - 1.0));
  }
  if (q.max_size_cm3) add(size, *q.max_size_cm3, T(size / *q.max_size_cm3 - 1.0));
  e.solved = true;
  e.objective = value_of(f);
  e.loss_kW = value_of(loss_kJ) / duration;
  e.size_cm3 = value_of(size);
  e.figures = {e.objective, value_of(loss_kJ), value_of(engine_kJ), value_of(fuel_g), value_of(t.eta_cycle), value_of(rms) / units::kmh,
               e.size_cm3};
  for (const T& x : g) e.g.push_back(value_of(x));
  if constexpr (std::is_same_v<T, Jet>) set_derivatives(e, f, g, p_.space.n_free());
  return e;
}

Evaluation CycleEvaluator::evaluate(const double* x, bool derivatives) const {
  HMT_DISPATCH(cycle_evaluate, *this, x, derivatives);
  SimulationOptions o = c_.options;
  o.output_interval = 0.0;
  o.progress = nullptr;
  try {
    const std::array<double, kParameters> vd = p_.space.values(x);
    const PowertrainSpec<double> md = spec_of(c_, make_transmission<double>(p_.space, p_.base, vd));
    if (!derivatives) return judge(vd, simulate(md, c_.cycle, o));
    if (o.method == SimulationOptions::Method::quasi_static) return central_differences(x);
    // The engine speed plan of this design (the operating line), held fixed for its Jets.
    const WorkCycle cycle = with_engine_plan(md, c_.cycle);
    std::array<Jet, kMaxFree> xj;
    for (int i = 0; i < n(); ++i) xj[i] = Jet(x[i], i);
    const std::array<Jet, kParameters> v = p_.space.values(xj.data());
    const PowertrainSpec<Jet> m = spec_of(c_, make_transmission<Jet>(p_.space, p_.base, v));
    const SimulationResult<Jet> r =
        with_powertrain(m, [&](const auto& pt) { return simulate<std::decay_t<decltype(pt)>, Jet>(pt, cycle, o); });
    return judge(v, r);
  } catch (const std::invalid_argument&) {
    return Evaluation{};  // no steady start for this design: no numbers
  }
}

// The quasi-static mode's derivatives: central differences of its values (a step of 1e-6 of
// each variable's scale; the mode costs microseconds a run, so 2n runs are cheap).
Evaluation CycleEvaluator::central_differences(const double* x) const {
  Evaluation e = evaluate(x, false);
  if (!e.solved) return e;
  const int nf = n();
  std::vector<double> y(x, x + nf);
  e.d_objective.assign(std::size_t(nf), 0.0);
  e.d_g.assign(e.g.size() * std::size_t(nf), 0.0);
  for (int i = 0; i < nf; ++i) {
    const double h = 1e-6 * std::max(1.0, std::abs(x[i]));
    y[i] = x[i] + h;
    const Evaluation up = evaluate(y.data(), false);
    y[i] = x[i] - h;
    const Evaluation down = evaluate(y.data(), false);
    y[i] = x[i];
    if (!up.solved || !down.solved || up.g.size() != e.g.size() || down.g.size() != e.g.size()) return Evaluation{};
    e.d_objective[std::size_t(i)] = (up.objective - down.objective) / (2 * h);
    for (std::size_t j = 0; j < e.g.size(); ++j) e.d_g[j * std::size_t(nf) + std::size_t(i)] = (up.g[j] - down.g[j]) / (2 * h);
  }
  return e;
}

std::vector<Evaluation> CycleEvaluator::evaluate_batch(const double* x, int count, int threads) const {
  const std::size_t n = std::size_t(this->n());
  std::vector<PowertrainSpec<double>> machines;
  std::vector<std::array<double, kParameters>> values;
  for (int i = 0; i < count; ++i) {
    values.push_back(p_.space.values(x + std::size_t(i) * n));
    machines.push_back(spec_of(c_, make_transmission<double>(p_.space, p_.base, values.back())));
  }
  SimulationOptions o = c_.options;
  o.output_interval = 0.0;
  o.progress = nullptr;
  CycleBatchOptions b;
  b.threads = threads;
  const std::vector<SimulationResult<double>> r = simulate_batch(machines, c_.cycle, o, b);
  std::vector<Evaluation> out;
  for (int i = 0; i < count; ++i) out.push_back(judge(values[std::size_t(i)], r[std::size_t(i)]));
  return out;
}

}  // namespace hmt::design

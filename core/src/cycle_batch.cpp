#include "hmt/cycle_batch.hpp"
#include "hmt/detail/kernel_table.hpp"
#include "hmt/engine_speed_plan.hpp"
#include "hmt/quasi_static.hpp"

#include <stdexcept>
#include <string>

#include "hmt/options.hpp"
#include "hmt/parallel.hpp"

namespace hmt {
namespace {

// Lane k of x[k], k < kLanes.
template <class Get> Lanes gather(Get&& get) {
  Lanes r;
  for (int k = 0; k < kLanes; ++k) r.set(k, get(k));
  return r;
}

std::optional<LossModel<Lanes>> pack_models(const LossModel<double>* const* m) {
  const std::vector<double> first = coefficient_values(*m[0]);
  std::vector<std::vector<double>> v(kLanes);
  for (int k = 0; k < kLanes; ++k) {
    if (m[k]->index() != m[0]->index()) return std::nullopt;
    if (const auto* p = std::get_if<Polynomial<double>>(m[k])) {
      const auto& p0 = std::get<Polynomial<double>>(*m[0]);
      if (p->order != p0.order || p->reference_displacement != p0.reference_displacement ||
          p->flow.size() != p0.flow.size() || p->torque.size() != p0.torque.size())
        return std::nullopt;
    }
    v[k] = coefficient_values(*m[k]);
  }
  std::vector<Lanes> c(first.size());
  for (std::size_t i = 0; i < first.size(); ++i) c[i] = gather([&](int k) { return v[k][i]; });
  return with_values<Lanes>(*m[0], c.data());
}

std::optional<Transmission<Lanes>> pack_transmissions(const Transmission<double>* const* t) {
  for (int k = 1; k < kLanes; ++k)
    if (t[k]->circuit.index() != t[0]->circuit.index() || t[k]->fluid.bulk_modulus != t[0]->fluid.bulk_modulus)
      return std::nullopt;
  Transmission<Lanes> r;
  const auto eta = [&](auto field) {
    GearEfficiencies<Lanes> e;
    e.eta_1 = gather([&](int k) { return field(k).eta_1; });
    e.eta_2 = gather([&](int k) { return field(k).eta_2; });
    e.eta_mech = gather([&](int k) { return field(k).eta_mech; });
    return e;
  };
  if (std::holds_alternative<OutputCoupled<double>>(t[0]->circuit)) {
    const auto c = [&](int k) -> const OutputCoupled<double>& { return std::get<OutputCoupled<double>>(t[k]->circuit); };
    r.circuit = OutputCoupled<Lanes>{gather([&](int k) { return c(k).k_p; }), gather([&](int k) { return c(k).k_mp; }),
                                     gather([&](int k) { return c(k).k_hm; }), eta([&](int k) { return c(k).eta; })};
  } else {
    const auto c = [&](int k) -> const InputCoupled<double>& { return std::get<InputCoupled<double>>(t[k]->circuit); };
    r.circuit = InputCoupled<Lanes>{gather([&](int k) { return c(k).k_p; }), gather([&](int k) { return c(k).k_m; }),
                                    gather([&](int k) { return c(k).k_hm; }), eta([&](int k) { return c(k).eta; })};
  }
  const auto unit = [&](auto which) -> std::optional<HydrostaticUnit<Lanes>> {
    std::array<const LossModel<double>*, kLanes> m;
    for (int k = 0; k < kLanes; ++k) m[k] = &which(k).loss_model;
    std::optional<LossModel<Lanes>> model = pack_models(m.data());
    if (!model) return std::nullopt;
    return HydrostaticUnit<Lanes>{gather([&](int k) { return which(k).displacement; }), *model,
                                  gather([&](int k) { return which(k).max_speed; })};
  };
  auto u1 = unit([&](int k) -> const HydrostaticUnit<double>& { return t[k]->unit_1; });
  auto u2 = unit([&](int k) -> const HydrostaticUnit<double>& { return t[k]->unit_2; });
  if (!u1 || !u2) return std::nullopt;
  r.unit_1 = *u1;
  r.unit_2 = *u2;
  r.fluid = {gather([&](int k) { return t[k]->fluid.viscosity; }), gather([&](int k) { return t[k]->fluid.density; }),
             Lanes(t[0]->fluid.bulk_modulus)};
  r.limits = {gather([&](int k) { return t[k]->limits.dp_max; }), gather([&](int k) { return t[k]->limits.power_in_max; })};
  return r;
}

SimulationResult<double> run_one(const PowertrainSpec<double>& m, const WorkCycle& cycle, const SimulationOptions& o) {
  try {
    if (o.method == SimulationOptions::Method::quasi_static) return simulate_quasi_static(m, cycle, o);
    const WorkCycle c = with_engine_plan(m, cycle);
    return with_powertrain(m, [&](const auto& pt) { return simulate<std::decay_t<decltype(pt)>, double>(pt, c, o); });
  } catch (const std::invalid_argument& e) {
    SimulationResult<double> r;
    r.status = SimulationStatus::no_start;
    r.message = e.what();
    return r;
  }
}

}  // namespace

std::optional<PowertrainSpec<Lanes>> pack_lanes(const PowertrainSpec<double>* const* m) {
  const PowertrainSpec<double>& a = *m[0];
  for (int k = 1; k < kLanes; ++k) {
    const PowertrainSpec<double>& b = *m[k];
    if (!(b.engine == a.engine && b.inertias == a.inertias && b.vehicle == a.vehicle && b.loop == a.loop &&
          b.actuator_1 == a.actuator_1 && b.actuator_2 == a.actuator_2 && b.smoothing == a.smoothing))
      return std::nullopt;
  }
  std::array<const Transmission<double>*, kLanes> t;
  for (int k = 0; k < kLanes; ++k) t[k] = &m[k]->transmission;
  std::optional<Transmission<Lanes>> tr = pack_transmissions(t.data());
  if (!tr) return std::nullopt;
  return PowertrainSpec<Lanes>{*tr, a.engine, a.inertias, a.vehicle, a.loop, a.actuator_1, a.actuator_2, a.smoothing};
}

void CycleBatchOptions::validate() const {
  require_option(threads >= 0 && threads <= 1024, "CycleBatchOptions.threads", threads, "must be 0 (all cores) to 1024");
}

std::vector<SimulationResult<double>> simulate_batch(const std::vector<PowertrainSpec<double>>& machines,
                                                     const WorkCycle& cycle, const SimulationOptions& options,
                                                     const CycleBatchOptions& b) {
  HMT_DISPATCH(simulate_batch, machines, cycle, options, b);
  b.validate();
  options.validate();
  cycle.validate();
  for (std::size_t i = 0; i < machines.size(); ++i) {
    try {
      machines[i].validate();
    } catch (const std::exception& e) {
      throw std::invalid_argument("machine " + std::to_string(i) + ": " + e.what());
    }
  }
  SimulationOptions o = options;
  o.output_interval = 0.0;
  o.progress = nullptr;
  const std::size_t n = machines.size();
  std::vector<SimulationResult<double>> out(n);
  std::atomic<std::size_t> done{0};
  parallel_for(
      n, b.threads, std::size_t(kLanes),
      [&](std::size_t begin, std::size_t end) {
        const std::size_t m = end - begin;
        bool lanes_done = false;
        // Under the operating line each machine has its own engine speed plan: one by one.
        // Quasi-static runs have their intervals in the lanes: one machine at a time too.
        if (m > 1 && cycle.control.strategy == EngineControl::Strategy::set_speed &&
            options.method == SimulationOptions::Method::dynamic) {
          // A short tail repeats its last machine so that every lane runs a valid one.
          std::array<const PowertrainSpec<double>*, kLanes> group;
          for (std::size_t k = 0; k < std::size_t(kLanes); ++k) group[k] = &machines[begin + std::min(k, m - 1)];
          if (const std::optional<PowertrainSpec<Lanes>> packed = pack_lanes(group.data())) {
            try {
              const auto r = with_powertrain(*packed, [&](const auto& pt) {
                return simulate_lanes<std::decay_t<decltype(pt)>, Lanes>(pt, cycle, o);
              });
              for (std::size_t k = 0; k < m; ++k) out[begin + k] = r[k];
              lanes_done = true;
            } catch (const std::invalid_argument&) {
              // A lane without a steady start: each machine alone, to say which.
            }
          }
        }
        if (!lanes_done)
          for (std::size_t i = begin; i < end; ++i) out[i] = run_one(machines[i], cycle, o);
        const std::size_t d = done += m;
        if (options.progress) options.progress(double(d) / double(n));
      },
      options.cancel);
  for (auto& r : out)
    if (options.cancel && options.cancel->load() && r.ok() && r.stats.steps == 0) {
      r.status = SimulationStatus::interrupted;
      r.message = "interrupted";
    }
  return out;
}

}  // namespace hmt

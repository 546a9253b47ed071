#include "hmt/engine_speed_plan.hpp"
#include "hmt/detail/kernel_table.hpp"
#include "hmt/quasi_static.hpp"
#include "hmt/simulation.hpp"

namespace hmt {

template <class P> void PowertrainSpec<P>::validate() const {
  std::visit([](const auto& c) { hmt::validate(c); }, transmission.circuit);
  engine.validate();
  inertias.validate();
  vehicle.validate();
  loop.validate();
  actuator_1.validate("actuator_1");
  actuator_2.validate("actuator_2");
  require_option(std::isfinite(smoothing.omega) && smoothing.omega > 0, "smoothing.omega", smoothing.omega,
                 "the dynamic model needs a sign width > 0 [rad/s]");
  require_option(std::isfinite(smoothing.dp) && smoothing.dp > 0, "smoothing.dp", smoothing.dp,
                 "the dynamic model needs a sign width > 0 [Pa]");
  require_option(std::isfinite(smoothing.mesh) && smoothing.mesh > 0, "smoothing.mesh", smoothing.mesh,
                 "the dynamic model needs a mesh direction width > 0 [rad/s]");
}
template struct PowertrainSpec<double>;

double series_bytes(const WorkCycle& cycle, const SimulationOptions& o) {
  if (!(o.output_interval > 0)) return 0.0;
  return (cycle.t_end / o.output_interval + 2.0) * double(series_columns().size()) * sizeof(double);
}

SimulationResult<double> simulate(const PowertrainSpec<double>& spec, const WorkCycle& cycle, const SimulationOptions& o) {
  HMT_DISPATCH(simulate, spec, cycle, o);
  if (o.method == SimulationOptions::Method::quasi_static) return simulate_quasi_static(spec, cycle, o);
  spec.validate();
  const WorkCycle c = with_engine_plan(spec, cycle);
  return with_powertrain(spec, [&](const auto& pt) { return simulate<std::decay_t<decltype(pt)>, double>(pt, c, o); });
}

}  // namespace hmt

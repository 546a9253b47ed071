#include "hmt/io/topology_steady.hpp"

#include <cmath>
#include <limits>

#include "hmt/parallel.hpp"
#include "hmt/units.hpp"

namespace hmt::io {

SteadyRun run_topology_steady(const SteadyProblem& p, const BatchOptions& o,
                              const std::function<void(Eigen::Index, Eigen::Index)>& progress) {
  o.validate();
  const RangeSet set = range_set(*p.topology);
  const Sweep& sw = p.sweep;
  const Eigen::Index n = sw.points;
  SteadyRun run;
  run.requested = n;
  const Load load = sw.load == SweepLoad::engine ? Load::engine_torque : Load::output_torque;
  const double target = sw.load == SweepLoad::engine         ? p.engine.torque_at_speed()
                        : sw.load == SweepLoad::output_torque ? sw.output_torque
                                                              : sw.tractive_force * p.vehicle.wheel_radius / p.vehicle.final_drive;
  const Eigen::ArrayXd w_o = Eigen::ArrayXd::LinSpaced(n, sw.v_start, sw.v_end) * (p.vehicle.final_drive / p.vehicle.wheel_radius);
  resize(run.points, n);
  run.points.omega_e.setConstant(std::numeric_limits<double>::quiet_NaN());  // marks points not run
  std::vector<int> range(std::size_t(n), -1);
  const bool complete = parallel_for(
      std::size_t(n), o.threads, 64,
      [&](std::size_t b, std::size_t e) {
        for (std::size_t i = b; i < e; ++i) {
          const OperatingPoint<double> op = solve_chosen(set, p.range_choice, p.transmission, p.engine.speed, w_o[Eigen::Index(i)],
                                                         load, target, o.solver, &range[i]);
          for_each_field([&](const char*, Eigen::ArrayXd& col, const double& v) { col[Eigen::Index(i)] = v; }, run.points, op);
        }
      },
      o.cancel);
  // A cancelled sweep keeps the prefix of points that all ran (chunks run in order per thread:
  // with one thread the prefix is exact; with more the first unfinished chunk bounds it).
  Eigen::Index done = n;
  if (!complete) {
    done = 0;
    while (done < n && std::isfinite(run.points.omega_e[done])) ++done;
    for_each_field([&](const char*, Eigen::ArrayXd& col) { col.conservativeResize(done); }, run.points);
  }
  run.v_kmh = run.points.omega_o * (p.vehicle.wheel_radius / p.vehicle.final_drive / units::kmh);
  run.F_t = run.points.M_o * (p.vehicle.final_drive / p.vehicle.wheel_radius);
  for (Eigen::Index i = 0; i < done; ++i) run.range.push_back(range[std::size_t(i)] < 0 ? "" : set.names[std::size_t(range[std::size_t(i)])]);
  if (progress) progress(done, n);
  return run;
}

}  // namespace hmt::io

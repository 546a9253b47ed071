#include "targets.hpp"

#include <algorithm>
#include <cmath>

#include "hmt/design/cycle_evaluator.hpp"
#include "hmt/design/evaluator.hpp"
#include "hmt/fitting/efficiency_map.hpp"
#include "hmt/fitting/size_laws.hpp"
#include "hmt/io/cycle_problem.hpp"
#include "hmt/io/engine_maps.hpp"
#include "hmt/operating_line.hpp"
#include "hmt/io/design_problem.hpp"
#include "hmt/io/steady_run.hpp"
#include "hmt/io/study.hpp"
#include "hmt/io/topology_problem.hpp"
#include "hmt/units.hpp"

namespace hmt::fuzz {
namespace {

std::string text_of(const std::uint8_t* data, std::size_t size) { return std::string(reinterpret_cast<const char*>(data), size); }

// A number the model wrote must be finite or NaN (unsolved, with a status); never inf.
void check_points(const PointTable& t) {
  for (Eigen::Index i = 0; i < t.status.size(); ++i) {
    const bool unsolved = int(t.status[i]) & status::unsolved;
    if (!unsolved && !std::isfinite(t.P_loss[i])) __builtin_trap();
  }
}

}  // namespace

void steady_problem(const std::uint8_t* data, std::size_t size) {
  io::SteadyProblem p;
  try {
    p = io::parse_steady_problem(text_of(data, size), HMT_FUZZ_DIR "/fuzz_steady.toml");
  } catch (const io::ProblemError&) {
    return;
  }
  p.sweep.points = std::min(p.sweep.points, 16);
  check_points(io::run_steady(p).points);
}

void design_problem(const std::uint8_t* data, std::size_t size) {
  io::DesignFile f;
  try {
    f = io::parse_design_problem(text_of(data, size), HMT_FUZZ_DIR "/fuzz_design.toml");
  } catch (const io::ProblemError&) {
    return;
  }
  if (f.layout) {
    // A layout design: its start, with and without gradients.
    const design::LayoutDesignProblem& L = *f.layout;
    if (L.duty.size() + L.requirements.size() > 16 || L.vars.size() > 8) return;
    std::vector<double> x0, c0;
    for (const auto& v : L.vars) {
      x0.push_back(v.var.start);
      if (!v.integer) c0.push_back(v.var.start);
    }
    const design::LayoutEvaluator ev(L, x0);
    for (bool d : {false, true}) {
      const design::Evaluation e = ev.evaluate(c0.data(), d);
      if (e.solved && !std::isfinite(e.objective)) __builtin_trap();
    }
    return;
  }
  design::DesignProblem& p = f.problem;
  const std::vector<double> x = p.space.base_point();
  if (p.cycle) {
    // A cycle design: its base design over the first 0.2 s, with and without gradients.
    p.cycle->cycle.t_end = std::min(p.cycle->cycle.t_end, 0.2);
    IntegratorOptions& o = p.cycle->options.integrator;
    o.step = std::max(o.step, 1e-3);
    o.max_halvings = std::min(o.max_halvings, 4);
    try {
      const design::CycleEvaluator ev(p, p.objective);
      for (bool d : {false, true}) {
        const design::Evaluation e = ev.evaluate(x.data(), d);
        if (e.solved && !std::isfinite(e.objective)) __builtin_trap();
      }
    } catch (const std::invalid_argument&) {
    }
    return;
  }
  if (p.duty.size() + p.req.points.size() > 64) return;
  const design::DutyEvaluator ev(p, p.objective);
  const design::Evaluation e = ev.evaluate(x.data(), false);
  if (e.solved && !std::isfinite(e.objective)) __builtin_trap();
}

void efficiency_map(const std::uint8_t* data, std::size_t size) {
  // The unit mode from the size, so that seeds are plain map files.
  const fitting::UnitMode mode = size % 3 == 0 ? fitting::UnitMode::pump
                                 : size % 3 == 1 ? fitting::UnitMode::motor
                                                 : fitting::UnitMode::automatic;
  try {
    const fitting::EfficiencyMap m =
        fitting::parse_efficiency_map(text_of(data, size), "fuzz_map.csv", 28.1 * units::cm3_per_rev, mode);
    for (const auto& r : m.rows)
      if (!std::isfinite(r.Q) || !std::isfinite(r.M) || !std::isfinite(r.omega) || !std::isfinite(r.dp)) __builtin_trap();
  } catch (const fitting::MapError&) {
  }
}

void duty_csv(const std::uint8_t* data, std::size_t size) {
  try {
    const auto pts = io::parse_duty_csv(text_of(data, size), "fuzz_duty.csv", 2000 * units::rpm);
    for (const auto& p : pts)
      if (!(p.v > 0) || !std::isfinite(p.F) || !(p.weight >= 0) || !std::isfinite(p.weight)) __builtin_trap();
  } catch (const io::ProblemError&) {
  }
}

void catalogue(const std::uint8_t* data, std::size_t size) {
  try {
    const fitting::Catalogue c = fitting::parse_catalogue(text_of(data, size), "fuzz_catalogue.csv");
    for (const auto& e : c.entries)
      if (!(e.displacement_cm3 > 0 && e.speed_rpm > 0 && e.mass_kg > 0)) __builtin_trap();
  } catch (const fitting::MapError&) {
  }
}

void cycle_problem(const std::uint8_t* data, std::size_t size) {
  io::CycleProblem p;
  try {
    p = io::parse_cycle_problem(text_of(data, size), HMT_FUZZ_DIR "/fuzz_cycle.toml");
  } catch (const io::ProblemError&) {
    return;
  }
  p.cycle.t_end = std::min(p.cycle.t_end, 0.2);
  SimulationOptions& o = p.options;
  o.integrator.step = std::max(o.integrator.step, 1e-3);
  o.integrator.max_halvings = std::min(o.integrator.max_halvings, 4);
  o.output_interval = 0;
  SimulationResult<double> r;
  try {
    r = simulate(p.spec, p.cycle, o);
  } catch (const std::invalid_argument&) {
    return;  // a steady start the commands cannot hold: the command line's exit 2
  }
  const auto finite = [](const CycleTotals<double>& t) {
    for (double e : t.E)
      if (!std::isfinite(e)) return false;
    return std::isfinite(t.residual) && std::isfinite(t.eta_cycle) && std::isfinite(t.speed_error_sq);
  };
  if (r.ok() && !finite(r.totals)) __builtin_trap();
  // The same cycle quasi-statically (a trace's; its own grid), into the evaluation too.
  if (p.cycle.trace) {
    o.method = SimulationOptions::Method::quasi_static;
    SimulationResult<double> q;
    try {
      q = simulate(p.spec, p.cycle, o);
    } catch (const std::invalid_argument&) {
      return;
    }
    if (q.ok() && !finite(q.totals)) __builtin_trap();
  }
}

void power_range(const std::uint8_t* data, std::size_t size) {
  io::PowerRangeStudy s;
  try {
    s = io::parse_power_range(text_of(data, size), "fuzz_power_range.toml");
  } catch (const io::ProblemError&) {
    return;
  }
  if (s.powers.size() > 64) s.powers.resize(64);
  for (const io::PowerRangeRow& r : io::run_power_range(s))
    if (r.status == "ok" && !std::isfinite(r.efficiency)) __builtin_trap();
}

void topology_problem(const std::uint8_t* data, std::size_t size) {
  io::TopologyProblem p;
  try {
    p = io::parse_topology_problem(text_of(data, size), "fuzz_topology.toml");
  } catch (const io::ProblemError&) {
    return;
  }
  if (p.topology.members.size() > 24) return;  // the analysis is O(n³) per range
  (void)analyse_ranges(p.topology);  // a validated layout analyses without throwing
}

void trace_csv(const std::uint8_t* data, std::size_t size) {
  WorkCycle c;
  try {
    io::parse_trace_csv(text_of(data, size), "fuzz_trace.csv", c);
  } catch (const io::ProblemError&) {
    return;
  }
  const PiecewiseLinear& v = c.trace->speed;
  for (std::size_t k = 0; k < v.x.size(); ++k)
    if (!(std::abs(v.y[k]) <= 400 * units::kmh) || (k > 0 && !(v.x[k] > v.x[k - 1]))) __builtin_trap();  // reversing: v < 0
}

void engine_csv(const std::uint8_t* data, std::size_t size) {
  const std::string text = text_of(data, size);
  if (size % 2 == 1) {
    PiecewiseLinear curve;
    try {
      curve = io::parse_full_load_csv(text, "fuzz_full_load.csv");
    } catch (const io::ProblemError&) {
      return;
    }
    for (std::size_t k = 0; k < curve.x.size(); ++k)
      if (!(curve.y[k] >= 0.0 && std::isfinite(curve.y[k])) || (k > 0 && !(curve.x[k] > curve.x[k - 1]))) __builtin_trap();
    return;
  }
  FuelMap m;
  try {
    m = io::parse_fuel_map_csv(text, "fuzz_fuel_map.csv");
  } catch (const io::ProblemError&) {
    return;
  }
  m.validate("fuzz fuel map");  // what the reader accepted is a valid map
  EngineDynamics e;
  e.full_load = PiecewiseLinear{{m.speed.front(), m.speed.back()}, {m.torque.back(), m.torque.back()}};
  e.drag = PiecewiseLinear{{0.0}, {0.0}};
  try {
    io::check_fuel_map(m, e, "fuzz_fuel_map.csv");
  } catch (const io::ProblemError&) {
    return;
  }
  e.fuel_map = m;
  if (m.speed.size() * m.torque.size() > 4096) return;  // the line's search is O(powers × speeds)
  OperatingLine l;
  try {
    l = min_fuel_line(e, m.speed.front(), m.speed.back(), 11, (m.speed.back() - m.speed.front()) / 200);
  } catch (const std::invalid_argument&) {
    return;  // no power within the map (a map of zero torques)
  }
  for (std::size_t k = 0; k < l.power.size(); ++k)
    if (!std::isfinite(l.fuel_rate[k]) || !(l.speed[k] >= m.speed.front() && l.speed[k] <= m.speed.back()) ||
        !(l.torque[k] >= m.torque.front() - 1e-9 * std::abs(m.torque.front()) && l.torque[k] <= m.torque.back() * (1 + 1e-9) + 1e-12))
      __builtin_trap();
}

}  // namespace hmt::fuzz

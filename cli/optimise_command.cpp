// `hmt optimise PROBLEM.toml [--solver ipopt|nlopt|nlopt:ALG] [--starts N] [--seed S]`:
// the best design of a design problem, against its base design, with every constraint.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <optional>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "hmt/parallel.hpp"
#include "interrupt.hpp"
#include "ranks.hpp"
#include "hmt/design/cycle_evaluator.hpp"
#include "hmt/design/optimise.hpp"
#include "hmt/io/design_problem.hpp"
#include "hmt/io/gnuplot.hpp"
#include "hmt/units.hpp"

namespace hmt::cli {
namespace {

struct OptimiseArgs {
  std::string problem;
  std::string solver;  // empty: the problem's [solver] name
  std::string method;  // cycle designs: empty, the problem's [simulation] method
  int starts = 0;      // 0: the problem's
  long long seed = -1;
  int max_evaluations = -1;
  std::string format = "text";
  std::string out_dir = "out";
  bool plot = true;
  bool quiet = false;
  int threads = 0;  // layout searches: 0 = all cores (the result does not depend on it)
  bool writer = true;  // false on MPI ranks other than 0: no files, no report
};

using io::number_or_null;

// Every parameter (free or fixed) of a design, by name, in the units of the file; and the
// derived ratio and lockup speed.
nlohmann::json design_json(const design::DesignProblem& p, const std::vector<double>& x) {
  const auto v = p.space.values(x.data());
  nlohmann::json j = nlohmann::json::object();
  for (int k = 0; k < design::kParameters; ++k) j[p.space.vars[k].name] = v[k];
  if (p.space.planetary) {
    const auto& f = p.space.free;
    const auto it = std::find(f.begin(), f.end(), design::kPlanetaryRatio);
    j["planetary_ratio"] = it != f.end() ? x[std::size_t(it - f.begin())] : p.space.vars[design::kPlanetaryRatio].base;
  }
  return j;
}

nlohmann::json derived_json(const design::DesignProblem& p, const std::vector<double>& x) {
  const auto v = p.space.values(x.data());
  const double R = design::lockup_ratio_of<double>(p.space, v);
  nlohmann::json j;
  if (p.space.by_lockup) j[p.space.output_coupled ? "k_mp" : "k_m"] = p.space.output_coupled ? v[0] / R : R;
  else j["lockup_ratio"] = R;
  j["lockup_speed_kmh"] = R * p.req.lockup_engine_speed * p.wheel_radius / v[5] / units::kmh;
  j["size_cm3"] = v[3] + v[4];
  return j;
}

nlohmann::json points_json(const design::DutyEvaluator& ev, const std::vector<double>& x) {
  const design::DesignProblem& p = ev.problem();
  std::vector<design::DutyPoint> all = p.duty;
  all.insert(all.end(), p.req.points.begin(), p.req.points.end());
  const auto ops = ev.points(x.data());
  nlohmann::json a = nlohmann::json::array();
  for (std::size_t i = 0; i < ops.size(); ++i) {
    const auto& o = ops[i];
    a.push_back({{"label", all[i].label}, {"v_kmh", all[i].v / units::kmh}, {"F_kN", all[i].F / units::kN},
                 {"weight", all[i].weight}, {"engine_rpm", all[i].omega_e / units::rpm}, {"status", status_text(int(o.status))},
                 {"eta", number_or_null(o.eta)}, {"P_in_kW", number_or_null(o.P_in / units::kW)},
                 {"P_loss_kW", number_or_null(o.P_loss / units::kW)}, {"P_h_ratio", number_or_null(o.P_h_ratio)},
                 {"dp_bar", number_or_null(o.dp / units::bar)}, {"eps_1", number_or_null(o.eps_1)},
                 {"eps_2", number_or_null(o.eps_2)}, {"pump_rpm", number_or_null(o.omega_1 / units::rpm)},
                 {"motor_rpm", number_or_null(o.omega_2 / units::rpm)}});
  }
  return a;
}

// Efficiency and P_h/P_in against speed, base and optimum, at the duty's mean force;
// the duty points marked. Returns the PNG or sets why.
std::string plot_design(const OptimiseArgs& a, const design::DutyEvaluator& ev_base, const design::DutyEvaluator& ev,
                        const std::vector<double>& x_base, const std::vector<double>& x_opt,
                        const std::vector<design::ParetoPoint>& front, std::vector<std::string>& pngs, std::string& why) {
  if (!io::gnuplot_found(why)) return "";
  const design::DesignProblem& p = ev.problem();
  const std::string prefix = io::output_prefix(a.out_dir, a.problem);
  double fw = 0, w = 0, vmax = 0, vmin = 1e9;
  for (const auto& d : p.duty) {
    fw += d.weight * d.F;
    w += d.weight;
    vmax = std::max(vmax, d.v);
    vmin = std::min(vmin, d.v);
  }
  for (const auto& d : p.req.points) vmax = std::max(vmax, d.v);
  const double F = fw / w;
  std::ofstream dat(prefix + "_design.dat");
  dat << fmt::format("# speed sweep at the duty's mean tractive force {:.2f} kN: v_kmh eta P_h_ratio (base, optimum)\n", F / units::kN);
  for (const auto* x : {&x_base, &x_opt}) {
    const design::DesignProblem& q = x == &x_base ? ev_base.problem() : p;
    const auto v = q.space.values(x->data());
    const Transmission<double> t = design::make_transmission<double>(q.space, q.base, v);
    for (int i = 0; i <= 80; ++i) {
      const double speed = 0.5 * vmin + (1.05 * vmax - 0.5 * vmin) * i / 80.0;
      const auto o = solve_inverse<double>(t, p.req.lockup_engine_speed, speed * v[5] / p.wheel_radius, Load::output_torque,
                                           F * p.wheel_radius / v[5], design::design_solver_options());
      const bool ok = !(int(o.status) & status::unsolved);
      dat << fmt::format("{:.5g} {} {}\n", speed / units::kmh, ok ? fmt::format("{:.6g}", o.eta) : "NaN",
                         ok ? fmt::format("{:.6g}", o.P_h_ratio) : "NaN");
    }
    dat << "\n\n";
  }
  for (const auto* x : {&x_base, &x_opt}) {
    const auto ops = (x == &x_base ? ev_base : ev).points(x->data());
    for (std::size_t i = 0; i < p.duty.size(); ++i)
      dat << fmt::format("{:.5g} {:.6g} {:.6g}\n", p.duty[i].v / units::kmh, ops[i].eta, ops[i].P_h_ratio);
    dat << "\n\n";
  }
  dat.close();
  const std::string png = prefix + "_design.png";
  std::ofstream gp(prefix + "_design.gp");
  gp << "set terminal pngcairo size 1100,480 font 'sans,11'\nset output '" << png << "'\nset multiplot layout 1,2\nset grid\n"
     << "set xlabel 'vehicle speed [km/h]'\nset key bottom right\n"
     << fmt::format("set title \"Efficiency at {:.1f} kN (lines), at the duty points (markers)\" noenhanced\n", F / units::kN)
     << "set ylabel 'transmission efficiency'\nset yrange [0:1]\n"
     << fmt::format("plot '{0}_design.dat' index 0 using 1:2 with lines lw 2 lc 8 title 'base', "
                    "'' index 1 using 1:2 with lines lw 2 lc 7 title 'optimum', "
                    "'' index 2 using 1:2 with points pt 6 ps 1.2 lc 8 title 'base, duty', "
                    "'' index 3 using 1:2 with points pt 7 ps 1.2 lc 7 title 'optimum, duty'\n",
                    prefix)
     << "set title 'Hydrostatic power share P_h/P_in' noenhanced\nset ylabel 'P_h / P_in' noenhanced\nset yrange [*:*]\n"
     << fmt::format("plot '{0}_design.dat' index 0 using 1:3 with lines lw 2 lc 8 title 'base', "
                    "'' index 1 using 1:3 with lines lw 2 lc 7 title 'optimum', "
                    "'' index 2 using 1:3 with points pt 6 ps 1.2 lc 8 notitle, "
                    "'' index 3 using 1:3 with points pt 7 ps 1.2 lc 7 notitle\n",
                    prefix)
     << "unset multiplot\n";
  if (!front.empty()) {
    std::ofstream pd(prefix + "_pareto.csv");
    pd << "size_cm3,loss_kW,status\n";
    for (const auto& q : front) pd << fmt::format("{:.6g},{:.6g},{}\n", q.size_cm3, q.loss_kW, design::to_string(q.status));
    pd.close();
    gp << fmt::format("set terminal pngcairo size 700,500 font 'sans,11'\nset output '{0}_pareto.png'\nset datafile separator ','\n"
                      "set title 'Pareto front: duty loss against installed size' noenhanced\nset key off\n"
                      "set xlabel 'V_1 + V_2 [cm³/rev]' noenhanced\nset ylabel 'duty-weighted loss [kW]'\nset yrange [*:*]\n"
                      "plot '{0}_pareto.csv' every ::1 using 1:2 with linespoints pt 7 lw 2\n",
                      prefix);
  }
  gp.close();
  if (!io::run_gnuplot(prefix + "_design.gp", why)) return "";
  pngs.push_back(png);
  if (!front.empty()) pngs.push_back(prefix + "_pareto.png");
  return png;
}

// The fields of every optimum record, duty or cycle design.
nlohmann::json optimum_json(const OptimiseArgs& a, const design::DesignProblem& p, const design::RunResult& r,
                            const design::SolverSpec& spec) {
  nlohmann::json j;
  j["problem"] = a.problem;
  j["name"] = p.name;
  j["status"] = design::to_string(r.status);
  j["solver"] = r.solver;
  j["solver_status"] = r.solver_status;
  if (r.status == design::RunStatus::evaluation_error) j["error"] = r.error;
  j["objective"] = r.eval.solved ? nlohmann::json(r.eval.objective) : nlohmann::json(nullptr);
  j["loss_kW"] = number_or_null(r.eval.loss_kW);
  j["size_cm3"] = number_or_null(r.eval.size_cm3);
  j["design"] = design_json(p, r.x);
  j["derived"] = derived_json(p, r.x);
  nlohmann::json cs = nlohmann::json::array();
  for (const auto& c : r.constraints)
    cs.push_back({{"name", c.name}, {"value", c.value}, {"bound", c.bound}, {"unit", c.unit}, {"sense", c.upper ? "<=" : ">="},
                  {"active", c.active}, {"satisfied", c.g <= design::kFeasibilityTolerance}});
  j["constraints"] = cs;
  j["diagnosis"] = r.diagnosis;
  j["evaluations"] = r.evaluations;
  j["gradient_evaluations"] = r.gradient_evaluations;
  j["iterations"] = r.iterations;
  j["starts"] = spec.starts;
  j["seed"] = spec.seed;
  j["best_start"] = r.best_start;
  j["wall_s"] = r.wall_s;
  j["evaluator_s"] = r.evaluator_s;  // of wall_s, inside the model
  return j;
}

// Writes DIR/STEM_optimum.json; the path, or nullopt (said on stderr) when it cannot.
std::optional<std::string> write_optimum(const OptimiseArgs& a, const nlohmann::json& j) {
  const std::string path = io::output_prefix(a.out_dir, a.problem) + "_optimum.json";
  if (!a.writer) return path;
  std::ofstream out(path);
  out << j.dump(1) << "\n";
  if (!out.good()) {
    std::cerr << "hmt optimise: " << path << ": cannot write the file\n";
    return std::nullopt;
  }
  return path;
}

int exit_code(const design::RunResult& r, bool interrupted, bool failed_after) {
  return interrupted || r.status == design::RunStatus::interrupted ? kExitInterrupted
         : r.is_success() && !failed_after                         ? 0
         : r.status == design::RunStatus::infeasible               ? kExitInfeasible
                                                                   : kExitFailure;
}

// After the record is written: an evaluation error on stderr, then the JSON on stdout
// (--format json) or the text report's head (name, description, status; the error of a failed
// run). Returns the exit code where the report ends, nullopt where the text report goes on.
std::optional<int> report_head(const OptimiseArgs& a, const design::DesignProblem& p, const design::RunResult& r,
                               const nlohmann::json& j, int code) {
  const bool failed = r.status == design::RunStatus::evaluation_error;
  if (failed) std::cerr << "hmt optimise: " << one_line(r.error) << "\n";
  if (a.format == "json") {
    std::cout << j.dump(1) << "\n";
    return code;
  }
  if (a.quiet && code == 0) return 0;
  std::cout << fmt::format("hmt optimise — {}\n{}\n\n", p.name.empty() ? a.problem : p.name, p.description);
  std::cout << fmt::format("  status     {}   ({}; {})\n", design::to_string(r.status), r.solver, r.solver_status);
  if (failed) {
    std::cout << "  error      " << one_line(r.error) << "\n";
    return code;
  }
  return std::nullopt;
}

// A design judged on a work cycle: the cycle evaluator, the same solvers, a report of the
// cycle figures of the base design and the optimum.
int run_cycle_design(const OptimiseArgs& a, const io::DesignFile& file, const design::SolverSpec& spec) {
  design::DesignProblem p = file.problem;
  if (!a.method.empty()) {
    if (a.method == "quasi_static" && !p.cycle->cycle.trace) {
      std::cerr << "hmt optimise: " << a.problem << ": --method quasi_static: the quasi-static mode works a trace back to the "
                   "engine; this cycle has none\n";
      return kExitBadInput;
    }
    p.cycle->options.method = a.method == "quasi_static" ? SimulationOptions::Method::quasi_static : SimulationOptions::Method::dynamic;
  }
  const bool quasi_static = p.cycle->options.method == SimulationOptions::Method::quasi_static;
  std::optional<design::CycleEvaluator> ev;
  // A quasi-static search is verified on the dynamic model: the base and the optimum run again.
  design::DesignProblem p_dyn = p;
  p_dyn.cycle->options.method = SimulationOptions::Method::dynamic;
  std::optional<design::CycleEvaluator> ev_dyn;
  try {
    ev.emplace(p, p.objective);
    if (quasi_static) ev_dyn.emplace(p_dyn, p.objective);
  } catch (const std::invalid_argument& e) {
    std::cerr << "hmt optimise: " << a.problem << ": " << e.what() << "\n";
    return kExitBadInput;
  }
  const std::vector<double> x_base = p.space.base_point();
  const design::Evaluation base = ev->evaluate(x_base.data(), false);
  design::RunResult r;
  try {
    r = design::optimise(*ev, p.space, spec);
  } catch (const std::invalid_argument& e) {
    std::cerr << "hmt optimise: " << e.what() << "\n";
    return kExitBadInput;
  }
  const bool base_ok = base.feasible();
  const std::vector<std::string> names = ev->figure_names();
  const auto figures = [&](const design::Evaluation& e) {
    nlohmann::json j = nlohmann::json::object();
    for (std::size_t k = 0; k < names.size() && k < e.figures.size(); ++k) j[names[k]] = e.figures[k];
    return j;
  };
  nlohmann::json j = optimum_json(a, p, r, spec);
  const design::CycleObjective co = p.cycle->objective;
  j["objective_kind"] = p.objective == design::Objective::size ? "size_cm3"
                        : co == design::CycleObjective::loss   ? "cycle_loss_kJ"
                        : co == design::CycleObjective::fuel   ? "fuel_g"
                                                               : "engine_energy_kJ";
  j["baseline_objective"] = base.solved ? nlohmann::json(base.objective) : nlohmann::json(nullptr);
  j["baseline_feasible"] = base_ok;
  j["baseline_design"] = design_json(p, x_base);
  j["cycle"] = {{"t_end_s", p.cycle->cycle.t_end}, {"step_s", p.cycle->options.integrator.step},
                {"method", quasi_static ? "quasi_static" : "dynamic"},
                {"optimum", r.eval.solved ? figures(r.eval) : nlohmann::json(nullptr)},
                {"baseline", base.solved ? figures(base) : nlohmann::json(nullptr)}};
  design::Evaluation base_dyn, opt_dyn;
  if (quasi_static) {
    base_dyn = ev_dyn->evaluate(x_base.data(), false);
    opt_dyn = ev_dyn->evaluate(r.x.data(), false);
    j["cycle"]["dynamic_check"] = {{"optimum", opt_dyn.solved ? figures(opt_dyn) : nlohmann::json(nullptr)},
                                   {"baseline", base_dyn.solved ? figures(base_dyn) : nlohmann::json(nullptr)},
                                   {"optimum_feasible", opt_dyn.feasible()}};
  }
  j["inputs"] = file.echo;
  const std::optional<std::string> json_path = write_optimum(a, j);
  if (!json_path) return kExitFailure;
  const int code = exit_code(r, false, false);
  if (const std::optional<int> end = report_head(a, p, r, j, code)) return *end;
  std::cout << fmt::format("  runs       {} start{}, best from start {}; {} cycle runs + {} with gradients, "
                           "{:.3f} s ({:.3f} s in the model)\n",
                           spec.starts, spec.starts > 1 ? "s" : "", r.best_start, r.evaluations, r.gradient_evaluations, r.wall_s,
                           r.evaluator_s);
  if (quasi_static)
    std::cout << fmt::format("  cycle      {:.1f} s, searched quasi-static on the trace's grid, verified dynamic at a {:.3g} s step\n\n",
                             p.cycle->cycle.t_end, p.cycle->options.integrator.step);
  else
    std::cout << fmt::format("  cycle      {:.1f} s at a {:.3g} s step\n\n", p.cycle->cycle.t_end, p.cycle->options.integrator.step);
  if (quasi_static)
    std::cout << fmt::format("  {:<40} {:>12} {:>12} {:>12} {:>12}\n", "", "base", "optimum", "base (dyn.)", "opt. (dyn.)");
  else
    std::cout << fmt::format("  {:<40} {:>12} {:>12}\n", "", "base", "optimum");
  for (std::size_t k = 0; k < names.size(); ++k) {
    const auto cell = [&](const design::Evaluation& e) {
      return e.solved && k < e.figures.size() ? fmt::format("{:.5g}", e.figures[k]) : std::string("-");
    };
    if (quasi_static)
      std::cout << fmt::format("  {:<40} {:>12} {:>12} {:>12} {:>12}\n", names[k], cell(base), cell(r.eval), cell(base_dyn),
                               cell(opt_dyn));
    else
      std::cout << fmt::format("  {:<40} {:>12} {:>12}\n", names[k], cell(base), cell(r.eval));
  }
  if (quasi_static && opt_dyn.solved && base_dyn.solved)
    std::cout << fmt::format("  on the dynamic model the optimum {} the base design by {:+.2f} %{}\n",
                             opt_dyn.objective <= base_dyn.objective ? "improves on" : "does not improve on",
                             100.0 * (opt_dyn.objective / base_dyn.objective - 1.0),
                             opt_dyn.feasible() ? "" : " (and does not meet every constraint there)");
  if (base.solved && !base_ok) std::cout << "  (the base design does not meet every constraint)\n";
  std::cout << "\n  parameter                    base       optimum   bounds\n";
  const auto vb = p.space.values(x_base.data()), vo = p.space.values(r.x.data());
  for (int k = 0; k < design::kParameters; ++k) {
    const auto& v = p.space.vars[k];
    std::cout << fmt::format("  {:<24} {:>10.5g} {:>13.5g}   {}\n", v.name, vb[k], vo[k],
                             v.free ? fmt::format("[{:g}, {:g}]", v.lower, v.upper) : "fixed");
  }
  std::cout << "\n  constraints:\n";
  for (const auto& c : r.constraints)
    std::cout << fmt::format("    {:<24} {:>10.4g} {} {:.4g} {}{}\n", c.name, c.value, c.upper ? "<=" : ">=", c.bound, c.unit,
                             c.active ? "  (binding)" : "");
  if (r.constraints.empty()) std::cout << "    none\n";
  for (const auto& dgn : r.diagnosis) std::cout << "  not met: " << dgn << "\n";
  std::cout << "\n  wrote " << *json_path << "\n";
  return code;
}

// A layout design ([topology]): the integer search with the continuous variables per
// combination (layout_design.hpp); the start design, the optimum, the search's figures and
// what it guarantees, the target table (shift_targets) or the duty points (duty_loss).
int run_layout_design(const OptimiseArgs& a, const io::DesignFile& file, const design::SolverSpec& spec) {
  const design::LayoutDesignProblem& L = *file.layout;
  design::LayoutSearchResult res;
  try {
    res = design::layout_search(L, spec, a.threads);
  } catch (const std::invalid_argument& e) {
    std::cerr << "hmt optimise: " << a.problem << ": " << e.what() << "\n";
    return kExitBadInput;
  }
  std::vector<double> x0;
  for (const auto& v : L.vars) x0.push_back(v.var.start);
  const std::vector<double> xb = res.best.x.empty() ? x0 : res.best.x;
  // A design's evaluation: the integers fixed at its values, its continuous ones as free.
  const auto continuous = [&](const std::vector<double>& all) {
    std::vector<double> c;
    for (std::size_t k = 0; k < L.vars.size(); ++k)
      if (!L.vars[k].integer) c.push_back(all[k]);
    return c;
  };
  const design::LayoutEvaluator start_ev(L, x0), best_ev(L, xb);
  const design::Evaluation e0 = start_ev.evaluate(continuous(x0).data(), false);
  const design::Evaluation eb = best_ev.evaluate(continuous(xb).data(), false);
  const design::RunResult& r = res.run;
  const bool ok = res.best.status == design::RunStatus::success || res.best.status == design::RunStatus::max_evaluations ||
                  res.best.status == design::RunStatus::solver_failure;
  const bool interrupted = spec.cancel && spec.cancel->load();
  const int code = interrupted ? kExitInterrupted : ok && r.status == design::RunStatus::success ? 0 : ok ? kExitFailure : kExitInfeasible;
  const double to_kmh = L.omega_e * L.wheel_radius / L.final_drive / units::kmh;
  nlohmann::json j;
  j["command"] = "optimise";
  j["problem"] = a.problem;
  j["name"] = L.name;
  j["source"] = L.source;
  j["kind"] = "layout";
  j["objective_kind"] = L.objective == design::LayoutObjective::shift_targets ? "shift_targets"
                        : L.objective == design::LayoutObjective::size        ? "size_cm3"
                                                                              : "duty_loss_kW";
  j["status"] = interrupted ? "interrupted" : ok ? design::to_string(r.status) : "infeasible";
  j["solver"] = spec.solver.name();
  j["objective"] = ok ? nlohmann::json(eb.objective) : nlohmann::json(nullptr);
  j["start_objective"] = e0.solved ? nlohmann::json(e0.objective) : nlohmann::json(nullptr);
  nlohmann::json design = nlohmann::json::object(), start = nlohmann::json::object(), vars = nlohmann::json::array();
  for (std::size_t k = 0; k < L.vars.size(); ++k) {
    const auto& v = L.vars[k];
    design[v.var.name] = xb[k];
    start[v.var.name] = x0[k];
    vars.push_back({{"name", v.var.name}, {"min", v.var.lower}, {"max", v.var.upper}, {"integer", v.integer}, {"multiple_of", v.step}});
  }
  j["design"] = design;
  j["start_design"] = start;
  j["variables"] = vars;
  nlohmann::json top = nlohmann::json::array();
  for (const auto& c : res.top) {
    nlohmann::json d = nlohmann::json::object();
    for (std::size_t k = 0; k < L.vars.size(); ++k) d[L.vars[k].var.name] = c.x[k];
    top.push_back({{"objective", c.objective}, {"design", d}});
  }
  // The best combination's final run: what its solver said (and whether the incumbent rule acted).
  j["solver_status"] = res.run.solver_status;
  j["search"] = {{"combinations", res.combinations}, {"skipped_not_assembling", res.skipped}, {"evaluations", res.evaluations},
                 {"wall_s", res.wall_s}, {"threads", resolve_threads(a.threads)}, {"guarantee", res.guarantee}, {"best", top}};
  // The target points (both designs) and the constraints at the optimum.
  nlohmann::json pts = nlohmann::json::array();
  if (L.objective == design::LayoutObjective::shift_targets) {
    const auto pb = design::target_points(L, design::layout_values(L, xb.data()));
    const auto p0 = design::target_points(L, design::layout_values(L, x0.data()));
    for (std::size_t i = 0; i < pb.ratio.size(); ++i) {
      const std::string what = i == 0 ? "range " + L.base.ranges.front().name + " at rest"
                               : i + 1 == pb.ratio.size() ? "range " + L.base.ranges.back().name + " at the top target"
                                                          : "shift " + L.base.ranges[i - 1].name + " → " + L.base.ranges[i].name;
      pts.push_back({{"point", what}, {"target_kmh", L.target_ratio[i] * to_kmh}, {"target_eps_1", L.target_eps_1[i]},
                     {"v_kmh", number_or_null(pb.ratio[i] * to_kmh)}, {"eps_1", number_or_null(pb.eps_1[i])},
                     {"start_v_kmh", number_or_null(p0.ratio[i] * to_kmh)}, {"start_eps_1", number_or_null(p0.eps_1[i])}});
    }
  }
  if (L.objective != design::LayoutObjective::shift_targets && ok) {
    const auto solved = best_ev.points(continuous(xb).data());
    std::vector<design::DutyPoint> all = L.duty;
    all.insert(all.end(), L.requirements.begin(), L.requirements.end());
    for (std::size_t i = 0; i < solved.size(); ++i) {
      const auto& [op, range] = solved[i];
      const bool u = int(op.status) & status::unsolved;
      pts.push_back({{"label", all[i].label}, {"v_kmh", all[i].v / units::kmh}, {"F_kN", all[i].F / units::kN}, {"weight", all[i].weight},
                     {"range", range}, {"status", status_text(int(op.status))}, {"eta", u ? nlohmann::json(nullptr) : nlohmann::json(op.eta)},
                     {"P_loss_kW", u ? nlohmann::json(nullptr) : nlohmann::json((op.P_in - op.P_out) / units::kW)},
                     {"dp_bar", u ? nlohmann::json(nullptr) : nlohmann::json(op.dp / units::bar)},
                     {"eps_1", u ? nlohmann::json(nullptr) : nlohmann::json(op.eps_1)},
                     {"eps_2", u ? nlohmann::json(nullptr) : nlohmann::json(op.eps_2)}});
    }
  }
  j["points"] = pts;
  nlohmann::json cons = nlohmann::json::array();
  const auto& info = best_ev.constraints();
  for (std::size_t i = 0; i < info.size() && i < eb.g.size(); ++i)
    cons.push_back({{"name", info[i].name}, {"unit", info[i].unit}, {"value", eb.value[i]}, {"bound", eb.bound[i]},
                    {"upper", info[i].upper}, {"g", eb.g[i]}});
  j["constraints"] = cons;
  j["inputs"] = file.echo;
  const std::optional<std::string> json_path = write_optimum(a, j);
  if (!json_path) return kExitFailure;
  if (a.format == "json") {
    std::cout << j.dump(1) << "\n";
    return code;
  }
  if (a.quiet && code == 0) return code;
  std::cout << fmt::format("hmt optimise — {}\n{}\n\n", L.name.empty() ? a.problem : L.name, L.description);
  std::cout << fmt::format("  status     {}   (layout search; inner solver {}{})\n", j["status"].get<std::string>(), spec.solver.name(),
                           res.run.solver_status.empty() ? "" : ": " + res.run.solver_status);
  std::cout << fmt::format("  objective  {}: {} (start design: {})\n", j["objective_kind"].get<std::string>(),
                           ok ? fmt::format("{:.6g}", eb.objective) : "-", e0.solved ? fmt::format("{:.6g}", e0.objective) : "no solution");
  std::cout << fmt::format("  search     {} combinations, {} lattice points that cannot assemble skipped, {} evaluations, {:.2f} s on {} threads\n",
                           res.combinations, res.skipped, res.evaluations, res.wall_s, resolve_threads(a.threads));
  std::cout << "             " << res.guarantee << "\n\n";
  std::cout << "  variable                         start      optimum   bounds\n";
  for (std::size_t k = 0; k < L.vars.size(); ++k) {
    const auto& v = L.vars[k];
    std::cout << fmt::format("  {:<28} {:>10.5g} {:>12.5g}   [{:g}, {:g}]{}\n", v.var.name, x0[k], xb[k], v.var.lower, v.var.upper,
                             v.integer ? fmt::format(", multiples of {}", v.step) : "");
  }
  if (!pts.empty() && L.objective != design::LayoutObjective::shift_targets) {
    std::cout << "\n  duty point                           weight  range      eta   P_loss kW   Δp bar   eps_1   eps_2  status\n";
    for (const auto& q : pts) {
      const auto n = [](const nlohmann::json& x, const char* f) { return x.is_null() ? std::string("-") : fmt::format(fmt::runtime(f), x.get<double>()); };
      std::cout << fmt::format("  {:>6.2f} km/h {:>6.2f} kN {:<14} {:>6.3f}  {:<7} {:>6} {:>10} {:>8} {:>7} {:>7}  {}\n", q["v_kmh"].get<double>(),
                               q["F_kN"].get<double>(), q["label"].get<std::string>(), q["weight"].get<double>(), q["range"].get<std::string>(),
                               n(q["eta"], "{:.4f}"), n(q["P_loss_kW"], "{:.2f}"), n(q["dp_bar"], "{:.0f}"), n(q["eps_1"], "{:.3f}"),
                               n(q["eps_2"], "{:.3f}"), q["status"].get<std::string>());
    }
  }
  if (!pts.empty() && L.objective == design::LayoutObjective::shift_targets) {
    std::cout << "\n  point                          target km/h   eps_1   |  start km/h   eps_1  |  optimum km/h   eps_1\n";
    for (const auto& q : pts) {
      const auto n = [](const nlohmann::json& x, const char* f) { return x.is_null() ? std::string("-") : fmt::format(fmt::runtime(f), x.get<double>()); };
      std::cout << fmt::format("  {:<30} {:>11.2f} {:>7.3f}   | {:>11} {:>7} | {:>13} {:>7}\n", q["point"].get<std::string>(),
                               q["target_kmh"].get<double>(), q["target_eps_1"].get<double>(), n(q["start_v_kmh"], "{:.2f}"),
                               n(q["start_eps_1"], "{:.3f}"), n(q["v_kmh"], "{:.2f}"), n(q["eps_1"], "{:.3f}"));
    }
  }
  if (!cons.empty()) {
    std::cout << "\n  constraints at the optimum:\n";
    for (const auto& c : cons)
      std::cout << fmt::format("    {:<40} {:>10.4g} {} {:.4g} {}\n", c["name"].get<std::string>(), c["value"].get<double>(),
                               c["upper"].get<bool>() ? "<=" : ">=", c["bound"].get<double>(), c["unit"].get<std::string>());
  }
  if (res.top.size() > 1) {
    std::cout << "\n  next best combinations:\n";
    for (std::size_t i = 1; i < std::min<std::size_t>(res.top.size(), 5); ++i) {
      std::string d;
      for (std::size_t k = 0; k < L.vars.size(); ++k) d += fmt::format("{}{} = {:.5g}", k ? ", " : "", L.vars[k].var.name, res.top[i].x[k]);
      std::cout << fmt::format("    {:.6g}: {}\n", res.top[i].objective, d);
    }
  }
  std::cout << "\n  wrote " << *json_path << "\n";
  return code;
}

// std::cout goes nowhere while one lives (the MPI ranks other than 0).
class MutedStdout {
 public:
  explicit MutedStdout(bool mute) : old_(mute ? std::cout.rdbuf(nullptr) : nullptr), mute_(mute) {}
  ~MutedStdout() {
    if (mute_) {
      std::cout.rdbuf(old_);
      std::cout.clear();
    }
  }
  MutedStdout(const MutedStdout&) = delete;
  MutedStdout& operator=(const MutedStdout&) = delete;

 private:
  std::streambuf* old_;
  bool mute_;
};

int run_optimise(const OptimiseArgs& args) {
  // Under mpirun every rank runs this on the same problem, sharing the starts, the tooth pairs
  // and a layout search's lattice (design::WorkShare: the same result as one process); rank 0
  // alone reports and writes.
  const Ranks& ranks = Ranks::world();
  OptimiseArgs a = args;
  if (!ranks.root()) {
    a.quiet = true;
    a.plot = false;
    a.writer = false;
  }
  const MutedStdout muted(!ranks.root());
  io::DesignFile file;
  try {
    file = io::load_design_problem(a.problem);
  } catch (const io::ProblemError& e) {
    std::cerr << "hmt optimise: " << e.what() << "\n";
    return kExitBadInput;
  }
  const design::DesignProblem& p0 = file.problem;
  design::SolverSpec spec;
  try {
    spec.solver = design::SolverChoice::parse(a.solver.empty() ? file.solver.name : a.solver);
  } catch (const OptionError& e) {
    std::cerr << "hmt optimise: " << (a.solver.empty() ? a.problem + ": [solver] name: " : std::string("--solver: ")) << e.what() << "\n";
    return kExitBadInput;
  }
  spec.starts = a.starts > 0 ? a.starts : file.solver.starts;
  spec.seed = a.seed >= 0 ? unsigned(a.seed) : file.solver.seed;
  spec.max_evaluations = a.max_evaluations >= 0 ? a.max_evaluations : file.solver.max_evaluations;
  if (!a.quiet) spec.progress = [](const std::string& s) { std::cerr << "hmt optimise: " << s << "\n"; };
  spec.cancel = interrupt_flag();
  if (ranks.size() > 1)
    spec.share = {ranks.rank(), ranks.size(), [&ranks](const std::string& mine) { return ranks.allgather(mine); }};
  if (p0.cycle) return run_cycle_design(a, file, spec);
  if (file.layout) return run_layout_design(a, file, spec);
  // The base design is the machine as given (a planetary by teeth replaces its ratios).
  design::DesignProblem base_problem = p0;
  if (base_problem.space.planetary) {
    base_problem.space.planetary.reset();
    auto& fr = base_problem.space.free;
    fr.erase(std::remove(fr.begin(), fr.end(), design::kPlanetaryRatio), fr.end());
  }
  const design::DutyEvaluator ev_base(base_problem, base_problem.objective, std::nullopt, false);  // the exact model, as the optimum
  const std::vector<double> x_base = base_problem.space.base_point();
  const design::Evaluation base = ev_base.evaluate(x_base.data(), false);
  design::RunResult r;
  std::vector<design::ParetoPoint> front;
  design::ParetoFront pareto;
  design::DesignProblem p = p0;  // the problem the optimum is reported in (teeth: the ratio fixed)
  std::optional<design::ToothResult> teeth;
  try {
    if (p0.space.planetary && p0.space.planetary->integer) {
      teeth = design::optimise_teeth(p0, spec);
      r = teeth->best;
      p = teeth->problem;
    } else {
      const design::DutyEvaluator ev0(p0, p0.objective);
      r = design::optimise(ev0, p0.space, spec);
    }
    if (p.pareto_points >= 3 && r.is_success()) {
      pareto = design::pareto_front(p, spec, p.pareto_points);
      front = pareto.points;
    }
  } catch (const std::invalid_argument& e) {
    std::cerr << "hmt optimise: " << e.what() << "\n";
    return kExitBadInput;
  }
  // The exact-model optimum from the smoothed one; the smoothed objective is kept beside it.
  std::optional<design::ExactOptimum> exact_opt;
  const double smoothed_objective = r.eval.solved ? r.eval.objective : std::numeric_limits<double>::quiet_NaN();
  if (r.eval.solved && r.x.size() == std::size_t(p.space.n_free()) &&
      (r.is_success() || r.status == design::RunStatus::max_evaluations || r.status == design::RunStatus::solver_failure)) {
    exact_opt = design::exact_optimum(p, r, spec);
    const design::DutyEvaluator exact_ev(p, p.objective, std::nullopt, false);
    r.x = exact_opt->x;
    r.eval = exact_opt->eval;
    r.constraints = design::constraint_report(exact_ev, r.eval);
    if (!(r.eval.feasible())) {
      r.status = design::RunStatus::infeasible;  // the smoothed optimum does not hold on the exact model
      r.diagnosis.push_back("the smoothed optimum violates the exact model's constraints, and the exact polish found no feasible design");
    }
  }
  const design::DutyEvaluator ev(p, p.objective, std::nullopt, !exact_opt);
  std::vector<std::string> pngs;
  std::string why;
  const bool failed = r.status == design::RunStatus::evaluation_error;
  if (a.plot && !failed)
    plot_design(a, ev_base, ev, x_base,
                r.status == design::RunStatus::infeasible || r.x.size() != std::size_t(p.space.n_free()) ? p.space.start() : r.x,
                front, pngs, why);
  if (!why.empty() && !a.quiet) std::cerr << "hmt optimise: " << why << "\n";

  const bool base_ok = base.feasible();
  nlohmann::json j = optimum_json(a, p, r, spec);
  j["objective_kind"] = p.objective == design::Objective::loss ? "loss_kW" : p.objective == design::Objective::size ? "size_cm3" : "weighted";
  j["baseline_objective"] = base.solved ? nlohmann::json(base.objective) : nlohmann::json(nullptr);
  j["baseline_feasible"] = base_ok;
  // objective: the exact model's (the polished design); objective_smoothed: the smoothed run's.
  const design::DutyEvaluator exact(p, p.objective, std::nullopt, false);
  const design::Evaluation ex = failed ? design::Evaluation{} : exact.evaluate(r.x.data(), false);
  j["objective_exact_model"] = ex.solved ? nlohmann::json(ex.objective) : nlohmann::json(nullptr);
  j["objective_smoothed"] = number_or_null(smoothed_objective);
  if (exact_opt)
    j["exact_model"] = {{"moved", exact_opt->moved},
                        {"smoothed_optimum_exact_objective", number_or_null(exact_opt->start_exact_objective)},
                        {"polish_status", design::to_string(exact_opt->polish_status)},
                        {"kinks", exact_opt->kinks}};
  j["baseline_design"] = design_json(base_problem, x_base);
  if (teeth) {
    j["design"]["sun_teeth"] = teeth->sun;
    j["design"]["ring_teeth"] = teeth->ring;
    nlohmann::json tried = nlohmann::json::array();
    for (const auto& c : teeth->tried)
      tried.push_back({{"sun_teeth", c.sun}, {"ring_teeth", c.ring}, {"ratio", double(c.ring) / c.sun},
                       {"objective", number_or_null(c.objective)}, {"status", design::to_string(c.status)}});
    j["teeth"] = {{"relaxed_ratio", teeth->relaxed_ratio}, {"relaxed_objective", number_or_null(teeth->relaxed_objective)},
                  {"relaxed_status", design::to_string(teeth->relaxed_status)}, {"tried", tried}};
  }
  nlohmann::json free = nlohmann::json::array();
  for (int k : p.space.free) {
    const auto& v = p.space.vars[k];
    const double x = p.space.values(r.x.data())[k], span = v.upper - v.lower;
    free.push_back({{"name", v.name}, {"min", v.lower}, {"max", v.upper}, {"start", v.start},
                    {"at_bound", x <= v.lower + 1e-6 * span ? "lower" : x >= v.upper - 1e-6 * span ? "upper" : ""}});
  }
  j["free_variables"] = free;
  nlohmann::json runs = nlohmann::json::array();
  for (const auto& sr : r.starts) {
    nlohmann::json backend = nlohmann::json::array();
    for (const auto& b : sr.backend) backend.push_back({{"solver", b.solver}, {"code", b.code}, {"name", b.name}});
    runs.push_back({{"start", sr.start}, {"status", design::to_string(sr.status)}, {"message", sr.message},
                    {"objective", number_or_null(sr.objective)}, {"max_violation", number_or_null(sr.max_violation)},
                    {"backend", backend}});
  }
  j["runs"] = runs;
  j["points"] = failed ? nlohmann::json::array() : points_json(ev, r.x);
  j["baseline_points"] = points_json(ev_base, x_base);
  j["plots"] = pngs;
  if (!front.empty()) {
    nlohmann::json f = nlohmann::json::array();
    for (const auto& q : front)
      f.push_back({{"size_cm3", q.size_cm3}, {"loss_kW", q.loss_kW}, {"loss_kW_smoothed", q.loss_kW_smoothed},
                   {"status", design::to_string(q.status)}, {"design", design_json(p, q.x)}});
    j["pareto"] = f;
  }
  if (p.pareto_points >= 3) {
    j["pareto_status"] = r.is_success() ? design::to_string(pareto.status) : "not run: no optimum";
    if (!pareto.error.empty()) j["pareto_error"] = pareto.error;
  }
  j["inputs"] = file.echo;
  const std::optional<std::string> json_path = write_optimum(a, j);
  if (!json_path) return kExitFailure;
  if (pareto.status == design::RunStatus::evaluation_error)
    std::cerr << "hmt optimise: Pareto front: " << one_line(pareto.error) << "\n";
  const int code = exit_code(r, pareto.status == design::RunStatus::interrupted,
                             pareto.status == design::RunStatus::evaluation_error);
  if (const std::optional<int> end = report_head(a, p, r, j, code)) return *end;
  std::cout << fmt::format("  runs       {} start{}, best from start {}; {} evaluations + {} with gradients, "
                           "{:.3f} s ({:.3f} s in the model)\n\n",
                           spec.starts, spec.starts > 1 ? "s" : "", r.best_start, r.evaluations, r.gradient_evaluations, r.wall_s,
                           r.evaluator_s);
  const char* what = p.objective == design::Objective::loss ? "duty-weighted loss [kW]"
                     : p.objective == design::Objective::size ? "installed size V_1 + V_2 [cm³/rev]"
                                                              : "loss [kW] + weight × size";
  std::cout << fmt::format("  objective  {}: {} (base design {}{})\n", what,
                           r.eval.solved ? fmt::format("{:.4f}", r.eval.objective) : "-",
                           base.solved ? fmt::format("{:.4f}", base.objective) : "not solvable", base_ok || !base.solved ? "" : ", infeasible");
  if (base.solved && !base_ok) {
    std::string why;
    for (const auto& c : design::constraint_report(ev_base, base))
      if (c.g > design::kFeasibilityTolerance) why += fmt::format("{}{} = {:.4g} {}", why.empty() ? "" : ", ", c.name, c.value, c.unit);
    std::cout << "             the base design does not meet: " << why << "\n";
  }
  if (r.eval.solved && base.solved && base.objective != 0)
    std::cout << fmt::format("             {:+.1f} % against the base design\n", 100.0 * (r.eval.objective / base.objective - 1.0));
  if (exact_opt) {
    std::cout << fmt::format("             on the exact model; the smoothed optimum {:.4f} ({:.4f} on the exact model){}\n",
                             smoothed_objective, exact_opt->start_exact_objective,
                             exact_opt->moved ? ", polished from there" : "");
    for (const auto& k : exact_opt->kinks) std::cout << "             on a kink of the exact model: " << k << "\n";
  } else if (ex.solved) {
    std::cout << fmt::format("             {:.4f} on the exact (unsmoothed) model\n", ex.objective);
  }
  std::cout << "\n  parameter                    base       optimum   bounds\n";
  const auto vb = base_problem.space.values(x_base.data()), vo = p.space.values(r.x.data());
  for (int k = 0; k < design::kParameters; ++k) {
    const auto& v = p.space.vars[k];
    const double span = v.upper - v.lower;
    const bool from_planetary = p.space.planetary && (p.space.output_coupled ? k <= 1 : (k == 1 || k == 2));
    const char* at = !v.free ? "" : vo[k] <= v.lower + 1e-6 * span ? "  at its lower bound" : vo[k] >= v.upper - 1e-6 * span ? "  at its upper bound" : "";
    std::cout << fmt::format("  {:<24} {:>10.5g} {:>13.5g}   {}{}\n", v.name, vb[k], vo[k],
                             from_planetary ? "from the planetary" : v.free ? fmt::format("[{:g}, {:g}]", v.lower, v.upper) : "fixed", at);
  }
  if (teeth) {
    std::cout << fmt::format("  planetary  {} sun / {} ring teeth (R/S = {:.4f}); relaxed optimum R/S = {:.4f}, objective {:.4f}\n",
                             teeth->sun, teeth->ring, double(teeth->ring) / teeth->sun, teeth->relaxed_ratio, teeth->relaxed_objective);
    std::cout << "             tooth pairs tried (nearest the relaxed ratio):";
    for (const auto& c : teeth->tried)
      std::cout << fmt::format(" {}/{} {}", c.sun, c.ring, std::isfinite(c.objective) ? fmt::format("{:.4f}", c.objective) : std::string(design::to_string(c.status)));
    std::cout << "\n";
  }
  const nlohmann::json& d = j["derived"];
  std::cout << fmt::format("  lockup speed {:.2f} km/h, size {:.1f} cm³/rev\n", d["lockup_speed_kmh"].get<double>(), d["size_cm3"].get<double>());
  std::cout << "\n  duty point              weight     eta_base  eta_opt   P_loss kW  Δp bar   eps_1   eps_2\n";
  const nlohmann::json &po = j["points"], &pb = j["baseline_points"];
  for (std::size_t i = 0; i < po.size(); ++i) {
    const auto num = [](const nlohmann::json& x, const char* k, const char* f) {
      return x[k].is_null() ? std::string("-") : fmt::format(fmt::runtime(f), x[k].get<double>());
    };
    std::cout << fmt::format("  {:>6.2f} km/h {:>6.2f} kN {:>7.3f} {:>10} {:>8} {:>11} {:>7} {:>7} {:>7}{}\n", po[i]["v_kmh"].get<double>(),
                             po[i]["F_kN"].get<double>(), po[i]["weight"].get<double>(), num(pb[i], "eta", "{:.4f}"),
                             num(po[i], "eta", "{:.4f}"), num(po[i], "P_loss_kW", "{:.2f}"), num(po[i], "dp_bar", "{:.0f}"),
                             num(po[i], "eps_1", "{:.3f}"), num(po[i], "eps_2", "{:.3f}"),
                             po[i]["label"].get<std::string>().empty() ? "" : "  " + po[i]["label"].get<std::string>());
  }
  std::cout << "\n  binding constraints (|g| ≤ 1e-4; bounds on the parameters above):\n";
  int n_active = 0;
  for (const auto& c : r.constraints)
    if (c.active) {
      ++n_active;
      std::cout << fmt::format("    {:<36} {:>10.4g} {} {:.4g} {}\n", c.name, c.value, c.upper ? "<=" : ">=", c.bound, c.unit);
    }
  if (!n_active) std::cout << "    none\n";
  for (const auto& dgn : r.diagnosis) std::cout << "  not met: " << dgn << "\n";
  if (!front.empty()) {
    std::cout << "\n  Pareto front (ε-constraint on V_1 + V_2; exact model, the smoothed optimum's loss beside):\n"
                 "     size cm³/rev   loss kW   smoothed\n";
    for (const auto& q : front)
      std::cout << fmt::format("     {:>12.1f} {:>9.3f} {:>10.3f}{}\n", q.size_cm3, q.loss_kW, q.loss_kW_smoothed,
                               q.status == design::RunStatus::infeasible ? "  infeasible on the exact model" : "");
  }
  std::cout << "\n  wrote " << *json_path;
  for (const auto& f : pngs) std::cout << ", " << f;
  std::cout << "\n";
  return code;
}

}  // namespace

std::function<int()> add_optimise(CLI::App& app) {
  auto args = std::make_shared<OptimiseArgs>();
  CLI::App* s = app.add_subcommand("optimise", "Optimise a transmission design for a duty (NLopt, Ipopt)");
  s->alias("optimize");
  s->add_option("problem", args->problem, "Design problem TOML")->required();
  s->add_option("--solver", args->solver, "ipopt, nlopt (global DIRECT-L, then SLSQP), or nlopt:ALGORITHM (e.g. GN_ISRES, LN_COBYLA, LD_SLSQP)");
  s->add_option("--starts", args->starts, "Number of starts (the problem's start, then uniform in the bounds)")->check(CLI::Range(1, 1000));
  s->add_option("--seed", args->seed, "Seed of the extra starts and of stochastic algorithms")->check(CLI::Range(0LL, 4294967295LL));
  s->add_option("--max-evaluations", args->max_evaluations, "Evaluation budget (Ipopt: iterations); 0: the solver's default")
      ->check(CLI::Range(0, 100000000));
  s->add_option("--method", args->method,
                "Cycle designs, over [simulation] method: dynamic, or quasi_static (searched quasi-static, the base and the "
                "optimum verified on the dynamic model)")
      ->check(CLI::IsMember({"dynamic", "quasi_static"}));
  s->add_option("--format", args->format, "text or json")->check(CLI::IsMember({"text", "json"}));
  s->add_option("--out-dir", args->out_dir, "Folder for the JSON and plots (created if missing)");
  s->add_flag("--no-plot{false}", args->plot, "Do not draw the gnuplot diagrams");
  s->add_flag("--quiet", args->quiet, "No progress on stderr; no report on success");
  s->add_option("--threads", args->threads, "Threads of a layout design's integer search (0: all cores; the result does not depend on it)")
      ->check(CLI::Range(0, 1024));
  return [args] { return run_optimise(*args); };
}

}  // namespace hmt::cli

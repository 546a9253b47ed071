// `hmt study power-range PROBLEM.toml` and `hmt study working-cycle PROBLEM.toml`: the
// thesis's chapter-6 studies (io/study.hpp), with the thesis's figures beside ours.
#include <iostream>

#include <fmt/format.h>

#include "commands.hpp"
#include "hmt/io/study.hpp"
#include "hmt/units.hpp"
#include "interrupt.hpp"
#include "outputs.hpp"

namespace hmt::cli {
namespace {

struct StudyArgs {
  std::string problem;
  std::string format = "text";
  std::string out_dir = "out";
  bool quiet = false;
  double thesis_min = 0.90;  // working cycle: the thesis's claim (§6.8)
};

std::string pct(double x) { return io::text_number(100 * x, "{:.2f}"); }

// Writes DIR/STEM.json; false (with the message) when it cannot.
bool write_json(const StudyArgs& a, const char* cmd, const nlohmann::json& j, std::string& path) {
  std::optional<Outputs> out = Outputs::open(std::string("study ") + cmd, a.out_dir, a.problem);
  if (!out) return false;
  path = out->prefix() + ".json";
  return out->write(path, [&](std::ostream& f) { f << j.dump(1) << "\n"; });
}

int run_power_range(const StudyArgs& a) {
  io::PowerRangeStudy s;
  try {
    s = io::load_power_range(a.problem);
  } catch (const io::ProblemError& e) {
    std::cerr << "hmt study power-range: " << e.what() << "\n";
    return kExitBadInput;
  }
  const std::vector<io::PowerRangeRow> rows = io::run_power_range(s);
  const nlohmann::json j = io::power_range_json(s, rows);
  std::string path;
  if (!write_json(a, "power-range", j, path)) return kExitFailure;
  bool all_ok = true;
  for (const auto& r : rows) all_ok = all_ok && r.status == "ok";
  if (a.format == "json") std::cout << j.dump(1) << "\n";
  else if (!a.quiet) {
    std::cout << fmt::format("hmt study power-range — {}\n  engine {:.0f} rpm, ε_1 = {:g}, ε_2 = {:g}, accessories {}\n\n",
                             s.name, s.machine.engine.speed / units::rpm, s.eps_1, s.eps_2,
                             s.accessories ? "(eq 93) against the engine" : "none");
    std::cout << "  P_e kW   T_e N·m  thesis N·m   η % (P_out/P_e)  thesis %   η_trans %  thesis η_trans %   P_h share   Δp bar   v km/h\n";
    for (const auto& r : rows)
      std::cout << fmt::format("  {:>6} {:>9} {:>11} {:>16} {:>10} {:>11} {:>17} {:>11} {:>8} {:>8}{}\n",
                               io::text_number(r.power_kW, "{:.1f}"), io::text_number(r.torque_Nm, "{:.1f}"),
                               r.thesis ? io::text_number(r.thesis->torque_Nm, "{:.1f}") : "-", pct(r.efficiency),
                               r.thesis ? pct(r.thesis->efficiency) : "-", pct(r.transmission_efficiency),
                               r.thesis ? pct(r.thesis->efficiency * r.power_kW / (r.power_kW - r.accessory_kW)) : "-",
                               io::text_number(r.hydrostatic_share, "{:.3f}"), io::text_number(r.dp_bar, "{:.1f}"),
                               io::text_number(r.v_kmh, "{:.2f}"), r.status == "ok" ? "" : "  " + r.status);
    std::cout << "  (thesis η_trans: the transmission efficiency its figure implies with the accessories counted as here)\n";
    std::cout << "\n  wrote " << path << "\n";
  }
  return all_ok ? 0 : kExitFailure;
}

int run_working_cycle(const StudyArgs& a) {
  io::CycleProblem p;
  try {
    p = io::load_cycle_problem(a.problem);
  } catch (const io::ProblemError& e) {
    std::cerr << "hmt study working-cycle: " << e.what() << "\n";
    return kExitBadInput;
  }
  if (p.cycle.trace) {
    std::cerr << "hmt study working-cycle: " << one_line(a.problem) << ": cycle.trace: the study splits the ε_1 schedule into "
              << "phases; give eps_1 as a schedule\n";
    return kExitBadInput;
  }
  if (!(p.options.output_interval > 0)) p.options.output_interval = std::max(0.1, p.options.integrator.step);
  io::CycleRun run;
  try {
    run = io::run_cycle(p, {}, interrupt_flag());
  } catch (const std::invalid_argument& e) {
    std::cerr << "hmt study working-cycle: " << one_line(a.problem) << ": " << one_line(e.what()) << "\n";
    return kExitBadInput;
  }
  if (!run.result.ok()) {
    std::cerr << "hmt study working-cycle: " << one_line(a.problem) << ": " << run.result.message << "\n";
    return run.result.status == SimulationStatus::interrupted ? kExitInterrupted : kExitFailure;
  }
  const std::vector<io::CyclePhase> phases = io::cycle_phases(p, run);
  const nlohmann::json j = io::working_cycle_json(p, run, phases, a.thesis_min);
  std::string path;
  if (!write_json(a, "working-cycle", j, path)) return kExitFailure;
  if (a.format == "json") std::cout << j.dump(1) << "\n";
  else if (!a.quiet) {
    std::cout << fmt::format("hmt study working-cycle — {}\n\n", p.name);
    std::cout << "  phase         t s          ε_1            η % (energy)   η min %   thesis   P_h share   v_end km/h\n";
    for (const auto& ph : phases)
      std::cout << fmt::format("  {:<11} {:>5.1f}–{:<5.1f} {:>5.2f} → {:<5.2f} {:>14} {:>9}   > {:.0f} % {:>9} {:>11}\n", ph.label,
                               ph.t_start, ph.t_end, ph.eps_1_start, ph.eps_1_end, pct(ph.efficiency), pct(ph.efficiency_min),
                               100 * a.thesis_min, io::text_number(ph.hydrostatic_share, "{:.3f}"),
                               io::text_number(ph.v_end_kmh, "{:.2f}"));
    const CycleTotals<double>& T = run.result.totals;
    std::cout << fmt::format("\n  whole cycle: η_cycle {:.2f} % (transmission losses {:.1f} kJ of {:.1f} kJ through it); audit residual {:.1e} of E_engine\n",
                             100 * T.eta_cycle, T.loss_transmission / 1e3, (T.E[energy::trans_in] + T.E[energy::trans_back]) / 1e3,
                             T.residual / T.E[energy::engine]);
    std::cout << "\n  wrote " << path << "\n";
  }
  return 0;
}

}  // namespace

std::function<int()> add_study(CLI::App& app) {
  auto args = std::make_shared<StudyArgs>();
  auto which = std::make_shared<std::string>();
  CLI::App* s = app.add_subcommand("study", "The thesis's chapter-6 studies: power-range (table 6.5), working-cycle (table 6.3)");
  s->require_subcommand(1);
  for (const char* name : {"power-range", "working-cycle"}) {
    CLI::App* c = s->add_subcommand(name, std::string(name) == "power-range"
                                              ? "Efficiency against engine power at one speed and held settings (steady)"
                                              : "Efficiency by phase of a dynamic cycle run (its ε_1 schedule's segments)");
    c->add_option("problem", args->problem, "Problem file (TOML)")->required();
    c->add_option("--format", args->format, "text (a table on stdout) or json (the JSON on stdout); DIR/STEM.json is always written")
        ->check(CLI::IsMember({"text", "json"}));
    c->add_option("--out-dir", args->out_dir, "Folder for STEM.json (created if missing)");
    c->add_flag("--quiet", args->quiet, "No table on stdout");
    if (std::string(name) == "working-cycle")
      c->add_option("--thesis-min", args->thesis_min, "The thesis's claimed lowest efficiency (0.90), printed beside ours")
          ->check(CLI::Range(0.0, 1.0));
    c->callback([which, name] { *which = name; });
  }
  return [args, which] { return *which == "power-range" ? run_power_range(*args) : run_working_cycle(*args); };
}

}  // namespace hmt::cli

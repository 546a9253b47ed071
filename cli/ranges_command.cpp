// `hmt ranges PROBLEM.toml [--format text|json] [--out-dir DIR]`: the ranges of a layout given
// by a [topology] — engaged clutches, ratio limits, full-mechanical points, shift points with
// their synchronism — and the control table (CSV).
#include <iostream>

#include <fmt/format.h>

#include "commands.hpp"
#include "hmt/io/topology_problem.hpp"
#include "hmt/units.hpp"
#include "outputs.hpp"

namespace hmt::cli {
namespace {

struct RangesArgs {
  std::string problem;
  std::string format = "text";
  std::string out_dir = "out";
  bool quiet = false;
  bool plot = true;
};

int run_ranges(const RangesArgs& a) {
  io::TopologyProblem p;
  try {
    p = io::load_topology_problem(a.problem);
  } catch (const io::ProblemError& e) {
    std::cerr << "hmt ranges: " << e.what() << "\n";
    return kExitBadInput;
  }
  const RangeAnalysis r = analyse_ranges(p.topology);  // validated by the reader
  std::optional<Outputs> out = Outputs::open("ranges", a.out_dir, a.problem);
  if (!out) return kExitFailure;
  const std::string& prefix = out->prefix();
  const nlohmann::json j = io::ranges_json(p, r);
  if (!out->write(prefix + "_control.csv", [&](std::ostream& f) { io::write_control_csv(f, p); })) return kExitFailure;
  std::string why;
  if (a.plot) {
    if (auto pngs = io::plot_control(p, prefix + "_control.csv", prefix, why))
      for (const std::string& f : *pngs) out->add(f);
    else if (!a.quiet) std::cerr << "hmt ranges: " << why << "\n";
  }
  if (a.format == "json") {
    if (!out->write(prefix + ".json", [&](std::ostream& f) { f << j.dump(1) << "\n"; })) return kExitFailure;
    std::cout << j.dump(1) << "\n";
    return 0;
  }
  if (a.quiet) return 0;
  const double to_kmh = p.omega_e * p.wheel_radius / p.final_drive / units::kmh;
  std::cout << fmt::format("hmt ranges — {}\n  engine {:.0f} rpm; speed ratio = output/engine speed\n\n", p.name,
                           p.omega_e / units::rpm);
  std::cout << "  range      engaged            ratio min   ratio max    km/h min    km/h max   full-mechanical ratios\n";
  for (const RangeSummary& s : r.ranges) {
    std::string eng, fm;
    for (const auto& e : s.engaged) eng += (eng.empty() ? "" : "+") + e;
    for (std::size_t k = 0; k < s.full_mechanical_ratios.size(); ++k)
      fm += fmt::format("{}{:.4f} ({} at rest)", fm.empty() ? "" : ", ", s.full_mechanical_ratios[k], s.full_mechanical_unit[k]);
    if (s.bounded)
      std::cout << fmt::format("  {:<10} {:<16} {:>11.4f} {:>11.4f} {:>11.2f} {:>11.2f}   {}\n", s.name, eng.empty() ? "—" : eng,
                               s.ratio_min, s.ratio_max, s.ratio_min * to_kmh, s.ratio_max * to_kmh, fm.empty() ? "none" : fm);
    else
      std::cout << fmt::format("  {:<10} {:<16} {:>23}   {}\n", s.name, eng.empty() ? "—" : eng, "unbounded (a pole on the path)",
                               fm.empty() ? "none" : fm);
  }
  if (!r.shifts.empty()) {
    std::cout << "\n  shift          clutch      synchronous   ratio      km/h     ε_1      ε_2\n";
    for (const ShiftPoint& s : r.shifts) {
      if (s.synchronous)
        std::cout << fmt::format("  {:>5} → {:<6} {:<11} yes {:>13.4f} {:>9.2f} {:>8.3f} {:>8.3f}\n", s.from, s.to, s.clutch, s.ratio,
                                 s.ratio * to_kmh, s.eps_1, s.eps_2);
      else
        std::cout << fmt::format("  {:>5} → {:<6} {:<11} no: the on-coming clutch slips everywhere on the path (shift at rest or with slip)\n",
                                 s.from, s.to, s.clutch);
    }
  }
  std::cout << "\n  wrote " << out->list() << "\n";
  return 0;
}

}  // namespace

std::function<int()> add_ranges(CLI::App& app) {
  auto args = std::make_shared<RangesArgs>();
  CLI::App* s = app.add_subcommand("ranges", "Ranges of a layout given by a [topology]: ratio limits, full-mechanical and shift points, control table");
  s->add_option("problem", args->problem, "Problem file (TOML) with a [topology]")->required();
  s->add_option("--format", args->format, "text (a table on stdout) or json (also DIR/STEM.json)")->check(CLI::IsMember({"text", "json"}));
  s->add_option("--out-dir", args->out_dir, "Folder for the outputs (created if missing)");
  s->add_flag("--quiet", args->quiet, "No table on stdout");
  s->add_flag("--no-plot{false}", args->plot, "Do not draw the control-table diagram");
  return [args] { return run_ranges(*args); };
}

}  // namespace hmt::cli

// `hmt simulate PROBLEM.toml`: a dynamic work-cycle run of a problem file.
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>

#include <fmt/format.h>

#include "commands.hpp"
#include "hmt/input_file.hpp"
#include "hmt/io/cycle_run.hpp"
#include "interrupt.hpp"
#include "outputs.hpp"

namespace hmt::cli {
namespace {

struct SimulateArgs {
  std::string problem;
  std::string format = "csv";
  std::string out_dir = "out";
  std::string strategy;  // empty: the file's
  std::string method;    // empty: the file's
  int threads = 1;
  bool plot = true;
  bool quiet = false;
};

using Clock = std::chrono::steady_clock;

// A progress bar on stderr, redrawn at most ten times a second once the run has taken a second.
struct ProgressBar {
  bool quiet;
  Clock::time_point t0 = Clock::now(), last = t0;
  bool drawn = false;
  void operator()(double f) {
    const auto now = Clock::now();
    const double el = std::chrono::duration<double>(now - t0).count();
    if (quiet || el < 1.0 || std::chrono::duration<double>(now - last).count() < 0.1) return;
    last = now;
    const int w = 40, k = int(f * w);
    std::cerr << fmt::format("\rhmt simulate: [{}{}] {:3.0f} %  {:.0f} s", std::string(std::size_t(k), '#'),
                             std::string(std::size_t(w - k), '.'), 100 * f, el);
    drawn = true;
  }
  ~ProgressBar() {
    if (drawn) std::cerr << "\n";
  }
};

int run_simulate_command(const SimulateArgs& a) {
  io::CycleProblem p;
  try {
    p = io::load_cycle_problem(a.problem, io::kDesignTables);  // a cycle design file: its base design
    if (!a.method.empty())
      io::set_method(p, a.method == "quasi_static" ? SimulationOptions::Method::quasi_static : SimulationOptions::Method::dynamic);
    if (!a.strategy.empty())
      io::set_strategy(p, a.strategy == "operating_line" ? EngineControl::Strategy::operating_line : EngineControl::Strategy::set_speed);
  } catch (const io::ProblemError& e) {
    std::cerr << "hmt simulate: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::invalid_argument& e) {
    std::cerr << "hmt simulate: " << one_line(a.problem) << ": " << one_line(e.what()) << "\n";
    return kExitBadInput;
  }
  {
    // The series is held whole (and again as JSON text with --format json): refused before the run.
    const double need = series_bytes(p.cycle, p.options) * (a.format == "json" ? 8.0 : 1.0), budget = double(memory_budget());
    if (need > budget) {
      std::cerr << fmt::format("hmt simulate: {}: simulation.output_interval_s = {}: the time series of {} s needs {} of memory, "
                               "{} are available\n",
                               one_line(a.problem), number_text(p.options.output_interval), number_text(p.cycle.t_end),
                               bytes_text(need), bytes_text(budget));
      return kExitBadInput;
    }
  }
  std::optional<Outputs> out = Outputs::open("simulate", a.out_dir, a.problem);
  if (!out) return kExitFailure;
  io::CycleRun run;
  {
    ProgressBar bar{a.quiet};
    try {
      run = io::run_cycle(p, std::ref(bar), interrupt_flag());
    } catch (const std::invalid_argument& e) {
      std::cerr << "hmt simulate: " << one_line(a.problem) << ": " << one_line(e.what()) << "\n";
      return kExitBadInput;
    }
  }
  const bool interrupted = run.result.status == SimulationStatus::interrupted;
  if (interrupted) clear_interrupt();
  const std::string& prefix = out->prefix();
  if (!out->write(prefix + ".csv", [&](std::ostream& f) { io::write_series_csv(f, run); })) return kExitFailure;
  if (a.format == "json" && !out->write(prefix + ".json", [&](std::ostream& f) { f << io::run_json(p, run).dump(1) << "\n"; }))
    return kExitFailure;
  std::string note;
  if (a.plot && run.result.ok()) {
    std::string why;
    if (auto pngs = io::plot_cycle(p, run, prefix + ".csv", prefix, why))
      for (const auto& png : *pngs) out->add(png);
    else note = why;
  }
  if (!a.quiet || !run.result.ok()) {
    std::cout << io::cycle_summary(p, run) << "  wrote    ";
    std::cout << out->list() << "\n";
  }
  if (!note.empty()) std::cerr << "hmt simulate: " << note << "\n";
  if (interrupted) {
    std::cerr << fmt::format("hmt simulate: interrupted at t = {:.2f} s of {:.2f} s; the series so far is written\n",
                             run.result.totals.t_end, p.cycle.t_end);
    return kExitInterrupted;
  }
  if (!run.result.ok()) {
    std::cerr << "hmt simulate: " << one_line(a.problem) << ": " << run.result.message << "\n";
    return kExitFailure;
  }
  return 0;
}

}  // namespace

std::function<int()> add_simulate(CLI::App& app) {
  auto args = std::make_shared<SimulateArgs>();
  CLI::App* s = app.add_subcommand("simulate", "Dynamic work-cycle run of a problem file: totals, energy audit, time series, diagrams");
  s->add_option("problem", args->problem, "Problem file (TOML) with [vehicle], [hydraulics], [simulation], [cycle]")->required();
  s->add_option("--format", args->format, "Data file format: csv (time series, always written), json (also totals and series as JSON)")
      ->check(CLI::IsMember({"csv", "json"}));
  s->add_option("--out-dir", args->out_dir, "Folder for the outputs (created if missing)");
  s->add_option("--threads", args->threads, "Threads (one run is sequential in time; batches of designs use them)")
      ->check(CLI::Range(0, 1024));
  s->add_option("--method", args->method,
                "Over [simulation] method: dynamic (forward-facing, integrated in time) or quasi_static (the trace worked "
                "back to the engine on its own grid)")
      ->check(CLI::IsMember({"dynamic", "quasi_static"}));
  s->add_option("--strategy", args->strategy,
                "Engine control, over [control] strategy: set_speed (the governor at its set speed) or operating_line "
                "(the speed of least fuel for the power asked, from the fuel map)")
      ->check(CLI::IsMember({"set_speed", "operating_line"}));
  s->add_flag("--no-plot{false}", args->plot, "Do not draw the gnuplot diagrams");
  s->add_flag("--quiet", args->quiet, "Print nothing on success");
  return [args] { return run_simulate_command(*args); };
}

}  // namespace hmt::cli

// `hmt steady PROBLEM.toml`: the steady-state sweep of a problem file.
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>

#include <fmt/format.h>

#include "commands.hpp"
#include "hmt/input_file.hpp"
#include "interrupt.hpp"
#include "hmt/io/problem.hpp"
#include "hmt/io/steady_run.hpp"

namespace hmt::cli {
namespace {

struct SteadyArgs {
  std::string problem;
  std::string format = "csv";
  std::string out_dir = "out";
  int threads = 0;
  bool plot = true;
  bool quiet = false;
};

using Clock = std::chrono::steady_clock;

// Progress on stderr about once a second, after the first second.
struct Progress {
  std::string what;
  bool quiet;
  Clock::time_point t0 = Clock::now(), last = t0;
  void operator()(Eigen::Index done, Eigen::Index total) {
    const auto now = Clock::now();
    if (quiet || std::chrono::duration<double>(now - t0).count() < 1.0 || std::chrono::duration<double>(now - last).count() < 1.0)
      return;
    last = now;
    std::cerr << fmt::format("hmt steady: {} {} of {} points ({:.0f} %), {:.0f} s\n", what, done, total,
                             100.0 * double(done) / double(std::max<Eigen::Index>(total, 1)),
                             std::chrono::duration<double>(now - t0).count());
  }
};

int run_steady_command(const SteadyArgs& a) {
  namespace fs = std::filesystem;
  io::SteadyProblem p;
  try {
    p = io::load_steady_problem(a.problem);
  } catch (const io::ProblemError& e) {
    std::cerr << "hmt steady: " << e.what() << "\n";
    return kExitBadInput;
  }
  // What the sweep needs, refused before anything is allocated.
  const Eigen::Index n = p.sweep.points;
  const double need = io::steady_memory_bytes(n), budget = double(memory_budget());
  if (need > budget) {
    std::cerr << fmt::format("hmt steady: {}: sweep.points = {}: the sweep needs {} of memory, {} are available\n",
                             one_line(a.problem), n, bytes_text(need), bytes_text(budget));
    return kExitBadInput;
  }
  std::error_code ec;
  fs::create_directories(a.out_dir, ec);
  if (ec || !fs::is_directory(a.out_dir)) {
    std::cerr << "hmt steady: --out-dir " << one_line(a.out_dir) << ": cannot create the output folder\n";
    return kExitFailure;
  }
  {
    const double files = io::steady_csv_bytes(n) * (a.format == "json" ? 3.5 : 1.0);
    const fs::space_info sp = fs::space(a.out_dir, ec);
    if (!ec && double(sp.available) < files) {
      std::cerr << fmt::format("hmt steady: --out-dir {}: the outputs of {} points need about {}, {} are free there\n",
                               one_line(a.out_dir), n, bytes_text(files), bytes_text(double(sp.available)));
      return kExitFailure;
    }
  }
  BatchOptions o;
  o.threads = a.threads;
  o.min_per_thread = 2048;
  o.cancel = interrupt_flag();
  Progress evaluating{"evaluated", a.quiet};
  const io::SteadyRun run = io::run_steady(p, o, std::ref(evaluating));
  if (run.interrupted()) clear_interrupt();  // write what was evaluated

  const std::string stem = fs::path(a.problem).stem().string();
  const std::string prefix = (fs::path(a.out_dir) / stem).string();
  std::vector<std::string> written;
  Eigen::Index rows_written = 0, csv_rows = 0, json_rows = -1;
  const std::string csv = prefix + ".csv";
  {
    Progress writing{"wrote " + csv + ":", a.quiet};
    std::ofstream f(csv);
    rows_written = csv_rows = io::write_csv(f, run, std::ref(writing), o.cancel);
    f.close();
    if (!f) {
      std::cerr << "hmt steady: " << one_line(csv) << ": cannot write the file\n";
      return kExitFailure;
    }
  }
  written.push_back(csv);
  if (a.format == "json") {
    const std::string json = prefix + ".json";
    Progress writing{"wrote " + json + ":", a.quiet};
    std::ofstream f(json);
    json_rows = io::write_json(f, p, run, std::ref(writing), o.cancel);
    rows_written = std::min(rows_written, json_rows);
    f.close();
    if (!f) {
      std::cerr << "hmt steady: " << one_line(json) << ": cannot write the file\n";
      return kExitFailure;
    }
    written.push_back(json);
  }
  std::string note;
  const bool interrupted = run.interrupted() || rows_written < run.points.omega_e.size();
  if (a.plot && !interrupted) {
    std::string why;
    if (auto pngs = io::plot_steady(p, run, csv, prefix, why)) written.insert(written.end(), pngs->begin(), pngs->end());
    else note = why;
  }
  if (!a.quiet || interrupted) {
    std::cout << io::steady_summary(p, run);
    std::cout << "\n  wrote    ";
    for (std::size_t i = 0; i < written.size(); ++i) std::cout << (i ? ", " : "") << written[i];
    std::cout << "\n";
  }
  if (!note.empty()) std::cerr << "hmt steady: " << note << "\n";
  if (interrupted) {
    std::cerr << fmt::format("hmt steady: interrupted: {} of {} points evaluated; complete records written: {} to the CSV{}\n",
                             run.points.omega_e.size(), run.requested, csv_rows,
                             json_rows >= 0 ? fmt::format(", {} to the JSON", json_rows) : "");
    return kExitInterrupted;
  }
  return 0;
}

}  // namespace

std::function<int()> add_steady(CLI::App& app) {
  auto args = std::make_shared<SteadyArgs>();
  CLI::App* s = app.add_subcommand("steady", "Steady-state sweep of a problem file: summary, CSV/JSON records, diagrams");
  s->add_option("problem", args->problem, "Problem file (TOML)")->required();
  s->add_option("--format", args->format, "Data file format: csv (always written), json (also writes JSON)")
      ->check(CLI::IsMember({"csv", "json"}));
  s->add_option("--out-dir", args->out_dir, "Folder for the outputs (created if missing)");
  s->add_option("--threads", args->threads, "Threads for the batch evaluation (0: all cores)")->check(CLI::Range(0, BatchOptions::kMaxThreads));
  s->add_flag("--no-plot{false}", args->plot, "Do not draw the gnuplot diagrams");
  s->add_flag("--quiet", args->quiet, "Print nothing on success");
  return [args] { return run_steady_command(*args); };
}

}  // namespace hmt::cli

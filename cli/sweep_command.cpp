// `hmt sweep PROBLEM.toml [--method grid|lhs|sobol] [--points N] [--seed S] [--out-dir DIR]
//  [--format csv|json] [--threads N] [--resume]`: a design problem's free variables over a grid,
// a Latin hypercube or Sobol' points (sampling.hpp); every design's objective, feasibility and
// constraints into DIR/STEM_sweep.csv, a summary with the best feasible design into
// DIR/STEM_sweep.json, the objective over two variables as DIR/STEM_sweep.png. The designs are
// evaluated by the problem's own evaluator on its exact model (no smoothing), in chunks over
// threads (the file does not depend on the thread count); --resume continues a killed sweep
// from its last complete row.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <iostream>
#include <limits>
#include <memory>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "hmt/design/sampling.hpp"
#include "hmt/io/design_problem.hpp"
#include "hmt/io/gnuplot.hpp"
#include "hmt/parallel.hpp"
#include "interrupt.hpp"
#include "outputs.hpp"
#include "ranks.hpp"

namespace hmt::cli {
namespace {

struct SweepArgs {
  std::string problem;
  std::string method = "sobol";
  long long points = 256;
  long long seed = 1;
  std::string out_dir = "out";
  std::string format = "csv";
  int threads = 0;
  bool resume = false;
  bool plot = true;
  bool quiet = false;
  std::string plot_vars;  // "NAME,NAME": the plot's axes (default the first two variables)
};

// A column name without the CSV's separator or quotes.
std::string column(std::string s) {
  for (char& c : s)
    if (c == ',' || c == '"' || c == '\n') c = ' ';
  return s;
}

constexpr std::int64_t kChunk = 256;  // designs per rank between writes


// ",x" onto a row being built (no temporaries: a sweep's writing is its serial part).
void append(std::string& row, double x) {
  row += ',';
  if (std::isfinite(x)) fmt::format_to(std::back_inserter(row), "{:.10g}", x);
}

// Rank 0: the output folder and the CSV — new, with its header and plan, or, with --resume,
// cut after its last complete row. Returns the first row to compute, or −(exit code).
std::int64_t open_files(const SweepArgs& a, const nlohmann::json& plan_json, const std::string& header, std::optional<Outputs>& out,
                        std::string& csv_path, std::string& json_path, std::ostream& err) {
  out = Outputs::open("sweep", a.out_dir, a.problem);
  if (!out) return -kExitFailure;
  csv_path = out->prefix() + "_sweep.csv";
  json_path = out->prefix() + "_sweep.json";
  // Resume: the rows already there, when the plan and the header are the same.
  std::int64_t start = 0;
  namespace fs = std::filesystem;
  if (a.resume && fs::exists(csv_path)) {
    std::ifstream meta(out->prefix() + "_sweep.plan.json");
    nlohmann::json old;
    try {
      meta >> old;
    } catch (const std::exception&) {
      old = nullptr;
    }
    if (old != plan_json) {
      err << "hmt sweep: --resume: " << csv_path << " was written by another sweep (method, points, seed or variables differ)\n";
      return -kExitBadInput;
    }
    std::ifstream in(csv_path, std::ios::binary);
    std::string line;
    std::uintmax_t keep = 0;
    if (!std::getline(in, line) || line != header || in.eof()) {
      err << "hmt sweep: --resume: " << csv_path << " has another header\n";
      return -kExitBadInput;
    }
    keep = line.size() + 1;
    while (std::getline(in, line)) {
      if (in.eof()) break;  // no newline: a row cut by the kill
      if (line.substr(0, line.find(',')) != std::to_string(start)) break;
      keep += line.size() + 1;
      ++start;
    }
    in.close();
    fs::resize_file(csv_path, keep);
  } else {
    std::ofstream f(csv_path, std::ios::trunc);
    f << header << "\n";
    std::ofstream m(out->prefix() + "_sweep.plan.json", std::ios::trunc);
    m << plan_json.dump(1) << "\n";
    if (!f || !m) {
      err << "hmt sweep: " << csv_path << ": cannot write the file\n";
      return -kExitFailure;
    }
  }
  return start;
}

int run_sweep(const SweepArgs& a) {
  // Under mpirun every rank reads the problem and evaluates its share of each chunk; rank 0
  // alone writes, reports and plots (ranks.hpp).
  const Ranks& ranks = Ranks::world();
  static std::ostream silent(nullptr);
  std::ostream& err = ranks.root() ? std::cerr : silent;
  io::DesignFile file;
  try {
    file = io::load_design_problem(a.problem);
  } catch (const io::ProblemError& e) {
    err << "hmt sweep: " << e.what() << "\n";
    return kExitBadInput;
  }
  // The problem's evaluator on the exact model, and its free variables.
  io::ExactEvaluator exact;
  try {
    exact = io::exact_evaluator(file);
  } catch (const std::invalid_argument& e) {
    err << "hmt sweep: " << a.problem << ": " << e.what() << "\n";
    return kExitBadInput;
  }
  const std::unique_ptr<design::Evaluator>& ev = exact.evaluator;
  const design::FreeVariables& vars = exact.variables;
  if (vars.n_free() == 0) {
    err << "hmt sweep: " << a.problem << ": no free continuous variable to sweep (tooth counts are searched by hmt optimise)\n";
    return kExitBadInput;
  }
  std::optional<design::SamplePlan> plan;
  try {
    plan.emplace(design::sample_method(a.method), vars.n_free(), std::int64_t(a.points), std::uint64_t(a.seed));
  } catch (const std::invalid_argument& e) {
    err << "hmt sweep: " << e.what() << "\n";
    return kExitBadInput;
  }
  const auto& info = ev->constraints();
  std::string header = "index";
  for (const auto& v : vars.vars) header += "," + column(v.name);
  header += ",objective,feasible,max_violation";
  for (const auto& c : info) header += "," + column(c.name + (c.unit.empty() ? "" : " [" + c.unit + "]"));
  const nlohmann::json plan_json = {{"problem", a.problem}, {"method", a.method}, {"points", plan->size()}, {"seed", a.seed},
                                    {"variables", [&] {
                                       nlohmann::json v = nlohmann::json::array();
                                       for (const auto& x : vars.vars) v.push_back({{"name", x.name}, {"min", x.lower}, {"max", x.upper}});
                                       return v;
                                     }()}};
  // Rank 0 opens the files (resume: finds the rows already there) and tells the others where
  // to start, or that it could not (start < 0: its exit code, negated).
  std::optional<Outputs> out;
  std::string csv_path, json_path;
  std::int64_t start = 0;
  if (ranks.root()) start = open_files(a, plan_json, header, out, csv_path, json_path, err);
  ranks.broadcast(start);
  if (start < 0) return int(-start);
  std::ofstream f;
  if (ranks.root()) f.open(csv_path, std::ios::app);
  const int n = vars.n_free();
  const std::int64_t total = plan->size();
  // A chunk is split over the ranks in blocks of whole lane groups (8, the widest kernel's
  // lanes and a multiple of every kernel's), so that every design sits in the same group as in
  // one process (a lane's result does not depend on its group, but the packing stays one).
  constexpr std::int64_t kGroup = 8;
  const std::int64_t chunk = kChunk * ranks.size();
  std::vector<double> z(static_cast<std::size_t>(n)), x(static_cast<std::size_t>(chunk * n));
  const std::atomic<bool>* cancel = interrupt_flag();
  std::int64_t done = start;
  while (done < total) {
    if (ranks.any(cancel && cancel->load())) break;
    const std::int64_t m = std::min(chunk, total - done);
    const std::int64_t per = (m + ranks.size() - 1) / ranks.size();
    const std::int64_t block = (per + kGroup - 1) / kGroup * kGroup;
    const std::int64_t b = std::min(m, ranks.rank() * block), e = std::min(m, b + block);
    for (std::int64_t i = b; i < e; ++i) {
      plan->point(done + i, z.data());
      const std::vector<double> xi = vars.from_unit(z);
      std::copy(xi.begin(), xi.end(), x.begin() + std::ptrdiff_t((i - b) * n));
    }
    std::vector<design::Evaluation> ev_rows;
    bool failed = false;
    try {
      if (e > b) ev_rows = ev->evaluate_batch(x.data(), int(e - b), a.threads);
    } catch (const std::exception& ex) {
      std::cerr << "hmt sweep: design " << done + b << ": " << one_line(ex.what()) << "\n";
      failed = true;
    }
    if (ranks.any(failed)) return kExitFailure;
    // The rows are formatted over the threads too: for designs that evaluate in microseconds,
    // writing the CSV is the larger part of a sweep.
    const double nan = std::numeric_limits<double>::quiet_NaN();
    std::vector<std::string> parts(std::size_t(e - b));
    parallel_for(parts.size(), a.threads, 64, [&](std::size_t lo, std::size_t hi) {
      for (std::size_t q = lo; q < hi; ++q) {
        const design::Evaluation& r = ev_rows[q];
        std::string& row = parts[q];
        row.reserve(std::size_t(16 * (n + 4 + int(info.size()))));
        fmt::format_to(std::back_inserter(row), "{}", done + b + std::int64_t(q));
        for (int k = 0; k < n; ++k) append(row, x[q * std::size_t(n) + std::size_t(k)]);
        const double viol = r.solved ? r.max_violation() : nan;
        const bool feasible = r.solved && viol <= design::kFeasibilityTolerance;
        append(row, r.solved ? r.objective : nan);
        row += feasible ? ",1" : ",0";
        append(row, viol);
        for (std::size_t c = 0; c < info.size(); ++c) append(row, r.solved && c < r.value.size() ? r.value[c] : nan);
        row += '\n';
      }
    });
    std::string rows;
    std::size_t bytes = 0;
    for (const std::string& row : parts) bytes += row.size();
    rows.reserve(bytes);
    for (const std::string& row : parts) rows += row;
    rows = ranks.gather(rows);
    bool write_failed = false;
    if (ranks.root()) {
      f << rows << std::flush;
      if (!f) {
        err << "hmt sweep: " << csv_path << ": cannot write the file\n";
        write_failed = true;
      }
    }
    if (ranks.any(write_failed)) return kExitFailure;
    done += m;
    if (!a.quiet) err << fmt::format("hmt sweep: {} of {} designs\n", done, total);
  }
  if (!ranks.root()) return done == total ? 0 : kExitInterrupted;
  f.close();
  out->add(csv_path);
  // The summary from the whole file (a resumed sweep's rows included).
  std::ifstream in(csv_path);
  std::string line;
  std::getline(in, line);
  std::int64_t rows = 0, feasible = 0;
  double best = std::numeric_limits<double>::infinity();
  std::vector<double> best_x;
  while (std::getline(in, line)) {
    std::vector<std::string> c;
    std::stringstream ls(line);
    for (std::string s; std::getline(ls, s, ',');) c.push_back(s);
    if (c.size() < std::size_t(n + 3)) continue;
    ++rows;
    if (c[std::size_t(n + 2)] != "1") continue;
    ++feasible;
    const double o = std::stod(c[std::size_t(n + 1)]);
    if (o < best) {
      best = o;
      best_x.clear();
      for (int k = 0; k < n; ++k) best_x.push_back(std::stod(c[std::size_t(k + 1)]));
    }
  }
  nlohmann::json j = plan_json;
  j["command"] = "sweep";
  j["objective"] = ev->figure_names().front();
  j["designs"] = rows;
  j["feasible"] = feasible;
  j["complete"] = rows == total;
  if (!best_x.empty()) {
    nlohmann::json d = nlohmann::json::object();
    for (int k = 0; k < n; ++k) d[vars.vars[std::size_t(k)].name] = best_x[std::size_t(k)];
    j["best"] = {{"objective", best}, {"design", d}};
  }
  if (!out->write(json_path, [&](std::ostream& s) { s << j.dump(1) << "\n"; })) return kExitFailure;
  // The objective over two variables: feasible designs coloured by it, the others grey.
  std::string why;
  if (a.plot && n >= 2 && io::gnuplot_found(why)) {
    int ix = 0, iy = 1;
    if (!a.plot_vars.empty()) {
      const auto comma = a.plot_vars.find(',');
      const auto find = [&](const std::string& name) {
        for (int k = 0; k < n; ++k)
          if (vars.vars[std::size_t(k)].name == name) return k;
        return -1;
      };
      ix = comma == std::string::npos ? -1 : find(a.plot_vars.substr(0, comma));
      iy = comma == std::string::npos ? -1 : find(a.plot_vars.substr(comma + 1));
      if (ix < 0 || iy < 0 || ix == iy) {
        err << "hmt sweep: --plot-vars " << one_line(a.plot_vars) << ": give two free variables, NAME,NAME\n";
        return kExitBadInput;
      }
    }
    const std::string png = out->prefix() + "_sweep.png", gp_path = out->prefix() + "_sweep.gp";
    std::ofstream gp(gp_path);
    gp << "set datafile separator ','\nset datafile missing ''\nset terminal pngcairo size 900,700 font 'sans,11'\n"
       << fmt::format("set output '{}'\nset title \"{} — {} designs ({})\" noenhanced\n", png, column(file.layout ? file.layout->name : file.problem.name),
                      rows, a.method)
       << fmt::format("set xlabel '{}' noenhanced\nset ylabel '{}' noenhanced\nset cblabel '{}' noenhanced\nset grid\nset palette rgbformulae 33,13,10\n",
                      vars.vars[std::size_t(ix)].name, vars.vars[std::size_t(iy)].name, ev->figure_names().front())
       << fmt::format("plot '{0}' every ::1 using {1}:(column({3}) == 0 ? column({2}) : NaN) with points pt 7 ps 0.5 lc rgb '#bbbbbb' title 'infeasible', \\\n"
                      "     '{0}' every ::1 using {1}:(column({3}) == 1 ? column({2}) : NaN):(column({4})) with points pt 7 ps 0.7 palette title 'feasible'\n",
                      csv_path, ix + 2, iy + 2, n + 3, n + 2);
    gp.close();
    if (io::run_gnuplot(gp_path, why)) out->add(png);
    else if (!a.quiet) err << "hmt sweep: " << why << "\n";
  } else if (a.plot && n >= 2 && !a.quiet) {
    err << "hmt sweep: " << why << "\n";
  }
  if (a.format == "json") std::cout << j.dump(1) << "\n";
  else if (!a.quiet) {
    std::cout << fmt::format("hmt sweep — {}\n  {} designs ({}, seed {}), {} feasible{}\n", a.problem, rows, a.method, a.seed, feasible,
                             rows == total ? "" : fmt::format(" (of {}: interrupted; --resume goes on)", total));
    if (!best_x.empty()) {
      std::cout << fmt::format("  best feasible: {} = {:.6g}\n", ev->figure_names().front(), best);
      for (int k = 0; k < n; ++k) std::cout << fmt::format("    {:<28} {:.6g}\n", vars.vars[std::size_t(k)].name, best_x[std::size_t(k)]);
    }
    if (ranks.size() > 1) std::cout << fmt::format("  on {} MPI ranks × {} threads\n", ranks.size(), a.threads);
    std::cout << "  wrote " << out->list() << "\n";
  }
  return rows == total ? 0 : kExitInterrupted;
}

}  // namespace

std::function<int()> add_sweep(CLI::App& app) {
  auto args = std::make_shared<SweepArgs>();
  CLI::App* s = app.add_subcommand("sweep", "Evaluate a design problem's free variables over a grid, Latin hypercube or Sobol' points");
  s->add_option("problem", args->problem, "Design problem TOML")->required();
  s->add_option("--method", args->method, "grid, lhs or sobol")->check(CLI::IsMember({"grid", "lhs", "sobol"}));
  s->add_option("--points", args->points, "Designs (a grid rounds down to k^d)")->check(CLI::Range(1LL, 100000000LL));
  s->add_option("--seed", args->seed, "Seed of the Latin hypercube")->check(CLI::Range(0LL, 4294967295LL));
  s->add_option("--out-dir", args->out_dir, "Folder for the outputs (created if missing)");
  s->add_option("--format", args->format, "csv (always written) or json (also prints the summary)")->check(CLI::IsMember({"csv", "json"}));
  s->add_option("--threads", args->threads, "Threads (0: all cores; the file does not depend on it)")->check(CLI::Range(0, 1024));
  s->add_flag("--resume", args->resume, "Continue a sweep that was stopped, from its last complete row");
  s->add_option("--plot-vars", args->plot_vars, "The plot's axes: NAME,NAME (default the first two free variables)");
  s->add_flag("--no-plot{false}", args->plot, "Do not draw the plot");
  s->add_flag("--quiet", args->quiet, "No progress on stderr; no report");
  return [args] { return run_sweep(*args); };
}

}  // namespace hmt::cli

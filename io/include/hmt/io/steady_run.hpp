#pragma once
// Running a steady-state problem's sweep, and its outputs: a readable summary,
// CSV and JSON records (one per point), and gnuplot diagrams.
#include <atomic>
#include <functional>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hmt/batch.hpp"
#include "hmt/io/problem.hpp"

namespace hmt::io {

struct SteadyRun {
  PointTable points;
  Eigen::ArrayXd v_kmh;  // vehicle speed [km/h]
  Eigen::ArrayXd F_t;    // tractive force [N]
  std::vector<std::string> range;  // per point, a [topology]'s range ("" unsolved); empty otherwise
  Eigen::Index requested = 0;  // points of the sweep; fewer are in the table when it was interrupted
  bool interrupted() const { return points.omega_e.size() < requested; }
};

// Memory a sweep of n points holds while it runs [bytes] (inputs, the table, a chunk).
double steady_memory_bytes(Eigen::Index n);
// Size of its CSV file [bytes], about.
double steady_csv_bytes(Eigen::Index n);

// Evaluates the problem's sweep (schedule: forward solves; speed: inverse solves) in chunks
// of points, calling progress(done, total) after each. When o.cancel is set the sweep stops
// after the chunk running then: the table holds the points before it (a prefix, complete).
SteadyRun run_steady(const SteadyProblem& p, const BatchOptions& o = {},
                     const std::function<void(Eigen::Index, Eigen::Index)>& progress = {});

// The output columns, in order: the OperatingPoint fields with v_kmh and F_t
// after omega_o... as documented in README.md; with a [topology], `range` last (for such
// problems L_mech holds every mesh loss, L_gear_1 and L_gear_2 are 0). Unsolved points leave numeric
// cells empty (CSV) or null (JSON); their status says why.
// Both stream record by record (no copy of the table), calling progress(done, total) now and
// then; a set `cancel` stops them after a whole record (the JSON is still closed). They return
// the number of records written.
using ProgressFn = std::function<void(Eigen::Index, Eigen::Index)>;
Eigen::Index write_csv(std::ostream& out, const SteadyRun& run, const ProgressFn& progress = {},
                       const std::atomic<bool>* cancel = nullptr);
Eigen::Index write_json(std::ostream& out, const SteadyProblem& p, const SteadyRun& run, const ProgressFn& progress = {},
                        const std::atomic<bool>* cancel = nullptr);

// The report printed by `hmt steady`.
std::string steady_summary(const SteadyProblem& p, const SteadyRun& run);

// Draws `<prefix>_drive.png` (tractive force vs speed) and `<prefix>_power.png`
// (P_h/P_in, P_m/P_in and η vs speed) from the CSV at csv_path with gnuplot.
// The force axis stops at 1.5 times the largest force above a tenth of the top
// speed, so that the constant-power hyperbola near standstill does not flatten the rest.
// Returns the files written, or nullopt with `why` set when gnuplot is missing or fails.
std::optional<std::vector<std::string>> plot_steady(const SteadyProblem& p, const SteadyRun& run, const std::string& csv_path,
                                                    const std::string& prefix, std::string& why);

}  // namespace hmt::io

#pragma once
// Design problem files (TOML) for `hmt optimise`. Format in README.md ("Design
// problems"); validated like steady problems: one-line ProblemError naming file,
// line, key and value.
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hmt/design/evaluator.hpp"
#include "hmt/design/layout_design.hpp"
#include "hmt/io/cycle_problem.hpp"
#include "hmt/io/problem.hpp"

namespace hmt::io {

struct SolverSettings {
  std::string name = "ipopt";
  int starts = 1;
  unsigned seed = 1;
  int max_evaluations = 0;
};

struct DesignFile {
  design::DesignProblem problem;
  SteadyProblem machine;     // the base machine (its sweep, if any, is not used)
  SolverSettings solver;
  nlohmann::json echo;       // the design file's own tables
  std::optional<CycleProblem> cycle;  // a cycle design: the file read as a cycle problem
  std::optional<design::LayoutDesignProblem> layout;  // a [topology] design (problem, space unused)
};

DesignFile load_design_problem(const std::string& path);

// A design file's evaluator on its exact model (no smoothing) and the free variables it takes:
// a layout's continuous variables (its tooth counts at their starts), a cycle or duty design's
// free parameters. For sweeps. Throws std::invalid_argument from the evaluator's checks.
struct ExactEvaluator {
  std::unique_ptr<design::Evaluator> evaluator;
  design::FreeVariables variables;
};
ExactEvaluator exact_evaluator(const DesignFile& f);

// A duty CSV (columns v_kmh, F_kN and either weight or t_s — a trace: each sample weighs the
// time to the next —, optional engine_rpm and label); `path` is for messages only.
std::vector<design::DutyPoint> parse_duty_csv(const std::string& text, const std::string& path, double default_omega_e);
DesignFile parse_design_problem(const std::string& text, const std::string& path);

}  // namespace hmt::io

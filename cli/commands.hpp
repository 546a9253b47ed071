#pragma once
// Subcommands of `hmt`. Each registers its options on the app and returns the
// function that runs it; that function returns the process exit code.
#include <cstdint>
#include <functional>

#include <CLI/CLI.hpp>

#include "hmt/input_file.hpp"

namespace hmt::cli {

inline constexpr int kExitBadInput = 2;  // malformed problem, unknown key, infeasible request...
inline constexpr int kExitFailure = 1;   // anything else that went wrong (a solver that did not converge)
inline constexpr int kExitInfeasible = 3;  // a design problem with no feasible design found

// The largest input file a command reads whole: a quarter of the memory available now
// (HMT_MEMORY_LIMIT_MB, when set, stands for the available memory: for tests and shared machines).
std::uintmax_t input_size_limit();
// The memory a command may plan to hold: hmt::memory_budget() (input_file.hpp).
using hmt::memory_budget;

std::function<int()> add_steady(CLI::App& app);
std::function<int()> add_fit(CLI::App& app);
std::function<int()> add_size_laws(CLI::App& app);
std::function<int()> add_optimise(CLI::App& app);
std::function<int()> add_simulate(CLI::App& app);
std::function<int()> add_study(CLI::App& app);
std::function<int()> add_ranges(CLI::App& app);
std::function<int()> add_sweep(CLI::App& app);

}  // namespace hmt::cli

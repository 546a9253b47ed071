#pragma once
// The fuzz targets: every reader of user files, fed arbitrary bytes. Each must end in a
// result or in the reader's own documented error (ProblemError, MapError) — never a crash,
// a leak, undefined behaviour, a hang or another exception, which abort (libFuzzer reports
// them). Used by the libFuzzer executables (fuzz_main.cpp, one per target) and by the
// ordinary test that replays tests/fuzz/regressions/ and tests/fuzz/seeds/.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace hmt::fuzz {

using Target = void (*)(const std::uint8_t* data, std::size_t size);

// Steady problem files; a problem that reads is also evaluated (16 points of its sweep).
void steady_problem(const std::uint8_t* data, std::size_t size);
// Design problem files; one that reads has its base design evaluated (duties up to 64 points).
void design_problem(const std::uint8_t* data, std::size_t size);
// Problem files are read as if they were in problems/ (HMT_FUZZ_DIR), so that a seed's
// base = "…" and duty file = "…" resolve.
// Efficiency maps (the size modulo 3 picks --unit), duty CSVs, the catalogue CSV.
void efficiency_map(const std::uint8_t* data, std::size_t size);
void duty_csv(const std::uint8_t* data, std::size_t size);
void catalogue(const std::uint8_t* data, std::size_t size);
// Cycle problem files (`hmt simulate`); one that reads runs its first 0.2 s (a step of at
// least 1 ms, at most 4 halvings). Speed traces (CSV).
void cycle_problem(const std::uint8_t* data, std::size_t size);
void trace_csv(const std::uint8_t* data, std::size_t size);
// Power-range study files (`hmt study power-range`); one that reads runs (at most 64 powers).
void power_range(const std::uint8_t* data, std::size_t size);
// Topology problem files (`hmt ranges`); one that reads is analysed (at most 24 members).
void topology_problem(const std::uint8_t* data, std::size_t size);
// Engine data files ([engine] fuel_map, full_load_file; the size's parity picks which): a
// fuel map that reads gets its minimum-fuel line under a full-load curve at its top torque.
void engine_csv(const std::uint8_t* data, std::size_t size);

struct NamedTarget {
  const char* name;
  Target run;
};
inline const std::vector<NamedTarget>& targets() {
  static const std::vector<NamedTarget> t = {{"steady_problem", steady_problem},
                                             {"design_problem", design_problem},
                                             {"efficiency_map", efficiency_map},
                                             {"duty_csv", duty_csv},
                                             {"catalogue", catalogue},
                                             {"cycle_problem", cycle_problem},
                                             {"trace_csv", trace_csv},
                                             {"power_range", power_range},
                                             {"topology_problem", topology_problem},
                                             {"engine_csv", engine_csv}};
  return t;
}

}  // namespace hmt::fuzz

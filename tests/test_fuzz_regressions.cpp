// Every input the fuzzers found (tests/fuzz/regressions/TARGET/) and every seed
// (tests/fuzz/seeds/TARGET/, the shipped problems and duty files) through its fuzz target:
// each must end in a result or a reader's documented error. A failure aborts the process.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "targets.hpp"

namespace fs = std::filesystem;

namespace {

std::string bytes(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

int replay(const hmt::fuzz::NamedTarget& t, const fs::path& dir, const std::string& ext = "") {
  int n = 0;
  if (!fs::is_directory(dir)) return 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (!e.is_regular_file() || (!ext.empty() && e.path().extension() != ext)) continue;
    if (e.path().filename() == "README.md") continue;
    INFO(t.name << " ← " << e.path().string());
    const std::string b = bytes(e.path());
    t.run(reinterpret_cast<const std::uint8_t*>(b.data()), b.size());
    ++n;
  }
  return n;
}

}  // namespace

TEST_CASE("Fuzz regression inputs and seeds run through every reader without a crash", "[fuzz][errors]") {
  const fs::path root = HMT_FUZZ_INPUTS_DIR;
  const fs::path problems = fs::path(HMT_SOURCE_DIR) / "problems";
  int total = 0;
  for (const auto& t : hmt::fuzz::targets()) {
    int n = replay(t, root / "regressions" / t.name) + replay(t, root / "seeds" / t.name);
    const std::string name = t.name;
    if (name == "steady_problem" || name == "design_problem" || name == "cycle_problem" || name == "power_range" ||
        name == "topology_problem")
      n += replay(t, problems, ".toml");
    if (name == "trace_csv") n += replay(t, problems / "cycles", ".csv");
    if (name == "engine_csv") n += replay(t, problems / "engines", ".csv");
    if (name == "duty_csv") n += replay(t, problems, ".csv");
    INFO(t.name);
    CHECK(n > 0);
    total += n;
  }
  CHECK(total >= 20);
}

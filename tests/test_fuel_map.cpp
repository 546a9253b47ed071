// Fuel maps and full-load files as read, the minimum-fuel operating line against a brute-force
// search of the map, and the engine speed plan of a trace (fuel_map.hpp, operating_line.hpp,
// engine_speed_plan.hpp, io/engine_maps.hpp).
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "hmt/engine_speed_plan.hpp"
#include "hmt/io/cycle_problem.hpp"
#include "hmt/io/engine_maps.hpp"
#include "hmt/io/problem.hpp"
#include "hmt/units.hpp"

using namespace hmt;
namespace fs = std::filesystem;

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}
const fs::path kEngines = fs::path(HMT_SOURCE_DIR) / "problems" / "engines";
const std::string kMapFile = (kEngines / "cat3126e_205kW_advisor_fuel_map.csv").string();
const std::string kFullFile = (kEngines / "cat3126e_205kW_advisor_full_load.csv").string();

EngineDynamics cat_engine() {
  EngineDynamics e;
  e.full_load = io::parse_full_load_csv(slurp(kFullFile), kFullFile);
  e.drag = PiecewiseLinear{{0.0}, {50.0}};
  FuelMap m = io::parse_fuel_map_csv(slurp(kMapFile), kMapFile);
  io::check_fuel_map(m, e, kMapFile);
  e.fuel_map = m;
  return e;
}

}  // namespace

TEST_CASE("The shipped Cat 3126E files read as the source gives them", "[fuel]") {
  const EngineDynamics e = cat_engine();
  const FuelMap& m = *e.fuel_map;
  CHECK(m.basis == FuelMap::Basis::rate);
  CHECK(m.speed.size() == 86);
  CHECK(m.torque.size() == 55);
  CHECK(m.above_full_load == 377);  // the data README's count of extrapolated cells
  CHECK(e.full_load.x.size() == 86);
  // At a grid point the map is the file's value (0.7156 g/s at 699.96 rpm, 101 N·m).
  CHECK(std::abs(m.rate(699.96 * units::rpm, 101.0) - 0.7156e-3) < 1e-12);
  // Fuel cut while motored, and nothing at zero brake power.
  CHECK(m.rate(1500 * units::rpm, -50.0) == 0.0);
  CHECK(m.rate(1500 * units::rpm, 0.0) == 0.0);
  // Peak power 205.7 kW near 2180 rpm (the file's header).
  CHECK(std::abs(e.max_power() / 1e3 - 205.7) < 0.1);
  CHECK(m.inside(1000 * units::rpm, 500.0));
  CHECK_FALSE(m.inside(600 * units::rpm, 500.0));
  CHECK_FALSE(m.inside(1000 * units::rpm, 0.5));
}

TEST_CASE("The operating line is the map's minimum-fuel line (brute force over the map)", "[fuel]") {
  const EngineDynamics e = cat_engine();
  const FuelMap& m = *e.fuel_map;
  const double lo = m.speed.front(), hi = m.speed.back();
  const OperatingLine l = min_fuel_line(e, lo, hi);
  REQUIRE(l.power.size() > 150);
  // The line's top is the engine's peak power within the map.
  CHECK(std::abs(l.power.back() - e.max_power()) < 0.005 * e.max_power());
  for (std::size_t k = 0; k < l.power.size(); k += 7) {
    const double P = l.power[k];
    INFO("P = " << P / 1e3 << " kW at " << l.speed[k] / units::rpm << " rpm");
    // Every point of the line is an operating point: within the map and the full-load curve.
    CHECK(l.torque[k] <= e.full_load_torque(l.speed[k]) * (1 + 1e-9));
    CHECK(m.inside(l.speed[k], l.torque[k]));
    CHECK(std::abs(l.torque[k] * l.speed[k] - P) < 1e-6 * P);
    // Brute force: every speed at 0.02 rpm.
    double best = std::numeric_limits<double>::infinity();
    for (double w = lo; w <= hi; w += 0.02 * units::rpm) {
      const double T = P / w;
      if (T < m.torque.front() || T > std::min(e.full_load_torque(w), m.torque.back())) continue;
      best = std::min(best, m.rate(w, T));
    }
    REQUIRE(std::isfinite(best));
    CHECK(l.fuel_rate[k] <= best * (1 + 1e-9));        // no speed burns less
    CHECK(l.fuel_rate[k] >= best * (1 - 2e-4));        // and the line's fuel is the map's there
    CHECK(std::abs(l.fuel_rate[k] - m.rate(l.speed[k], l.torque[k])) < 1e-15);
  }
  // The line runs the engine slower than its rated speed for most powers: the point of a CVT.
  CHECK(l.speed_at(0.5 * e.max_power()) < 0.8 * e.rated_speed());
}

TEST_CASE("Fuel-map and full-load files: each bad row names the file, line and value", "[fuel][errors]") {
  const std::string good = "# comment\nspeed_rpm,torque_Nm,fuel_g_per_s\n1000,10,1\n1000,20,2\n2000,10,2\n2000,20,3\n";
  REQUIRE_NOTHROW(io::parse_fuel_map_csv(good, "m.csv"));
  struct Case {
    const char* what;
    std::string csv;
    std::vector<std::string> says;
  };
  const std::vector<Case> cases = {
      {"unknown column", "speed_rpm,torque_Nm,fuel_kg\n1000,10,1\n", {"m.csv:1:", "fuel_kg"}},
      {"two fuel columns", "speed_rpm,torque_Nm,fuel_g_per_s,fuel_g_per_kWh\n1000,10,1,200\n", {"m.csv:1:", "one fuel column"}},
      {"unsorted speeds", "speed_rpm,torque_Nm,fuel_g_per_s\n2000,10,1\n2000,20,2\n1000,10,2\n1000,20,3\n",
       {"m.csv:4:", "speed_rpm = 1000", "does not follow 2000"}},
      {"unsorted torques", "speed_rpm,torque_Nm,fuel_g_per_s\n1000,20,1\n1000,10,2\n", {"m.csv:3:", "torque_Nm = 10"}},
      {"ragged grid (a torque missing)", "speed_rpm,torque_Nm,fuel_g_per_s\n1000,10,1\n1000,20,2\n2000,10,2\n3000,10,2\n",
       {"m.csv:5:", "ragged"}},
      {"ragged grid (a torque differs)", "speed_rpm,torque_Nm,fuel_g_per_s\n1000,10,1\n1000,20,2\n2000,10,2\n2000,25,3\n",
       {"m.csv:5:", "torque_Nm = 25"}},
      {"ragged last speed", "speed_rpm,torque_Nm,fuel_g_per_s\n1000,10,1\n1000,20,2\n2000,10,2\n", {"m.csv", "ragged"}},
      {"negative fuel", "speed_rpm,torque_Nm,fuel_g_per_s\n1000,10,-1\n", {"m.csv:2:", "fuel_g_per_s = -1"}},
      {"non-finite fuel", "speed_rpm,torque_Nm,fuel_g_per_s\n1000,10,nan\n", {"m.csv:2:", "fuel_g_per_s = 'nan'"}},
      {"zero BSFC", "speed_rpm,torque_Nm,fuel_g_per_kWh\n1000,10,0\n", {"m.csv:2:", "fuel_g_per_kWh = 0"}},
      {"ragged row", "speed_rpm,torque_Nm,fuel_g_per_s\n1000,10\n", {"m.csv:2:", "2 cells"}},
      {"one speed only", "speed_rpm,torque_Nm,fuel_g_per_s\n1000,10,1\n1000,20,2\n", {"m.csv", "two speeds"}},
  };
  for (const Case& c : cases) {
    INFO(c.what);
    try {
      io::parse_fuel_map_csv(c.csv, "m.csv");
      FAIL("accepted");
    } catch (const io::ProblemError& e) {
      const std::string msg = e.what();
      INFO(msg);
      CHECK(msg.find('\n') == std::string::npos);
      for (const std::string& s : c.says) CHECK(msg.find(s) != std::string::npos);
    }
  }
  CHECK_THROWS_WITH(io::parse_full_load_csv("speed_rpm,torque_Nm\n1000,500\n900,600\n", "f.csv"),
                    Catch::Contains("f.csv:3:") && Catch::Contains("speed_rpm = 900"));
  CHECK_THROWS_WITH(io::parse_full_load_csv("speed_rpm,torque_Nm\n1000,-5\n2000,600\n", "f.csv"),
                    Catch::Contains("f.csv:2:") && Catch::Contains("torque_Nm = -5"));
  {
    // A map that does not reach the full-load curve (more than 1 % short), named with the value.
    EngineDynamics e;
    e.full_load = io::parse_full_load_csv("speed_rpm,torque_Nm\n1000,500\n2000,400\n", "f.csv");
    FuelMap m = io::parse_fuel_map_csv("speed_rpm,torque_Nm,fuel_g_per_s\n1000,10,1\n1000,480,2\n2000,10,2\n2000,480,3\n", "m.csv");
    CHECK_THROWS_WITH(io::check_fuel_map(m, e, "m.csv"), Catch::Contains("m.csv") &&
                                                             Catch::Contains("480 N·m") &&
                                                             Catch::Contains("500 N·m at 1000 rpm"));
    // Within 1 % it covers (the Cat map's 1081 N·m against 1085 N·m), and counts what is above.
    FuelMap ok = io::parse_fuel_map_csv("speed_rpm,torque_Nm,fuel_g_per_s\n1000,10,1\n1000,496,2\n2000,10,2\n2000,496,3\n", "m.csv");
    REQUIRE_NOTHROW(io::check_fuel_map(ok, e, "m.csv"));
    CHECK(ok.above_full_load == 1);  // 496 N·m at 2000 rpm, above its 400 N·m
    // Nor may the map's speeds fall short of the curve's.
    FuelMap narrow = io::parse_fuel_map_csv("speed_rpm,torque_Nm,fuel_g_per_s\n1200,10,1\n1200,500,2\n2000,10,2\n2000,500,3\n", "m.csv");
    CHECK_THROWS_WITH(io::check_fuel_map(narrow, e, "m.csv"), Catch::Contains("1200–2000 rpm"));
  }
}

TEST_CASE("The engine speed plan keeps the trace reachable and the speed rate-limited", "[fuel]") {
  io::CycleProblem p = io::load_cycle_problem((fs::path(HMT_SOURCE_DIR) / "problems" / "sort2_bus.toml").string());
  io::set_strategy(p, EngineControl::Strategy::operating_line);
  const PiecewiseLinear plan = plan_engine_speed(p.spec, p.cycle, p.cycle.control);
  const auto& oc = std::get<OutputCoupled<double>>(p.spec.transmission.circuit);
  const double i_fr = p.spec.vehicle.final_drive, r_w = p.spec.vehicle.wheel_radius;
  double w_max = 0;
  for (std::size_t k = 0; k < plan.x.size(); ++k) {
    const double w = plan.y[k];
    INFO("t = " << plan.x[k]);
    CHECK(w >= p.cycle.control.omega_lo - 1e-9);
    CHECK(w <= p.cycle.control.omega_hi + 1e-9);
    // The trace's speed (previewed) lies below the lockup speed at the planned engine speed.
    const double v = p.cycle.trace->speed(plan.x[k] + p.cycle.driver.preview);
    CHECK(std::abs(v) * i_fr / r_w <= std::abs(lockup_ratio(oc)) * w + 1e-9);
    if (k > 0) CHECK(std::abs(w - plan.y[k - 1]) <= p.cycle.control.rate * (plan.x[k] - plan.x[k - 1]) * (1 + 1e-9));
    w_max = std::max(w_max, w);
  }
  // The cruise at 50 km/h needs little power; the plan still stays below the set speed's 1800 rpm mostly.
  double below = 0;
  for (double w : plan.y) below += w < 1800 * units::rpm;
  CHECK(below / double(plan.y.size()) > 0.5);
  CHECK(w_max <= 2400 * units::rpm);
}

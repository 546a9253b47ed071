#include "hmt/io/topology_problem.hpp"

#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <ostream>

#include <fmt/format.h>

#include "hmt/io/gnuplot.hpp"
#include "hmt/range_circuit.hpp"
#include "hmt/io/toml_reader.hpp"
#include "hmt/units.hpp"

namespace hmt::io {
namespace {

// A member by name; fails naming the key.
int member_of(TableReader& r, const Topology& t, const std::string& key, bool ground_ok) {
  const std::string name = r.string(key);
  const int k = t.member(name);
  if (k == kGround && !ground_ok) r.fail(key, "\"ground\" is not a shaft here");
  if (k == -2) r.fail(key, "not one of topology.members");
  return k;
}

// A ratio: a number, or an exact rational as a string ("67/44").
double ratio_of(TableReader& r, const std::string& key) {
  if (auto s = r.optional_string_if_string(key)) {
    const auto slash = s->find('/');
    double p = 0, q = 1;
    const auto num = [&](const std::string& x, double& v) {
      const auto res = std::from_chars(x.data(), x.data() + x.size(), v);
      return res.ec == std::errc() && res.ptr == x.data() + x.size();
    };
    if (slash == std::string::npos ? !num(*s, p) : !(num(s->substr(0, slash), p) && num(s->substr(slash + 1), q)) || q == 0)
      r.fail(key, "expected a number or a ratio \"p/q\" of two numbers");
    return p / q;
  }
  return r.number(key);
}

}  // namespace

TopologyProblem parse_topology_problem(const std::string& text, const std::string& path) {
  const toml::table doc = parse_toml(text, path);
  TopologyProblem p;
  p.path = path;
  p.echo = to_json(doc);
  TableReader top(doc, path, "");
  p.name = top.optional_string("name").value_or("");
  p.description = top.optional_string("description").value_or("");
  p.source = top.optional_string("source").value_or("");
  if (top.has("circuit")) top.fail("circuit", "a [topology] gives the layout: drop circuit");
  {
    TableReader g = top.table("gears");
    p.final_drive = g.positive("final_drive", 1e3);
    p.wheel_radius = g.positive("wheel_radius_m", 10.0);
    g.done();
  }
  p.pump = read_unit_table(top.table("pump"));
  p.motor = read_unit_table(top.table("motor"));
  if (top.has("fluid")) {
    TableReader f = top.table("fluid");
    (void)f.positive("viscosity_Pas", 10.0);
    (void)f.positive("density_kgm3", 1e5);
    (void)f.positive("bulk_modulus_Pa", 1e12);
    f.done();
  }
  {
    TableReader e = top.table("engine");
    p.omega_e = e.positive("speed_rpm", 1e5) * units::rpm;
    (void)e.optional_positive("power_kW", 1e5);
    (void)e.optional_positive("torque_Nm", 1e7);
    e.done();
  }
  // Steady and design tables are theirs to check (hmt steady, hmt optimise); hmt ranges
  // needs none of them.
  for (const char* k : {"sweep", "limits", "design", "duty", "requirements", "solver", "shift_targets"}) top.skip(k);
  p.topology = read_topology(top.table("topology"), p.pump.displacement, p.motor.displacement);
  top.done();
  return p;
}

Topology read_topology(TableReader tt, double D_1, double D_2) {
  Topology t;
  const auto names = tt.strings("members");
  if (names.size() > 100) tt.fail("members", "more than 100 members");
  for (std::size_t k = 0; k < names.size(); ++k) {
    if (names[k] == "ground") tt.fail("members", "\"ground\" is reserved (ω = 0): do not list it");
    if (t.member(names[k]) != -2) tt.fail("members", fmt::format("'{}' is named twice", names[k]));
    t.members.push_back(names[k]);
  }
  {
    TableReader in = tt.table("input");
    t.input = member_of(in, t, "member", false);
    in.done();
    TableReader out = tt.table("output");
    t.output = member_of(out, t, "member", false);
    out.done();
  }
  if (tt.has("planetary"))
    for (TableReader& r : tt.tables("planetary")) {
      TopoPlanetary g;
      g.name = r.string("name");
      g.sun = member_of(r, t, "sun", false);
      g.carrier = member_of(r, t, "carrier", false);
      g.ring = member_of(r, t, "ring", false);
      const long long zs = r.integer("z_sun", 0), zr = r.integer("z_ring", 0), n = r.integer("planets", 3);
      if (zs <= 0 || zs > 10000) r.fail("z_sun", "must be a positive tooth count");
      if (zr <= zs || zr > 10000) r.fail("z_ring", "must be a tooth count above z_sun");
      if (n < 1 || n > 64) r.fail("planets", "must be 1 to 64");
      g.z_sun = int(zs);
      g.z_ring = int(zr);
      g.planets = int(n);
      g.double_planet = r.choice("planet", {"single", "double"}, "single") == "double";
      g.eta0 = r.optional_positive("eta0").value_or(1.0);
      if (!(g.eta0 >= 0.01 && g.eta0 <= 1.0)) r.fail("eta0", "must be an efficiency in (0, 1], at least 0.01");
      r.done();
      t.planetaries.push_back(g);
    }
  if (tt.has("gear"))
    for (TableReader& r : tt.tables("gear")) {
      TopoGear g;
      g.name = r.string("name");
      g.from = member_of(r, t, "from", false);
      g.to = member_of(r, t, "to", false);
      g.ratio = ratio_of(r, "ratio");
      if (g.ratio == 0.0) r.fail("ratio", "must not be zero");
      if (!(std::abs(g.ratio) >= 1e-3 && std::abs(g.ratio) <= 1e3)) r.fail("ratio", "its magnitude must be in [0.001, 1000] (its physical range)");
      g.eta = r.optional_positive("eta").value_or(1.0);
      if (!(g.eta >= 0.01 && g.eta <= 1.0)) r.fail("eta", "must be an efficiency in (0, 1], at least 0.01");
      r.done();
      t.gears.push_back(g);
    }
  bool have_pump = false, have_motor = false;
  for (TableReader& r : tt.tables("unit")) {
    const std::string name = r.choice("name", {"pump", "motor"});
    TopoUnit& u = name == "pump" ? t.pump : t.motor;
    if ((name == "pump" ? have_pump : have_motor)) r.fail("name", "the " + name + " is given twice");
    (name == "pump" ? have_pump : have_motor) = true;
    u.name = name;
    u.shaft = member_of(r, t, "shaft", false);
    u.eps_min = r.optional_number("eps_min").value_or(name == "pump" ? -1.0 : 0.0);
    u.eps_max = r.optional_number("eps_max").value_or(1.0);
    if (!(u.eps_min >= -1.0 && u.eps_max <= 1.0 && u.eps_min <= u.eps_max)) r.fail("eps_min", "needs −1 ≤ eps_min ≤ eps_max ≤ 1");
    if (name == "motor" && u.eps_max <= 0.0) r.fail("eps_max", "the motor's setting must reach above 0");
    r.done();
  }
  if (!have_pump || !have_motor) tt.fail("unit", "give both units: { name = \"pump\", shaft = … } and { name = \"motor\", shaft = … }");
  if (tt.has("clutch"))
    for (TableReader& r : tt.tables("clutch")) {
      TopoClutch c;
      c.name = r.string("name");
      c.a = member_of(r, t, "a", false);
      c.b = member_of(r, t, "b", true);
      if (c.a == c.b) r.fail("b", fmt::format("joins member '{}' to itself", t.members[std::size_t(c.a)]));
      r.done();
      t.clutches.push_back(c);
    }
  if (tt.has("range") && tt.is_array("range") && tt.tables("range").size() > 32) tt.fail("range", "more than 32 ranges");
  for (TableReader& r : tt.tables("range")) {
    TopoRange g;
    g.name = r.string("name");
    for (const std::string& c : r.strings("engaged")) {
      int k = -1;
      for (std::size_t i = 0; i < t.clutches.size(); ++i)
        if (t.clutches[i].name == c) k = int(i);
      if (k < 0) r.fail("engaged", fmt::format("'{}' is not one of topology.clutch", c));
      g.engaged.push_back(k);
    }
    r.done();
    t.ranges.push_back(g);
  }
  const std::string shifts = tt.choice("shifts", {"any", "synchronous"}, "any");
  tt.done();
  t.D_1 = D_1;
  t.D_2 = D_2;
  try {
    find_idle_members(t);
    t.validate();
  } catch (const std::invalid_argument& e) {
    throw ProblemError(fmt::format("{}: {}", one_line(tt.file()), one_line(e.what())));
  }
  if (shifts == "synchronous")
    for (const ShiftPoint& s : analyse_ranges(t).shifts)
      if (!s.synchronous)
        throw ProblemError(fmt::format("{}: topology.shifts = \"synchronous\": the shift {} → {} (clutch {}) is not synchronous: its "
                                       "slip does not vanish anywhere on the settings path",
                                       one_line(tt.file()), s.from, s.to, s.clutch));
  return t;
}

TopologyProblem load_topology_problem(const std::string& path) {
  return parse_topology_problem(read_text_file(path, "problem file"), path);
}

nlohmann::json ranges_json(const TopologyProblem& p, const RangeAnalysis& a) {
  nlohmann::json ranges = nlohmann::json::array(), shifts = nlohmann::json::array();
  const double to_kmh = p.omega_e * p.wheel_radius / p.final_drive / units::kmh;
  for (const RangeSummary& r : a.ranges) {
    nlohmann::json fm = nlohmann::json::array();
    for (std::size_t k = 0; k < r.full_mechanical_ratios.size(); ++k)
      fm.push_back({{"ratio", r.full_mechanical_ratios[k]}, {"unit_at_rest", r.full_mechanical_unit[k]}});
    ranges.push_back({{"name", r.name},
                      {"engaged", r.engaged},
                      {"ratio_min", number_or_null(r.ratio_min)},
                      {"ratio_max", number_or_null(r.ratio_max)},
                      {"bounded", r.bounded},
                      {"v_min_kmh", number_or_null(r.ratio_min * to_kmh)},
                      {"v_max_kmh", number_or_null(r.ratio_max * to_kmh)},
                      {"full_mechanical_ratios", [&] {
                         nlohmann::json x = nlohmann::json::array();
                         for (double v : r.full_mechanical_ratios) x.push_back(v);
                         return x;
                       }()},
                      {"full_mechanical", fm}});
  }
  for (const ShiftPoint& s : a.shifts)
    shifts.push_back({{"from", s.from},
                      {"to", s.to},
                      {"clutch", s.clutch},
                      {"ratio", number_or_null(s.ratio)},
                      {"v_kmh", number_or_null(s.ratio * to_kmh)},
                      {"synchronous", s.synchronous},
                      {"eps_1", s.synchronous ? nlohmann::json(s.eps_1) : nlohmann::json(nullptr)},
                      {"eps_2", s.synchronous ? nlohmann::json(s.eps_2) : nlohmann::json(nullptr)}});
  return {{"problem", p.path}, {"name", p.name}, {"source", p.source}, {"engine_rpm", p.omega_e / units::rpm},
          {"ranges", ranges}, {"shifts", shifts}, {"inputs", p.echo}};
}

void write_control_csv(std::ostream& out, const TopologyProblem& p, int points_per_range) {
  const Topology& t = p.topology;
  const std::vector<double> bound = shift_boundaries(t, analyse_ranges(t));
  out << "range,sigma,eps_1,eps_2,ratio,v_kmh,pump_rpm,motor_rpm,used";
  for (const std::string& m : t.members) out << "," << m << "_rpm";
  out << "\n";
  for (std::size_t r = 0; r < t.ranges.size(); ++r) {
    const RangeKinematics k = range_kinematics(t, int(r));
    const double lo = r == 0 ? -std::numeric_limits<double>::infinity() : bound[r - 1], hi = bound[r];
    for (int i = 0; i < points_per_range; ++i) {
      const double sigma = 2.0 * i / (points_per_range - 1);
      const Settings s = settings_at(t, sigma);
      const double a = s.eps_1 * t.D_1, b = s.eps_2 * t.D_2, R = k.ratio(t.output, a, b);
      if (!std::isfinite(R)) continue;
      // used: the schedule runs this range at this ratio (between its shift points).
      // A cell that is not a finite number stays empty (no output holds inf or nan).
      const auto cell = [](double x) { return std::isfinite(x) ? fmt::format("{:.6g}", x) : std::string(); };
      out << fmt::format("{},{:.4f},{:.6g},{:.6g},{:.8g},{},{},{},{:d}", t.ranges[r].name, sigma, s.eps_1, s.eps_2, R,
                         cell(R * p.omega_e * p.wheel_radius / p.final_drive / units::kmh),
                         cell(k.ratio(t.pump.shaft, a, b) * p.omega_e / units::rpm), cell(k.ratio(t.motor.shaft, a, b) * p.omega_e / units::rpm),
                         int(R >= lo - 1e-12 && R <= hi + 1e-12));
      for (std::size_t m = 0; m < t.members.size(); ++m) out << "," << cell(k.ratio(int(m), a, b) * p.omega_e / units::rpm);
      out << "\n";
    }
  }
}

std::optional<std::vector<std::string>> plot_control(const TopologyProblem& p, const std::string& csv, const std::string& prefix, std::string& why) {
  if (!gnuplot_found(why)) return std::nullopt;
  const std::string png = prefix + "_control.png", speeds_png = prefix + "_speeds.png", script = prefix + "_control.gp";
  std::ofstream gp(script);
  if (!gp) {
    why = "cannot write " + script;
    return std::nullopt;
  }
  // One block of rows per range in the CSV: gnuplot's filter picks each range by name, and
  // only the part the schedule uses (used = 1), so that the lines join at the shifts.
  const Topology& t = p.topology;
  std::string settings, speeds;
  for (std::size_t r = 0; r < t.ranges.size(); ++r) {
    const std::string n = t.ranges[r].name;
    const std::string sel = fmt::format("(strcol(1) eq \"{}\" && column('used') == 1 ? column('v_kmh') : NaN)", n);
    settings += fmt::format("{}'{}' using {}:'eps_1' with lines lw 2 title 'ε_1, {}', '{}' using {}:'eps_2' with lines lw 2 dt 2 title 'ε_2, {}'",
                            r ? ", " : "", csv, sel, n, csv, sel, n);
    speeds += fmt::format("{}'{}' using {}:'pump_rpm' with lines lw 2 title 'pump, {}', '{}' using {}:'motor_rpm' with lines lw 2 dt 2 title 'motor, {}'",
                          r ? ", " : "", csv, sel, n, csv, sel, n);
  }
  gp << "set datafile separator ','\nset datafile columnheaders\n"
     << "set terminal pngcairo size 1000,800 font 'sans,10'\nset grid\nset key outside right top noenhanced\n"
     << fmt::format("set output '{}'\nset multiplot layout 2,1 title \"Control table — {} (each range where the schedule uses it)\" noenhanced\n", png, p.name)
     << "set xlabel 'v [km/h]'\nset ylabel 'setting'\nplot " << settings << "\n"
     << "set ylabel 'unit speed [rpm]'\nplot " << speeds << "\nunset multiplot\n";
  // The speed diagram: every member's speed against vehicle speed over each range's whole
  // settings path, a panel per range.
  const int cols = t.ranges.size() > 2 ? 2 : 1, rows = int((t.ranges.size() + std::size_t(cols) - 1) / std::size_t(cols));
  gp << fmt::format("set output '{}'\nset terminal pngcairo size {},{} font 'sans,10'\n", speeds_png, 560 * cols + 200, 380 * rows + 60)
     << fmt::format("set multiplot layout {},{} title \"Speed diagram — {}: member speeds over each range's settings path\" noenhanced\n", rows,
                    cols, p.name)
     << "set xlabel 'v [km/h]'\nset ylabel 'speed [rpm]'\nset key outside right top noenhanced\n";
  for (std::size_t r = 0; r < t.ranges.size(); ++r) {
    std::string lines;
    const std::string sel = fmt::format("(strcol(1) eq \"{}\" ? column('v_kmh') : NaN)", t.ranges[r].name);
    for (std::size_t m = 0; m < t.members.size(); ++m)
      lines += fmt::format("{}'{}' using {}:'{}_rpm' with lines lw 2 lc {} dt {} title '{}'", m ? ", " : "", csv, sel, t.members[m], m % 8 + 1,
                           m / 8 + 1, t.members[m]);
    std::string eng;
    for (int c : t.ranges[r].engaged) eng += (eng.empty() ? "" : "+") + t.clutches[std::size_t(c)].name;
    gp << fmt::format("set title 'range {} ({})' noenhanced\nplot {}\n", t.ranges[r].name, eng.empty() ? "no clutch" : eng, lines);
  }
  gp << "unset multiplot\n";
  gp.close();
  if (!run_gnuplot(script, why)) return std::nullopt;
  return std::vector<std::string>{png, speeds_png};
}

}  // namespace hmt::io

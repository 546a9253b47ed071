#include "hmt/io/design_problem.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "hmt/csv.hpp"
#include "hmt/design/cycle_evaluator.hpp"
#include "hmt/io/csv_rows.hpp"
#include "hmt/options.hpp"
#include "hmt/design/optimise.hpp"
#include "hmt/io/toml_reader.hpp"
#include "hmt/units.hpp"

namespace hmt::io {
namespace {

using design::DutyPoint;
using design::Variable;

// The six parameters of the base machine, in the order of design_space.hpp.
void base_space(const SteadyProblem& m, bool by_lockup, design::DesignSpace& s) {
  s.output_coupled = std::holds_alternative<OutputCoupled<double>>(m.transmission.circuit);
  s.by_lockup = by_lockup;
  double k_p, dep, k_hm;
  std::visit(
      [&](const auto& c) {
        k_p = c.k_p;
        k_hm = c.k_hm;
        if (by_lockup) dep = lockup_ratio(c);
        else if constexpr (std::is_same_v<std::decay_t<decltype(c)>, OutputCoupled<double>>) dep = c.k_mp;
        else dep = c.k_m;
      },
      m.transmission.circuit);
  const char* dep_name = by_lockup ? "lockup_ratio" : s.output_coupled ? "k_mp" : "k_m";
  const double vals[] = {k_p, dep, k_hm, m.transmission.unit_1.displacement / units::cm3_per_rev,
                         m.transmission.unit_2.displacement / units::cm3_per_rev, m.vehicle.final_drive};
  const char* names[] = {"k_p", dep_name, "k_hm", "pump_displacement_cm3", "motor_displacement_cm3", "final_drive"};
  const char* unit[] = {"", "", "", "cm3/rev", "cm3/rev", ""};
  for (int k = 0; k < design::kParameters; ++k) s.vars[k] = {names[k], unit[k], vals[k], vals[k], vals[k], vals[k], false};
}

design::Member member(TableReader& t, const std::string& key, const char* fallback) {
  const std::string m = t.choice(key, {"sun", "ring", "carrier"}, fallback);
  return m == "sun" ? design::Member::sun : m == "ring" ? design::Member::ring : design::Member::carrier;
}

// [design.planetary]: the planetary by members, fixed connection ratios and tooth ranges.
void read_planetary(TableReader t, design::DesignSpace& s) {
  design::PlanetarySpec p;
  const bool oc = s.output_coupled;
  p.engine = member(t, "engine", "carrier");
  p.output = member(t, "output", "ring");
  p.unit = member(t, "unit", "sun");
  if (p.engine == p.output || p.engine == p.unit || p.output == p.unit)
    t.fail("unit", "engine, output and unit must be three different members (sun, ring, carrier)");
  p.a = t.optional_positive("engine_ratio", 1e3).value_or(1.0);
  p.b = t.optional_positive("output_ratio", 1e3).value_or(1.0);
  p.c = t.optional_positive("unit_ratio", 1e3).value_or(1.0);
  const long long planets = t.integer("planets", 3);
  if (planets < 2 || planets > 8) t.fail("planets", "must be 2 to 8");
  p.planets = int(planets);
  const long long pmin = t.integer("planet_teeth_min", 13);
  if (pmin < 8 || pmin > 250) t.fail("planet_teeth_min", "must be 8 to 250");
  p.planet_min = int(pmin);
  const auto range = [&](const char* key, int& lo, int& hi) {
    TableReader r = t.table(key);
    const long long a = r.integer("min", 0), b = r.integer("max", 0);
    if (a < 8) r.fail("min", "a gear needs at least 8 teeth");
    if (a > 500) r.fail("min", "more than 500 teeth is not a planetary this tool designs");
    if (b < a) r.fail("max", fmt::format("must not be below min = {}", a));
    if (b > 500) r.fail("max", "more than 500 teeth is not a planetary this tool designs");
    lo = int(a);
    hi = int(b);
    r.done();
  };
  range("sun_teeth", p.sun_min, p.sun_max);
  range("ring_teeth", p.ring_min, p.ring_max);
  p.integer = t.boolean("integer", true);
  if (design::tooth_pairs(p).empty())
    t.fail("ring_teeth", fmt::format("no tooth pair within the ranges assembles with {} planets (R − S even, "
                                     "(R − S)/2 ≥ {} planet teeth, (S + R)/planets integral)", p.planets, p.planet_min));
  // The ratio the layout makes must be positive over the whole range.
  const double lo = double(p.ring_min) / p.sun_max, hi = double(p.ring_max) / p.sun_min;
  for (double i : {lo, hi}) {
    const auto [r1, r2] = design::planetary_ratios<double>(p, oc, i);
    if (!(r1 > 0 && r2 > 0 && std::isfinite(r1) && std::isfinite(r2)))
      t.fail("unit", fmt::format("this layout gives {} = {:.4g}, {} = {:.4g} at R/S = {:.4g}: both must be positive",
                                 oc ? "k_p" : "k_m", r1, oc ? "k_mp" : "k_hm", r2, i));
  }
  t.done();
  design::Variable& v = s.vars[design::kPlanetaryRatio];
  v = {"planetary_ratio", "", std::sqrt(lo * hi), lo, hi, std::sqrt(lo * hi), true};
  s.free.push_back(design::kPlanetaryRatio);
  s.planetary = p;
}

void read_design_table(TableReader d, design::DesignSpace& s) {
  for (int k = 0; k < design::kParameters; ++k) {
    Variable& v = s.vars[k];
    if (!d.has(v.name)) continue;
    if (!d.is_table(v.name)) {
      // A number: fixed at that value.
      v.base = v.lower = v.upper = v.start = d.positive(v.name, 1e6);
      continue;
    }
    TableReader t = d.table(v.name);
    v.lower = t.positive("min", 1e6);
    v.upper = t.positive("max", 1e6);
    if (!(v.upper > v.lower)) t.fail("max", fmt::format("must be above min = {:g}", v.lower));
    v.start = t.optional_positive("start", 1e6).value_or(std::clamp(v.base, v.lower, v.upper));
    if (v.start < v.lower || v.start > v.upper) t.fail("start", fmt::format("outside [{:g}, {:g}]", v.lower, v.upper));
    t.done();
    v.free = true;
    s.free.push_back(k);
  }
  if (d.has("planetary")) {
    // The planetary makes two of the ratios: they cannot also be design variables.
    const int taken[2] = {s.output_coupled ? 0 : 1, s.output_coupled ? 1 : 2};
    for (int k : taken)
      if (d.has(s.vars[k].name) || d.has("lockup_ratio"))
        d.fail(d.has("lockup_ratio") ? "lockup_ratio" : s.vars[k].name,
               "the planetary's members and teeth make this ratio: leave it out of [design]");
    read_planetary(d.table("planetary"), s);
  }
  d.done();
}

constexpr double kMaxDutyWeight = 1e100;

// A force in kN as newtons (positive when asked); a value beyond a double in newtons is refused.
double newtons(TableReader& t, const std::string& key, bool positive = false) {
  const double kN = positive ? t.positive(key) : t.number(key);
  if (!std::isfinite(kN * units::kN)) t.fail(key, "beyond what a double holds in newtons");
  return kN * units::kN;
}

DutyPoint read_point(TableReader t, double default_omega_e, bool weighted) {
  DutyPoint p;
  p.label = t.optional_string("label").value_or("");
  p.v = t.positive("v_kmh", 1e3) * units::kmh;
  p.F = newtons(t, "F_kN");
  p.omega_e = t.optional_positive("engine_rpm", 1e5).value_or(default_omega_e / units::rpm) * units::rpm;
  p.weight = weighted ? t.number("weight") : 0.0;
  if (p.weight < 0) t.fail("weight", "must not be negative");
  // Weights are relative; past this, weight × loss power would overflow to an infinite objective.
  if (p.weight > kMaxDutyWeight) t.fail("weight", "must be at most 1e100 (weights are relative)");
  t.done();
  return p;
}

void read_solver(TableReader o, SolverSettings& out) {
  out.name = o.optional_string("name").value_or(out.name);
  try {
    (void)design::SolverChoice::parse(out.name);
  } catch (const OptionError& e) {
    o.fail("name", "one of \"ipopt\", \"nlopt\", \"nlopt:ALGORITHM\" (an NLopt algorithm such as LN_COBYLA)");
  }
  const long long starts = o.integer("starts", 1), seed = o.integer("seed", 1), maxe = o.integer("max_evaluations", 0);
  if (starts < 1 || starts > 1000) o.fail("starts", "must be 1 to 1000");
  if (seed < 0) o.fail("seed", "must not be negative");
  if (maxe < 0 || maxe > 100000000) o.fail("max_evaluations", "must be 0 (the solver's default) to 100000000");
  if (seed > 4294967295LL) o.fail("seed", "must be below 2^32");
  out.starts = int(starts);
  out.seed = unsigned(seed);
  out.max_evaluations = int(maxe);
  o.done();
}

// A design problem on a [topology] (layout_design.hpp): the machine tables with the layout,
// [design] with objective and variables, [duty] and [requirements] for duty_loss, [solver].
void parse_layout_design(TableReader& top, DesignFile& f, const std::string& path, const std::filesystem::path& dir) {
  if (!top.has("base")) {  // else f.machine is the base file's
    f.machine.path = path;
    read_machine(top, f.machine);
  }
  design::LayoutDesignProblem L;
  L.path = path;
  L.name = top.optional_string("name").value_or("");
  L.description = top.optional_string("description").value_or("");
  L.source = top.optional_string("source").value_or("");
  L.base = *f.machine.topology;
  L.units = f.machine.transmission;
  L.omega_e = f.machine.engine.speed;
  L.final_drive = f.machine.vehicle.final_drive;
  L.wheel_radius = f.machine.vehicle.wheel_radius;
  L.dp_max = f.machine.transmission.limits.dp_max;
  if (top.has("sweep")) top.skip("sweep");  // hmt steady's
  const Topology& t = L.base;
  const double to_ratio = L.final_drive / L.wheel_radius / L.omega_e;  // [1/(m/s)]
  TableReader d = top.table("design");
  const std::string obj = d.choice("objective", {"shift_targets", "duty_loss", "size"});
  L.objective = obj == "shift_targets" ? design::LayoutObjective::shift_targets
                : obj == "size"        ? design::LayoutObjective::size
                                       : design::LayoutObjective::duty_loss;
  for (TableReader& v : d.tables("variables")) {
    design::LayoutVariable lv;
    const std::string name = v.string("name");
    lv.var.name = name;
    // element.NAME.key, or pump/motor.displacement_cm3
    const auto dot = name.find('.'), dot2 = name.rfind('.');
    const std::string kind = name.substr(0, dot), key = name.substr(dot2 + 1);
    const std::string elem = dot != dot2 ? name.substr(dot + 1, dot2 - dot - 1) : "";
    const auto find = [&](const auto& list) {
      for (std::size_t k = 0; k < list.size(); ++k)
        if (list[k].name == elem) return int(k);
      v.fail("name", fmt::format("no {} named '{}' in the [topology]", kind, elem));
    };
    if (kind == "gear" && key == "ratio" && dot != dot2) {
      lv.knob = design::LayoutKnob::gear_ratio;
      lv.element = find(t.gears);
      lv.var.base = t.gears[std::size_t(lv.element)].ratio;
    } else if (kind == "planetary" && (key == "z_sun" || key == "z_ring") && dot != dot2) {
      lv.knob = key == "z_sun" ? design::LayoutKnob::z_sun : design::LayoutKnob::z_ring;
      lv.element = find(t.planetaries);
      const TopoPlanetary& g = t.planetaries[std::size_t(lv.element)];
      lv.var.base = key == "z_sun" ? g.z_sun : g.z_ring;
      lv.integer = true;
    } else if ((kind == "pump" || kind == "motor") && key == "displacement_cm3" && dot == dot2) {
      lv.knob = kind == "pump" ? design::LayoutKnob::pump_displacement : design::LayoutKnob::motor_displacement;
      lv.var.base = (kind == "pump" ? t.D_1 : t.D_2) / units::cm3_per_rev;
      lv.var.unit = "cm3/rev";
    } else {
      v.fail("name", "one of \"gear.NAME.ratio\", \"planetary.NAME.z_sun\", \"planetary.NAME.z_ring\", "
                     "\"pump.displacement_cm3\", \"motor.displacement_cm3\"");
    }
    lv.var.lower = v.number("min");
    lv.var.upper = v.number("max");
    if (!(lv.var.upper > lv.var.lower)) v.fail("max", "must be above min");
    if (lv.knob != design::LayoutKnob::gear_ratio && !(lv.var.lower > 0)) v.fail("min", "must be positive");
    if (lv.var.lower * lv.var.upper <= 0) v.fail("min", "a ratio's bounds must have one sign (a zero ratio is singular)");
    lv.var.start = v.optional_number("start").value_or(lv.var.base);
    if (lv.var.start < lv.var.lower || lv.var.start > lv.var.upper) v.fail("start", "outside [min, max]");
    lv.var.free = true;
    if (lv.integer) {
      const long long step = v.integer("multiple_of", 1);
      if (step < 1 || step > 1000) v.fail("multiple_of", "must be 1 to 1000");
      lv.step = int(step);
      if (lv.var.upper - lv.var.lower > 2000) v.fail("max", "more than 2000 tooth counts: narrow the bounds");
    } else if (v.has("multiple_of")) {
      v.fail("multiple_of", "only tooth counts are integers");
    }
    for (const auto& o : L.vars)
      if (o.var.name == name) v.fail("name", "given twice");
    v.done();
    L.vars.push_back(lv);
  }
  if (L.vars.empty()) d.fail("variables", "no design variables");
  const std::size_t points = t.ranges.size() + 1;
  if (L.objective == design::LayoutObjective::shift_targets) {
    const auto required = [&](const char* k) {
      auto v = d.optional_numbers(k);
      if (!v) d.fail(k, "missing: the targets of objective = \"shift_targets\"");
      return *v;
    };
    const auto kmh = required("shift_targets_kmh");
    const auto eps = required("shift_targets_eps_1");
    const std::string what = fmt::format("needs {} values: range {} at rest, the {} shifts, the last range's top", points,
                                         t.ranges.front().name, points - 2);
    if (kmh.size() != points) d.fail("shift_targets_kmh", what);
    if (eps.size() != points) d.fail("shift_targets_eps_1", what);
    for (double v : kmh) L.target_ratio.push_back(v * units::kmh * to_ratio);
    L.target_eps_1 = eps;
  } else {
    for (const char* k : {"shift_targets_kmh", "shift_targets_eps_1"})
      if (d.has(k)) d.fail(k, "belongs to objective = \"shift_targets\"");
  }
  L.shifts_in_travel = d.boolean("shifts_in_travel", false);
  L.require_assembly = d.boolean("require_assembly", true);
  if (!L.require_assembly && L.objective != design::LayoutObjective::shift_targets)
    d.fail("require_assembly", "only shift targets are kinematic enough to skip assembly; duty_loss solves the layout");
  if (auto v = d.optional_positive("top_speed_kmh", 1e3)) L.top_speed = *v * units::kmh;
  const std::string rc = d.choice("range_choice", {"schedule", "best_efficiency"}, "best_efficiency");
  L.range_choice = rc == "schedule" ? RangeChoice::schedule : RangeChoice::best_efficiency;
  d.done();
  if (L.objective != design::LayoutObjective::shift_targets) {
    TableReader q = top.table("duty");
    if (q.has("file") == q.has("points")) q.fail_table("give the duty as points = [...] or file = \"...\"");
    if (q.has("file")) {
      const std::string csv = (dir / q.string("file")).string();
      L.duty = parse_duty_csv(read_text_file(csv, "duty file"), csv, L.omega_e);
    } else {
      for (TableReader& pt : q.tables("points")) L.duty.push_back(read_point(std::move(pt), L.omega_e, true));
    }
    double total = 0;
    for (const auto& x : L.duty) total += x.weight;
    if (!(total > 0 && std::isfinite(total))) q.fail_table("the duty weights must add up to a positive number");
    q.done();
    L.speed_law = design::SpeedLaw::catalogue;  // as today's duty designs
    if (top.has("requirements")) {
      TableReader r = top.table("requirements");
      if (auto v = r.optional_positive("dp_max_bar", 1e4)) L.dp_max = *v * units::bar;
      const std::string law = r.choice("unit_speed_law", {"catalogue", "none"}, "catalogue");
      L.speed_law = law == "catalogue" ? design::SpeedLaw::catalogue : design::SpeedLaw::none;
      if (r.has("max_force_kN") || r.has("max_force_speed_kmh"))
        L.requirements.push_back({"max force", r.positive("max_force_speed_kmh", 1e3) * units::kmh, newtons(r, "max_force_kN", true), L.omega_e, 0});
      if (r.has("top_speed_kmh") || r.has("top_speed_force_kN"))
        L.requirements.push_back({"top speed", r.positive("top_speed_kmh", 1e3) * units::kmh, newtons(r, "top_speed_force_kN"), L.omega_e, 0});
      r.done();
    }
    if (!std::isfinite(L.dp_max)) top.fail("requirements", fmt::format("{} needs dp_max_bar ([requirements] or [limits])", obj));
  } else {
    for (const char* k : {"duty", "requirements"})
      if (top.has(k)) top.fail(k, "belongs to objective = \"duty_loss\"");
  }
  f.solver.name = "nlopt:LD_SLSQP";
  if (top.has("solver")) read_solver(top.table("solver"), f.solver);
  try {
    design::check_layout(L);
  } catch (const std::invalid_argument& e) {
    throw ProblemError(fmt::format("{}: {}", one_line(path), one_line(e.what())));
  }
  f.layout = std::move(L);
}

}  // namespace

std::vector<DutyPoint> parse_duty_csv(const std::string& text, const std::string& path, double default_omega_e) {
  CsvRows rows(text, path);
  const std::string& shown = rows.shown();
  std::vector<DutyPoint> pts;
  std::vector<double> t;
  if (rows.read_header()) {
    const int c_v = rows.column("v_kmh"), c_F = rows.column("F_kN"), c_w = rows.column("weight"), c_t = rows.column("t_s");
    const int c_rpm = rows.column("engine_rpm"), c_label = rows.column("label");
    if (c_v < 0 || c_F < 0 || (c_w < 0) == (c_t < 0)) rows.fail("header needs v_kmh, F_kN and one of weight, t_s");
    while (rows.next()) {
      DutyPoint p;
      p.v = rows.number(c_v) * units::kmh;
      if (!(p.v > 0)) rows.fail(fmt::format("v_kmh = {}: must be positive", p.v / units::kmh));
      p.F = rows.number(c_F) * units::kN;
      if (!std::isfinite(p.F)) rows.fail(fmt::format("F_kN = {}: beyond what a double holds in newtons", rows.number(c_F)));
      p.omega_e = c_rpm >= 0 ? rows.number(c_rpm) * units::rpm : default_omega_e;
      if (!(p.omega_e > 0)) rows.fail("engine_rpm must be positive");
      if (c_label >= 0) p.label = rows.cells()[std::size_t(c_label)];
      if (c_w >= 0) {
        p.weight = rows.number(c_w);
        if (p.weight < 0) rows.fail(fmt::format("weight = {}: must not be negative", p.weight));
        if (p.weight > kMaxDutyWeight) rows.fail(fmt::format("weight = {}: must be at most 1e100 (weights are relative)", p.weight));
      } else {
        t.push_back(rows.number(c_t));
        if (t.size() > 1 && !(t.back() > t[t.size() - 2])) rows.fail(fmt::format("t_s = {}: times must increase", t.back()));
      }
      pts.push_back(p);
    }
  }
  if (!t.empty()) {
    for (std::size_t i = 0; i < pts.size(); ++i) {
      pts[i].weight = i + 1 < t.size() ? t[i + 1] - t[i] : (pts.size() > 1 ? t[i] - t[i - 1] : 1.0);
      if (!std::isfinite(pts[i].weight))
        throw ProblemError(fmt::format("{}: t_s = {:g}: the time step after it is not a finite number of seconds", shown, t[i]));
      if (pts[i].weight > kMaxDutyWeight)
        throw ProblemError(fmt::format("{}: t_s = {:g}: the time step after it is above 1e100 s", shown, t[i]));
    }
  }
  if (pts.empty()) throw ProblemError(fmt::format("{}: no duty points", shown));
  return pts;
}

DesignFile parse_design_problem(const std::string& text, const std::string& path) {
  const toml::table doc = parse_toml(text, path);
  DesignFile f;
  f.echo = to_json(doc);
  TableReader top(doc, path, "");
  design::DesignProblem& p = f.problem;
  p.path = path;
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  // A layout design: the [topology] in this file, or in the base file.
  std::optional<SteadyProblem> base_machine;
  if (top.has("base") && !top.has("cycle")) {
    for (const char* k : {"circuit", "topology", "gears", "pump", "motor", "fluid", "engine", "limits"})
      if (top.has(k)) top.fail(k, "give the machine either by base = \"...\" or in this file, not both");
    const std::string base = top.string("base");
    try {
      base_machine = load_steady_problem((dir / base).string());
    } catch (const ProblemError& e) {
      top.fail("base", e.what());
    }
  }
  if (top.has("topology") || (base_machine && base_machine->topology)) {
    if (base_machine) {
      for (const char* k : {"topology", "gears", "pump", "motor", "fluid", "engine", "limits"})
        if (top.has(k)) top.fail(k, "give the machine either by base = \"...\" or in this file, not both");
      f.machine = *base_machine;
    }
    parse_layout_design(top, f, path, dir);
    top.done();
    return f;
  }
  // A [cycle]: the designs are judged on a work cycle; the file is a cycle problem
  // (docs/simulate.md) plus [design], [objective], [requirements] and [solver].
  const bool cycle = top.has("cycle");
  if (cycle) {
    if (top.has("base")) top.fail("base", "a cycle design gives its machine in the file (base = \"...\" is for duty designs)");
    f.cycle = parse_cycle_problem(text, path, {"design", "objective", "requirements", "solver"});
    for (const char* k : {"engine", "inertia", "vehicle", "hydraulics", "simulation", "cycle", "control", "source"}) top.skip(k);
  }
  if (base_machine) {
    f.machine = *base_machine;  // read and checked above
  } else if (cycle) {
    f.machine = f.cycle->machine;
    read_machine(top, f.machine, true);  // marks the machine's keys read (the cycle reader checked them)
  } else {
    f.machine.path = path;
    read_machine(top, f.machine);
  }
  p.name = top.optional_string("name").value_or(f.machine.name);
  p.description = top.optional_string("description").value_or("");
  p.base = f.machine.transmission;
  p.base.limits = {};  // the requirements below are the limits of a design
  p.wheel_radius = f.machine.vehicle.wheel_radius;

  TableReader d = top.table("design");
  const bool oc = std::holds_alternative<OutputCoupled<double>>(p.base.circuit);
  const char* dep = oc ? "k_mp" : "k_m";
  if (d.has(oc ? "k_m" : "k_mp")) d.fail(oc ? "k_m" : "k_mp", fmt::format("not a ratio of this circuit (it has {})", dep));
  if (d.has(dep) && d.has("lockup_ratio")) d.fail("lockup_ratio", fmt::format("give either {} or lockup_ratio, not both", dep));
  base_space(f.machine, !d.has(dep) && !d.is_table("planetary"), p.space);
  p.space.vars[design::kPlanetaryRatio] = {"planetary_ratio", "", 0, 0, 0, 0, false};
  read_design_table(d, p.space);
  if (p.space.n_free() == 0) d.fail_table("no free variable: give at least one as { min = …, max = … }");
  // Unit speeds and torques depend on the ratios only through k_p, k_mp·i_FR (or k_m/k_hm)
  // and i_FR/k_hm: with the dependent ratio, k_hm and the final drive all free, one
  // direction changes nothing.
  if (p.space.vars[1].free && p.space.vars[2].free && p.space.vars[5].free)
    d.fail("final_drive", fmt::format("with {} and k_hm also free, one direction of the design changes nothing "
                                      "(only {} and i_FR/k_hm matter): fix one of the three",
                                      p.space.vars[1].name, oc ? "k_mp·i_FR" : "k_m/k_hm"));

  double omega_e = f.machine.engine.speed;
  if (cycle) {
    if (top.has("duty")) top.fail("duty", "a cycle design is judged on its [cycle], not on duty points: drop [duty]");
    if (top.has("pareto")) top.fail("pareto", "the Pareto sweep is for duty designs");
    if (p.space.vars[5].free) d.fail("final_drive", "a cycle design keeps the machine's final drive: fix it");
    design::CycleDesign c;
    c.machine = f.cycle->spec;
    c.cycle = f.cycle->cycle;
    c.options = f.cycle->options;
    c.options.output_interval = 0.0;
    p.cycle = c;
  } else {
    TableReader t = top.table("duty");
    const double w = t.optional_positive("engine_rpm", 1e5).value_or(omega_e / units::rpm) * units::rpm;
    omega_e = w;
    if (t.has("file") == t.has("points")) t.fail_table("give the duty as points = [...] or file = \"...\"");
    if (t.has("file")) {
      const std::string name = t.string("file");
      const std::string csv = (dir / name).string();
      p.duty = parse_duty_csv(read_text_file(csv, "duty file"), csv, w);
    } else {
      for (TableReader& pt : t.tables("points")) p.duty.push_back(read_point(std::move(pt), w, true));
      if (p.duty.empty()) t.fail("points", "no duty points");
    }
    double total = 0;
    for (const auto& x : p.duty) total += x.weight;
    if (!(total > 0)) t.fail_table("the duty weights add up to zero");
    if (!std::isfinite(total)) t.fail_table("the duty weights add up to more than a double holds");
    t.done();
  }
  design::Requirements& r = p.req;
  r.dp_max = f.machine.transmission.limits.dp_max;
  r.engine_power = f.machine.engine.power_at_speed();
  r.lockup_engine_speed = omega_e;
  if (top.has("requirements")) {
    TableReader q = top.table("requirements");
    if (cycle)
      for (const char* k : {"top_speed_kmh", "top_speed_force_kN", "max_force_kN", "max_force_speed_kmh", "lockup_kmh_min",
                            "lockup_kmh_max", "engine_power_kW"})
        if (q.has(k))
          q.fail(k, "a duty requirement: a cycle design has speed_error_rms_kmh, speed_error_max_kmh, dp_max_bar, "
                    "unit_speed_law, no_relief, max_size_cm3");
    if (auto v = q.optional_positive("dp_max_bar", 1e4)) r.dp_max = *v * units::bar;
    if (auto v = q.optional_positive("engine_power_kW", 1e5)) r.engine_power = *v * units::kW;
    const std::string law = q.choice("unit_speed_law", {"catalogue", "similarity", "none"}, "catalogue");
    r.speed_law = law == "catalogue" ? design::SpeedLaw::catalogue : law == "similarity" ? design::SpeedLaw::similarity : design::SpeedLaw::none;
    if (r.speed_law == design::SpeedLaw::similarity) {
      const auto& u1 = f.machine.transmission.unit_1;
      const auto& u2 = f.machine.transmission.unit_2;
      if (!std::isfinite(u1.max_speed) || !std::isfinite(u2.max_speed))
        q.fail("unit_speed_law", "\"similarity\" scales the base units' max_speed_rpm: give both in [pump] and [motor]");
      r.pump_base_speed = u1.max_speed;
      r.motor_base_speed = u2.max_speed;
      r.pump_base_cm3 = u1.displacement / units::cm3_per_rev;
      r.motor_base_cm3 = u2.displacement / units::cm3_per_rev;
    }
    if (q.has("top_speed_kmh") || q.has("top_speed_force_kN"))
      r.points.push_back({"top speed", q.positive("top_speed_kmh", 1e3) * units::kmh, newtons(q, "top_speed_force_kN"), omega_e, 0});
    if (q.has("max_force_kN") || q.has("max_force_speed_kmh"))
      r.points.push_back({"max force", q.positive("max_force_speed_kmh", 1e3) * units::kmh, newtons(q, "max_force_kN", true), omega_e, 0});
    if (auto v = q.optional_positive("lockup_kmh_min", 1e3)) r.lockup_low = *v * units::kmh;
    if (auto v = q.optional_positive("lockup_kmh_max", 1e3)) r.lockup_high = *v * units::kmh;
    if (r.lockup_low && r.lockup_high && !(*r.lockup_high > *r.lockup_low))
      q.fail("lockup_kmh_max", "must be above lockup_kmh_min");
    if (auto v = q.optional_positive("max_size_cm3", 1e6)) r.max_size_cm3 = *v;
    if (cycle) {
      if (auto v = q.optional_positive("speed_error_rms_kmh", 1e3)) p.cycle->speed_error_rms = *v * units::kmh;
      if (auto v = q.optional_positive("speed_error_max_kmh", 1e3)) p.cycle->speed_error_max = *v * units::kmh;
      p.cycle->no_relief = q.boolean("no_relief", false);
      if ((p.cycle->speed_error_rms || p.cycle->speed_error_max) && !p.cycle->cycle.trace)
        q.fail(p.cycle->speed_error_rms ? "speed_error_rms_kmh" : "speed_error_max_kmh", "needs a trace in [cycle]");
    }
    q.done();
  } else {
    r.speed_law = design::SpeedLaw::catalogue;
  }
  if (top.has("objective")) {
    TableReader o = top.table("objective");
    if (cycle) {
      const std::string m = o.choice("minimise", {"cycle_loss", "engine_energy", "fuel", "size"}, "cycle_loss");
      p.objective = m == "size" ? design::Objective::size : design::Objective::loss;
      p.cycle->objective = m == "engine_energy" ? design::CycleObjective::engine_energy
                           : m == "fuel"        ? design::CycleObjective::fuel
                                                : design::CycleObjective::loss;
      if (m == "fuel" && !p.cycle->machine.engine.fuel_map) o.fail("minimise", "fuel needs the engine's fuel map in [engine] (fuel_map = \"FILE.csv\" or the bsfc_… keys)");
    } else {
    const std::string m = o.choice("minimise", {"loss", "size", "weighted"}, "loss");
    p.objective = m == "loss" ? design::Objective::loss : m == "size" ? design::Objective::size : design::Objective::weighted;
    if (p.objective == design::Objective::weighted) p.size_weight = o.positive("size_weight_kW_per_cm3", 1e6);
    }
    o.done();
  }
  if (top.has("pareto")) {
    TableReader o = top.table("pareto");
    const long long n = o.integer("points", 0);
    if (n != 0 && (n < 3 || n > 50)) o.fail("points", "must be 0 (none) or 3 to 50");
    p.pareto_points = int(n);
    o.done();
  }
  if (top.has("solver")) read_solver(top.table("solver"), f.solver);
  top.done();
  return f;
}

ExactEvaluator exact_evaluator(const DesignFile& f) {
  ExactEvaluator e;
  if (f.layout) {
    std::vector<double> x0;
    for (const auto& v : f.layout->vars) x0.push_back(v.var.start);
    auto le = std::make_unique<design::LayoutEvaluator>(*f.layout, x0);
    e.variables = le->variables();
    e.evaluator = std::move(le);
  } else if (f.problem.cycle) {
    e.evaluator = std::make_unique<design::CycleEvaluator>(f.problem, f.problem.objective);
    e.variables = f.problem.space.free_variables();
  } else {
    e.evaluator = std::make_unique<design::DutyEvaluator>(f.problem, f.problem.objective, std::nullopt, false);
    e.variables = f.problem.space.free_variables();
  }
  return e;
}

DesignFile load_design_problem(const std::string& path) {
  return parse_design_problem(read_text_file(path, "design problem file"), path);
}

}  // namespace hmt::io

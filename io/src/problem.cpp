#include "hmt/io/problem.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include <fmt/format.h>

#include "hmt/input_file.hpp"
#include "hmt/io/toml_reader.hpp"
#include "hmt/io/topology_problem.hpp"
#include "hmt/options.hpp"
#include "hmt/size_scaling.hpp"
#include "hmt/units.hpp"

namespace hmt::io {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// An efficiency: (0, 1], and at least 0.01 (below it a machine is no machine; 1e-308 had run
// the power-range study into NaN).
void require_efficiency(TableReader& r, const std::string& key, double v) {
  if (!(v >= 0.01 && v <= 1.0)) r.fail(key, "must be an efficiency in (0, 1], at least 0.01");
}

double optional_efficiency(TableReader& r, const std::string& key) {
  auto v = r.optional_number(key);
  if (!v) return 1.0;
  require_efficiency(r, key, *v);
  return *v;
}

double nonnegative(TableReader& r, const std::string& key) {
  const double v = r.number(key);
  if (v < 0.0) r.fail(key, "a loss coefficient must not be negative");
  if (v > 1e12) r.fail(key, "must be at most 1e12 (its physical range)");
  return v;
}

// A [*.loss] block for a unit of displacement D [m³/rad]. With reference_displacement_cm3
// (written by `hmt fit`) the model is carried to D by the size laws (size_scaling.hpp).
LossModel<double> read_loss(TableReader r, double D) {
  const std::string model = r.choice(
      "model", {"lossless", "constant", "pourmovahed", "wilson", "schloesser", "mccandlish_dorey", "polynomial"});
  const std::optional<double> ref_cm3 = r.optional_positive("reference_displacement_cm3", 1e5);
  const std::optional<double> gap = r.optional_number("gap_exponent");
  if (gap && !ref_cm3) r.fail("gap_exponent", "needs reference_displacement_cm3 (the size the model was fitted at)");
  if (gap && (*gap < 0.0 || *gap > 1.5)) r.fail("gap_exponent", "must be in [0, 1.5] (clearances ∝ λ^g)");
  const double D_ref = ref_cm3.value_or(0.0) * units::cm3_per_rev;
  LossModel<double> m;
  if (model == "lossless") {
    m = Lossless{};
  } else if (model == "constant") {
    const double eta_v = r.number("eta_v");
    require_efficiency(r, "eta_v", eta_v);
    const double eta_hm = r.number("eta_hm");
    require_efficiency(r, "eta_hm", eta_hm);
    m = ConstantEfficiency<double>{eta_v, eta_hm};
  } else if (model == "polynomial") {
    if (!ref_cm3) r.fail("model", "the polynomial's coefficients are absolute: give reference_displacement_cm3");
    const long long order = r.integer("order", 3);
    if (order < 1 || order > kPolynomialMaxOrder) r.fail("order", "must be 1 to 4");
    m = zero_polynomial<double>(int(order), D_ref);
    // Terms left out are 0; any sign is allowed (the losses are clamped at 0).
    std::vector<double> c = coefficient_values(m);
    const auto names = coefficient_names(m);
    for (std::size_t k = 0; k < names.size(); ++k) c[k] = r.optional_number(names[k]).value_or(0.0);
    m = with_values<double>(m, c.data());
  } else {
    // Wilson is Pourmovahed with C_st = C_h = 0; either may be given explicitly as 0.
    if (model == "wilson") {
      for (const char* k : {"C_st", "C_h"})
        if (auto v = r.optional_number(k); v && *v != 0.0) r.fail(k, "the Wilson model has no such term (use model = \"pourmovahed\")");
      m = Pourmovahed<double>{};
    } else if (model == "pourmovahed") {
      m = Pourmovahed<double>{};
    } else if (model == "schloesser") {
      m = Schloesser<double>{};
    } else {
      m = McCandlishDorey<double>{};
    }
    const auto names = coefficient_names(m);
    std::vector<double> c(names.size(), 0.0);
    for (std::size_t k = 0; k < names.size(); ++k)
      if (!(model == "wilson" && (names[k] == "C_st" || names[k] == "C_h"))) c[k] = nonnegative(r, names[k]);
    m = with_values<double>(m, c.data());
  }
  r.done();
  if (ref_cm3) m = scale_to(m, D_ref, D, SizeLaw{gap.value_or(1.0)});
  return m;
}

HydrostaticUnit<double> read_unit(TableReader r) {
  HydrostaticUnit<double> u;
  u.displacement = r.positive("displacement_cm3", 1e5) * units::cm3_per_rev;
  u.max_speed = r.optional_positive("max_speed_rpm", 1e6).value_or(kInf / units::rpm) * units::rpm;
  TableReader loss = r.table("loss");
  if (loss.has("file")) {
    // A loss block in a file of its own, as `hmt fit --out` writes it (path relative to this file).
    const std::string name = loss.string("file");
    loss.done();
    const std::filesystem::path path = std::filesystem::path(r.file()).parent_path() / name;
    std::string text, why;
    if (!read_input_file(path.string(), "loss block file", kMaxProblemFileBytes, text, why)) loss.fail("file", why);
    toml::table block;
    try {
      block = toml::parse(text, path.string());
    } catch (const toml::parse_error& e) {
      loss.fail("file", fmt::format("{}:{}: {}", one_line(path.string()), e.source().begin.line, one_line(e.description())));
    }
    u.loss_model = read_loss(TableReader(block, path.string(), ""), u.displacement);
  } else {
    u.loss_model = read_loss(loss, u.displacement);
  }
  r.done();
  return u;
}

// [gears] for either circuit; the dependent ratio may come from lockup_ratio.
Circuit<double> read_circuit(const std::string& circuit, TableReader& g) {
  GearEfficiencies<double> eta{optional_efficiency(g, "eta_1"), optional_efficiency(g, "eta_2"),
                               optional_efficiency(g, "eta_mech")};
  const double k_p = g.number("k_p");
  const double k_hm = g.number("k_hm");
  const char* dependent = circuit == "output_coupled" ? "k_mp" : "k_m";
  const char* other = circuit == "output_coupled" ? "k_m" : "k_mp";
  if (g.has(other)) g.fail(other, fmt::format("not a ratio of the {} circuit (it has {})", circuit, dependent));
  const bool has_k = g.has(dependent), has_lockup = g.has("lockup_ratio");
  if (has_k == has_lockup) {
    if (has_k) g.fail("lockup_ratio", fmt::format("give either {} or lockup_ratio, not both", dependent));
    g.fail(dependent, "missing (give it, or lockup_ratio)");
  }
  const auto check_ratio = [&](const char* key, double v, const char* why) {
    if (v == 0.0) g.fail(key, fmt::format("makes the circuit singular ({})", why));
    if (!(std::abs(v) >= 1e-3 && std::abs(v) <= 1e3)) g.fail(key, "its magnitude must be in [0.001, 1000] (its physical range)");
  };
  check_ratio("k_p", k_p, circuit == "output_coupled" ? "the engine would not drive the planetary" : "unit 1 would not be driven");
  check_ratio("k_hm", k_hm, "unit 2 would not reach the output");
  const bool oc = circuit == "output_coupled";
  double k_2;  // k_mp or k_m
  if (has_k) {
    k_2 = g.number(dependent);
    check_ratio(dependent, k_2, "no mechanical path: no lockup point");
  } else {
    const double R_tl = g.number("lockup_ratio");
    check_ratio("lockup_ratio", R_tl, "no lockup point");
    k_2 = oc ? output_coupled_from_lockup(k_p, R_tl, k_hm).k_mp : input_coupled_from_lockup(k_p, R_tl, k_hm).k_m;
  }
  if (oc) {
    const OutputCoupled<double> c{k_p, k_2, k_hm, eta};
    validate(c);
    return c;
  }
  const InputCoupled<double> c{k_p, k_2, k_hm, eta};
  validate(c);
  return c;
}

// Lossless top speed of the output-coupled schedule: lockup at ε_2 = 0.
std::optional<double> schedule_top_speed(const Circuit<double>& c, double omega_e) {
  if (auto oc = std::get_if<OutputCoupled<double>>(&c)) return std::abs(lockup_ratio(*oc) * omega_e);
  return std::nullopt;  // input coupled: ω_o grows without bound as ε_2 → 0
}

Sweep read_sweep(TableReader r, const SteadyProblem& p) {
  Sweep s;
  const std::string mode = r.choice("mode", {"schedule", "speed"},
                                    p.topology ? std::optional<std::string>("speed") : std::nullopt);
  if (p.topology && mode != "speed")
    r.fail("mode", "a [topology] is swept by vehicle speed (mode = \"speed\"); each point's range is chosen by range_choice");
  s.mode = mode == "schedule" ? SweepMode::schedule : SweepMode::speed;
  const long long points = r.integer("points", 101);
  if (points < 2 || points > 10'000'000) r.fail("points", "must be between 2 and 10000000");
  s.points = int(points);

  const std::string load = r.choice("load", {"engine", "output_torque", "tractive_force"}, "engine");
  s.load = load == "engine" ? SweepLoad::engine : load == "output_torque" ? SweepLoad::output_torque : SweepLoad::tractive_force;
  if (r.has("output_torque_Nm") && s.load != SweepLoad::output_torque)
    r.fail("output_torque_Nm", fmt::format("does not go with load = \"{}\"", load));
  if (r.has("tractive_force_kN") && s.load != SweepLoad::tractive_force)
    r.fail("tractive_force_kN", fmt::format("does not go with load = \"{}\"", load));
  if (s.load == SweepLoad::output_torque) s.output_torque = r.number("output_torque_Nm");
  if (s.load == SweepLoad::tractive_force) s.tractive_force = r.number("tractive_force_kN") * units::kN;

  const char* schedule_keys[] = {"eps_1_start", "eps_2_end"};
  const char* speed_keys[] = {"v_kmh_start", "v_kmh_end"};
  if (s.mode == SweepMode::schedule) {
    for (const char* k : speed_keys)
      if (r.has(k)) r.fail(k, "belongs to mode = \"speed\"");
    s.eps_1_start = r.optional_number("eps_1_start").value_or(0.0);
    if (s.eps_1_start < -1.0 || s.eps_1_start > 1.0) r.fail("eps_1_start", "outside the displacement range [-1, 1]");
    s.eps_2_end = r.optional_number("eps_2_end").value_or(1.0);
    if (s.eps_2_end < 0.0 || s.eps_2_end > 1.0) r.fail("eps_2_end", "outside the displacement range [0, 1]");
    if (s.eps_1_start == 1.0 && s.eps_2_end == 1.0) r.fail("eps_1_start", "the sweep covers no range (eps_1_start = 1 and eps_2_end = 1)");
    if (std::holds_alternative<InputCoupled<double>>(p.transmission.circuit) && s.eps_2_end == 0.0)
      r.fail("eps_2_end", "ε_2 = 0 is singular for the input-coupled circuit (unit 2 speed grows without bound)");
  } else {
    for (const char* k : schedule_keys)
      if (r.has(k)) r.fail(k, "belongs to mode = \"schedule\"");
    s.v_start = r.number("v_kmh_start") * units::kmh;
    s.v_end = r.number("v_kmh_end") * units::kmh;
    if (s.v_start == s.v_end) r.fail("v_kmh_end", "equals v_kmh_start: the sweep covers no range");
    if (auto top = p.topology ? std::nullopt : schedule_top_speed(p.transmission.circuit, p.engine.speed)) {
      const double v_top = *top * p.vehicle.wheel_radius / p.vehicle.final_drive;
      for (const char* k : speed_keys) {
        const double v = std::abs(r.number(k) * units::kmh);
        if (v > v_top * (1.0 + 1e-12))
          r.fail(k, fmt::format("above the circuit's top speed {:.3f} km/h (lockup, ε_2 = 0)", v_top / units::kmh));
      }
    }
  }
  r.done();
  return s;
}

RangeChoice read_range_choice(TableReader& r, const SteadyProblem& p) {
  if (!p.topology) {
    if (r.has("range_choice")) r.fail("range_choice", "only a [topology] has ranges to choose");
    return RangeChoice::schedule;
  }
  return r.choice("range_choice", {"schedule", "best_efficiency"}, "schedule") == "schedule" ? RangeChoice::schedule
                                                                                          : RangeChoice::best_efficiency;
}

}  // namespace

HydrostaticUnit<double> read_unit_table(TableReader r) { return read_unit(std::move(r)); }

void read_machine(TableReader& top, SteadyProblem& p, bool dynamic_engine) {
  const bool layout = top.has("topology");
  if (layout && top.has("circuit")) top.fail("circuit", "a [topology] gives the layout: drop circuit");
  if (layout && dynamic_engine)
    top.fail("topology", "work-cycle problems take circuit = \"input_coupled\" or \"output_coupled\"; a [topology] runs in hmt steady, "
                         "hmt optimise and hmt ranges");
  {
    const std::string circuit = layout ? "" : top.choice("circuit", {"input_coupled", "output_coupled"});
    TableReader g = top.table("gears");
    if (!layout) p.transmission.circuit = read_circuit(circuit, g);
    p.vehicle.final_drive = g.positive("final_drive", 1e3);
    p.vehicle.wheel_radius = g.positive("wheel_radius_m", 10.0);
    g.done();
  }
  p.transmission.unit_1 = read_unit(top.table("pump"));
  p.transmission.unit_2 = read_unit(top.table("motor"));
  {
    TableReader f = top.table("fluid");
    p.transmission.fluid = {f.positive("viscosity_Pas", 10.0), f.positive("density_kgm3", 1e5), f.positive("bulk_modulus_Pa", 1e12)};
    f.done();
  }
  if (!dynamic_engine) {
    TableReader e = top.table("engine");
    p.engine.speed = e.positive("speed_rpm", 1e5) * units::rpm;
    if (e.has("power_kW") == e.has("torque_Nm"))
      e.fail(e.has("power_kW") ? "torque_Nm" : "power_kW", "give exactly one of power_kW and torque_Nm");
    if (e.has("power_kW")) p.engine.power = e.positive("power_kW", 1e5) * units::kW;
    else p.engine.torque = e.positive("torque_Nm", 1e7);
    e.done();
  }
  if (top.has("limits")) {
    TableReader l = top.table("limits");
    if (auto dp = l.optional_positive("dp_max_bar", 1e4)) p.transmission.limits.dp_max = *dp * units::bar;
    l.done();
  }
  if (layout) {
    p.topology = read_topology(top.table("topology"), p.transmission.unit_1.displacement, p.transmission.unit_2.displacement);
    try {
      (void)range_set(*p.topology);  // every range solvable by settings, its loss table within bounds
    } catch (const std::invalid_argument& e) {
      throw ProblemError(fmt::format("{}: {}", one_line(top.file()), one_line(e.what())));
    }
  }
}

SteadyProblem parse_steady_problem(const std::string& text, const std::string& path) {
  const toml::table doc = parse_toml(text, path);
  SteadyProblem p;
  p.path = path;
  p.echo = to_json(doc);
  TableReader top(doc, path, "");
  p.name = top.optional_string("name").value_or("");
  p.description = top.optional_string("description").value_or("");
  (void)top.optional_string("source");  // provenance, echoed with the inputs
  read_machine(top, p);
  {
    TableReader sw = top.table("sweep");
    p.range_choice = read_range_choice(sw, p);
    p.sweep = read_sweep(std::move(sw), p);
  }
  // With a given tractive duty the engine's power is the limit the points must respect.
  if (p.sweep.load != SweepLoad::engine) p.transmission.limits.power_in_max = p.engine.power_at_speed();
  top.done();
  return p;
}

std::string read_text_file(const std::string& path, const std::string& what) {
  std::string text, why;
  if (!read_input_file(path, what, kMaxProblemFileBytes, text, why)) throw ProblemError(why);
  return text;
}

SteadyProblem load_steady_problem(const std::string& path) {
  return parse_steady_problem(read_text_file(path, "problem file"), path);
}

}  // namespace hmt::io

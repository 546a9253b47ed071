// `hmt fit MAP.csv --model NAME --unit pump|motor|auto --displacement-cm3 V`:
// loss coefficients from an efficiency map, with standard errors and errors.
#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <cmath>
#include <fstream>
#include <iostream>
#include <limits>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "hmt/input_file.hpp"
#include "hmt/fitting/fit.hpp"
#include "hmt/io/gnuplot.hpp"
#include "hmt/units.hpp"

namespace hmt::cli {
namespace {

struct FitArgs {
  std::string map;
  std::string model;
  std::string unit;
  double displacement_cm3 = 0;
  // Defaults: the fluid of Pourmovahed et al. (1992), a mineral oil near 50 °C.
  double viscosity = 0.02784, density = 870.0, bulk_modulus = 1.7e9;
  std::string format = "text";
  std::string robust = "none";
  double robust_scale = 2.0;
  int folds = 5;
  int order = 3;  // polynomial model
  std::string residuals = "flow_torque";
  bool compare = false;
  std::string out;  // file for the loss block
  std::string out_dir = "out";
  bool plot = true;
};

// Measured and fitted η_total per pressure level (the levels with most rows) against
// speed, and the flow and torque residuals against Δp. Returns the PNGs, or sets why.
std::vector<std::string> plot_fit(const FitArgs& a, const fitting::EfficiencyMap& map, const fitting::FitResult& r,
                                  double D, const Fluid<double>& fluid, std::string& why) {
  namespace fs = std::filesystem;
  if (!io::gnuplot_found(why)) return {};
  const std::string prefix = io::output_prefix(a.out_dir, a.map) + "_" + fitting::model_name(r.model);
  // Pressure levels: rounded to 1 bar, the five with most rows of defined efficiency.
  std::map<long, int> count;
  for (const auto& row : map.rows)
    if (std::isfinite(fitting::total_efficiency(row, row.Q, row.M, D))) ++count[std::lround(row.dp / units::bar)];
  std::vector<std::pair<int, long>> by_count;
  for (const auto& [lvl, c] : count) by_count.push_back({c, lvl});
  std::sort(by_count.rbegin(), by_count.rend());
  std::vector<long> levels;
  for (std::size_t i = 0; i < by_count.size() && levels.size() < 5; i += std::max<std::size_t>(1, by_count.size() / 5))
    if (by_count[i].first >= 3) levels.push_back(by_count[i].second);
  std::sort(levels.begin(), levels.end());
  std::ofstream dat(prefix + "_fit.dat");
  dat << "# speed_rpm dp_bar eta_total_measured eta_total_fitted resid_Q_lpm resid_M_Nm level\n";
  std::vector<std::vector<const fitting::MapRow*>> rows_of(levels.size());
  for (const auto& row : map.rows) {
    const auto [Q, M] = fitting::predict_row(r.loss, row, D, fluid);
    const double em = fitting::total_efficiency(row, row.Q, row.M, D), ef = fitting::total_efficiency(row, Q, M, D);
    const long lvl = std::lround(row.dp / units::bar);
    const auto it = std::find(levels.begin(), levels.end(), lvl);
    dat << fmt::format("{:.6g} {:.6g} {} {} {:.6g} {:.6g} {}\n", row.omega / units::rpm, row.dp / units::bar,
                       std::isfinite(em) ? fmt::format("{:.6g}", em) : "NaN", std::isfinite(ef) ? fmt::format("{:.6g}", ef) : "NaN",
                       (Q - row.Q) / units::lpm, M - row.M, it == levels.end() ? -1 : int(it - levels.begin()));
  }
  dat.close();
  const std::string eta_png = prefix + "_eta.png", res_png = prefix + "_residuals.png";
  std::ofstream gp(prefix + "_fit.gp");
  gp << "set terminal pngcairo size 1000,650 font 'sans,11'\nset grid\nset key outside right top\n"
     << fmt::format("set output '{}'\nset title \"η_total, measured (points) and {} fit (lines) — {}\" noenhanced\n", eta_png,
                    fitting::model_name(r.model), a.map)
     << "set xlabel 'speed [rpm]'\nset ylabel 'total efficiency'\nset yrange [0:1.05]\n";
  gp << "plot ";
  for (std::size_t i = 0; i < levels.size(); ++i)
    gp << fmt::format("{}'{}_fit.dat' using 1:($7=={}?$3:NaN) with points pt 7 ps 0.6 lc {} title '{} bar', "
                      "'' using 1:($7=={}?$4:NaN) with lines lw 2 lc {} notitle",
                      i ? ", \\\n     " : "", prefix, i, i + 1, levels[i], i, i + 1);
  if (levels.empty()) gp << fmt::format("'{}_fit.dat' using 1:3 with points title 'measured'", prefix);
  gp << "\n"
     << fmt::format("set output '{}'\nset title \"Residuals of the {} fit (fitted − measured) — {}\" noenhanced\n", res_png,
                    fitting::model_name(r.model), a.map)
     << "set xlabel 'Δp [bar]'\nset ylabel 'flow [L/min]'\nset y2label 'torque [N·m]'\nset ytics nomirror\nset y2tics\nset yrange [*:*]\n"
     << fmt::format("plot '{0}_fit.dat' using 2:5 with points pt 7 ps 0.4 title 'flow residual', "
                    "'' using 2:6 axes x1y2 with points pt 6 ps 0.4 title 'torque residual'\n",
                    prefix);
  gp.close();
  if (!io::run_gnuplot(prefix + "_fit.gp", why)) return {};
  return {eta_png, res_png};
}

using io::number_or_null;

nlohmann::json stats_json(const fitting::ErrorStats& e) {
  return {{"Q_lpm", number_or_null(e.Q_lpm)}, {"M_Nm", number_or_null(e.M_Nm)}, {"eta_v", number_or_null(e.eta_v)},
          {"eta_hm", number_or_null(e.eta_hm)}, {"eta_total", number_or_null(e.eta_total)}};
}

// The [pump.loss]-style block `hmt steady` reads. The reference displacement lets a
// problem file use the block on a unit of another size (size laws, size_scaling.hpp).
std::string loss_block(const fitting::FitResult& r, double displacement_cm3) {
  std::string s = fmt::format("model = \"{}\"\n", fitting::model_name(r.model));
  if (r.model == fitting::ModelKind::polynomial)
    s += fmt::format("order = {}\n", std::get<Polynomial<double>>(r.loss).order);
  s += fmt::format("reference_displacement_cm3 = {:.10g}\n", displacement_cm3);
  for (const auto& c : r.coefficients)
    if (std::isfinite(c.value)) s += fmt::format("{} = {:.10g}\n", c.name, c.value);
  return s;
}

int run_fit(const FitArgs& a) {
  if (!(a.displacement_cm3 > 0) || !std::isfinite(a.displacement_cm3)) {
    std::cerr << "hmt fit: --displacement-cm3 " << a.displacement_cm3 << ": must be a positive number\n";
    return kExitBadInput;
  }
  for (const auto& [name, v] : {std::pair{"--viscosity-Pas", a.viscosity}, std::pair{"--density-kgm3", a.density},
                                std::pair{"--bulk-modulus-Pa", a.bulk_modulus}})
    if (!(v > 0) || !std::isfinite(v)) {
      std::cerr << "hmt fit: " << name << " " << v << ": must be a positive number\n";
      return kExitBadInput;
    }
  if (a.folds == 1) {
    std::cerr << "hmt fit: --folds 1: must be 0 (none) or 2 to 50\n";
    return kExitBadInput;
  }
  const double D = a.displacement_cm3 * units::cm3_per_rev;
  const fitting::UnitMode mode = a.unit == "pump" ? fitting::UnitMode::pump
                                 : a.unit == "motor" ? fitting::UnitMode::motor
                                                     : fitting::UnitMode::automatic;
  fitting::EfficiencyMap map;
  fitting::FitResult r;
  std::vector<fitting::FitResult> all;
  const Fluid<double> fluid{a.viscosity, a.density, a.bulk_modulus};
  try {
    map = fitting::read_efficiency_map(a.map, D, mode, input_size_limit());
    fitting::FitOptions o;
    o.robust = fitting::robust_loss(a.robust);
    o.robust_scale = a.robust_scale;
    o.folds = a.folds;
    o.order = a.order;
    o.residuals = fitting::residuals_kind(a.residuals);
    r = fitting::fit(map, fitting::model_kind(a.model), D, fluid, o);
    if (a.compare)
      for (fitting::ModelKind k : fitting::all_models()) {
        if (k != r.model) std::cerr << "hmt fit: fitting " << fitting::model_name(k) << " …\n";
        all.push_back(k == r.model ? r : fitting::fit(map, k, D, fluid, o));
      }
  } catch (const fitting::MapError& e) {
    std::cerr << "hmt fit: " << one_line(e.what()) << "\n";
    return kExitBadInput;
  } catch (const std::invalid_argument& e) {
    for (const auto& b : map.rejected) std::cerr << fmt::format("hmt fit: {}:{}: rejected: {}\n", one_line(map.path), b.line, b.reason);
    std::cerr << "hmt fit: " << one_line(e.what()) << "\n";
    return kExitBadInput;
  } catch (const fitting::FitError& e) {
    for (const auto& b : map.rejected) std::cerr << fmt::format("hmt fit: {}:{}: rejected: {}\n", one_line(map.path), b.line, b.reason);
    std::cerr << "hmt fit: " << one_line(a.map) << ": " << one_line(e.what()) << "\n";
    return kExitFailure;
  }
  for (const auto& b : map.rejected) std::cerr << fmt::format("hmt fit: {}:{}: rejected: {}\n", one_line(map.path), b.line, b.reason);
  if (!a.out.empty()) {
    std::ofstream f(a.out);
    f << "# " << fitting::model_name(r.model) << " loss model fitted by hmt fit to " << a.map << " (" << a.displacement_cm3
      << " cm3/rev, --unit " << a.unit << ")\n# use from a problem file: [pump.loss] or [motor.loss] with file = \"...\"\n"
      << loss_block(r, a.displacement_cm3);
    f.close();
    if (!f) {
      std::cerr << "hmt fit: --out " << one_line(a.out) << ": cannot write the file\n";
      return kExitFailure;
    }
  }

  std::vector<std::string> pngs;
  std::string plot_note;
  if (a.plot) pngs = plot_fit(a, map, r, D, fluid, plot_note);
  if (!plot_note.empty()) std::cerr << "hmt fit: " << plot_note << "\n";

  if (a.format == "json") {
    nlohmann::json j;
    j["plots"] = pngs;
    j["model"] = fitting::model_name(r.model);
    nlohmann::json c = nlohmann::json::object();
    // A null standard error always comes with the reason.
    for (const auto& k : r.coefficients) {
      c[k.name] = {{"value", k.value}, {"std_error", number_or_null(k.std_error)}};
      if (!std::isfinite(k.std_error))
        c[k.name]["std_error_status"] = k.value == 0.0 ? "not identified by the map: held at 0" : "covariance rank deficient";
    }
    j["coefficients"] = c;
    j["rmse"] = stats_json(r.rmse);
    j["max_error"] = stats_json(r.max_error);
    j["cv_rmse"] = stats_json(r.cv_rmse);
    j["cv_status"] = a.folds == 0                  ? "not run: --folds 0"
                     : std::isfinite(r.cv_rmse.Q_lpm) ? fmt::format("{}-fold cross-validation", a.folds)
                                                      : "not run: too few rows for the folds";
    j["termination_type"] = ceres::TerminationTypeToString(r.termination_type);
    j["n_points"] = r.n_points;
    j["n_rejected"] = r.n_rejected;
    j["n_efficiency_points"] = r.n_efficiency_points;
    if (r.n_efficiency_points == 0) j["efficiency_status"] = "no row with ideal flow and torque ≥ 5 % of full scale: efficiency errors are null";
    j["map"] = a.map;
    j["unit"] = a.unit;
    j["displacement_cm3"] = a.displacement_cm3;
    j["fluid"] = {{"viscosity_Pas", a.viscosity}, {"density_kgm3", a.density}, {"bulk_modulus_Pa", a.bulk_modulus}};
    j["residuals"] = a.residuals;
    j["iterations"] = r.iterations;
    j["termination"] = r.termination;
    j["loss_block_toml"] = loss_block(r, a.displacement_cm3);
    j["aic"] = r.aic;
    j["bic"] = r.bic;
    if (a.compare) {
      nlohmann::json ranking = nlohmann::json::array();
      for (const auto& m : all)
        ranking.push_back({{"model", fitting::model_name(m.model)}, {"parameters", m.coefficients.size()},
                           {"cv_rmse_eta_total", number_or_null(m.cv_rmse.eta_total)},
                           {"rmse_eta_total", number_or_null(m.rmse.eta_total)}, {"aic", m.aic}, {"bic", m.bic}});
      j["compare"] = ranking;
    }
    std::cout << j.dump(1) << "\n";
    return 0;
  }
  std::cout << fmt::format("hmt fit — {} model on {} ({} rows used, {} rejected; {} cm³/rev, --unit {})\n\n",
                           fitting::model_name(r.model), a.map, r.n_points, r.n_rejected, a.displacement_cm3, a.unit);
  std::cout << "  coefficient          value      std error\n";
  for (const auto& k : r.coefficients)
    std::cout << fmt::format("  {:<8} {:>16.6g} {:>14.3g}{}\n", k.name, k.value, k.std_error,
                             std::isnan(k.std_error) && k.value == 0.0 ? "   (not identified by the map: held at 0)" : "");
  const auto row = [](const char* name, const fitting::ErrorStats& e) {
    return fmt::format("  {:<10} {:>9.3f} {:>9.3f} {:>9.4f} {:>9.4f} {:>9.4f}\n", name, e.Q_lpm, e.M_Nm, e.eta_v, e.eta_hm,
                       e.eta_total);
  };
  std::cout << "\n  error      Q L/min    M N·m     eta_v    eta_hm  eta_total\n"
            << row("rmse", r.rmse) << row("max", r.max_error) << row(fmt::format("cv rmse").c_str(), r.cv_rmse);
  std::cout << fmt::format("\n  efficiencies on {} rows (ideal flow and torque ≥ 5 % of full scale); {}-fold cross-validation\n",
                           r.n_efficiency_points, a.folds);
  if (a.compare) {
    std::sort(all.begin(), all.end(), [](const auto& x, const auto& y) { return x.cv_rmse.eta_total < y.cv_rmse.eta_total; });
    std::cout << "\n  ranking by cross-validated RMS error of η_total\n"
              << "  model            params  cv eta_total  rmse eta_total           AIC           BIC\n";
    for (const auto& m : all)
      std::cout << fmt::format("  {:<16} {:>6} {:>13.4f} {:>15.4f} {:>13.1f} {:>13.1f}\n", fitting::model_name(m.model),
                               m.coefficients.size(), m.cv_rmse.eta_total, m.rmse.eta_total, m.aic, m.bic);
  }
  std::cout << "\n  loss block for hmt steady ([pump.loss] or [motor.loss]):\n";
  std::cout << loss_block(r, a.displacement_cm3);
  if (!pngs.empty()) std::cout << "\n  wrote " << pngs[0] << ", " << pngs[1] << "\n";
  return 0;
}

}  // namespace

std::function<int()> add_fit(CLI::App& app) {
  auto args = std::make_shared<FitArgs>();
  CLI::App* s = app.add_subcommand("fit", "Fit loss-model coefficients to an efficiency map (Ceres)");
  s->add_option("map", args->map, "Efficiency map CSV (speed_rpm, dp_bar, eps, and Q_lpm, M_Nm or eta_v, eta_hm)")->required();
  std::vector<std::string> models;
  for (fitting::ModelKind k : fitting::all_models()) models.push_back(fitting::model_name(k));
  s->add_option("--model", args->model, "Loss model: " + fmt::format("{}", fmt::join(models, ", ")))->required()
      ->check(CLI::IsMember(models));
  s->add_option("--residuals", args->residuals,
                "Fit flow_torque (effective Q and M, every row) or efficiency (η_v and η_hm, rows ≥ 5 % of full scale)")
      ->check(CLI::IsMember({"flow_torque", "efficiency"}));
  s->add_option("--order", args->order, "Total degree of the polynomial model (1 to 4, default 3)")->check(CLI::Range(1, 4));
  s->add_option("--unit", args->unit, "pump, motor, or auto (each row's mode from the sign of Δp·speed)")->required()
      ->check(CLI::IsMember({"pump", "motor", "auto"}));
  s->add_option("--displacement-cm3", args->displacement_cm3, "Displacement of the unit [cm³/rev]")->required();
  s->add_option("--viscosity-Pas", args->viscosity, "Fluid dynamic viscosity [Pa·s] (default 0.02784)");
  s->add_option("--density-kgm3", args->density, "Fluid density [kg/m³] (default 870)");
  s->add_option("--bulk-modulus-Pa", args->bulk_modulus, "Fluid bulk modulus [Pa] (default 1.7e9)");
  s->add_option("--format", args->format, "text or json")->check(CLI::IsMember({"text", "json"}));
  s->add_option("--robust", args->robust, "Robust loss: none, huber, cauchy")->check(CLI::IsMember({"none", "huber", "cauchy"}));
  s->add_option("--robust-scale", args->robust_scale, "Robust loss scale in standard deviations")->check(CLI::PositiveNumber);
  s->add_option("--out", args->out, "Write the loss block to this TOML file (load it with [pump.loss] file = \"...\")");
  s->add_option("--out-dir", args->out_dir, "Folder for the plots (created if missing)");
  s->add_flag("--no-plot{false}", args->plot, "Do not draw the gnuplot diagrams");
  s->add_flag("--compare", args->compare, "Also fit every model and print a ranking (CV error, AIC, BIC)");
  s->add_option("--folds", args->folds, "k of the k-fold cross-validation (0: none)")->check(CLI::Range(0, 50));
  return [args] { return run_fit(*args); };
}

}  // namespace hmt::cli

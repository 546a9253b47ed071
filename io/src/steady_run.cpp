#include "hmt/io/steady_run.hpp"

#include "hmt/io/gnuplot.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <iterator>
#include <ostream>
#include <sstream>

#include <fmt/format.h>

#include "hmt/io/topology_steady.hpp"
#include "hmt/units.hpp"

namespace hmt::io {
namespace {

double load_target(const SteadyProblem& p) {
  switch (p.sweep.load) {
    case SweepLoad::engine: return p.engine.torque_at_speed();
    case SweepLoad::output_torque: return p.sweep.output_torque;
    case SweepLoad::tractive_force: return p.sweep.tractive_force * p.vehicle.wheel_radius / p.vehicle.final_drive;
  }
  return 0.0;
}

Load load_kind(const SteadyProblem& p) {
  return p.sweep.load == SweepLoad::engine ? Load::engine_torque : Load::output_torque;
}

// Columns of a record: SI fields, with the vehicle quantities after omega_o.
template <class F> void for_each_column(const SteadyRun& r, Eigen::Index i, F&& f) {
  const PointTable& t = r.points;
  const bool solved = !(int(t.status[i]) & status::unsolved);
  const auto number = [](double x) { return std::isfinite(x) ? std::optional<double>(x) : std::nullopt; };
  for_each_field(
      [&](const char* name, const Eigen::ArrayXd& col) {
        if (!std::strcmp(name, "regime")) f(name, std::optional<double>{}, solved ? regime_name(int(col[i])) : "");
        else if (!std::strcmp(name, "status")) f(name, std::optional<double>{}, status_text(int(col[i])).c_str());
        else f(name, number(col[i]), nullptr);
        if (!std::strcmp(name, "omega_o")) {
          f("v_kmh", number(r.v_kmh[i]), nullptr);
          f("F_t", number(r.F_t[i]), nullptr);
        }
      },
      t);
  if (!r.range.empty()) f("range", std::optional<double>{}, r.range[std::size_t(i)].c_str());
}

std::string circuit_line(const SteadyProblem& p) {
  if (p.topology) {
    const Topology& t = *p.topology;
    std::string r;
    for (const TopoRange& g : t.ranges) {
      std::string eng;
      for (int c : g.engaged) eng += (eng.empty() ? "" : "+") + t.clutches[std::size_t(c)].name;
      r += fmt::format("{}{} ({})", r.empty() ? "" : ", ", g.name, eng.empty() ? "no clutch" : eng);
    }
    return fmt::format("topology: {} members, {} planetaries, {} gears; ranges {}; range by {}", t.members.size(), t.planetaries.size(),
                       t.gears.size(), r, p.range_choice == RangeChoice::schedule ? "the shift schedule" : "best efficiency");
  }
  return std::visit(
      [&](const auto& c) {
        using C = std::decay_t<decltype(c)>;
        const double R = lockup_ratio(c);
        const double v_lock = R * p.engine.speed * p.vehicle.wheel_radius / p.vehicle.final_drive / units::kmh;
        std::string eta;
        if (c.eta.eta_1 != 1.0 || c.eta.eta_2 != 1.0 || c.eta.eta_mech != 1.0)
          eta = fmt::format("; gear paths η_1 {:.3f}, η_2 {:.3f}, η_mech {:.3f}", c.eta.eta_1, c.eta.eta_2, c.eta.eta_mech);
        if constexpr (std::is_same_v<C, OutputCoupled<double>>)
          return fmt::format("output coupled: k_p = {:g}, k_mp = {:g}, k_hm = {:g}; lockup ratio R_tl = {:g} "
                             "(v = {:.2f} km/h at {:.0f} rpm){}",
                             c.k_p, c.k_mp, c.k_hm, R, v_lock, p.engine.speed / units::rpm, eta);
        else
          return fmt::format("input coupled: k_p = {:g}, k_m = {:g}, k_hm = {:g}; lockup ratio R_tl = {:g} "
                             "(v = {:.2f} km/h at {:.0f} rpm){}",
                             c.k_p, c.k_m, c.k_hm, R, v_lock, p.engine.speed / units::rpm, eta);
      },
      p.transmission.circuit);
}

std::string unit_line(const HydrostaticUnit<double>& u) {
  // Model name and its coefficients, as in the problem file.
  std::string loss(model_name(u.loss_model));
  const auto names = coefficient_names(u.loss_model);
  const auto values = coefficient_values(u.loss_model);
  for (std::size_t k = 0; k < names.size(); ++k) loss += fmt::format("{}{} {:g}", k ? ", " : " ", names[k], values[k]);
  std::string s = fmt::format("{:g} cm³/rev ({})", u.displacement / units::cm3_per_rev, loss);
  if (std::isfinite(u.max_speed)) s += fmt::format(", rated {:.0f} rpm", u.max_speed / units::rpm);
  return s;
}

std::string sweep_line(const SteadyProblem& p) {
  const Sweep& s = p.sweep;
  std::string load = s.load == SweepLoad::engine ? "engine at full setting"
                     : s.load == SweepLoad::output_torque ? fmt::format("output torque {:g} N·m", s.output_torque)
                                                          : fmt::format("tractive force {:g} kN", s.tractive_force / units::kN);
  if (s.mode == SweepMode::schedule) {
    std::string phase = fmt::format("ε_1 {:g} → 1 at ε_2 = 1", s.eps_1_start);
    if (s.eps_2_end < 1.0) phase += fmt::format(", then ε_2 1 → {:g} at ε_1 = 1", s.eps_2_end);
    return fmt::format("schedule {}; {} points; load: {}", phase, s.points, load);
  }
  return fmt::format("vehicle speed {:g} → {:g} km/h (inverse solve, control law ε_1 then ε_2); {} points; load: {}",
                     s.v_start / units::kmh, s.v_end / units::kmh, s.points, load);
}

}  // namespace

double steady_memory_bytes(Eigen::Index n) {
  constexpr double columns = 32 + 2 + 4;  // table, v and F, inputs
  return double(n) * columns * sizeof(double);
}

double steady_csv_bytes(Eigen::Index n) { return double(n) * 34 * 13.0; }

namespace {
constexpr Eigen::Index kChunk = Eigen::Index(1) << 17;  // points per evaluation call: cancel and progress granularity

template <class Batch> Batch slice(const Batch& in, Eigen::Index b, Eigen::Index m);
template <> ForwardBatch slice(const ForwardBatch& in, Eigen::Index b, Eigen::Index m) {
  return {in.load, in.omega_e.segment(b, m), in.eps_1.segment(b, m), in.eps_2.segment(b, m), in.target.segment(b, m)};
}
template <> InverseBatch slice(const InverseBatch& in, Eigen::Index b, Eigen::Index m) {
  return {in.load, in.omega_e.segment(b, m), in.omega_o.segment(b, m), in.target.segment(b, m)};
}

// Evaluates `in` chunk by chunk into run.points; returns the points done (a prefix).
template <class Batch>
Eigen::Index evaluate_chunks(const Transmission<double>& t, const Batch& in, PointTable& table, const BatchOptions& o,
                             const std::function<void(Eigen::Index, Eigen::Index)>& progress) {
  const Eigen::Index n = in.omega_e.size();
  resize(table, n);
  PointTable part;
  Eigen::Index done = 0;
  while (done < n) {
    if (o.cancel && o.cancel->load()) break;
    const Eigen::Index m = std::min(kChunk, n - done);
    if (!evaluate(t, slice(in, done, m), part, o)) break;  // cancelled inside: the chunk is incomplete
    for_each_field([&](const char*, Eigen::ArrayXd& dst, const Eigen::ArrayXd& src) { dst.segment(done, m) = src; }, table, part);
    done += m;
    if (progress) progress(done, n);
  }
  if (done < n)
    for_each_field([&](const char*, Eigen::ArrayXd& col) { col.conservativeResize(done); }, table);
  return done;
}
}  // namespace

SteadyRun run_steady(const SteadyProblem& p, const BatchOptions& o,
                     const std::function<void(Eigen::Index, Eigen::Index)>& progress) {
  if (p.topology) return run_topology_steady(p, o, progress);
  const Sweep& s = p.sweep;
  const Eigen::Index n = s.points;
  SteadyRun run;
  run.requested = n;
  const double target = load_target(p);
  if (s.mode == SweepMode::schedule) {
    const double s_end = s.eps_2_end < 1.0 ? 2.0 - s.eps_2_end : 1.0;
    const Eigen::ArrayXd sched = Eigen::ArrayXd::LinSpaced(n, s.eps_1_start, s_end);
    ForwardBatch in;
    in.load = load_kind(p);
    in.omega_e = Eigen::ArrayXd::Constant(n, p.engine.speed);
    in.eps_1 = sched.unaryExpr([](double x) { return schedule_eps_1(x); });
    in.eps_2 = sched.unaryExpr([](double x) { return schedule_eps_2(x); });
    in.target = Eigen::ArrayXd::Constant(n, target);
    evaluate_chunks(p.transmission, in, run.points, o, progress);
  } else {
    InverseBatch in;
    in.load = load_kind(p);
    in.omega_e = Eigen::ArrayXd::Constant(n, p.engine.speed);
    in.omega_o = Eigen::ArrayXd::LinSpaced(n, s.v_start, s.v_end) * (p.vehicle.final_drive / p.vehicle.wheel_radius);
    in.target = Eigen::ArrayXd::Constant(n, target);
    evaluate_chunks(p.transmission, in, run.points, o, progress);
  }
  run.v_kmh = run.points.omega_o * (p.vehicle.wheel_radius / p.vehicle.final_drive / units::kmh);
  run.F_t = run.points.M_o * (p.vehicle.final_drive / p.vehicle.wheel_radius);
  return run;
}

namespace {
// Calls progress about every 2^16 records.
inline void tick(const std::function<void(Eigen::Index, Eigen::Index)>& progress, Eigen::Index i, Eigen::Index n) {
  if (progress && ((i + 1) % 65536 == 0 || i + 1 == n)) progress(i + 1, n);
}
}  // namespace

Eigen::Index write_csv(std::ostream& out, const SteadyRun& run, const ProgressFn& progress, const std::atomic<bool>* cancel) {
  const Eigen::Index n = run.points.omega_e.size();
  bool first = true;
  {
    // The header does not depend on the row: row 0 of a table, or names alone.
    SteadyRun header;
    resize(header.points, 1);
    header.v_kmh = header.F_t = Eigen::ArrayXd::Zero(1);
    header.points.status.setConstant(0);
    for_each_column(n > 0 ? run : header, 0, [&](const char* name, auto, auto) {
      out << (first ? "" : ",") << name;
      first = false;
    });
  }
  out << '\n';
  std::string line;
  Eigen::Index i = 0;
  for (; i < n; ++i) {
    if (cancel && (i & 4095) == 0 && cancel->load()) break;
    line.clear();
    first = true;
    for_each_column(run, i, [&](const char*, std::optional<double> v, const char* text) {
      if (!first) line += ',';
      first = false;
      if (text) line += text;
      else if (v) fmt::format_to(std::back_inserter(line), "{:.10g}", *v);
    });
    line += '\n';
    out << line;
    tick(progress, i, n);
  }
  return i;
}

Eigen::Index write_json(std::ostream& out, const SteadyProblem& p, const SteadyRun& run, const ProgressFn& progress,
                        const std::atomic<bool>* cancel) {
  nlohmann::json head;
  head["command"] = "steady";
  head["problem"] = p.path;
  head["name"] = p.name;
  head["inputs"] = p.echo;
  if (p.topology) {
    head["circuit"] = "topology";
    nlohmann::json names = nlohmann::json::array();
    for (const TopoRange& g : p.topology->ranges) names.push_back(g.name);
    head["ranges"] = names;
    head["range_choice"] = p.range_choice == RangeChoice::schedule ? "schedule" : "best_efficiency";
  } else {
    head["circuit"] = std::visit([](const auto& c) { return std::string(c.name); }, p.transmission.circuit);
    head["lockup_ratio"] = std::visit([](const auto& c) { return lockup_ratio(c); }, p.transmission.circuit);
  }
  const Eigen::Index n = run.points.omega_e.size();
  // Everything but the points, then the points one record a line, then the summary of the
  // records written (so that it holds even when writing was interrupted).
  std::string text = head.dump(1);
  text.pop_back();  // the closing brace
  out << text << ",\n \"points\": [";
  nlohmann::json r = nlohmann::json::object();
  Eigen::Index i = 0, ok = 0, unsolved = 0;
  for (; i < n; ++i) {
    if (cancel && (i & 4095) == 0 && cancel->load()) break;
    for_each_column(run, i, [&](const char* name, std::optional<double> v, const char* t) {
      if (t) r[name] = t;
      else if (v) r[name] = *v;
      else r[name] = nullptr;
    });
    out << (i ? ",\n  " : "\n  ") << r.dump();
    const int st = int(run.points.status[i]);
    ok += st == status::ok;
    unsolved += (st & status::unsolved) != 0;
    tick(progress, i, n);
  }
  const nlohmann::json summary = {{"points", i},         {"feasible", ok},
                                  {"infeasible", i - ok - unsolved}, {"unsolved", unsolved},
                                  {"requested", run.requested},      {"complete", i == run.requested}};
  out << (i ? "\n ],\n" : "],\n") << " \"summary\": " << summary.dump() << "\n}\n";
  return i;
}

std::string steady_summary(const SteadyProblem& p, const SteadyRun& run) {
  const PointTable& t = run.points;
  const Eigen::Index n = t.omega_e.size();
  std::string s;
  s += fmt::format("hmt steady — {}{}\n", p.name.empty() ? p.path : p.name, p.name.empty() ? "" : " (" + p.path + ")");
  s += fmt::format("  circuit  {}\n", circuit_line(p));
  s += fmt::format("  unit 1   {}\n", unit_line(p.transmission.unit_1));
  s += fmt::format("  unit 2   {}\n", unit_line(p.transmission.unit_2));
  s += fmt::format("  engine   {:.0f} rpm, {:.1f} kW ({:.1f} N·m)\n", p.engine.speed / units::rpm,
                   p.engine.power_at_speed() / units::kW, p.engine.torque_at_speed());
  s += fmt::format("  sweep    {}\n", sweep_line(p));

  std::map<std::string, int> by_status;
  int ok = 0;
  Eigen::Index best = -1;
  for (Eigen::Index i = 0; i < n; ++i) {
    const int st = int(t.status[i]);
    if (st == status::ok) {
      ++ok;
      if (best < 0 || t.eta[i] > t.eta[best]) best = i;
    } else {
      ++by_status[status_text(st)];
    }
  }
  std::string other;
  for (const auto& [k, c] : by_status) other += fmt::format("{}{} {}", other.empty() ? "" : ", ", c, k);
  const std::string of = run.interrupted() ? fmt::format(" of {} (interrupted)", run.requested) : "";
  s += fmt::format("  points   {}{} evaluated, {} feasible{}{}\n\n", n, of, ok, other.empty() ? "" : "; ", other);

  const bool ranges = !run.range.empty();
  s += std::string("   v km/h   F_t kN   eps_1   eps_2   dp bar   Q L/min  P_in kW  P_h/P_in     eta  regime  ") +
       (ranges ? "range  " : "") + "status\n";
  const int rows = int(std::min<Eigen::Index>(n, 11));
  for (int k = 0; k < rows; ++k) {
    const Eigen::Index i = rows > 1 ? Eigen::Index(std::llround(double(k) * double(n - 1) / double(rows - 1))) : 0;
    const int st = int(t.status[i]);
    if (st & status::unsolved) {
      const auto setting = [](double x) { return std::isfinite(x) ? fmt::format("{:6.3f}", x) : fmt::format("{:>6}", "-"); };
      s += fmt::format("  {:>7}  {:>7}  {}  {}  {:>53}  {}\n", "-", "-", setting(t.eps_1[i]), setting(t.eps_2[i]), "",
                       status_text(st));
      continue;
    }
    s += fmt::format("  {:7.2f}  {:7.2f}  {:6.3f}  {:6.3f}  {:7.1f}  {:8.1f}  {:7.2f}  {:8.3f}  {:6.3f}  {:>6}  {}{}\n",
                     run.v_kmh[i], run.F_t[i] / units::kN, t.eps_1[i], t.eps_2[i], t.dp[i] / units::bar,
                     t.Q[i] / units::lpm, t.P_in[i] / units::kW, t.P_h_ratio[i], t.eta[i],
                     regime_name(int(t.regime[i])), ranges ? fmt::format("{:>5}  ", run.range[std::size_t(i)]) : "",
                     status_text(st));
  }
  if (best >= 0)
    s += fmt::format("\n  best efficiency {:.4f} at {:.2f} km/h (P_h/P_in {:.3f}, Δp {:.1f} bar)\n", t.eta[best],
                     run.v_kmh[best], t.P_h_ratio[best], t.dp[best] / units::bar);
  return s;
}

std::optional<std::vector<std::string>> plot_steady(const SteadyProblem& p, const SteadyRun& run, const std::string& csv_path,
                                                    const std::string& prefix, std::string& why) {
  if (!gnuplot_found(why)) return std::nullopt;
  const std::string title = p.name.empty() ? p.path : p.name;
  double v_top = 0, f_cap = 0;
  for (Eigen::Index i = 0; i < run.v_kmh.size(); ++i)
    if (int(run.points.status[i]) == status::ok) v_top = std::max(v_top, std::abs(run.v_kmh[i]));
  for (Eigen::Index i = 0; i < run.v_kmh.size(); ++i)
    if (!(int(run.points.status[i]) & status::unsolved) && std::abs(run.v_kmh[i]) >= 0.1 * v_top)
      f_cap = std::max(f_cap, std::abs(run.F_t[i]) / 1000.0);
  const std::string yrange = f_cap > 0 ? fmt::format("set yrange [0:{:.6g}]\n", 1.5 * f_cap) : "";
  const std::string drive = prefix + "_drive.png", power = prefix + "_power.png", script = prefix + "_plots.gp";
  std::ofstream gp(script);
  if (!gp) {
    why = "cannot write " + script;
    return std::nullopt;
  }
  // Column lookup by header name; empty cells (unsolved points) are missing data.
  gp << "set datafile separator ','\nset datafile columnheaders\nset datafile missing ''\n"
     << "set terminal pngcairo size 1000,650 font 'sans,11'\nset grid\nset key outside right top\n"
     << "ok(x) = (strcol('status') eq 'ok') ? x : NaN\n"
     << "bad(x) = (strcol('status') ne 'ok') ? x : NaN\n"
     << fmt::format("set output '{}'\n", drive)
     << fmt::format("set title \"Drive diagram — {}\" noenhanced\n", title)
     << "set xlabel 'vehicle speed v [km/h]'\nset ylabel 'tractive force F_t [kN]'\n" << yrange
     << fmt::format("plot '{0}' using (column('v_kmh')):(ok(column('F_t')/1000)) with linespoints pt 7 ps 0.4 lw 2 title 'feasible', \\\n"
                    "     '{0}' using (column('v_kmh')):(bad(column('F_t')/1000)) with points pt 6 ps 0.8 title 'infeasible'\n",
                    csv_path)
     << fmt::format("set output '{}'\n", power)
     << fmt::format("set title \"Power distribution — {}\" noenhanced\n", title)
     << "set ylabel 'fraction of input power (feasible points)'\nset yrange [*:*]\n"
     << fmt::format("plot '{0}' using (column('v_kmh')):(ok(column('P_h')/column('P_in'))) with lines lw 2 title 'P_h/P_{{in}}', \\\n"
                    "     '{0}' using (column('v_kmh')):(ok(column('P_h_ratio_ideal'))) with lines lw 1 dt 3 title 'P_h/P_{{in}} lossless', \\\n"
                    "     '{0}' using (column('v_kmh')):(ok(column('P_m')/column('P_in'))) with lines lw 2 title 'P_m/P_{{in}}', \\\n"
                    "     '{0}' using (column('v_kmh')):(ok(column('eta'))) with lines lw 2 dt 2 title 'η'\n",
                    csv_path);
  gp.close();
  if (!run_gnuplot(script, why)) return std::nullopt;
  return std::vector<std::string>{drive, power};
}

}  // namespace hmt::io

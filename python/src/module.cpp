// hmtkit for Python (pybind11): the steady batch solve on NumPy arrays, loss models and fits,
// design evaluation and optimisation, the work-cycle simulator. Documented in docs/library.md; the Python-facing
// wrappers (argument checks, docstrings) are in python/hmtkit/__init__.py.
//
// Arrays: float64 1-D inputs that are C-contiguous are read in place (ForwardView); every
// output column is a NumPy array over the solver's own buffer (moved, never copied).
// Errors: the C++ messages unchanged — hmtkit.ProblemError (a ValueError) for files,
// ValueError for options and arguments, hmtkit.SimulationError (a RuntimeError) for a cycle
// run that failed, RuntimeError for the rest.
#include <atomic>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "hmt/batch.hpp"
#include "hmt/design/cycle_evaluator.hpp"
#include "hmt/design/optimise.hpp"
#include "hmt/fitting/efficiency_map.hpp"
#include "hmt/fitting/fit.hpp"
#include "hmt/input_file.hpp"
#include "hmt/io/cycle_run.hpp"
#include "hmt/kernel.hpp"
#include "hmt/io/design_problem.hpp"
#include "hmt/io/problem.hpp"
#include "hmt/io/steady_run.hpp"
#include "hmt/units.hpp"
#include "hmt/version.hpp"

namespace py = pybind11;
using namespace hmt;

namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

// A column moved into a NumPy array that owns it (no copy).
py::array take(Eigen::ArrayXd&& col) {
  auto* owned = new Eigen::ArrayXd(std::move(col));
  py::capsule free_it(owned, [](void* p) { delete static_cast<Eigen::ArrayXd*>(p); });
  return py::array_t<double>({owned->size()}, {sizeof(double)}, owned->data(), free_it);
}

// The table as a dict of arrays named as the JSON fields (status and regime as numbers:
// hmtkit.status_text() and the REGIMES list name them).
// The table's columns as arrays, without a copy; `all` false: only those written (the
// columns asked for), the others left out.
py::dict table_dict(PointTable&& t, bool all = true) {
  py::dict d;
  for_each_field([&](const char* name, Eigen::ArrayXd& col) {
    if (all || col.size() > 0) d[name] = take(std::move(col));
  }, t);
  return d;
}

Load load_of(const std::string& s) {
  if (s == "output_torque") return Load::output_torque;
  if (s == "engine_torque") return Load::engine_torque;
  if (s == "output_speed") return Load::output_speed;
  throw std::invalid_argument("load = \"" + s + "\": must be output_torque, engine_torque or output_speed");
}

// Inputs of one length, each either an array of n or a scalar (broadcast).
struct Columns {
  std::vector<Array> arrays;
  std::vector<Eigen::ArrayXd> broadcast;
  Eigen::Index n = -1;
  void add(const py::object& o, const char* name) {
    Array a = Array::ensure(o);
    if (!a) throw std::invalid_argument(std::string(name) + ": not a number or an array of numbers");
    if (a.ndim() > 1) throw std::invalid_argument(std::string(name) + ": must be 1-D (has " + std::to_string(a.ndim()) + " dimensions)");
    arrays.push_back(a);
  }
  // After every add: the common length and the data pointers (scalars repeated n times).
  std::vector<const double*> finish() {
    for (const Array& a : arrays)
      if (a.ndim() == 1) {
        if (n >= 0 && a.shape(0) != n)
          throw std::invalid_argument("arrays of different lengths: " + std::to_string(n) + " and " + std::to_string(a.shape(0)));
        n = a.shape(0);
      }
    if (n < 0) n = 1;
    std::vector<const double*> p;
    broadcast.reserve(arrays.size());  // no reallocation: the pointers below stay valid
    for (const Array& a : arrays) {
      if (a.ndim() == 1) p.push_back(a.data());
      else {
        broadcast.push_back(Eigen::ArrayXd::Constant(n, *a.data()));
        p.push_back(broadcast.back().data());
      }
    }
    return p;
  }
};

// columns: None for every field, else the names of those wanted.
BatchOptions batch_options(int threads, const std::optional<std::vector<std::string>>& columns) {
  BatchOptions o;
  o.threads = threads;
  if (columns) o.columns = hmt::Columns::of(*columns);
  return o;
}

py::dict steady_forward(const Transmission<double>& t, const py::object& omega_e, const py::object& eps_1,
                        const py::object& eps_2, const std::string& load, const py::object& values, int threads,
                        const std::optional<std::vector<std::string>>& columns) {
  Columns c;
  c.add(omega_e, "omega_e");
  c.add(eps_1, "eps_1");
  c.add(eps_2, "eps_2");
  c.add(values, "values");
  const std::vector<const double*> p = c.finish();
  const ForwardView in{load_of(load), c.n, p[0], p[1], p[2], p[3]};
  const BatchOptions o = batch_options(threads, columns);
  PointTable out;
  {
    py::gil_scoped_release free_gil;
    evaluate(t, in, out, o);
  }
  return table_dict(std::move(out), !columns);
}

py::dict steady_inverse(const Transmission<double>& t, const py::object& omega_e, const py::object& omega_o,
                        const std::string& load, const py::object& values, int threads,
                        const std::optional<std::vector<std::string>>& columns) {
  Columns c;
  c.add(omega_e, "omega_e");
  c.add(omega_o, "omega_o");
  c.add(values, "values");
  const std::vector<const double*> p = c.finish();
  const InverseView in{load_of(load), c.n, p[0], p[1], p[2]};
  const BatchOptions o = batch_options(threads, columns);
  PointTable out;
  {
    py::gil_scoped_release free_gil;
    evaluate(t, in, out, o);
  }
  return table_dict(std::move(out), !columns);
}

// ---- transmissions ----
std::string circuit_name(const Transmission<double>& t) {
  return std::visit([](const auto& c) { return std::string(c.name); }, t.circuit);
}
double get_ratio(const Transmission<double>& t, int k) {
  return std::visit(
      [&](const auto& c) {
        using C = std::decay_t<decltype(c)>;
        if (k == 0) return c.k_p;
        if (k == 2) return c.k_hm;
        if constexpr (std::is_same_v<C, OutputCoupled<double>>) return c.k_mp;
        else return c.k_m;
      },
      t.circuit);
}
void set_ratio(Transmission<double>& t, int k, double v) {
  if (!(std::isfinite(v) && v != 0)) throw std::invalid_argument("a gear ratio must be finite and non-zero (got " + std::to_string(v) + ")");
  std::visit(
      [&](auto& c) {
        using C = std::decay_t<decltype(c)>;
        if (k == 0) c.k_p = v;
        else if (k == 2) c.k_hm = v;
        else if constexpr (std::is_same_v<C, OutputCoupled<double>>) c.k_mp = v;
        else c.k_m = v;
      },
      t.circuit);
}
void set_displacement(HydrostaticUnit<double>& u, double cm3) {
  if (!(std::isfinite(cm3) && cm3 > 0)) throw std::invalid_argument("a displacement must be finite and > 0 cm3/rev (got " + std::to_string(cm3) + ")");
  u.displacement = cm3 * units::cm3_per_rev;
}

// A loss model as one Python type (a std::variant would be cast to its alternative's type).
struct PyLoss {
  LossModel<double> model;
};

py::dict loss_dict(const LossModel<double>& m) {
  py::dict d;
  d["model"] = std::string(model_name(m));
  const std::vector<std::string> names = coefficient_names(m);
  const std::vector<double> values = coefficient_values(m);
  for (std::size_t k = 0; k < names.size(); ++k) d[py::str(names[k])] = values[k];
  return d;
}

// ---- fits ----
py::dict fit_map(const std::string& path, const std::string& model, double displacement_cm3, const std::string& unit,
                 double viscosity, double density, double bulk_modulus, int folds, unsigned seed) {
  const double D = displacement_cm3 * units::cm3_per_rev;
  if (!(std::isfinite(D) && D > 0)) throw std::invalid_argument("displacement_cm3 must be finite and > 0");
  const fitting::UnitMode mode = unit == "pump"    ? fitting::UnitMode::pump
                                 : unit == "motor" ? fitting::UnitMode::motor
                                 : unit == "auto"  ? fitting::UnitMode::automatic
                                                   : throw std::invalid_argument("unit = \"" + unit + "\": must be pump, motor or auto");
  const fitting::EfficiencyMap map = fitting::read_efficiency_map(path, D, mode);
  fitting::FitOptions o;
  o.folds = folds;
  o.seed = seed;
  const Fluid<double> fluid{viscosity, density, bulk_modulus};
  fitting::FitResult r;
  {
    py::gil_scoped_release free_gil;
    r = fitting::fit(map, fitting::model_kind(model), D, fluid, o);
  }
  py::dict d, coeff, se;
  for (const fitting::Coefficient& c : r.coefficients) {
    coeff[py::str(c.name)] = c.value;
    se[py::str(c.name)] = c.std_error;
  }
  const auto stats = [](const fitting::ErrorStats& s) {
    py::dict e;
    e["Q_lpm"] = s.Q_lpm;
    e["M_Nm"] = s.M_Nm;
    e["eta_v"] = s.eta_v;
    e["eta_hm"] = s.eta_hm;
    e["eta_total"] = s.eta_total;
    return e;
  };
  d["model"] = fitting::model_name(r.model);
  d["coefficients"] = coeff;
  d["std_errors"] = se;
  d["rmse"] = stats(r.rmse);
  d["max_error"] = stats(r.max_error);
  d["cv_rmse"] = stats(r.cv_rmse);
  d["n_points"] = r.n_points;
  d["n_rejected"] = r.n_rejected;
  d["aic"] = r.aic;
  d["bic"] = r.bic;
  d["termination"] = r.termination;
  d["loss_model"] = py::cast(PyLoss{r.loss});
  return d;
}

// ---- designs ----
struct PyDesign {
  std::shared_ptr<io::DesignFile> file;
  std::shared_ptr<io::ExactEvaluator> exact;
};

PyDesign load_design(const std::string& path) {
  PyDesign d;
  d.file = std::make_shared<io::DesignFile>(io::load_design_problem(path));
  d.exact = std::make_shared<io::ExactEvaluator>(io::exact_evaluator(*d.file));
  return d;
}

std::string design_kind(const PyDesign& d) { return d.file->layout ? "layout" : d.file->problem.cycle ? "cycle" : "duty"; }

py::dict evaluation_dict(const design::Evaluator& ev, const design::Evaluation& e) {
  py::dict d, c;
  d["solved"] = e.solved;
  d["objective"] = e.solved ? e.objective : std::nan("");
  d["max_violation"] = e.solved ? e.max_violation() : std::nan("");
  d["feasible"] = e.feasible();
  const auto& info = ev.constraints();
  for (std::size_t j = 0; j < info.size(); ++j) c[py::str(info[j].name)] = e.solved && j < e.value.size() ? e.value[j] : std::nan("");
  d["constraints"] = c;
  if (!e.d_objective.empty()) d["gradient"] = py::array_t<double>(py::ssize_t(e.d_objective.size()), e.d_objective.data());
  return d;
}

std::vector<double> point_of(const PyDesign& d, const std::vector<double>& x) {
  if (int(x.size()) != d.exact->evaluator->n())
    throw std::invalid_argument("x has " + std::to_string(x.size()) + " values; the design has " +
                                std::to_string(d.exact->evaluator->n()) + " free variables");
  return x;
}

py::dict evaluate_design(const PyDesign& d, const std::vector<double>& x, bool gradient) {
  const std::vector<double> p = point_of(d, x);
  design::Evaluation e;
  {
    py::gil_scoped_release free_gil;
    e = d.exact->evaluator->evaluate(p.data(), gradient);
  }
  return evaluation_dict(*d.exact->evaluator, e);
}

// Rows of X (count × n) at once, the sweep's columns: objective, feasible, max_violation and
// one per constraint; the same numbers as evaluate() on each row, for any thread count.
py::dict evaluate_design_rows(const PyDesign& d, const py::array_t<double, py::array::c_style | py::array::forcecast>& X, int threads) {
  const design::Evaluator& ev = *d.exact->evaluator;
  const int n = ev.n();
  if (X.ndim() != 2 || X.shape(1) != n)
    throw std::invalid_argument("X must be a (designs × " + std::to_string(n) + ") array");
  const int count = int(X.shape(0));
  std::vector<design::Evaluation> r;
  {
    py::gil_scoped_release free_gil;
    r = ev.evaluate_batch(X.data(), count, threads);
  }
  const auto& info = ev.constraints();
  Eigen::ArrayXd obj(count), viol(count);
  py::array_t<bool> feasible(count);
  auto f = feasible.mutable_unchecked<1>();
  std::vector<Eigen::ArrayXd> cons(info.size(), Eigen::ArrayXd(count));
  for (int i = 0; i < count; ++i) {
    const design::Evaluation& e = r[std::size_t(i)];
    obj[i] = e.solved ? e.objective : std::nan("");
    viol[i] = e.solved ? e.max_violation() : std::nan("");
    f(i) = e.solved && viol[i] <= design::kFeasibilityTolerance;
    for (std::size_t j = 0; j < info.size(); ++j) cons[j][i] = e.solved && j < e.value.size() ? e.value[j] : std::nan("");
  }
  py::dict out;
  out["objective"] = take(std::move(obj));
  out["feasible"] = feasible;
  out["max_violation"] = take(std::move(viol));
  for (std::size_t j = 0; j < info.size(); ++j) out[py::str(info[j].name)] = take(std::move(cons[j]));
  return out;
}

// A duty design: the smoothed optimum (multi-start), then the exact-model polish, as
// `hmt optimise` reports it; a cycle design: the optimum of its cycle evaluator.
py::dict optimise_design(const PyDesign& d, const std::string& solver, int starts, int seed) {
  const io::DesignFile& f = *d.file;
  if (f.layout) throw std::invalid_argument("a [topology] design is optimised by `hmt optimise` (its tooth-count search)");
  design::SolverSpec spec;
  spec.solver = design::SolverChoice::parse(solver.empty() ? f.solver.name : solver);
  spec.starts = starts > 0 ? starts : f.solver.starts;
  spec.seed = seed >= 0 ? unsigned(seed) : f.solver.seed;
  spec.max_evaluations = f.solver.max_evaluations;
  const design::DesignProblem& p = f.problem;
  design::RunResult r;
  std::optional<design::ExactOptimum> polish;
  double smoothed = std::nan("");
  design::Evaluation exact;
  {
    py::gil_scoped_release free_gil;
    if (p.cycle) {
      const design::CycleEvaluator ev(p, p.objective);
      r = design::optimise(ev, p.space, spec);
    } else {
      const design::DutyEvaluator ev(p, p.objective);
      r = design::optimise(ev, p.space, spec);
      if (r.eval.solved) smoothed = r.eval.objective;
      if (r.eval.solved && r.x.size() == std::size_t(p.space.n_free())) {
        polish = design::exact_optimum(p, r, spec);
        r.x = polish->x;
      }
    }
    if (r.x.size() == std::size_t(d.exact->evaluator->n())) exact = d.exact->evaluator->evaluate(r.x.data(), false);
  }
  py::dict out;
  out["status"] = design::to_string(r.status);
  out["solver"] = r.solver;
  out["x"] = r.x;
  py::dict named;
  const design::FreeVariables& v = d.exact->variables;
  for (std::size_t k = 0; k < r.x.size() && k < v.vars.size(); ++k) named[py::str(v.vars[k].name)] = r.x[k];
  out["design"] = named;
  out["objective"] = exact.solved ? exact.objective : std::nan("");
  out["feasible"] = exact.feasible();
  if (!p.cycle) out["objective_smoothed"] = smoothed;
  if (polish) {
    out["kinks"] = polish->kinks;
    out["moved"] = polish->moved;
  }
  out["evaluations"] = r.evaluations;
  out["wall_s"] = r.wall_s;
  out["evaluator_s"] = r.evaluator_s;
  return out;
}

// ---- work cycles ----

// A cycle run that did not reach the end (hmtkit.SimulationError): the message `hmt simulate`
// prints, after the problem file.
struct SimulationFailure : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// JSON (the CLI's totals) as Python objects: dicts, lists, numbers, strings; null as NaN where
// a number was not finite (number_or_null), None elsewhere.
py::object to_python(const nlohmann::json& j) {
  switch (j.type()) {
    case nlohmann::json::value_t::object: {
      py::dict d;
      for (auto it = j.begin(); it != j.end(); ++it) d[py::str(it.key())] = to_python(it.value());
      return d;
    }
    case nlohmann::json::value_t::array: {
      py::list l;
      for (const auto& x : j) l.append(to_python(x));
      return l;
    }
    case nlohmann::json::value_t::string: return py::str(j.get<std::string>());
    case nlohmann::json::value_t::boolean: return py::bool_(j.get<bool>());
    case nlohmann::json::value_t::number_integer: return py::int_(j.get<long long>());
    case nlohmann::json::value_t::number_unsigned: return py::int_(j.get<unsigned long long>());
    case nlohmann::json::value_t::number_float: return py::float_(j.get<double>());
    default: return py::none();
  }
}

// One run of the problem's cycle, as `hmt simulate` makes it: status, message, totals (the
// JSON totals), the time series as arrays named and scaled as the CSV's columns, the summary
// text and the wall time. `progress(fraction)` about a hundred times; Ctrl-C stops the run
// and raises KeyboardInterrupt. check: a run that failed raises SimulationError.
py::dict run_cycle_problem(const io::CycleProblem& p, const py::object& progress, bool check) {
  // The series is held by rows and again as arrays: refused before the run, as by `hmt simulate`.
  const double need = 2.0 * series_bytes(p.cycle, p.options), budget = double(memory_budget());
  if (need > budget) {
    std::ostringstream m;
    m << p.path << ": simulation.output_interval_s = " << p.options.output_interval << ": the time series of " << p.cycle.t_end
      << " s needs " << bytes_text(need) << " of memory, " << bytes_text(budget) << " are available";
    throw std::invalid_argument(m.str());
  }
  std::atomic<bool> cancel{false};
  bool interrupted_by_signal = false;
  std::exception_ptr callback_error;
  const auto report = [&](double fraction) {
    py::gil_scoped_acquire gil;
    if (PyErr_CheckSignals() != 0) {
      PyErr_Clear();
      interrupted_by_signal = true;
      cancel = true;
      return;
    }
    if (progress.is_none() || callback_error) return;
    try {
      progress(fraction);
    } catch (...) {
      callback_error = std::current_exception();
      cancel = true;
    }
  };
  io::CycleRun r;
  {
    py::gil_scoped_release free_gil;
    r = io::run_cycle(p, report, &cancel);
  }
  if (callback_error) std::rethrow_exception(callback_error);
  if (interrupted_by_signal) {
    PyErr_SetNone(PyExc_KeyboardInterrupt);
    throw py::error_already_set();
  }
  if (check && !r.result.ok()) throw SimulationFailure(p.path + ": " + r.result.message);
  py::dict d;
  d["status"] = to_string(r.result.status);
  d["message"] = r.result.message;
  d["totals"] = to_python(io::totals_json(p, r));
  py::dict series;
  const auto& cols = r.result.columns;
  const std::size_t n = cols.size(), rows = n ? r.result.rows.size() / n : 0;
  for (std::size_t j = 0; j < n; ++j) {
    Eigen::ArrayXd c(static_cast<Eigen::Index>(rows));
    for (std::size_t i = 0; i < rows; ++i) c[Eigen::Index(i)] = r.result.rows[i * n + j] / cols[j].unit;
    series[py::str(cols[j].name)] = take(std::move(c));
  }
  d["series"] = series;
  d["summary"] = io::cycle_summary(p, r);
  d["wall_s"] = r.wall_s;
  return d;
}

}  // namespace

PYBIND11_MODULE(_hmtkit, m) {
  m.doc() = "hmtkit: hydrostatic-mechanical power split transmissions (C++ core)";
  m.attr("__version__") = hmt::version;
  m.attr("native_build") = bool(HMT_NATIVE_BUILD);
  // The kernel is chosen at import (hmt/kernel.hpp; HMT_ISA forces one): its lanes per packet.
  m.attr("lanes") = hmt::kernel::lanes();
  m.def(
      "kernel", [] { return std::string(hmt::kernel::name()); },
      "The instruction set the hot kernels run on: 'sse2', 'avx2' or 'avx512' (the widest this CPU runs and this "
      "installation has; HMT_ISA=sse2|avx2|avx512 forces one).");
  m.def("kernel_description", &hmt::kernel::describe, "The kernel in use, how it was chosen, and those passed over.");

  py::register_exception<io::ProblemError>(m, "ProblemError", PyExc_ValueError);
  py::register_exception<fitting::MapError>(m, "MapError", PyExc_ValueError);
  py::register_exception<OptionError>(m, "OptionError", PyExc_ValueError);

  py::class_<PyLoss>(m, "LossModel")
      .def_property_readonly("name", [](const PyLoss& l) { return std::string(model_name(l.model)); })
      .def("to_dict", [](const PyLoss& l) { return loss_dict(l.model); })
      .def("__repr__", [](const PyLoss& l) { return "<hmtkit.LossModel " + std::string(model_name(l.model)) + ">"; });

  py::class_<Transmission<double>>(m, "Transmission")
      .def_property_readonly("circuit", &circuit_name)
      .def_property("k_p", [](const Transmission<double>& t) { return get_ratio(t, 0); }, [](Transmission<double>& t, double v) { set_ratio(t, 0, v); })
      .def_property("k_2", [](const Transmission<double>& t) { return get_ratio(t, 1); }, [](Transmission<double>& t, double v) { set_ratio(t, 1, v); },
                    "k_mp (output coupled) or k_m (input coupled)")
      .def_property("k_hm", [](const Transmission<double>& t) { return get_ratio(t, 2); }, [](Transmission<double>& t, double v) { set_ratio(t, 2, v); })
      .def_property("pump_displacement_cm3", [](const Transmission<double>& t) { return t.unit_1.displacement / units::cm3_per_rev; },
                    [](Transmission<double>& t, double v) { set_displacement(t.unit_1, v); })
      .def_property("motor_displacement_cm3", [](const Transmission<double>& t) { return t.unit_2.displacement / units::cm3_per_rev; },
                    [](Transmission<double>& t, double v) { set_displacement(t.unit_2, v); })
      .def_property("pump_loss", [](const Transmission<double>& t) { return PyLoss{t.unit_1.loss_model}; },
                    [](Transmission<double>& t, const PyLoss& l) { t.unit_1.loss_model = l.model; })
      .def_property("motor_loss", [](const Transmission<double>& t) { return PyLoss{t.unit_2.loss_model}; },
                    [](Transmission<double>& t, const PyLoss& l) { t.unit_2.loss_model = l.model; })
      .def_property_readonly("lockup_ratio", [](const Transmission<double>& t) { return std::visit([](const auto& c) { return lockup_ratio(c); }, t.circuit); })
      .def("copy", [](const Transmission<double>& t) { return t; })
      .def("__repr__", [](const Transmission<double>& t) {
        return "<hmtkit.Transmission " + circuit_name(t) + " k_p=" + std::to_string(get_ratio(t, 0)) + " k_2=" + std::to_string(get_ratio(t, 1)) +
               " k_hm=" + std::to_string(get_ratio(t, 2)) + ">";
      });

  py::class_<io::SteadyProblem>(m, "SteadyProblem")
      .def_readonly("name", &io::SteadyProblem::name)
      .def_readonly("path", &io::SteadyProblem::path)
      .def_property("transmission", [](const io::SteadyProblem& p) { return p.transmission; },
                    [](io::SteadyProblem& p, const Transmission<double>& t) { p.transmission = t; })
      .def_property_readonly("final_drive", [](const io::SteadyProblem& p) { return p.vehicle.final_drive; })
      .def_property_readonly("wheel_radius_m", [](const io::SteadyProblem& p) { return p.vehicle.wheel_radius; })
      .def_property_readonly("engine_speed_rpm", [](const io::SteadyProblem& p) { return p.engine.speed / units::rpm; })
      .def_property_readonly("engine_torque_Nm", [](const io::SteadyProblem& p) { return p.engine.torque_at_speed(); })
      .def_property_readonly("has_topology", [](const io::SteadyProblem& p) { return p.topology.has_value(); })
      .def("run", [](const io::SteadyProblem& p, int threads) {
        io::SteadyRun r;
        {
          py::gil_scoped_release free_gil;
          r = io::run_steady(p, batch_options(threads, std::nullopt));
        }
        py::dict d = table_dict(std::move(r.points));
        d["v_kmh"] = take(std::move(r.v_kmh));
        d["F_t"] = take(std::move(r.F_t));
        if (!r.range.empty()) d["range"] = r.range;
        return d;
      }, py::arg("threads") = 1)
      .def("summary", [](const io::SteadyProblem& p) { return io::steady_summary(p, io::run_steady(p)); });

  m.def("load_steady_problem", &io::load_steady_problem, py::arg("path"));
  m.def("parse_steady_problem", &io::parse_steady_problem, py::arg("text"), py::arg("path") = "<string>");
  m.def("steady_forward", &steady_forward, py::arg("transmission"), py::arg("omega_e"), py::arg("eps_1"), py::arg("eps_2"),
        py::arg("load"), py::arg("values"), py::arg("threads") = 1, py::arg("columns") = py::none());
  m.def("steady_inverse", &steady_inverse, py::arg("transmission"), py::arg("omega_e"), py::arg("omega_o"), py::arg("load"),
        py::arg("values"), py::arg("threads") = 1, py::arg("columns") = py::none());
  m.def("status_text", [](int code) { return status_text(code); }, py::arg("code"));
  m.def("regime_name", [](int r) { return std::string(regime_name(r)); }, py::arg("regime"));

  m.def("fit_map", &fit_map, py::arg("path"), py::arg("model"), py::arg("displacement_cm3"), py::arg("unit") = "auto",
        py::arg("viscosity_Pas") = 0.0278, py::arg("density_kgm3") = 870.0, py::arg("bulk_modulus_Pa") = 1.6e9,
        py::arg("folds") = 5, py::arg("seed") = 1u);

  py::register_exception<SimulationFailure>(m, "SimulationError", PyExc_RuntimeError);
  py::class_<io::CycleProblem>(m, "CycleProblem")
      .def_readonly("name", &io::CycleProblem::name)
      .def_readonly("path", &io::CycleProblem::path)
      .def_readonly("description", &io::CycleProblem::description)
      .def_readonly("source", &io::CycleProblem::source)
      .def_property_readonly("duration_s", [](const io::CycleProblem& p) { return p.cycle.t_end; })
      .def_property_readonly("has_trace", [](const io::CycleProblem& p) { return bool(p.cycle.trace); })
      .def_property_readonly("machine", [](const io::CycleProblem& p) { return p.machine; })
      .def(
          "run",
          [](const io::CycleProblem& p0, const py::object& progress, bool check, const std::optional<std::string>& method,
             const std::optional<std::string>& strategy) {
            // method / strategy: as hmt simulate's --method and --strategy (None: the file's).
            io::CycleProblem p = p0;
            if (method) {
              if (*method != "dynamic" && *method != "quasi_static")
                throw std::invalid_argument("method: '" + *method + "' is not dynamic or quasi_static");
              io::set_method(p, *method == "dynamic" ? SimulationOptions::Method::dynamic : SimulationOptions::Method::quasi_static);
            }
            if (strategy) {
              if (*strategy != "set_speed" && *strategy != "operating_line")
                throw std::invalid_argument("strategy: '" + *strategy + "' is not set_speed or operating_line");
              io::set_strategy(p, *strategy == "set_speed" ? EngineControl::Strategy::set_speed
                                                           : EngineControl::Strategy::operating_line);
            }
            return run_cycle_problem(p, progress, check);
          },
          py::arg("progress") = py::none(), py::arg("check") = true, py::arg("method") = py::none(),
          py::arg("strategy") = py::none());
  m.def("load_cycle_problem", [](const std::string& path) { return io::load_cycle_problem(path); }, py::arg("path"));
  m.def("parse_cycle_problem", [](const std::string& text, const std::string& path) { return io::parse_cycle_problem(text, path); },
        py::arg("text"), py::arg("path") = "<string>");

  py::class_<PyDesign>(m, "DesignProblem")
      .def_property_readonly("kind", &design_kind)
      .def_property_readonly("name", [](const PyDesign& d) { return d.file->machine.name; })
      .def_property_readonly("variables", [](const PyDesign& d) {
        py::list l;
        for (const design::Variable& v : d.exact->variables.vars) {
          py::dict x;
          x["name"] = v.name;
          x["unit"] = v.unit;
          x["lower"] = v.lower;
          x["upper"] = v.upper;
          x["start"] = v.start;
          l.append(x);
        }
        return l;
      })
      .def_property_readonly("constraints", [](const PyDesign& d) {
        std::vector<std::string> n;
        for (const auto& c : d.exact->evaluator->constraints()) n.push_back(c.name);
        return n;
      })
      .def("evaluate", &evaluate_design, py::arg("x"), py::arg("gradient") = false)
      .def("evaluate_batch", &evaluate_design_rows, py::arg("X"), py::arg("threads") = 1)
      .def("optimise", &optimise_design, py::arg("solver") = "", py::arg("starts") = 0, py::arg("seed") = -1);
  m.def("load_design_problem", &load_design, py::arg("path"));
}

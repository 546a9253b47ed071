"""hmtkit: design of hydrostatic-mechanical power split transmissions (HMT).

The C++ core, from Python:

- ``steady_forward(transmission, omega_e, eps_1, eps_2, load, values)`` and
  ``steady_inverse(transmission, omega_e, omega_o, load, values)`` solve many operating
  points on the SIMD batch; each returns a dict of NumPy arrays named as the fields of
  ``hmt steady``'s JSON (SI units: rad/s, N·m, Pa, m³/s, W). Inputs are float64 arrays
  (read in place when C-contiguous) or scalars; ``load`` is ``"output_torque"``,
  ``"engine_torque"`` or ``"output_speed"`` and ``values`` its target.
- ``load_steady_problem(path)`` reads a problem file; its ``transmission`` can be changed
  (ratios, displacements in cm³/rev, loss models) and solved with the functions above,
  and ``run()`` runs the file's own sweep.
- ``fit_map(path, model, displacement_cm3)`` fits a loss model to an efficiency map
  (as ``hmt fit``); the result's ``loss_model`` goes into a transmission.
- ``load_design_problem(path)`` reads a design problem: ``evaluate(x)``,
  ``evaluate_batch(X, threads)`` on the exact model, and ``optimise()`` (as ``hmt optimise``:
  the exact-model optimum).
- ``load_cycle_problem(path)`` reads a work-cycle problem (as ``hmt simulate``); its
  ``run(progress=None, check=True, method=None, strategy=None)`` (``method``: ``"dynamic"``
  or ``"quasi_static"``, ``strategy``: ``"set_speed"`` or ``"operating_line"``, as
  ``hmt simulate --method/--strategy``; None: the file's) returns the totals with the energy audit (the fields
  of ``hmt simulate --format json``), the time series as NumPy arrays named and scaled as
  the CSV's columns (``t_s``, ``v_kmh``, ``dp_bar``, …) and the summary text. Ctrl-C stops
  a run (KeyboardInterrupt); a run that fails raises ``SimulationError`` unless
  ``check=False``, which returns its status and message with the series so far.

Errors carry the C++ messages: ``ProblemError`` and ``MapError`` (both ``ValueError``) for
files, ``ValueError`` for arguments and options, ``SimulationError`` (a ``RuntimeError``)
for a cycle run that failed.
"""
from ._hmtkit import (  # noqa: F401
    CycleProblem,
    DesignProblem,
    LossModel,
    MapError,
    OptionError,
    ProblemError,
    SimulationError,
    SteadyProblem,
    Transmission,
    __version__,
    fit_map,
    kernel,
    kernel_description,
    lanes,
    load_cycle_problem,
    load_design_problem,
    load_steady_problem,
    native_build,
    parse_cycle_problem,
    parse_steady_problem,
    regime_name,
    status_text,
    steady_forward,
    steady_inverse,
)

RPM = 3.141592653589793 / 30.0  # rad/s per rpm
BAR = 1e5                       # Pa per bar

# Status flags of the "status" column (see status_text).
STATUS_SINGULAR = 1
STATUS_NO_CONVERGENCE = 2
STATUS_UNSOLVED = STATUS_SINGULAR | STATUS_NO_CONVERGENCE


def solved(table):
    """Mask of the rows of a result table that have a solution."""
    return (table["status"].astype(int) & STATUS_UNSOLVED) == 0

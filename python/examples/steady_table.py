#!/usr/bin/env python3
"""The `hmt steady` table of README.md ("hmt steady") from Python.

Reads problems/thesis_output_coupled.toml, solves the thesis's schedule (ε_1 0 → 1 at
ε_2 = 1, then ε_2 1 → 0 at ε_1 = 1) with hmtkit.steady_forward on NumPy arrays, and prints
the rows that the README shows. With --check it also compares them with `hmt steady`'s own
run of the file (SteadyProblem.run()) and checks the power balance of every point.

    PYTHONPATH=build/python python3 python/examples/steady_table.py [--check]
"""
import sys

import numpy as np

import hmtkit

problem = hmtkit.load_steady_problem("problems/thesis_output_coupled.toml")
t = problem.transmission

# The schedule as the README's rows: ε_1 up at ε_2 = 1, then ε_2 down at ε_1 = 1.
eps_1 = np.array([0.0, 0.2, 0.4, 1.0, 1.0, 1.0])
eps_2 = np.array([1.0, 1.0, 1.0, 0.4, 0.2, 0.0])
omega_e = np.full(eps_1.size, problem.engine_speed_rpm * hmtkit.RPM)
M_e = np.full(eps_1.size, problem.engine_torque_Nm)
r = hmtkit.steady_forward(t, omega_e, eps_1, eps_2, "engine_torque", M_e)

i_fr, radius = problem.final_drive, problem.wheel_radius_m
print("   v km/h   F_t kN   eps_1   eps_2   dp bar   Q L/min  P_in kW  P_h/P_in     eta  regime  status")
ok = hmtkit.solved(r)
for k in range(eps_1.size):
    if not ok[k]:
        print(f"{'-':>9}{'-':>9}{eps_1[k]:8.3f}{eps_2[k]:8.3f}{'':>56}{hmtkit.status_text(int(r['status'][k]))}")
        continue
    v = r["omega_o"][k] * radius / i_fr * 3.6
    F = i_fr * r["M_o"][k] / radius / 1e3
    print(f"{v:9.2f}{F:9.2f}{eps_1[k]:8.3f}{eps_2[k]:8.3f}{r['dp'][k] / hmtkit.BAR:9.1f}{r['Q'][k] * 6e4:10.1f}"
          f"{r['P_in'][k] / 1e3:9.2f}{r['P_h_ratio'][k]:10.3f}{r['eta'][k]:8.3f}"
          f"{hmtkit.regime_name(int(r['regime'][k])):>8}  {hmtkit.status_text(int(r['status'][k]))}")

if "--check" in sys.argv:
    full = problem.run()
    for k in range(eps_1.size):  # the same points in the file's own sweep
        row = np.flatnonzero((np.abs(full["eps_1"] - eps_1[k]) < 1e-9) & (np.abs(full["eps_2"] - eps_2[k]) < 1e-9))
        assert row.size >= 1, f"point {k} is not in the sweep"
        for name in ("omega_o", "M_o", "dp", "Q", "eta"):
            a, b = r[name][k], full[name][row[0]]
            assert (np.isnan(a) and np.isnan(b)) or abs(a - b) <= 1e-8 * max(1.0, abs(b)), (name, k, a, b)
    balance = np.abs(r["P_in"] - r["P_out"] - r["P_loss"])[ok] / r["P_in"][ok]
    assert balance.max() < 1e-9, balance.max()
    print(f"check: the rows equal the file's sweep; power balance within {balance.max():.1e}")

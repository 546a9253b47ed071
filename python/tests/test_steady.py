"""The steady batch solve from Python: the contract, physics, zero copy, errors."""
import json
import os
import subprocess

import numpy as np
import pytest

import hmtkit

FIELDS = ["omega_e", "omega_1", "omega_2", "omega_o", "M_e", "M_1", "M_2", "M_o", "eps_1", "eps_2", "s", "dp", "Q",
          "P_in", "P_out", "P_h", "P_m", "P_h_ratio", "P_h_ratio_ideal", "R_t", "regime", "eta", "L_leak_1", "L_torque_1",
          "L_leak_2", "L_torque_2", "L_gear_1", "L_gear_2", "L_mech", "P_loss", "status", "iterations"]


def sweep(problem, n=400):
    p = hmtkit.load_steady_problem(str(problem))
    w = np.full(n, 2000 * hmtkit.RPM)
    e1 = np.linspace(-1.0, 1.0, n)
    return p, hmtkit.steady_forward(p.transmission, w, e1, 1.0, "output_torque", 800.0)


def test_contract_fields_and_shapes(problems):
    _, r = sweep(problems / "output_coupled_speed_sweep.toml")
    assert list(r) == FIELDS
    assert all(isinstance(a, np.ndarray) and a.dtype == np.float64 and a.shape == (400,) for a in r.values())


def test_power_balance_and_willis(problems):
    p, r = sweep(problems / "output_coupled_speed_sweep.toml")
    ok = hmtkit.solved(r)
    assert ok.sum() > 100
    # power in = power out + listed losses
    losses = sum(r[k] for k in ("L_leak_1", "L_torque_1", "L_leak_2", "L_torque_2", "L_gear_1", "L_gear_2", "L_mech"))
    np.testing.assert_allclose((r["P_in"] - r["P_out"])[ok], losses[ok], rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(r["P_loss"][ok], losses[ok], rtol=1e-9, atol=1e-6)
    # output coupled kinematics: ω_1 = k_p·ω_e − k_mp·ω_o, ω_o = k_hm·ω_2
    t = p.transmission
    np.testing.assert_allclose(r["omega_1"][ok], (t.k_p * r["omega_e"] - t.k_2 * r["omega_o"])[ok], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(r["omega_o"][ok], (t.k_hm * r["omega_2"])[ok], rtol=1e-9, atol=1e-9)


def test_equals_the_command_line(problems, tmp_path):
    """SteadyProblem.run() gives what `hmt steady` writes, to the digits JSON carries."""
    binary = os.environ.get("HMT_BINARY")
    if not binary:
        pytest.skip("HMT_BINARY is not set (ctest sets it)")
    path = problems / "thesis_output_coupled.toml"
    subprocess.run([binary, "steady", str(path), "--format", "json", "--out-dir", str(tmp_path), "--no-plot", "--quiet"], check=True)
    j = json.loads((tmp_path / "thesis_output_coupled.json").read_text())
    rows = j["points"]
    r = hmtkit.load_steady_problem(str(path)).run()
    assert len(rows) == r["eta"].size
    for k, row in enumerate(rows):
        for name in ("omega_o", "M_o", "dp", "eta", "P_loss"):
            if row[name] is None:
                assert np.isnan(r[name][k])
            else:
                assert r[name][k] == pytest.approx(row[name], rel=1e-12, abs=1e-12)


def test_inputs_are_read_in_place_and_outputs_own_their_memory(problems):
    p = hmtkit.load_steady_problem(str(problems / "thesis_output_coupled.toml"))
    w = np.full(64, 2000 * hmtkit.RPM)
    e1 = np.linspace(0.1, 1.0, 64)
    before = e1.copy()
    r = hmtkit.steady_forward(p.transmission, w, e1, np.ones(64), "engine_torque", np.full(64, 400.0))
    np.testing.assert_array_equal(e1, before)  # read, not written
    np.testing.assert_array_equal(r["eps_1"], e1)
    out = r["eta"]
    assert out.flags["OWNDATA"] is False and out.base is not None  # a view of the solver's buffer
    del r
    assert np.isfinite(out).all()  # the buffer lives as long as the array


def test_threads_do_not_change_results(problems):
    p = hmtkit.load_steady_problem(str(problems / "output_coupled_speed_sweep.toml"))
    n = 20000
    w = np.full(n, 1800 * hmtkit.RPM)
    e1 = np.linspace(-1, 1, n)
    a = hmtkit.steady_forward(p.transmission, w, e1, 1.0, "output_torque", 500.0, threads=1)
    b = hmtkit.steady_forward(p.transmission, w, e1, 1.0, "output_torque", 500.0, threads=2)
    for k in FIELDS:
        np.testing.assert_array_equal(a[k], b[k])


def test_inverse_meets_its_targets(problems):
    p = hmtkit.load_steady_problem(str(problems / "output_coupled_speed_sweep.toml"))
    w_o = np.linspace(5.0, 150.0, 50)
    r = hmtkit.steady_inverse(p.transmission, 2000 * hmtkit.RPM, w_o, "output_torque", 300.0)
    ok = hmtkit.solved(r)
    assert ok.sum() > 10
    np.testing.assert_allclose(r["omega_o"][ok], w_o[ok], rtol=1e-9)
    np.testing.assert_allclose(r["M_o"][ok], 300.0, rtol=1e-9)


def test_changed_design_changes_the_solution(problems):
    p = hmtkit.load_steady_problem(str(problems / "thesis_output_coupled.toml"))
    t = p.transmission
    a = hmtkit.steady_forward(t, 2000 * hmtkit.RPM, 0.5, 1.0, "engine_torque", 400.0)
    t2 = t.copy()
    t2.motor_displacement_cm3 = 2 * t.motor_displacement_cm3
    b = hmtkit.steady_forward(t2, 2000 * hmtkit.RPM, 0.5, 1.0, "engine_torque", 400.0)
    assert t.motor_displacement_cm3 == pytest.approx(200.0, rel=1e-12)  # the copy is its own
    # ω_o = k_hm·ω_2 and, lossless in flow apart from leakage, ω_2 ∝ 1/D_2: the output slows
    assert b["omega_o"][0] < 0.6 * a["omega_o"][0]


def test_errors_are_python_exceptions_with_the_messages(problems, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text((problems / "thesis_output_coupled.toml").read_text().replace("k_hm = 1.0", "k_hm = -0.0\nwobble = 3"))
    with pytest.raises(hmtkit.ProblemError, match="bad.toml"):
        hmtkit.load_steady_problem(str(bad))
    with pytest.raises(ValueError, match="cannot open"):
        hmtkit.load_steady_problem(str(tmp_path / "missing.toml"))
    t = hmtkit.load_steady_problem(str(problems / "thesis_output_coupled.toml")).transmission
    with pytest.raises(ValueError, match="load"):
        hmtkit.steady_forward(t, 200.0, 0.5, 1.0, "wheel_torque", 400.0)
    with pytest.raises(ValueError, match="different lengths"):
        hmtkit.steady_forward(t, np.ones(3), np.ones(4), 1.0, "engine_torque", 400.0)
    with pytest.raises(ValueError, match="threads"):
        hmtkit.steady_forward(t, 200.0, 0.5, 1.0, "engine_torque", 400.0, threads=-1)
    with pytest.raises(ValueError, match="displacement"):
        t.pump_displacement_cm3 = float("nan")


def test_the_kernel_is_named_and_forcing_another_gives_the_same_numbers(problems):
    # hmtkit.kernel() names the instruction set in use; a process forced to the SSE2 kernel
    # (HMT_ISA) solves the same points bit for bit.
    import json
    import subprocess
    import sys

    assert hmtkit.kernel() in ("sse2", "avx2", "avx512", "native")
    if hmtkit.native_build:
        pytest.skip("a native build has its one kernel")
    assert hmtkit.lanes == {"sse2": 2, "avx2": 4, "avx512": 8}[hmtkit.kernel()]
    assert hmtkit.kernel() in hmtkit.kernel_description()
    script = (
        "import json, sys, numpy as np, hmtkit\n"
        "p = hmtkit.load_steady_problem(sys.argv[1])\n"
        "w = np.full(4001, 2000 * hmtkit.RPM); e1 = np.linspace(-0.9, 1.0, 4001)\n"
        "r = hmtkit.steady_forward(p.transmission, w, e1, 1.0, 'output_torque', 800.0)\n"
        "print(json.dumps({'kernel': hmtkit.kernel(), 'eta': [float(x).hex() for x in r['eta']]}))\n"
    )
    runs = {}
    for isa in ("", "sse2"):
        env = dict(os.environ, HMT_ISA=isa)
        out = subprocess.run([sys.executable, "-c", script, str(problems / "output_coupled_speed_sweep.toml")], env=env,
                             capture_output=True, text=True, check=True)
        runs[isa] = json.loads(out.stdout)
    assert runs["sse2"]["kernel"] == "sse2"
    assert runs[""]["eta"] == runs["sse2"]["eta"]
    bad = subprocess.run([sys.executable, "-c", "import hmtkit"], env=dict(os.environ, HMT_ISA="avx9"),
                         capture_output=True, text=True)
    assert bad.returncode != 0 and "avx9" in bad.stderr


def test_columns_asked_for_alone_with_the_numbers_of_the_whole_table(problems):
    p, whole = sweep(problems / "output_coupled_speed_sweep.toml")
    w = np.full(400, 2000 * hmtkit.RPM)
    e1 = np.linspace(-1.0, 1.0, 400)
    some = hmtkit.steady_forward(p.transmission, w, e1, 1.0, "output_torque", 800.0, columns=["eta", "P_loss"])
    assert sorted(some) == ["P_loss", "eta"]
    np.testing.assert_array_equal(some["eta"], whole["eta"])
    np.testing.assert_array_equal(some["P_loss"], whole["P_loss"])
    with pytest.raises(ValueError, match="effciency"):
        hmtkit.steady_forward(p.transmission, w, e1, 1.0, "output_torque", 800.0, columns=["effciency"])

"""The work-cycle simulator from Python: the numbers of `hmt simulate`, the energy audit,
errors and Ctrl-C."""
import json
import math
import os
import signal
import subprocess

import numpy as np
import pytest

import hmtkit

PROBLEMS = ["thesis_scenario_1.toml", "wheel_loader_short_loading.toml", "nuremberg_bus.toml"]


@pytest.mark.parametrize("name", PROBLEMS)
def test_run_closes_the_energy_audit(problems, name):
    r = hmtkit.load_cycle_problem(str(problems / name)).run()
    assert r["status"] == "ok"
    t = r["totals"]
    # E_engine = ΔKE + ΔE_hyd + work + losses (the audit of `hmt simulate`), the losses the sum
    # of the listed components.
    assert sum(t["losses"].values()) == pytest.approx(t["E_loss_J"], rel=1e-12)
    balance = t["delta_kinetic_J"] + t["delta_hydraulic_J"] + sum(t["work"].values()) + t["E_loss_J"]
    assert t["E_engine_J"] - balance == pytest.approx(t["energy_balance_residual_J"], rel=1e-6, abs=1e-6)
    assert abs(t["energy_balance_residual_J"]) < 1e-4 * t["E_engine_J"]
    s = r["series"]
    n = s["t_s"].size
    assert n > 10 and all(a.shape == (n,) for a in s.values())
    assert np.all(np.diff(s["t_s"]) > 0)
    assert s["t_s"][-1] == pytest.approx(t["t_end_s"])
    assert r["summary"].splitlines()[0]


def test_run_gives_the_numbers_of_hmt_simulate(problems, tmp_path):
    binary = os.environ.get("HMT_BINARY")
    if not binary:
        pytest.skip("HMT_BINARY (the hmt command) is not set; CTest and scripts/check-python.sh set it")
    path = problems / "wheel_loader_short_loading.toml"
    subprocess.run([binary, "simulate", str(path), "--format", "json", "--out-dir", str(tmp_path), "--no-plot", "--quiet"],
                   check=True)
    cli = json.loads((tmp_path / "wheel_loader_short_loading.json").read_text())
    r = hmtkit.load_cycle_problem(str(path)).run()
    timing = {"wall_s", "real_time_factor"}
    assert {k: v for k, v in r["totals"].items() if k not in timing} == \
        {k: v for k, v in cli["totals"].items() if k not in timing}
    columns, rows = cli["series"]["columns"], cli["series"]["rows"]
    assert columns == list(r["series"])
    for j, c in enumerate(columns):
        expected = np.array([math.nan if row[j] is None else row[j] for row in rows])
        assert np.array_equal(r["series"][c], expected, equal_nan=True), c


def test_progress_and_ctrl_c(problems):
    p = hmtkit.load_cycle_problem(str(problems / "thesis_scenario_1.toml"))
    seen = []
    p.run(progress=seen.append)
    assert len(seen) >= 50 and seen == sorted(seen) and seen[-1] == pytest.approx(1.0)

    calls = []

    def interrupt(fraction):
        calls.append(fraction)
        if len(calls) == 3:
            signal.raise_signal(signal.SIGINT)

    with pytest.raises(KeyboardInterrupt):
        p.run(progress=interrupt)
    assert len(calls) == 3  # the run stopped at the interrupt


def test_errors_name_the_file_and_key(problems):
    text = (problems / "thesis_scenario_1.toml").read_text()
    assert "\n[simulation]\n" in text
    bad = text.replace("\n[simulation]\n", "\n[simulation]\nstep_sz = 0.01\n")
    with pytest.raises(hmtkit.ProblemError, match=r"^bad\.toml:\d+: simulation\.step_sz"):
        hmtkit.parse_cycle_problem(bad, "bad.toml")
    assert "\nstep_s = 0.01\n" in text
    bad = text.replace("\nstep_s = 0.01\n", "\nstep_s = -0.01\n")
    with pytest.raises(hmtkit.ProblemError, match=r"^bad\.toml:\d+: simulation\.step_s = -0\.01"):
        hmtkit.parse_cycle_problem(bad, "bad.toml")
    with pytest.raises(ValueError):
        hmtkit.load_cycle_problem("/nonexistent/cycle.toml")


def test_a_failed_run_raises_or_reports(problems):
    text = (problems / "thesis_scenario_1.toml").read_text()
    assert "\nstep_s = 0.01\n" in text
    # No halving allowed: the step that needs one fails, as `hmt simulate` would report it.
    p = hmtkit.parse_cycle_problem(text.replace("\nstep_s = 0.01\n", "\nstep_s = 0.01\nmax_halvings = 0\n"),
                                   str(problems / "no_halving.toml"))
    with pytest.raises(hmtkit.SimulationError, match=r"no_halving\.toml: the integrator did not converge"):
        p.run()
    r = p.run(check=False)
    assert r["status"] == "integrator_failure"
    assert "did not converge" in r["message"]
    assert 0 < r["totals"]["t_end_s"] < p.duration_s
    assert r["series"]["t_s"][-1] <= r["totals"]["t_end_s"]


def test_a_series_beyond_the_memory_budget_is_refused(problems, monkeypatch):
    p = hmtkit.load_cycle_problem(str(problems / "thesis_scenario_1.toml"))
    monkeypatch.setenv("HMT_MEMORY_LIMIT_MB", "0.01")  # 10 kB: the 601-row series needs more
    with pytest.raises(ValueError, match=r"thesis_scenario_1\.toml: simulation\.output_interval_s = 0\.1: .* needs .* of memory"):
        p.run()
    monkeypatch.delenv("HMT_MEMORY_LIMIT_MB")
    assert p.run()["status"] == "ok"


def test_run_takes_the_method_and_the_strategy_of_hmt_simulate(problems):
    # The SORT 1 bus with its fuel map: the operating line burns less than the set speed, on
    # either model, and the quasi-static totals are the dynamic ones within 3 %.
    p = hmtkit.load_cycle_problem(str(problems / "sort1_bus.toml"))
    fuel = {}
    for method in ("dynamic", "quasi_static"):
        for strategy in ("set_speed", "operating_line"):
            t = p.run(method=method, strategy=strategy)["totals"]
            assert t["method"] == method
            assert t["fuel_status"] in ("ok", "outside_map")
            fuel[method, strategy] = t["fuel_g"]
    for method in ("dynamic", "quasi_static"):
        assert fuel[method, "operating_line"] < fuel[method, "set_speed"]
    for strategy in ("set_speed", "operating_line"):
        assert fuel["quasi_static", strategy] == pytest.approx(fuel["dynamic", strategy], rel=0.03)
    with pytest.raises(ValueError, match="quasi_static"):
        p.run(method="backward")
    # A cycle of schedules has no trace to work back, nor a fuel map for the operating line.
    s = hmtkit.load_cycle_problem(str(problems / "thesis_scenario_1.toml"))
    with pytest.raises(ValueError, match="trace"):
        s.run(method="quasi_static")
    with pytest.raises(ValueError, match="fuel map"):
        s.run(strategy="operating_line")

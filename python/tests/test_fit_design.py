"""Loss-model fits and design evaluation from Python."""
import numpy as np
import pytest

import hmtkit


def test_fit_a_public_map_and_use_it(maps, problems):
    path = maps / "a6vm28_4q_map.csv"
    if not path.exists():
        pytest.skip(f"{path} not found (CI always has ../shared/data)")
    # As the C++ test of the same map: 28.1 cm³/rev, η_total RMSE 0.039 measured, 0.078 allowed.
    r = hmtkit.fit_map(str(path), "pourmovahed", 28.1, viscosity_Pas=0.02784, density_kgm3=870.0, bulk_modulus_Pa=1.7e9,
                       folds=0)
    assert r["model"] == "pourmovahed"
    assert r["n_points"] == 1763
    assert set(r["coefficients"]) == {"C_s", "C_st", "C_v", "C_f", "C_h"}
    assert all(v >= 0 for v in r["coefficients"].values())
    assert 0 < r["rmse"]["eta_total"] < 0.078
    t = hmtkit.load_steady_problem(str(problems / "output_coupled_speed_sweep.toml")).transmission
    t.motor_loss = r["loss_model"]
    assert t.motor_loss.to_dict()["C_s"] == pytest.approx(r["coefficients"]["C_s"])
    out = hmtkit.steady_forward(t, 2000 * hmtkit.RPM, 0.6, 1.0, "output_torque", 600.0)
    assert hmtkit.solved(out)[0]


def test_design_batch_equals_single_evaluations(problems):
    d = hmtkit.load_design_problem(str(problems / "tractor_output_coupled_design.toml"))
    assert d.kind == "duty"
    v = d.variables
    rng = np.random.default_rng(7)
    lo = np.array([x["lower"] for x in v])
    hi = np.array([x["upper"] for x in v])
    X = lo + (hi - lo) * rng.random((6, len(v)))
    batch = d.evaluate_batch(X, threads=2)
    # The batch solves the designs in SIMD lanes: equal to round-off, and bit for bit on any
    # thread count.
    assert all(np.array_equal(batch[k], d.evaluate_batch(X, threads=1)[k], equal_nan=True) for k in batch)
    for i in range(X.shape[0]):
        e = d.evaluate(list(X[i]))
        if e["solved"]:
            assert batch["objective"][i] == pytest.approx(e["objective"], rel=1e-12)
            assert bool(batch["feasible"][i]) == e["feasible"]
            for name, value in e["constraints"].items():
                assert batch[name][i] == pytest.approx(value, rel=1e-12, abs=1e-12, nan_ok=True)
        else:
            assert np.isnan(batch["objective"][i])


def test_design_gradient_matches_differences(problems):
    d = hmtkit.load_design_problem(str(problems / "tractor_output_coupled_design.toml"))
    x = np.array([x["start"] for x in d.variables])
    e = d.evaluate(list(x), gradient=True)
    assert e["solved"]
    g = e["gradient"]
    for i in range(x.size):
        h = 1e-6 * max(1.0, abs(x[i]))
        xp, xm = x.copy(), x.copy()
        xp[i] += h
        xm[i] -= h
        fd = (d.evaluate(list(xp))["objective"] - d.evaluate(list(xm))["objective"]) / (2 * h)
        assert g[i] == pytest.approx(fd, rel=1e-4, abs=1e-6 * max(1.0, abs(e["objective"])))


def test_optimise_reports_the_exact_model_optimum(problems):
    d = hmtkit.load_design_problem(str(problems / "thesis_output_coupled_design.toml"))
    start = d.evaluate([x["start"] for x in d.variables])
    r = d.optimise()
    assert r["status"] == "success"
    assert r["feasible"]
    assert r["objective"] == d.evaluate(r["x"])["objective"]
    if start["feasible"]:
        assert r["objective"] <= start["objective"] + 1e-9


def test_fit_errors(maps, tmp_path):
    with pytest.raises(ValueError, match="unit"):
        hmtkit.fit_map(str(maps / "a6vm28_4q_map.csv"), "pourmovahed", 28.1, unit="turbine")
    with pytest.raises(ValueError):
        hmtkit.fit_map(str(maps / "a6vm28_4q_map.csv"), "no_such_model", 28.1)
    bad = tmp_path / "map.csv"
    bad.write_text("speed_rpm,dp_bar\n1,2\n")
    with pytest.raises(hmtkit.MapError, match="map.csv"):
        hmtkit.fit_map(str(bad), "pourmovahed", 28.1)


def test_design_errors(problems, tmp_path):
    d = hmtkit.load_design_problem(str(problems / "tractor_output_coupled_design.toml"))
    with pytest.raises(ValueError, match="free variables"):
        d.evaluate([1.0])
    with pytest.raises(ValueError, match="designs"):
        d.evaluate_batch(np.ones((2, 99)))
    with pytest.raises(hmtkit.ProblemError):
        hmtkit.load_design_problem(str(tmp_path / "none.toml"))

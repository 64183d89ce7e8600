"""benchmarks/pfhub_bm1.py: the PFHub benchmark 1a through CahnHilliardModel with the
benchmark's free energy passed in."""
import csv
import importlib.util
import json
import os

import numpy as np
import pytest

HERE = os.path.dirname(__file__)
SCRIPT = os.path.join(HERE, "..", "benchmarks", "pfhub_bm1.py")


def _bm():
    spec = importlib.util.spec_from_file_location("pfhub_bm1", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_benchmark_free_energy_and_its_derivatives():
    bm = _bm()
    c = np.linspace(0.1, 0.9, 17)
    f, df, d2f = bm.free_energy(c)
    np.testing.assert_allclose(f, 5 * (c - 0.3) ** 2 * (0.7 - c) ** 2)
    h = 1e-6
    np.testing.assert_allclose(df, (bm.free_energy(c + h)[0] - bm.free_energy(c - h)[0]) / (2 * h), atol=1e-7)
    np.testing.assert_allclose(d2f, (bm.free_energy(c + h)[1] - bm.free_energy(c - h)[1]) / (2 * h), atol=1e-6)


def test_the_initial_free_energy_is_the_benchmarks():
    """F(0) on the benchmark's 200^2 grid: the quadrature value 319.043 (fine grid, exact
    gradients; the uploads report 319.03-319.10) plus what the faces across the periodic seam
    add: the initial condition is not periodic on [0, 200], so the seam carries a jump
    (kappa/2 sum (Dc)^2 over those faces, 0.114)."""
    from cavities import domains, models
    from cavities.parameters import Parameters
    bm = _bm()
    d = domains.Periodic2D((200, 200), length=200.0)
    x, y = np.asarray(d.mesh.cellCenters)
    m = models.CahnHilliardModel(d, Parameters(), {}, bm.initial_condition(x, y), bm.free_energy,
                                 lambda c: (np.full_like(c, 5.0), np.zeros_like(c)), 2.0)
    c = bm.initial_condition(x, y).reshape(200, 200)  # FiPy's order: x fastest
    seam = np.sum((c[:, 0] - c[:, -1]) ** 2) + np.sum((c[0, :] - c[-1, :]) ** 2)  # kappa/2 = 1, dx = 1
    assert seam == pytest.approx(0.114, abs=1e-3)
    assert m.energy() - seam == pytest.approx(319.043, abs=2e-3)


def test_a_short_benchmark_run_writes_its_energy_and_conserves_c(tmp_path, capsys):
    bm = _bm()
    bm.main(["--cells", "32", "--t-end", "20", "--out", str(tmp_path)])
    rows = list(csv.DictReader(open(tmp_path / "free_energy.csv")))
    t, F = np.array([[float(r["t"]), float(r["F"])] for r in rows]).T
    assert t[0] == 0 and t[-1] == pytest.approx(20) and np.all(np.diff(t) > 0)
    # the steps land on the report times: F there is a computed state, not an interpolation
    assert {1.0, 10.0} <= set(t.tolist())
    assert json.load(open(tmp_path / "summary.json"))["F"]["10"] == pytest.approx(F[t == 10.0][0], rel=1e-11)
    assert np.all(np.diff(F) <= 1e-9 * F[0]) and F[-1] < 0.9 * F[0]       # separating, never rising
    s = json.load(open(tmp_path / "summary.json"))
    assert s["mean_c_end"] == pytest.approx(s["mean_c_start"], rel=1e-12)
    assert os.path.getsize(tmp_path / "free_energy.png") > 5_000
    assert "| 10 |" in capsys.readouterr().out


def test_the_published_curves_are_there_and_our_committed_run_sits_among_them():
    """The published codes' F(t) drawn beside ours (benchmarks/results/pfhub1a/published/, each
    a complete 1a run to t >= 10^4, sources in its README): all seven read, each decreasing from
    about F(0) = 319; and our committed run's F at t = 1 and 100 lies within their spread at the
    published sample nearest that time (at t = 1 the uploads agree to 0.04 units: 318.82-318.86)."""
    bm = _bm()
    curves = bm.published()
    assert len(curves) == 7
    ours = json.load(open(os.path.join(os.path.dirname(bm.__file__), "results", "pfhub1a", "summary.json")))["F"]
    for t_report in (1.0, 100.0):
        near = []
        for t, F in curves.values():
            assert t[0] <= 1.0 and t[-1] >= 9.9e3 and F[0] < 319.2 and F[-1] < 45.0
            assert np.all(np.diff(F) <= 1e-6 * F[0])
            k = np.argmin(np.abs(np.log(t / t_report)))
            if abs(np.log(t[k] / t_report)) < 0.05:   # a sample within 5 % of the report time
                near.append(F[k])
        assert len(near) >= 5
        assert min(near) <= ours[f"{t_report:g}"] <= max(near)

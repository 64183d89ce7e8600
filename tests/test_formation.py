"""The formation scene (full model (2.36)-(2.45), §3.1) against the linear stability
analysis, conservation and admissibility."""
import json
import os

import numpy as np
import pytest

from cavities import domains, models, scenes
from cavities.analysis import stability
from cavities.parameters import ParameterError, preset
from cavities.results import Result
from cavities.stepper import Stepper, StepperOptions


def _mode_growth(p, n, cells, dt, steps, eps=1e-7):
    """Grow the unstable eigenvector of mode n (k = 2 pi n) of A(k) for ``steps`` backward
    Euler steps of size dt; return (observed s, LSA s on this grid, continuum s)."""
    k = 2 * np.pi * n
    dx = 1.0 / cells
    A = stability.linear_operator(k, p, dx=dx)
    w, v = np.linalg.eig(A)
    j = int(np.argmax(w.real))
    vec = np.real(v[:, j] / v[np.argmax(np.abs(v[:, j])), j])
    domain = domains.Periodic1D(cells)
    phi_g0, phi0p = stability.base_state(p)
    wave = eps * np.cos(k * domain.x)
    model = models.ThreePhaseModel(domain, p, {}, phi_g0 + vec[0] * wave, phi0p + vec[1] * wave)
    stepper = Stepper(model, StepperOptions(dt0=dt, dt_max=dt, grow=1.0, tol=1e-12))

    def amplitude():
        return abs(np.sum((np.asarray(model.phi_g.value) - phi_g0) * np.exp(-1j * k * domain.x)))

    a0 = amplitude()
    for _ in range(steps):
        stepper.step()
    G = amplitude() / a0
    s_obs = (1.0 - G ** (-1.0 / steps)) / dt  # backward Euler: G = (1 - s dt)^-steps
    s_cont = stability.dispersion(k, p)[0].real
    return s_obs, w[j].real, float(s_cont)


@pytest.mark.parametrize("n", [4, 10, 20])
def test_single_mode_grows_at_the_lsa_rate(n):
    """Mode n = 4, 10 (~k*) grow and n = 20 (k = 126 > k_c = 94) decays, at the rate of the
    dispersion relation (3.5) evaluated with the grid's difference symbols; a nonlinearity
    or a mistranscribed coefficient in either would show far above the 1e-5 tolerance."""
    p, _ = preset("fig3_1")
    cells = 64
    s_grid = stability.linear_operator(2 * np.pi * n, p, dx=1.0 / cells)
    s_max = np.max(np.linalg.eigvals(s_grid).real)
    dt = 0.05 / abs(s_max)
    s_obs, s_lsa, s_cont = _mode_growth(p, n, cells, dt, steps=20)
    assert np.sign(s_obs) == np.sign(s_cont) == (1 if n < 15 else -1)
    assert s_obs == pytest.approx(s_lsa, rel=1e-5)  # measured ~1e-8: eps = 1e-7 keeps it linear


@pytest.fixture(scope="module")
def quick_fig3_1(tmp_path_factory):
    from cavities import figures
    out = tmp_path_factory.mktemp("fig3_1")
    figures.make("fig3_1", str(out), quick=True, progress=False)
    summary = json.load(open(os.path.join(out, "quick", "fig3_1.json")))
    result = Result.load(os.path.join(out, "quick", "data", "fig3_1", "formation"))
    return summary, result


def test_formation_conserves_and_stays_admissible_and_separates(quick_fig3_1):
    """Through the nonlinear stage: gas and solid conserved to round-off, the three
    fractions within (0, 1), and open (solid-free) cavities in a compressed packing."""
    summary, r = quick_fig3_1
    gas = [t["gas"] for t in r.meta["totals"]]
    solid = [t["solid"] for t in r.meta["totals"]]
    assert np.ptp(gas) < 1e-12 and np.ptp(solid) < 1e-12
    for i in range(len(r.t)):
        phi_g, phi = r["phi_g"][i], r["phi"][i]
        for f in (phi_g, phi - phi_g, 1 - phi):
            assert f.min() > 0 and f.max() < 1
        assert r["d"][i].min() >= 0 and r["d"][i].max() <= 1
    last = summary["snapshots"][-1]
    assert summary["snapshots"][0]["state"] == "uniform" and last["state"] == "cavities"
    assert last["max_phi_g"] > 0.95 and last["min_phi_s"] < 0.01
    assert last["packing_phi_s"] > 0.6 and last["packing_phi_s_spread"] < 0.05


def test_quick_fig3_1_matches_reference(quick_fig3_1):
    """Regression against tests/reference/fig3_1_quick.json.  The run is deterministic
    (seeded noise, LU); the instability amplifies round-off differences only in proportion,
    so a different BLAS keeps counts and moves sizes and fractions by far less than the
    1e-2 allowed (a cavity is 2-3 cells, 0.04-0.06, wide here)."""
    summary, _ = quick_fig3_1
    ref = json.load(open(os.path.join(os.path.dirname(__file__), "reference", "fig3_1_quick.json")))
    for got, want in zip(summary["snapshots"], ref["snapshots"]):
        assert got["t"] == pytest.approx(want["t"])
        assert got["state"] == want["state"] and got["count"] == want["count"]
        np.testing.assert_allclose(sorted(got["sizes"]), sorted(want["sizes"]), atol=1e-2)
        assert got["max_phi_g"] == pytest.approx(want["max_phi_g"], abs=1e-2)
        if want["state"] == "cavities":
            assert got["packing_phi_s"] == pytest.approx(want["packing_phi_s"], abs=1e-2)


def test_noise_is_periodic_zero_mean_and_mesh_independent():
    """nu of (3.1): a function of x alone (the 100-cell mesh's centres are every third centre of
    the 300-cell mesh, and nu agrees there), periodic with the domain's length, zero mean on any
    uniform mesh, max |nu| at most the amplitude, and another seed another noise."""
    for length in (1.0, 0.25):
        x1 = (np.arange(100) + 0.5) / 100 * length
        x3 = (np.arange(300) + 0.5) / 300 * length
        a = scenes.formation_noise(x1, length, 1e-3, 50, seed=3)
        b = scenes.formation_noise(x3, length, 1e-3, 50, seed=3)
        np.testing.assert_allclose(b[1::3], a, rtol=0, atol=1e-17)           # mesh independent
        np.testing.assert_allclose(scenes.formation_noise(x1 + length, length, 1e-3, 50, seed=3), a,
                                   rtol=0, atol=1e-16)                       # periodic
        np.testing.assert_allclose(scenes.formation_noise(x1 + 0.3 * length, length, 1e-3, 50, seed=3),
                                   scenes.formation_noise(x1 + 1.3 * length, length, 1e-3, 50, seed=3),
                                   rtol=0, atol=1e-16)
        assert abs(a.mean()) < 1e-17 and abs(b.mean()) < 1e-17 and np.std(a) > 1e-4
        assert np.abs(b).max() <= 1e-3 * (1 + 1e-12) and np.abs(b).max() > 0.9e-3
        assert not np.allclose(a, scenes.formation_noise(x1, length, 1e-3, 50, seed=4))


def test_formation_rejects_bad_input_before_work():
    with pytest.raises(ParameterError, match="amplitude"):
        scenes.setup("formation", set_values={"amplitude": 0.9})
    with pytest.raises(ParameterError, match="amplitude"):
        p, o = scenes.setup("formation", set_values={"amplitude": 0.3})[1:3]
        scenes.get("formation").build(scenes.get("formation"), domains.Periodic1D(16), p, o)
    with pytest.raises(ParameterError, match="modes"):
        scenes.setup("formation", set_values={"modes": 0})


def _notes():  # numbers for the notes: python -c "import tests.test_formation as t; t._notes()"
    p, _ = preset("fig3_1")
    for n in (4, 10, 20):
        s_grid = np.max(np.linalg.eigvals(stability.linear_operator(2 * np.pi * n, p, dx=1 / 64)).real)
        print(n, _mode_growth(p, n, 64, 0.05 / abs(s_grid), 20))


@pytest.mark.parametrize("scene", ["formation", "liquid-solid", "gas-liquid", "rigid-imbibition", "collapse"])
def test_sparse_assembly_gives_identical_sweeps(scene):
    """terms.couple(sparse=True) skips only zero blocks and builds the cell terms from numpy
    values: the sweeps are FiPy's own to round-off (the cell terms' sums run in another order)."""
    from cavities.solvers import default_solver
    states = []
    for sparse in (False, True):
        sc, p, o, cells, _, _ = scenes.setup(scene, cells=40)
        model = sc.build(sc, sc.domain(cells, o), p, dict(o, sparse_assembly=sparse))
        model.update_old()
        for _ in range(3):
            model.sweep(1e-7, default_solver())
        states.append(model.get_state())
    for k in states[0]:
        np.testing.assert_allclose(states[1][k], states[0][k], rtol=1e-12, atol=1e-13)


def test_runs_are_reproducible_across_processes():
    """The coupled block order is fixed (terms.couple), so two processes give the same bits."""
    import subprocess
    import sys
    code = ("import hashlib, numpy as np; from cavities import scenes, stepper;"
            "sc, p, o, n, _, _ = scenes.setup('formation', cells=32, set_values={'amplitude': 1e-3});"
            "m = sc.build(sc, sc.domain(n, o), p, o); m.update_old();"
            "[m.sweep(1e-5, stepper.default_solver()) for _ in range(3)]; s = m.get_state();"
            "print(hashlib.md5(b''.join(np.ascontiguousarray(s[k]).tobytes() for k in sorted(s))).hexdigest())")
    root = os.path.join(os.path.dirname(__file__), "..")
    digests = {subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=root,
                              env=dict(os.environ, PYTHONHASHSEED=str(seed))).stdout for seed in (1, 2, 3)}
    assert len(digests) == 1 and len(digests.pop()) == 33

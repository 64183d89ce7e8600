"""Rigid two-phase flow with the pressure solved (issue 17; docs/model-2d.md): the scenes
``rigid-flow`` (inflow at x = 0, outlet at x = L, 1D or a 2D strip) and ``injection`` (a
source at the centre, outlet at p = 0 all round), both :class:`models.DarcyTwoPhaseModel`."""
import numpy as np
import pytest

from cavities import domains, models, physics, runner, scenes
from figure_regression import compare_nested
from cavities.parameters import ParameterError
from cavities.stepper import Stepper
from cavities.trackers import Energy


def test_at_Mr_1_the_pressure_form_is_the_printed_rigid_model():
    """At M_r = 1 the fractional flow is S and the gas flux S q - phi S(1-S) grad(mu_g - mu_l)
    exactly, so the pressure form (three unknowns) gives the printed (2.54)-(2.56) (two
    unknowns, flux imposed) on Fig 2.6's imbibition, to the sweep tolerance."""
    kw = dict(cells=100, t_end=0.1, times=(0.0, 0.05, 0.1), progress=False)
    printed = runner.run("rigid-imbibition", set_values={"Mr": 1.0, "Gamma_prime": 4e-4}, **kw)
    solved = runner.run("rigid-flow", set_values={"Mr": 1.0, "S_init": 1 - 1e-4, "Gamma_prime": 4e-4}, **kw)
    assert np.ptp(printed["S_g"][-1]) > 0.9                              # a front has entered
    np.testing.assert_allclose(solved["S_g"], printed["S_g"], rtol=0, atol=1e-6)


def test_at_Mr_2_the_pressure_form_differs_from_the_printed_one():
    """Errata 4a: the printed fluxes drop -phi (M_r - 1) S(1-S) dp/dx; at Fig 2.6's M_r = 2 the
    two models move the front differently (a difference far above the solver tolerance)."""
    kw = dict(cells=100, t_end=0.1, times=(0.0, 0.1), progress=False)
    printed = runner.run("rigid-imbibition", set_values={"Gamma_prime": 4e-4}, **kw)
    solved = runner.run("rigid-flow", set_values={"S_init": 1 - 1e-4, "Gamma_prime": 4e-4}, **kw)
    assert np.abs(solved["S_g"][-1] - printed["S_g"][-1]).max() > 0.05


def test_a_y_invariant_2d_rigid_flow_run_is_the_1d_run():
    """Drainage at M_r = 3 on a 64 x 3 strip (closed top and bottom) against 64 cells: the same
    steps and saturations to round-off; the strip's outflow is the 1D outflow times its width."""
    values = {"Mr": 3.0, "inject": "gas", "Q0": 0.5, "Gamma_prime": 1e-3}
    kw = dict(t_end=0.05, times=(0.0, 0.025, 0.05), progress=False, set_values=values)
    one = runner.run("rigid-flow", cells=64, **kw)
    two = runner.run("rigid-flow", cells=(64, 3), **kw)
    assert two.meta["stats"]["steps"] == one.meta["stats"]["steps"]
    assert np.ptp(one["S_g"][-1]) > 0.5
    S2 = two["S_g"].reshape(len(two.t), 3, 64)
    for k in range(3):
        np.testing.assert_allclose(S2[:, k, :], one["S_g"], rtol=0, atol=1e-10)
    b1, b2 = one.meta["stop_info"], two.meta["stop_info"]
    assert b2["out"] == pytest.approx(b1["out"] * 3 / 64, rel=1e-9)  # the strip is 3/64 wide


@pytest.mark.parametrize("cells", [64, (24, 24)])
def test_the_injected_volume_is_rate_times_time(cells):
    """Gas in the medium + gas through the outlet = rate x time, 0.02 (to 2e-5 relative asked;
    measured 9.2e-6 in 1D, 2.7e-8 on 24^2 (2026-12-23): the outlet's mobility is the last sweep's,
    so the sweep tolerance 1e-6)."""
    r = runner.run("injection", cells=cells, t_end=0.02, times=(0.0, 0.02), progress=False,
                   set_values={"Gamma_prime": 1e-3, "rate": 1.0})
    b = r.meta["stop_info"]
    assert r.meta["t_reached"] == pytest.approx(0.02)
    assert b["gas"] - b["gas_start"] + b["out"] == pytest.approx(1.0 * 0.02, rel=2e-5)
    assert b["out"] >= 0
    assert b["gas"] - b["gas_start"] > 0.9 * b["injected"]          # most of it is still inside


def test_the_outlet_passes_what_the_sources_inject():
    scene, p, o, cells, _, _ = scenes.setup("injection", cells=(20, 20), set_values={"Gamma_prime": 1e-3})
    model = scene.build(scene, scene.domain(cells, o), p, o)
    stepper = Stepper(model, scene.stepper_options(o))
    stepper.run(0.01)
    gas_in, total_in = model.injection()
    gas_out, total_out = model.outflow()
    assert total_out == pytest.approx(total_in, rel=1e-6)
    assert 0 < gas_out < 0.05 * gas_in                                  # only the dissolved gas leaves


def test_in_a_closed_medium_the_energy_never_rises_and_gas_is_conserved():
    """No sources, no outlet (every wall closed), M_r = 5: from a mixed state the fluids
    separate; the discrete energy falls at every step and the gas total stays fixed."""
    p, o = scenes.setup("injection", cells=(24, 24))[1:3]
    p = p.replace(Mr=5.0)
    domain = domains.Bounded2D((24, 24))
    rng = np.random.default_rng(1)
    S0 = 0.4 + 0.05 * rng.standard_normal(domain.ncells)
    model = models.DarcyTwoPhaseModel(domain, p, dict(o, Gamma_prime=1e-3), S0, 5.0)
    energy = Energy()
    stepper = Stepper(model, scenes.get("injection").stepper_options(o))
    gas0 = model.totals()["gas"]
    stepper.run(0.02, [energy])
    E = np.array(energy.energy)
    assert E[-1] < E[0] - 0.05 and np.all(np.diff(E) <= 1e-14 * abs(E).max())
    assert model.totals()["gas"] == pytest.approx(gas0, rel=1e-12)
    assert model.dissipation() >= 0 and model.boundary_power() == 0.0


def test_energy_balance_of_an_injection_run():
    """dF/dt = -dissipation + the work of the source and the outlet (boundary_power): summed
    over the steps (trapezoid in time), the energy change matches to the time error."""
    r = runner.run("injection", cells=100, t_end=0.02, times=(0.0, 0.02), progress=False,
                   set_values={"dt_max": 2e-4, "Gamma_prime": 1e-3})
    s = r.series
    t, E, D, P = s["energy_t"], s["energy"], s["energy_dissipation"], s["energy_power"]
    rate = -D + P
    predicted = np.sum(0.5 * (rate[1:] + rate[:-1]) * np.diff(t))
    assert E[-1] - E[0] == pytest.approx(predicted, rel=0.02)
    assert np.all(D >= 0)


def test_a_homogeneous_injection_front_is_a_circle_of_the_mass_balance_radius():
    """In a homogeneous medium the gas fills a disk at the gas-rich binodal: the S = 1/2 front is
    round (its radius varies by under a cell around the centre) and its mean radius is the
    mass-balance radius sqrt(V/(pi phi (S_b - S_0))) of the injected volume V: the S = 1/2
    contour lies 2.8e-3 inside it on 40^2 and on 64^2 cells (grid-independent: the diffuse
    profile's offset, 0.07 of the interface width sqrt(Gamma') = 0.04; 2026-12-23), asserted
    between 0 and 0.15 sqrt(Gamma') inside."""
    from cavities.analysis.fronts import radial_front
    gamma = 1.6e-3
    r = runner.run("injection", cells=(40, 40), t_end=0.05, times=(0.0, 0.05), progress=False,
                   set_values={"Gamma_prime": gamma})
    lo, hi = physics.symmetric_binodal(5.0)
    b = r.meta["stop_info"]
    front = radial_front(r.x, r["S_g"][-1], r.meta["domain"]["length"], r.meta["domain"]["width"])
    expected = np.sqrt((b["gas"] - b["gas_start"]) / (np.pi * 0.5 * (hi - lo)))
    assert 0 < expected - front["mean"] < 0.15 * np.sqrt(gamma)
    assert front["std"] < 0.5 / 40


def test_the_chi_field_is_seeded_mesh_independent_and_checked():
    """The same seed gives the same chi'(x) at the same points on any mesh; the field has the
    asked spread; a spread that would take chi' to 2 is refused before the run, naming it."""
    pts = np.array([[0.1, 0.2], [0.5, 0.5], [0.9, 0.3]])
    a = scenes.random_field(pts, 0.05, seed=3)
    b = scenes.random_field(np.vstack([pts, [[0.7, 0.7]]]), 0.05, seed=3)[:3]
    np.testing.assert_array_equal(a, b)
    dense = scenes.random_field(np.random.default_rng(0).random((4000, 2)), 0.05, seed=3)
    assert abs(dense.mean()) < 0.1 and dense.std() == pytest.approx(1.0, abs=0.1)
    scene, p, o, cells, _, _ = scenes.setup("injection", cells=(16, 16), set_values={"chi_spread": 2.0})
    with pytest.raises(ParameterError, match="chi_spread"):
        scene.build(scene, scene.domain(cells, o), p, o)
    with pytest.raises(ParameterError, match="chi_prime"):
        scenes.setup("injection", set_values={"chi_prime": 1.5})


def test_quick_injection_figure(tmp_path):
    """The quick fig2d_injection (32^2): a round front in the homogeneous medium, a rougher one
    in the random medium, both holding the injected gas; re-plotting gives the same numbers."""
    import json
    import os
    from cavities import figures
    png = figures.make("fig2d_injection", str(tmp_path), quick=True, progress=False)
    assert os.path.getsize(png) > 10_000
    s = json.load(open(os.path.join(tmp_path, "quick", "fig2d_injection.json")))
    h, rough = s["cases"]["homogeneous"], s["cases"]["spread=0.6,correlation=0.12"]
    assert h["roughness"] < 0.01 and rough["roughness"] > 3 * h["roughness"]
    assert all(abs(c["volume_balance_error"]) < 1e-6 for c in s["cases"].values())
    figures.replot("fig2d_injection", os.path.join(tmp_path, "quick"), quick=True)
    assert json.load(open(os.path.join(tmp_path, "quick", "fig2d_injection.json"))) == s


def test_the_committed_injection_figure():
    """figures/fig2d_injection.json, re-plotted from its committed runs: the homogeneous front
    is round (roughness < 1e-3) at the mass-balance radius; at every correlation length the
    front is rougher at the larger chi' spread; every run holds its gas to 1e-6."""
    import json
    import os
    import shutil
    import tempfile
    from cavities import figures
    repo = os.path.join(os.path.dirname(__file__), "..")
    s = json.load(open(os.path.join(repo, "figures", "fig2d_injection.json")))
    c = s["cases"]
    assert c["homogeneous"]["roughness"] < 1e-3
    lo, hi = physics.symmetric_binodal(5.0)
    assert c["homogeneous"]["mean_radius"] == pytest.approx(np.sqrt(s["t_compared"] / (np.pi * 0.5 * (hi - lo))),
                                                            abs=np.sqrt(1e-3))
    for ell in (0.03, 0.06, 0.12):
        assert c[f"spread=0.6,correlation={ell:g}"]["roughness"] > 1.5 * c[f"spread=0.3,correlation={ell:g}"]["roughness"]
    assert all(abs(v["volume_balance_error"]) < 1e-6 for v in c.values())
    with tempfile.TemporaryDirectory() as tmp:
        shutil.copytree(os.path.join(repo, "figures", "data", "fig2d_injection"),
                        os.path.join(tmp, "data", "fig2d_injection"))
        figures.replot("fig2d_injection", tmp)
        compare_nested(json.load(open(os.path.join(tmp, "fig2d_injection.json"))), s, rel=1e-12)  # (last bits: BLAS)

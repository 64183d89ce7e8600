"""The FiPy models against theory: binodals, Appendix B, mass balance, conservation,
Newton convergence, and the model holding only the variables its scene needs."""
import numpy as np
import pytest

from cavities import models, physics, runner, scenes
from cavities.analysis.diagnostics import front_position
from cavities.analysis.sharp_interface import rms_against_sharp
from cavities.figures.chapter2 import fig2_5_case
from cavities.stepper import Stepper
from cavities.solvers import default_solver


def _model(scene, cells, **set_values):
    sc, p, o, cells, t_end, times = scenes.setup(scene, cells=cells, set_values=set_values)
    return sc.build(sc, sc.domain(cells, o), p, o), sc, o


def test_each_scene_holds_only_its_variables():
    assert set(_model("gas-liquid", 32)[0].variables) == {"phi_g", "mu_x"}
    assert set(_model("liquid-solid", 32)[0].variables) == {"phi", "mu_p", "d"}
    assert set(_model("rigid-imbibition", 32)[0].variables) == {"S_g", "mu"}


def test_every_scene_model_fulfils_the_written_contract():
    """The stepper calls only cavities.contract.SteppedModel's methods, the trackers and the
    runner RecordedModel's: every scene's model has them all (the stepper used to probe with
    hasattr/getattr)."""
    from cavities.contract import RecordedModel
    for name in scenes.SCENES:
        model = _model(name, {"injection": (8, 8), "soft-injection": (8, 16)}.get(name, 16))[0]
        assert isinstance(model, RecordedModel), name
        missing = [m for m in dir(RecordedModel) if not m.startswith("_") and not hasattr(model, m)]
        assert not missing, (name, missing)


def test_sweeps_converge_quadratically_in_the_spinodal():
    """Newton-linearised potentials, mobility and capillary terms: the update norm
    falls faster than linearly (ratio of successive updates itself shrinking)."""
    m, sc, o = _model("gas-liquid", 200)
    solver = default_solver()
    dt = 1e-6
    for _ in range(30):  # let interfaces start to form
        m.update_old()
        for _ in range(4):
            m.sweep(dt, solver)
    m.update_old()
    prev, updates = m.evolved_values()["phi_g"], []
    for _ in range(4):
        m.sweep(dt, solver)
        new = m.evolved_values()["phi_g"]
        updates.append(np.abs(new - prev).max())
        prev = new
    assert updates[2] < 1e-6
    assert updates[2] / updates[1] < 0.1 * updates[1] / updates[0]


def test_gas_liquid_separates_to_the_binodal_and_conserves_gas():
    r = runner.run("gas-liquid", cells=400, t_end=0.01, progress=False)
    lo, hi = physics.gas_liquid_binodal(scenes.preset("fig2_4")[0])
    final = r["phi_g"][-1]
    # bulk phases of a 1D Cahn-Hilliard sit at the binodal up to exponentially small terms
    assert final.min() == pytest.approx(lo, abs=2e-3)
    assert final.max() == pytest.approx(hi, abs=2e-3)
    gas = [t["gas"] for t in r.meta["totals"]]
    assert max(abs(g - gas[0]) for g in gas) < 1e-12


@pytest.fixture(scope="module")
def through_flow():
    """The quick Fig 2.5 cases (shared with the figure's regression test)."""
    cases = {G: fig2_5_case(G, quick=True) for G in (1e-3, 3e-4)}
    return {G: runner.run(c.scene, set_values=c.set_values, cells=c.cells, t_end=c.t_end, progress=False)
            for G, c in cases.items()}


def test_through_flow_approaches_appendix_B_as_Gamma2_decreases(through_flow):
    e_coarse, sharp = rms_against_sharp(through_flow[1e-3])
    e_fine, _ = rms_against_sharp(through_flow[3e-4])
    assert e_fine < 0.9 * e_coarse
    assert e_fine < 0.05
    # away from the interface the packing matches the sharp solution closely
    r = through_flow[3e-4]
    far = r.x > sharp.delta + 0.1
    np.testing.assert_allclose(r["phi"][-1][far], sharp.porosity(r.x[far]), atol=5e-3)


def test_through_flow_conserves_solid_and_is_undamaged_in_compression(through_flow):
    r = through_flow[3e-4]
    solid = [t["solid"] for t in r.meta["totals"]]
    assert max(abs(s - solid[0]) for s in solid) < 1e-11
    phi, d = r["phi"][-1], r["d"][-1]
    # in the compressed packing W+ = 0 and (2.38) reads d = 4 L_d J (J d')': the damage of
    # the cavity edge decays with the discrete exponential rate of that equation
    p = scenes.setup("liquid-solid", set_values={"Gamma2": 3e-4})[1]
    L_d = r.meta["parameters"]["L_d"]
    dx = r.x[1] - r.x[0]
    tail = np.where((d > 1e-7) & (d < 1e-2) & (phi < p.phi0))[0][:-1]
    assert len(tail) > 5
    J = (1 - p.phi0) / (1 - phi[tail])
    c = 4 * L_d * J**2 / dx**2
    expected = np.exp(-np.arccosh(1 + 1 / (2 * c)))
    np.testing.assert_allclose(d[tail + 1] / d[tail], expected, rtol=0.03)
    assert np.all(d[phi > 0.9] > 0.999)          # cavity: fully damaged


def test_printed_mixing_potential_prevents_the_sharp_interface_limit():
    """With Pi_l = log(phi) + 1 - phi in (2.49) no cavity opens (docs/thesis-errata.md)."""
    r = runner.run("liquid-solid", set_values={"Gamma2": 1e-4, "mixing": 1.0}, cells=200,
                   t_end=10.0, progress=False)
    e, sharp = rms_against_sharp(r)
    assert e > 0.1
    assert r["phi"][-1].max() < 0.9


def test_imbibition_front_moves_at_mass_balance_speed():
    r = runner.run("rigid-imbibition", cells=250, t_end=0.35, progress=False)
    p = scenes.preset("fig2_6")[0]
    for t, S in zip(r.t[1:], r["S_g"][1:]):
        behind, ahead = S[r.x < 0.5 * front_position(r.x, S)].mean(), S[-1]
        predicted = p.Q0 * t / (p.phi0 * (ahead - behind))
        assert front_position(r.x, S) == pytest.approx(predicted, rel=0.03)


def test_imbibition_gas_balance_to_round_off():
    """Total gas changes only by the advective outflow phi (Q0/phi) S_N dt at the right."""
    from cavities.trackers import Tracker
    m, sc, o = _model("rigid-imbibition", 100)
    p = m.params

    class Outflow(Tracker):
        total = 0.0

        def after_step(self, stepper, info):
            self.total += info.dt * p.Q0 * float(m.S.value[-1])

    gas0 = m.totals()["gas"]
    out = Outflow()
    Stepper(m, sc.stepper_options(o)).run(0.05, [out])
    assert gas0 - m.totals()["gas"] == pytest.approx(out.total, abs=1e-12)


def test_gas_liquid_model_runs_unchanged_on_a_2d_mesh():
    """Terms are FiPy operators only, so a 2D periodic mesh needs no model change."""
    from cavities.domains import Periodic2D
    from cavities.models import GasLiquidModel
    from cavities.stepper import StepperOptions
    p = scenes.preset("fig2_4")[0].replace(Gamma=2e-3)
    dom = Periodic2D(24)
    rng = np.random.default_rng(1)
    m = GasLiquidModel(dom, p, {}, 0.55 + 0.01 * (2 * rng.random(dom.ncells) - 1))
    gas0 = m.totals()["gas"]
    st = Stepper(m, StepperOptions(dt0=1e-7, dt_max=1e-5))
    st.run(2e-4)
    assert m.totals()["gas"] == pytest.approx(gas0, abs=1e-12)
    assert np.ptp(m.phi_g.value) > 0.02  # the 2D spinodal instability grows
    assert st.stats.steps > 0 and np.mean(st.stats.sweep_history) < 5


@pytest.mark.parametrize("kind", ["three-phase", "liquid-solid"])
def test_a_model_with_1d_mechanics_refuses_a_2d_mesh(kind):
    """sigma'_xx(J), the K_xx force balance and d_XX are 1D closures: on a 2D mesh the model
    stops before it is built, naming why, instead of computing something wrong."""
    from cavities.domains import Periodic2D
    from cavities.parameters import ParameterError
    dom = Periodic2D(8)
    _, p, o, *_ = scenes.setup("formation" if kind == "three-phase" else "liquid-solid", cells=8)
    phi = np.full(dom.ncells, 0.5)
    with pytest.raises(ParameterError, match="on a 2D mesh: its mechanics .* are 1D only"):
        if kind == "three-phase":
            models.ThreePhaseModel(dom, p, o, 0.3 * phi, phi)
        else:
            models.LiquidSolidModel(dom, p, o, phi)


def test_the_mechanics_is_a_part_the_models_take():
    """ThreePhaseModel and LiquidSolidModel use the mechanics they are given (default the
    uniaxial one) for the stress they report and for the mesh check."""
    from cavities.domains import Bounded1D, Periodic2D
    from cavities.parameters import ParameterError

    class Marked(models.UniaxialMechanics):
        name, dims = "marked", (1, 3)

        def stress(self, phi, d, params):
            return np.full_like(phi, 7.0)

    _, p, o, *_ = scenes.setup("liquid-solid", cells=16)
    m = models.LiquidSolidModel(Bounded1D(16), p, o, np.full(16, p.phi0), mechanics=Marked())
    assert m.mechanics.name == "marked" and np.all(m.fields()["sigma"] == 7.0)
    assert models.LiquidSolidModel(Bounded1D(16), p, o, np.full(16, p.phi0)).mechanics.name == "uniaxial"
    with pytest.raises(ParameterError, match="on a 2D mesh"):
        models.LiquidSolidModel(Periodic2D(8), p, o, np.full(64, p.phi0), mechanics=Marked())

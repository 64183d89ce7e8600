"""The energy law: every model is the gradient flow of its discrete free energy.

* the potentials the FiPy equations solve for are the derivatives of ``Model.energy()``
  (finite differences of the discrete energy, cell by cell);
* the energy recorded after every accepted step (``result.npz``: ``energy_t``, ``energy``)
  never rises beyond round-off, through the nonlinear stage of each scene;
* where fluxes cross the boundary (the through-flow of Figs 2.5 and 2.6, the Chapter 4
  piston) the energy is not a Lyapunov function; its balance dF/dt = -dissipation + boundary
  power (``Model.dissipation``, ``Model.boundary_power``, derived in docs/numerics.md) holds
  instead, and in a closed domain the energy falls by exactly what the fluxes dissipate;
* the Fig 3.1 cavities drain their solid (the old discretisation of the Korteweg stress held
  solid fractions of 0.02-0.04 in them in a spurious steady state, docs/numerics.md).
"""
import numpy as np
import pytest

from cavities import domains, models, runner, scenes
from cavities.parameters import preset
from cavities.stepper import Stepper, StepperOptions
from cavities.trackers import Energy
from cavities.solvers import default_solver


def _smooth(x, base, amp, k=2):
    return base + amp * np.sin(2 * np.pi * k * x) + 0.3 * amp * np.cos(2 * np.pi * (k + 3) * x + 0.4)


def _formation_model(n=40, mapped=False):
    scene, p, o, *_ = scenes.setup("formation", "fig3_1", {"Gamma": 3e-3}, n)
    dom = domains.Periodic1D(n) if not mapped else None
    x = dom.x
    phi = _smooth(x, 0.46, 0.08)                  # tension (J > 1) where phi > 0.5: damaged cells
    phi_g = phi * _smooth(x, 0.5, 0.2, k=3)
    m = models.ThreePhaseModel(dom, p.replace(L_d=1e-4), o, phi_g, phi)
    m.d.setValue(np.clip(_smooth(x, 0.4, 0.4, k=1), 0, 1))  # any damage: the energy is a function of it
    return m


def _fd_potentials(model, names):
    """(1/V_i) dE/du_i by central differences, for each field in ``names``."""
    h = 1e-6
    volumes = np.asarray(model.mesh.cellVolumes)
    out = {}
    for name in names:
        var = model.variables[name]
        base = np.array(var.value)
        grad = np.empty_like(base)
        for i in range(len(base)):
            E = []
            for sign in (1, -1):
                u = base.copy()
                u[i] += sign * h
                var.setValue(u)
                E.append(model.energy())
            grad[i] = (E[0] - E[1]) / (2 * h * volumes[i])
        var.setValue(base)
        out[name] = grad
    return out


@pytest.mark.parametrize("kind", ["gas-liquid", "liquid-solid", "formation", "rigid"])
def test_potentials_are_the_derivatives_of_the_discrete_energy(kind):
    """Exactly, constants included: with fluxes through the boundary a constant in a potential
    changes the energy's balance."""
    if kind == "formation":
        m = _formation_model()
        fields = {"phi_g": "mu_x", "phi": "mu_p"}
    elif kind == "gas-liquid":
        scene, p, o, *_ = scenes.setup("gas-liquid", None, {"Gamma": 2e-3}, 40)
        dom = domains.Periodic1D(40)
        m = models.GasLiquidModel(dom, p, o, _smooth(dom.x, 0.5, 0.3))
        fields = {"phi_g": "mu_x"}
    elif kind == "rigid":
        scene, p, o, *_ = scenes.setup("rigid-imbibition", None, None, 40)
        chi, gam = scenes.rigid_groups(p, o)
        dom = domains.Bounded1D(40)
        m = models.RigidModel(dom, p, o | {"chi_prime": chi, "Gamma_prime": gam}, _smooth(dom.x, 0.5, 0.3))
        fields = {"S_g": "mu"}
    else:
        scene, p, o, *_ = scenes.setup("liquid-solid", None, {"Gamma2": 2e-3}, 40)
        dom = domains.Bounded1D(40)
        m = models.LiquidSolidModel(dom, p.replace(L_d=1e-4), o | {"mixing": 1.0}, _smooth(dom.x, 0.47, 0.06))
        m.d.setValue(np.clip(_smooth(dom.x, 0.3, 0.4, k=1), 0, 1))
        fields = {"phi": "mu_p"}
    fd = _fd_potentials(m, fields)
    pot = m.potentials()
    for field, mu in fields.items():
        scale = np.max(np.abs(pot[mu]))
        assert np.max(np.abs(fd[field] - pot[mu])) < 1e-6 * scale, (field, np.max(np.abs(fd[field] - pot[mu])))


def test_the_equations_solve_for_those_potentials():
    """Sweeps at a vanishing step keep the fractions, solve the damage equation and the
    potential equations: the FiPy terms are the derivatives of the energy, not just
    potentials()."""
    m = _formation_model()
    fractions = {k: np.array(m.variables[k].value) for k in ("phi_g", "phi")}
    solver = default_solver()
    for _ in range(5):
        m.update_old()
        m.sweep(1e-14, solver)
    for k, v in fractions.items():
        assert np.allclose(np.asarray(m.variables[k].value), v, rtol=0, atol=1e-10)
    pot = m.potentials()
    for mu in ("mu_x", "mu_p"):
        assert np.allclose(np.asarray(m.variables[mu].value), pot[mu], rtol=0, atol=1e-9 * np.abs(pot[mu]).max())


def _energy_run(model, t_end, options):
    stepper = Stepper(model, options)
    energy = Energy()
    stepper.run(t_end, [energy])
    E = np.array(energy.energy)
    return E, stepper


def _assert_never_rises(E, what):
    rises = np.diff(E)
    assert len(E) > 20, what
    assert rises.max() <= 1e-12 * np.abs(E).max(), f"{what}: energy rose by {rises.max():.3g}"


def test_gas_liquid_energy_never_rises_through_spinodal_decomposition():
    r = runner.run("gas-liquid", cells=200, t_end=0.005, progress=False)
    E = r.series["energy"]
    assert len(E) == len(r.series["energy_t"]) == r.meta["stats"]["steps"] + 1
    assert E[-1] < E[0] - 0.05  # separated: the mixing energy fell
    _assert_never_rises(E, "gas-liquid")


def test_liquid_solid_energy_never_rises_without_through_flow():
    """Q0 = 0 (the scene itself needs Q0 > 0): a porosity bump relaxes, tension and damage included."""
    p, _ = preset("fig2_5")
    p = p.replace(Q0=0.0, Gamma2=1e-3, L_d=1e-4)
    dom = domains.Bounded1D(100)
    phi0 = p.phi0 + 0.1 * np.exp(-((dom.x - 0.4) / 0.1) ** 2) - 0.05 * np.exp(-((dom.x - 0.75) / 0.08) ** 2)
    m = models.LiquidSolidModel(dom, p, {"mixing": 1.0}, phi0)
    assert np.asarray(m.d.value).max() > 0.5  # damaged where stretched
    E, st = _energy_run(m, 0.05, StepperOptions(dt0=1e-6, dt_max=1e-2))
    assert E[-1] < E[0]
    _assert_never_rises(E, "liquid-solid")


def test_rigid_energy_never_rises_without_through_flow():
    p, _ = preset("fig2_6")
    p = p.replace(Q0=0.0)
    scene, _, o, *_ = scenes.setup("rigid-imbibition", None, None, 100)
    chi, gam = scenes.rigid_groups(p, o)
    dom = domains.Bounded1D(100)
    S = 0.5 + 0.3 * np.sin(6 * np.pi * dom.x)  # inside the spinodal of chi': separates
    m = models.RigidModel(dom, p, o | {"chi_prime": chi, "Gamma_prime": gam}, S)
    E, st = _energy_run(m, 0.02, StepperOptions(dt0=1e-7, dt_max=1e-3))
    assert E[-1] < E[0]
    _assert_never_rises(E, "rigid")


@pytest.fixture(scope="module")
def small_formation():
    """Fig 3.1's parameters on a quarter of the domain at the same resolution (125 cells):
    two cavities open at t ~ 0.006, run on to t = 0.1."""
    return runner.run("formation", set_values={"length": 0.25, "amplitude": 1e-6}, cells=125,
                      t_end=0.1, times=(0.0, 0.1), progress=False)


def test_formation_energy_never_rises_through_the_opening(small_formation):
    E = small_formation.series["energy"]
    t = small_formation.series["energy_t"]
    assert t[-1] == pytest.approx(0.1)
    assert E[-1] < E[0] - 0.02  # the separation releases ~0.1 per unit length
    _assert_never_rises(E, "formation")


def test_formation_cavities_drain_their_solid(small_formation):
    """Inside the cavities (phi_g > 0.95) the solid fraction falls to the level the residual
    stiffness Theta allows (~0.003), not 0.02-0.04 as with the old Korteweg discretisation."""
    phi_g, phi = small_formation["phi_g"][-1], small_formation["phi"][-1]
    inside = phi_g > 0.95
    assert inside.sum() >= 4
    assert (1 - phi[inside]).max() < 0.01
    assert phi_g.max() > 0.975


# -- the energy balance -------------------------------------------------------------------
def _balance(series, start=0):
    """(F - F_start, the trapezoidal integral of -dissipation + power from start, the
    integrals of |dissipation| and |power|) over the record from index ``start``."""
    t, F = series["energy_t"][start:], series["energy"][start:]
    D, W = series["energy_dissipation"][start:], series["energy_power"][start:]
    assert np.all(D >= 0)  # the mobility is positive semi-definite
    rate = -D + W
    integral = np.concatenate([[0.0], np.cumsum(0.5 * np.diff(t) * (rate[1:] + rate[:-1]))])
    return F - F[0], integral, np.trapezoid(D, t), np.trapezoid(np.abs(W), t)


@pytest.mark.parametrize("scene, t_end", [("liquid-solid", 0.2), ("rigid-imbibition", 0.1)])
def test_the_through_flow_balances_the_energy(scene, t_end):
    """Figs 2.5 and 2.6 at their own resolution, into the transient: the energy changes by the
    work of the imposed flow less the dissipation (measured: 0.3 % and 0.2 % of the terms at
    500 cells, 1.3 % for rigid imbibition at 100: the boundary values' O(dx))."""
    r = runner.run(scene, t_end=t_end, progress=False)
    dF, integral, dissipated, work = _balance(r.series)
    assert work > 0.3 * (work + dissipated)  # the boundary term is a large part of the balance
    assert np.max(np.abs(dF - integral)) < 0.01 * (work + dissipated)


def test_the_piston_work_balances_the_energy():
    """Chapter 4's piston (Fig 4.2's preset, 500 cells), from t = 2 (after the initial relaxation
    of the bubble's profile, when dissipation is 1e-3 of the piston's power) to t = 50: the
    energy rises by the work of the piston (measured: to 0.2 %; 4 % at 200 cells, 11 % at 100)."""
    r = runner.run("collapse", t_end=50.0, times=(0.0, 50.0), progress=False)
    t = r.series["energy_t"]
    dF, integral, dissipated, work = _balance(r.series, start=int(np.searchsorted(t, 2.0)))
    assert dF[-1] > 0.5 * work > 0  # the piston does work on the system
    assert abs(dF[-1] - integral[-1]) < 0.01 * work


def test_a_closed_run_loses_what_it_dissipates(small_formation):
    """Periodic Fig 3.1 quarter domain through the opening: F falls by the integral of the
    dissipation (measured: to 0.15 % of it)."""
    dF, integral, dissipated, work = _balance(small_formation.series)
    assert work == 0.0
    assert np.max(np.abs(dF - integral)) < 0.005 * dissipated

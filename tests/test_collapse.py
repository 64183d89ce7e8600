"""The piston-mapped domain and the collapse scene (thesis §4.1, (4.1)-(4.10)): mapping
kinematics against a transported profile, the 1/L* powers against an unmapped domain of
length L*, conservation of solid and the piston fluxes (4.5), matrix updates when the
map changes, and the pre-invasion regime of a short collapse run."""
import math

import numpy as np
import pytest
import fipy as fp

from cavities import domains, models, runner, scenes
from cavities.analysis import collapse_diagnostics as cd
from cavities.parameters import ParameterError, from_mapping, preset
from cavities.stepper import Stepper, StepperOptions
from cavities.trackers import Tracker
from cavities.solvers import default_solver
from cavities.terms import NewtonSourceTerm


# -- schedule and validation -------------------------------------------------------
def test_schedule_is_piecewise_linear_and_validated():
    s = domains.PistonSchedule.advance_hold_retract(1e-3, 0.3, hold=50.0, retract_to=0.1)
    assert s.knot_times == pytest.approx((0.0, 300.0, 350.0, 550.0))
    assert s.delta(150.0) == pytest.approx(0.15) and s.L_star(150.0) == pytest.approx(0.85)
    assert s.delta_dot(10.0) == pytest.approx(1e-3) and s.delta_dot(320.0) == 0.0
    assert s.delta_dot(400.0) == pytest.approx(-1e-3) and s.delta(1e4) == pytest.approx(0.1)
    dom = domains.PistonMapped1D(10, s)
    L, L_old, rate = dom.map_factors(100.0, 20.0)
    assert (L, L_old, rate) == pytest.approx((0.9, 0.92, 1e-3))
    # a step across the end of the advance moves the piston by exactly delta(t) - delta(t - dt)
    assert dom.map_factors(320.0, 40.0).rate == pytest.approx(0.02 / 40.0)
    np.testing.assert_allclose(dom.positions(100.0), 0.1 + 0.9 * dom.x)
    assert domains.Bounded1D(10).map_factors(5.0, 1.0) == (1.0, 1.0, 0.0)
    for bad in ([(0.0, 0.0), (0.0, 0.1)], [(1.0, 0.0)], [(0.0, 0.0), (1.0, 1.0)], [(0.0, -0.1)]):
        with pytest.raises(ParameterError, match="outside the allowed range"):
            domains.PistonSchedule(bad)
    with pytest.raises(ParameterError, match="retract_to = 0.4"):
        domains.PistonSchedule.advance_hold_retract(1e-3, 0.3, retract_to=0.4)


def test_scene_computes_t_end_and_rejects_bad_options_before_work():
    _, p, o, cells, t_end, times = scenes.setup("collapse")
    assert p.D == 0.5 and p.chi_gsl == 5.0 and o["Delta_g0"] == 0.18 and o["piston_speed"] == 1e-4
    assert cells == 500 and t_end == pytest.approx(o["delta_star"] / 1e-4) and o["delta_star"] >= 0.3
    assert 0.0 in times and times[-1] == t_end and 445.0 in times  # a Fig 4.2 snapshot
    _, _, _, _, t_end, _ = scenes.setup("collapse", set_values={"hold": 100.0, "retract_to": 0.1})
    assert t_end == pytest.approx(3000.0 + 100.0 + 2000.0)
    for bad in ({"delta_star": 0.95}, {"retract_to": 0.35}, {"piston_speed": 0.0}, {"Delta_g0": 1.0}):
        with pytest.raises(ParameterError, match="outside the allowed range"):
            scenes.setup("collapse", set_values=bad)
    with pytest.raises(ParameterError, match="Q0"):
        scenes.setup("collapse", set_values={"Q0": 0.1})
    # each in range, not together: the piston would squeeze the solid below its own volume,
    # (1 - phi0)(1 - Delta_g0) + floor Delta_g0 = 0.4118 of the domain for the preset
    with pytest.raises(ParameterError, match=r"delta_star = 0.6 is outside the allowed range \[0, 0.5882\)"):
        scenes.setup("collapse", set_values={"delta_star": 0.6})
    scenes.setup("collapse", set_values={"delta_star": 0.6, "Delta_g0": 0.3})  # more room: 0.643


# -- the mapping kinematics: a profile at rest in x, seen on the moving x* mesh -------
def _transport_error(cells, speed=1e-2, t_end=30.0, steps=60):
    """Max error of h(x*, t) for a profile h0(x) at rest in the physical frame, with the
    domain's mapping velocity, the mapped source (r/L*) h_old and the piston outflow -r h;
    exact: h = h0(delta + L* x*) (4.6)-(4.7)."""
    h0 = lambda x: 0.5 + 0.3 * np.tanh((x - 0.5) / 0.1)
    dom = domains.PistonMapped1D(cells, domains.PistonSchedule.advance_hold_retract(speed, speed * t_end))
    h = fp.CellVariable(mesh=dom.mesh, value=h0(dom.x), hasOld=True)
    u = fp.FaceVariable(mesh=dom.mesh, rank=1)
    source, outflow = fp.CellVariable(mesh=dom.mesh), fp.CellVariable(mesh=dom.mesh)
    eq = (fp.TransientTerm(var=h) == -fp.CentralDifferenceConvectionTerm(coeff=u, var=h) + source
          + NewtonSourceTerm(coeff=outflow, var=h))
    dt, w = t_end / steps, dom.boundary_weights("left")
    for n in range(1, steps + 1):
        h.updateOld()
        L, _, r = dom.map_factors(n * dt, dt)
        u.setValue(dom.mapping_velocity(L, r))
        source.setValue(r / L * np.asarray(h.old.value))
        outflow.setValue(w * r / L)  # -(1/L*) w F with F = -r h, the flux relative to the piston
        eq.solve(dt=dt, solver=default_solver())
    return float(np.max(np.abs(np.asarray(h.value) - h0(dom.positions(t_end)))))


def test_mapping_terms_transport_a_resting_profile():
    """The piston sweeps 0.3 of a tanh front at rest: on x* the front moves and steepens by
    1/L*; the discrete solution converges to h0(delta + L* x*).  Backward Euler's first-order
    time error dominates (measured: 7.1e-3, 6.8e-3, 6.7e-3 at 100, 200, 400 cells and 60
    steps), so refine dt 4x with dx 2x: the error must fall about 4x."""
    e1, e2 = _transport_error(100, steps=30), _transport_error(200, steps=120)
    assert e2 < 4e-3 and e2 < 0.3 * e1


# -- 1/L* powers: a held piston is an unmapped domain of length L* ---------------------
def _two_phase_state(x):
    phi_g = 0.03 + 0.12 * (1 + np.tanh((x - 0.6) / 0.05))
    return phi_g, np.full_like(x, 0.52) + 0.02 * np.cos(np.pi * x)


def test_held_piston_is_the_unmapped_domain_of_length_L():
    """With delta = 0.3 held, every derivative carries 1/L* (fluxes, the second-derivative
    gradient terms and d_XX all 1/L*^2): the mapped model must step exactly as the same
    model on a Bounded1D of length 0.7 (same cells, same initial values per cell)."""
    p, _ = preset("fig4_2")
    p = p.replace(L_d=1e-3)  # make the damage gradient term matter
    n, Lstar = 48, 0.7
    x = (np.arange(n) + 0.5) / n
    phi_g, phi = _two_phase_state(x)
    mapped = models.ThreePhaseModel(domains.PistonMapped1D(n, domains.PistonSchedule([(0.0, 0.3)])),
                                    p, {}, phi_g, phi)
    plain = models.ThreePhaseModel(domains.Bounded1D(n, length=Lstar), p, {}, phi_g, phi)
    solver = default_solver()
    for m in (mapped, plain):  # the same backward Euler steps, 3 Newton sweeps each
        for n in range(1, 6):
            m.update_old()
            m.set_time(n * 1e-5, 1e-5)
            for _ in range(3):
                m.sweep(1e-5, solver)
    a, b = mapped.get_state(), plain.get_state()
    assert np.max(np.abs(a["phi_g"] - phi_g)) > 1e-3  # the fields did evolve
    for k in ("phi_g", "phi", "d", "mu_x", "mu_p"):
        np.testing.assert_allclose(a[k], b[k], rtol=0, atol=1e-9 * max(1.0, np.max(np.abs(b[k]))))
    assert mapped.totals()["gas"] == pytest.approx(plain.totals()["gas"], abs=1e-13)
    assert mapped.energy() == pytest.approx(plain.energy(), rel=1e-12)  # the physical total


# -- conservation and the piston fluxes (4.5) ------------------------------------------
class _Balances(Tracker):
    """After each step: the change of the physical totals and what (4.5) predicts."""

    def __init__(self, model):
        self.m, self.rows = model, []
        self.before = self._totals()

    def _totals(self):
        m = self.m
        L = m.factors.L
        a, b = np.asarray(m.phi_g.value), np.asarray(m.phi.value)
        return L * m.domain.integrate(a), L * m.domain.integrate(b - a), L * m.domain.integrate(1 - b)

    def after_step(self, stepper, info):
        m = self.m
        gas, liquid, solid = self._totals()
        r, Mr = m.factors.rate, m.params.Mr
        a, b = float(m.phi_g.value[0]), float(m.phi.value[0])
        w_g = -Mr * a / (Mr * a + b - a) * r    # (4.5a)
        w_l = -(b - a) / (Mr * a + b - a) * r   # (4.5b)
        self.rows.append((gas - self.before[0], info.dt * w_g, liquid - self.before[1], info.dt * w_l,
                          solid - self.before[2]))
        self.before = (gas, liquid, solid)
        return False


def test_solid_is_conserved_and_fluid_leaves_by_4_5():
    """Gas-rich pores at the piston (Mr = 5: w_g = -0.8 r there, not the saturation 0.4 r):
    per step, the physical gas and liquid totals change by dt w_g and dt w_l of (4.5) (to the
    Newton tolerance) and the solid L* int(1 - phi) dx* stays put to round-off.  Ideal mixing
    (chi = 0) keeps the mixture from separating, so the steps are few."""
    p, _ = preset("fig4_2")
    p = p.replace(Mr=5.0, chi_gl=0.0, chi_gs=0.0, chi_gsl=0.0)
    n = 24
    dom = domains.PistonMapped1D(n, domains.PistonSchedule.advance_hold_retract(2e-2, 0.2))
    x = dom.x
    phi = np.full(n, 0.47)  # pre-compressed: no tension, so no damage switching on at J > 1
    phi_g = 0.2 + 0.05 * np.cos(np.pi * x)
    m = models.ThreePhaseModel(dom, p, {}, phi_g, phi)
    solid0 = m.totals()["solid"]
    bal = _Balances(m)
    st = Stepper(m, StepperOptions(dt0=0.05, dt_max=0.2, tol=1e-8))
    st.run(2.0, [bal])
    rows = np.array(bal.rows)
    assert len(rows) >= 10 and m.totals()["delta"] == pytest.approx(0.04)
    assert np.all(rows[:, 1] < 0) and np.all(rows[:, 3] < 0)   # both fluids leave
    assert np.all(np.abs(rows[:, 1] / (rows[:, 1] + rows[:, 3]) - 0.43) > 0.3)  # not S_g
    # the piston flux is Newton-linearised: exact to the sweep tolerance (measured 4e-12 relative)
    np.testing.assert_allclose(rows[:, 0], rows[:, 1], rtol=1e-8, atol=1e-15)
    np.testing.assert_allclose(rows[:, 2], rows[:, 3], rtol=1e-8, atol=1e-15)
    # solid: the LU's backward error only (measured <= 2.5e-14 per step at N = 24-40)
    assert abs(m.totals()["solid"] - solid0) < 3e-13 and np.max(np.abs(rows[:, 4])) < 1e-13


def test_bdf2_on_the_piston_domain_balances_the_physical_totals():
    """time_order=2 on the mapped domain: BDF2 acts on the physical amounts L* h, so per step
    a (T_n+1 - T_n) - c (T_n - T_n-1) = dt w (4.5) for the gas and liquid totals T, and the
    solid stays put (Model._mapped_history)."""
    p, _ = preset("fig4_2")
    p = p.replace(Mr=5.0, chi_gl=0.0, chi_gs=0.0, chi_gsl=0.0)
    n = 24
    dom = domains.PistonMapped1D(n, domains.PistonSchedule.advance_hold_retract(2e-2, 0.2))
    phi_g = 0.2 + 0.05 * np.cos(np.pi * dom.x)
    m = models.ThreePhaseModel(dom, p, {}, phi_g, np.full(n, 0.47))
    solid0 = m.totals()["solid"]
    bal = _Balances(m)
    orders, dts = [], []

    class _Order(Tracker):
        def after_step(self, stepper, info):
            orders.append(stepper.order)
            dts.append(info.dt)

    st = Stepper(m, StepperOptions(dt0=0.05, dt_max=0.2, tol=1e-10, time_order=2))
    st.run(2.0, [bal, _Order()])
    rows = np.array(bal.rows)
    assert orders[:2] == [1, 1] and set(orders[2:]) == {2} and len(rows) >= 10
    for i in range(2, len(rows)):
        w = dts[i] / dts[i - 1]
        a, c = (1 + 2 * w) / (1 + w), w * w / (1 + w)
        for k, flux in ((0, 1), (2, 3)):  # gas, liquid
            assert a * rows[i, k] - c * rows[i - 1, k] == pytest.approx(rows[i, flux], rel=1e-7, abs=1e-14)
    assert abs(m.totals()["solid"] - solid0) < 3e-13


# -- the matrix follows coefficients changed between steps (FiPy stencil caching) -------
def _matrix(model, t, dt):
    model.set_time(t, dt)
    model.update_coefficients()
    solver = model.equation._prepareLinearSystem(var=None, solver=default_solver(),
                                                 boundaryConditions=(), dt=dt)
    return solver.matrix.matrix.toarray(), np.array(solver.RHSvector)


def test_changed_map_changes_the_assembled_matrix():
    """Moving the piston rescales diffusion terms (1/L*^2) and the mapping convection velocity;
    after the change the reused equation must assemble the matrix a fresh model builds for the
    new time (FiPy 4.0.3 caches convection stencils: FIPY_NOTES)."""
    p, _ = preset("fig4_2")
    n = 24
    x = (np.arange(n) + 0.5) / n
    phi_g, phi = _two_phase_state(x)
    sched = domains.PistonSchedule.advance_hold_retract(1e-2, 0.5)
    reused = models.ThreePhaseModel(domains.PistonMapped1D(n, sched), p, {}, phi_g, phi)
    reused.update_old()
    A1, b1 = _matrix(reused, 1.0, 1.0)
    A2, b2 = _matrix(reused, 40.0, 1.0)
    fresh = models.ThreePhaseModel(domains.PistonMapped1D(n, sched), p, {}, phi_g, phi)
    fresh.update_old()
    A3, b3 = _matrix(fresh, 40.0, 1.0)
    assert np.max(np.abs(A2 - A1)) > 1e-2 * np.max(np.abs(A1))
    np.testing.assert_array_equal(A2, A3)
    np.testing.assert_array_equal(b2, b3)


def test_fipy_terms_pick_up_a_changed_face_coefficient():
    """The bare FiPy terms the model uses: a convection and a diffusion term whose FaceVariable
    coefficient is set to a new value assemble the new matrix, equal to a fresh term's."""
    mesh = fp.Grid1D(nx=6, dx=1.0 / 6)
    v = fp.CellVariable(mesh=mesh, value=np.linspace(0, 1, 6))
    for make in (lambda c: fp.CentralDifferenceConvectionTerm(coeff=c, var=v),
                 lambda c: fp.DiffusionTerm(coeff=c, var=v)):
        rank = 1 if "Convection" in type(make(0.0)).__name__ else 0
        c = fp.FaceVariable(mesh=mesh, rank=rank, value=0.3)
        term = make(c)
        before = _term_matrix(term, v)
        c.setValue(-0.7)
        after = _term_matrix(term, v)
        again = _term_matrix(make(fp.FaceVariable(mesh=mesh, rank=rank, value=-0.7)), v)
        assert np.max(np.abs(after - before)) > 0.1
        np.testing.assert_array_equal(after, again)


def _term_matrix(term, var):
    solver = term._prepareLinearSystem(var=var, solver=default_solver(), boundaryConditions=(), dt=1.0)
    return solver.matrix.matrix.toarray()


def test_region_diagnostics_of_a_constructed_staircase():
    """Piston at delta = 0.2; on x in [0.2, 1]: uninvaded packing to x = 0.5, invaded pores
    (S_g = 0.9, with a diffuse edge of width 0.005 at x = 0.5) to 0.7, cavity to the wall
    (Fig 4.2, panel 3): sizes are physical lengths; the core saturation leaves the edge out."""
    p, _ = preset("fig4_2")
    n, delta = 800, 0.2
    xs = (np.arange(n) + 0.5) / n
    x = delta + (1 - delta) * xs
    phi = np.where(x < 0.7, 0.45 + 0.05 * (x > 0.5), 0.99)
    S_inv = 0.9 - 0.35 * np.exp(-(x - 0.5) / 0.005)
    phi_g = np.where(x < 0.5, 0.01, np.where(x < 0.7, S_inv * phi, 0.98))
    sigma = np.full(n, -0.3)
    cav, rich, inv, S_bar, sig, S_core, _ = cd.diagnose_region(
        xs, dict(phi_g=phi_g, phi=phi, d=0 * xs, sigma=sigma), delta, p)
    h = (1 - delta) / n
    assert cav == pytest.approx(0.3, abs=h) and inv == pytest.approx(0.2, abs=2 * h)
    assert rich == pytest.approx(0.5, abs=h) and S_bar == pytest.approx(0.9, abs=0.01) and sig == 0.3
    # the edge (3 sqrt(Gamma) = 0.03 from each end) is left out of the core, not of S_g bar
    assert S_core == pytest.approx(0.9, abs=2e-4) and S_bar < 0.8925


def test_solid_free_length_counts_a_cavity_away_from_the_wall():
    """On retraction a cavity can re-form inside the packing: two solid-free runs, one inside
    (x in [0.5, 0.6]) and one at the wall (from 0.9), are 0.2 long in all; a run touching the
    piston at x = 0.2 is measured from the piston."""
    x = 0.2 + 0.8 * (np.arange(800) + 0.5) / 800
    phi_s = np.where(((x > 0.5) & (x < 0.6)) | (x > 0.9), 0.01, 0.5)
    h = 0.8 / 800
    assert cd.solid_free_length(x, phi_s, 0.25, 0.2) == pytest.approx(0.2, abs=2 * h)
    phi_s = np.where(x < 0.3, 0.01, 0.5)
    assert cd.solid_free_length(x, phi_s, 0.25, 0.2) == pytest.approx(0.1, abs=h)


# -- a short collapse run: the pre-invasion regime ------------------------------------
@pytest.fixture(scope="module")
def short_collapse(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("collapse"))
    r = runner.run("collapse", cells=100, out=out, progress=False,
                   set_values={"piston_speed": 1e-3, "delta_star": 0.04, "snapshots": 9})
    return r


def test_short_collapse_pre_invasion(short_collapse):
    """delta <= 0.04 at speed 1e-3 (Figs 4.2-4.3, panels 1-2): the cavity keeps its size, the
    confining stress rises at about the packing's linear stiffness 2/(D (1 - Delta_g0)) (the
    toy model (4.16) with M = 2/D), no pore invasion yet; solid is conserved to round-off and
    gas leaves only dissolved in the liquid through the piston ((4.5a) with phi_g ~ e^-5)."""
    r = short_collapse
    diag = cd.diagnose_collapse(r)
    delta, Dg, sig = diag.column("delta"), diag.column("cavity_size"), diag.column("sigma_bar")
    assert r.meta["status"] == "complete" and delta[-1] == pytest.approx(0.04)
    assert np.ptp(Dg) < 0.05 * Dg[0] and Dg[0] == pytest.approx(0.18, abs=0.01)
    late = delta >= 0.01
    assert np.all(np.diff(sig[late]) > 0)
    slope = np.polyfit(delta[late], sig[late], 1)[0]
    p = from_mapping(r.meta["parameters"])
    assert slope == pytest.approx(2.0 / (p.D * (1 - 0.18)), rel=0.25)
    assert math.isnan(diag.delta_1) and np.all(diag.column("invaded_size") < diag.thresholds["invaded_min"])
    solid, gas = diag.column("solid"), diag.column("gas")
    assert np.max(np.abs(solid - solid[0])) < 1e-12
    # gas lost ~ int w_g d(delta) with the dissolved gas at the piston (trapezoid over snapshots)
    a, b = r["phi_g"][:, 0], r["phi"][:, 0]
    w_g = p.Mr * a / (p.Mr * a + b - a)
    lost = np.sum(0.5 * (w_g[1:] + w_g[:-1]) * np.diff(delta))
    assert 0 < gas[0] - gas[-1] == pytest.approx(lost, rel=0.1) and lost < 0.01 * gas[0]


def test_a_piston_cycle_before_the_invasion_is_reversible():
    """The piston advanced to delta = 0.1 (before the invasion: Fig 4.2's delta_1 is about 0.2)
    and retracted to 0 at the same speed, simulated at the scene's resolution (about 12 s):
    the cavity is only squeezed elastically (§4.2's reversible case), so on the way back the
    confining stress retraces the advance to 1.5 % of its range and the cavity size to 1.5 % of
    itself (measured 0.9 % and 0.9 %: the packing relaxes a little behind the piston), the
    cavity ends at its initial size to 1.5 % and the stress near zero, the advance stiffens at
    the uniaxial rate 2/(D (1 - Delta_g)) of (4.16) (to 25 %, as the quick Fig 4.2), and the
    solid and the gas are kept."""
    r = runner.run("collapse", set_values={"delta_star": 0.1, "retract_to": 0.0}, progress=False)
    assert r.meta["status"] == "complete"
    diag = cd.diagnose_collapse(r)
    d = np.array([s.delta for s in diag.states])
    size = np.array([s.cavity_size for s in diag.states])
    sigma = np.array([s.sigma_bar for s in diag.states])
    top = int(np.argmax(d))
    assert d[top] == pytest.approx(0.1) and d[-1] == pytest.approx(0.0, abs=1e-12) and 5 < top < len(d) - 5
    back_d, back_sigma, back_size = d[top:][::-1], sigma[top:][::-1], size[top:][::-1]
    sigma_range, size_range = np.ptp(sigma), np.ptp(size)
    assert sigma_range > 0.3 and size_range > 0.005
    assert np.max(np.abs(np.interp(d[:top + 1], back_d, back_sigma) - sigma[:top + 1])) < 0.015 * sigma_range
    assert np.max(np.abs(np.interp(d[:top + 1], back_d, back_size) - size[:top + 1])) < 0.015 * size[0]
    assert size[-1] == pytest.approx(size[0], rel=0.015) and abs(sigma[-1]) < 0.015 * sigma_range
    p = r.meta["parameters"]
    advance = (d[:top + 1] >= 0.03)
    slope = np.polyfit(d[:top + 1][advance], sigma[:top + 1][advance], 1)[0]
    assert slope == pytest.approx(2.0 / (p["D"] * (1.0 - size[0])), rel=0.25)
    solid = [t["solid"] for t in r.meta["totals"]]
    gas = [t["gas"] for t in r.meta["totals"]]
    assert np.ptp(solid) < 1e-10 and abs(gas[-1] - gas[0]) < 2e-3 * gas[0]

"""The liquid-solid model in 2D (cavities.models.solid2d, docs/model-2d.md "The solid in 2D"):
y-invariant runs are the 1D runs, the energy law, the conservation of the solid, the kinematic
consistency of the displacement with the porosity, and the scene on a strip."""
import json

import numpy as np
import pytest

from cavities import domains, linalg, physics, scenes
from cavities.errors import InadmissibleState
from cavities.models import LiquidSolid2DModel, LiquidSolidModel
from cavities.parameters import ParameterError
from cavities.stepper import Stepper, StepperOptions


def _setup(**set_values):
    sc, params, options, *_ = scenes.setup("liquid-solid", cells=16, set_values={"Gamma2": 1e-3, **set_values})
    return params, options


def _same_schedule(dt_max, tol=1e-11):
    """dt0 = 1e-5 growing by 1.5 up to dt_max whatever the sweeps: two models that converge at
    every step take the same steps.  60 sweeps: the first steps leave J = 1, where the 1D law's
    split switches, and there the 1D sweeps can take 31 (Fig 2.5's case at 200 cells, tol 1e-9,
    FiPy's faster builds on an AMD EPYC), depending on round-off."""
    return StepperOptions(dt0=1e-5, dt_max=dt_max, grow=1.5, easy_sweeps=1000, hard_sweeps=1000, tol=tol,
                          max_sweeps=60)


def _y_invariant_against_1d(n, t_end, tol=1e-11, **set_values):
    """The 1D model on n cells and the 2D model on an n x 3 strip, on one schedule, from the
    uniform packing: (params, 1D model, strip, 2D model)."""
    params, options = _setup(**set_values)
    one = LiquidSolidModel(domains.Bounded1D(n), params, options, np.full(n, params.phi0))
    s1 = Stepper(one, _same_schedule(2e-4, tol))
    s1.run(t_end)
    strip = domains.Strip2D((n, 3))
    two = LiquidSolid2DModel(strip, params, options, np.full(3 * n, params.phi0))
    s2 = Stepper(two, _same_schedule(2e-4, tol))
    s2.run(t_end)
    assert s1.stats.rejected == s2.stats.rejected == 0 and s1.stats.steps == s2.stats.steps
    return params, one, strip, two


@pytest.mark.slow
def test_fig2_5_on_a_y_invariant_strip_is_the_1d_run():
    """Fig 2.5's case itself (Gamma2 = 1e-4, L_d = 1e-5) at 200 cells to t = 0.05 with the sweep
    tolerance 1e-9 (at 1e-11 the strip's Newton stalls in 5 of 260 steps at the split's switch,
    docs/model-2d.md): phi to 1e-8, u_y to round-off."""
    params, one, strip, two = _y_invariant_against_1d(200, 0.05, tol=1e-9, Gamma2=1e-4)
    phi1 = np.asarray(one.phi.value)
    assert np.ptp(phi1) > 0.05
    assert np.max(np.abs(np.asarray(two.phi.value).reshape(3, 200) - phi1)) < 1e-8
    assert np.max(np.abs(two.u[1])) < 1e-9
    assert two.energy() / strip.width == pytest.approx(one.energy(), rel=1e-8)


def test_a_y_invariant_strip_is_the_1d_run():
    """Through-flow compression (Fig 2.5's parameters, Gamma2 = 1e-3) on N x 3 cells of a strip
    periodic in y and on N cells in 1D, the same steps: phi to the Newton tolerance, u_y to
    round-off, the energy per unit width the 1D energy."""
    n, t_end = 24, 0.004
    params, one, strip, two = _y_invariant_against_1d(n, t_end)
    phi1 = np.asarray(one.phi.value)
    phi2 = np.asarray(two.phi.value).reshape(3, n)
    assert np.ptp(phi1) > 0.01  # the packing has compressed
    assert np.max(np.abs(phi2 - phi1)) < 1e-10
    assert np.max(np.abs(two.u[1])) < 1e-12
    assert two.energy() / strip.width == pytest.approx(one.energy(), rel=1e-9)
    # the x-displacement is the 1D one: u_x(x) = x - xi(x), xi the reference position of the solid
    # at x, from the solid volume to the left of x
    x_faces = np.arange(n + 1) / n
    xi = np.concatenate([[0.0], np.cumsum((1.0 - phi1) / n)]) / (1.0 - params.phi0)
    u_x = two.u[0].reshape(3, n + 1)
    assert np.max(np.abs(u_x - (x_faces - xi))) < 1e-12 < 1e-4 < np.max(np.abs(x_faces - xi))


def _closed_box(params, options, nx=12, ny=6):
    """A strip holding a deformation consistent with its porosity (phi from det grad xi), no flow
    through the sides (Q0 = 0)."""
    strip = domains.Strip2D((nx, ny))
    g, W = strip.staggered, strip.width
    X, Y = g.vertex_positions.T
    u = np.stack([0.02 * np.sin(np.pi * X) * (1 + 0.5 * np.cos(2 * np.pi * Y / W)),
                  0.01 * np.sin(np.pi * X) * np.sin(2 * np.pi * Y / W)])
    return _deformed(strip, params, options, u)


def _deformed(domain, params, options, u):
    probe = LiquidSolid2DModel(domain, params, options, np.full(domain.ncells, params.phi0))
    phi = 1.0 - (1.0 - params.phi0) * np.linalg.det(probe._G(u))
    model = LiquidSolid2DModel(domain, params, options, phi)
    model.set_state({"u": u})
    return model


def _annulus_box(rate, cells=(6, 16), **set_values):
    """The soft-injection annulus (a mapped grid: 0.2 <= r <= 1) holding a deformation that is not
    axisymmetric (consistent with its porosity), liquid injected at ``rate``."""
    sc, params, options, *_ = scenes.setup("soft-injection", cells=cells,
                                           set_values={"Gamma2": 1e-3, "rate": max(rate, 1e-300), **set_values})
    domain = sc.domain(cells, options)
    if rate == 0.0:
        options = dict(options, rate=0.0)
    X, Y = domain.staggered.vertex_positions.T
    r, th = np.hypot(X, Y), np.arctan2(Y, X)
    bump = np.sin(np.pi * (r - 0.2) / 0.8)
    ur, ut = 0.02 * bump * (1 + 0.5 * np.cos(2 * th)), 0.01 * bump * np.sin(3 * th)
    u = np.stack([ur * np.cos(th) - ut * np.sin(th), ur * np.sin(th) + ut * np.cos(th)])
    return _deformed(domain, params, options, u), params


@pytest.mark.parametrize("Q0, domain", [(0.0, "strip"), (0.2, "strip"), (0.0, "annulus"), (0.2, "annulus")])
def test_energy_law_every_step(Q0, domain):
    """The discrete energy changes by -dt (dissipation - boundary power) to the time-discretisation
    error: in a closed box it never rises, and the defect of the balance halves with dt (backward
    Euler); the solid volume is conserved to round-off.  On the strip and on the annulus of
    soft-injection (the mapped grid; Q0 is then the injected rate)."""
    params, options = _setup()
    params = params.replace(Q0=Q0)
    defects = []
    for dt in (2e-5, 1e-5):
        if domain == "strip":
            model = _closed_box(params, options)
        else:
            model, params = _annulus_box(Q0)
        solid0 = model.totals()["solid"]
        st = Stepper(model, StepperOptions(dt0=dt, dt_max=dt, grow=1.0, hard_sweeps=1000, tol=1e-11, max_sweeps=30))
        st.step()  # the first step sets the isochoric modes in equilibrium (no friction holds them)
        worst = 0.0
        for _ in range(int(round(1e-4 / dt))):
            e0 = model.energy()
            info = st.step()
            change = model.energy() - e0
            balance = -info.dt * (model.dissipation() - model.boundary_power())
            if Q0 == 0.0:
                assert change < 0.0
            worst = max(worst, abs(change - balance) / abs(balance))
        defects.append(worst)
        assert model.totals()["solid"] == pytest.approx(solid0, abs=1e-14)
        assert st.stats.rejected == 0
    # measured 3.6e-3 and 1.8e-3 (Q0 = 0.2: the boundary power is 2.6 % of the balance, so a
    # wrong boundary power would fail the first bound)
    assert defects[0] < 0.01
    assert defects[1] < 0.55 * defects[0]


def test_displacement_and_porosity_volumes_agree_to_second_order():
    """d J_xi/dt from the vertices' motion and d J_phi/dt from the faces' solid flux for the same
    smooth face velocities: second order in h away from the walls (first order at them, where
    the vertex velocity takes one face); docs/model-2d.md."""
    params, options = _setup()
    errors = []
    for n in (16, 32, 64):
        strip = domains.Strip2D((n, n // 2))
        g, W, h = strip.staggered, strip.width, 1.0 / n
        X, Y = g.vertex_positions.T
        u = np.stack([0.02 * np.sin(np.pi * X) * (1 + 0.5 * np.cos(2 * np.pi * Y / W)),
                      0.01 * np.sin(np.pi * X) * np.sin(2 * np.pi * Y / W)])
        model = LiquidSolid2DModel(strip, params, options, np.full(strip.ncells, params.phi0))
        phi = 1.0 - (1.0 - params.phi0) * np.linalg.det(model._G(u))
        (I, j), (i, J) = g.xface_Ij, g.yface_iJ
        v = np.concatenate([np.sin(np.pi * I * h) * np.cos(2 * np.pi * (j + 0.5) * h / W),
                            np.sin(np.pi * (i + 0.5) * h) * np.sin(2 * np.pi * J * h / W)])
        vv = [R @ v for R in model._Rv]
        VG = g.vertex_gradient
        dudt = np.stack([vv[b] - sum(vv[a] * (VG[a] @ u[b]) for a in range(2)) for b in range(2)])
        eps = 1e-7
        J_xi = lambda uu: 1.0 / np.linalg.det(model._G(uu))
        dJ_xi = (J_xi(u + eps * dudt) - J_xi(u - eps * dudt)) / (2 * eps)
        dphi_s = -(g.divergence @ ((1.0 - g.face_average @ phi) * v))
        dJ_phi = -(1.0 - params.phi0) * dphi_s / (1.0 - phi) ** 2
        ci, _ = g.cell_ij
        errors.append(np.max(np.abs(dJ_xi - dJ_phi)[(ci > 1) & (ci < n - 2)]))
    assert errors[0] / errors[1] > 3.5 and errors[1] / errors[2] > 3.5


def test_an_inverted_cell_is_refused_with_its_place():
    params, options = _setup()
    strip = domains.Strip2D((12, 4))
    model = LiquidSolid2DModel(strip, params, options, np.full(strip.ncells, params.phi0))
    u = np.zeros_like(model.u)
    X, _ = strip.staggered.vertex_positions.T
    u[0] = np.where(np.isclose(X, 0.5), 0.2, 0.0)  # a vertex line pushed past its neighbours
    model.set_state({"u": u})
    with pytest.raises(InadmissibleState, match=r"inverts the cell at \(x, y\) = \(0\.4"):
        model.check_admissible()


def test_the_scene_runs_on_a_strip_and_writes_vectors_and_tensors(tmp_path):
    """liquid-solid --cells 24x3: the displacement and the principal stresses with the fields, the
    displacement and the stress as a vector and a tensor in XDMF."""
    import meshio

    from cavities import runner
    out = tmp_path / "strip"
    runner.run("liquid-solid", cells=(24, 3), t_end=0.01, out=str(out), fmt="xdmf", progress=False)
    info = json.loads((out / "result.json").read_text())
    assert info["status"] == "complete" and info["domain"]["kind"] == "strip-2d"
    r = np.load(out / "result.npz")
    for name in ("phi", "d", "u_x", "u_y", "sigma", "sigma_yy", "sigma_xy", "sigma_1", "sigma_2"):
        assert r[name].shape == (2, 72)
    assert np.all(r["sigma_1"] >= r["sigma_2"])
    # u_y is round-off (relative to u_x: LU's error times the conditioning, over the steps)
    assert np.max(np.abs(r["u_y"])) < 1e-8 * np.max(np.abs(r["u_x"])) and np.max(np.abs(r["u_x"])) > 1e-3
    with meshio.xdmf.TimeSeriesReader(str(out / "result.xdmf")) as reader:
        reader.read_points_cells()
        _, _, cell_data = reader.read_data(1)
    assert cell_data["u"][0].shape == (72, 3) and cell_data["stress"][0].shape == (72, 9)
    np.testing.assert_allclose(cell_data["u"][0][:, 0], r["u_x"][1], rtol=1e-6, atol=1e-12)


def test_the_strip_refuses_a_refined_mesh():
    with pytest.raises(ParameterError, match="refine_dx"):
        scenes.get("liquid-solid").domain((24, 3), {"refine_dx": 0.01, "refine_x": 0.3})


def _assembled(model, dt, x, monkeypatch):
    """(M, R): the Newton matrix the model's sweep assembles at the unknowns x and the residual
    there (R = M x - rhs), without solving."""
    from cavities.models import solid2d
    g, free = model.grid, model.free
    n, nf, nv = g.ncells, len(free), g.nvertices
    model.phi.setValue(x[:n])
    model.mu_p.setValue(x[n:2 * n])
    model.d.setValue(x[2 * n:3 * n])
    model.mu = x[3 * n:4 * n].copy()
    v = np.zeros(g.nfaces)
    v[free] = x[4 * n:4 * n + nf]
    model.v = v
    model.u = np.stack([x[4 * n + nf:4 * n + nf + nv], x[4 * n + nf + nv:]])

    class Unsolved:
        def solve(self, rhs):
            return x.copy()

    monkeypatch.setattr(solid2d, "splu", lambda M: Unsolved())
    model._dt = dt
    model.update_coefficients()
    model.equation.sweep(dt=dt, solver=model._solver)
    M, rhs, x_star = model._last_system
    np.testing.assert_array_equal(x_star, x)
    return M, M @ x - rhs


THETA_FD, KAPPA_FD = 0.5, 1e-2


@pytest.mark.parametrize("domain, Theta, split_band", [("strip", THETA_FD, 0.0), ("annulus", THETA_FD, 0.0),
                                                      ("strip", 1e-3, 0.05)])
def test_the_newton_matrix_is_the_jacobian_of_the_residual(monkeypatch, domain, Theta, split_band):
    """For a deformation that is not y-invariant (not axisymmetric on the annulus), each block
    column of the assembled matrix equals a central difference of the residual along a random
    direction of that unknown: with the sharp split (Theta = 0.5), and with the split's C2 blend
    at a strong degradation (split_band 0.05, Theta = 1e-3: the box's squared stretches, 1 +- 0.1,
    straddle the band, so the blend's derivatives reach every block of the matrix)."""
    params, options = _setup(Theta=Theta, kappa_c=KAPPA_FD, split_band=split_band)
    if domain == "strip":
        model = _closed_box(params.replace(Q0=0.2), options)
    else:
        model, _ = _annulus_box(0.2, Theta=Theta, kappa_c=KAPPA_FD)
    st = Stepper(model, StepperOptions(dt0=2e-5, dt_max=2e-5, grow=1.0, tol=1e-11, max_sweeps=30))
    st.step()
    dt = 2e-5
    st._set_time_discretisation(dt)
    model.update_old()
    model.set_time(st.t + dt, dt)
    model.sweep(dt, st.solver)  # an iterate that is not the solution
    g = model.grid
    n, nf, nv = g.ncells, len(model.free), g.nvertices
    x0 = np.concatenate([np.asarray(model.phi.value), np.asarray(model.mu_p.value), np.asarray(model.d.value),
                         model.mu, model.v[model.free], model.u[0], model.u[1]])
    # off the solution, so that the check sees the whole linearisation (one sweep can come
    # within 1e-8 of it)
    x0 = x0 + 1e-6 * np.random.default_rng(11).standard_normal(x0.size)
    M, R0 = _assembled(model, dt, x0, monkeypatch)
    assert np.max(np.abs(R0)) > 1e-8
    edges = np.cumsum([0, n, n, n, n, nf, nv, nv])
    names = ("phi", "mu_p", "d", "mu", "v", "u_x", "u_y")
    rng = np.random.default_rng(3)
    for k, name in enumerate(names):
        step = np.zeros_like(x0)
        step[edges[k]:edges[k + 1]] = 1e-7 * rng.standard_normal(edges[k + 1] - edges[k])
        fd = (_assembled(model, dt, x0 + step, monkeypatch)[1] - _assembled(model, dt, x0 - step, monkeypatch)[1]) / 2
        newton = M @ step
        for r, row in enumerate(names):  # each block of equations on its own scale
            if (row, name) == ("d", "phi"):
                continue  # lagged, as in 1D: the factor 1/J(phi) of the local damage terms (docs/model-2d.md)
            rows = slice(edges[r], edges[r + 1])
            np.testing.assert_allclose(newton[rows], fd[rows], rtol=0, atol=1e-4 * np.max(np.abs(fd[rows])) + 1e-18,
                                       err_msg=f"d({row} equations)/d{name}")


@pytest.mark.parametrize("eps, gamma", [(0.1, 0.0), (-0.15, 0.0), (0.0, 0.2), (0.08, -0.12)])
def test_a_homogeneous_deformation_is_in_equilibrium_with_the_neo_hookean_stress(eps, gamma, monkeypatch):
    """u = (eps x, gamma x) (uniaxial stretch or compression, simple shear, both; periodic in y)
    with the porosity of its volume change and d = 0: every cell carries the closed-form stress
    (A.31) of F = G^-1, and the force on every face away from the walls' vertices vanishes."""
    params, options = _setup()
    strip = domains.Strip2D((10, 4))
    g = strip.staggered
    X, _ = g.vertex_positions.T
    u = np.stack([eps * X, gamma * X])
    G = np.array([[1.0 - eps, 0.0], [-gamma, 1.0]])
    phi = np.full(strip.ncells, 1.0 - (1.0 - params.phi0) * np.linalg.det(G))
    model = LiquidSolid2DModel(strip, params, options, phi, d_init=np.zeros(strip.ncells))
    model.set_state({"u": u})
    F = np.linalg.inv(G)
    law = physics.NeoHookean.skeleton(params)
    J = np.linalg.det(F)
    # (A.31) for d = 0: sigma' = [G (B - I) + Lambda log J I] / J, B = F F^T, plane strain
    closed = (law.G * (F @ F.T - np.eye(2)) + law.Lambda * np.log(J) * np.eye(2)) / J
    np.testing.assert_allclose(model.stresses(), np.broadcast_to(closed, (strip.ncells, 2, 2)), atol=1e-12)
    # mu_p at its value for this state, no flow: the residual of the force balance
    model._update_cells()
    model.mu_p.setValue(model._cells["grad"][:, 0] + 0.0)
    n, free = g.ncells, model.free
    x = np.concatenate([phi, np.asarray(model.mu_p.value), np.zeros(n), np.zeros(n), np.zeros(len(free)), u[0], u[1]])
    model.update_old()
    _, R = _assembled(model, 1e-3, x, monkeypatch)
    r_v = R[4 * n:4 * n + len(free)]
    ends = g.vertex_face_neighbours
    I = g.vertex_IJ[0]
    inner = [(0 < I[ends[0][f]] < g.nx) and (0 < I[ends[1][f]] < g.nx) for f in free]
    # faces whose vertices' neighbours are all inside (the vertex force is a sum over 4 cells)
    far = np.array(inner) & np.array([min(I[ends[0][f]], I[ends[1][f]]) > 1 and
                                      max(I[ends[0][f]], I[ends[1][f]]) < g.nx - 1 for f in free])
    assert far.sum() > 20
    assert np.max(np.abs(r_v[far])) < 1e-13
    # the stress is not zero: the elastic force is that of the walls' vertices (their traction)
    Xf = model._X()
    wall = (I == 0) | (I == g.nx)
    assert np.max(np.abs(Xf[:, wall])) > 1e-3 and np.max(np.abs(Xf[:, (I > 1) & (I < g.nx - 1)])) < 1e-13


def test_square_grids_use_the_symmetric_ordering_and_get_the_colamd_run(monkeypatch):
    """From 8 cells across y the extended Newton system is factored with the minimum-degree
    ordering of A^T + A and diagonal pivots (half the wall time at 32^2): on a 12 x 12 grid the
    same steps and sweeps as with COLAMD, the fields to round-off (measured 9e-14 at 16^2).  New
    factors every sweep, so that every sweep uses the ordering."""
    used = {}
    real = linalg.symmetric_order_lu

    def counting(M):
        used["symmetric"] = used.get("symmetric", 0) + 1
        return real(M)

    runs = {}
    for label, from_ny in (("colamd", 10**6), ("symmetric", 8)):
        monkeypatch.setattr(LiquidSolid2DModel, "SYMMETRIC_ORDER_FROM_NY", from_ny)
        monkeypatch.setattr(linalg, "symmetric_order_lu", counting)
        sc, params, options, cells, _, _ = scenes.setup("liquid-solid", cells=(12, 12),
                                                        set_values={"Gamma2": (2.0 / 12) ** 2,
                                                                    "factorisation": "every-sweep"})
        model = sc.build(sc, sc.domain(cells, options), params, options)
        st = Stepper(model, sc.stepper_options(options).replace(dt0=1e-4, dt_max=1e-4, time_rtol=None, grow=1.0,
                                                               max_change=1.0, tol=1e-10))
        st.run(5e-4)
        runs[label] = (np.array(model.phi.value), model.u.copy(), st.stats.steps, st.stats.sweeps)
    assert used["symmetric"] == runs["symmetric"][3] >= 5  # every sweep of the second run, none of the first
    assert runs["colamd"][2:] == runs["symmetric"][2:]
    np.testing.assert_allclose(runs["symmetric"][0], runs["colamd"][0], rtol=0, atol=1e-11)
    np.testing.assert_allclose(runs["symmetric"][1], runs["colamd"][1], rtol=0, atol=1e-11)

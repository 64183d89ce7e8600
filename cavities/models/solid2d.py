"""The liquid-solid model in 2D (thesis (A.26b-c), (A.27), (A.28), (A.31), (A.33) without gas): a
soft porous skeleton with finite-strain, split neo-Hookean elasticity and damage, saturated with
one liquid, on a rectangular grid (docs/model-2d.md, "The solid in 2D").

Unknowns.  FiPy's cell variables as in 1D: the porosity ``phi`` (it carries the volume change,
J = (1 - phi0)/(1 - phi), and is conserved by the transport), its potential ``mu_p`` = dE/dphi
and the damage ``d``; and, assembled here, the liquid potential ``mu`` (= p + Psi_l, the
multiplier of the mixture's incompressibility) in the cells, the solid's normal velocity ``v``
on the faces and its Eulerian displacement ``u`` = x - xi at the vertices (xi the reference map,
whose gradient G = I - grad u gives the shape of the deformation, :mod:`cavities.mechanics.cell`).

Equations: the discrete gradient flow of the energy

    E = sum_c V e(phi_c, G_c, d_c) + (Gamma_2/2) sum_f A d (D phi)^2 + kappa_c L_d sum_f A d b_nn (D d)^2,

(e the cell energy of :class:`~cavities.mechanics.cell.CellEnergy`, b_nn the shape's stretch
normal to the face: the reference-frame damage gradient |grad_0 d|^2/J along the face normal),
with the Darcy dissipation sum_f A d |w_f|^2 / phi_f and the constraint div(v + w) = 0:

    weight (phi - phi_n)/dt - H = div(phi_s,f v)                 solid mass (the porosity's change)
    mu_p = de/dphi - Gamma_2 lap phi                              FiPy's potential equation
    [d - a (1 - d) W^+]/J - div(4 L_d b_nn grad d) = 0            the damage equation (2.38)
    div(v + w) = 0,   w = -phi_f grad mu                          incompressibility, Darcy (A.27)
    phi_s,f (D^T V mu_p)_f + (R^T Y)_f = (D^T V mu)_f             force balance on each face
    weight (u - u_n)/dt - H_u = v - (v . grad) u                   the displacement moves with the solid

where Y_a = sum_b X_b d_a xi_b at the vertices, X = dE/du: the rate of the energy is the power
of the face velocities, Edot = sum_f v_f [phi_s,f (D^T V mu_p)_f + (R^T Y)_f], so the force on a
face is its conjugate and the energy falls by the dissipation (docs/model-2d.md).  For a
y-invariant state these are the 1D liquid-solid equations exactly (v = 0 on y-faces, u_y = 0,
and u_x consistent with phi): tested against the 1D scene.

Boundaries (a :class:`~cavities.domains.Strip2D`, periodic in y): at x = 0 and x = L no solid
crosses (v = 0) and the liquid enters and leaves at the rate Q0 (w = Q0); gradients of phi and d
vanish there; mu is pinned in the first cell (only its differences enter)."""
from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from .. import linalg, physics
from ..errors import InadmissibleState
from ..mechanics.cell import CellEnergy, deformation
from ..parameters import ParameterError
from ..terms import couple
from .base import GradientEnergy, Model
from .solid1d import DamageEquation


class DamageEquation2D(DamageEquation):
    """The damage equation (2.38) with the driving energy W^+ of the 2D cell (its porosity part
    Newton-linearised by FiPy, its shape part by the model's extension) and the face coefficient
    4 L_d b_nn of the reference-frame gradient (at the iterate; its derivative in u is the
    extension's).  The factor 1/J(phi) of the local terms is not differentiated (as in 1D)."""

    def update(self):
        model, params = self.model, self.model.params
        phi, d = np.asarray(self.phi.value), np.asarray(self.d.value)
        cells = model._cells
        W, dW = cells["W_plus"], cells["dW_plus"][..., 0]
        J = physics.jacobian(phi, params.phi0)
        a = 4.0 * (1.0 - params.Theta) / params.kappa_c
        self.diag.setValue((1.0 + a * W) / J)
        self.dphi.setValue(a * (1.0 - d) * dW / J)
        self.const.setValue(a * (W - (1.0 - d) * dW * phi) / J)
        self.face.setValue(4.0 * params.L_d * model._b_nn[model._fipy_faces])


class LiquidSolid2DModel(Model):
    """The liquid-solid model on a :class:`~cavities.domains.Strip2D`; see the module docstring."""

    evolved = ("phi", "d", "u")
    #: the friction eta on the velocity defect of :attr:`StaggeredGrid.velocity_defect
    #: <cavities.mechanics.grid.StaggeredGrid.velocity_defect>`: the dissipation
    #: eta sum_f V (v_f - mean of its end vertices' velocity)^2 joins the Darcy dissipation.  It
    #: vanishes for y-invariant and for linear velocity fields (O(h^4) for smooth ones), and
    #: without it the sign-alternating tangential pattern is held only by the left wall's
    #: vertices (in the y-invariant runs it reached 6e-6 against velocities of 1e-2).  100, not
    #: 1: where the damaged skeleton has no tensile stiffness (the soft-injection annulus's
    #: free edge) a grid-scale pattern grows at a rate of 1.1/eta, resisted by this friction alone
    #: (benchmarks/soft_injection_stability.py; docs/model-2d.md, "The damaged annulus's unstable
    #: modes"); the runs that do not have it are the same to round-off at 1 and 100
    STABILISATION = 100.0
    #: "reuse": the Newton matrix's LU factors serve later sweeps and steps while the updates
    #: contract (:meth:`_reuse_solve`); "every-sweep": new factors every sweep
    #: (docs/performance.md, "Reusing the solid's factors")
    FACTORISATION = "reuse"
    fractions = ("phi",)
    rate_limited = ("phi",)

    def __init__(self, domain, params, options, phi_init, d_init=None, walls=None):
        if not hasattr(domain, "staggered"):
            raise ParameterError(f"the 2D solid needs a logically rectangular grid with a staggered layout (a strip "
                                 f"or an annulus); got a {domain.kind} domain")
        super().__init__(domain, params, options)
        self.grid = g = domain.staggered
        self.mixing = float(options.get("mixing", 0.0))
        self.cell = CellEnergy(params, self.mixing, float(options.get("split_band", 0.0)))
        phi = self.cell_variable("phi", phi_init)
        mu_p = self.cell_variable("mu_p", 0.0, old=False)
        d0 = physics.damage_local(np.asarray(phi.value), params) if d_init is None else d_init
        d = self.cell_variable("d", d0)
        self.phi, self.mu_p, self.d = phi, mu_p, d
        self.potential_of = {"phi": "mu_p"}
        # the assembled unknowns: mu (cells), v (faces, zero on the boundary), u (2, vertices)
        self.mu = np.zeros(g.ncells)
        self.v = np.zeros(g.nfaces)
        self.u = np.zeros((2, g.nvertices))
        self.u_old = self.u.copy()
        self._u_history = np.zeros_like(self.u)
        self.free = np.flatnonzero(~g.boundary_faces)
        self.interior = ~g.boundary_faces
        # the vertices that do not move and the liquid's normal flux through the boundary faces
        walls = domain.walls(params, options) if walls is None else walls
        self.held = np.asarray(walls.held, bool)
        self._Rv = tuple(sp.diags((~self.held).astype(float)) @ R for R in g.vertex_velocity)
        self.w_boundary = np.where(g.boundary_faces, walls.flux, 0.0)
        self._fipy_faces = g.fipy_faces(self.mesh)
        # the damping of the face-velocity pattern the vertices cannot see (see _stabilised)
        self.stabilisation = float(options.get("stabilisation", self.STABILISATION))
        # the Newton matrix's factors: new every sweep, or reused while the sweeps contract
        self.factorisation = options.get("factorisation", self.FACTORISATION)
        self._factor = None          # {"solve", "dt"} of the last factorisation (reuse)
        self._reused_last = None     # the last update's size in this attempt (reuse)
        self.factor_counts = {"factorisations": 0, "reused": 0}
        S = g.velocity_defect
        self._S_damping = (S.T @ sp.diags(self.stabilisation * g.face_volumes) @ S).tocsr()
        self._update_cells()
        self._newton_coefficients({"mu_p": ("phi", "d")})
        self.gradient_energy = GradientEnergy(self.mesh, params, {("phi", "phi"): params.Gamma2})
        laplacian = self.gradient_energy.laplacian_terms({"phi": phi}, {"phi": mu_p})[mu_p]
        self.damage = DamageEquation2D(self, phi, d)
        evolution = self.transient(phi) == 0.0
        potential = self._potential_equation("mu_p", laplacian)
        self.equation = couple(evolution, potential, self.damage.equation, variables=(phi, mu_p, d),
                               sparse=self.options.get("sparse_assembly", True))
        from .. import fipy_fast
        self._solver = fipy_fast.ExtendedSystemSolver(tolerance=1e-12, criterion="unscaled", iterations=1)
        self._solver.extension = self._solve_extended
        self._start()

    # -- geometry of the deformation ------------------------------------------------------------
    def _G(self, u=None):
        """G = grad xi = I - grad u of every cell (N, 2, 2), grad u_ab = d_b u_a."""
        u = self.u if u is None else u
        cg = self.grid.cell_gradient_of_vertices
        G = np.empty((self.grid.ncells, 2, 2))
        for a in range(2):
            for b in range(2):
                G[:, a, b] = (1.0 if a == b else 0.0) - cg[b] @ u[a]
        return G

    def _update_cells(self):
        """The cell energy, its derivatives and the face shape factors at the current iterate."""
        phi, d = np.asarray(self.phi.value), np.asarray(self.d.value)
        G = self._G()
        self._Gc = G
        self._cells = self.cell.evaluate(phi, G, d)
        g = self.grid
        Gf = self._face_G(G)
        self._Gf = Gf
        self._b_nn, self._db_nn = g.normal_stretch(Gf)

    def _local_potentials(self):
        self._update_cells()
        c = self._cells
        return {"mu_p": (c["grad"][:, 0], {"phi": c["hess"][:, 0, 0], "d": c["hess"][:, 0, 5]})}

    # -- state ------------------------------------------------------------------------------------
    def get_state(self):
        state = super().get_state()
        state.update(mu=self.mu.copy(), v=self.v.copy(), u=self.u.copy())
        return state

    def set_state(self, state, old=True):
        rest = {k: v for k, v in state.items() if k in self.variables}
        super().set_state(rest, old)
        if "mu" in state:
            self.mu = np.array(state["mu"], float)
        if "v" in state:
            self.v = np.array(state["v"], float)
        if "u" in state:
            self.u = np.array(state["u"], float)
            if old:
                self.u_old = self.u.copy()

    def update_old(self):
        super().update_old()
        self.u_old = self.u.copy()
        self._reused_last = None   # a new attempt: its first sweep may take the last step's factors

    def evolved_values(self):
        out = {name: np.array(self.variables[name].value) for name in ("phi", "d")}
        out["u"] = self.u.copy()
        return out

    def set_history(self, weight, c=0.0, older=None, dt=None, dt_old=None):
        super().set_history(weight, c, older, dt, dt_old)
        self._u_history = c * (self.u - older["u"]) / dt if c else np.zeros_like(self.u)

    def check_admissible(self):
        super().check_admissible()
        for name, a in (("mu", self.mu), ("v", self.v), ("u", self.u)):
            if not np.all(np.isfinite(a)):
                raise InadmissibleState(f"{name} is not finite", reason=f"{name} not finite")
        det = np.linalg.det(self._G())
        if det.min() <= 0.0:
            c = int(np.argmin(det))
            x, y = np.asarray(self.mesh.cellCenters)[:, c]
            raise InadmissibleState(f"the deformation inverts the cell at (x, y) = ({x:.4g}, {y:.4g}): "
                                    f"det grad xi = {det[c]:.3g} <= 0", reason="a cell inverted")

    # -- one Newton sweep -------------------------------------------------------------------------
    def sweep(self, dt, solver):
        self._dt = dt
        self.update_coefficients()
        residual = self.equation.sweep(dt=dt, solver=self._solver)
        d = self.variables["d"]
        d.setValue(np.clip(np.asarray(d.value), 0.0, 1.0))
        return residual

    def _face_G(self, G):
        """G on the faces: the mean of the two cells' (the face's own on a boundary)."""
        A = self.grid.face_average
        return np.transpose(np.array([[A @ G[:, a, b] for b in range(2)] for a in range(2)]), (2, 0, 1))

    def _X(self):
        """X = dE/du at the vertices (2, nV): the elastic part and the damage-gradient part."""
        g, V = self.grid, self.grid.cell_volumes
        cg = g.cell_gradient_of_vertices
        grad = self._cells["grad"]
        X = np.zeros((2, g.nvertices))
        for a in range(2):
            for b in range(2):
                X[a] -= cg[b].T @ (V * grad[:, 1 + 2 * a + b])
        Xd = self._damage_gradient_force()
        return X + Xd

    def _damage_gradient_force(self):
        """dE_dgrad/du (2, nV) of E_dgrad = kappa_c L_d sum_f A d b_nn (D d)^2 (interior faces)."""
        g, params = self.grid, self.params
        kl = params.kappa_c * params.L_d
        out = np.zeros((2, g.nvertices))
        if kl == 0.0:
            return out
        Dd = g.gradient @ np.asarray(self.d.value)
        w = kl * g.face_volumes * Dd**2 * self.interior
        cg = g.cell_gradient_of_vertices
        for a in range(2):
            for b in range(2):
                # dG_f,ab/du_a = -Avg Cg[b]
                out[a] -= cg[b].T @ (g.face_average.T @ (w * self._db_nn[:, a, b]))
        return out

    def _operators(self):
        """The constant matrices of the assembly, built once: ``Gmap`` (4N x 2nV) takes the
        displacement (u_x then u_y) to -d(G_ab) in the order k = 2a + b (G = I - Gmap u), the
        vertex-velocity blocks ``R`` (2nV x free faces) and their transpose, the divergence and
        gradient products of the mu and v rows."""
        if getattr(self, "_ops", None) is None:
            g = self.grid
            N, nV = g.ncells, g.nvertices
            cg = g.cell_gradient_of_vertices
            Z = sp.csr_matrix((N, nV))
            Gmap = sp.bmat([[cg[0], Z], [cg[1], Z], [Z, cg[0]], [Z, cg[1]]], format="csr")
            Sfree = sp.identity(g.nfaces, format="csr")[:, self.free]
            R = sp.vstack([self._Rv[0] @ Sfree, self._Rv[1] @ Sfree], format="csr")
            V = sp.diags(g.cell_volumes)
            keep = sp.diags(np.r_[0.0, np.ones(N - 1)])
            pin = sp.csr_matrix(([1.0], ([0], [0])), shape=(N, N))
            self._ops = dict(Gmap=Gmap, GmapT=Gmap.T.tocsr(), Sfree=Sfree, R=R, RT=R.T.tocsr(),
                             J_mu_v=(keep @ (V @ (g.divergence @ Sfree))).tocsr(),
                             J_v_mu=(-(Sfree.T @ g.divergence.T) @ V).tocsr(),
                             SfDvT=(Sfree.T @ g.divergence.T).tocsr(),
                             J_v_v=(Sfree.T @ self._S_damping @ Sfree).tocsr(), keep=keep, pin=pin)
        return self._ops

    @staticmethod
    def _cell_blocks(values, n_rows, n_cols, N):
        """A (n_rows N x n_cols N) matrix of diagonal blocks, block (k, l) = diag(values[:, k, l])."""
        k, l = np.meshgrid(np.arange(n_rows), np.arange(n_cols), indexing="ij")
        c = np.arange(N)
        rows = (k[..., None] * N + c).ravel()
        cols = (l[..., None] * N + c).ravel()
        vals = np.moveaxis(values, 0, -1).ravel()
        return sp.csr_matrix((vals, (rows, cols)), shape=(n_rows * N, n_cols * N))

    #: grids with at least this many cells across y are solved with the minimum-degree ordering
    #: of A^T + A and diagonal pivots (linalg.symmetric_order_lu): at 32^2 and 64^2 it fills
    #: 0.7 times COLAMD's entries and factors 1.5-2.2 times faster (docs/performance.md, "The 2D
    #: solid on square grids"); the quasi-1D N x 3 strips keep COLAMD, whose fill is small there
    SYMMETRIC_ORDER_FROM_NY = 8

    def _lu_solve(self, M, rhs):
        """The extended Newton system's solution by LU: COLAMD with partial pivoting on strips
        narrower than :attr:`SYMMETRIC_ORDER_FROM_NY`, else the symmetric ordering with
        diagonal pivots and two refinement steps, and COLAMD where that meets a zero pivot or
        leaves a residual above 1e-10 of the right-hand side."""
        return self._factorise(M)(rhs)

    def _factorise(self, M):
        """The solve function of :meth:`_lu_solve`'s factors of M (refined against M when they
        come from the symmetric ordering)."""
        plain, symmetric = self._factors(M)
        if not symmetric:
            return plain

        def solve(rhs):
            sol = plain(rhs)
            for _ in range(2):
                sol = sol + plain(rhs - M @ sol)
            if not np.all(np.isfinite(sol)) or np.max(np.abs(rhs - M @ sol)) > 1e-10 * max(np.max(np.abs(rhs)), 1e-300):
                return splu(M).solve(rhs)
            return sol
        return solve

    def _factors(self, M):
        """(solve, symmetric): the LU factors' solve of M by the ordering of :meth:`_lu_solve`
        (COLAMD on narrow strips and after a zero pivot), and whether it is the symmetric one."""
        self.factor_counts["factorisations"] += 1
        if self.grid.ny >= self.SYMMETRIC_ORDER_FROM_NY:
            try:
                return linalg.symmetric_order_lu(M).solve, True
            except RuntimeError:  # a zero pivot
                pass
        return splu(M).solve, False

    #: ``factorisation="reuse"``: the factors of an earlier sweep solve for the update while the
    #: updates shrink by at least this factor from sweep to sweep, and while the step is within
    #: :attr:`REUSE_DT_RATIO` of the factors' step; otherwise the sweep factorises afresh
    REUSE_CONTRACTION = 0.25
    REUSE_DT_RATIO = 2.0

    def _reuse_solve(self, M, rhs, x):
        """A chord (simplified Newton) sweep: x + F^-1 (rhs - M x) with the factors F of an
        earlier Newton matrix, the residual always the current one (so the converged state is
        the same); falls back to new factors of M when the update does not contract
        (:attr:`REUSE_CONTRACTION`) or dt has moved (:attr:`REUSE_DT_RATIO`)."""
        r = rhs - M @ x
        evolved = self._evolved_rows
        f = self._factor
        if f is not None and 1.0 / self.REUSE_DT_RATIO <= self._dt / f["dt"] <= self.REUSE_DT_RATIO:
            delta = f["solve"](r)
            size = float(np.max(np.abs(delta[evolved]))) if np.all(np.isfinite(delta)) else math.inf
            if size < math.inf and (self._reused_last is None or size <= self.REUSE_CONTRACTION * self._reused_last):
                self._reused_last = size
                self.factor_counts["reused"] += 1
                return x + delta
        # stale factors: the sweep's own (unrefined: later sweeps' matrices are not M), kept
        self._factor = {"solve": self._factors(M)[0], "dt": self._dt}
        delta = self._factor["solve"](r)
        self._reused_last = float(np.max(np.abs(delta[evolved])))
        return x + delta

    @property
    def _evolved_rows(self):
        """The Newton vector's rows of the evolved unknowns phi, d and u (the stepper's update
        norm), taken once."""
        if getattr(self, "_evolved_rows_cache", None) is None:
            sl = self.unknown_slices()
            self._evolved_rows_cache = np.r_[sl["phi"], sl["d"], sl["u_x"].start:sl["u_y"].stop]
        return self._evolved_rows_cache

    def _solve_extended(self, A, x, b):
        """Assemble the extension around FiPy's matrix A (rows and columns phi, mu_p, d) and solve."""
        g, ops = self.grid, self._operators()
        N, nF, nV = g.ncells, g.nfaces, g.nvertices
        V, Vu = g.cell_volumes, g.vertex_row_scale
        Vd, Vc = sp.diags(V), V[:, None, None]
        phi = np.asarray(self.phi.value)
        mu_p = np.asarray(self.mu_p.value)
        d = np.asarray(self.d.value)
        params = self.params
        c = self._cells
        hess = c["hess"]
        Dv, Grad, Avg = g.divergence, g.gradient, g.face_average
        VG = g.vertex_gradient
        free, Sfree, R, RT = self.free, ops["Sfree"], ops["R"], ops["RT"]
        Gmap, GmapT = ops["Gmap"], ops["GmapT"]
        diag = sp.diags
        phi_s_f = 1.0 - Avg @ phi
        k_f = Avg @ phi
        v, mu, u = self.v, self.mu, self.u
        u_flat = np.concatenate([u[0], u[1]])
        Gmu = Grad @ mu
        interior = self.interior.astype(float)
        # -- residuals at the iterate ---------------------------------------------------------
        w_full = -k_f * Gmu * interior + self.w_boundary
        r_phi_add = -V * (Dv @ (phi_s_f * v))
        r_mu = V * (Dv @ (v + w_full))
        r_mu[0] = mu[0]
        X = self._X()                                           # (2, nV)
        # d_a xi_b at the vertices, as (2nV x 2nV) blocks [a][b] of diagonals
        grad_u = [[VG[a] @ u[bb] for bb in range(2)] for a in range(2)]
        dxi = [[(1.0 if a == bb else 0.0) - grad_u[a][bb] for bb in range(2)] for a in range(2)]
        DXI = sp.bmat([[diag(dxi[a][bb]) for bb in range(2)] for a in range(2)], format="csr")
        Y = DXI @ np.concatenate([X[0], X[1]])
        force = phi_s_f * (Dv.T @ (V * mu_p)) + Sfree @ (RT @ Y) - Dv.T @ (V * mu) + self._S_damping @ v
        r_v = force[free]
        vv = R @ v[free]                                        # vertex velocities (2nV)
        vv2 = (vv[:nV], vv[nV:])
        wt = float(np.asarray(self._time_weight.value).ravel()[0])
        dt = self._dt
        history = np.concatenate([self._u_history[0], self._u_history[1]])
        u_old = np.concatenate([self.u_old[0], self.u_old[1]])
        advect = np.concatenate([sum(vv2[a] * grad_u[a][bb] for a in range(2)) for bb in range(2)])
        r_u = Vu * (wt * (u_flat - u_old) / dt - history - vv + advect)
        # -- Jacobian blocks --------------------------------------------------------------------
        Z = lambda m, n: sp.csr_matrix((m, n))
        nf = len(free)
        # phi rows (FiPy's): couplings to phi (through phi_s,f) and v
        J_phi_phi = Vd @ (Dv @ diag(v) @ Avg)
        J_phi_v = -Vd @ (Dv @ diag(phi_s_f) @ Sfree)
        # mu_p rows: d(V h)/du, h = de/dphi (FiPy's sign), through G = I - Gmap u
        J_mup_u = self._cell_blocks(Vc * hess[:, None, 0, 1:5], 1, 4, N) @ Gmap
        # d rows: the shape part of W^+ and of the reference-frame gradient term: the damage
        # equation is (2/kappa_c) dE/dd per cell, so its u-derivative is the transpose of
        # d(dE_dgrad/du)/dd
        Jphi = physics.jacobian(phi, params.phi0)
        aa = 4.0 * (1.0 - params.Theta) / params.kappa_c
        dW = c["dW_plus"]
        J_d_u = self._cell_blocks((V * aa * (1.0 - d) / Jphi)[:, None, None] * dW[:, None, 1:5], 1, 4, N) @ Gmap
        dXd_dd = self._damage_gradient_force_jacobian()
        J_d_u = J_d_u + (2.0 / params.kappa_c) * sp.hstack([dXd_dd[0].T, dXd_dd[1].T])
        # mu rows
        keep, pin = ops["keep"], ops["pin"]
        J_mu_phi = keep @ (-Vd @ (Dv @ diag(Gmu * interior) @ Avg))
        J_mu_mu = keep @ (-Vd @ (Dv @ diag(k_f * interior) @ Grad)) + pin
        J_mu_v = ops["J_mu_v"]
        # v rows: the force on each free face; X = -Gmap^T (V de/dG)
        H_GG = self._cell_blocks(Vc * hess[:, 1:5, 1:5], 4, 4, N)
        dX_du = (GmapT @ H_GG @ Gmap).tocsr()                  # (2nV x 2nV)
        dX_dphi = -(GmapT @ self._cell_blocks(Vc * hess[:, 1:5, None, 0], 4, 1, N))
        dX_dd = -(GmapT @ self._cell_blocks(Vc * hess[:, 1:5, None, 5], 4, 1, N))
        dX_dd = dX_dd + sp.vstack(dXd_dd)
        J_v_mup = (Sfree.T @ diag(phi_s_f) @ Dv.T) @ Vd
        J_v_phi = -(Sfree.T @ diag(Dv.T @ (V * mu_p)) @ Avg) + RT @ (DXI @ dX_dphi)
        J_v_d = RT @ (DXI @ dX_dd)
        # d(d_a xi_b)/du_b2 = -delta_b,b2 VG[a]: the rows a, columns b2 of -diag(X_b2) VG[a]
        XVG = sp.bmat([[-(diag(X[b2]) @ VG[a]) for b2 in range(2)] for a in range(2)], format="csr")
        J_v_u = RT @ (DXI @ dX_du + XVG)
        J_v_mu = ops["J_v_mu"]
        J_v_v = ops["J_v_v"]
        # u rows: V [wt/dt u - R v + (R v . grad) u]
        adv = sp.bmat([[diag(vv2[0]) @ VG[0] + diag(vv2[1]) @ VG[1], None],
                       [None, diag(vv2[0]) @ VG[0] + diag(vv2[1]) @ VG[1]]], format="csr")
        J_u_u = Vu * ((wt / dt) * sp.identity(2 * nV, format="csr") + adv)
        # d/dv of -R v + (R v . grad) u: rows bb, through the vertex velocity component a
        GU = sp.bmat([[diag(grad_u[0][0]), diag(grad_u[1][0])], [diag(grad_u[0][1]), diag(grad_u[1][1])]],
                     format="csr")
        J_u_v = Vu * ((GU - sp.identity(2 * nV, format="csr")) @ R)
        # -- the whole system ------------------------------------------------------------------------
        Aphi = A[:N], A[N:2 * N], A[2 * N:]
        row = lambda *blocks: sp.hstack(blocks, format="csr")
        top = sp.vstack([row(Aphi[0] + row(J_phi_phi, Z(N, 2 * N)), Z(N, N), J_phi_v, Z(N, 2 * nV)),
                         row(Aphi[1], Z(N, N), Z(N, nf), J_mup_u),
                         row(Aphi[2], Z(N, N), Z(N, nf), J_d_u)], format="csr")
        hand = sp.vstack([row(J_mu_phi, Z(N, N), Z(N, N), J_mu_mu, J_mu_v, Z(N, 2 * nV)),
                          row(J_v_phi, J_v_mup, J_v_d, J_v_mu, J_v_v, J_v_u),
                          row(Z(2 * nV, 4 * N), J_u_v, J_u_u)], format="csr")
        M = sp.vstack([top, hand]).tocsc()
        x_star = np.concatenate([phi, mu_p, d, mu, v[free], u_flat])
        add_cols = top - row(A, Z(3 * N, N + nf + 2 * nV))
        rhs_top = b + add_cols @ x_star - np.concatenate([r_phi_add, np.zeros(2 * N)])
        rhs_hand = hand @ x_star - np.concatenate([r_mu, r_v, r_u])
        rhs = np.concatenate([rhs_top, rhs_hand])
        sol = self._reuse_solve(M, rhs, x_star) if self.factorisation == "reuse" else self._lu_solve(M, rhs)
        self.mu = sol[3 * N:4 * N]
        vnew = np.zeros(nF)
        vnew[free] = sol[4 * N:4 * N + nf]
        self.v = vnew
        self.u = np.stack([sol[4 * N + nf:4 * N + nf + nV], sol[4 * N + nf + nV:]])
        self._last_system = (M, rhs, x_star)
        return sol[:3 * N]

    #: the unknowns of the Newton system, in order, with where each lives (:meth:`newton_matrix`)
    UNKNOWNS = (("phi", "cells"), ("mu_p", "cells"), ("d", "cells"), ("mu", "cells"), ("v", "free faces"),
                ("u_x", "vertices"), ("u_y", "vertices"))

    def unknown_slices(self):
        """{name: slice} of the unknowns (:data:`UNKNOWNS`) in the Newton system's vector."""
        g = self.grid
        size = {"cells": g.ncells, "free faces": len(self.free), "vertices": g.nvertices}
        out, start = {}, 0
        for name, where in self.UNKNOWNS:
            out[name] = slice(start, start + size[where])
            start += size[where]
        return out

    def newton_matrix(self, dt):
        """The Newton matrix (csc) of a backward Euler step of size dt from the current state,
        which is left as it was: one sweep is taken and undone.  For the linear stability of
        a state (:mod:`cavities.analysis.discrete_stability`)."""
        saved, t = self.get_state(), getattr(self, "time", 0.0)
        # the sweep's solve must not touch the factors a run reuses, nor their counts
        kept = (self.factorisation, self._factor, self._reused_last, dict(self.factor_counts))
        self.factorisation = "every-sweep"
        self.set_history(1.0)
        self.update_old()
        self.set_time(t + dt, dt)
        try:
            self.sweep(dt, self._solver)
            return self._last_system[0].tocsc()
        finally:
            self.factorisation, self._factor, self._reused_last, self.factor_counts = kept
            self.set_state(saved)
            self.set_time(t)
            self._update_cells()

    def _damage_gradient_force_jacobian(self):
        """d(dE_dgrad/du)/dd (2, nV x N)."""
        g, params = self.grid, self.params
        kl = params.kappa_c * params.L_d
        N = g.ncells
        if kl == 0.0:
            return [sp.csr_matrix((g.nvertices, N))] * 2
        Dd = g.gradient @ np.asarray(self.d.value)
        cg = g.cell_gradient_of_vertices
        w = 2.0 * kl * g.face_volumes * Dd * self.interior
        return [-sum(cg[bb].T @ g.face_average.T @ sp.diags(w * self._db_nn[:, a, bb]) @ g.gradient for bb in range(2))
                for a in range(2)]

    # -- output and the energy law ----------------------------------------------------------------
    def local_energy(self):
        return self._cells_now()["e"]

    def _cells_now(self):
        return self.cell.evaluate(np.asarray(self.phi.value), self._G(), np.asarray(self.d.value))

    def energy(self):
        g, params = self.grid, self.params
        phi, d = np.asarray(self.phi.value), np.asarray(self.d.value)
        local = float(np.sum(g.cell_volumes * self._cells_now()["e"]))
        grad = self.gradient_energy.energy({"phi": phi})
        b_nn = g.normal_stretch(self._face_G(self._G()))[0]
        Dd = g.gradient @ d
        dgrad = params.kappa_c * params.L_d * float(np.sum(g.face_volumes * b_nn * Dd**2 * self.interior))
        return local + grad + dgrad

    def dissipation(self):
        """The Darcy dissipation, sum over interior faces of A d phi_f |grad mu|^2 (= A d |w|^2 /
        phi_f), and the velocity-defect damping v . (eta V S^T S) v."""
        g = self.grid
        k_f = g.face_average @ np.asarray(self.phi.value)
        Gmu = g.gradient @ self.mu
        darcy = float(np.sum(g.face_volumes * k_f * Gmu**2 * self.interior))
        return darcy + float(self.v @ (self._S_damping @ self.v))

    def boundary_power(self):
        """The work of the liquid driven through the boundary: sum_f A w mu over the faces where
        it enters minus the same where it leaves (the liquid enters and leaves at its cell's
        potential; w is the flux along the face's normal, which points into the domain on the
        lower faces and out of it on the upper ones)."""
        g = self.grid
        minus, _ = g.face_cells   # the one cell of a boundary face
        sign = np.where(g.lower_boundary_faces, 1.0, -1.0) * g.boundary_faces
        return float(np.sum(sign * g.face_areas * self.w_boundary * self.mu[minus]))

    def stresses(self):
        """The effective stress (A.31) of every cell (N, 2, 2)."""
        phi, d = np.asarray(self.phi.value), np.asarray(self.d.value)
        F = deformation(physics.jacobian(phi, self.params.phi0), self._G())
        g = physics.degradation(d, self.params.Theta)
        return self.cell.law.cauchy(F, g)

    def fields(self):
        phi, d = np.array(self.phi.value), np.array(self.d.value)
        s = self.stresses()
        tr, det = s[:, 0, 0] + s[:, 1, 1], s[:, 0, 0] * s[:, 1, 1] - s[:, 0, 1] ** 2
        half = np.sqrt(np.maximum(0.25 * tr**2 - det, 0.0))
        avg = self.grid.cell_average_of_vertices
        return {"phi": phi, "d": d, "sigma": s[:, 0, 0], "sigma_yy": s[:, 1, 1], "sigma_xy": s[:, 0, 1],
                "sigma_1": 0.5 * tr + half, "sigma_2": 0.5 * tr - half,
                "u_x": avg @ self.u[0], "u_y": avg @ self.u[1], "mu_l": self.mu.copy()}

    def volume_mismatch(self):
        """max |J_xi - J_phi| / J_phi over the cells: how far the reference map's volume has drifted
        from the porosity's (zero in 1D and for y-invariant states)."""
        Jphi = physics.jacobian(np.asarray(self.phi.value), self.params.phi0)
        Jxi = 1.0 / np.linalg.det(self._G())
        return float(np.max(np.abs(Jxi - Jphi) / Jphi))

    def totals(self):
        out = {"solid": self.domain.integrate(1.0 - np.asarray(self.phi.value)), "volume_mismatch": self.volume_mismatch()}
        if self.factorisation == "reuse":   # the sweeps so far: how many factorised, how many reused factors
            out.update(self.factor_counts)
        return out

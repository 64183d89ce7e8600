"""The linear algebra of the 2D solvers, on SciPy matrices (no FiPy): a symmetric-ordering LU with
iterative refinement, the exact Schur-complement reduction of a coupled Cahn-Hilliard pair and
its factored AMG preconditioner.  :mod:`cavities.fipy_fast` adapts them to FiPy's solver
interface (``_solve_``, the one place where FiPy's private code is overridden) and
:mod:`cavities.solvers` names them (``--solver``)."""
from __future__ import annotations

import contextlib

import numpy as np
import scipy.sparse as sp


@contextlib.contextmanager
def seeded_numpy_random(seed=0):
    """numpy's global random generator seeded for the block, then restored: pyamg estimates the
    spectral radius that sets its prolongation smoother from a random start
    (``np.random.rand``), so unseeded hierarchies, and the runs that use them, differ in the
    last bits from one run to the next."""
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        yield
    finally:
        np.random.set_state(state)


def symmetric_order_lu(L):
    """SuperLU factors of ``L`` with a minimum-degree ordering of A^T + A and diagonal pivots
    (on a 2D grid the factors of the coupled Cahn-Hilliard pair hold half the entries of
    COLAMD with partial pivoting, which lets the pivoting undo the ordering; about 3x faster,
    docs/performance.md, "2D").  A zero pivot raises, as LU does for a singular matrix."""
    from scipy.sparse.linalg import splu
    return splu(L.asformat("csc"), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, relax=1, panel_size=10)


def cahn_hilliard_blocks(A):
    """(Acc, G, Hneg, W) of a coupled Cahn-Hilliard pair, the system of one conserved field c
    and its potential mu with a diagonal, positive mu-mu block W (:class:`SchurAMG`), or None for
    a matrix of another shape (the three-field Darcy system, 1D)."""
    n = A.shape[0] // 2
    if A.shape[0] == 2 * n and n:
        W = A[n:, n:]
        if (W - sp.diags(W.diagonal())).count_nonzero() == 0 and np.all(W.diagonal() > 0):
            return A[:n, :n], A[:n, n:], A[n:, :n], W.diagonal()
    return None


def factored_cahn_hilliard_preconditioner(Acc, G, Hneg, W):
    """The two second-order M-matrices E_1 = sqrt(D W) + s G and E_2 = sqrt(D W) + kappa K/s
    whose product E_1 W^-1 E_2 approximates the Schur complement of a Cahn-Hilliard pair
    (:class:`SchurAMG`), from its blocks: Acc (D + Newton terms), G (the mobility stiffness),
    Hneg (-(kappa K + f'' W)) and the diagonal W.  G and kappa K enter with zero row sums (their
    Laplacian parts), so f'' and the Newton terms are left out."""
    kK = -(Hneg - sp.diags(Hneg.diagonal()))               # kappa K's off-diagonal part ...
    kK = (kK - sp.diags(np.asarray(kK.sum(axis=1)).ravel())).tocsr()  # ... with zero row sums
    Gs = (G - sp.diags(np.asarray(G.sum(axis=1)).ravel())).tocsr()    # G with zero row sums
    root = np.sqrt(np.abs(Acc.diagonal()) * W)
    s = np.sqrt(max(kK.diagonal().mean(), 1e-300) / max(Gs.diagonal().mean(), 1e-300))
    return (sp.diags(root) + s * Gs).tocsr(), (sp.diags(root) + kK / s).tocsr()


class SchurAMG:
    """GMRES with an algebraic-multigrid preconditioner for a coupled Cahn-Hilliard pair on a
    mesh of dimension > 1 (``--solver schur-amg``, through
    :class:`cavities.fipy_fast.SchurAMGSolver`): the system of one conserved field c and its
    potential mu,

        [ D + N   G ] [c ]   [r_c]     D: the transient diagonal, N: Newton convection terms,
        [ -H      W ] [mu] = [r_mu]    G: the mobility stiffness, W: diagonal (cell volumes),
                                       H: kappa K + F W (K the stiffness, F = diag f''),

    is reduced exactly to c by the diagonal W (the Schur complement S = D + N + G W^-1 H, a
    13-point operator), S is solved with GMRES, then mu = W^-1 (r_mu + H c).  The preconditioner
    is S without the Newton and f'' parts, factored into two second-order operators,
    P = E_1 W^-1 E_2 with E_1 = sqrt(D W) + s G and E_2 = sqrt(D W) + (kappa K)/s (its cross
    terms are the error: the eigenvalues of P^-1 (D + G W^-1 kappa K) lie in [1/2, 1] for
    commuting parts), each E inverted by one V-cycle of pyamg's smoothed aggregation; s balances
    the two (sqrt of the ratio of their mean diagonals).  The hierarchies are kept while the
    operators' diagonals stay within 20 % of those they were built for (it is only a
    preconditioner).  A matrix of another shape (not 2N with a diagonal W: the three-field
    Darcy system, 1D) goes to the symmetric LU instead (:func:`cahn_hilliard_blocks` returns None).
    ``rtol``: GMRES's tolerance relative to the reduced right-hand side; a solve that does not
    reach it in ``restart`` x ``maxiter`` iterations is done by LU, and so are the next
    ``lu_after_failure`` solves (none since the restarts made failures rare: at 256^2 each LU
    solve costs as much as ten GMRES ones; ``stats`` counts them).  After GMRES, c is shifted by the
    constant that makes the residual sum to zero (the row sum of the field's equation is its
    total balance: the flux terms' columns sum to zero), so the field is conserved to round-off
    whatever ``rtol``.  The V-cycles smooth by one forward Gauss-Seidel sweep down and one
    backward sweep up (symmetric, half pyamg's default work for 10-20 % more iterations)."""

    rtol = 1e-8
    restart = 60
    #: restart cycles: scipy's GMRES stops a cycle when the preconditioned residual is small and
    #: checks the true one only at its end, so one cycle often ends a hair above rtol
    maxiter = 4
    reuse = 0.2

    def __init__(self):
        self._amg = None

    def solve(self, blocks, x, b):
        """Solve the pair for x = (c, mu) from the start ``x`` and right-hand side ``b``; returns
        (x, GMRES iterations, residual norm), or (None, iterations, None) when GMRES did not
        converge (the caller solves by LU then)."""
        from scipy.sparse.linalg import LinearOperator, gmres
        Acc, G, Hneg, W = blocks
        n = len(W)
        Winv = 1.0 / W
        S = (Acc - G @ sp.diags(Winv) @ Hneg).tocsr()
        r_c, r_mu = b[:n], b[n:]
        rhs = r_c - G @ (Winv * r_mu)
        E1, E2 = factored_cahn_hilliard_preconditioner(Acc, G, Hneg, W)
        h1, h2 = self._hierarchies(E1, E2)
        precondition = LinearOperator((n, n), matvec=lambda r: h2.solve(W * h1.solve(r, maxiter=1, tol=1e-30),
                                                                            maxiter=1, tol=1e-30))
        iterations = [0]
        c, info = gmres(S, rhs, x0=x[:n].copy(), M=precondition, rtol=self.rtol, atol=0.0, restart=self.restart,
                        maxiter=self.maxiter, callback=lambda rk: iterations.__setitem__(0, iterations[0] + 1),
                        callback_type="pr_norm")
        if info != 0:
            return None, iterations[0], None
        r = rhs - S @ c
        row_sums = np.asarray(S.sum(axis=1)).ravel()  # S 1: what a uniform shift of c adds
        total = row_sums.sum()                          # 1^T S 1
        if total != 0.0:
            shift = r.sum() / total
            c += shift
            r -= shift * row_sums
        x[:n] = c
        x[n:] = Winv * (r_mu - Hneg @ c)
        return x, iterations[0], float(np.linalg.norm(r))

    def _hierarchies(self, E1, E2):
        import pyamg
        old = self._amg
        d1, d2 = E1.diagonal(), E2.diagonal()
        if old is not None and len(old[0]) == len(d1) and \
                np.max(np.abs(d1 / old[0] - 1)) < self.reuse and np.max(np.abs(d2 / old[1] - 1)) < self.reuse:
            return old[2], old[3]
        kw = dict(symmetry="symmetric", max_coarse=500, presmoother=("gauss_seidel", {"sweep": "forward"}),
                  postsmoother=("gauss_seidel", {"sweep": "backward"}))
        with seeded_numpy_random():
            h1 = pyamg.smoothed_aggregation_solver(E1, **kw)
            h2 = pyamg.smoothed_aggregation_solver(E2, **kw)
        self._amg = (d1, d2, h1, h2)
        return h1, h2

"""The linear stability of a state of a discretised model, from its own Newton matrix.

A model whose backward Euler step solves M(dt) x_{n+1} = (B/dt) x_n + ... with
M(dt) = K + B/dt (K the Jacobian of the steady residual, B the transient terms' weights, zero
on the algebraic rows: potentials, pressure, force balance) is, linearised about a state, the
semi-discrete system B dx/dt = -K x.  Its modes grow as exp(lambda t) with

    -K x = lambda B x,

and backward Euler multiplies a mode by z = 1/(1 - lambda dt) per step: for a growing mode
(lambda > 0) that is e^(lambda dt) for small steps, and far more where lambda dt is near 1 (a
step of dt = 1/lambda "resonates"), less than 1 beyond 2/lambda (large steps damp growing
modes).  So a growth measured in a run, divided among its steps, says which lambda it is only
through this factor (docs/model-2d.md, "The damaged annulus's unstable modes").

K and B are separated from two Newton matrices of the same state, M(dt1) and M(dt2) (exact:
M is affine in 1/dt), and the lambda nearest a shift sigma are the eigenvalues of largest
modulus of T = M(1/sigma)^-1 B sigma (z for the step 1/sigma), by ARPACK.  The model provides
``newton_matrix(dt)`` (:meth:`cavities.models.solid2d.LiquidSolid2DModel.newton_matrix`)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse.linalg import ArpackNoConvergence, LinearOperator, eigs, splu


@dataclass
class Modes:
    """The modes found near a shift: growth rates ``rates`` (lambda, complex), the backward
    Euler factors ``factors`` (z) of the step 1/shift, and the eigenvectors ``vectors`` (columns,
    in the model's Newton-vector order), largest |z| first."""

    shift: float
    rates: np.ndarray
    factors: np.ndarray
    vectors: np.ndarray

    def largest_rate(self):
        return float(np.max(self.rates.real))


def split_matrix(model, dt1=1.0, dt2=0.5):
    """(K, B) of the model's Newton matrix M(dt) = K + B/dt at its current state."""
    M1, M2 = model.newton_matrix(dt1), model.newton_matrix(dt2)
    B = ((M1 - M2) / (1.0 / dt1 - 1.0 / dt2)).tocsc()
    B.eliminate_zeros()
    K = (M1 - B / dt1).tocsc()
    return K, B


def modes_near(K, B, shift, k=8, tol=1e-8, maxiter=3000):
    """The k modes of -K x = lambda B x of largest backward Euler factor at the step 1/shift,
    i.e. with lambda nearest ``shift`` in the sense of |1/(1 - lambda/shift)|."""
    if not shift > 0.0:
        raise ValueError(f"shift = {shift!r} must be positive (it is 1/dt of the step whose factors are computed)")
    dt = 1.0 / shift
    lu = splu((K + B * shift).tocsc())
    T = LinearOperator(K.shape, matvec=lambda x: lu.solve(B @ x) * shift, dtype=float)
    try:
        z, vectors = eigs(T, k=k, which="LM", tol=tol, maxiter=maxiter)
    except ArpackNoConvergence as err:  # the converged ones (clustered factors near 1 converge slowly)
        z, vectors = err.eigenvalues, err.eigenvectors
    order = np.argsort(-np.abs(z))
    z, vectors = z[order], vectors[:, order]
    return Modes(shift, (1.0 - 1.0 / z) / dt, z, vectors)


def backward_euler_factor(rate, dt):
    """z = 1/(1 - lambda dt): what a backward Euler step of size dt multiplies a mode by."""
    return 1.0 / (1.0 - rate * dt)

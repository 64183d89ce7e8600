"""The local free energy of a cell of the deforming skeleton, and its first and second derivatives:
the volume change is the porosity's, J = (1 - phi0)/(1 - phi) (2.44), conserved by the transport,
and the shape is the reference map's, G = grad xi (xi = x - u_s the solid's reference position):

    F = G^-1 r^P,   r = J det G,     det F = J,     F = G^-1 when det G = 1/J

(:func:`deformation`: the volume mismatch r put along the most deformed direction), so the
deformation gradient (2.2) is recovered wherever the two descriptions agree (they do exactly in
1D and for a y-invariant state, and the model reports where they drift apart).  With the split
law (:class:`cavities.physics.NeoHookean`) and the degradation g(d) of (2.22b),

    e(phi, G, d) = [g(d) W^+(F) + W^-(F) + kappa_c d^2/4] / J + m psi_mix(0, phi),

per unit current volume: the elastic energy (2.22a), the local damage energy (2.23) and (with the
liquid-solid scene's ``mixing`` weight m) the mixing energy (2.20) without gas.  The variables of
a cell, in the order of every gradient and Hessian here: z = (phi, G_00, G_01, G_10, G_11, d).
No FiPy."""
from __future__ import annotations

import numpy as np

from .. import physics
from . import hyperdual as hd

def adjugate(G):
    out = np.empty_like(G)
    out[..., 0, 0], out[..., 0, 1] = G[..., 1, 1], -G[..., 0, 1]
    out[..., 1, 0], out[..., 1, 1] = -G[..., 1, 0], G[..., 0, 0]
    return out


#: k of the volume correction's weights in :func:`deformation`: the correction is isotropic while
#: k |log det C| (x1 - x2)/(x1 + x2) is well below 1 and along the most deformed direction above
VOLUME_CORRECTION_SHARPNESS = 100.0


def _deformation_components(J, G00, G01, G10, G11):
    """F = G^-1 r^P of :func:`deformation`, component by component, in any arithmetic that has
    +, *, / and the functions of :mod:`.hyperdual` (numpy arrays or hyper-dual numbers)."""
    k = VOLUME_CORRECTION_SHARPNESS
    det = G00 * G11 - G01 * G10
    A00, A01, A10, A11 = G11 / det, -1.0 * G01 / det, -1.0 * G10 / det, G00 / det   # G^-1
    C00, C01, C11 = A00 * A00 + A10 * A10, A00 * A01 + A10 * A11, A01 * A01 + A11 * A11
    r = J * det                                  # J / J_xi
    D00 = 0.5 * (C00 - C11)                      # dev C = [[D00, C01], [C01, -D00]]
    s = 4.0 * (D00 * D00 + C01 * C01)            # (x1 - x2)^2, the squared eigenvalue gap of C
    # P = I/2 + psi dev C: the weight 1/2 + psi (x_a - x_b)/2 on C's eigenvector a, with
    # psi (x1 - x2) = z / sqrt(1 + z^2), z = k log(det C) (x1 - x2)/tr C: the weights are 1/2 where
    # the stretches meet or the volume is kept, and tend to 1 on the stretch farther from 1
    a = -2.0 * k * hd.log(det) / (C00 + C11)     # k log(det C) / tr C
    psi = a / hd.sqrt(1.0 + a * a * s)
    lr = hd.log(r)
    w = 0.25 * lr * lr * psi * psi * s           # q^2, r^P = sqrt(r) [cosh q I + (sinh q / q) lr psi dev C]
    cosh_q = hd.even(w, [1.0, 1 / 2, 1 / 24, 1 / 720, 1 / 40320], lambda x: hd.cosh(hd.sqrt(x)), 1e-4)
    sinhc_q = hd.even(w, [1.0, 1 / 6, 1 / 120, 1 / 5040, 1 / 362880],
                      lambda x: hd.sinh(hd.sqrt(x)) / hd.sqrt(x), 1e-4)
    root = hd.sqrt(r)
    c = sinhc_q * lr * psi
    Q00, Q01, Q11 = root * (cosh_q + c * D00), root * (c * C01), root * (cosh_q - c * D00)
    return [A00 * Q00 + A01 * Q01, A00 * Q01 + A01 * Q11, A10 * Q00 + A11 * Q01, A10 * Q01 + A11 * Q11]


def _as_hyperdual_free(function):
    """Evaluate a component function on plain arrays (hyper-duals with zero parts)."""
    def value(*args):
        out = function(*(hd.HyperDual(np.asarray(a, float)) for a in args))
        return [o.a for o in out]
    return value


def deformation(J, G):
    """The deformation gradient of a cell with volume ratio J (the porosity's) and reference-map
    gradient G: F = G^-1 r^P, r = J det G = J/J_xi, P = I/2 + psi dev(C), C = G^-T G^-1 (the
    weights of :func:`_deformation_components`, k = :data:`VOLUME_CORRECTION_SHARPNESS`).
    det F = J; F = G^-1 when the two volumes agree (r = 1).  Where they do not (a Newton iterate,
    or the discretisation's drift), the mismatch goes isotropically where the stretches meet and
    along the most deformed direction where they differ: a y-invariant state,
    G = diag(1/J_xi, 1), has F = diag(J, 1) up to a transverse stretch of order
    (r - 1)/(k log J)^2, so that the split does not see the mismatch as a transverse stretch
    (docs/model-2d.md).  Objective (F(J, G R^T) = R F(J, G)) and smooth in (J, G)."""
    G = np.asarray(G, float)
    J = np.broadcast_to(np.asarray(J, float), G.shape[:-2])
    F00, F01, F10, F11 = _as_hyperdual_free(_deformation_components)(J, G[..., 0, 0], G[..., 0, 1],
                                                                     G[..., 1, 0], G[..., 1, 1])
    return np.stack([np.stack([F00, F01], -1), np.stack([F10, F11], -1)], -2)


def deformation_derivatives(J, G):
    """F of :func:`deformation` and its first and second derivatives in y = (J, G_00, G_01, G_10,
    G_11), exact (hyper-dual numbers): ``F`` (..., 2, 2), ``dF`` (..., 5, 2, 2), ``d2F``
    (..., 5, 5, 2, 2)."""
    G = np.asarray(G, float)
    J = np.broadcast_to(np.asarray(J, float), G.shape[:-2])
    y = np.stack([J, G[..., 0, 0], G[..., 0, 1], G[..., 1, 0], G[..., 1, 1]])
    values, first, second = hd.derivatives(_deformation_components, y)
    shape = J.shape
    F = np.moveaxis(values, 0, -1).reshape(shape + (2, 2))
    dF = np.moveaxis(first, (0, 1), (-1, -2)).reshape(shape + (5, 2, 2))
    d2F = np.moveaxis(second, (0, 1, 2), (-1, -3, -2)).reshape(shape + (5, 5, 2, 2))
    return F, dF, d2F


class CellEnergy:
    """e(phi, G, d) of the module docstring for the Parameters ``params`` and the mixing weight
    ``mixing``; :meth:`evaluate` gives it with its gradient and Hessian in z."""

    def __init__(self, params, mixing=0.0):
        self.params, self.mixing = params, float(mixing)
        self.law = physics.skeleton(params)

    def _of_J(self, J, G, d):
        """The energy per current volume in (J, G, d): value (...), gradient (..., 6) and
        Hessian (..., 6, 6), in y = (J, G_00, G_01, G_10, G_11, d); and W^+ with its gradient in
        (J, G) (the damage equation's driving energy)."""
        params = self.params
        F, dF, d2F = deformation_derivatives(J, G)
        (Wp, Wm), (Pp, Pm), (Ap, Am) = self.law.energies(F), self.law.piola(F), self.law.tangent(F)

        def derivs(W, P, A):
            grad = np.einsum("...ij,...mij->...m", P, dF)
            hess = (np.einsum("...mij,...ijkl,...nkl->...mn", dF, A, dF)
                    + np.einsum("...ij,...mnij->...mn", P, d2F))
            return W, grad, hess

        Wp, gWp, hWp = derivs(Wp, Pp, Ap)
        Wm, gWm, hWm = derivs(Wm, Pm, Am)
        g = physics.degradation(d, params.Theta)
        dg = physics.ddegradation(d, params.Theta)
        ddg = 2.0 * (1.0 - params.Theta)
        kc = params.kappa_c
        # psi(J, G, d) = g W^+ + W^- + kappa_c d^2 / 4, then e = psi / J
        psi = g * Wp + Wm + 0.25 * kc * d**2
        gpsi = np.zeros(J.shape + (6,))
        gpsi[..., :5] = g[..., None] * gWp + gWm
        gpsi[..., 5] = dg * Wp + 0.5 * kc * d
        hpsi = np.zeros(J.shape + (6, 6))
        hpsi[..., :5, :5] = g[..., None, None] * hWp + hWm
        hpsi[..., :5, 5] = hpsi[..., 5, :5] = dg[..., None] * gWp
        hpsi[..., 5, 5] = ddg * Wp + 0.5 * kc
        e = psi / J
        ge = gpsi / J[..., None]
        ge[..., 0] -= psi / J**2
        he = hpsi / J[..., None, None]
        he[..., 0, :] -= gpsi / J[..., None] ** 2
        he[..., :, 0] -= gpsi / J[..., None] ** 2
        he[..., 0, 0] += 2.0 * psi / J**3
        return e, ge, he, Wp, gWp, hWp

    def evaluate(self, phi, G, d):
        """``{"e", "grad", "hess", "W_plus", "dW_plus"}`` in z = (phi, G_00, G_01, G_10, G_11, d):
        the energy per current volume, its gradient (..., 6) and Hessian (..., 6, 6), W^+ and its
        gradient in z (zero in d) for the damage equation."""
        params = self.params
        phi, d = np.asarray(phi, float), np.asarray(d, float)
        s0 = 1.0 - params.phi0
        J = physics.jacobian(phi, params.phi0)
        dJ, d2J = J**2 / s0, 2.0 * J**3 / s0**2   # dJ/dphi, d2J/dphi2
        e, ge, he, Wp, gWp, _ = self._of_J(J, G, d)
        # (J, ...) -> (phi, ...)
        grad = ge.copy()
        grad[..., 0] = dJ * ge[..., 0]
        hess = he.copy()
        hess[..., 0, :] = dJ[..., None] * he[..., 0, :]
        hess[..., :, 0] = dJ[..., None] * he[..., :, 0]
        hess[..., 0, 0] = dJ**2 * he[..., 0, 0] + d2J * ge[..., 0]
        dW = np.zeros(J.shape + (6,))
        dW[..., :5] = gWp
        dW[..., 0] = dJ * gWp[..., 0]
        if self.mixing:
            mix = physics.mixing_energy_derivatives(np.zeros_like(phi), phi, params)
            e = e + self.mixing * physics.mixing_energy(np.zeros_like(phi), phi, params)
            grad[..., 0] += self.mixing * mix["phi"]
            hess[..., 0, 0] += self.mixing * mix["phi", "phi"]
        return {"e": e, "grad": grad, "hess": hess, "W_plus": Wp, "dW_plus": dW}


def shape_stretch(G, axis):
    """b_nn = (F_bar F_bar^T)_nn of the unimodular shape F_bar = adj(G)/sqrt(det G) along
    ``axis`` (0: x, 1: y), and its gradient in G (..., 2, 2): the factor of the damage-gradient
    energy's normal part (|grad_0 d|^2 / J = grad d . (B/J) grad d, B = F F^T = J F_bar F_bar^T).
    With G = diag(1/J, 1) (1D) it is J along x."""
    G = np.asarray(G, float)
    det = G[..., 0, 0] * G[..., 1, 1] - G[..., 0, 1] * G[..., 1, 0]
    adj = adjugate(G)
    row = adj[..., axis, :]
    num = np.sum(row * row, axis=-1)
    value = num / det
    # d num/dG: row of adj: axis 0: (G11, -G01); axis 1: (-G10, G00)
    dnum = np.zeros(G.shape)
    if axis == 0:
        dnum[..., 1, 1], dnum[..., 0, 1] = 2.0 * G[..., 1, 1], 2.0 * G[..., 0, 1]
    else:
        dnum[..., 1, 0], dnum[..., 0, 0] = 2.0 * G[..., 1, 0], 2.0 * G[..., 0, 0]
    cof = np.swapaxes(adj, -1, -2)
    grad = dnum / det[..., None, None] - (num / det**2)[..., None, None] * cof
    return value, grad

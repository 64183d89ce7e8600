"""The local free energy of a cell of the deforming skeleton, and its first and second derivatives:
the volume change is the porosity's, J = (1 - phi0)/(1 - phi) (2.44), conserved by the transport,
and the shape is the reference map's, G = grad xi (xi = x - u_s the solid's reference position):

    F = sqrt(J / det G) adj(G),     det F = J,     F = G^-1 when det G = 1/J,

so the deformation gradient (2.2) is recovered wherever the two descriptions agree (they do exactly
in 1D and for a y-invariant state, and the model reports where they drift apart).  With the split
law (:class:`cavities.physics.NeoHookean`) and the degradation g(d) of (2.22b),

    e(phi, G, d) = [g(d) W^+(F) + W^-(F) + kappa_c d^2/4] / J + m psi_mix(0, phi),

per unit current volume: the elastic energy (2.22a), the local damage energy (2.23) and (with the
liquid-solid scene's ``mixing`` weight m) the mixing energy (2.20) without gas.  The variables of
a cell, in the order of every gradient and Hessian here: z = (phi, G_00, G_01, G_10, G_11, d).
No FiPy."""
from __future__ import annotations

import numpy as np

from .. import physics
from ..physics import adjugate

#: d adj(G)/dG and d cof(G)/dG of a 2x2 G (both linear in G): adj = [[G11, -G01], [-G10, G00]],
#: cof = adj^T = d det G/dG
_ADJ = np.zeros((2, 2, 2, 2))
_ADJ[0, 0, 1, 1], _ADJ[0, 1, 0, 1], _ADJ[1, 0, 1, 0], _ADJ[1, 1, 0, 0] = 1.0, -1.0, -1.0, 1.0
_COF = np.transpose(_ADJ, (1, 0, 2, 3))


def deformation(J, G):
    """F = sqrt(J/det G) adj(G) of cells with volume ratio J and reference-map gradient G."""
    G = np.asarray(G, float)
    det = G[..., 0, 0] * G[..., 1, 1] - G[..., 0, 1] * G[..., 1, 0]
    return np.sqrt(J / det)[..., None, None] * adjugate(G)


def deformation_derivatives(J, G):
    """F and its first and second derivatives in y = (J, G_00, G_01, G_10, G_11):
    ``F`` (..., 2, 2), ``dF`` (..., 5, 2, 2), ``d2F`` (..., 5, 5, 2, 2)."""
    G = np.asarray(G, float)
    J = np.asarray(J, float)
    det = G[..., 0, 0] * G[..., 1, 1] - G[..., 0, 1] * G[..., 1, 0]
    s = np.sqrt(J / det)
    adj = adjugate(G)
    cof = np.swapaxes(adj, -1, -2)
    shape = J.shape
    # ds/dy, d2s/dy dy
    ds = np.zeros(shape + (5,))
    ds[..., 0] = s / (2.0 * J)
    ds[..., 1:] = (-s / (2.0 * det))[..., None] * cof.reshape(shape + (4,))
    cof4 = cof.reshape(shape + (4,))
    d2s = np.zeros(shape + (5, 5))
    d2s[..., 0, 0] = -s / (4.0 * J**2)
    d2s[..., 0, 1:] = d2s[..., 1:, 0] = (-s / (4.0 * J * det))[..., None] * cof4
    d2s[..., 1:, 1:] = ((3.0 * s / (4.0 * det**2))[..., None, None] * cof4[..., :, None] * cof4[..., None, :]
                        - (s / (2.0 * det))[..., None, None] * _COF.reshape(4, 4))
    dadj = np.zeros((5, 2, 2))
    dadj[1:] = np.transpose(_ADJ, (2, 3, 0, 1)).reshape(4, 2, 2)
    F = s[..., None, None] * adj
    dF = ds[..., :, None, None] * adj[..., None, :, :] + s[..., None, None, None] * dadj
    d2F = (d2s[..., :, :, None, None] * adj[..., None, None, :, :]
           + ds[..., :, None, None, None] * dadj[None, :, :, :]
           + ds[..., None, :, None, None] * dadj[:, None, :, :])
    return F, dF, d2F


class CellEnergy:
    """e(phi, G, d) of the module docstring for the Parameters ``params``, the mixing weight
    ``mixing`` and the split's blend ``split_band`` (:attr:`cavities.physics.NeoHookean.split_band`);
    :meth:`evaluate` gives it with its gradient and Hessian in z."""

    def __init__(self, params, mixing=0.0, split_band=0.0):
        self.params, self.mixing = params, float(mixing)
        self.law = physics.skeleton(params, split_band)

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

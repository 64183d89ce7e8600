"""The free energy of the model and everything derived from it, written once.

All functions take numpy arrays (or scalars) of the *true* volume fractions and
return arrays; the FiPy models, the linear stability analysis and the reduced
models all import them from here.  Partial derivatives are given in closed form
for the Newton linearisation of the models (checked against finite differences
in ``tests/test_physics.py``).

Notation: ``phi_g`` gas fraction, ``phi`` porosity, ``phi_l = phi - phi_g``,
``phi_s = 1 - phi``; ``d`` damage; ``params`` a :class:`~cavities.parameters.Parameters`.
Equation numbers refer to the thesis.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import optimize

# ---------------------------------------------------------------------------
# Mechanics: (2.41)-(2.44), (2.22b)
# ---------------------------------------------------------------------------


def jacobian(phi, phi0):
    """J = (1 - phi_0)/(1 - phi), the ratio of current to reference volume (2.44)."""
    return (1.0 - phi0) / (1.0 - phi)


def djacobian_dphi(phi, phi0):
    return (1.0 - phi0) / (1.0 - phi) ** 2


def porosity_from_jacobian(J, phi0):
    """Inverse of (2.44)."""
    return 1.0 - (1.0 - phi0) / J


@dataclass(frozen=True)
class NeoHookean:
    """The skeleton's elastic law, written once: the neo-Hookean strain energy (A.1) in the
    principal stretches, W = (G/2) sum_i (lambda_i^2 - 1 - 2 log lambda_i) + (Lambda/2)(log J)^2,
    dimensionless by E_mix (G = 1/D, Lambda = varsigma/D), and its split into a tensile part W^+
    (the stretches above 1, J above 1) and a compressive part W^- (A.2)-(A.3), so that
    W^+ + W^- = W.  :meth:`skeleton` makes it from the Parameters.

    Uniaxially, F = diag(J, 1, 1) (A.9), everything is a function of J: :meth:`energy_1d`
    (W_el^0, (2.43)), :meth:`stress_1d` (sigma'_0 = dW/dJ, (A.14)), :meth:`stiffness_1d`, and the
    split :meth:`tensile_energy_1d`, :meth:`compressive_energy_1d` (A.11)-(A.12).

    In plane strain (F a 2x2 in-plane deformation gradient, lambda_3 = 1; arrays of shape
    (..., 2, 2)): :meth:`energies` (W^+, W^-), :meth:`piola` (dW^+/dF, dW^-/dF), :meth:`tangent`
    (d^2 W^+/dF dF, d^2 W^-/dF dF, shape (..., 2, 2, 2, 2)) and :meth:`cauchy`, the effective stress
    (A.31) sigma' = [g(d) dW^+/dF + dW^-/dF] F^T / J.  The stretch part is a spectral function of
    C = F^T F: its derivatives take the eigenvalues x_i = lambda_i^2 and the projections M_i of C,
    with the divided difference (phi'(x_1) - phi'(x_2))/(x_1 - x_2) where the two differ (the
    second derivative where they nearly coincide), so the tangent stays bounded at isotropic
    states, where the split switches."""

    D: float
    varsigma: float
    #: half-width b of a C2 blend of the plane-strain split (:meth:`split_weight`): 0, the
    #: thesis's sharp split (A.2)-(A.7); b > 0 hands a squared stretch (and J) within b of 1
    #: smoothly from W^- to W^+, so the tangent is continuous (docs/model-2d.md, "Newton at the
    #: split's switch").  W^+ + W^- = W whatever b; only the plane-strain methods read it.
    split_band: float = 0.0

    @classmethod
    def skeleton(cls, params, split_band=0.0) -> "NeoHookean":
        """The law of the Parameters' skeleton (D, varsigma)."""
        return cls(params.D, params.varsigma, float(split_band))

    @property
    def G(self):
        return 1.0 / self.D

    @property
    def Lambda(self):
        return self.varsigma / self.D

    # -- uniaxial: F = diag(J, 1, 1) (A.9)-(A.14), (2.41)-(2.43) ----------------------------
    def stress_1d(self, J):
        """Undamaged neo-Hookean effective stress sigma'_0(J) (2.42), (A.14); tension positive."""
        return (J - 1.0 / J + self.varsigma * np.log(J) / J) / self.D

    def stiffness_1d(self, J):
        """d sigma'_0/dJ."""
        return (1.0 + 1.0 / J**2 + self.varsigma * (1.0 - np.log(J)) / J**2) / self.D

    def energy_1d(self, J):
        """Neo-Hookean strain energy W_el^0(J) of (2.43); dW/dJ = sigma'_0."""
        logJ = np.log(J)
        return (J**2 - 1.0 - 2.0 * logJ + self.varsigma * logJ**2) / (2.0 * self.D)

    def tensile_energy_1d(self, J):
        """W^+ (2.43), (A.11): the strain energy where J > 1 (tension), zero in compression."""
        return np.where(J > 1.0, self.energy_1d(J), 0.0)

    def compressive_energy_1d(self, J):
        """W^- (A.12): the strain energy where J < 1."""
        return np.where(J < 1.0, self.energy_1d(J), 0.0)

    # -- principal stretches, no split: F = diag(l1, l2, 1) (axisymmetric plane strain) ---------
    def principal_stress(self, l1, l2, g=1.0):
        """The effective (Cauchy) stresses (sigma'_1, sigma'_2) along the principal stretches l1,
        l2 in plane strain: sigma'_i = [G (l_i^2 - 1) + Lambda log J]/J, J = l1 l2 (A.31) with W of
        (A.1); l2 = 1 is :meth:`stress_1d`.  With a degradation g < 1, the split (A.2)-(A.7): the
        tensile parts (a stretch l_i > 1, the volume J > 1) carry g times their stress, the
        compressive ones all of theirs (:meth:`cauchy` for a diagonal F)."""
        J = l1 * l2
        g1, g2, gv = self._principal_split(l1, l2, g)
        vol = gv * self.Lambda * np.log(J)
        return (g1 * self.G * (l1 * l1 - 1.0) + vol) / J, (g2 * self.G * (l2 * l2 - 1.0) + vol) / J

    @staticmethod
    def _principal_split(l1, l2, g):
        """(g_1, g_2, g_J): the factors of the two stretch terms and of the volumetric term of
        the principal stresses, g on the tensile side (l_i > 1, J > 1), 1 on the compressive;
        all 1 without degradation."""
        if not np.any(np.asarray(g) != 1.0):
            return 1.0, 1.0, 1.0
        return np.where(l1 > 1.0, g, 1.0), np.where(l2 > 1.0, g, 1.0), np.where(l1 * l2 > 1.0, g, 1.0)

    def principal_stress_derivatives(self, l1, l2, g=1.0):
        """(d sigma'_1/d l1, d sigma'_1/d l2) of :meth:`principal_stress` (by symmetry
        d sigma'_2/d l2, d sigma'_2/d l1 swap the arguments); one-sided where a stretch or the
        volume sits at the split's switch."""
        J = l1 * l2
        g1, _, gv = self._principal_split(l1, l2, g)
        tau1 = g1 * self.G * (l1 * l1 - 1.0) + gv * self.Lambda * np.log(J)
        return ((2.0 * g1 * self.G * l1 + gv * self.Lambda / l1) / J - tau1 * l2 / J**2,
                (gv * self.Lambda / l2) / J - tau1 * l1 / J**2)

    # -- plane strain: F (..., 2, 2), lambda_3 = 1 (A.1)-(A.7), (A.31) --------------------------
    @staticmethod
    def _spectrum(F):
        """Eigenvalues x_1 >= x_2 of C = F^T F and their projections M_1, M_2 (..., 2, 2)."""
        F = np.asarray(F, float)
        C = np.swapaxes(F, -1, -2) @ F
        a, b, c = C[..., 0, 0], C[..., 0, 1], C[..., 1, 1]
        half_gap = np.sqrt(0.25 * (a - c) ** 2 + b * b)
        mean = 0.5 * (a + c)
        x1, x2 = mean + half_gap, mean - half_gap
        # the eigenvector of x1: (b, x1 - a) or (x1 - c, b), whichever is longer; any unit vector
        # where C is isotropic (then M_1 only multiplies equal coefficients)
        v1 = np.stack([b, x1 - a], axis=-1)
        v2 = np.stack([x1 - c, b], axis=-1)
        n1 = np.where((np.sum(v1 * v1, -1) >= np.sum(v2 * v2, -1))[..., None], v1, v2)
        norm = np.sqrt(np.sum(n1 * n1, -1))
        n1 = np.where((norm > 0)[..., None], n1 / np.where(norm > 0, norm, 1.0)[..., None],
                      np.array([1.0, 0.0]))
        M1 = n1[..., :, None] * n1[..., None, :]
        M2 = np.eye(2) - M1
        return x1, x2, M1, M2

    #: the second derivative of the stretch split takes the compressive side for squared stretches
    #: up to 1 + this: a uniaxial deformation has its transverse stretch at exactly 1, where the
    #: split switches, and round-off on either side would flip the tangent between degraded and
    #: undegraded stiffness (a ratio of 1/Theta) from one Newton sweep to the next; the energy and
    #: the stress keep the exact switch (their difference over the band is O(band^2) and O(band))
    SWITCH_BAND = 1e-9

    def split_weight(self, x):
        """The tensile share w(x) of the split at x (a squared stretch or J) and its first two
        derivatives: the quintic smoothstep w = s^3 (10 - 15 s + 6 s^2), s = (x - 1 + b)/(2 b)
        clipped to [0, 1], b = :attr:`split_band` > 0 (C2: w', w'' vanish at the band's edges).
        W^+ takes w times a term that vanishes with its first derivative at x = 1, W^- takes
        1 - w: the stress moves by at most O(G b) (1 - g), and not at all at x = 1 exactly."""
        b = self.split_band
        s = np.clip((x - 1.0 + b) / (2.0 * b), 0.0, 1.0)
        w = s**3 * (10.0 - 15.0 * s + 6.0 * s * s)
        dw = 30.0 * s * s * (1.0 - s) ** 2 / (2.0 * b)
        ddw = 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s) / (2.0 * b) ** 2
        return w, dw, ddw

    def _split(self, x, f, df, ddf, tensile, sharp_side, curved):
        """The split's share of f(x) (with f(1) = f'(1) = 0) and its two derivatives: sharp
        (``sharp_side``, ``curved`` the sides of f and of f'') when :attr:`split_band` is 0, else
        blended by :meth:`split_weight`."""
        if self.split_band == 0.0:
            return np.where(sharp_side, f, 0.0), np.where(sharp_side, df, 0.0), np.where(curved, ddf, 0.0)
        w, dw, ddw = self.split_weight(x)
        if not tensile:
            w, dw, ddw = 1.0 - w, -dw, -ddw
        return w * f, dw * f + w * df, ddw * f + 2.0 * dw * df + w * ddf

    def _stretch_functions(self, x, tensile):
        """phi(x) = x - 1 - log x on the split's side of x = 1 (x > 1 for W^+, x <= 1 for W^-),
        0 on the other, and its first two derivatives.  phi is C1 at x = 1; its second derivative
        jumps there, and x = 1 itself (within :attr:`SWITCH_BAND`) counts as compression, as in
        the 1D law (whose stiffness at J = 1 is the undegraded one); with a :attr:`split_band` the
        blend instead."""
        side = x > 1.0 if tensile else x <= 1.0
        curved = x > 1.0 + self.SWITCH_BAND if tensile else x <= 1.0 + self.SWITCH_BAND
        return self._split(x, x - 1.0 - np.log(x), 1.0 - 1.0 / x, 1.0 / x**2, tensile, side, curved)

    def _volumetric(self, J, tensile):
        """(Lambda/2)(log J)^2 on the split's side of J = 1 (J = 1 counts as compression), and
        its two derivatives in J (with a :attr:`split_band`, the blend)."""
        side = J > 1.0 if tensile else J <= 1.0
        logJ = np.log(J)
        L = self.Lambda
        return self._split(J, 0.5 * L * logJ**2, L * logJ / J, L * (1.0 - logJ) / J**2, tensile, side, side)

    @staticmethod
    def _cofactor(F):
        """dJ/dF = J F^-T of a 2x2 F: the transposed adjugate."""
        return np.swapaxes(adjugate(F), -1, -2)

    def energies(self, F):
        """(W^+, W^-) of the in-plane deformation gradients F (..., 2, 2), plane strain."""
        F = np.asarray(F, float)
        x1, x2, _, _ = self._spectrum(F)
        J = np.linalg.det(F)
        out = []
        for tensile in (True, False):
            stretch = sum(self._stretch_functions(x, tensile)[0] for x in (x1, x2))
            out.append(0.5 * self.G * stretch + self._volumetric(J, tensile)[0])
        return tuple(out)

    def _stretch_derivatives(self, F, tensile):
        """dpsi/dC (..., 2, 2) and d^2 psi/dC dC (..., 2, 2, 2, 2) of the stretch part
        psi(C) = (G/2) sum_i phi(x_i), as symmetric tensors."""
        x1, x2, M1, M2 = self._spectrum(F)
        _, d1, dd1 = self._stretch_functions(x1, tensile)
        _, d2, dd2 = self._stretch_functions(x2, tensile)
        gap = x1 - x2
        close = gap <= 1e-8 * np.maximum(x1, 1.0)
        theta = np.where(close, 0.5 * (dd1 + dd2), (d1 - d2) / np.where(close, 1.0, gap))
        half_G = 0.5 * self.G
        first = half_G * (d1[..., None, None] * M1 + d2[..., None, None] * M2)
        outer = lambda A, B: A[..., :, :, None, None] * B[..., None, None, :, :]
        sym = lambda A, B: 0.5 * (A[..., :, None, :, None] * B[..., None, :, None, :]
                                  + A[..., :, None, None, :] * B[..., None, :, :, None])
        second = half_G * (dd1[..., None, None, None, None] * outer(M1, M1)
                           + dd2[..., None, None, None, None] * outer(M2, M2)
                           + theta[..., None, None, None, None] * (sym(M1, M2) + sym(M2, M1)))
        return first, second

    def piola(self, F):
        """(dW^+/dF, dW^-/dF): the first Piola-Kirchhoff stresses of the two parts (..., 2, 2)."""
        F = np.asarray(F, float)
        J = np.linalg.det(F)
        cof = self._cofactor(F)
        out = []
        for tensile in (True, False):
            first, _ = self._stretch_derivatives(F, tensile)
            dV = self._volumetric(J, tensile)[1]
            out.append(2.0 * F @ first + dV[..., None, None] * cof)
        return tuple(out)

    def tangent(self, F):
        """(d^2 W^+/dF dF, d^2 W^-/dF dF), A[..., i, J, k, L] = d^2 W/dF_iJ dF_kL."""
        F = np.asarray(F, float)
        J = np.linalg.det(F)
        cof = self._cofactor(F)
        eye = np.eye(2)
        # d^2 J/dF dF: J = F00 F11 - F01 F10
        d2J = np.zeros((2, 2, 2, 2))
        d2J[0, 0, 1, 1] = d2J[1, 1, 0, 0] = 1.0
        d2J[0, 1, 1, 0] = d2J[1, 0, 0, 1] = -1.0
        out = []
        for tensile in (True, False):
            first, second = self._stretch_derivatives(F, tensile)
            # 2 delta_ik (dpsi/dC)_LJ + 4 F_iM F_kN (d^2 psi/dC dC)_MJNL
            A = 2.0 * eye[:, None, :, None] * np.swapaxes(first, -1, -2)[..., None, :, None, :]
            A = A + 4.0 * np.einsum("...iM,...kN,...MJNL->...iJkL", F, F, second)
            _, dV, ddV = self._volumetric(J, tensile)
            A = A + ddV[..., None, None, None, None] * cof[..., :, :, None, None] * cof[..., None, None, :, :]
            A = A + dV[..., None, None, None, None] * d2J
            out.append(A)
        return tuple(out)

    def cauchy(self, F, g=1.0):
        """The effective stress (A.31), sigma' = [g dW^+/dF + dW^-/dF] F^T / J, with the
        degradation g = g(d) of the tensile part (..., 2, 2); symmetric."""
        F = np.asarray(F, float)
        P_plus, P_minus = self.piola(F)
        g = np.asarray(g, float)[..., None, None]
        J = np.linalg.det(F)[..., None, None]
        return (g * P_plus + P_minus) @ np.swapaxes(F, -1, -2) / J


def adjugate(A):
    """adj(A) of 2x2 matrices (..., 2, 2): A adj(A) = det(A) I."""
    A = np.asarray(A)
    out = np.empty_like(A)
    out[..., 0, 0], out[..., 0, 1] = A[..., 1, 1], -A[..., 0, 1]
    out[..., 1, 0], out[..., 1, 1] = -A[..., 1, 0], A[..., 0, 0]
    return out


def skeleton(params, split_band=0.0) -> NeoHookean:
    """The elastic law of the Parameters' skeleton (:class:`NeoHookean`), with the plane-strain
    split's blend ``split_band``."""
    return NeoHookean.skeleton(params, split_band)


def degradation(d, Theta):
    """g(d) = (1 - Theta)(1 - d)^2 + Theta (2.22b)."""
    return (1.0 - Theta) * (1.0 - d) ** 2 + Theta


def ddegradation(d, Theta):
    return -2.0 * (1.0 - Theta) * (1.0 - d)


def effective_stress(phi, d, params):
    """sigma'_xx (2.41): sigma'_0 in compression, g(d) sigma'_0 in tension."""
    J = jacobian(phi, params.phi0)
    s0 = skeleton(params).stress_1d(J)
    return np.where(J > 1.0, degradation(d, params.Theta) * s0, s0)


def effective_stress_derivatives(phi, d, params):
    """(d sigma'_xx/d phi, d sigma'_xx/d d) of (2.41)."""
    J = jacobian(phi, params.phi0)
    tension = J > 1.0
    law = skeleton(params)
    ds_dphi = law.stiffness_1d(J) * djacobian_dphi(phi, params.phi0)
    ds_dphi = np.where(tension, degradation(d, params.Theta) * ds_dphi, ds_dphi)
    ds_dd = np.where(tension, ddegradation(d, params.Theta) * law.stress_1d(J), 0.0)
    return ds_dphi, ds_dd


def tensile_energy_of_porosity(phi, params):
    """(W^+, dW^+/d phi) as functions of porosity, for the damage equation (2.38)."""
    J = jacobian(phi, params.phi0)
    law = skeleton(params)
    W = law.tensile_energy_1d(J)
    dW = np.where(J > 1.0, law.stress_1d(J) * djacobian_dphi(phi, params.phi0), 0.0)
    return W, dW


def damage_local(phi, params):
    """Damage of (2.38) without its gradient term (L_d -> 0):
    d = 4(1-Theta)W^+ / (kappa_c + 4(1-Theta)W^+)."""
    W, _ = tensile_energy_of_porosity(phi, params)
    a = 4.0 * (1.0 - params.Theta) * W
    return a / (params.kappa_c + a)


# ---------------------------------------------------------------------------
# Mixing energy and interaction potentials: (2.20), (2.40)
# ---------------------------------------------------------------------------


def _xlogx(x):
    x = np.asarray(x, dtype=float)
    return np.where(x > 0, x * np.log(np.where(x > 0, x, 1.0)), 0.0)


def mixing_energy(phi_g, phi, params):
    """psi_mix / (E_mix J) of (2.20): the mixing energy per unit current volume."""
    phi_l = phi - phi_g
    phi_s = 1.0 - phi
    return (_xlogx(phi_g) + _xlogx(phi_l) + params.chi_gs * phi_g * phi_s
            + params.chi_gl * phi_g * phi_l + params.chi_gsl * phi_g * phi_s * phi_l)


def interaction_potentials(phi_g, phi, params):
    """(Pi_g, Pi_l) of (2.40); (2.40b) printed with chi_gst, read as chi_gsl.

    These are the derivatives of J*psi_mix with respect to the *nominal* gas and
    liquid fractions (A.15)-(A.17), up to additive constants."""
    phi_l = phi - phi_g
    phi_s = 1.0 - phi
    Pi_g = (np.log(phi_g) + phi_s + (1.0 - phi_g) * (params.chi_gl * phi_l + params.chi_gs * phi_s)
            + params.chi_gsl * phi_s * phi_l * (1.0 - 2.0 * phi_g))
    Pi_l = (np.log(phi_l) + phi_s + phi_g * (params.chi_gl * (1.0 - phi_l) - params.chi_gs * phi_s)
            + params.chi_gsl * phi_g * phi_s * (1.0 - 2.0 * phi_l))
    return Pi_g, Pi_l


def interaction_potential_derivatives(phi_g, phi, params):
    """Partial derivatives of (2.40) with respect to (phi_g, phi):
    ``((dPi_g/dphi_g, dPi_g/dphi), (dPi_l/dphi_g, dPi_l/dphi))``."""
    phi_l = phi - phi_g
    phi_s = 1.0 - phi
    gg = (1.0 / phi_g - (params.chi_gl * phi_l + params.chi_gs * phi_s) - (1.0 - phi_g) * params.chi_gl
          - params.chi_gsl * phi_s * (1.0 - 2.0 * phi_g + 2.0 * phi_l))
    gf = -1.0 + (1.0 - phi_g) * (params.chi_gl - params.chi_gs) + params.chi_gsl * (1.0 - 2.0 * phi_g) * (phi_s - phi_l)
    lg = (-1.0 / phi_l + params.chi_gl * (1.0 - phi_l) - params.chi_gs * phi_s + phi_g * params.chi_gl
          + params.chi_gsl * phi_s * (1.0 - 2.0 * phi_l + 2.0 * phi_g))
    lf = (1.0 / phi_l - 1.0 + phi_g * (params.chi_gs - params.chi_gl)
          - params.chi_gsl * phi_g * (1.0 - 2.0 * phi_l + 2.0 * phi_s))
    return (gg, gf), (lg, lf)


# ---------------------------------------------------------------------------
# Limits of §2.2
# ---------------------------------------------------------------------------


def gas_liquid_potential(phi_g, params):
    """Homogeneous part of mu_g in (2.47), log phi_g + chi_gl (1-phi_g)^2, and its
    derivative: Pi_g of (2.40a) with no solid (phi = 1)."""
    Pi_g, _ = interaction_potentials(phi_g, 1.0, params)
    (gg, _), _ = interaction_potential_derivatives(phi_g, 1.0, params)
    return Pi_g, gg


def rigid_mixing_energy(S, chi_prime):
    """Regular-solution energy S log S + (1-S) log(1-S) + chi' S (1-S), whose
    derivative is the difference of the homogeneous parts of (2.55) and (2.56)."""
    return _xlogx(S) + _xlogx(1.0 - S) + chi_prime * S * (1.0 - S)


def rigid_energy(S, chi_prime, Mr):
    """Mr S log S + (1-S) log(1-S) - (Mr-1) S + chi'(Mr S - (Mr+1) S^2/2): the local energy
    whose derivative is exactly Mr mu_g - mu_l of (2.55)-(2.56), the potential of the rigid
    model (the linear term, which a closed run's conserved gas makes a constant, matters for
    the energy balance of the through-flow); for Mr = 1 it is the regular solution
    :func:`rigid_mixing_energy`."""
    return Mr * _xlogx(S) + _xlogx(1.0 - S) - (Mr - 1.0) * S + chi_prime * (Mr * S - 0.5 * (Mr + 1.0) * S**2)


def rigid_potentials(S, chi_prime):
    """Homogeneous parts of the gas and liquid potentials in (2.55)-(2.56) and
    their derivatives in S: ``(mu_g, mu_l, dmu_g/dS, dmu_l/dS)``."""
    mu_g = np.log(S) + chi_prime * (1.0 - S)
    mu_l = np.log(1.0 - S) + chi_prime * S
    return mu_g, mu_l, 1.0 / S - chi_prime, -1.0 / (1.0 - S) + chi_prime


def rigid_capillary_potential(S, chi_prime):
    """The homogeneous part of the capillary potential Psi_g - Psi_l of the rigid limit,
    d/dS of :func:`rigid_mixing_energy`: log(S/(1-S)) + chi'(1 - 2S) (= (2.55) minus (2.56)),
    and its derivative; ``chi_prime`` may be a cell array (a heterogeneous medium)."""
    return np.log(S) - np.log1p(-S) + chi_prime * (1.0 - 2.0 * S), 1.0 / S + 1.0 / (1.0 - S) - 2.0 * chi_prime


def darcy_mobilities(S, Mr):
    """The Darcy mobilities of (A.27) in a rigid medium, per unit porosity: gas Mr S, liquid
    1 - S, total lambda = Mr S + 1 - S, each with its derivative in S (docs/model-2d.md)."""
    one = np.ones_like(np.asarray(S, float))
    return {"gas": (Mr * S, Mr * one), "liquid": (1.0 - S, -one), "total": (Mr * S + 1.0 - S, (Mr - 1.0) * one)}


# ---------------------------------------------------------------------------
# Two-phase equilibria
# ---------------------------------------------------------------------------


def symmetric_binodal(chi):
    """Binodal (a, 1 - a) of the symmetric regular solution x ln x + (1-x) ln(1-x) + chi x(1-x)
    (chi > 2): the root a of ln(a/(1-a)) + chi(1 - 2a) = 0 below the spinodal, bracketed (a
    Newton search from a fixed guess missed it for some chi, e.g. 3, 4 and 10)."""
    if not chi > 2.0:
        raise ValueError(f"chi = {chi!r}: a binodal needs chi > 2")
    h = lambda x: np.log(x) - np.log1p(-x) + chi * (1.0 - 2.0 * x)
    spinodal = 0.5 * (1.0 - np.sqrt(1.0 - 2.0 / chi))   # h rises from -inf to h(spinodal) > 0
    a = optimize.brentq(h, 1e-300, spinodal, xtol=1e-300, rtol=4 * np.finfo(float).eps)
    return float(a), float(1.0 - a)


def symmetric_binodal_low(chi):
    """The lower binodal a(chi) of :func:`symmetric_binodal` for an array of chi > 2 (a
    heterogeneous medium's initial saturation), by bisection on the same bracket to 1e-15."""
    chi = np.asarray(chi, float)
    if not np.all(chi > 2.0):
        raise ValueError(f"chi down to {chi.min():.4g}: a binodal needs chi > 2")
    lo, hi = np.full(chi.shape, 1e-300), 0.5 * (1.0 - np.sqrt(1.0 - 2.0 / chi))
    for _ in range(200):
        mid = np.where(hi / lo > 4.0, np.sqrt(lo * hi), 0.5 * (lo + hi))
        neg = np.log(mid) - np.log1p(-mid) + chi * (1.0 - 2.0 * mid) < 0
        lo, hi = np.where(neg, mid, lo), np.where(neg, hi, mid)
        if np.all(hi - lo <= 1e-15 * hi):
            break
    return 0.5 * (lo + hi)


def gas_liquid_binodal(params):
    """Coexisting gas fractions of the gas-liquid mixing energy (2.20) with phi = 1."""
    return symmetric_binodal(params.chi_gl)


def rigid_binodal(chi_prime):
    """Coexisting saturations of the rigid-medium mixing energy (2.54)."""
    return symmetric_binodal(chi_prime)


# ---------------------------------------------------------------------------
# Gradient (capillary) terms: (2.39), (2.45)
# ---------------------------------------------------------------------------


def korteweg_xx(phi_g, dphi_g, d2phi_g, phi_l, dphi_l, d2phi_l, params):
    """K_xx of (2.45) from the fractions and their first and second x-derivatives."""
    return (params.Gamma1 * (phi_g * d2phi_g - 0.5 * dphi_g**2)
            + params.Gamma2 * (phi_l * d2phi_l - 0.5 * dphi_l**2)
            + 0.5 * params.Gamma3 * (phi_g * d2phi_l + phi_l * d2phi_g - dphi_l * dphi_g))


def capillary_potential_gradients(d2phi_g, d2phi_l, params):
    """The gradient parts of Psi_g and Psi_l in (2.39)."""
    return (-params.Gamma1 * d2phi_g - 0.5 * params.Gamma3 * d2phi_l,
            -params.Gamma2 * d2phi_l - 0.5 * params.Gamma3 * d2phi_g)


#: how each fraction is made of the model's unknowns (phi_g, phi): phi_l = phi - phi_g
_UNKNOWNS = {"1": {"1": 1.0}, "phi_g": {"phi_g": 1.0}, "phi": {"phi": 1.0},
             "phi_l": {"phi": 1.0, "phi_g": -1.0}}


def gradient_forms(params):
    """The gradient parts of mu_g = Psi_g + K_xx and mu_l = Psi_l + K_xx ((2.39), (2.45))
    as bilinear forms in the unknowns (phi_g, phi):

        sum_{f,g} L[f, g] f lap g  +  sum_{f<=g} B[f, g] grad f . grad g,

    with f in {"1", "phi_g", "phi"} and g in {"phi_g", "phi"}.  Returns
    ``{"mu_g": (L, B), "mu_l": (L, B)}`` of dicts keyed by (f, g).  The FiPy term
    the linear stability analysis linearises them (the models use the equivalent
    gradient-flow form, :func:`interface_matrix`); the continuum values agree with :func:`capillary_potential_gradients` +
    :func:`korteweg_xx` (tested)."""
    G1, G2, G3 = params.Gamma1, params.Gamma2, params.Gamma3
    # K_xx (2.45) as ("lap"|"grad", coefficient, f, g) in the fractions
    korteweg = [("lap", G1, "phi_g", "phi_g"), ("grad", -0.5 * G1, "phi_g", "phi_g"),
                ("lap", G2, "phi_l", "phi_l"), ("grad", -0.5 * G2, "phi_l", "phi_l"),
                ("lap", 0.5 * G3, "phi_g", "phi_l"), ("lap", 0.5 * G3, "phi_l", "phi_g"),
                ("grad", -0.5 * G3, "phi_l", "phi_g")]
    psi = {"mu_g": [("lap", -G1, "1", "phi_g"), ("lap", -0.5 * G3, "1", "phi_l")],
           "mu_l": [("lap", -G2, "1", "phi_l"), ("lap", -0.5 * G3, "1", "phi_g")]}
    order = {"phi_g": 0, "phi": 1}
    out = {}
    for name, own in psi.items():
        L, B = {}, {}
        for kind, c, f, g in own + korteweg:
            for fu, cf in _UNKNOWNS[f].items():
                for gu, cg in _UNKNOWNS[g].items():
                    if kind == "lap":
                        L[(fu, gu)] = L.get((fu, gu), 0.0) + c * cf * cg
                    else:
                        key = tuple(sorted((fu, gu), key=order.get))
                        B[key] = B.get(key, 0.0) + c * cf * cg
        out[name] = ({k: v for k, v in L.items() if v != 0.0}, {k: v for k, v in B.items() if v != 0.0})
    return out


def evaluate_gradient_form(form, values, first, second):
    """A form of :func:`gradient_forms` from the unknowns' values and derivatives
    (dicts keyed by "phi_g", "phi"): the gradient parts of the thesis's mu_g, mu_l."""
    L, B = form
    vals = dict(values, **{"1": 1.0})
    return (sum(c * vals[f] * second[g] for (f, g), c in L.items())
            + sum(c * first[f] * first[g] for (f, g), c in B.items()))


def free_energy_densities(phi_g, phi, d, dphi_g, dphi, dd, params):
    """The pieces of the free energy (2.17) per unit *current* volume, dimensionless by E_mix:
    mixing (2.20), elastic g(d) W^+ + W^- over J (2.22a), damage kappa_c (d^2/4 + L_d |d_X|^2)/J
    (2.23) with d_X = J d_x, and interfacial (2.25).  ``dphi_g, dphi, dd`` are x-derivatives."""
    J = jacobian(phi, params.phi0)
    W = skeleton(params).energy_1d(J)
    elastic = np.where(J > 1.0, degradation(d, params.Theta) * W, W) / J
    damage = params.kappa_c * (0.25 * d**2 + params.L_d * (J * dd) ** 2) / J
    dphi_l = dphi - dphi_g
    interface = 0.5 * (params.Gamma1 * dphi_g**2 + params.Gamma2 * dphi_l**2 + params.Gamma3 * dphi_g * dphi_l)
    return {"mixing": mixing_energy(phi_g, phi, params), "elastic": elastic, "damage": damage,
            "interface": interface}


# ---------------------------------------------------------------------------
# The free energy as the models discretise it: a gradient flow in (phi_g, phi)
# ---------------------------------------------------------------------------
#
# F = int e(phi_g, phi, d) + (1/2) grad u . K grad u dx  (per unit current volume, u = (phi_g, phi)),
# the energy (2.17) of free_energy_densities.  With mu_x = dF/dphi_g (at fixed phi) and
# mu_p = dF/dphi (at fixed phi_g), the thesis's potentials (2.39)-(2.45) satisfy
#     grad mu_g = (1 - phi_g) grad mu_x + (1 - phi) grad mu_p,
#     grad mu_l = -phi_g grad mu_x + (1 - phi) grad mu_p,
# so the fluxes of (2.36)-(2.37) are div(M grad (mu_x, mu_p)) with the symmetric, positive
# semi-definite mobility M = P^T diag(Mr phi_g, phi_l) P, P = [[1 - phi_g, 1 - phi], [-phi_g, 1 - phi]]
# (docs/numerics.md).  The Korteweg stress (2.45) is what the gradient part of mu_p becomes.


def mechanical_energy(phi, d, params):
    """The elastic energy (g(d) W^+ + W^-)/J (2.22a) plus the local damage energy
    kappa_c d^2 / (4 J) (2.23), per unit current volume."""
    J = jacobian(phi, params.phi0)
    g = np.where(J > 1.0, degradation(d, params.Theta), 1.0)
    return (g * skeleton(params).energy_1d(J) + 0.25 * params.kappa_c * d**2) / J


def mechanical_energy_derivatives(phi, d, params):
    """``{"phi", ("phi", "phi"), ("phi", "d")}``: d/dphi, d^2/dphi^2 and d^2/dphi dd of
    :func:`mechanical_energy` (derivatives keyed by the fields they are taken in).
    With s = 1 - phi, J = (1 - phi0)/s: d(W/J)/dphi = (J sigma'_0 - W)/(1 - phi0) and
    d^2(W/J)/dphi^2 = J^3 dsigma'_0/dJ / (1 - phi0)^2 (the d-derivative, the damage equation
    (2.38) without its gradient term, is left to :class:`~cavities.models.DamageEquation`)."""
    s0 = 1.0 - params.phi0
    J = jacobian(phi, params.phi0)
    law = skeleton(params)
    W, sig = law.energy_1d(J), law.stress_1d(J)
    tension = J > 1.0
    g = np.where(tension, degradation(d, params.Theta), 1.0)
    dg = np.where(tension, ddegradation(d, params.Theta), 0.0)
    return {"phi": (g * (J * sig - W) - 0.25 * params.kappa_c * d**2) / s0,
            ("phi", "phi"): g * J**3 * law.stiffness_1d(J) / s0**2,
            ("phi", "d"): (dg * (J * sig - W) - 0.5 * params.kappa_c * d) / s0}


def mixing_energy_derivatives(phi_g, phi, params):
    """First and second partial derivatives of :func:`mixing_energy` in (phi_g, phi), keyed by the
    fields they are taken in: ``"phi_g"``, ``"phi"``, ``("phi_g", "phi_g")``, ``("phi_g", "phi")``,
    ``("phi", "phi")``.  The phi_g-derivative is Pi_g - Pi_l of (2.40), and
    Pi_g = psi + (1 - phi_g) psi_a + (1 - phi) psi_b, Pi_l = psi - phi_g psi_a + (1 - phi) psi_b
    (psi_a, psi_b its first derivatives; tested)."""
    a, b = np.asarray(phi_g, dtype=float), np.asarray(phi, dtype=float)
    l, s = b - a, 1.0 - b
    cgs, cgl, c3 = params.chi_gs, params.chi_gl, params.chi_gsl
    with np.errstate(divide="ignore"):  # no gas (phi_g = 0): only the phi-derivatives are finite
        return {"phi_g": np.log(a) - np.log(l) + cgs * s + cgl * (l - a) + c3 * s * (l - a),
                "phi": np.log(l) + 1.0 + (cgl - cgs) * a + c3 * a * (s - l),
                ("phi_g", "phi_g"): 1.0 / a + 1.0 / l - 2.0 * cgl - 2.0 * c3 * s,
                ("phi_g", "phi"): -1.0 / l - cgs + cgl + c3 * (s - l + a),
                ("phi", "phi"): 1.0 / l - 2.0 * c3 * a}


def bulk_energy(phi_g, phi, d, params):
    """e(phi_g, phi, d): the local part of (2.17) per unit current volume, mixing (2.20) +
    :func:`mechanical_energy`."""
    return mixing_energy(phi_g, phi, params) + mechanical_energy(phi, d, params)


def bulk_energy_derivatives(phi_g, phi, d, params):
    """First and second partial derivatives of :func:`bulk_energy` in (phi_g, phi, d), keyed as in
    :func:`mixing_energy_derivatives`, plus ``("phi", "d")`` (de/dphi_g does not depend on d)."""
    out = mixing_energy_derivatives(phi_g, phi, params)
    mech = mechanical_energy_derivatives(phi, d, params)
    out["phi"] = out["phi"] + mech["phi"]
    out["phi", "phi"] = out["phi", "phi"] + mech["phi", "phi"]
    out["phi", "d"] = mech["phi", "d"]
    return out


def interface_matrix(params):
    """K of the interfacial energy (2.25), (1/2) grad u . K grad u in u = (phi_g, phi):
    ``{("phi_g", "phi_g"): Gamma1 + Gamma2 - Gamma3, ("phi_g", "phi"): Gamma3/2 - Gamma2,
    ("phi", "phi"): Gamma2}``.  The gradient parts of mu_x and mu_p are
    -K_gg lap phi_g - K_gp lap phi and -K_gp lap phi_g - K_pp lap phi."""
    return {("phi_g", "phi_g"): params.Gamma1 + params.Gamma2 - params.Gamma3,
            ("phi_g", "phi"): 0.5 * params.Gamma3 - params.Gamma2,
            ("phi", "phi"): params.Gamma2}


def three_phase_mobility(phi_g, phi, Mr):
    """The mobility M = P^T diag(Mr phi_g, phi_l) P of (2.36)-(2.37) in the potentials
    (mu_x, mu_p), and its partial derivatives:
    ``{"11": (M11, dM11/dphi_g, dM11/dphi), "12": ..., "22": ...}`` with
    M11 = phi_g [Mr (1-phi_g)^2 + phi_g phi_l], M12 = phi_g (1-phi) [Mr (1-phi_g) - phi_l],
    M22 = (1-phi)^2 (Mr phi_g + phi_l)."""
    a, b = phi_g, phi
    l, s = b - a, 1.0 - b
    return {
        "11": (Mr * a * (1 - a) ** 2 + a * a * l,
               Mr * (1 - a) * (1 - 3 * a) + 2 * a * b - 3 * a * a, a * a),
        "12": (a * s * (Mr * (1 - a) - l),
               s * (Mr * (1 - 2 * a) - b + 2 * a), -a * (Mr * (1 - a) + a + 1 - 2 * b)),
        "22": (s * s * (Mr * a + l), s * s * (Mr - 1), -2 * s * (Mr * a + l) + s * s),
    }

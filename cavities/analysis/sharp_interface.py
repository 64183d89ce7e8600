"""Steady sharp-interface poroelasticity under through-flow (thesis Appendix B).

A packing in x in [delta, 1] is compressed by a liquid flux Q0 that leaves at
x = 1; its left edge is stress-free.  At steady state w_l = Q0 everywhere, so
phi dsigma'_0/dx = -Q0 and (B.8) gives the porosity f(x) implicitly:

    I1{f(x)} - I1{phi0} = Q0 D (delta - x),           I1 = D int M sigma'_0,phi dphi  (B.2)

Solid conservation, int_delta^1 (1 - f) dx = 1 - phi0, gives delta (B.7) with

    I2 = D int (phi - phi0)/(1 - phi0) M sigma'_0,phi dphi.                            (B.3)

The printed (B.3) has (1 - phi) in the denominator; the printed closed form (B.5)
and solid conservation both need (1 - phi0) (docs/thesis-errata.md).  The
integrals are evaluated by quadrature of the stress law in :mod:`cavities.physics`;
:func:`I1_closed_form` and :func:`I2_closed_form` are (B.4) and (B.5) as printed,
kept to check the quadrature against.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import integrate, optimize

from .. import physics
from ..parameters import Parameters


def _dsigma_dphi(phi, p):
    J = physics.jacobian(phi, p.phi0)
    return physics.skeleton(p).stiffness_1d(J) * physics.djacobian_dphi(phi, p.phi0)


def _mobility(phi):
    return phi  # M(phi) = phi (§2.2.2)


def I1(phi, p):
    """(B.2) from phi0 (the constant of integration does not matter)."""
    f = lambda s: p.D * _mobility(s) * _dsigma_dphi(s, p)
    return np.vectorize(lambda b: integrate.quad(f, p.phi0, b, epsabs=1e-13, epsrel=1e-12)[0])(phi)


def I2(phi, p):
    """(B.3) with the (1 - phi0) denominator, from phi0."""
    f = lambda s: p.D * (s - p.phi0) / (1.0 - p.phi0) * _mobility(s) * _dsigma_dphi(s, p)
    return np.vectorize(lambda b: integrate.quad(f, p.phi0, b, epsabs=1e-13, epsrel=1e-12)[0])(phi)


def I1_closed_form(phi, p):
    """(B.4) as printed."""
    a, vs = p.phi0, p.varsigma
    return ((1 + vs) / (1 - a) * phi**2 / 2 + (1 - a) * (phi / (1 - phi) + np.log(1 - phi))
            - vs / (4 * (1 - a)) * (phi**2 + 2 * phi + 2 * np.log(1 - phi)
                                    - 2 * phi**2 * np.log((1 - phi) / (1 - a))))


def I2_closed_form(phi, p):
    """(B.5) as printed."""
    a, vs = p.phi0, p.varsigma
    return (-(a / (1 - a)) * I1_closed_form(phi, p) + (1 + vs) / (1 - a) ** 2 * phi**3 / 3
            + (phi + 1 / (1 - phi) + 2 * np.log(1 - phi))
            - vs / (18 * (1 - a) ** 2) * (6 * phi + 3 * phi**2 + 2 * phi**3
                                          + 6 * phi**3 * np.log((a - 1) / (phi - 1))
                                          + 6 * np.log(1 - phi)))


@dataclass(frozen=True)
class SharpSolution:
    delta: float
    phi_right: float
    params: object

    def porosity(self, x):
        """phi(x) of (B.1): 1 in the cavity x < delta, f(x) from (B.8) in the packing."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        p = self.params
        out = np.ones_like(x)
        lo = self.phi_right * (1 - 1e-12) - 1e-12
        for i, xi in enumerate(x):
            if xi >= self.delta:
                target = p.Q0 * p.D * (self.delta - xi)
                out[i] = optimize.brentq(lambda f: I1(f, p) - target, lo, p.phi0, xtol=1e-14)
        return out

    def stress(self, x):
        phi = self.porosity(x)
        J = physics.jacobian(np.minimum(phi, self.params.phi0), self.params.phi0)
        return np.where(np.asarray(x) < self.delta, 0.0, physics.skeleton(self.params).stress_1d(J))


def solve(p):
    """The sharp-interface steady state for parameters ``p`` (uses phi0, Q0, D, varsigma)."""
    if p.Q0 <= 0:
        raise ValueError(f"Q0 = {p.Q0!r} is outside the allowed range (0, inf) for the through-flow solution")
    # (B.6) with phi(delta) = phi0: I2{phi1} - I1{phi1} = Q0 D  (integrals from phi0)
    g = lambda f: I2(f, p) - I1(f, p) - p.Q0 * p.D
    lo = 1e-9
    if g(lo) < 0:
        raise ValueError(f"Q0 = {p.Q0!r} compresses the packing to zero porosity: no steady state")
    phi1 = optimize.brentq(g, lo, p.phi0 - 1e-15, xtol=1e-15)
    delta = float(I2(phi1, p)) / (p.Q0 * p.D)
    return SharpSolution(delta=delta, phi_right=float(phi1), params=p)


def rms_against_sharp(result):
    """Volume-weighted RMS of phi(x) - phi_sharp(x) over the domain at the final time of a
    liquid-solid :class:`~cavities.results.Result` (Fig 2.5), and the sharp-interface solution."""
    p = Parameters(**result.meta["parameters"])
    sharp = solve(p)
    x = result.x
    faces = np.concatenate([[0.0], (x[:-1] + x[1:]) / 2, [result.meta["domain"]["length"]]])
    dx = np.diff(faces)
    err = result["phi"][-1] - sharp.porosity(x)
    return float(np.sqrt(np.sum(dx * err**2) / np.sum(dx))), sharp

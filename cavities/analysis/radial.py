"""Steady radial injection into a soft porous annulus: sharp-interface, large-deformation
poroelasticity in plane strain (the axisymmetric counterpart of Appendix B; cf. Auton & MacMinn
2017, Proc. R. Soc. A 473, 20160753).  Computed independently of the finite-volume code, as a
boundary-value problem in the reference radius.

Liquid is injected at the rate q (volume per unit time and unit depth) through the inner wall
R = a of a packing that initially fills a <= R <= b at porosity phi0; the outer wall r = b holds
the solid (u = 0) and drains the liquid (p = 0).  At steady state the solid is at rest, so the
relative liquid flux is q/(2 pi r) at every radius, and with the mixing potential off
(Gamma2 -> 0, the Fig 2.5 comparison with Appendix B) the packing obeys

    Darcy (2.48) in 2D:        M(phi) dp/dr = -q/(2 pi r),                  M(phi) = phi
    force balance (A.28):      d sigma'_r/dr + (sigma'_r - sigma'_t)/r = dp/dr

with the undamaged neo-Hookean stresses of the principal stretches lambda_r = dr/dR and
lambda_t = r/R (:meth:`cavities.physics.NeoHookean.principal_stress`; the tensile degradation
off, Theta = 1), and the porosity from J = lambda_r lambda_t = (1 - phi0)/(1 - phi) (2.44).
Written in R, the two are three first-order equations for r, lambda_r and p, integrated from the
inner edge with a tolerance of 1e-11 and shot to r(b) = b (:func:`solve`).

At the inner wall either

- ``inner="free"``: the packing leaves the wall, a liquid-filled cavity a < r < r_edge opens, and
  the packing's edge r_edge = r(a) carries the traction of the interface tension gamma of its
  curved edge, sigma'_r(r_edge) = gamma/r_edge (Young-Laplace across the edge with the liquid
  pressure continuous; gamma = 0 is the stress-free edge of Appendix B), or
- ``inner="fixed"``: the solid is held at the wall, r(a) = a.

A disk (a = 0) has no steady state with a cavity of finite energy: the material point at the
centre would be stretched into the cavity's circle (lambda_t = r_edge/R), and its strain energy
diverges like log(1/R); the phase-field model regularises that with its diffuse edge.  Hence
a > 0 here.

Checks (tests/test_radial.py): the small-rate limit is linear poroelasticity's closed form; a
thin annulus far from the centre is the 1D through-flow solution of Appendix B
(:mod:`cavities.analysis.sharp_interface`); the solid volume is the initial one.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import integrate, optimize

from .. import physics
from ..parameters import ParameterError

INNER_CONDITIONS = ("free", "fixed")


class NoSteadyState(ValueError):
    """The rate compresses the outlet's packing to zero porosity before the solid fits the
    annulus: the outlet clogs (see :func:`largest_rate`)."""


@dataclass(frozen=True)
class RadialSolution:
    """The steady state: the deformation r(R) on the reference radii, with the Eulerian profiles
    (:meth:`profiles`) and their values at given radii (:meth:`at`)."""

    params: object
    rate: float
    inner_radius: float
    outer_radius: float
    inner: str
    edge_tension: float
    #: the tensile stresses' factor: 1 undamaged, Theta for the fully damaged packing (``damaged``)
    degradation: float
    _ode: object  # solve_ivp's dense output in R of (u = r - R, lambda_r, p)
    _p_shift: float

    @property
    def edge(self):
        """r(a): the packing's inner edge (the cavity's radius for inner = "free")."""
        return self.inner_radius + float(self._ode.sol(self.inner_radius)[0])

    def reference_profiles(self, R):
        """Fields at the reference radii R (a <= R <= b): dict of R, r, u = r - R, lambda_r,
        lambda_t, J, phi, sigma_r, sigma_t (effective stresses, tension positive) and p."""
        R = np.asarray(R, dtype=float)
        u, lam_r, p = self._ode.sol(R)
        r = R + u
        lam_t = r / R
        J = lam_r * lam_t
        s_r, s_t = physics.skeleton(self.params).principal_stress(lam_r, lam_t, self.degradation)
        return dict(R=R, r=r, u=u, lambda_r=lam_r, lambda_t=lam_t, J=J,
                    phi=physics.porosity_from_jacobian(J, self.params.phi0),
                    sigma_r=s_r, sigma_t=s_t, p=p - self._p_shift)

    def profiles(self, n=2001):
        """:meth:`reference_profiles` on n reference radii from a to b."""
        return self.reference_profiles(np.linspace(self.inner_radius, self.outer_radius, n))

    def at(self, r):
        """phi, u, sigma_r, sigma_t and p at the Eulerian radii r (a <= r <= b); inside the
        cavity (r < edge) phi = 1, no solid (u, the stresses nan), p uniform."""
        r = np.atleast_1d(np.asarray(r, dtype=float))
        a, b = self.inner_radius, self.outer_radius
        if np.any((r < a * (1 - 1e-12)) | (r > b * (1 + 1e-12))):
            raise ParameterError(f"r = {r!r} is outside the annulus [{a:g}, {b:g}]")
        edge = self.edge
        R = np.empty_like(r)
        packing = r >= edge
        r_b = b + float(self._ode.sol(b)[0])   # b, to the shooting's tolerance
        for i in np.flatnonzero(packing):
            target = min(r[i], b)
            R[i] = a if target <= edge else b if target >= r_b else optimize.brentq(
                lambda s: s + self._ode.sol(s)[0] - target, a, b, xtol=1e-15 * b, rtol=1e-15)
        out = {k: np.full_like(r, np.nan) for k in ("phi", "u", "sigma_r", "sigma_t", "p")}
        if packing.any():
            prof = self.reference_profiles(R[packing])
            for k in out:
                out[k][packing] = prof[k]
        out["phi"][~packing] = 1.0
        out["p"][~packing] = self.reference_profiles(np.array([a]))["p"][0]
        return out

    def solid_area(self):
        """The solid's area, int (1 - phi) 2 pi r dr over the packing (= (1 - phi0) pi (b^2 - a^2))."""
        prof = self.profiles(4001)
        integrand = (1.0 - prof["phi"]) * 2.0 * np.pi * prof["r"] * prof["lambda_r"]  # dr = lambda_r dR
        return float(integrate.simpson(integrand, x=prof["R"]))


def _check(params, rate, inner_radius, outer_radius, inner, edge_tension):
    if not (np.isfinite(rate) and rate > 0):
        raise ParameterError(f"rate = {rate!r} is outside the allowed range (0, inf)")
    if not (np.isfinite(inner_radius) and inner_radius > 0):
        raise ParameterError(f"inner_radius = {inner_radius!r} is outside the allowed range (0, outer_radius): "
                             "a disk has no steady cavity of finite energy (cavities.analysis.radial)")
    if not (np.isfinite(outer_radius) and outer_radius > inner_radius):
        raise ParameterError(f"outer_radius = {outer_radius!r} is outside the allowed range "
                             f"(inner_radius, inf) = ({inner_radius!r}, inf)")
    if inner not in INNER_CONDITIONS:
        raise ParameterError(f"inner = {inner!r} is not allowed; allowed: {', '.join(INNER_CONDITIONS)}")
    if not (np.isfinite(edge_tension) and edge_tension >= 0):
        raise ParameterError(f"edge_tension = {edge_tension!r} is outside the allowed range [0, inf)")
    if inner == "fixed" and edge_tension != 0:
        raise ParameterError("edge_tension must be 0 with inner = 'fixed' (the packing has no free edge)")


def _shoot(params, q, a, b, r0, lam_r0, rtol, g=1.0):
    """Integrate (u = r - R, lambda_r, p) from R = a to b (u rather than r keeps the digits of
    a thin annulus far from the centre); the solve_ivp result (status 1 if the porosity reached
    zero on the way)."""
    law = physics.skeleton(params)
    solid = 1.0 - params.phi0

    def rhs(R, y):
        u, lam_r, _ = y
        r = R + u
        lam_t = r / R
        phi = 1.0 - solid / (lam_r * lam_t)
        s_r, s_t = law.principal_stress(lam_r, lam_t, g)
        ds_dlr, ds_dlt = law.principal_stress_derivatives(lam_r, lam_t, g)
        dp_dr = -q / (2.0 * np.pi * r * phi)
        ds_dr = dp_dr - (s_r - s_t) / r
        dlam_r = (lam_r * ds_dr - ds_dlt * (lam_r - lam_t) / R) / ds_dlr
        return [lam_r - 1.0, dlam_r, lam_r * dp_dr]

    def clogged(R, y):  # phi = 0
        return y[1] * (1.0 + y[0] / R) - solid * (1.0 + 1e-9)

    clogged.terminal = True
    clogged.direction = -1
    return integrate.solve_ivp(rhs, (a, b), [r0 - a, lam_r0, 0.0], method="DOP853", rtol=rtol,
                               atol=rtol * min(1.0, b - a), dense_output=True, events=clogged)


def solve(params, rate, inner_radius, outer_radius, inner="free", edge_tension=0.0, rtol=1e-11, damaged=False):
    """The steady state of injection at ``rate`` (q, per unit depth) into the annulus
    inner_radius <= R <= outer_radius (uses params.phi0, D, varsigma; the degradation off).
    Raises :class:`NoSteadyState` when the outlet clogs first.

    ``damaged=True``: the packing fully damaged wherever it is in tension, its tensile stresses
    (a principal stretch above 1, a volume above the reference) carrying g(1) = Theta of
    theirs: the limit kappa_c -> 0 of the damage equation (2.38), whose local solution
    d = a W^+/(1 + a W^+), a = 4 (1 - Theta)/kappa_c, is 1 wherever W^+ >> kappa_c (the
    soft-injection scene's damaged steady state, docs/model-2d.md)."""
    q, a, b = float(rate), float(inner_radius), float(outer_radius)
    _check(params, q, a, b, inner, edge_tension)
    g = float(params.Theta) if damaged else 1.0
    law = physics.skeleton(params)
    solid = 1.0 - params.phi0

    def start(shot):
        """(r(a), lambda_r(a)) of the free edge at r(a) = shot, or the held wall with lambda_r(a) = shot."""
        if inner == "fixed":
            return a, shot
        lam_t = shot / a
        target = edge_tension / shot
        f = lambda lam_r: law.principal_stress(lam_r, lam_t, g)[0] - target
        hi = 1.0
        while f(hi) < 0:
            hi *= 2.0
        return shot, optimize.brentq(f, 1e-300 ** 0.25, hi, xtol=1e-16, rtol=1e-15)

    def miss(shot):  # u(b): the outer wall holds the solid where it is zero
        r0, lam_r0 = start(shot)
        if lam_r0 * r0 / a <= solid * (1.0 + 1e-9):
            return -2.0 * b  # clogged at the edge already
        sol = _shoot(params, q, a, b, r0, lam_r0, rtol, g)
        if sol.status == 1:  # clogged at R < b: the solid does not reach b; monotone continuation
            return sol.y[0, -1] - (b - sol.t[-1])
        return sol.y[0, -1]

    if inner == "free":
        lo, hi = a, b
    else:  # lambda_r(a) from just above the clogged stretch to one stretching the packing past b
        lo, hi = solid / (1.0 - 1e-6), 2.0
        while miss(hi) < 0:
            hi *= 2.0
    m_lo, m_hi = miss(lo), miss(hi)
    if m_lo > 0:
        raise NoSteadyState(f"inner = {inner!r}: the packing's edge would have to move inward of the wall "
                            f"(edge_tension = {edge_tension!r} too large for rate = {q!r})")
    if m_hi < 0:
        raise NoSteadyState(f"rate = {q!r} clogs the outlet (phi -> 0 at r = {b:g}) before the solid fits the "
                            f"annulus: no steady state (cavities.analysis.radial.largest_rate)")
    shot = optimize.brentq(miss, lo, hi, xtol=1e-15, rtol=1e-15, maxiter=400)
    r0, lam_r0 = start(shot)
    sol = _shoot(params, q, a, b, r0, lam_r0, rtol, g)
    if sol.status != 0:
        raise NoSteadyState(f"rate = {q!r} clogs the outlet (phi -> 0 at R = {sol.t[-1]:.6g}) before the solid "
                            f"fits the annulus: no steady state (cavities.analysis.radial.largest_rate)")
    return RadialSolution(params=params, rate=q, inner_radius=a, outer_radius=b, inner=inner,
                          edge_tension=float(edge_tension), degradation=g, _ode=sol, _p_shift=float(sol.y[2, -1]))


def largest_rate(params, inner_radius, outer_radius, inner="free", rel=1e-6):
    """The largest injection rate with a steady state (to ``rel``): beyond it the packing at the
    outlet is compressed to zero porosity (its mobility phi vanishes) before the solid fits."""
    def ok(q):
        try:
            solve(params, q, inner_radius, outer_radius, inner=inner, rtol=1e-10)
            return True
        except NoSteadyState:
            return False

    lo, hi = 0.0, 0.1
    while ok(hi):
        lo, hi = hi, 2.0 * hi
    while hi - lo > rel * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo

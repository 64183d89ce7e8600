"""Linear stability of the uniform pre-compressed state: thesis §3.2 and Appendix C.

Base state (§3.2): undamaged matrix of porosity phi0' = phi0 - |phi*| (J0 < 1, so
sigma'_xx = sigma'_0 and d stays 0), gas fraction phi_g0 = S0 phi0 (as the text says; this
is also the mean of the initial data (3.1)-(3.2)).  Normal modes exp(st + ikx) of
(2.36)-(2.37) obey s v = A(k) v, v = (phi_g_hat, phi_hat), with

    A(k) = -U (k^2 H - k^4 N) - i k Q0 I,

U the linearised mobilities (C.7), H_ab = d(Pi_a + sigma'_xx)/d phi_b (C.3) and N the
coefficients of the fourth x-derivatives (C.4).  Note the sign: (3.4) prints
``H k^2 + N k^4``, which with N as in (C.4) is wrong (see /tmp/notes/stability_errata.md).
The advection by Q0 only shifts Im s.  Then s^2 + zeta1 k^2 s + zeta2 k^4 = 0 (3.5) with
zeta1 = tr U(H - k^2 N) = a1 + a2 k^2 and zeta2 = det U det(H - k^2 N) = b1 + b2 k^2 + b3 k^4.

H is built from :func:`cavities.physics.interaction_potential_derivatives` and the exact
d sigma'_0/d phi of :func:`cavities.physics.effective_stress_derivatives`; N from the
bilinear gradient forms of :func:`cavities.physics.gradient_forms`.  The printed Appendix C
is kept as :func:`appendix_c_printed` for comparison.  :func:`numerical_operator` checks
A(k) against a complex-step linearisation of a finite-difference right-hand side.
"""
from __future__ import annotations

import math
from dataclasses import fields
from types import SimpleNamespace
from typing import Dict, Mapping

import numpy as np
from scipy import optimize

from .. import physics
from ..parameters import NON_NEGATIVE, POSITIVE, ParameterError, Parameters, Range, check, from_mapping

_RANGES = {f.name: f.metadata["range"] for f in fields(Parameters)}
_ROWS, _COLS = ("phi_g", "phi"), ("phi_g", "phi")


# ---------------------------------------------------------------------------
# Validation and the base state
# ---------------------------------------------------------------------------


def _as_array(name, values, allowed):
    """``values`` as a float array, every element checked against ``allowed``."""
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} = {values!r} is not a number or array of numbers") from None
    if arr.size == 0:
        raise ParameterError(f"{name} is empty; give at least one value in {allowed}")
    for v in np.unique(arr):
        check(name, float(v), allowed)
    return arr


def _view(p, **arrays):
    """``p`` with some fields replaced by (validated, broadcastable) arrays; the physics
    functions only read attributes, so they evaluate on the whole array at once."""
    if not isinstance(p, Parameters):
        raise ParameterError(f"expected a Parameters record, got {type(p).__name__}")
    values = p.as_dict()
    for name, v in arrays.items():
        if v is not None:
            values[name] = _as_array(name, v, _RANGES[name])
    return SimpleNamespace(**values)


def base_state(p):
    """(phi_g0, phi0') = (S0 phi0, phi0 - |phi*|) of §3.2; requires 0 < phi_g0 < phi0'."""
    q = p if isinstance(p, SimpleNamespace) else _view(p)
    phi0p = q.phi0 - q.phi_star
    phi_g0 = q.S0 * q.phi0
    if np.any(phi0p <= 0):
        check("phi_star", float(np.max(q.phi_star)), Range(0.0, float(np.min(q.phi0)), open_hi=True))
    if np.any(phi_g0 >= phi0p):
        s_max = float(np.min(phi0p / q.phi0))
        check("S0", float(np.max(q.S0)), Range(0.0, s_max, open_lo=True, open_hi=True))
    return phi_g0, phi0p


# ---------------------------------------------------------------------------
# H, N, U and the coefficients of (3.5)
# ---------------------------------------------------------------------------


def matrices(p, **arrays):
    """H (C.3, exact), N (C.4 convention) and U (C.7) as arrays of shape (2, 2, ...).

    ``arrays`` may replace D, S0, chi_gs, ... by arrays (broadcast together)."""
    q = p if isinstance(p, SimpleNamespace) else _view(p, **arrays)
    phi_g0, phi0p = base_state(q)
    (gg, gf), (lg, lf) = physics.interaction_potential_derivatives(phi_g0, phi0p, q)
    elastic = physics.effective_stress_derivatives(phi0p, 0.0, q)[0]
    H = _matrix(gg, gf + elastic, lg, lf + elastic)
    # linearised about a uniform state only the f lap(g) terms survive: the coefficient of
    # lap(delta v) in mu_a is sum_f L[f, v] value(f); lap -> -k^2, and N multiplies k^4
    # in A = -U(k^2 H - k^4 N), so N_{a v} is that coefficient itself
    value = {"1": 1.0, "phi_g": phi_g0, "phi": phi0p}
    forms = physics.gradient_forms(q)
    shape = np.shape(phi_g0)
    N = np.zeros((2, 2) + shape)
    for i, mu in enumerate(("mu_g", "mu_l")):
        L, _ = forms[mu]
        for (f, v), c in L.items():
            N[i, _COLS.index(v)] = N[i, _COLS.index(v)] + c * value[f]
    phi_l0 = phi0p - phi_g0
    U = _matrix(q.Mr * (1 - phi_g0) * phi_g0, -phi_l0 * phi_g0,
                q.Mr * (1 - phi0p) * phi_g0, (1 - phi0p) * phi_l0)
    return {"H": H, "N": N, "U": U, "phi_g0": phi_g0, "phi0p": phi0p}


def _matrix(a, b, c, d):
    """[[a, b], [c, d]] of broadcast arrays, shape (2, 2, ...)."""
    a, b, c, d = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (a, b, c, d)))
    return np.array([[a, b], [c, d]])


def _det(M):
    return M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]


def _mul(A, B):
    return np.einsum("ij...,jk...->ik...", A, B)


def _trace(M):
    return M[0, 0] + M[1, 1]


def coefficients(p, **arrays):
    """(a1, a2, b1, b2, b3) of (3.5): zeta1 = tr U(H - qN), zeta2 = det U det(H - qN), q = k^2."""
    m = matrices(p, **arrays)
    H, N, U = m["H"], m["N"], m["U"]
    dU = _det(U)
    adjH = np.array([[H[1, 1], -H[0, 1]], [-H[1, 0], H[0, 0]]])
    return {"a1": _trace(_mul(U, H)), "a2": -_trace(_mul(U, N)), "b1": dU * _det(H),
            "b2": -dU * _trace(_mul(adjH, N)), "b3": dU * _det(N)}


def appendix_c_coefficients(H, N, U):
    """(C.5)-(C.6) as printed, from given H, N (C.4 convention) and U."""
    (Hgg, Hgf), (Hlg, Hlf) = H
    (Ngg, Ngf), (Nlg, Nlf) = N
    (U1, U2), (U3, U4) = U
    dU = U1 * U4 - U2 * U3
    return {"a1": U1 * Hgg + U2 * Hlg + U3 * Hgf + U4 * Hlf,
            "a2": -U1 * Ngg - U2 * Nlg - U3 * Ngf - U4 * Nlf,
            "b1": dU * (Hgg * Hlf - Hgf * Hlg),
            "b2": dU * (Hlg * Ngf + Hgf * Nlg - Hgg * Nlf - Hlf * Ngg),
            "b3": dU * (Ngg * Nlf - Nlg * Ngf)}


def appendix_c_printed(p):
    """H (C.3), N (C.4), U (C.7) and a_i, b_i (C.5)-(C.6) exactly as printed (errata comparison)."""
    q = _view(p)
    pg, pp = base_state(q)
    cgl, cgs, cgsl, D, vs = q.chi_gl, q.chi_gs, q.chi_gsl, q.D, q.varsigma
    G1, G2, G3 = q.Gamma1, q.Gamma2, q.Gamma3
    el = (2 + vs) * (1 / (1 - pp) + 1 / (1 - q.phi0)) / (2 * D)
    H = np.array([
        [1 / pg - (1 + pp - 2 * pg) * cgl - (1 - pp) * cgs - (1 - 4 * pg + 2 * pp) * (1 - pp) * cgsl,
         -1 + (1 - pg) * (cgl - cgs) + (1 - 2 * pp + pg) * (1 - 2 * pg) * cgsl + el],
        [-1 / (pp - pg) + (1 - pp + 2 * pg) * cgl - (1 - pp) * cgs + (1 + 4 * pg - 2 * pp) * (1 - pp) * cgsl,
         1 / (pp - pg) - 1 - pg * cgl + pg * cgs - pg * cgsl + el]])
    N = np.array([
        [-(1 - pg) * G1 - (pp - pg) * G2 - (2 * pg - pp - 1) * G3 / 2, -(pg - pp) * G2 - (1 - pg) * G3 / 2],
        [pg * G1 - (pp - pg - 1) * G2 - (2 * pg - pp + 1) * G3 / 2, -(pg - pp + 1) * G2 + pg * G3 / 2]])
    U = np.array([[q.Mr * (1 - pg) * pg, -(pp - pg) * pg], [q.Mr * (1 - pp) * pg, (1 - pp) * (pp - pg)]])
    return dict(appendix_c_coefficients(H, N, U), H=H, N=N, U=U)


# ---------------------------------------------------------------------------
# Dispersion relation (3.5)-(3.6)
# ---------------------------------------------------------------------------


def _wavenumbers(k):
    return _as_array("k", k, NON_NEGATIVE)


def discrete_symbols(k, dx):
    """(k2, k1): the symbols of the 3-point Laplacian (-k2^2) and the central first
    difference (i k1) for a mode exp(ikx) on a grid of step dx."""
    return 2.0 * np.sin(k * dx / 2) / dx, np.sin(k * dx) / dx


def linear_operator(k, p, dx=None):
    """A(k), shape (..., 2, 2) complex: s v = A v.  With ``dx`` the wavenumbers are replaced
    by the symbols of the central-difference scheme of :func:`discrete_rhs`."""
    k = _wavenumbers(k)
    if dx is not None:
        check("dx", dx, POSITIVE)
        k2, k1 = discrete_symbols(k, dx)
    else:
        k2 = k1 = k
    m = matrices(p)
    q2 = k2[..., None, None] ** 2
    UH, UN = m["U"] @ m["H"], m["U"] @ m["N"]
    return -(q2 * UH - q2**2 * UN) - 1j * p.Q0 * k1[..., None, None] * np.eye(2)


def dispersion(k, p):
    """Both roots (s_plus, s_minus) of (3.5)-(3.6) (complex; Re s_plus >= Re s_minus),
    including the Im s shift -i k Q0 of the advection."""
    k = _wavenumbers(k)
    c = coefficients(p)
    return _roots(k, c, p.Q0)


def _roots(k, c, Q0=0.0):
    q = k**2
    z1 = c["a1"] + c["a2"] * q
    z2 = c["b1"] + c["b2"] * q + c["b3"] * q**2
    root = np.sqrt((z1**2 - 4 * z2).astype(complex))   # principal branch: Re >= 0
    shift = -1j * Q0 * k
    return -z1 * q / 2 + q / 2 * root + shift, -z1 * q / 2 - q / 2 * root + shift


def growth_rate(k, p):
    """Re s_plus(k), the growth rate of the faster mode."""
    return dispersion(k, p)[0].real


# ---------------------------------------------------------------------------
# Stability, band, most unstable mode
# ---------------------------------------------------------------------------


def _unstable_38(c):
    """Negation of the stability condition (3.8), elementwise."""
    a1, b1, b2, b3 = c["a1"], c["b1"], c["b2"], c["b3"]
    stable = (a1 > 0) & (b1 > 0) & ((b2 > 0) | (4 * b1 * b3 > b2**2))
    return ~stable


def is_unstable(p):
    """True when (3.8) fails, i.e. some wavenumber grows."""
    return bool(_unstable_38(coefficients(p)))


def _negative_set(coeffs):
    """Intervals of q > 0 where the polynomial sum coeffs[n] q^n is negative."""
    c = np.trim_zeros(np.asarray(coeffs, dtype=float)[::-1], "f")   # highest power first
    if c.size == 0:
        return []
    roots = np.roots(c) if c.size > 1 else np.array([])
    cuts = sorted(r.real for r in roots if abs(r.imag) <= 1e-12 * max(1.0, abs(r)) and r.real > 0)
    edges = [0.0] + cuts + [math.inf]
    out = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        mid = 0.5 * (lo + hi) if math.isfinite(hi) else 2.0 * lo + 1.0
        if np.polyval(c, mid) < 0:
            if out and out[-1][1] == lo:
                out[-1] = (out[-1][0], hi)
            else:
                out.append((lo, hi))
    return out


def unstable_intervals(p):
    """Wavenumber intervals with Re s > 0: zeta1(k) < 0 or zeta2(k) < 0 (a monic quadratic
    has a root with positive real part iff one of its coefficients is negative)."""
    c = {n: float(v) for n, v in coefficients(p).items()}
    sets = _negative_set([c["a1"], c["a2"]]) + _negative_set([c["b1"], c["b2"], c["b3"]])
    merged = []
    for lo, hi in sorted(sets):
        if merged and lo <= merged[-1][1]:
            merged[-1] = (merged[-1][0], max(hi, merged[-1][1]))
        else:
            merged.append((lo, hi))
    return [(math.sqrt(lo), math.sqrt(hi)) for lo, hi in merged]


def unstable_band(p):
    """(k_a, k_c) of §3.2 (hull of the unstable wavenumbers; k_a = 0 when a1 < 0 or b1 < 0), or None."""
    iv = unstable_intervals(p)
    if not iv:
        return None
    return iv[0][0], iv[-1][1]


def most_unstable(p, samples=257):
    """(k*, s*): the wavenumber maximising Re s_plus over k > 0 and that growth rate, or None
    when stable.  Brackets the maximum on a grid of the unstable band, then refines it with a
    bounded scalar optimisation."""
    band = unstable_band(p)
    if band is None:
        return None
    k_a, k_c = band
    if not math.isfinite(k_c):
        raise ParameterError("the growth rate is unbounded in k (no stabilising interfacial terms: "
                             f"Gamma1 = {p.Gamma1!r}, Gamma2 = {p.Gamma2!r}, Gamma3 = {p.Gamma3!r})")
    c = coefficients(p)
    g = lambda kk: _roots(np.asarray(kk, dtype=float), c)[0].real
    ks = np.linspace(k_a, k_c, samples)
    i = int(np.argmax(g(ks)))
    lo, hi = ks[max(i - 1, 0)], ks[min(i + 1, samples - 1)]
    res = optimize.minimize_scalar(lambda kk: -float(g(kk)), bounds=(lo, hi), method="bounded",
                                   options={"xatol": 1e-10 * k_c})
    k_star = float(res.x)
    return k_star, float(g(k_star))


def cavity_size_estimate(p):
    """Delta_g ~ pi/k* (§3.2.2), or None when stable."""
    m = most_unstable(p)
    return None if m is None else math.pi / m[0]


def calculate(params) -> Dict:
    """``{k_star, s_star, k_a, k_c, delta_g, unstable}`` for one parameter set (None when stable)."""
    p = params if isinstance(params, Parameters) else from_mapping(_mapping(params))
    band = unstable_band(p)
    if band is None:
        return {"k_star": None, "s_star": None, "k_a": None, "k_c": None, "delta_g": None,
                "unstable": False}
    k_star, s_star = most_unstable(p)
    return {"k_star": k_star, "s_star": s_star, "k_a": band[0], "k_c": band[1],
            "delta_g": math.pi / k_star, "unstable": True}


def _mapping(params):
    if not isinstance(params, Mapping):
        raise ParameterError(f"expected Parameters or a mapping of parameters, got {type(params).__name__}")
    return params


# ---------------------------------------------------------------------------
# Spinodals (Fig 3.3) and the critical deformability (Fig 3.4)
# ---------------------------------------------------------------------------


def _bisect(flag, lo, hi, iterations=60, log=False):
    """Vectorised bisection of the flips of a boolean ``flag(x)`` between lo and hi."""
    f_lo = flag(lo)
    for _ in range(iterations):
        mid = np.sqrt(lo * hi) if log else 0.5 * (lo + hi)
        same = flag(mid) == f_lo
        lo, hi = np.where(same, mid, lo), np.where(same, hi, mid)
    return np.sqrt(lo * hi) if log else 0.5 * (lo + hi)


def unstable_map(p, D, S0, chi_gs=None):
    """(3.8) violated, on broadcast arrays of D, S0 (and chi_gs)."""
    return _unstable_38(coefficients(p, D=D, S0=S0, chi_gs=chi_gs))


def spinodal_S0(p, D_values, samples=400):
    """S0 values where (3.8) changes for each D: array (len(D), n) sorted, NaN-padded.

    S0 ranges over (0, phi0'/phi0) (phi_l0 > 0); crossings closer than the sampling step
    (phi0'/phi0)/samples may be missed."""
    D = _as_array("D_values", D_values, POSITIVE).ravel()
    s_max = (p.phi0 - p.phi_star) / p.phi0
    S = np.linspace(0.0, s_max, samples + 2)[1:-1]
    flags = unstable_map(p, D[:, None], S[None, :])
    rows, cols = np.nonzero(flags[:, 1:] != flags[:, :-1])
    n = max(np.bincount(rows, minlength=D.size).max(initial=0), 1)
    out = np.full((D.size, n), np.nan)
    if rows.size:
        Dr = D[rows]
        roots = _bisect(lambda s: unstable_map(p, Dr, s), S[cols], S[cols + 1])
        slot = np.concatenate([np.arange(c) for c in np.bincount(rows, minlength=D.size)])
        out[rows, slot] = roots
    return out


def spinodal_curves(p, chi_gs_values, D_values, samples=400):
    """{chi_gs: spinodal_S0(p with chi_gs, D_values)} (Fig 3.3)."""
    chis = _as_array("chi_gs_values", chi_gs_values, _RANGES["chi_gs"]).ravel()
    return {float(c): spinodal_S0(p.replace(chi_gs=float(c)), D_values, samples) for c in chis}


def critical_D(p, S0=None, D_range=(1e-3, 1e3), samples=400):
    """Smallest D at which (3.8) first fails, the others as in ``p`` (S0 may be an array);
    None (NaN for arrays) if stable over D_range.  Stable below it (Fig 3.4)."""
    S = np.atleast_1d(_as_array("S0", p.S0 if S0 is None else S0, _RANGES["S0"]))
    lo_D, hi_D = (float(v) for v in D_range)
    check("D_range[0]", lo_D, POSITIVE)
    check("D_range[1]", hi_D, Range(lo_D, math.inf, open_lo=True))
    Ds = np.geomspace(lo_D, hi_D, samples)
    flags = unstable_map(p, Ds[None, :], S[:, None])
    has = flags.any(axis=1)
    first = np.argmax(flags, axis=1)
    out = np.full(S.shape, np.nan)
    ok = has & (first > 0)
    out[has & (first == 0)] = lo_D          # already unstable at the lower end
    if ok.any():
        Sv = S[ok]
        out[ok] = _bisect(lambda d: unstable_map(p, d, Sv), Ds[first[ok] - 1], Ds[first[ok]], log=True)
    if S0 is None or np.ndim(S0) == 0:
        v = float(out[0])
        return None if math.isnan(v) else v
    return out


def minimum_critical_D(p, samples=200):
    """(D_min, S0 at the minimum): the D below which no S0 is unstable (§3.2.1)."""
    s_max = (p.phi0 - p.phi_star) / p.phi0
    S = np.linspace(0.0, s_max, samples + 2)[1:-1]
    Dc = critical_D(p, S)
    if np.all(np.isnan(Dc)):
        return None
    i = int(np.nanargmin(Dc))
    lo, hi = S[max(i - 1, 0)], S[min(i + 1, S.size - 1)]
    res = optimize.minimize_scalar(lambda s: float(critical_D(p, np.array([s]))[0]),
                                   bounds=(lo, hi), method="bounded", options={"xatol": 1e-9})
    return (float(res.fun), float(res.x)) if res.fun <= Dc[i] else (float(Dc[i]), float(S[i]))


def lsa_cavity_size_curve(p, D_values):
    """Fig 3.4 (LSA): arrays D, k_star, s_star, delta_g = pi/k* (NaN where stable)."""
    D = _as_array("D_values", D_values, POSITIVE).ravel()
    ks, ss = np.full(D.size, np.nan), np.full(D.size, np.nan)
    for i, d in enumerate(D):
        m = most_unstable(p.replace(D=float(d)))
        if m is not None:
            ks[i], ss[i] = m
    return {"D": D, "k_star": ks, "s_star": ss, "delta_g": math.pi / ks}


# ---------------------------------------------------------------------------
# Numerical linearisation (verification)
# ---------------------------------------------------------------------------


def discrete_rhs(phi_g, phi, p, dx):
    """Right-hand sides of (2.36)-(2.37) with d = 0 on a periodic grid (central differences,
    face-averaged mobilities), from the physics potentials; works on complex arrays."""
    d1 = lambda f: (np.roll(f, -1) - np.roll(f, 1)) / (2 * dx)
    d2 = lambda f: (np.roll(f, -1) - 2 * f + np.roll(f, 1)) / dx**2

    def div_flux(M, mu):
        face = 0.5 * (M + np.roll(M, -1)) * (np.roll(mu, -1) - mu) / dx
        return (face - np.roll(face, 1)) / dx

    phi_l = phi - phi_g
    Pi_g, Pi_l = physics.interaction_potentials(phi_g, phi, p)
    cap_g, cap_l = physics.capillary_potential_gradients(d2(phi_g), d2(phi_l), p)
    K = physics.korteweg_xx(phi_g, d1(phi_g), d2(phi_g), phi_l, d1(phi_l), d2(phi_l), p)
    sig = physics.effective_stress(phi, 0.0, p)
    mu_g, mu_l = Pi_g + cap_g + sig + K, Pi_l + cap_l + sig + K
    r_g = -p.Q0 * d1(phi_g) + p.Mr * div_flux((1 - phi_g) * phi_g, mu_g) - div_flux(phi_g * phi_l, mu_l)
    r_f = -p.Q0 * d1(phi) + p.Mr * div_flux((1 - phi) * phi_g, mu_g) + div_flux((1 - phi) * phi_l, mu_l)
    return r_g, r_f


def numerical_operator(k, p, cells=32, h=1e-20):
    """A(k) of :func:`discrete_rhs` by complex-step differentiation about the base state,
    on one wavelength 2 pi/k of ``cells`` cells.  Returns (A, dx); compare with
    ``linear_operator(k, p, dx)``."""
    check("k", k, POSITIVE)
    check("cells", cells, Range(4, math.inf, integer=True))
    phi_g0, phi0p = base_state(p)
    dx = 2 * math.pi / k / cells
    x = np.arange(cells) * dx
    mode = np.cos(k * x)
    A = np.zeros((2, 2), dtype=complex)
    zero = np.zeros(cells)
    for j, (dg, df) in enumerate(((h * mode, zero), (zero, h * mode))):
        r = discrete_rhs(phi_g0 + 1j * dg, phi0p + 1j * df, p, dx)
        for i in range(2):
            A[i, j] = 2.0 / cells * np.sum(r[i].imag / h * np.exp(-1j * k * x))
    return A, dx


# ---------------------------------------------------------------------------
# A run against the analysis
# ---------------------------------------------------------------------------


def measured_growth_rates(phi_g, times, p, length=1.0, band=0.9, max_mode=None):
    """Growth rates of the Fourier modes of periodic, uniformly spaced ``phi_g`` snapshots
    (shape (len(times), N)) between the first and last of ``times``, against the linear
    stability analysis of the same grid (the 3-point symbols, :func:`linear_operator` with
    dx = length/N): the modes whose semi-discrete rate is at least ``band`` times the largest.
    The run must still be linear at the last time.  Returns ``{"n", "measured", "predicted",
    "error"}`` (mode numbers, rates, relative errors measured/predicted - 1)."""
    phi_g = np.asarray(phi_g, dtype=float)
    N = phi_g.shape[1]
    amplitude = np.abs(np.fft.rfft(phi_g - phi_g.mean(axis=1, keepdims=True), axis=1))
    n = np.arange(1, amplitude.shape[1])
    k = 2.0 * np.pi * n / length
    predicted = np.linalg.eigvals(linear_operator(k, p, dx=length / N)).real.max(axis=-1)
    near = predicted >= band * predicted.max()
    if max_mode is not None:
        near &= n <= max_mode
    measured = np.log(amplitude[-1, 1:][near] / amplitude[0, 1:][near]) / (times[-1] - times[0])
    return {"n": n[near], "measured": measured, "predicted": predicted[near],
            "error": measured / predicted[near] - 1.0}

"""Reduced equilibrium model of thesis §3.3 and its meta-stability analysis of §4.2.

One gas-rich 'bubble' region of size R (fraction of the current domain) with
uniform fractions phi^b, and a 'wet' region of size 1 - R with phi^w.  The
conservation constraints (3.9)-(3.10),

    R phi_g^b + (1 - R) phi_g^w = phi_g_bar,     R phi_s^b + (1 - R) phi_s^w = phi_s_bar,

and the no-void condition leave (R, phi_g^b, phi_l^b) free.  The total energy
per unit current length is (3.11)

    F_T = R F_M(phi^b) + (1 - R) [F_M(phi^w) + F_E(phi_s^w)],

with F_M the mixing energy per unit current volume (3.12) = (2.20)/(E_mix J),
``physics.mixing_energy``, and F_E = W_el^0(J_w)/J_w (3.13), the neo-Hookean
strain energy (2.43) per unit current volume, J_w = (1 - phi0)/phi_s^w (2.44).
The bubble carries no elastic energy (the skeleton cannot support tension).

As in the thesis, phi_l^b is fixed and F_T is minimised over (R, phi_g^b):
first on a grid in (s, phi_g^b), s = R/R_max(phi_g^b) (see :func:`max_bubble_size`),
then each discrete local minimum is polished with ``scipy.optimize``.

Admissibility.  All wet fractions must lie in (0, 1) and R in [0, R_max).  The
bubble's solid fraction may be exactly 0: (2.20) has no entropy term for the
solid, so nothing keeps phi_s^b off zero, and the cavity minimum lies *on* the
edge phi_s^b = 0 (phi_g^b = 1 - phi_l^b) where dF_T/dphi_g^b < 0: a constrained
(KKT) minimum, not a stationary point.  phi_l^b = 0 is allowed too (x log x -> 0).

Classification of a minimum (thresholds are halfway between the two ideal
states of §3.3, where no minimum is ever found, see ``CAVITY_SOLID_FRACTION``):

* ``homogeneous``: R = 0 (the state phi^w = phi_bar, always a candidate);
* ``cavity``: phi_s^b < phi_s_bar / 2 (ideal cavity: phi_s^b ~ 0);
* ``pore-bubble``: phi_s^b >= phi_s_bar / 2 and phi_g^b > phi_g_bar
  (ideal: phi_s^b ~ phi_s_bar, gas-enriched);
* ``solid-rich``: phi_s^b >= phi_s_bar / 2 and phi_g^b <= phi_g_bar, a gas-poor
  region without elastic energy; not a state of §3.3 (reported if it occurs).

Chapter 4 (§4.1.1, (4.10)): a cavity of size Delta_g^0 at the right of a relaxed
packing of porosity phi0 on [0, 1], compressed by a piston to [delta, 1] that
lets no solid out (and no gas, which never reaches it), has mean fractions
phi_s_bar = (1 - Delta_g^0)(1 - phi0)/(1 - delta), phi_g_bar = Delta_g^0/(1 - delta)
(:func:`compressed_means`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, asdict
from typing import Dict, List, Tuple

import numpy as np
from scipy import optimize

from .. import physics
from ..parameters import OPEN_UNIT, ParameterError, Parameters, Range, check

#: R below which a state is called homogeneous
HOMOGENEOUS_R = 1e-6
#: a bubble with phi_s^b < CAVITY_SOLID_FRACTION * phi_s_bar is a cavity
CAVITY_SOLID_FRACTION = 0.5
#: step of the one-sided test that R = 0 is a local minimum
_R_PROBE = 1e-7

UNIT = Range(0.0, 1.0)
HALF_OPEN_UNIT = Range(0.0, 1.0, open_hi=True)

#: calculator settings: {name: (default, allowed range, doc)}; defaults = Fig 3.7
SETTINGS: Dict[str, Tuple[float, Range, str]] = {
    "phi_s_bar": (0.52, OPEN_UNIT, "mean solid fraction phi_s_bar of the domain (3.10)"),
    "phi_g_bar": (0.288, OPEN_UNIT, "mean gas fraction phi_g_bar of the domain (3.9)"),
    "phi_l_b": (0.01, HALF_OPEN_UNIT, "fixed liquid fraction phi_l^b in the bubble (§3.3)"),
}


# ---------------------------------------------------------------------------
# validation
# ---------------------------------------------------------------------------


def _check_all(name, values, allowed):
    """``check`` every element of an array (reports the first offending value)."""
    arr = np.asarray(values, dtype=float).ravel()
    for v in arr:
        if not allowed.contains(float(v)):
            check(name, float(v), allowed)


def check_means(phi_s_bar, phi_g_bar, phi_l_b=None):
    """Validate the mean fractions (and phi_l^b); they must leave some liquid."""
    check("phi_s_bar", phi_s_bar, OPEN_UNIT)
    check("phi_g_bar", phi_g_bar, OPEN_UNIT)
    check("phi_g_bar + phi_s_bar", phi_g_bar + phi_s_bar, Range(0.0, 1.0, open_hi=True))
    if phi_l_b is not None:
        check("phi_l_b", phi_l_b, HALF_OPEN_UNIT)


# ---------------------------------------------------------------------------
# fractions and energies (3.9)-(3.13)
# ---------------------------------------------------------------------------


def wet_fractions(R, phi_g_b, phi_l_b, phi_s_bar, phi_g_bar):
    """(phi_g^w, phi_s^w, phi_l^w) from the constraints (3.9)-(3.10) and no-void."""
    R = np.asarray(R, dtype=float)
    phi_s_b = 1.0 - phi_g_b - phi_l_b
    with np.errstate(divide="ignore", invalid="ignore"):
        phi_g_w = (phi_g_bar - R * phi_g_b) / (1.0 - R)
        phi_s_w = (phi_s_bar - R * phi_s_b) / (1.0 - R)
    return phi_g_w, phi_s_w, 1.0 - phi_g_w - phi_s_w


def max_bubble_size(phi_g_b, phi_l_b, phi_s_bar, phi_g_bar):
    """R_max: the largest R with every wet fraction >= 0, min_a (phi_a_bar/phi_a^b), <= 1."""
    phi_g_b = np.asarray(phi_g_b, dtype=float)
    phi_s_b = 1.0 - phi_g_b - phi_l_b
    phi_l_bar = 1.0 - phi_s_bar - phi_g_bar
    out = np.ones_like(phi_g_b)
    with np.errstate(divide="ignore"):
        for bar, b in ((phi_g_bar, phi_g_b), (phi_s_bar, phi_s_b), (phi_l_bar, phi_l_b)):
            b = np.broadcast_to(b, out.shape)
            out = np.where(b > 0, np.minimum(out, bar / np.where(b > 0, b, 1.0)), out)
    return out


def admissible(R, phi_g_b, phi_l_b, phi_s_bar, phi_g_bar):
    """R in [0, 1), bubble fractions in [0, 1] (phi_g^b > 0), wet fractions in (0, 1)."""
    R = np.asarray(R, dtype=float)
    phi_s_b = 1.0 - phi_g_b - phi_l_b
    g, s, l = wet_fractions(R, phi_g_b, phi_l_b, phi_s_bar, phi_g_bar)
    ok = (R >= 0) & (R < 1) & (phi_g_b > 0) & (phi_g_b <= 1) & (phi_s_b >= -1e-15)
    for w in (g, s, l):
        ok &= (w > 0) & (w < 1)
    return ok


def energy_parts(R, phi_g_b, phi_l_b, phi_s_bar, phi_g_bar, p: Parameters):
    """Mixing part R F_M^b + (1-R) F_M^w, elastic part (1-R) F_E^w and F_T of (3.11).

    Vectorised over broadcastable R, phi_g_b; NaN where not admissible."""
    R, phi_g_b = np.broadcast_arrays(np.asarray(R, float), np.asarray(phi_g_b, float))
    ok = admissible(R, phi_g_b, phi_l_b, phi_s_bar, phi_g_bar)
    g, s, _ = wet_fractions(R, phi_g_b, phi_l_b, phi_s_bar, phi_g_bar)
    g = np.where(ok, g, phi_g_bar)
    s = np.where(ok, s, phi_s_bar)
    bubble_porosity = np.minimum(phi_g_b + phi_l_b, 1.0)
    F_M_b = physics.mixing_energy(np.where(ok, phi_g_b, phi_g_bar), np.where(ok, bubble_porosity, 0.5), p)
    F_M_w = physics.mixing_energy(g, 1.0 - s, p)
    F_E_w = elastic_energy(s, p)
    mixing = np.where(ok, R * F_M_b + (1.0 - R) * F_M_w, np.nan)
    elastic = np.where(ok, (1.0 - R) * F_E_w, np.nan)
    return mixing, elastic, mixing + elastic


def elastic_energy(phi_s_w, p: Parameters):
    """F_E (3.13) = W_el^0(J_w)/J_w with J_w = (1 - phi0)/phi_s^w, i.e. (2.44)."""
    J = physics.jacobian(1.0 - np.asarray(phi_s_w, float), p.phi0)
    return physics.skeleton(p).energy_1d(J) / J


def total_energy(R, phi_g_b, phi_l_b, phi_s_bar, phi_g_bar, p: Parameters):
    """F_T of (3.11) (NaN where not admissible)."""
    return energy_parts(R, phi_g_b, phi_l_b, phi_s_bar, phi_g_bar, p)[2]


def homogeneous_energy(phi_s_bar, phi_g_bar, p: Parameters):
    """F_T at R = 0: F_M(phi_bar) + F_E(phi_s_bar)."""
    return float(physics.mixing_energy(phi_g_bar, 1.0 - phi_s_bar, p) + elastic_energy(phi_s_bar, p))


def state_energy(R, phi_g_b, phi_l_b, phi_s_bar, phi_g_bar, p: Parameters):
    """F_T for one state, validating the inputs (ParameterError names the culprit)."""
    check_means(phi_s_bar, phi_g_bar, phi_l_b)
    check("R", R, UNIT)
    check("phi_g_b", phi_g_b, Range(0.0, 1.0, open_lo=True))
    check("phi_g_b + phi_l_b", phi_g_b + phi_l_b, UNIT)
    if R == 0:
        return homogeneous_energy(phi_s_bar, phi_g_bar, p)
    Rmax = float(max_bubble_size(phi_g_b, phi_l_b, phi_s_bar, phi_g_bar))
    check("R", R, Range(0.0, Rmax, open_hi=True))
    return float(total_energy(R, phi_g_b, phi_l_b, phi_s_bar, phi_g_bar, p))


def classify(R, phi_g_b, phi_l_b, phi_s_bar, phi_g_bar):
    """'homogeneous', 'cavity', 'pore-bubble' or 'solid-rich' (thresholds in the module doc)."""
    if R < HOMOGENEOUS_R:
        return "homogeneous"
    phi_s_b = 1.0 - phi_g_b - phi_l_b
    if phi_s_b < CAVITY_SOLID_FRACTION * phi_s_bar:
        return "cavity"
    return "pore-bubble" if phi_g_b > phi_g_bar else "solid-rich"


# ---------------------------------------------------------------------------
# minimisation
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class State:
    """One local minimum of F_T (R = 0 for the homogeneous state, phi_g_b then = phi_g_bar)."""

    state: str
    R: float
    phi_g_b: float
    phi_l_b: float
    F_T: float
    phi_g_w: float
    phi_s_w: float
    edge: bool  # on phi_s^b = 0 (constrained minimum)

    def record(self) -> dict:
        return asdict(self)


def _grid(n_s, n_g, phi_l_b, phi_s_bar, phi_g_bar):
    """(s, phi_g^b) grid; R = s R_max(phi_g^b), s clustered towards 1 where the wet
    gas fraction becomes exponentially small."""
    t = np.linspace(0.0, 1.0, n_s + 1)[1:-1]
    s = 1.0 - (1.0 - t) ** 3
    g_hi = 1.0 - phi_l_b
    g = np.linspace(g_hi / n_g, g_hi, n_g)
    Rmax = max_bubble_size(g, phi_l_b, phi_s_bar, phi_g_bar)
    return s, g, s[:, None] * Rmax[None, :]


def _discrete_minima(F):
    """Indices of grid points not above any of their 8 neighbours (NaN = +inf)."""
    G = np.where(np.isfinite(F), F, np.inf)
    P = np.pad(G, 1, constant_values=np.inf)
    is_min = np.isfinite(G)
    n, m = G.shape
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di or dj:
                is_min &= G <= P[1 + di:1 + di + n, 1 + dj:1 + dj + m]
    return np.argwhere(is_min)


def _polish(i, j, s, g, F, phi_l_b, phi_s_bar, phi_g_bar, p):
    """Minimise F_T near grid point (i, j) within the neighbouring cells, in (s, phi_g^b)."""
    g_hi = 1.0 - phi_l_b
    s_lo, s_hi = s[max(i - 2, 0)] if i >= 2 else 0.0, s[i + 2] if i + 2 < len(s) else 1.0 - 1e-14
    g_lo, g_up = g[max(j - 2, 0)] if j >= 2 else g[0] * 1e-3, g[min(j + 2, len(g) - 1)]

    def f(x):
        sx, gx = x
        R = sx * float(max_bubble_size(gx, phi_l_b, phi_s_bar, phi_g_bar))
        val = total_energy(R, gx, phi_l_b, phi_s_bar, phi_g_bar, p)
        return float(val) if np.isfinite(val) else 1e10

    x0 = np.array([s[i], g[j]])
    res = optimize.minimize(f, x0, method="L-BFGS-B", bounds=[(s_lo, s_hi), (g_lo, min(g_up, g_hi))],
                            options=dict(ftol=1e-15, gtol=1e-12, maxiter=500))
    x = res.x if res.fun <= F[i, j] else x0
    # a Nelder-Mead refinement copes with the steep wall at s -> 1
    res2 = optimize.minimize(f, x, method="Nelder-Mead",
                             options=dict(xatol=1e-12, fatol=1e-15, maxiter=4000))
    sx, gx = res2.x if res2.fun <= f(x) else x
    gx = min(gx, g_hi)
    if not 0 <= sx < 1:
        sx, gx = x
    R = sx * float(max_bubble_size(gx, phi_l_b, phi_s_bar, phi_g_bar))
    return R, gx


def _polish_edge(i, s, phi_l_b, phi_s_bar, phi_g_bar, p):
    """Minimise F_T in R on the edge phi_s^b = 0 near grid row i."""
    g = 1.0 - phi_l_b
    Rmax = float(max_bubble_size(g, phi_l_b, phi_s_bar, phi_g_bar))
    lo = s[i - 1] if i >= 1 else 0.0
    hi = s[i + 1] if i + 1 < len(s) else 1.0
    f = lambda R: float(total_energy(R, g, phi_l_b, phi_s_bar, phi_g_bar, p))
    res = optimize.minimize_scalar(f, bounds=(lo * Rmax, hi * Rmax * (1 - 1e-15)), method="bounded",
                                   options=dict(xatol=1e-14))
    return float(res.x), g


def _homogeneous_is_minimum(phi_l_b, phi_s_bar, phi_g_bar, p, g):
    """R = 0 is a local minimum if no bubble composition lowers F_T at R = _R_PROBE."""
    F0 = homogeneous_energy(phi_s_bar, phi_g_bar, p)
    F = total_energy(_R_PROBE, g, phi_l_b, phi_s_bar, phi_g_bar, p)
    return bool(np.nanmin(F) >= F0), F0


def _make_state(R, g, phi_l_b, phi_s_bar, phi_g_bar, p, edge=False):
    gw, sw, _ = wet_fractions(R, g, phi_l_b, phi_s_bar, phi_g_bar)
    return State(classify(R, g, phi_l_b, phi_s_bar, phi_g_bar), float(R), float(g), float(phi_l_b),
                 float(total_energy(R, g, phi_l_b, phi_s_bar, phi_g_bar, p)), float(gw), float(sw),
                 bool(edge))


@dataclass(frozen=True)
class Equilibria:
    global_minimum: State
    local_minima: List[State]  # sorted by energy, the global one first


def find_minima(p: Parameters, phi_s_bar: float, phi_g_bar: float, phi_l_b: float,
                n_s: int = 240, n_g: int = 240) -> Equilibria:
    """All local minima of F_T over (R, phi_g^b) at fixed phi_l^b, and the global one."""
    check_means(phi_s_bar, phi_g_bar, phi_l_b)
    check("n_s", n_s, Range(10, 10000, integer=True))
    check("n_g", n_g, Range(10, 10000, integer=True))
    s, g, R = _grid(n_s, n_g, phi_l_b, phi_s_bar, phi_g_bar)
    F = total_energy(R, g[None, :], phi_l_b, phi_s_bar, phi_g_bar, p)
    states: List[State] = []
    for i, j in _discrete_minima(F):
        if j == len(g) - 1:
            Rm, gm = _polish_edge(i, s, phi_l_b, phi_s_bar, phi_g_bar, p)
        else:
            Rm, gm = _polish(i, j, s, g, F, phi_l_b, phi_s_bar, phi_g_bar, p)
        edge = gm >= 1.0 - phi_l_b - 1e-12
        if Rm < HOMOGENEOUS_R:
            continue  # handled by the homogeneous candidate below
        states.append(_make_state(Rm, gm, phi_l_b, phi_s_bar, phi_g_bar, p, edge))
    is_min, F0 = _homogeneous_is_minimum(phi_l_b, phi_s_bar, phi_g_bar, p, g)
    if is_min or not states:
        states.append(State("homogeneous", 0.0, float(phi_g_bar), float(phi_l_b), F0,
                            float(phi_g_bar), float(phi_s_bar), False))
    states = _unique(states)
    states.sort(key=lambda st: st.F_T)
    best = states[0]
    if not is_min and F0 < best.F_T:  # cannot happen for a true minimum; guard the grid
        best = State("homogeneous", 0.0, float(phi_g_bar), float(phi_l_b), F0,
                     float(phi_g_bar), float(phi_s_bar), False)
    return Equilibria(best, states)


def _unique(states, tol=1e-6):
    out: List[State] = []
    for st in sorted(states, key=lambda st: st.F_T):
        if all(abs(st.R - o.R) > tol or abs(st.phi_g_b - o.phi_g_b) > tol for o in out):
            out.append(st)
    return out


# ---------------------------------------------------------------------------
# calculator for the CLI
# ---------------------------------------------------------------------------


def resolve_settings(settings: dict | None) -> dict:
    """Defaults of :data:`SETTINGS` overridden by ``settings``, validated."""
    settings = dict(settings or {})
    unknown = set(settings) - set(SETTINGS)
    if unknown:
        raise ParameterError(f"unknown setting(s) {sorted(unknown)}; known: {', '.join(SETTINGS)}")
    out = {}
    for name, (default, allowed, _) in SETTINGS.items():
        value = settings.get(name, default)
        check(name, value, allowed)
        out[name] = float(value)
    check_means(out["phi_s_bar"], out["phi_g_bar"], out["phi_l_b"])
    return out


def calculate(params: Parameters, settings: dict | None = None) -> dict:
    """Global and local minima of the reduced model (3.9)-(3.13), JSON-ready."""
    st = resolve_settings(settings)
    eq = find_minima(params, st["phi_s_bar"], st["phi_g_bar"], st["phi_l_b"])
    keys = ("state", "R", "phi_g_b", "phi_l_b", "F_T")
    g = eq.global_minimum
    out = {k: getattr(g, k) for k in keys}
    out["local_minima"] = [{k: getattr(m, k) for k in keys} | {"phi_g_w": m.phi_g_w, "phi_s_w": m.phi_s_w}
                           for m in eq.local_minima]
    out["settings"] = st
    out["parameters"] = params.as_dict()
    return out


# ---------------------------------------------------------------------------
# §3.3.1: a pure cavity (Fig 3.6)
# ---------------------------------------------------------------------------


def cavity_energy_curve(p: Parameters, phi_s_bar, phi_g_bar, phi_l_b, n=400):
    """(R, mixing, elastic, total) along a cavity with phi_s^b = 0, phi_g^b = 1 - phi_l^b
    (§3.3.1 sets phi_g^b = 1), for R in [0, R_max)."""
    check_means(phi_s_bar, phi_g_bar, phi_l_b)
    g = 1.0 - phi_l_b
    Rmax = float(max_bubble_size(g, phi_l_b, phi_s_bar, phi_g_bar))
    R = Rmax * (1.0 - (1.0 - np.linspace(0.0, 1.0, n + 1)[:-1]) ** 2)
    R[-1] = Rmax * (1 - 1e-9)
    mixing, elastic, total = energy_parts(R, g, phi_l_b, phi_s_bar, phi_g_bar, p)
    return R, mixing, elastic, total


def minimise_along_cavity(part, p, phi_s_bar, phi_g_bar, phi_l_b):
    """argmin over R of the mixing (``part=0``), elastic (1) or total (2) energy of the cavity."""
    g = 1.0 - phi_l_b
    f = lambda R: float(energy_parts(R, g, phi_l_b, phi_s_bar, phi_g_bar, p)[part])
    R, *_ = cavity_energy_curve(p, phi_s_bar, phi_g_bar, phi_l_b, 800)
    vals = energy_parts(R, g, phi_l_b, phi_s_bar, phi_g_bar, p)[part]
    k = int(np.nanargmin(vals))
    lo, hi = R[max(k - 1, 0)], R[min(k + 1, len(R) - 1)]
    if k == 0:
        return 0.0, f(0.0)
    res = optimize.minimize_scalar(f, bounds=(lo, hi), method="bounded", options=dict(xatol=1e-13))
    return float(res.x), float(res.fun)


# ---------------------------------------------------------------------------
# §3.3.2: regime diagram (Fig 3.7) and crossover (Fig 3.8)
# ---------------------------------------------------------------------------

STATE_CODES = {"homogeneous": 0, "cavity": 1, "pore-bubble": 2, "solid-rich": 3}


def regime_map(p: Parameters, D_values, chi_gs_values, phi_s_bar, phi_g_bar, phi_l_b,
               n_s=200, n_g=300) -> Dict[str, np.ndarray]:
    """Lowest F_T of each class on the (s, phi_g^b) grid, for every (D, chi_gs).

    F_M is linear in chi_gs and F_E is proportional to 1/D, so
    F_T = A + chi_gs B + C / D on the grid; the parameter sweep is one broadcast.
    Returns arrays of shape (len(chi_gs), len(D)): ``F_cavity``, ``F_pore_bubble``,
    ``F_solid_rich``, ``F_homogeneous`` and ``state`` (codes of :data:`STATE_CODES`)."""
    check_means(phi_s_bar, phi_g_bar, phi_l_b)
    D = np.asarray(D_values, float)
    chi = np.asarray(chi_gs_values, float)
    _check_all("D", D, Range(0.0, math.inf, open_lo=True))
    _check_all("chi_gs", chi, Range())
    s, g, R = _grid(n_s, n_g, phi_l_b, phi_s_bar, phi_g_bar)
    G = np.broadcast_to(g[None, :], R.shape)
    p0, p1, pD = p.replace(chi_gs=0.0), p.replace(chi_gs=1.0), p.replace(D=1.0)
    M0, _, _ = energy_parts(R, G, phi_l_b, phi_s_bar, phi_g_bar, p0)
    M1, _, _ = energy_parts(R, G, phi_l_b, phi_s_bar, phi_g_bar, p1)
    _, E1, _ = energy_parts(R, G, phi_l_b, phi_s_bar, phi_g_bar, pD)
    ok = np.isfinite(M0) & np.isfinite(E1)
    A, B, C = M0[ok], (M1 - M0)[ok], E1[ok]
    phi_s_b = (1.0 - G - phi_l_b)[ok]
    cav = phi_s_b < CAVITY_SOLID_FRACTION * phi_s_bar
    pb = ~cav & (G[ok] > phi_g_bar)
    sr = ~cav & ~pb
    h0 = homogeneous_energy(phi_s_bar, phi_g_bar, p0)
    hB = homogeneous_energy(phi_s_bar, phi_g_bar, p1) - h0
    hC = float(elastic_energy(phi_s_bar, pD))
    h0 -= hC
    out = {k: np.full((len(chi), len(D)), np.inf) for k in ("F_cavity", "F_pore_bubble", "F_solid_rich")}
    for k, Dk in enumerate(D):
        T = (A + C / Dk)[None, :] + chi[:, None] * B[None, :]
        for name, mask in (("F_cavity", cav), ("F_pore_bubble", pb), ("F_solid_rich", sr)):
            if mask.any():
                out[name][:, k] = T[:, mask].min(axis=1)
    out["F_homogeneous"] = h0 + chi[:, None] * hB + hC / D[None, :]
    stack = np.stack([out["F_homogeneous"], out["F_cavity"], out["F_pore_bubble"], out["F_solid_rich"]])
    out["state"] = np.argmin(stack, axis=0)
    return out


def crossover(f_diff, lo, hi, n=24, xtol=1e-6, log=True):
    """Roots of ``f_diff`` on [lo, hi] (sign changes on an n-point scan, then brentq)."""
    xs = np.geomspace(lo, hi, n) if log else np.linspace(lo, hi, n)
    vals = [f_diff(x) for x in xs]
    roots = []
    for a, b, fa, fb in zip(xs[:-1], xs[1:], vals[:-1], vals[1:]):
        if np.isfinite(fa) and np.isfinite(fb) and fa * fb < 0:
            roots.append(float(optimize.brentq(f_diff, a, b, xtol=xtol)))
    return roots


def branch_minima(eq: Equilibria) -> Dict[str, State]:
    """The lowest local minimum of each class present in ``eq``."""
    out: Dict[str, State] = {}
    for m in eq.local_minima:  # sorted by energy
        out.setdefault(m.state, m)
    return out


def cavity_minus_pore_bubble(p, phi_s_bar, phi_g_bar, phi_l_b, **grid):
    """F_T(cavity) - F_T(pore-bubble) of the lowest local minima of each class (NaN if one is absent)."""
    b = branch_minima(find_minima(p, phi_s_bar, phi_g_bar, phi_l_b, **grid))
    if "cavity" not in b or "pore-bubble" not in b:
        return math.nan
    return b["cavity"].F_T - b["pore-bubble"].F_T


def crossover_D(p, chi_gs, phi_s_bar=0.52, phi_g_bar=0.288, phi_l_b=0.01, D_range=(0.05, 4.0)):
    """Deformabilities where cavity and pore-bubble minima have equal F_T (Fig 3.8)."""
    check("chi_gs", chi_gs, Range())
    f = lambda D: cavity_minus_pore_bubble(p.replace(D=D, chi_gs=chi_gs), phi_s_bar, phi_g_bar, phi_l_b)
    return crossover(f, *D_range)


# ---------------------------------------------------------------------------
# §4.2: cavity collapse under a piston (Figs 4.5, 4.6)
# ---------------------------------------------------------------------------


def compressed_means(delta, phi0, Delta_g0=0.18):
    """(phi_s_bar, phi_g_bar) in [delta, 1] for the initial state (4.10): a cavity of size
    Delta_g0 at the right of a relaxed packing (porosity phi0); solid and gas conserved."""
    check("Delta_g0", Delta_g0, OPEN_UNIT)
    check("phi0", phi0, OPEN_UNIT)
    L = 1.0 - np.asarray(delta, float)
    phi_s_bar = (1.0 - Delta_g0) * (1.0 - phi0) / L
    phi_g_bar = Delta_g0 / L
    delta_max = 1.0 - ((1.0 - Delta_g0) * (1.0 - phi0) + Delta_g0)
    _check_all("delta", delta, Range(0.0, delta_max, open_hi=True))
    return phi_s_bar, phi_g_bar


def landscape(p: Parameters, phi_s_bar, phi_g_bar, phi_l_b, n_g=300, n_s=1500):
    """min over R of F_T at each phi_g^b, and the minimising R (Fig 4.5)."""
    check_means(phi_s_bar, phi_g_bar, phi_l_b)
    s, g, R = _grid(n_s, n_g, phi_l_b, phi_s_bar, phi_g_bar)
    F = total_energy(R, g[None, :], phi_l_b, phi_s_bar, phi_g_bar, p)
    F = np.where(np.isfinite(F), F, np.inf)
    k = np.argmin(F, axis=0)
    cols = np.arange(len(g))
    F_min, R_opt = F[k, cols], R[k, cols]
    F0 = homogeneous_energy(phi_s_bar, phi_g_bar, p)
    R_opt = np.where(F0 < F_min, 0.0, R_opt)
    return g, np.minimum(F_min, F0), R_opt


def bifurcation(p: Parameters, deltas, phi_l_b=0.01, Delta_g0=0.18, **grid) -> Dict[str, np.ndarray]:
    """Local minima of each class against piston position delta (Fig 4.6).

    Arrays over ``deltas`` (NaN where the branch does not exist): for each class c in
    cavity, pore_bubble, solid_rich: ``<c>_phi_g_b``, ``<c>_phi_g_w``, ``<c>_R``, ``<c>_F``,
    and ``global`` (state codes) and the means."""
    deltas = np.asarray(deltas, float)
    sb, gb = compressed_means(deltas, p.phi0, Delta_g0)
    names = {"cavity": "cavity", "pore-bubble": "pore_bubble", "solid-rich": "solid_rich",
             "homogeneous": "homogeneous"}
    out = {f"{c}_{q}": np.full(len(deltas), np.nan) for c in names.values()
           for q in ("phi_g_b", "phi_g_w", "R", "F")}
    out["global"] = np.zeros(len(deltas), int)
    for k, d in enumerate(deltas):
        eq = find_minima(p, float(sb[k]), float(gb[k]), phi_l_b, **grid)
        for c, m in branch_minima(eq).items():
            n = names[c]
            out[f"{n}_phi_g_b"][k], out[f"{n}_phi_g_w"][k] = m.phi_g_b, m.phi_g_w
            out[f"{n}_R"][k], out[f"{n}_F"][k] = m.R, m.F_T
        out["global"][k] = STATE_CODES[eq.global_minimum.state]
    out.update(delta=deltas, phi_s_bar=sb, phi_g_bar=gb)
    return out


def branch_onset(p, delta_lo, delta_hi, state="pore-bubble", phi_l_b=0.01, Delta_g0=0.18, tol=1e-4):
    """Bisection for the delta at which the local minimum ``state`` appears: absent at
    ``delta_lo``, present at ``delta_hi``."""
    def present(d):
        sb, gb = compressed_means(d, p.phi0, Delta_g0)
        return state in branch_minima(find_minima(p, float(sb), float(gb), phi_l_b))
    if present(delta_lo) or not present(delta_hi):
        raise ValueError(f"{state} branch does not appear between delta = {delta_lo} and {delta_hi}")
    while delta_hi - delta_lo > tol:
        mid = 0.5 * (delta_lo + delta_hi)
        if present(mid):
            delta_hi = mid
        else:
            delta_lo = mid
    return 0.5 * (delta_lo + delta_hi)


def exchange_delta(p, delta_lo, delta_hi, phi_l_b=0.01, Delta_g0=0.18):
    """delta at which the pore-bubble becomes the global minimum (equal F_T)."""
    def f(d):
        sb, gb = compressed_means(d, p.phi0, Delta_g0)
        return cavity_minus_pore_bubble(p, float(sb), float(gb), phi_l_b)
    return crossover(f, delta_lo, delta_hi, n=8, log=False, xtol=1e-6)


# ---------------------------------------------------------------------------
# Fig 2.2: minima of the mixing energy (2.20) on the simplex
# ---------------------------------------------------------------------------


def mixing_gradient(phi_g, phi_l, p: Parameters, h=1e-7):
    """(dF/dphi_g, dF/dphi_l) of (2.20)/(E_mix J) at fixed phi_l resp. phi_g (phi_s = 1 - phi_g - phi_l),
    by central differences of ``physics.mixing_energy`` (which extends smoothly to phi_s < 0)."""
    f = lambda g, l: physics.mixing_energy(g, g + l, p)
    hg, hl = h * min(1.0, phi_g), h * min(1.0, phi_l)
    return ((f(phi_g + hg, phi_l) - f(phi_g - hg, phi_l)) / (2 * hg),
            (f(phi_g, phi_l + hl) - f(phi_g, phi_l - hl)) / (2 * hl))


@dataclass(frozen=True)
class SimplexMinimum:
    phi_g: float
    phi_l: float
    phi_s: float
    F: float
    edge: bool  # on phi_s = 0


def mixing_minima(p: Parameters, n=200) -> List[SimplexMinimum]:
    """Local minima of the mixing energy (2.20) on the simplex.

    Interior minima: discrete minima of a grid in (log phi_g, log phi_l), polished by
    Nelder-Mead in those variables.  Edges phi_g = 0 and phi_l = 0 cannot hold a
    minimum (the entropy's inward derivative is -inf), but phi_s = 0 can (no solid
    entropy): there F is minimised along the edge and kept if both inward derivatives
    -dF/dphi_g, -dF/dphi_l are >= 0 (KKT)."""
    f = lambda g, l: physics.mixing_energy(g, g + l, p)
    u = np.linspace(np.log(1e-12), 0.0, n)
    U, V = np.meshgrid(u, u, indexing="ij")
    g, l = np.exp(U), np.exp(V)
    F = np.where(g + l < 1.0, f(g, l), np.nan)
    found: List[SimplexMinimum] = []

    def fuv(x):
        a, b = np.exp(x)
        return float(f(a, b)) if a + b < 1.0 and x.max() < 0 else 1e10

    for i, j in _discrete_minima(F):
        res = optimize.minimize(fuv, [U[i, j], V[i, j]], method="Nelder-Mead",
                                options=dict(xatol=1e-12, fatol=1e-16, maxiter=20000))
        a, b = np.exp(res.x)
        if 1.0 - a - b > 1e-6 and res.fun < 1e9:
            found.append(SimplexMinimum(float(a), float(b), float(1 - a - b), float(res.fun), False))
    # the edge phi_s = 0, in x = logit(phi_g)
    x = np.linspace(-30, 30, 4001)
    fe = lambda t: float(f(1 / (1 + np.exp(-t)), 1 / (1 + np.exp(t))))
    vals = np.array([fe(t) for t in x])
    for k in range(1, len(x) - 1):
        if vals[k] <= vals[k - 1] and vals[k] <= vals[k + 1]:
            t = optimize.minimize_scalar(fe, bounds=(x[k - 1], x[k + 1]), method="bounded",
                                         options=dict(xatol=1e-12)).x
            a, b = 1 / (1 + np.exp(-t)), 1 / (1 + np.exp(t))
            dg, dl = mixing_gradient(a, b, p)
            if dg <= 0 and dl <= 0:
                found.append(SimplexMinimum(float(a), float(b), 0.0, float(f(a, b)), True))
    out: List[SimplexMinimum] = []
    for m in sorted(found, key=lambda m: m.F):
        if all(abs(np.log(m.phi_g / o.phi_g)) > 1e-3 or abs(np.log(m.phi_l / o.phi_l)) > 1e-3 for o in out):
            out.append(m)
    return out

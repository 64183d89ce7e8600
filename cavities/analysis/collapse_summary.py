"""The numbers the Chapter 4 figures report per collapse run and over a set of runs: the
plateau (its snapshots, saturation, the three-state coexistence it is compared with), the
stress slopes before invasion and after collapse, power-law fits, the toy model mapped onto a
run (§4.3.1), and the comparisons between runs (Fig 4.2's companions, Fig 4.4's branches).
Each works on :func:`cavities.analysis.collapse_diagnostics.diagnose_collapse` output or on
saved results."""
from __future__ import annotations

import math
from typing import Dict

import numpy as np

from ..parameters import ParameterError, from_mapping
from ..results import finite_or_none
from . import coexistence, toy
from . import collapse_diagnostics as cd



# -- shared diagnostics ---------------------------------------------------------------
def plateau_mask(diag: cd.CollapseDiagnostics) -> np.ndarray:
    """Snapshots of the stress plateau, the window over which ``diagnose_collapse`` averages
    sigma_plat: advancing piston, delta in [d_inv + f (end - d_inv), end - f (end - d_inv)]
    (end = delta_2; without a collapse, the last advancing snapshot and no upper trim)."""
    d = diag.column("delta")
    advancing = np.concatenate([[True], np.diff(d) >= 0])
    if not math.isfinite(diag.delta_invaded):
        return np.zeros(len(d), bool)
    f, d_inv = diag.thresholds["trim"], diag.delta_invaded
    collapsed = math.isfinite(diag.delta_2)
    end = diag.delta_2 if collapsed else float(d[advancing].max())
    lo, hi = d_inv + f * (end - d_inv), (end - f * (end - d_inv)) if collapsed else end
    return (d >= lo) & (d <= hi) & advancing


#: plateau snapshots in which the invaded region must have a core for its mean to count.
#: Fewer means a region that formed within ~0.025 of piston travel before the run ended, whose
#: core is still filling (Fig 4.7's D = 0.5, chi_gs = 2.5, chi_gsl = 1: 0.8122 ... 0.8165 over
#: its 6 core snapshots, rising towards the coexisting 0.8185); the runs that reach the
#: collapse have 11 (the Fig 4.4 cycle) to 100+.
MIN_CORE_SNAPSHOTS = 10


def plateau_saturation(diag: cd.CollapseDiagnostics, column="S_g_invaded") -> float:
    """S_g bar of Fig 4.7b: the mean over the plateau snapshots of the mean gas saturation
    of the invaded region (NaN if there is no plateau); ``column="S_g_core"``: of its core,
    the diffuse edges left out (NaN if fewer than MIN_CORE_SNAPSHOTS snapshots have one)."""
    S = diag.column(column)[plateau_mask(diag)]
    S = S[np.isfinite(S)]
    if column == "S_g_core" and S.size < MIN_CORE_SNAPSHOTS:
        return math.nan
    return float(np.mean(S)) if S.size else math.nan


def pre_invasion_slope(diag: cd.CollapseDiagnostics) -> float:
    """d sigma bar/d delta on delta in [d_inv/4, 3 d_inv/4] of the advance (the fit behind
    delta_1; a retraction's snapshots are not part of it)."""
    d, s = diag.column("delta"), diag.column("sigma_bar")
    if not math.isfinite(diag.delta_invaded):
        return math.nan
    advance = np.arange(len(d)) <= int(np.argmax(d))
    pre = advance & (d >= 0.25 * diag.delta_invaded) & (d <= 0.75 * diag.delta_invaded)
    return float(np.polyfit(d[pre], s[pre], 1)[0]) if pre.sum() >= 2 else math.nan


#: window of the post-collapse slope: delta in (delta_2 + lo, delta_2 + hi] while advancing
POST_COLLAPSE_WINDOW = (0.01, 0.06)


def post_collapse_slope(diag: cd.CollapseDiagnostics, window=POST_COLLAPSE_WINDOW) -> float:
    """d sigma bar/d delta just after the collapse (advancing piston), the regime §4.1.2 says
    stiffens beyond the pre-invasion slope.  A fixed window past delta_2: late in a long
    advance, dissolved gas compressed at the piston can separate (a jump in sigma bar)."""
    d, s = diag.column("delta"), diag.column("sigma_bar")
    if not math.isfinite(diag.delta_2):
        return math.nan
    advancing = np.concatenate([[True], np.diff(d) > 0])
    turn = int(np.argmax(d))
    sel = advancing & (np.arange(len(d)) <= turn) & (d > diag.delta_2 + window[0]) & (d <= diag.delta_2 + window[1])
    return float(np.polyfit(d[sel], s[sel], 1)[0]) if sel.sum() >= 3 else math.nan


_COEXISTENCE: Dict[tuple, object] = {}


def plateau_coexistence(p):
    """:func:`cavities.analysis.coexistence.plateau_coexistence` of ``p`` (a mapping), cached;
    None where no three-state coexistence exists."""
    key = tuple(sorted(p.items()))
    if key not in _COEXISTENCE:
        try:
            _COEXISTENCE[key] = coexistence.plateau_coexistence(from_mapping(p))
        except RuntimeError:
            _COEXISTENCE[key] = None
    return _COEXISTENCE[key]


def case_numbers(r) -> Dict:
    """The per-run numbers every Chapter 4 summary reports, with the plateau stress and
    invaded saturation of the three-state coexistence (``*_coexistence``) for comparison."""
    diag = cd.diagnose_collapse(r)
    p = r.meta["parameters"]
    co = plateau_coexistence(p)
    return dict(D=p["D"], chi_gs=p["chi_gs"], chi_gl=p["chi_gl"], chi_gsl=p["chi_gsl"],
                Delta_g_start=float(diag.states[0].cavity_size),
                delta_1=finite_or_none(diag.delta_1), delta_invaded=finite_or_none(diag.delta_invaded),
                delta_2=finite_or_none(diag.delta_2), sigma_plat=finite_or_none(diag.sigma_plat),
                sigma_plat_spread=finite_or_none(diag.sigma_plat_spread),
                sigma_plat_trend=finite_or_none(diag.sigma_plat_trend),
                sigma_plat_ripple=finite_or_none(diag.sigma_plat_ripple),
                delta_breakthrough=finite_or_none(diag.delta_breakthrough),
                S_g_plat=finite_or_none(plateau_saturation(diag)),
                S_g_core=finite_or_none(plateau_saturation(diag, "S_g_core")),
                sigma_plat_coexistence=None if co is None else co.sigma_plat,
                S_g_coexistence=None if co is None else co.S_g_bar,
                pre_slope=finite_or_none(pre_invasion_slope(diag)),
                post_slope=finite_or_none(post_collapse_slope(diag)),
                delta_end=float(diag.states[-1].delta), status=r.meta["status"],
                cells=r.meta["cells"], steps=r.meta["stats"]["steps"],
                wall_time=r.meta.get("wall_time"))


def power_law_fit(x, y):
    """(a, b) of y = a x^b by least squares in log-log (finite, positive points only)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    if ok.sum() < 2 or np.ptp(np.log(x[ok])) == 0:
        return math.nan, math.nan
    b, log_a = np.polyfit(np.log(x[ok]), np.log(y[ok]), 1)
    return float(math.exp(log_a)), float(b)


def toy_mapping(D, chi_gs, Delta_g0, phi0):
    """Toy-model (§4.3.1) settings for a phase-field run: M = 2/D (the linear p-wave modulus
    of the packing in units of E_mix: the pre-invasion slope 2/(D (1 - Delta_g0)) of (4.16)),
    p_c^e = 0.3 chi_gs^1.44 (the thesis's identification (4.11) with (4.17)), the run's
    initial cavity size and phi_0.  Not fitted to the run."""
    return dict(M=2.0 / D, p_ce=toy.plateau_stress_fit(chi_gs), delta_g0=Delta_g0, phi0=phi0)


def toy_curve(delta, settings):
    """sigma bar of :func:`cavities.analysis.toy.simple_response`, or None where the toy
    model does not apply (its plateau is unstable: ParameterError)."""
    try:
        return toy.simple_response(delta, **settings)
    except ParameterError:
        return None


def slope_on(ref: cd.CollapseDiagnostics, other: cd.CollapseDiagnostics):
    """d sigma bar/d delta of ``other`` over the plateau window of ``ref`` (0 on a plateau)."""
    plat = plateau_mask(ref)
    if plat.sum() < 3:
        return None
    d = ref.column("delta")[plat]
    return float(np.polyfit(d, np.interp(d, other.column("delta"), other.column("sigma_bar")), 1)[0])


def gas_spread(r, packing_solid=0.3, gas_level=0.1):
    """Per snapshot: the fraction of the packing (phi_s > ``packing_solid``) where phi_g >
    ``gas_level``: the invaded region of a compact staircase (§4.1.3) is a small part of it,
    gas that spreads through the pore space fills it."""
    phi_s, phi_g = 1.0 - np.asarray(r["phi"]), np.asarray(r["phi_g"])
    packing = phi_s > packing_solid
    return ((packing & (phi_g > gas_level)).sum(axis=1) / np.maximum(packing.sum(axis=1), 1)).astype(float)


def rate_difference(diag, diag_slow):
    """The quasi-static check: sigma bar and Delta_g of two runs of one protocol at different
    piston speeds, compared at the same piston positions (the slow run interpolated onto the
    other's advancing snapshots): the largest differences, overall and on the plateau, and the
    shifts of delta_1, delta_2 and sigma_plat."""
    d, d_s = diag.column("delta"), diag_slow.column("delta")
    out = {}
    for key in ("sigma_bar", "cavity_size"):
        diff = np.abs(diag.column(key) - np.interp(d, d_s, diag_slow.column(key)))
        out[f"max_diff_{key}"] = float(diff.max())
        plat = plateau_mask(diag)
        out[f"max_diff_{key}_plateau"] = float(diff[plat].max()) if plat.any() else None
        # away from the collapse jump (delta_2 +- 0.01), where a shift of one snapshot dominates
        calm = ~(np.abs(d - diag.delta_2) <= 0.01) if math.isfinite(diag.delta_2) else np.ones(len(d), bool)
        out[f"max_diff_{key}_off_collapse"] = float(diff[calm].max())
    for key in ("delta_1", "delta_2", "sigma_plat"):
        a, b = getattr(diag, key), getattr(diag_slow, key)
        out[f"shift_{key}"] = float(b - a) if math.isfinite(a) and math.isfinite(b) else None
    return out


def branch_difference(diag: cd.CollapseDiagnostics):
    """Reversibility of an advance-retract run: the retracting branch interpolated onto the
    advancing snapshots' positions; the largest |difference| of Delta_g and sigma bar."""
    d = diag.column("delta")
    turn = int(np.argmax(d))
    up, down = slice(0, turn + 1), slice(turn, None)
    d_down = d[down][::-1]
    keep = (d[up] >= d_down.min()) & (d[up] <= d_down.max())
    out = {"delta_turn": float(d[turn])}
    for key in ("cavity_size", "sigma_bar"):
        y_up, y_down = diag.column(key)[up], diag.column(key)[down][::-1]
        out[f"max_diff_{key}"] = float(np.max(np.abs(y_up[keep] - np.interp(d[up][keep], d_down, y_down))))
    return out


def cycle_numbers(diag: cd.CollapseDiagnostics):
    """Collapse and re-formation of a compression-relaxation cycle (§4.2).

    Collapse: delta_2 of the advance and sigma bar just before it (the end of the plateau).
    Re-formation: the first retracting snapshot after the collapse where a solid-free region
    longer than ``invaded_min`` (4 sqrt(Gamma)) exists anywhere (``cavity_total``: the cavity
    re-opens inside the packing, then may grow to the wall), its delta, its size and the sigma
    bar of the retracting snapshot just before it (the stress from which the jump happens) and
    just after."""
    d, cav, sig = (diag.column(k) for k in ("delta", "cavity_total", "sigma_bar"))
    retracting = np.concatenate([[False], np.diff(d) < 0])
    out = dict(delta_collapse=None, sigma_collapse=None, delta_reform=None, sigma_reform=None,
               sigma_after_reform=None, Delta_g_after_reform=None)
    if not math.isfinite(diag.delta_2):
        return out
    i2 = int(np.flatnonzero(d == diag.delta_2)[0])
    out.update(delta_collapse=float(diag.delta_2), sigma_collapse=float(sig[max(i2 - 1, 0)]))
    back = np.flatnonzero(retracting & (np.arange(len(d)) > i2) & (cav > diag.thresholds["invaded_min"]))
    if back.size:
        i = int(back[0])
        out.update(delta_reform=float(d[i]), sigma_reform=float(sig[i - 1]),
                   sigma_after_reform=float(sig[i]), Delta_g_after_reform=float(cav[i]))
    return out

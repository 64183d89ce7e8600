"""Chapter 4 simulation figures on the ``collapse`` scene (thesis §4.1-4.3, Figs 4.2, 4.3,
4.4, 4.7).

Every figure is a :class:`cavities.figures.Figure`: its cases are runs of the scene
``collapse`` (preset ``fig4_2``: the Fig 4.2 parameters, Delta_g0 = 0.18, piston speed
1e-4), stopped when the piston reaches delta* (the scene's t_end from its options); its
plot reads the saved results and reports, through
:func:`cavities.analysis.collapse_diagnostics.diagnose_collapse`, the numbers it shows
(delta_1, delta_2, sigma_plat, S_g bar per case, fit coefficients, ...).

The ``quick`` versions (previews, the slow regression tests) run fewer cases, to delta* =
0.27 (past the Fig 4.2 collapse at 0.243) with 41 snapshots, at the full resolution and piston
speed: a coarser mesh or a faster piston does not make a collapse run cheaper (docs/collapse.md,
"Quick versions"), so quick saves cases, not resolution.  The quick cases of Figs 4.2, 4.3 and
4.7 share their settings, so each is run once (``figures.compute`` copies a run another figure
made with the same settings).
"""
from __future__ import annotations

import math
from typing import Dict

import numpy as np

# Defined before importing ``.figures``: that module registers this one on import, so
# importing this module first would otherwise see a partially initialised module.
FIGURES: Dict[str, object] = {}

from . import figures as _figures  # noqa: E402
from .analysis import coexistence  # noqa: E402
from .analysis import collapse_diagnostics as cd  # noqa: E402
from .analysis import toy  # noqa: E402
from .figures import Case, Figure, _shades  # noqa: E402
from .parameters import ParameterError, from_mapping  # noqa: E402
from .scenes import FIG4_2_DELTAS  # noqa: E402

#: full resolution: the scene's own (500 cells, speed 1e-4 of the preset)
FULL = dict(cells=500, set_values={})
#: quick: the same resolution and speed (coarser meshes cost MORE sweeps: measured in
#: docs/collapse.md), a shorter advance and fewer snapshots
QUICK = dict(cells=500, set_values={"snapshots": 41})
#: delta* of every quick case (Fig 4.2's delta_2 = 0.2425 plus a margin)
QUICK_DELTA_STAR = 0.27


def _case(name, quick, delta_star, precision="double", **values):
    q = QUICK if quick else FULL
    return Case(name, "collapse", dict(q["set_values"], delta_star=float(delta_star), **values),
                cells=q["cells"], precision=precision)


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


def _nan_none(v):
    return None if v is None or not math.isfinite(v) else float(v)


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
                delta_1=_nan_none(diag.delta_1), delta_invaded=_nan_none(diag.delta_invaded),
                delta_2=_nan_none(diag.delta_2), sigma_plat=_nan_none(diag.sigma_plat),
                sigma_plat_spread=_nan_none(diag.sigma_plat_spread),
                sigma_plat_trend=_nan_none(diag.sigma_plat_trend),
                sigma_plat_ripple=_nan_none(diag.sigma_plat_ripple),
                S_g_plat=_nan_none(plateau_saturation(diag)),
                S_g_core=_nan_none(plateau_saturation(diag, "S_g_core")),
                sigma_plat_coexistence=None if co is None else co.sigma_plat,
                S_g_coexistence=None if co is None else co.S_g_bar,
                pre_slope=_nan_none(pre_invasion_slope(diag)),
                post_slope=_nan_none(post_collapse_slope(diag)),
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


# -- Fig 4.2 ---------------------------------------------------------------------------
FIG4_2_QUICK_DELTA_STAR = QUICK_DELTA_STAR


#: the quasi-static check of the full figure: the same run with the piston at half speed
HALF_SPEED = "half speed"


def _cases_4_2(quick):
    cases = [_case("fig4_2", quick, FIG4_2_QUICK_DELTA_STAR if quick else 0.3)]
    if not quick:
        from .scenes import preset
        cases.append(_case(HALF_SPEED, quick, 0.3, piston_speed=0.5 * preset("fig4_2")[1]["piston_speed"]))
        cases.append(_case(NO_TERNARY, quick, 0.3, chi_gsl=0.0))
    return cases


#: §4.1.3's contrast: the Fig 4.2 run without the ternary interaction (no staircase)
NO_TERNARY = "chi_gsl=0"


def _slope_on(ref: cd.CollapseDiagnostics, other: cd.CollapseDiagnostics):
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


def _plot_4_2(results, png):
    import matplotlib.pyplot as plt
    r = results["fig4_2"]
    diag = cd.diagnose_collapse(r)
    deltas = cd.piston_positions(r)
    rows = [int(np.argmin(np.abs(deltas - d))) for d in FIG4_2_DELTAS if d <= deltas.max() + 1e-12]
    fig, axes = plt.subplots(len(rows), 1, figsize=(6.5, 1.9 * len(rows)), sharex=True, squeeze=False)
    panels = []
    for ax, i in zip(axes[:, 0], rows):
        delta, s = deltas[i], diag.states[i]
        x = delta + (1.0 - delta) * r.x
        ax.plot(x, r["phi_g"][i], color="tab:red", lw=1.3, label=r"$\phi_g$")
        ax.plot(x, 1.0 - r["phi"][i], color="tab:blue", lw=1.3, label=r"$\phi_s$")
        ax.plot(x, r["d"][i], color="0.5", lw=0.8, ls=":", label="d")
        ax.plot(x, -r["sigma"][i], color="tab:green", lw=0.8, label=r"$-\sigma'_{xx}$")
        ax.axvline(delta, color="0.5", ls="--", lw=1.2)
        ax.axvspan(0, delta, color="0.9")
        ax.set(xlim=(0, 1), ylabel=f"t = {r.t[i]:g}")
        ax.text(0.99, 0.5, rf"$\delta$ = {delta:.4g}, $\Delta_g$ = {s.cavity_size:.3f}, "
                rf"$\mathcal{{B}}$ = {s.invaded_size:.3f}, $\bar\sigma$ = {s.sigma_bar:.3f}",
                transform=ax.transAxes, ha="right", fontsize=7,
                bbox=dict(fc="white", ec="none", alpha=0.8, pad=1))
        panels.append(dict(t=float(r.t[i]), delta=float(delta), Delta_g=s.cavity_size, B=s.invaded_size,
                           S_g_invaded=_nan_none(s.S_g_invaded), sigma_bar=s.sigma_bar,
                           phi_g_max=float(r["phi_g"][i].max()), phi_s_min=float(1 - r["phi"][i].max())))
    axes[0, 0].legend(fontsize=7, ncol=4, loc="lower left", bbox_to_anchor=(0, 1.02))
    axes[-1, 0].set_xlabel(r"$x = \delta + (1 - \delta)x_*$ (piston: grey dashed)")
    fig.tight_layout()
    fig.savefig(png, dpi=150)
    plt.close(fig)
    gas = diag.column("gas")
    out = dict(case_numbers(r), panels=panels,
               solid_drift=float(np.ptp(diag.column("solid"))),
               gas_lost_fraction=float((gas[0] - gas[-1]) / gas[0]))
    spread = gas_spread(r)
    out["gas_spread_max"] = float(spread[diag.column("delta") <= (diag.delta_2 if math.isfinite(diag.delta_2)
                                                                   else np.inf)].max())
    if NO_TERNARY in results:
        rn = results[NO_TERNARY]
        dn = cd.diagnose_collapse(rn)
        sn = gas_spread(rn)
        out["chi_gsl_0"] = dict(case_numbers(rn), gas_spread_max=float(sn.max()),
                                gas_spread_at_ref_delta_2=float(np.interp(diag.delta_2, dn.column("delta"), sn))
                                if math.isfinite(diag.delta_2) else None,
                                slope_on_ref_plateau=_slope_on(diag, dn))
        out["slope_on_plateau"] = _slope_on(diag, diag)
    if HALF_SPEED in results:
        slow = results[HALF_SPEED]
        out["half_speed"] = dict(case_numbers(slow), **rate_difference(diag, cd.diagnose_collapse(slow)))
    return out


# -- Fig 4.3 ---------------------------------------------------------------------------
FIG4_3 = dict(D=(0.2, 0.35, 0.5, 0.65, 0.8), chi_gs=(1.0, 1.25, 1.5, 1.75, 2.0), delta_star=0.4)
FIG4_3_QUICK = dict(D=(0.35, 0.5), chi_gs=(1.0, 1.5), delta_star=QUICK_DELTA_STAR)
REFERENCE = dict(D=0.5, chi_gs=1.5)  # the Fig 4.2 run (dashed black)


def _name(D, chi_gs, **extra):
    return ",".join([f"D={D:g}", f"chi_gs={chi_gs:g}"] + [f"{k}={v:g}" for k, v in extra.items()])


def _cases_4_3(quick):
    q = FIG4_3_QUICK if quick else FIG4_3
    pairs = [(D, REFERENCE["chi_gs"]) for D in q["D"]]
    pairs += [(REFERENCE["D"], c) for c in q["chi_gs"] if (REFERENCE["D"], c) not in pairs]
    return [_case(_name(D, c), quick, q["delta_star"], D=D, chi_gs=c) for D, c in pairs]


def _plot_4_3(results, png):
    import matplotlib.pyplot as plt
    rows = {name: case_numbers(r) for name, r in results.items()}
    series = {"D": [n for n, q in rows.items() if q["chi_gs"] == REFERENCE["chi_gs"]],
              "chi_gs": [n for n, q in rows.items() if q["D"] == REFERENCE["D"]]}
    fig, axes = plt.subplots(2, 2, figsize=(9, 6), sharex=True)
    toys = {}
    for col, (key, cmap) in enumerate((("D", "Blues"), ("chi_gs", "Reds"))):
        names = sorted(series[key], key=lambda n: rows[n][key])
        for name, c in zip(names, _shades(len(names), cmap)):
            r, q = results[name], rows[name]
            diag = cd.diagnose_collapse(r)
            d = diag.column("delta")
            ref = q["D"] == REFERENCE["D"] and q["chi_gs"] == REFERENCE["chi_gs"]
            style = dict(color="k", ls="--") if ref else dict(color=c)
            label = (rf"$\mathcal{{D}}$ = {q['D']:g}" if key == "D" else rf"$\chi_{{gs}}$ = {q['chi_gs']:g}")
            axes[0, col].plot(d, diag.column("cavity_size"), lw=1.3, label=label, **style)
            axes[1, col].plot(d, diag.column("sigma_bar"), lw=1.3, **style)
            settings = toy_mapping(q["D"], q["chi_gs"], q["Delta_g_start"],
                                   from_mapping(r.meta["parameters"]).phi0)
            dd = np.linspace(0.0, d.max(), 300)
            t = toy_curve(dd, settings)
            if t is not None:
                axes[1, col].plot(dd, t["sigma_bar"], lw=0.8, ls=":", color=style["color"])
                d1, d2 = toy.simple_thresholds(**settings)
                toys[name] = dict(settings, delta_1=d1, delta_2=d2)
            else:
                toys[name] = dict(settings, delta_1=None, delta_2=None)
        axes[0, col].legend(fontsize=7)
    axes[0, 0].set(ylabel=r"$\Delta_g$", title=rf"$\chi_{{gs}}$ = {REFERENCE['chi_gs']:g}")
    axes[0, 1].set(title=rf"$\mathcal{{D}}$ = {REFERENCE['D']:g}")
    axes[1, 0].set(ylabel=r"$\bar\sigma$")
    for ax in axes[1]:
        ax.set_xlabel(r"$\delta$")
    axes[1, 1].text(0.02, 0.97, r"dotted: toy model (4.16)-(4.19), $M = 2/\mathcal{D}$, "
                    r"$p_c^e = 0.3\chi_{gs}^{1.44}$", transform=axes[1, 1].transAxes, fontsize=7, va="top")
    fig.tight_layout()
    fig.savefig(png, dpi=150)
    plt.close(fig)
    cases = [dict(rows[n], name=n, toy=toys.get(n)) for n in sorted(rows, key=lambda n: (rows[n]["D"],
                                                                                         rows[n]["chi_gs"]))]
    return {"cases": cases,
            "toy_mapping": "M = 2/D, p_ce = 0.3 chi_gs^1.44 (4.11)/(4.17), delta_g0 = run's Delta_g at t = 0"}


# -- Fig 4.4 ---------------------------------------------------------------------------
#: delta* = 0.40: past the collapse (delta_2 = 0.362 at chi_gs = 3) while liquid-saturated
#: packing still separates the invaded gas from the piston.  Further (0.45) the gas reaches
#: the piston, and on retraction (4.5) draws fluid in at the boundary cell's composition:
#: gas (the run's gas total went from 0.13 to 0.52 and no cavity re-formed).  The full
#: compaction at delta = 0.588 (the solid's own volume) is rejected by the scene.
#: retract_to = 0.1: the cavity re-forms near delta = 0.26; retracting on to 0, a run crawled
#: near delta = 0.026 (two re-formed cavities split by a 2-3 cell solid layer: dt 1e-5 - 1e-2,
#: 860 rejected steps, 26 time units in 20 min; docs/collapse.md).
FIG4_4 = dict(D=0.5, chi_gs=3.0, delta_star=0.40, retract_to=0.1)
#: quick: the Fig 4.2 parameters (chi_gs = 1.5: collapse by delta ~ 0.25 instead of ~0.5)
FIG4_4_QUICK = dict(D=0.5, chi_gs=1.5, delta_star=QUICK_DELTA_STAR, retract_to=0.0)


#: §4.2's reversible case: the Fig 4.2 run advanced only to its penultimate panel (delta =
#: 0.224, before the collapse at 0.2425), then retracted to 0
FIG4_4_PARTIAL = dict(D=0.5, chi_gs=1.5, delta_star=0.224, retract_to=0.0)


def _cases_4_4(quick):
    q = FIG4_4_QUICK if quick else FIG4_4
    cases = [_case("cycle", quick, q["delta_star"], D=q["D"], chi_gs=q["chi_gs"], retract_to=q["retract_to"])]
    if not quick:
        p = FIG4_4_PARTIAL
        cases.append(_case("partial", quick, p["delta_star"], D=p["D"], chi_gs=p["chi_gs"],
                           retract_to=p["retract_to"]))
    return cases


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


def _plot_4_4(results, png):
    import matplotlib.pyplot as plt
    r = results["cycle"]
    diag = cd.diagnose_collapse(r)
    # the solid-free length anywhere: on retraction the cavity re-forms inside the packing
    d, cav, sig = (diag.column(k) for k in ("delta", "cavity_total", "sigma_bar"))
    back = np.concatenate([[False], np.diff(d) < 0])
    turn = int(np.argmax(d))
    cyc = cycle_numbers(diag)
    fig, axes = plt.subplots(2, 1, figsize=(6, 6), sharex=True)
    for ax, y, label in ((axes[0], cav, r"$\Delta_g$ (solid-free length)"), (axes[1], sig, r"$\bar\sigma$")):
        ax.plot(d[:turn + 1], y[:turn + 1], "k-", lw=1.3, label="advancing")
        ax.plot(d[turn:], y[turn:], "k--", lw=1.3, label="retracting")
        ax.set_ylabel(label)
    if cyc["delta_collapse"] is not None:
        axes[1].plot(cyc["delta_collapse"], cyc["sigma_collapse"], "o", color="tab:red", label="collapse")
    if cyc["delta_reform"] is not None:
        axes[1].plot(cyc["delta_reform"], cyc["sigma_reform"], "s", color="tab:blue", label="re-formation")
    partial = None
    if "partial" in results:
        rp = results["partial"]
        dp = cd.diagnose_collapse(rp)
        pp = rp.meta["parameters"]
        label = rf"partial ($\chi_{{gs}}$ = {pp['chi_gs']:g}, to $\delta$ = {dp.column('delta').max():.3g})"
        for ax, key in ((axes[0], "cavity_total"), (axes[1], "sigma_bar")):
            ax.plot(dp.column("delta"), dp.column(key), color="tab:orange", lw=1.0, label=label)
        partial = dict(case_numbers(rp), **branch_difference(dp))
        axes[0].legend(fontsize=7)
    axes[1].legend(fontsize=8)
    axes[1].set_xlabel(r"$\delta$")
    p = r.meta["parameters"]
    axes[0].set_title(rf"$\mathcal{{D}}$ = {p['D']:g}, $\chi_{{gs}}$ = {p['chi_gs']:g}")
    fig.tight_layout()
    fig.savefig(png, dpi=150)
    plt.close(fig)
    out = dict(case_numbers(r), **cyc, retracting_snapshots=int(back.sum()),
               Delta_g_final=float(cav[-1]), sigma_final=float(sig[-1]))
    if partial is not None:
        out["partial"] = partial
    return out


# -- Fig 4.7 ---------------------------------------------------------------------------
#: (a) chi_gs over D x chi_gsl; (b) chi_gl over D x chi_gs.  chi_gs from 0.75 (just above
#: the ~0.5 below which no cavity forms) to 3; chi_gl from 3 (above the ~2 below which no
#: cavity forms) to 10 (S_g bar -> 1).
FIG4_7 = dict(a=dict(chi_gs=(0.75, 1.0, 1.5, 2.0, 2.5, 3.0), D=(0.35, 0.5, 0.65), chi_gsl=(1.0, 3.0, 5.0)),
              b=dict(chi_gl=(3.0, 4.0, 5.0, 7.0, 10.0), D=(0.35, 0.5, 0.65), chi_gs=(1.5, 2.0, 2.5)))
#: quick: two points per fit, three of the four runs shared with the quick Figs 4.2 and 4.3
FIG4_7_QUICK = dict(a=dict(chi_gs=(1.0, 1.5), D=(0.5,), chi_gsl=(5.0,)),
                    b=dict(chi_gl=(4.0, 5.0), D=(0.5,), chi_gs=(1.5,)), delta_star=QUICK_DELTA_STAR)


def fig4_7_delta_star(D, chi_gs, phi0=0.5, Delta_g0=0.18, margin=0.03):
    """delta* of a Fig 4.7 run: the toy model's delta_2 (4.19) (M = 2/D, p_c^e of (4.11)) plus
    ``margin``, capped at 0.85: far enough past the whole plateau, no further."""
    d1, d2 = toy.simple_thresholds(2.0 / D, toy.plateau_stress_fit(chi_gs), Delta_g0, phi0)
    return float(round(min(0.85, d2 + margin), 3))


def _cases_4_7(quick):
    q = FIG4_7_QUICK if quick else FIG4_7
    star = (lambda D, c: q["delta_star"]) if "delta_star" in q else fig4_7_delta_star
    # ~100 runs of 125 snapshots: float32 fields (the plot reads thresholds and means; 16 MB
    # compressed instead of 192 MB of float64)
    precision = "double" if quick else "single"
    cases = []
    for c in q["a"]["chi_gs"]:
        for D in q["a"]["D"]:
            for g in q["a"]["chi_gsl"]:
                cases.append(_case("a:" + _name(D, c, chi_gsl=g), quick, star(D, c), precision,
                                   D=D, chi_gs=c, chi_gsl=g))
    for gl in q["b"]["chi_gl"]:
        for D in q["b"]["D"]:
            for c in q["b"]["chi_gs"]:
                cases.append(_case("b:" + _name(D, c, chi_gl=gl), quick, star(D, c), precision,
                                   D=D, chi_gs=c, chi_gl=gl))
    return cases


def _coexistence_lines(a, b):
    """The coexistence predictions drawn on Fig 4.7: sigma_plat against chi_gs at the first
    (D, chi_gsl) group of (a), S_g bar against chi_gl at the first (D, chi_gs) group of (b)."""
    from .parameters import preset
    base, _ = preset("fig4_2")
    lines = {}
    for part, rows, x_name, fixed, y in (("a", a, "chi_gs", ("D", "chi_gsl"), "sigma_plat"),
                                         ("b", b, "chi_gl", ("D", "chi_gs"), "S_g_bar")):
        if not rows:
            continue
        q0 = min(rows, key=lambda q: tuple(abs(q[k] - getattr(base, k)) for k in fixed))
        p = base.replace(**{k: q0[k] for k in fixed}, **{k: q0[k] for k in ("chi_gs", "chi_gl", "chi_gsl")
                                                          if k not in fixed and k != x_name})
        xs = np.round(np.linspace(0.6, 3.2, 27) if part == "a" else np.linspace(10.5, 1.5, 37), 4)
        pts = [(float(x), getattr(c, y)) for x, c in zip(xs, coexistence.coexistence_curve(p, x_name, xs))
               if c is not None]
        lines[part] = dict({k: q0[k] for k in fixed}, x=sorted(pts))
    return lines


def _plot_4_7(results, png):
    import matplotlib.pyplot as plt
    rows = {name: case_numbers(r) for name, r in results.items()}
    a = [dict(rows[n], name=n) for n in sorted(rows) if n.startswith("a:")]
    b = [dict(rows[n], name=n) for n in sorted(rows) if n.startswith("b:")]
    nan = lambda v: math.nan if v is None else v
    fa = power_law_fit([q["chi_gs"] for q in a], [nan(q["sigma_plat"]) for q in a])
    fb = power_law_fit([q["chi_gl"] for q in b], [1.0 - nan(q["S_g_plat"]) for q in b])
    fb_core = power_law_fit([q["chi_gl"] for q in b], [1.0 - nan(q["S_g_core"]) for q in b])
    fa_co = power_law_fit([q["chi_gs"] for q in a], [nan(q["sigma_plat_coexistence"]) for q in a])
    fb_co = power_law_fit([q["chi_gl"] for q in b], [1.0 - nan(q["S_g_coexistence"]) for q in b])
    lines = _coexistence_lines(a, b)
    fig, (axa, axb) = plt.subplots(1, 2, figsize=(10, 4))
    groups_a = sorted({(q["D"], q["chi_gsl"]) for q in a})
    for (D, g), c in zip(groups_a, _shades(len(groups_a), "viridis")):
        pts = sorted((q["chi_gs"], nan(q["sigma_plat"])) for q in a if (q["D"], q["chi_gsl"]) == (D, g))
        axa.plot(*zip(*pts), "x", color=c, label=rf"$\mathcal{{D}}$={D:g}, $\chi_{{gsl}}$={g:g}")
    xa = np.linspace(0.5, max(q["chi_gs"] for q in a) * 1.05, 200)
    if math.isfinite(fa[0]):
        axa.plot(xa, fa[0] * xa ** fa[1], "k-", lw=1.2, label=rf"fit {fa[0]:.3f} $\chi_{{gs}}^{{{fa[1]:.2f}}}$")
    axa.plot(xa, [toy.plateau_stress_fit(v) for v in xa], color="0.5", ls="--", lw=1, label=r"(4.11): 0.3 $\chi_{gs}^{1.44}$")
    if "a" in lines:
        axa.plot(*zip(*lines["a"]["x"]), color="tab:red", ls=":", lw=1.2,
                 label=rf"coexistence, $\mathcal{{D}}$={lines['a']['D']:g}, $\chi_{{gsl}}$={lines['a']['chi_gsl']:g}")
    axa.axvspan(0, 0.5, color="0.9")
    axa.set(xlabel=r"$\chi_{gs}$", ylabel=r"$\bar\sigma_{plat}$", xlim=(0, xa[-1]), title="(a)")
    axa.legend(fontsize=6)
    groups_b = sorted({(q["D"], q["chi_gs"]) for q in b})
    for (D, c_), c in zip(groups_b, _shades(len(groups_b), "plasma")):
        pts = sorted((q["chi_gl"], nan(q["S_g_plat"]), nan(q["S_g_core"])) for q in b if (q["D"], q["chi_gs"]) == (D, c_))
        axb.plot([t[0] for t in pts], [t[1] for t in pts], "x", color=c, label=rf"$\mathcal{{D}}$={D:g}, $\chi_{{gs}}$={c_:g}")
        axb.plot([t[0] for t in pts], [t[2] for t in pts], "o", mfc="none", ms=4, color=c)
    xb = np.linspace(2.0, max(q["chi_gl"] for q in b) * 1.05, 200)
    if math.isfinite(fb[0]):
        axb.plot(xb, 1 - fb[0] * xb ** fb[1], "k-", lw=1.2,
                 label=rf"fit 1 - {fb[0]:.3f} $\chi_{{gl}}^{{{fb[1]:.2f}}}$")
    axb.plot(xb, 1 - 0.86 * xb ** -1.52, color="0.5", ls="--", lw=1, label=r"(4.12): 1 - 0.86 $\chi_{gl}^{-1.52}$")
    if "b" in lines:
        axb.plot(*zip(*lines["b"]["x"]), color="tab:red", ls=":", lw=1.2,
                 label=rf"coexistence, $\mathcal{{D}}$={lines['b']['D']:g}, $\chi_{{gs}}$={lines['b']['chi_gs']:g}")
    axb.axvspan(0, 2.0, color="0.9")
    axb.set(xlabel=r"$\chi_{gl}$", ylabel=r"$\bar S_g$ (x: invaded region; o: its core)", xlim=(0, xb[-1]),
            ylim=(0.6, 1.01), title="(b)")
    axb.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(png, dpi=150)
    plt.close(fig)
    fit = lambda f, form, thesis=None: dict({"coefficient": f[0], "exponent": f[1], "form": form},
                                            **({"thesis": thesis} if thesis else {}))
    return {"a": a, "b": b,
            "fit_sigma_plat": fit(fa, "sigma_plat = c chi_gs^e", [0.3, 1.44]),
            "fit_liquid_saturation": fit(fb, "1 - S_g bar = c chi_gl^e", [0.86, -1.52]),
            "fit_liquid_saturation_core": fit(fb_core, "1 - S_g core = c chi_gl^e"),
            "fit_sigma_plat_coexistence": fit(fa_co, "coexistence sigma_plat = c chi_gs^e (at the cases of a)"),
            "fit_liquid_saturation_coexistence": fit(fb_co, "1 - coexistence S_g = c chi_gl^e (at the cases of b)"),
            "coexistence_lines": lines}


FIGURES.update({
    "fig4_2": Figure("fig4_2", 4, "Snapshots of deformation-driven cavity collapse: phi_g, phi_s, d, sigma' "
                     "against x = delta + (1 - delta) x*, piston marked", _cases_4_2, _plot_4_2),
    "fig4_3": Figure("fig4_3", 4, "Cavity size and confining stress against piston position over D and "
                     "chi_gs, with the toy model of §4.3.1", _cases_4_3, _plot_4_3),
    "fig4_4": Figure("fig4_4", 4, "Compression-relaxation cycle (D = 0.5, chi_gs = 3): collapse and "
                     "delayed re-formation", _cases_4_4, _plot_4_4),
    "fig4_7": Figure("fig4_7", 4, "Plateau stress against chi_gs and invaded gas saturation against chi_gl, "
                     "with power-law fits (4.11), (4.12)", _cases_4_7, _plot_4_7),
})
_figures.FIGURES.update(FIGURES)   # when this module was imported before cavities.figures

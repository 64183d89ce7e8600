"""Chapter 4 figures: deformation-driven collapse on the ``collapse`` scene (Figs 4.2, 4.3,
4.4, 4.7; thesis §4.1-4.2), the reduced model under compression (Figs 4.5, 4.6) and the
simple toy model (Fig 4.9, §4.3.1).

The simulation figures' cases are runs of the scene ``collapse`` (preset ``fig4_2``: the
Fig 4.2 parameters, Delta_g0 = 0.18, piston speed 1e-4), stopped when the piston reaches
delta* (the scene's t_end from its options); their plots read the saved results and report,
through :mod:`cavities.analysis.collapse_summary`, the numbers they show (delta_1, delta_2,
sigma_plat, S_g bar per case, fit coefficients, ...).

The ``quick`` versions (previews, the slow regression tests) run fewer cases, to delta* =
0.27 (past the Fig 4.2 collapse at 0.243) with 41 snapshots, at the full resolution and piston
speed: a coarser mesh or a faster piston does not make a collapse run cheaper (docs/collapse.md,
"Quick versions"), so quick saves cases, not resolution.  The quick cases of Figs 4.2, 4.3 and
4.7 share their settings, so each is run once (the pipeline copies a run another figure
made with the same settings).
"""
from __future__ import annotations

import math

import numpy as np

from ..analysis import coexistence, reduced, toy
from ..analysis import collapse_diagnostics as cd
from ..analysis.collapse_summary import (branch_difference, case_numbers, cycle_numbers, gas_spread,
                                         power_law_fit, rate_difference, slope_on, toy_curve, toy_mapping)
from ..parameters import FIG4_2_DELTAS, from_mapping, preset
from ..results import finite_or_none
from ..sweep import Case
from .pipeline import AnalyticFigure, Figure, register
from .style import COLOURS, save, shades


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


# -- Fig 4.2 ---------------------------------------------------------------------------
FIG4_2_QUICK_DELTA_STAR = QUICK_DELTA_STAR


#: the quasi-static check of the full figure: the same run with the piston at half speed
HALF_SPEED = "half speed"


def _cases_4_2(quick):
    cases = [_case("fig4_2", quick, FIG4_2_QUICK_DELTA_STAR if quick else 0.3)]
    if not quick:
        cases.append(_case(HALF_SPEED, quick, 0.3, piston_speed=0.5 * preset("fig4_2")[1]["piston_speed"]))
        cases.append(_case(NO_TERNARY, quick, 0.3, chi_gsl=0.0))
    return cases


#: §4.1.3's contrast: the Fig 4.2 run without the ternary interaction (no staircase)
NO_TERNARY = "chi_gsl=0"


def _plot_4_2(results, png):
    import matplotlib.pyplot as plt
    r = results["fig4_2"]
    diag = cd.diagnose_collapse(r)
    deltas = cd.piston_positions(r)
    rows = [int(np.argmin(np.abs(deltas - d))) for d in FIG4_2_DELTAS if d <= deltas.max() + 1e-12]
    fig, axes = plt.subplots(len(rows), 1, figsize=(6.5, 2.0 * len(rows) + 0.3), sharex=True, squeeze=False)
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
        ax.set(xlim=(0, 1), ylim=(-0.08, 1.08))
        # the snapshot's numbers above its panel, where they hide no curve
        ax.set_title(rf"t = {r.t[i]:g}:  $\delta$ = {delta:.4g},  $\Delta_g$ = {s.cavity_size:.3f},  "
                     rf"$\mathcal{{B}}$ = {s.invaded_size:.3f},  $\bar\sigma$ = {s.sigma_bar:.3f}",
                     fontsize=7.5, loc="left", pad=3)
        panels.append(dict(t=float(r.t[i]), delta=float(delta), Delta_g=s.cavity_size, B=s.invaded_size,
                           S_g_invaded=finite_or_none(s.S_g_invaded), sigma_bar=s.sigma_bar,
                           phi_g_max=float(r["phi_g"][i].max()), phi_s_min=float(1 - r["phi"][i].max())))
    axes[0, 0].legend(fontsize=7, ncol=4, loc="lower right", bbox_to_anchor=(1, 1.12))
    axes[-1, 0].set_xlabel(r"$x = \delta + (1 - \delta)x_*$ (piston: grey dashed)")
    fig.supylabel(r"$\phi_g$, $\phi_s$, $d$, $-\sigma'_{xx}$ (compression positive)", fontsize=9)
    save(fig, png)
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
                                slope_on_ref_plateau=slope_on(diag, dn))
        out["slope_on_plateau"] = slope_on(diag, diag)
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
        for name, c in zip(names, shades(len(names), cmap)):
            r, q = results[name], rows[name]
            diag = cd.diagnose_collapse(r)
            d = diag.column("delta")
            ref = q["D"] == REFERENCE["D"] and q["chi_gs"] == REFERENCE["chi_gs"]
            style = dict(color="k", ls="--") if ref else dict(color=c)
            label = (rf"$\mathcal{{D}}$ = {q['D']:g}" if key == "D" else rf"$\chi_{{gs}}$ = {q['chi_gs']:g}")
            axes[0, col].plot(d, diag.column("cavity_size"), lw=1.3, label=label, **style)
            axes[1, col].plot(d, diag.column("sigma_bar"), lw=1.3, **style)
            if math.isfinite(diag.delta_breakthrough):  # gas leaves through the piston: the stress drops
                k = int(np.argmax(d >= diag.delta_breakthrough))
                axes[1, col].plot(d[k], diag.column("sigma_bar")[k], "x", color=style["color"], ms=6)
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
    axes[1, 0].text(0.02, 0.97, "x: the gas reaches the piston and leaves through it;\nthe packing there "
                    "relaxes and the stress drops", transform=axes[1, 0].transAxes, fontsize=7, va="top")
    save(fig, png)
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
        label = rf"partial cycle to $\delta$ = {dp.column('delta').max():.3g} and back"
        for ax, key in ((axes[0], "cavity_total"), (axes[1], "sigma_bar")):
            ax.plot(dp.column("delta"), dp.column(key), color="tab:orange", lw=1.0, label=label)
        partial = dict(case_numbers(rp), **branch_difference(dp))
        axes[0].legend(fontsize=7, loc="lower left")
    axes[1].legend(fontsize=7, loc="lower right", ncol=2)  # below the plateau, where no curve runs
    axes[1].set_xlabel(r"$\delta$")
    p = r.meta["parameters"]
    title = rf"black: cycle at $\mathcal{{D}}$ = {p['D']:g}, $\chi_{{gs}}$ = {p['chi_gs']:g}"
    if "partial" in results:
        pp = results["partial"].meta["parameters"]
        title += rf";  orange: partial cycle at $\mathcal{{D}}$ = {pp['D']:g}, $\chi_{{gs}}$ = {pp['chi_gs']:g}"
    axes[0].set_title(title, fontsize=9)
    save(fig, png)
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


def _legend_by_marker_and_colour(ax, Ds, marker, colour_labels, loc="upper left"):
    """One legend entry per marker (D), one per colour, then the axis's own lines."""
    from matplotlib.lines import Line2D
    handles = [Line2D([], [], ls="none", marker=marker[D], mfc="none", color="k", label=rf"$\mathcal{{D}}$={D:g}")
               for D in Ds]
    handles += [Line2D([], [], ls="none", marker="s", color=c, label=label) for label, c in colour_labels]
    handles += [h for h in ax.get_lines() if not h.get_label().startswith("_")]
    ax.legend(handles=handles, fontsize=6, loc=loc, ncol=2)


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
    # marker by D, colour by the other varied parameter, hollow and side by side (offset in x
    # by D), so that the nine lines of each panel can be told apart and none hides another
    Ds = sorted({q["D"] for q in a + b})
    marker = dict(zip(Ds, "osD^v"))
    offset = {D: (k - (len(Ds) - 1) / 2) * 0.035 for k, D in enumerate(Ds)}
    colours = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown")
    gsl = sorted({q["chi_gsl"] for q in a})
    for (D, g) in sorted({(q["D"], q["chi_gsl"]) for q in a}):
        pts = sorted((q["chi_gs"], nan(q["sigma_plat"])) for q in a if (q["D"], q["chi_gsl"]) == (D, g))
        axa.plot([x + offset[D] for x, _ in pts], [y for _, y in pts], marker[D], mfc="none", ms=5,
                 color=colours[gsl.index(g) % len(colours)])
    xa = np.linspace(0.5, max(q["chi_gs"] for q in a) * 1.05, 200)
    if math.isfinite(fa[0]):
        axa.plot(xa, fa[0] * xa ** fa[1], "k-", lw=1.2, label=rf"fit {fa[0]:.3f} $\chi_{{gs}}^{{{fa[1]:.2f}}}$")
    axa.plot(xa, [toy.plateau_stress_fit(v) for v in xa], color="0.5", ls="--", lw=1, label=r"(4.11): 0.3 $\chi_{gs}^{1.44}$")
    if "a" in lines:
        axa.plot(*zip(*lines["a"]["x"]), color="tab:red", ls=":", lw=1.2,
                 label=rf"coexistence, $\mathcal{{D}}$={lines['a']['D']:g}, $\chi_{{gsl}}$={lines['a']['chi_gsl']:g}")
    axa.axvspan(0, 0.5, color="0.9")
    axa.set(xlabel=r"$\chi_{gs}$", ylabel=r"$\bar\sigma_{plat}$", xlim=(0, xa[-1]), title="(a)")
    _legend_by_marker_and_colour(axa, Ds, marker, [(rf"$\chi_{{gsl}}$={g:g}", colours[k % len(colours)])
                                                    for k, g in enumerate(gsl)])
    gs = sorted({q["chi_gs"] for q in b})
    for (D, c_) in sorted({(q["D"], q["chi_gs"]) for q in b}):
        pts = sorted((q["chi_gl"], nan(q["S_g_plat"]), nan(q["S_g_core"])) for q in b if (q["D"], q["chi_gs"]) == (D, c_))
        c = colours[gs.index(c_) % len(colours)]
        x = [t[0] + 2.5 * offset[D] for t in pts]
        axb.plot(x, [t[1] for t in pts], marker[D], mfc="none", ms=5, color=c)
        axb.plot(x, [t[2] for t in pts], marker[D], ms=2.5, color=c)
    xb = np.linspace(2.0, max(q["chi_gl"] for q in b) * 1.05, 200)
    if math.isfinite(fb[0]):
        axb.plot(xb, 1 - fb[0] * xb ** fb[1], "k-", lw=1.2,
                 label=rf"fit 1 - {fb[0]:.3f} $\chi_{{gl}}^{{{fb[1]:.2f}}}$")
    axb.plot(xb, 1 - 0.86 * xb ** -1.52, color="0.5", ls="--", lw=1, label=r"(4.12): 1 - 0.86 $\chi_{gl}^{-1.52}$")
    if "b" in lines:
        axb.plot(*zip(*lines["b"]["x"]), color="tab:red", ls=":", lw=1.2,
                 label=rf"coexistence, $\mathcal{{D}}$={lines['b']['D']:g}, $\chi_{{gs}}$={lines['b']['chi_gs']:g}")
    axb.axvspan(0, 2.0, color="0.9")
    axb.set(xlabel=r"$\chi_{gl}$", ylabel=r"$\bar S_g$ (hollow: invaded region; small filled: its core)",
            xlim=(0, xb[-1]), ylim=(0.6, 1.01), title="(b)")
    _legend_by_marker_and_colour(axb, Ds, marker, [(rf"$\chi_{{gs}}$={g:g}", colours[k % len(colours)])
                                                    for k, g in enumerate(gs)], loc="lower right")
    save(fig, png)
    fit = lambda f, form, thesis=None: dict({"coefficient": f[0], "exponent": f[1], "form": form},
                                            **({"thesis": thesis} if thesis else {}))
    return {"a": a, "b": b,
            "fit_sigma_plat": fit(fa, "sigma_plat = c chi_gs^e", [0.3, 1.44]),
            "fit_liquid_saturation": fit(fb, "1 - S_g bar = c chi_gl^e", [0.86, -1.52]),
            "fit_liquid_saturation_core": fit(fb_core, "1 - S_g core = c chi_gl^e"),
            "fit_sigma_plat_coexistence": fit(fa_co, "coexistence sigma_plat = c chi_gs^e (at the cases of a)"),
            "fit_liquid_saturation_coexistence": fit(fb_co, "1 - coexistence S_g = c chi_gl^e (at the cases of b)"),
            "coexistence_lines": lines}


# -- Figs 4.5, 4.6 (reduced model) -----------------------------------------------
#: Fig 4.5's piston positions: the thesis's 0.12, 0.24, 0.28 in our model give no meta-stable
#: pore-bubble yet (an inflection at 0.24; the cavity still global at 0.28), since its
#: pore-bubble branch appears at delta = 0.256 and becomes global at 0.302 (Fig 4.6); the same
#: three stages are at 0.12 (cavity only), 0.28 (pore-bubble meta-stable) and 0.32 (global)
FIG4_5_DELTAS = (0.12, 0.28, 0.32)
FIG4_5_THESIS_DELTAS = (0.12, 0.24, 0.28)
#: phi_l^b for §4.2; no value is given there, we keep that of Fig 3.7
FIG4_PHI_L_B = 0.01
DELTA_G0 = 0.18


def _fig4_params():
    """Fig 4.4: D = 0.5, chi_gs = 3, the rest as Fig 4.2."""
    return preset("fig4_2")[0].replace(D=0.5, chi_gs=3.0)


# -- Fig 4.5 ---------------------------------------------------------------------
def _data_4_5(quick):
    p = _fig4_params()
    n_g, n_s = (120, 600) if quick else (400, 2000)
    arrays = {}
    for k, d in enumerate(FIG4_5_DELTAS):
        sb, gb = reduced.compressed_means(d, p.phi0, DELTA_G0)
        g, F, R = reduced.landscape(p, float(sb), float(gb), FIG4_PHI_L_B, n_g=n_g, n_s=n_s)
        eq = reduced.find_minima(p, float(sb), float(gb), FIG4_PHI_L_B)
        arrays.update({f"phi_g_b_{k}": g, f"F_{k}": F, f"R_{k}": R,
                       f"min_phi_g_b_{k}": np.array([m.phi_g_b for m in eq.local_minima]),
                       f"min_R_{k}": np.array([m.R for m in eq.local_minima]),
                       f"min_F_{k}": np.array([m.F_T for m in eq.local_minima]),
                       f"min_state_{k}": np.array([reduced.STATE_CODES[m.state] for m in eq.local_minima]),
                       f"means_{k}": np.array([sb, gb])})
    arrays["delta"] = np.array(FIG4_5_DELTAS)
    meta = dict(parameters=p.as_dict(), settings=dict(deltas=list(FIG4_5_DELTAS), Delta_g0=DELTA_G0,
                                                      phi_l_b=FIG4_PHI_L_B, grid=[n_s, n_g]),
                notes=("Mean fractions from conservation in [delta, 1] (reduced.compressed_means), not from "
                       "the simulation of Fig 4.4. phi_l^b is not given in §4.2; we use 0.01 (Fig 3.7). "
                       "R is a fraction of the current domain 1 - delta; the dashed line is R = phi_g_bar/"
                       "phi_g^b (all gas in the bubble). Local minima for phi_g^b < phi_g_bar ('solid-rich') "
                       "are an artefact of the bubble carrying no elastic energy (see Fig 3.7 notes)."))
    return arrays, meta


def _plot_4_5(arrays, meta, png):
    import matplotlib.pyplot as plt
    names = list(reduced.STATE_CODES)
    deltas = arrays["delta"]
    fig, axes = plt.subplots(2, len(deltas), figsize=(11, 5.5), sharex=True)
    summary = {}
    for k, d in enumerate(deltas):
        g, F, R = arrays[f"phi_g_b_{k}"], arrays[f"F_{k}"], arrays[f"R_{k}"]
        sb, gb = arrays[f"means_{k}"]
        top, bot = axes[0, k], axes[1, k]
        top.plot(g, F, color="turquoise", lw=2)
        art = arrays[f"min_state_{k}"] == reduced.STATE_CODES["solid-rich"]  # the artefact of (3.11)
        top.plot(arrays[f"min_phi_g_b_{k}"][~art], arrays[f"min_F_{k}"][~art], "ko")
        top.plot(arrays[f"min_phi_g_b_{k}"][art], arrays[f"min_F_{k}"][art], "o", mfc="none", mec="0.5")
        finite = F[np.isfinite(F)]
        lo, hi = np.min(arrays[f"min_F_{k}"]), np.percentile(finite, 60)
        hi = max(hi, np.max(arrays[f"min_F_{k}"]) + 0.15 * (hi - lo))  # every minimum inside the axes
        top.set_ylim(lo - 0.1 * (hi - lo), hi)
        top.set_yticklabels([])
        top.set_title(rf"$\delta$ = {d:g}: $\bar\phi_s$={sb:.3f}, $\bar\phi_g$={gb:.3f}", fontsize=9)
        bot.plot(g, R, color="hotpink", lw=2)
        bot.plot(g, np.minimum(gb / g, 1.0), "k--", lw=1)
        bot.plot(arrays[f"min_phi_g_b_{k}"][~art], arrays[f"min_R_{k}"][~art], "ko")
        bot.plot(arrays[f"min_phi_g_b_{k}"][art], arrays[f"min_R_{k}"][art], "o", mfc="none", mec="0.5")
        bot.set(xlabel=r"$\phi_g^b$", ylim=(0, 1))
        summary[f"{d:g}"] = [dict(state=names[int(c)], phi_g_b=float(x), R=float(r), F_T=float(f))
                             for c, x, r, f in zip(arrays[f"min_state_{k}"], arrays[f"min_phi_g_b_{k}"],
                                                   arrays[f"min_R_{k}"], arrays[f"min_F_{k}"])]
    axes[0, 0].set_ylabel(r"min$_\mathcal{R}\ \mathfrak{F}_T$")
    axes[1, 0].set_ylabel(r"$\mathcal{R}$")
    fig.suptitle("our model's pore-bubble minimum appears at delta = 0.256 and is global from 0.302 (Fig 4.6), "
                 "so the thesis's delta = 0.12, 0.24, 0.28\nshow no meta-stable pore-bubble here: the same "
                 "stages are at " + ", ".join(f"{d:g}" for d in deltas) + " (black dots: local minima; grey open: the "
                 "'solid-rich' artefact of (3.11))",
                 fontsize=8)
    save(fig, png)
    return {"minima": summary, "thesis_deltas": list(FIG4_5_THESIS_DELTAS)}


# -- Fig 4.6 ---------------------------------------------------------------------
def _data_4_6(quick):
    p = _fig4_params()
    deltas = np.linspace(0.0, 0.36, 19 if quick else 145)
    b = reduced.bifurcation(p, deltas, FIG4_PHI_L_B, DELTA_G0)
    exists = np.isfinite(b["pore_bubble_phi_g_b"])
    k = int(np.argmax(exists))
    onset = reduced.branch_onset(p, float(deltas[k - 1]), float(deltas[k]), "pore-bubble", FIG4_PHI_L_B,
                                 DELTA_G0, tol=1e-3 if quick else 1e-4)
    both = exists & np.isfinite(b["cavity_phi_g_b"])
    dF = b["cavity_F"] - b["pore_bubble_F"]
    j = [i for i in range(len(deltas) - 1) if both[i] and both[i + 1] and dF[i] * dF[i + 1] < 0]
    exchange = reduced.exchange_delta(p, float(deltas[j[0]]), float(deltas[j[0] + 1]), FIG4_PHI_L_B,
                                      DELTA_G0) if j else []
    arrays = dict(b, onset=np.array([onset]), exchange=np.array(exchange))
    meta = dict(parameters=p.as_dict(), settings=dict(Delta_g0=DELTA_G0, phi_l_b=FIG4_PHI_L_B,
                                                      delta=[0.0, 0.36, len(deltas)]),
                notes=("Local minima (cavity, pore-bubble) of F_T at each delta with the means of "
                       "reduced.compressed_means; phi_g^b (thick) and phi_g^w (thin) of each branch; solid "
                       "where the branch is the global minimum, dashed where meta-stable. Blue dot: onset of "
                       "the pore-bubble branch (bisection). 'Solid-rich' minima (artefact, see Fig 3.7) are "
                       "not drawn but counted as global if lowest."))
    return arrays, meta


def _plot_4_6(arrays, meta, png):
    import matplotlib.pyplot as plt
    d = arrays["delta"]
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    codes = reduced.STATE_CODES
    for c, n in (("cavity", "cavity"), ("pore-bubble", "pore_bubble")):
        glob = arrays["global"] == codes[c]
        for q, lw in (("phi_g_b", 2.2), ("phi_g_w", 1.2)):
            y = arrays[f"{n}_{q}"]
            ax.plot(d, y, "--", color=COLOURS[c], lw=lw)  # meta-stable, overdrawn where global
            ax.plot(d, np.where(glob, y, np.nan), "-", color=COLOURS[c], lw=lw)
    onset = float(arrays["onset"][0])
    i = int(np.argmax(np.isfinite(arrays["pore_bubble_phi_g_b"])))
    ax.plot([onset, onset], [arrays["pore_bubble_phi_g_b"][i], arrays["pore_bubble_phi_g_w"][i]], "o",
            color="tab:blue", ms=7, zorder=5)
    for x in arrays["exchange"]:
        ax.axvline(x, color="k", ls=":", lw=0.8)
    ax.plot([], [], color=COLOURS["cavity"], label="cavity branch")
    ax.plot([], [], color=COLOURS["pore-bubble"], label="pore-bubble branch")
    ax.plot([], [], "k-", label="global"), ax.plot([], [], "k--", label="meta-stable")
    ax.set(xlabel=r"$\delta$", ylabel=r"$\phi_g^b$ (thick), $\phi_g^w$ (thin)", ylim=(0, 1.02),
           xlim=(d[0], d[-1]), title=r"$\mathcal{D}$ = 0.5, $\chi_{gs}$ = 3")
    ax.legend(fontsize=7, loc="center left")
    save(fig, png)
    cav = np.isfinite(arrays["cavity_phi_g_b"])
    names = list(codes)
    return {"pore_bubble_onset": onset, "exchange_delta": arrays["exchange"].tolist(),
            "cavity_exists_all": bool(cav.all()),
            "global": [names[int(k)] for k in arrays["global"]], "delta": d.tolist(),
            "pore_bubble_phi_g_b": [None if not np.isfinite(v) else float(v)
                                    for v in arrays["pore_bubble_phi_g_b"]]}


# -- Fig 4.9 -------------------------------------------------------------------------
FIG4_9_M = (2.0, 2.6, 3.6, 6.2, 20.0)
FIG4_9_PCE = (0.3, 0.425, 0.55, 0.675, 0.8)
FIG4_9_REF = dict(M=3.0, p_ce=0.55, delta_g0=0.2, phi0=0.5)
FIG4_9_LEFT_PCE = 0.55


def _data_4_9(quick):
    delta = toy.delta_grid(quick)
    base = dict(FIG4_9_REF)
    left = [toy.simple_response(delta, **dict(base, M=M, p_ce=FIG4_9_LEFT_PCE)) for M in FIG4_9_M]
    right = [toy.simple_response(delta, **dict(base, p_ce=p)) for p in FIG4_9_PCE]
    ref = toy.simple_response(delta, **base)
    th_l = np.array([toy.simple_thresholds(M, FIG4_9_LEFT_PCE, 0.2, 0.5) for M in FIG4_9_M])
    th_r = np.array([toy.simple_thresholds(3.0, p, 0.2, 0.5) for p in FIG4_9_PCE])
    arrays = dict(delta=delta, M=np.array(FIG4_9_M), p_ce=np.array(FIG4_9_PCE),
                  sigma_left=np.array([r["sigma_bar"] for r in left]),
                  sigma_right=np.array([r["sigma_bar"] for r in right]),
                  sigma_ref=ref["sigma_bar"], thresholds_left=th_l, thresholds_right=th_r)
    meta = {"settings": {"reference": base, "left": {"p_ce": FIG4_9_LEFT_PCE, "M": FIG4_9_M},
                         "right": {"M": 3.0, "p_ce": FIG4_9_PCE}, "delta_points": delta.size},
            "notes": ("Caption fixes p_c^e = 1.5 in the left panel, but also says the dashed line "
                      "(M = 3) is the same solution in both panels, which needs p_c^e in the right "
                      "panel's range; 1.5 is the chi_gs of Fig 4.3, whose plateau (4.11) is "
                      "0.3*1.5^1.44 = 0.54. We use p_c^e = 0.55 on the left. The post-collapse "
                      "branch is re-derived from (4.13)-(4.15) (printed (4.20) is wrong, see "
                      "errata); it ends at delta = phi0 (1 - Delta_g0) = 0.4 where all "
                      "liquid has been expelled. Caption M values are used as given (M = 2G + Lambda "
                      "= 2/D with Fig 4.3's D would give 10, 5.7, 4, 3.1, 2.5).")}
    return arrays, meta


def _plot_4_9(arrays, meta, png):
    import matplotlib.pyplot as plt
    d = arrays["delta"]
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.8), sharey=True)
    for ax, key, vals, label, cmap in ((axes[0], "sigma_left", arrays["M"], "M", "Purples"),
                                       (axes[1], "sigma_right", arrays["p_ce"], r"p_c^e", "Reds")):
        for y, v, c in zip(arrays[key], vals, shades(len(vals), cmap, lo=0.35)):
            ax.plot(d, y, color=c, lw=1.5, label=rf"${label}$ = {v:g}")
        ax.plot(d, arrays["sigma_ref"], "k--", lw=1.2, label=r"$M$ = 3, $p_c^e$ = 0.55")
        ax.set(xlabel=r"$\delta$", xlim=(0, d[-1]), ylim=(0, 2.0))
        ax.legend(fontsize=7, loc="upper left")
    axes[0].set_ylabel(r"$\bar\sigma$")
    axes[0].set_title(rf"$p_c^e$ = {meta['settings']['left']['p_ce']:g}", fontsize=9)
    axes[1].set_title(r"$M$ = 3", fontsize=9)
    save(fig, png)
    tl, tr = arrays["thresholds_left"], arrays["thresholds_right"]
    return {"M": arrays["M"].tolist(), "p_ce": arrays["p_ce"].tolist(),
            "delta_1_left": tl[:, 0].tolist(), "delta_2_left": tl[:, 1].tolist(),
            "delta_1_right": tr[:, 0].tolist(), "delta_2_right": tr[:, 1].tolist(),
            "sigma_at_0.35_left": [toy.sample_at(d, y, 0.35) for y in arrays["sigma_left"]],
            "sigma_at_0.35_right": [toy.sample_at(d, y, 0.35) for y in arrays["sigma_right"]],
            "sigma_ref_at_0.35": toy.sample_at(d, arrays["sigma_ref"], 0.35)}


register(
    Figure("fig4_2", 4, "Snapshots of deformation-driven cavity collapse: phi_g, phi_s, d, sigma' "
           "against x = delta + (1 - delta) x*, piston marked", _cases_4_2, _plot_4_2),
    Figure("fig4_3", 4, "Cavity size and confining stress against piston position over D and "
           "chi_gs, with the toy model of §4.3.1", _cases_4_3, _plot_4_3),
    Figure("fig4_4", 4, "Compression-relaxation cycle (D = 0.5, chi_gs = 3): collapse and "
           "delayed re-formation", _cases_4_4, _plot_4_4),
    AnalyticFigure("fig4_5", 4, "Reduced model: energy landscape under compression", _data_4_5, _plot_4_5),
    AnalyticFigure("fig4_6", 4, "Reduced model: bifurcation diagram of cavity collapse", _data_4_6, _plot_4_6),
    Figure("fig4_7", 4, "Plateau stress against chi_gs and invaded gas saturation against chi_gl, "
           "with power-law fits (4.11), (4.12)", _cases_4_7, _plot_4_7),
    AnalyticFigure("fig4_9", 4, "Simple toy model: confining stress against piston "
                   "position for varying M and p_c^e (4.13)-(4.20)", _data_4_9, _plot_4_9),
)

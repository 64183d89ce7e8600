"""Chapter 3 figures: spontaneous cavity formation (Figs 3.1, 3.2, 3.4: simulations), the
linear stability analysis (Figs 3.3, 3.4 LSA) and the reduced equilibrium model (Figs
3.6-3.8)."""
from __future__ import annotations

import numpy as np

from ..analysis import diagnostics, reduced, stability
from ..parameters import Parameters, preset
from ..results import finite_or_none
from ..sweep import Case
from .pipeline import AnalyticFigure, Figure, register
from .style import COLOURS, save, shades


#: parameter points of the simulations of Fig 3.2 (marked on Fig 3.7)
FIG3_2_GRID = dict(D=(0.05, 0.2, 0.5, 1.0, 2.0, 4.0), chi_gs=(0.5, 1.0, 2.0, 3.0, 4.0))

FIG3_6 = dict(phi_s_bar=0.5, phi_g_bar=0.3, phi_l_b=1e-4, D=(1.0, 0.3, 0.05))
FIG3_7 = dict(phi_s_bar=0.52, phi_g_bar=0.288, phi_l_b=0.01)


def _params(name, **changes):
    p, _ = preset(name)
    return p.replace(**changes)


# -- Fig 3.1 --------------------------------------------------------------------
#: the quick version: 48 cells (cavities only 2-3 cells wide), a 1e-3 noise so that the
#: separation comes at t ~ 8e-4, and looser step control with backward Euler (about a
#: minute on one core)
FIG3_1_QUICK = dict(cells=48, t_end=1.5e-3, times=(0.0, 6e-4, 8e-4, 1e-3, 1.5e-3),
                    set_values={"amplitude": 1e-3, "time_rtol": 0.3, "max_change": 0.5, "time_order": 1})


#: the snapshots of the full Fig 3.1, in this run's opening window: the caption's t = 0.004,
#: 0.006, 0.008 fall before (still uniform to the eye) and after it (already open and
#: unchanged to t = 1), so they show no growth stage; here: the linear growth (0.0046), the
#: damage switching on (0.00474), the first cavities opening (0.00478) and open (0.0048; the
#: others follow one after another by 0.005), and t = 1
FIG3_1_TIMES = (0.0, 0.0046, 0.00474, 0.00478, 0.0048, 1.0)
#: one colour each, told apart in print (light grey: t = 0; black: t = 1)
FIG3_1_COLOURS = ("0.65", "tab:blue", "tab:green", "tab:orange", "tab:red", "k")


def _cases_3_1(quick):
    if quick:
        q = FIG3_1_QUICK
        return [Case("formation", "formation", q["set_values"], cells=q["cells"], t_end=q["t_end"],
                     times=q["times"])]
    return [Case("formation", "formation", {}, cells=500, t_end=1.0, times=FIG3_1_TIMES)]


def _plot_3_1(results, png):
    import matplotlib.pyplot as plt
    r = results["formation"]
    p = Parameters(**r.meta["parameters"])
    fig, axes = plt.subplots(4, 1, figsize=(7, 8.5), sharex=True)
    colours = (FIG3_1_COLOURS if len(r.t) <= len(FIG3_1_COLOURS) else shades(len(r.t), "viridis_r"))
    panels = (("phi_g", r"$\phi_g$", lambda f: f["phi_g"]), ("phi_s", r"$\phi_s$", lambda f: 1 - f["phi"]),
              ("d", r"$d$", lambda f: f["d"]), ("sigma", r"$\sigma'_{xx}$", lambda f: f["sigma"]))
    states = []
    for i, t in enumerate(r.t):
        snap = {k: r[k][i] for k in ("phi_g", "phi", "d", "sigma")}
        diag = diagnostics.diagnose(r.x, snap, p, length=r.meta["domain"]["length"])
        states.append(dict(t=float(t), state=diag.state, count=len(diag.regions), sizes=diag.sizes,
                           packing_phi_s=diag.packing_phi_s, packing_phi_s_spread=diag.packing_phi_s_spread,
                           max_abs_stress_in_cavities=diag.max_abs_stress_in_cavities,
                           max_phi_g=float(snap["phi_g"].max()), min_phi_s=float(1 - snap["phi"].max()),
                           energies=diag.energies))
        for ax, (_, label, get) in zip(axes, panels):
            ax.plot(r.x, get(snap), color=colours[i], lw=1.1, label=f"t = {t:g}")
    for ax, (_, label, _) in zip(axes, panels):
        ax.set_ylabel(label)
    axes[0].legend(fontsize=7, ncol=len(r.t), loc="upper center", bbox_to_anchor=(0.5, 1.35))
    note = ""
    if tuple(r.t) == FIG3_1_TIMES:
        note = ("\nsnapshots inside this run's opening window (t = 0.0047-0.005: the cavities open one after"
                "\nanother); the caption's t = 0.004, 0.006, 0.008 fall before and after it (docs/thesis-errata.md)")
    axes[-1].set_xlabel("x" + note, fontsize=9)
    axes[-1].set_xlim(0, r.meta["domain"]["length"])
    save(fig, png)
    gas = [t["gas"] for t in r.meta["totals"]]
    solid = [t["solid"] for t in r.meta["totals"]]
    return {"snapshots": states, "gas_drift": float(np.ptp(gas)), "solid_drift": float(np.ptp(solid)),
            "cells": r.meta["cells"], "stats": r.meta["stats"], "wall_time": r.meta["wall_time"]}


# -- Fig 3.2 --------------------------------------------------------------------
#: Fig 3.2: the (D, chi_gs) grid (shared with the reduced model's Fig 3.7) run from the
#: noise of (3.1) (the scene's default amplitude, as Fig 3.1) to t = 1, the end time of
#: Fig 3.1 ("steady with respect to the length of our simulation").  Every grid point is
#: linearly unstable (s* ~ 900-10^4), so the separation starts by t ~ 0.03.  (A rate-based
#: steady-state stop would fire in the linear stage, where the tiny noise changes slowly.)
FIG3_2 = dict(cells=500, t_end=1.0, set_values={}, D=None, chi_gs=None)  # None: the grid of Fig 3.7
#: the quick version: two opposite corners of the grid on a periodic cell of length 0.25
#: (64 cells, dx = 0.004), a 1e-3 noise, to t = 0.05 with looser step control
FIG3_2_QUICK = dict(cells=64, t_end=0.05, D=(0.05, 4.0), chi_gs=(0.5, 4.0),
                    set_values={"length": 0.25, "amplitude": 1e-3, "time_rtol": 0.3, "max_change": 0.5,
                                "time_order": 1})


#: the symbol of a Fig 3.2 run's simulated state, on its panel and on Fig 3.7 (the colours of
#: the reduced model's classes)
SIMULATED_STATE_MARKER = {"cavities": ("o", COLOURS["cavity"]), "pore-bubbles": ("s", COLOURS["pore-bubble"]),
                          "mixed": ("D", "0.6"), "uniform": ("^", COLOURS["homogeneous"])}
#: the reduced model's class that a simulated state corresponds to
SIMULATED_AS_REDUCED = {"cavities": "cavity", "pore-bubbles": "pore-bubble", "uniform": "homogeneous"}


def _grid_3_2(quick):
    q = FIG3_2_QUICK if quick else FIG3_2
    return tuple(q[k] if q[k] is not None else FIG3_2_GRID[k] for k in ("D", "chi_gs"))


def _cases_3_2(quick):
    q = FIG3_2_QUICK if quick else FIG3_2
    Ds, chis = _grid_3_2(quick)
    pairs = list(zip(Ds, chis)) if quick else [(D, c) for D in Ds for c in chis]
    return [Case(f"D={D:g},chi_gs={c:g}", "formation", dict(q["set_values"], D=D, chi_gs=c),
                 cells=q["cells"], t_end=q["t_end"], times=(0.0, q["t_end"]), preset="fig3_2")
            for D, c in pairs]


def _plot_3_2(results, png):
    import matplotlib.pyplot as plt
    rs = list(results.values())
    Ds = sorted({r.meta["parameters"]["D"] for r in rs})
    chis = sorted({r.meta["parameters"]["chi_gs"] for r in rs})
    fig, axes = plt.subplots(len(Ds), len(chis), figsize=(2.2 * len(chis), 1.5 * len(Ds)),
                             sharex=True, sharey=True, squeeze=False)
    points = []
    for ax in axes.flat:
        ax.set_facecolor("0.95")  # grid points not run (the quick version runs two corners)
    for r in rs:
        p = r.meta["parameters"]
        i, j = Ds.index(p["D"]), chis.index(p["chi_gs"])
        axes[i, j].set_facecolor("white")
        diag = diagnostics.diagnose_final(r)
        ax = axes[i, j]
        ax.plot(r.x, r["phi_g"][-1], color="tab:red", lw=0.9)
        ax.plot(r.x, 1 - r["phi"][-1], color="tab:blue", lw=0.9)
        mk, colour = SIMULATED_STATE_MARKER.get(diag.state, ("x", "k"))  # the symbol Fig 3.7 marks it with
        ax.plot(0.93, 0.88, mk, color=colour, mec="k", ms=6, transform=ax.transAxes)
        ax.text(0.02, 0.96, diag.state, transform=ax.transAxes, fontsize=7, va="top",
                bbox=dict(fc="white", ec="none", alpha=0.7, pad=1))
        points.append(dict(D=p["D"], chi_gs=p["chi_gs"], state=diag.state, count=len(diag.regions),
                           sizes=diag.sizes, kinds=[g.kind for g in diag.regions],
                           phi_g_range=[float(r["phi_g"][-1].min()), float(r["phi_g"][-1].max())],
                           min_phi_s=float(1 - r["phi"][-1].max()), packing_phi_s=diag.packing_phi_s,
                           t=float(r.t[-1]), status=r.meta["status"], wall_time=r.meta["wall_time"],
                           steps=r.meta["stats"]["steps"], sweeps=r.meta["stats"]["sweeps"]))
    for i, D in enumerate(Ds):
        axes[i, 0].set_ylabel(rf"$\mathcal{{D}}$={D:g}", fontsize=8)
    for j, c in enumerate(chis):
        axes[0, j].set_title(rf"$\chi_{{gs}}$={c:g}", fontsize=8)
        axes[-1, j].set_xlabel("x", fontsize=8)
    for ax in axes.flat:
        ax.set(xlim=(0, rs[0].meta["domain"]["length"]), ylim=(0, 1))
        ax.tick_params(labelsize=6)
    fig.suptitle(rf"$\phi_g$ (red) and $\phi_s$ (blue) at t = {rs[0].t[-1]:g}; the symbol of each run's state "
                 "(green circle: cavities, gold square: pore-bubbles) is the one Fig 3.7 marks it with", fontsize=9)
    save(fig, png)
    points.sort(key=lambda q: (q["D"], q["chi_gs"]))
    return {"points": points, "D": Ds, "chi_gs": chis}


# -- Fig 3.4 (simulations) ----------------------------------------------------------
#: Fig 3.4: at each D, ``realisations`` seeds of the noise (3.1) with the Fig 3.1
#: parameters, each run until cavities have formed (scene option stop="formed").  The
#: noise is 1e-6, not the scene's 1e-10: near the critical D growth is slow (s* = 20 at
#: D = 1.1), and a 5e-14 noise (the default until 2026-12-18) sat so close to the round-off drift of a step (~1e-13)
#: that the time-error control (atol 1e-13) chased round-off at dt ~ 3e-4; with 1e-6 and
#: atol 1e-9 the noise stays far above round-off and far above the error floor.
#: time_rtol is 0.2, not the scene's 0.1: over 5 seeds at each D
#: (benchmarks/fig3_4_tolerance.py, docs/performance.md) it takes 36 % fewer sweeps and moves
#: a run's cavity size by at most 0.0022 on average (D = 1.1, about one cell), against a spread
#: between realisations of 0.0003-0.016; the formation time comes 7-8 % earlier (backward
#: Euler's growth rate is over-predicted more at s dt ~ 0.28).  So Fig 3.4 keeps backward Euler
#: (time_order 1), the integrator that table measured; the size at formation is what it plots.
FIG3_4 = dict(cells=500, t_end=2.0, realisations=50, D=(0.8, 1.1, 1.25, 1.5, 2.0, 3.0, 4.0, 5.0),
              set_values={"stop": "formed", "amplitude": 1e-6, "time_atol": 1e-9, "time_rtol": 0.2,
                          "time_order": 1})
#: the quick version: a periodic cell of length 0.25 with 64 cells (dx = 0.004, N = 250 on L = 1),
#: one realisation at two D, a 1e-3 noise and looser step control
FIG3_4_QUICK = dict(cells=64, t_end=0.5, realisations=1, D=(1.5, 3.0),
                    set_values={"length": 0.25, "amplitude": 1e-3, "stop": "formed", "time_rtol": 0.3,
                                "max_change": 0.5, "time_order": 1})


def _cases_3_4(quick):
    q = FIG3_4_QUICK if quick else FIG3_4
    # seed-major order: an interrupted sweep has the same number of realisations at every D
    return [Case(f"D={D:g},seed={k}", "formation", dict(q["set_values"], D=D, seed=k),
                 cells=q["cells"], t_end=q["t_end"], times=(0.0,))
            for k in range(q["realisations"]) for D in q["D"]]


def _plot_3_4(results, png):
    import matplotlib.pyplot as plt
    p = Parameters(**next(iter(results.values())).meta["parameters"])
    rows = diagnostics.cavity_size_statistics(results)
    D_c = stability.critical_D(p)
    Ds = [q["D"] for q in rows]
    lsa = stability.lsa_cavity_size_curve(p, np.linspace(min(0.5, min(Ds)), max(Ds), 200))
    at = stability.lsa_cavity_size_curve(p, Ds)["delta_g"]
    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    D = np.array(Ds)
    m, sd = np.array([q["mean"] for q in rows]), np.array([q["std"] for q in rows])
    ok = np.isfinite(m)
    ax.fill_between(D[ok], (m - sd)[ok], (m + sd)[ok], color="0.8", lw=0)
    ax.plot(D[ok], m[ok], "k.-", label=r"simulations: cavity width at formation (mean $\pm$ sd)")
    hm = np.array([q["half_spacing_mean"] for q in rows])
    ax.plot(D[ok], hm[ok], "k.:", lw=0.8, label=r"simulations: half spacing $L/2n$")
    fin = np.isfinite(lsa["delta_g"])
    ax.plot(lsa["D"][fin], lsa["delta_g"][fin], color="tab:orange", lw=1.8, label=r"LSA, $\pi/k^*$")
    ax.axvline(D_c, color="k", ls="--", lw=1, label=rf"critical $\mathcal{{D}}_c$ = {D_c:.3f}")
    for q in rows:
        if q["formed"] < q["runs"]:
            ax.annotate(f"{q['formed']}/{q['runs']}", (q["D"], 0.005), fontsize=8, ha="center")
    counts = sorted({q["runs"] for q in rows})
    per_D = (f"{counts[0]} realisation{'s' if counts[0] > 1 else ''} per D" if len(counts) == 1 else
             "realisations per D: " + ", ".join(f"{q['runs']}" for q in rows))
    ax.set(xlabel=r"$\mathcal{D}$", ylabel=r"$\Delta_g$", ylim=(0, 0.2), xlim=(min(Ds) - 0.2, max(Ds) + 0.2),
           title=f"{per_D}; labels: runs that formed cavities")
    ax.legend(fontsize=7, loc="upper right")
    save(fig, png)
    for q, a in zip(rows, at):
        q["lsa_delta_g"] = float(a) if np.isfinite(a) else None
    return {"rows": rows, "D_c": D_c, "cells": next(iter(results.values())).meta["cells"]}

FIG3_3_CHI_GS = (2.0, 2.5, 3.0, 3.5, 4.0)
FIG3_3_D_RANGE = (0.1, 10.0)
FIG3_3_SAMPLE_D = (1.5, 2.0, 5.0)
FIG3_4_D_RANGE = (0.5, 5.0)
FIG3_4_SAMPLE_D = (1.5, 2.0, 3.0, 5.0)
BASE_NOTE = ("Base state of §3.2: phi0' = phi0 - |phi*|, phi_g0 = S0 phi0 (so S0 < phi0'/phi0 = 0.96), "
             "exact H (elastic part d sigma'_0/d phi, corrected chi_gsl term), N of (C.4) with the sign "
             "of (3.4) corrected; see stability_errata.md. ")



# -- Fig 3.3 (linear stability) ---------------------------------------------------------------------------
def _data_3_3(quick):
    p, _ = preset("fig3_1")
    D = np.geomspace(*FIG3_3_D_RANGE, 41 if quick else 241)
    samples = 200 if quick else 800
    curves = stability.spinodal_curves(p, FIG3_3_CHI_GS, D, samples=samples)
    width = max(v.shape[1] for v in curves.values())
    pad = lambda a: np.pad(a, ((0, 0), (0, width - a.shape[1])), constant_values=np.nan)
    sample = stability.spinodal_curves(p, FIG3_3_CHI_GS, FIG3_3_SAMPLE_D, samples=samples)
    swidth = max(2, max(v.shape[1] for v in sample.values()))
    spad = lambda a: np.pad(a, ((0, 0), (0, swidth - a.shape[1])), constant_values=np.nan)
    nose = [stability.minimum_critical_D(p.replace(chi_gs=c)) for c in FIG3_3_CHI_GS]
    arrays = dict(D=D, chi_gs=np.array(FIG3_3_CHI_GS),
                  S0_spinodal=np.array([pad(curves[c]) for c in FIG3_3_CHI_GS]),
                  sample_D=np.array(FIG3_3_SAMPLE_D),
                  sample_S0=np.array([spad(sample[c]) for c in FIG3_3_CHI_GS]),
                  D_min=np.array([n[0] if n else np.nan for n in nose]),
                  S0_at_D_min=np.array([n[1] if n else np.nan for n in nose]),
                  S0_max=np.array((p.phi0 - p.phi_star) / p.phi0),
                  fig3_1_point=np.array([p.D, p.S0]),
                  fig3_1_unstable=np.array(stability.is_unstable(p)))
    meta = {"parameters": p.as_dict(),
            "settings": {"chi_gs": FIG3_3_CHI_GS, "D_range": FIG3_3_D_RANGE, "D_points": D.size,
                         "S0_samples": samples, "sample_D": FIG3_3_SAMPLE_D},
            "notes": BASE_NOTE + ("Spinodal = where (3.8) changes along S0 at fixed D (bisection from an "
                                  "S0 scan); D_min = smallest critical D over S0. For large D the "
                                  "state stays unstable up to phi_l0 -> 0, so the upper branch "
                                  "(suppression near S0 ~ 1) exists only for D near D_min.")}
    return arrays, meta


def _plot_3_3(arrays, meta, png):
    import matplotlib.pyplot as plt
    D, S, chis = arrays["D"], arrays["S0_spinodal"], arrays["chi_gs"]
    s_max = float(arrays["S0_max"])
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    colours = shades(len(chis), "viridis", lo=0.35)
    for j, (chi, c) in enumerate(zip(chis, colours)):
        lower, upper = S[j, :, 0], S[j, :, 1] if S.shape[2] > 1 else np.full(D.size, np.nan)
        nose_D, nose_S = arrays["D_min"][j], arrays["S0_at_D_min"][j]
        up = np.isfinite(upper)
        lo = np.isfinite(lower)
        xs = np.concatenate([D[up][::-1], [nose_D], D[lo]])
        ys = np.concatenate([upper[up][::-1], [nose_S], lower[lo]])
        ax.plot(xs, ys, color=c, lw=1.6, label=rf"$\chi_{{gs}}$ = {chi:g}")
        ax.plot(nose_D, nose_S, "o", color=c, ms=3)
        if np.isclose(chi, meta["parameters"]["chi_gs"]):
            top = np.where(up, upper, s_max)
            ax.fill_between(D[lo], lower[lo], top[lo], color=c, alpha=0.15, lw=0)
    pD, pS = arrays["fig3_1_point"]
    ax.plot(pD, pS, "k*", ms=9, label="Fig 3.1 parameters")
    ax.axhline(s_max, color="0.5", ls=":", lw=0.8)
    ax.text(0.105, s_max + 0.01, r"$S_0\phi_0 = \phi'_0$ (no liquid)", fontsize=7, color="0.4", va="bottom")
    ax.text(6.0, 0.12, "stable", fontsize=10, ha="center")
    ax.text(0.2, 0.12, "stable", fontsize=10, ha="center")
    ax.text(5.0, 0.7, "unstable\n(cavities)", fontsize=10, ha="center")
    ax.set(xscale="log", xlabel=r"$\mathcal{D}$", ylabel=r"$S_0$", xlim=tuple(meta["settings"]["D_range"]),
           ylim=(0, 1), title=r"spinodals of (3.8); shaded: unstable for $\chi_{gs}$ = "
                              f"{meta['parameters']['chi_gs']:g}")
    ax.plot([], [], "o", color="0.4", ms=3, label=r"minimal critical $\mathcal{D}$")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(0.0, 0.93))
    save(fig, png)
    return {"chi_gs": chis.tolist(), "D_min": [finite_or_none(x) for x in arrays["D_min"]],
            "S0_at_D_min": [finite_or_none(x) for x in arrays["S0_at_D_min"]],
            "sample_D": arrays["sample_D"].tolist(),
            "S0_lower_at_sample_D": [[finite_or_none(x) for x in row[:, 0]] for row in arrays["sample_S0"]],
            "S0_upper_at_sample_D": [[finite_or_none(x) for x in row[:, 1]] for row in arrays["sample_S0"]],
            "S0_max": s_max, "fig3_1_unstable": bool(arrays["fig3_1_unstable"])}


# -- Fig 3.4 (LSA curve) ---------------------------------------------------------------
def _data_3_4_lsa(quick):
    p, _ = preset("fig3_1")
    D_c = stability.critical_D(p)
    D = np.linspace(*FIG3_4_D_RANGE, 19 if quick else 91)
    near = D_c * (1 + np.geomspace(1e-3, 0.3, 6 if quick else 20))
    D = np.unique(np.concatenate([D, near]))
    curve = stability.lsa_cavity_size_curve(p, D)
    sample = stability.lsa_cavity_size_curve(p, FIG3_4_SAMPLE_D)
    arrays = dict(D=curve["D"], delta_g=curve["delta_g"], k_star=curve["k_star"], s_star=curve["s_star"],
                  D_c=np.array(D_c), sample_D=sample["D"], sample_delta_g=sample["delta_g"],
                  sample_k_star=sample["k_star"], sample_s_star=sample["s_star"])
    meta = {"parameters": p.as_dict(),
            "settings": {"D_range": FIG3_4_D_RANGE, "D_points": int(D.size), "sample_D": FIG3_4_SAMPLE_D},
            "notes": BASE_NOTE + ("Delta_g = pi/k*, k* maximising Re s(k); D_c = smallest D violating (3.8) "
                                  "(b1 = 0 binds, so k* -> 0 and Delta_g -> infinity as D -> D_c+). "
                                  "Simulation data of Fig 3.4 are not included here.")}
    return arrays, meta


def _plot_3_4_lsa(arrays, meta, png):
    import matplotlib.pyplot as plt
    D, dg, D_c = arrays["D"], arrays["delta_g"], float(arrays["D_c"])
    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    ok = np.isfinite(dg)
    ax.plot(D[ok], dg[ok], color="tab:orange", lw=1.8, label=r"LSA, $\Delta_g = \pi/k^*$")
    ax.axvspan(D[0], D_c, color="0.85", lw=0)
    ax.axvline(D_c, color="k", ls="--", lw=1, label=rf"critical $\mathcal{{D}}_c$ = {D_c:.4f}")
    ax.text(0.5 * (D[0] + D_c), 0.2, "stable", ha="center", fontsize=9)
    ax.set(xlabel=r"$\mathcal{D}$", ylabel=r"$\Delta_g$", xlim=(D[0], D[-1]), ylim=(0, 0.25))
    ax.legend(fontsize=8, loc="upper right")
    save(fig, png)
    return {"D_c": D_c, "sample_D": arrays["sample_D"].tolist(),
            "delta_g": [finite_or_none(x) for x in arrays["sample_delta_g"]],
            "k_star": [finite_or_none(x) for x in arrays["sample_k_star"]],
            "s_star": [finite_or_none(x) for x in arrays["sample_s_star"]],
            "stable_points": int(np.sum(~ok)), "points": int(D.size)}


# -- Fig 3.6 ---------------------------------------------------------------------
def _fig3_6_params():
    return _params("fig3_2", phi0=0.5, varsigma=0.0, chi_gs=4.0, chi_gl=3.5, chi_gsl=3.5)


def _data_3_6(quick):
    base = _fig3_6_params()
    n = 200 if quick else 800
    s = FIG3_6
    arrays, R_eq, R_mix = {}, [], []
    for k, D in enumerate(s["D"]):
        p = base.replace(D=D)
        R, mix, el, tot = reduced.cavity_energy_curve(p, s["phi_s_bar"], s["phi_g_bar"], s["phi_l_b"], n)
        arrays.update({f"R_{k}": R, f"mixing_{k}": mix, f"elastic_{k}": el, f"total_{k}": tot})
        R_eq.append(reduced.minimise_along_cavity(2, p, s["phi_s_bar"], s["phi_g_bar"], s["phi_l_b"])[0])
        R_mix.append(reduced.minimise_along_cavity(0, p, s["phi_s_bar"], s["phi_g_bar"], s["phi_l_b"])[0])
    arrays.update(D=np.array(s["D"]), R_eq=np.array(R_eq), R_mixing_min=np.array(R_mix))
    meta = dict(parameters=base.as_dict(), settings=dict(FIG3_6, D=list(s["D"]), points=n),
                notes=("The caption sets phi_g^b = 1 and phi_l^b = 1e-4, which violate no-void; we take "
                       "phi_s^b = 0, phi_l^b = 1e-4, phi_g^b = 1 - 1e-4. R runs to R_max = phi_g_bar/phi_g^b, "
                       "where the wet gas fraction vanishes. Each panel has its own vertical scale."))
    return arrays, meta


def _plot_3_6(arrays, meta, png):
    import matplotlib.pyplot as plt
    D = arrays["D"]
    fig, axes = plt.subplots(1, len(D), figsize=(11, 3.6))
    for k, ax in enumerate(axes):
        R = arrays[f"R_{k}"]
        ax.plot(R, arrays[f"mixing_{k}"], color="tab:red", label=r"$\mathfrak{F}_M$")
        ax.plot(R, arrays[f"elastic_{k}"], color="gold", label=r"$\mathfrak{F}_E$")
        ax.plot(R, arrays[f"total_{k}"], color="turquoise", lw=2, label=r"$\mathfrak{F}_T$")
        ax.axvline(arrays["R_eq"][k], color="k", ls=":", lw=1)
        ax.axhline(0.0, color="grey", ls="--", lw=0.8)
        ax.set(xlabel=r"$\mathcal{R}$", title=rf"$\mathcal{{D}}$ = {D[k]:g}, $\mathcal{{R}}_{{eq}}$ = "
                                                rf"{arrays['R_eq'][k]:.3f}")
        ax.set_yticklabels([])
    axes[0].set_ylabel(r"$\mathfrak{F}$ (own scale per panel)")
    axes[0].legend(fontsize=8)
    save(fig, png)
    return {"D": D.tolist(), "R_eq": arrays["R_eq"].tolist(), "R_mixing_min": arrays["R_mixing_min"].tolist(),
            "phi_g_bar": meta["settings"]["phi_g_bar"]}


# -- Fig 3.7 ---------------------------------------------------------------------
def _fig3_2_points(summary):
    """(D, chi_gs, state) of each simulation of a Fig 3.2 summary (its ``fig3_2.json``), or None."""
    pts = (summary or {}).get("points")
    if isinstance(pts, list) and pts and all({"D", "chi_gs", "state"} <= set(q) for q in pts):
        return [dict(D=float(q["D"]), chi_gs=float(q["chi_gs"]), state=str(q["state"])) for q in pts]
    return None


def _fig3_7_params():
    return _params("fig3_2")


def _data_3_7(quick, used):
    p = _fig3_7_params()
    s = FIG3_7
    nD, nchi, n_s, n_g = (24, 18, 120, 160) if quick else (60, 46, 200, 300)
    D = np.geomspace(0.03, 5.0, nD)
    chi = np.linspace(0.25, 4.5, nchi)
    m = reduced.regime_map(p, D, chi, s["phi_s_bar"], s["phi_g_bar"], s["phi_l_b"], n_s=n_s, n_g=n_g)
    pm = reduced.regime_map(p, FIG3_2_GRID["D"], FIG3_2_GRID["chi_gs"], s["phi_s_bar"], s["phi_g_bar"],
                            s["phi_l_b"], n_s=n_s, n_g=n_g)
    pts_chi, pts_D = np.meshgrid(FIG3_2_GRID["chi_gs"], FIG3_2_GRID["D"], indexing="ij")
    arrays = dict(D=D, chi_gs=chi, state=m["state"], diff=m["F_cavity"] - m["F_pore_bubble"],
                  points_D=pts_D.ravel(), points_chi_gs=pts_chi.ravel(), points_state=pm["state"].ravel())
    sim = _fig3_2_points(used.get("fig3_2"))  # from the same output folder (quick: the quick Fig 3.2)
    meta = dict(parameters=p.as_dict(), settings=dict(FIG3_7, grid=[n_s, n_g]),
                simulation_points=sim,
                notes=("Global minimum of F_T on an (s = R/R_max, phi_g^b) grid for each (D, chi_gs); the "
                       "purple line is F_T(cavity) = F_T(pore-bubble), the lowest grid values of the two "
                       "classes. Grey: a gas-poor 'solid-rich' bubble (phi_g^b < phi_g_bar) is lowest: the "
                       "printed (3.11) gives the bubble no elastic energy even when compressed, so a "
                       "compacted gas-poor region relaxes the rest; not a state of §3.3. Fig 3.2 markers: "
                       + ("open = cavity in the simulation, filled = none (fig3_2.json beside this figure)."
                          if sim else "no fig3_2.json beside this figure: plain markers.")))
    return arrays, meta


def _crossings(D, diff_row):
    """D where diff changes sign along a row (log-linear interpolation)."""
    out = []
    for k in range(len(D) - 1):
        a, b = diff_row[k], diff_row[k + 1]
        if np.isfinite(a) and np.isfinite(b) and a * b < 0:
            t = a / (a - b)
            out.append(float(np.exp(np.log(D[k]) + t * (np.log(D[k + 1]) - np.log(D[k])))))
    return out


def _plot_3_7(arrays, meta, png):
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    D, chi, state = arrays["D"], arrays["chi_gs"], arrays["state"]
    names = list(reduced.STATE_CODES)
    cmap = ListedColormap([COLOURS[n] for n in names])
    fig, ax = plt.subplots(figsize=(8.6, 4.8))
    ax.pcolormesh(D, chi, state, cmap=cmap, vmin=-0.5, vmax=len(names) - 0.5, shading="nearest", alpha=0.35)
    artefact = state == reduced.STATE_CODES["solid-rich"]
    if artefact.any():  # not a state of §3.3: hatched over, and named so in the legend
        ax.contourf(D, chi, artefact.astype(float), levels=[0.5, 1.5], colors="none", hatches=["///"])
    diff = np.where(np.isfinite(arrays["diff"]), arrays["diff"], np.nan)
    ax.contour(D, chi, diff, levels=[0.0], colors="purple", linewidths=2)
    sim = meta.get("simulation_points")
    reduced_at = {(float(d), float(c)): names[int(k)]
                  for d, c, k in zip(arrays["points_D"], arrays["points_chi_gs"], arrays["points_state"])}
    if sim:
        for q in sim:  # the symbols of Fig 3.2's panels: the simulated state of each run
            mk, colour = SIMULATED_STATE_MARKER.get(q["state"], ("x", "k"))
            ax.plot(q["D"], q["chi_gs"], mk, color=colour, ms=8, mec="k")
            if reduced_at.get((q["D"], q["chi_gs"])) != SIMULATED_AS_REDUCED.get(q["state"]):
                ax.plot(q["D"], q["chi_gs"], "o", ms=15, mfc="none", mec="r", mew=1.2)
    else:
        ax.plot(arrays["points_D"], arrays["points_chi_gs"], "kx", ms=7, label="Fig 3.2 runs")
    for n in names:
        if (state == reduced.STATE_CODES[n]).any():
            label = "solid-rich: artefact of (3.11)" if n == "solid-rich" else f"{n} (reduced model)"
            ax.plot([], [], "s", color=COLOURS[n], alpha=0.5, label=label)
    ax.plot([], [], color="purple", label="cavity = pore-bubble")
    if sim:
        for st, (mk, colour) in SIMULATED_STATE_MARKER.items():
            if any(q["state"] == st for q in sim):
                ax.plot([], [], mk, color=colour, mec="k", ms=7, label=f"Fig 3.2 run: {st}")
        ax.plot([], [], "o", ms=11, mfc="none", mec="r", label="run and reduced model differ")
    ax.set(xscale="log", xlabel=r"$\mathcal{D}$", ylabel=r"$\chi_{gs}$",
           title=rf"$\bar\phi_s$={meta['settings']['phi_s_bar']}, $\bar\phi_g$={meta['settings']['phi_g_bar']},"
                 rf" $\phi_l^b$={meta['settings']['phi_l_b']}")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))  # outside: hides no point
    save(fig, png)
    cross = {}
    for c in (1.0, 2.0, 3.0, 4.0):
        k = int(np.argmin(np.abs(chi - c)))
        cross[f"{chi[k]:.4g}"] = _crossings(D, diff[k])
    frac = {n: float(np.mean(state == reduced.STATE_CODES[n])) for n in names}
    pts = [dict(D=float(d), chi_gs=float(c), state=names[int(s)])
           for d, c, s in zip(arrays["points_D"], arrays["points_chi_gs"], arrays["points_state"])]
    return {"crossover_D": cross, "area_fraction": frac, "reduced_states_at_fig3_2": pts,
            "used_simulation_points": bool(sim)}


# -- Fig 3.8 ---------------------------------------------------------------------
def _data_3_8(quick):
    p = _fig3_7_params().replace(chi_gs=2.0)
    s = FIG3_7
    D = np.geomspace(0.05, 4.0, 12 if quick else 48)
    rows = {k: np.full(len(D), np.nan) for k in ("R_cavity", "R_pore_bubble", "R_eq", "F_cavity", "F_pore_bubble")}
    state = np.zeros(len(D), int)
    for k, d in enumerate(D):
        eq = reduced.find_minima(p.replace(D=d), s["phi_s_bar"], s["phi_g_bar"], s["phi_l_b"])
        b = reduced.branch_minima(eq)
        for c, n in (("cavity", "cavity"), ("pore-bubble", "pore_bubble")):
            if c in b:
                rows[f"R_{n}"][k], rows[f"F_{n}"][k] = b[c].R, b[c].F_T
        rows["R_eq"][k] = eq.global_minimum.R
        state[k] = reduced.STATE_CODES[eq.global_minimum.state]
    cross = reduced.crossover_D(p, 2.0, s["phi_s_bar"], s["phi_g_bar"], s["phi_l_b"],
                                D_range=(0.1, 1.0) if quick else (0.05, 4.0))
    arrays = dict(D=D, state=state, crossover=np.array(cross), **rows)
    meta = dict(parameters=p.as_dict(), settings=dict(FIG3_7, chi_gs=2.0),
                notes=("R_eq of the global minimum; both branches drawn where they are local minima "
                       "(solid: global, dashed: meta-stable). The thesis states the crossover at D ~ 0.45; "
                       "the printed equations (3.9)-(3.13) with the Fig 3.7 settings give the value in the "
                       "summary (not tuned). The global minimum at the smallest D can be a 'solid-rich' "
                       "bubble (see Fig 3.7 notes)."))
    return arrays, meta


def _plot_3_8(arrays, meta, png):
    import matplotlib.pyplot as plt
    D = arrays["D"]
    names = list(reduced.STATE_CODES)
    fig, ax = plt.subplots(figsize=(6, 4))
    for c, n in (("cavity", "cavity"), ("pore-bubble", "pore_bubble")):
        R = arrays[f"R_{n}"]
        glob = arrays["state"] == reduced.STATE_CODES[c]
        ax.plot(D, R, "--", color=COLOURS[c], lw=1, label=f"{c} (meta-stable)")
        ax.plot(D, np.where(glob, R, np.nan), "-o", ms=3, color=COLOURS[c], label=f"{c} (global)")
    for x in arrays["crossover"]:
        ax.axvline(x, color="purple", ls=":", label=rf"crossover $\mathcal{{D}}$ = {x:.3f}")
    ax.set(xscale="log", xlabel=r"$\mathcal{D}$", ylabel=r"$\mathcal{R}_{eq}$",
           title=r"reduced model, $\chi_{gs}$ = 2")
    ax.legend(fontsize=7)
    save(fig, png)
    return {"D": D.tolist(), "R_eq": arrays["R_eq"].tolist(),
            "state": [names[int(k)] for k in arrays["state"]], "crossover_D": arrays["crossover"].tolist()}


register(
    Figure("fig3_1", 3, "Spontaneous cavity formation (2.36)-(2.45) from (3.1)-(3.2)", _cases_3_1, _plot_3_1),
    Figure("fig3_2", 3, "Steady states over D and chi_gs, classified (cavities / pore-bubbles / uniform)",
           _cases_3_2, _plot_3_2),
    AnalyticFigure("fig3_3", 3, "Spinodal curves of the linear stability analysis (3.8) in the "
                   "D-S0 plane for several chi_gs (other parameters as Fig 3.1)", _data_3_3, _plot_3_3),
    Figure("fig3_4", 3, "Cavity size at formation against D: simulations over noise "
           "realisations and the linear stability estimate pi/k*", _cases_3_4, _plot_3_4),
    AnalyticFigure("fig3_4_lsa", 3, "Characteristic cavity size Delta_g = pi/k* from the "
                   "linear stability analysis against D, with the critical D (Fig 3.4, LSA)",
                   _data_3_4_lsa, _plot_3_4_lsa),
    AnalyticFigure("fig3_6", 3, "Reduced model: energies against cavity size", _data_3_6, _plot_3_6),
    AnalyticFigure("fig3_7", 3, "Reduced model: equilibrium regime diagram", _data_3_7, _plot_3_7,
                   uses=("fig3_2",)),
    AnalyticFigure("fig3_8", 3, "Reduced model: equilibrium bubble size against D", _data_3_8, _plot_3_8),
)

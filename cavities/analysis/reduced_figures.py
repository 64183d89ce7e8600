"""Figures of the reduced equilibrium model (thesis §3.3, §4.2) and the ternary plot Fig 2.2.

Each figure is an :class:`~cavities.figures.AnalyticFigure`: ``data(quick)`` computes
arrays with :mod:`cavities.analysis.reduced`, ``plot`` draws them from the saved data only.
"""
from __future__ import annotations

import json
import os

import numpy as np

from .. import physics
from ..figures import AnalyticFigure
from ..parameters import Parameters, preset
from . import reduced

#: parameter points of the simulations of Fig 3.2 (marked on Fig 3.7)
FIG3_2_GRID = dict(D=(0.05, 0.2, 0.5, 1.0, 2.0, 4.0), chi_gs=(0.5, 1.0, 2.0, 3.0, 4.0))
#: simulation outcomes of Fig 3.2, if another module has produced them
FIG3_2_JSON = os.path.join(os.path.dirname(__file__), "..", "..", "figures", "fig3_2.json")

FIG3_6 = dict(phi_s_bar=0.5, phi_g_bar=0.3, phi_l_b=1e-4, D=(1.0, 0.3, 0.05))
FIG3_7 = dict(phi_s_bar=0.52, phi_g_bar=0.288, phi_l_b=0.01)
FIG4_5_DELTAS = (0.12, 0.24, 0.28)
#: phi_l^b for §4.2; no value is given there, we keep that of Fig 3.7
FIG4_PHI_L_B = 0.01
DELTA_G0 = 0.18

COLOURS = {"cavity": "tab:green", "pore-bubble": "goldenrod", "solid-rich": "tab:gray",
           "homogeneous": "tab:blue"}


def _params(name, **changes):
    p, _ = preset(name)
    return p.replace(**changes)


def _fig4_params():
    """Fig 4.4: D = 0.5, chi_gs = 3, the rest as Fig 4.2."""
    return _params("fig4_2", D=0.5, chi_gs=3.0)


def _save(fig, png):
    import matplotlib.pyplot as plt
    fig.tight_layout()
    fig.savefig(png, dpi=150)
    plt.close(fig)


# -- Fig 2.2 ---------------------------------------------------------------------
def _ternary_xy(phi_g, phi_l):
    """Corners: solid (0, 0), liquid (1, 0), gas (1/2, sqrt(3)/2)."""
    return phi_l + 0.5 * phi_g, np.sqrt(3.0) / 2.0 * phi_g


def _data_2_2(quick):
    p = Parameters().replace(chi_gs=5.0, chi_gl=7.0, chi_gsl=6.0)
    n = 80 if quick else 240
    a = np.linspace(0.0, 1.0, n + 1)
    G, L = np.meshgrid(a, a, indexing="ij")
    keep = G + L <= 1.0 + 1e-12
    g, l = G[keep], np.minimum(L[keep], 1.0 - G[keep])
    F = physics.mixing_energy(g, g + l, p)
    mins = reduced.mixing_minima(p)
    arrays = dict(phi_g=g, phi_l=l, F=F,
                  min_phi_g=np.array([m.phi_g for m in mins]), min_phi_l=np.array([m.phi_l for m in mins]),
                  min_F=np.array([m.F for m in mins]), min_edge=np.array([m.edge for m in mins]))
    meta = dict(parameters=dict(chi_gs=5.0, chi_gl=7.0, chi_gsl=6.0), settings=dict(grid=n),
                notes=("Mixing energy (2.20) per unit current volume, psi_mix/(E_mix J). The caption's "
                       "'minimum at phi_g = 1' is on the edge phi_s = 0 at phi_g = 1 - O(exp(-chi_gl)) "
                       "(a constrained minimum: there is no solid entropy); the minimum 'along phi_g = 0' is "
                       "an interior point at phi_l ~ 1/e, phi_g ~ exp(-8), both found numerically "
                       "(reduced.mixing_minima)."))
    return arrays, meta


def _plot_2_2(arrays, meta, png):
    import matplotlib.pyplot as plt
    import matplotlib.tri as mtri
    x, y = _ternary_xy(arrays["phi_g"], arrays["phi_l"])
    fig, ax = plt.subplots(figsize=(6, 5.2))
    tri = mtri.Triangulation(x, y)
    cs = ax.tricontourf(tri, arrays["F"], levels=30, cmap="viridis")
    ax.tricontour(tri, arrays["F"], levels=15, colors="k", linewidths=0.3)
    fig.colorbar(cs, ax=ax, label=r"$\psi_{mix}/\mathcal{E}_{mix}J$ (2.20)")
    mx, my = _ternary_xy(arrays["min_phi_g"], arrays["min_phi_l"])
    ax.plot(mx, my, "r*", ms=14, mec="w", label="local minima")
    ax.plot([0, 1, 0.5, 0], [0, 0, np.sqrt(3) / 2, 0], "k-", lw=1)
    for (cx, cy), t, ha in (((0, 0), r"$\phi_s=1$", "center"), ((1, 0), r"$\phi_l=1$", "center"),
                            ((0.5, np.sqrt(3) / 2), r"$\phi_g=1$", "center")):
        ax.annotate(t, (cx, cy), xytext=(0, 10 if cy > 0 else -16), textcoords="offset points", ha=ha)
    pr = meta["parameters"]
    ax.set(title=rf"$\chi_{{gs}}$={pr['chi_gs']:g}, $\chi_{{gl}}$={pr['chi_gl']:g}, "
                 rf"$\chi_{{gsl}}$={pr['chi_gsl']:g}", aspect="equal", xlim=(-0.1, 1.1), ylim=(-0.1, 1.0))
    ax.title.set_y(1.04)
    ax.axis("off")
    ax.legend(loc="upper right", fontsize=8)
    _save(fig, png)
    return {"minima": [dict(phi_g=float(g), phi_l=float(l), F=float(f), edge=bool(e))
                       for g, l, f, e in zip(arrays["min_phi_g"], arrays["min_phi_l"],
                                             arrays["min_F"], arrays["min_edge"])],
            "F_range": [float(arrays["F"].min()), float(arrays["F"].max())]}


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
    _save(fig, png)
    return {"D": D.tolist(), "R_eq": arrays["R_eq"].tolist(), "R_mixing_min": arrays["R_mixing_min"].tolist(),
            "phi_g_bar": meta["settings"]["phi_g_bar"]}


# -- Fig 3.7 ---------------------------------------------------------------------
def _fig3_7_params():
    return _params("fig3_2")


def _load_fig3_2_points():
    try:
        with open(FIG3_2_JSON) as fh:
            pts = json.load(fh).get("points")
        if isinstance(pts, list) and all({"D", "chi_gs", "state"} <= set(q) for q in pts):
            return [dict(D=float(q["D"]), chi_gs=float(q["chi_gs"]), state=str(q["state"])) for q in pts]
    except (OSError, ValueError, AttributeError, TypeError):
        pass
    return None


def _data_3_7(quick):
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
    sim = None if quick else _load_fig3_2_points()  # the quick figure never depends on saved runs
    meta = dict(parameters=p.as_dict(), settings=dict(FIG3_7, grid=[n_s, n_g]),
                simulation_points=sim,
                notes=("Global minimum of F_T on an (s = R/R_max, phi_g^b) grid for each (D, chi_gs); the "
                       "purple line is F_T(cavity) = F_T(pore-bubble), the lowest grid values of the two "
                       "classes. Grey: a gas-poor 'solid-rich' bubble (phi_g^b < phi_g_bar) is lowest: the "
                       "printed (3.11) gives the bubble no elastic energy even when compressed, so a "
                       "compacted gas-poor region relaxes the rest; not a state of §3.3. Fig 3.2 markers: "
                       + ("open = cavity in the simulation, filled = none (figures/fig3_2.json)."
                          if sim else "figures/fig3_2.json absent, plain markers.")))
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
    fig, ax = plt.subplots(figsize=(6.5, 4.8))
    ax.pcolormesh(D, chi, state, cmap=cmap, vmin=-0.5, vmax=len(names) - 0.5, shading="nearest", alpha=0.35)
    diff = np.where(np.isfinite(arrays["diff"]), arrays["diff"], np.nan)
    ax.contour(D, chi, diff, levels=[0.0], colors="purple", linewidths=2)
    sim = meta.get("simulation_points")
    if sim:
        for q in sim:
            filled = q["state"] != "cavities"  # diagnostics state of the Fig 3.2 run
            ax.plot(q["D"], q["chi_gs"], "o", ms=7, mec="k", mfc="k" if filled else "none")
    else:
        ax.plot(arrays["points_D"], arrays["points_chi_gs"], "kx", ms=7, label="Fig 3.2 runs")
    for n in names:
        if (state == reduced.STATE_CODES[n]).any():
            ax.plot([], [], "s", color=COLOURS[n], alpha=0.5, label=n)
    ax.plot([], [], color="purple", label="cavity = pore-bubble")
    ax.set(xscale="log", xlabel=r"$\mathcal{D}$", ylabel=r"$\chi_{gs}$",
           title=rf"$\bar\phi_s$={meta['settings']['phi_s_bar']}, $\bar\phi_g$={meta['settings']['phi_g_bar']},"
                 rf" $\phi_l^b$={meta['settings']['phi_l_b']}")
    ax.legend(fontsize=7, loc="lower left")
    _save(fig, png)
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
    _save(fig, png)
    return {"D": D.tolist(), "R_eq": arrays["R_eq"].tolist(),
            "state": [names[int(k)] for k in arrays["state"]], "crossover_D": arrays["crossover"].tolist()}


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
        top.plot(arrays[f"min_phi_g_b_{k}"], arrays[f"min_F_{k}"], "ko")
        finite = F[np.isfinite(F)]
        lo, hi = np.min(arrays[f"min_F_{k}"]), np.percentile(finite, 60)
        top.set_ylim(lo - 0.1 * (hi - lo), hi)
        top.set_yticklabels([])
        top.set_title(rf"$\delta$ = {d:g}: $\bar\phi_s$={sb:.3f}, $\bar\phi_g$={gb:.3f}", fontsize=9)
        bot.plot(g, R, color="hotpink", lw=2)
        bot.plot(g, np.minimum(gb / g, 1.0), "k--", lw=1)
        bot.plot(arrays[f"min_phi_g_b_{k}"], arrays[f"min_R_{k}"], "ko")
        bot.set(xlabel=r"$\phi_g^b$", ylim=(0, 1))
        summary[f"{d:g}"] = [dict(state=names[int(c)], phi_g_b=float(x), R=float(r), F_T=float(f))
                             for c, x, r, f in zip(arrays[f"min_state_{k}"], arrays[f"min_phi_g_b_{k}"],
                                                   arrays[f"min_R_{k}"], arrays[f"min_F_{k}"])]
    axes[0, 0].set_ylabel(r"min$_\mathcal{R}\ \mathfrak{F}_T$")
    axes[1, 0].set_ylabel(r"$\mathcal{R}$")
    _save(fig, png)
    return {"minima": summary}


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
    _save(fig, png)
    cav = np.isfinite(arrays["cavity_phi_g_b"])
    names = list(codes)
    return {"pore_bubble_onset": onset, "exchange_delta": arrays["exchange"].tolist(),
            "cavity_exists_all": bool(cav.all()),
            "global": [names[int(k)] for k in arrays["global"]], "delta": d.tolist(),
            "pore_bubble_phi_g_b": [None if not np.isfinite(v) else float(v)
                                    for v in arrays["pore_bubble_phi_g_b"]]}


FIGURES = {
    "fig2_2": AnalyticFigure("fig2_2", 2, "Ternary plot of the mixing energy (2.20)", _data_2_2, _plot_2_2),
    "fig3_6": AnalyticFigure("fig3_6", 3, "Reduced model: energies against cavity size", _data_3_6, _plot_3_6),
    "fig3_7": AnalyticFigure("fig3_7", 3, "Reduced model: equilibrium regime diagram", _data_3_7, _plot_3_7),
    "fig3_8": AnalyticFigure("fig3_8", 3, "Reduced model: equilibrium bubble size against D", _data_3_8,
                             _plot_3_8),
    "fig4_5": AnalyticFigure("fig4_5", 4, "Reduced model: energy landscape under compression", _data_4_5,
                             _plot_4_5),
    "fig4_6": AnalyticFigure("fig4_6", 4, "Reduced model: bifurcation diagram of cavity collapse", _data_4_6,
                             _plot_4_6),
}

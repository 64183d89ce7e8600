"""Chapter 2 figures: the ternary mixing energy (Fig 2.2, analytic) and the two-phase
scenes (Figs 2.4-2.6: gas-liquid separation, through-flow compression against Appendix B,
imbibition into a rigid medium)."""
from __future__ import annotations

import numpy as np

from .. import physics
from ..analysis import reduced
from ..analysis.diagnostics import front_position
from ..analysis.sharp_interface import rms_against_sharp
from ..parameters import Parameters
from ..sweep import Case
from .pipeline import AnalyticFigure, Figure, register
from .style import save, shades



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
    save(fig, png)
    return {"minima": [dict(phi_g=float(g), phi_l=float(l), F=float(f), edge=bool(e))
                       for g, l, f, e in zip(arrays["min_phi_g"], arrays["min_phi_l"],
                                             arrays["min_F"], arrays["min_edge"])],
            "F_range": [float(arrays["F"].min()), float(arrays["F"].max())]}


# -- Fig 2.4 --------------------------------------------------------------------
def _cases_2_4(quick):
    return [Case("gas-liquid", "gas-liquid", {}, cells=200 if quick else 500,
                 t_end=0.01 if quick else None)]


def _plot_2_4(results, png):
    import matplotlib.pyplot as plt
    r = results["gas-liquid"]
    p = Parameters(**r.meta["parameters"])
    lo, hi = physics.gas_liquid_binodal(p)
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for t, phi, c in zip(r.t, r["phi_g"], shades(len(r.t), "Reds")):
        ax.plot(r.x, phi, color=c, lw=1, label=f"t = {t:g}")
    for b in (lo, hi):
        ax.axhline(b, color="k", ls=":", lw=0.8)
    ax.set(xlabel="x", ylabel=r"$\phi_g$", ylim=(0, 1), xlim=(0, 1),
           title=rf"gas-liquid separation, $M_r$={p.Mr:g}, $\chi_{{gl}}$={p.chi_gl:g}, $\Gamma$={p.Gamma:g}")
    ax.legend(fontsize=7, ncol=4, loc="upper center", bbox_to_anchor=(0.5, -0.2))
    save(fig, png)
    final = r["phi_g"][-1]
    return {"binodal": [lo, hi], "final_min": float(final.min()), "final_max": float(final.max()),
            "times": r.t.tolist()}


# -- Fig 2.5 --------------------------------------------------------------------
FIG2_5_GAMMAS = (1e-6, 1e-5, 1e-4, 1e-3)
FIG2_5_QUICK_GAMMAS = (1e-3, 3e-4)


def fig2_5_case(Gamma2, quick=False):
    """Resolution: >= 4 cells per sqrt(Gamma2) on [0, 0.3] (cavity + interface)."""
    if quick:
        return Case(f"Gamma2={Gamma2:g}", "liquid-solid", {"Gamma2": Gamma2}, cells=200, t_end=10.0)
    dx = min(2e-3, np.sqrt(Gamma2) / 4)
    settings = {"Gamma2": Gamma2}
    if dx < 2e-3:
        settings["refine_dx"] = float(dx)
    return Case(f"Gamma2={Gamma2:g}", "liquid-solid", settings, cells=350)


def _cases_2_5(quick):
    return [fig2_5_case(g, quick) for g in (FIG2_5_QUICK_GAMMAS if quick else FIG2_5_GAMMAS)]


def _plot_2_5(results, png):
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.5, 4))
    names = sorted(results, key=lambda n: -results[n].meta["parameters"]["Gamma2"])
    gammas, errs = [], []
    sharp = None
    for name, c in zip(names, shades(len(names), "viridis_r")):
        r = results[name]
        e, sharp = rms_against_sharp(r)
        G = r.meta["parameters"]["Gamma2"]
        gammas.append(G)
        errs.append(e)
        ax.plot(r.x, r["phi"][-1], color=c, lw=1.2, label=rf"$\Gamma_2$ = {G:g}")
    xs = np.linspace(0, 1, 801)
    ax.plot(xs, sharp.porosity(xs), color="tab:orange", ls="--", lw=1.5, label="sharp interface (App. B)")
    ax.set(xlabel="x", ylabel=r"$\phi$", xlim=(0, 1), ylim=(0.2, 1.02))
    ax.legend(fontsize=8, loc="upper right")
    inset = ax.inset_axes([0.42, 0.5, 0.25, 0.3])
    inset.loglog(gammas, errs, "ko-", ms=3)
    inset.set_xlabel(r"$\Gamma_2$", fontsize=8)
    inset.set_ylabel(r"$\bar e_{rms}$", fontsize=8)
    inset.tick_params(labelsize=7)
    save(fig, png)
    order = np.argsort(gammas)
    return {"Gamma2": [gammas[i] for i in order], "rms": [errs[i] for i in order],
            "delta_sharp": sharp.delta, "phi_right_sharp": sharp.phi_right}


# -- Fig 2.6 --------------------------------------------------------------------
def _cases_2_6(quick):
    return [Case("rigid-imbibition", "rigid-imbibition", {}, cells=200 if quick else 500,
                 t_end=0.35 if quick else None)]


def _plot_2_6(results, png):
    import matplotlib.pyplot as plt
    r = results["rigid-imbibition"]
    fig, ax = plt.subplots(figsize=(6.5, 3.5))
    fronts = []
    for t, S, c in zip(r.t, r["S_g"], shades(len(r.t), "Blues")):
        fronts.append(front_position(r.x, S))
        if t > 0:
            ax.plot(r.x, 1 - S, color=c, lw=1.2, label=f"t = {t:g}")
    ax.set(xlabel="x", ylabel=r"$S_l$", xlim=(0, 1), ylim=(0, 1.05), title="imbibition into a rigid medium")
    ax.legend(fontsize=8, loc="upper right")
    save(fig, png)
    return {"times": r.t.tolist(), "front": fronts}


register(
    AnalyticFigure("fig2_2", 2, "Ternary plot of the mixing energy (2.20)", _data_2_2, _plot_2_2),
    Figure("fig2_4", 2, "Gas-liquid phase separation (2.46)-(2.47)", _cases_2_4, _plot_2_4),
    Figure("fig2_5", 2, "Steady through-flow compression against Appendix B", _cases_2_5, _plot_2_5),
    Figure("fig2_6", 2, "Liquid injection into a rigid porous medium", _cases_2_6, _plot_2_6),
)

"""Figures of the linear stability analysis (§3.2): Fig 3.3 (spinodals in the D-S0 plane)
and the LSA curve of Fig 3.4 (Delta_g = pi/k* against D), from :mod:`.stability`."""
from __future__ import annotations


import numpy as np

# Defined before importing ``..figures``: that module registers this one on import, so
# importing this module first would otherwise see a partially initialised module.
FIGURES = {}

from .. import figures as _figures  # noqa: E402
from ..figures import AnalyticFigure  # noqa: E402
from ..parameters import preset  # noqa: E402
from . import stability  # noqa: E402

FIG3_3_CHI_GS = (2.0, 2.5, 3.0, 3.5, 4.0)
FIG3_3_D_RANGE = (0.1, 10.0)
FIG3_3_SAMPLE_D = (1.5, 2.0, 5.0)
FIG3_4_D_RANGE = (0.5, 5.0)
FIG3_4_SAMPLE_D = (1.5, 2.0, 3.0, 5.0)
BASE_NOTE = ("Base state of §3.2: phi0' = phi0 - |phi*|, phi_g0 = S0 phi0 (so S0 < phi0'/phi0 = 0.96), "
             "exact H (elastic part d sigma'_0/d phi, corrected chi_gsl term), N of (C.4) with the sign "
             "of (3.4) corrected; see stability_errata.md. ")


def _num(x):
    x = float(x)
    return x if np.isfinite(x) else None


# -- Fig 3.3 ---------------------------------------------------------------------------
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
    from .toy_figures import _shades
    D, S, chis = arrays["D"], arrays["S0_spinodal"], arrays["chi_gs"]
    s_max = float(arrays["S0_max"])
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    colours = _shades(len(chis), "viridis")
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
    fig.tight_layout()
    fig.savefig(png, dpi=150)
    plt.close(fig)
    return {"chi_gs": chis.tolist(), "D_min": [_num(x) for x in arrays["D_min"]],
            "S0_at_D_min": [_num(x) for x in arrays["S0_at_D_min"]],
            "sample_D": arrays["sample_D"].tolist(),
            "S0_lower_at_sample_D": [[_num(x) for x in row[:, 0]] for row in arrays["sample_S0"]],
            "S0_upper_at_sample_D": [[_num(x) for x in row[:, 1]] for row in arrays["sample_S0"]],
            "S0_max": s_max, "fig3_1_unstable": bool(arrays["fig3_1_unstable"])}


# -- Fig 3.4 (LSA curve) ---------------------------------------------------------------
def _data_3_4(quick):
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


def _plot_3_4(arrays, meta, png):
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
    fig.tight_layout()
    fig.savefig(png, dpi=150)
    plt.close(fig)
    return {"D_c": D_c, "sample_D": arrays["sample_D"].tolist(),
            "delta_g": [_num(x) for x in arrays["sample_delta_g"]],
            "k_star": [_num(x) for x in arrays["sample_k_star"]],
            "s_star": [_num(x) for x in arrays["sample_s_star"]],
            "stable_points": int(np.sum(~ok)), "points": int(D.size)}


FIGURES.update({
    "fig3_3": AnalyticFigure("fig3_3", 3, "Spinodal curves of the linear stability analysis (3.8) in the "
                             "D-S0 plane for several chi_gs (other parameters as Fig 3.1)",
                             _data_3_3, _plot_3_3),
    "fig3_4_lsa": AnalyticFigure("fig3_4_lsa", 3, "Characteristic cavity size Delta_g = pi/k* from the "
                                 "linear stability analysis against D, with the critical D (Fig 3.4, LSA)",
                                 _data_3_4, _plot_3_4),
})
_figures.FIGURES.update(FIGURES)   # when this module was imported before cavities.figures

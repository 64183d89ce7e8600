"""The numbers a parameter study reports for one run of each scene (``cavities study``): a flat
dict of scalars per :class:`~cavities.results.Result`, from the same analysis functions the
figures use, and the scene's main number (drawn in ``study.png``).

formation: the state at the end (cavities, pore-bubbles, mixed, uniform), the cavity count,
their mean size, the solid fraction of the packing between them and the free energy (Figs 3.1-3.4,
:func:`cavities.analysis.diagnostics.diagnose_final`); collapse: the plateau stress, the invaded
saturation and the cavity sizes of Chapter 4 (:func:`~cavities.analysis.collapse_summary.case_numbers`);
gas-liquid: the gas domains' count and mean size (Fig 2.4; in 2D the domain size 2A/P of
:func:`~cavities.analysis.coarsening.domain_sizes`); liquid-solid: the packing's edge, its porosity
at the outlet and, in 1D, the RMS distance from the sharp-interface solution (Fig 2.5);
rigid-imbibition and rigid-flow: the front position (Fig 2.6); injection: the breakthrough time.
"""
from __future__ import annotations

import math

import numpy as np

from ..parameters import Parameters


def _finite(value):
    try:
        value = float(value)
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


def _formation(r):
    from .diagnostics import diagnose_final
    d = diagnose_final(r)
    return {"state": d.state, "count": len(d.regions),
            "mean_size": _finite(np.mean(d.sizes)) if d.sizes else None,
            "packing_phi_s": _finite(d.packing_phi_s), "energy": _finite(d.energies.get("total"))}


def _collapse(r):
    from .collapse_summary import case_numbers
    n = case_numbers(r)
    return {k: n[k] for k in ("sigma_plat", "S_g_plat", "delta_1", "delta_2", "delta_breakthrough",
                              "sigma_plat_coexistence")}


def _gas_liquid(r):
    if r.meta["domain"].get("dim", 1) == 2:
        from .coarsening import domain_sizes
        _, size = domain_sizes(r)
        return {"domain_size": _finite(size[-1])}
    from .diagnostics import true_runs
    runs = true_runs(r["phi_g"][-1] > 0.5, periodic=True)
    length = r.meta["domain"]["length"]
    return {"domains": len(runs), "domain_size": length / len(runs) if runs else None}


def _liquid_solid(r):
    phi = r["phi"][-1]
    params = Parameters(**r.meta["parameters"])
    out = {}
    if r.meta["domain"].get("dim", 1) == 1:
        x = r.x
        out["phi_outlet"] = float(phi[-1])
        edge = np.flatnonzero(phi < 0.5 * (1.0 + params.phi0))
        out["edge"] = float(x[edge[0]]) if edge.size else None
        if r.meta["options"].get("mixing") == 0 and params.Q0 > 0 and r.meta["status"] in ("steady", "complete"):
            from .sharp_interface import rms_against_sharp
            try:
                out["rms_vs_sharp"] = rms_against_sharp(r)[0]
            except ValueError:  # no sharp steady state at this rate
                out["rms_vs_sharp"] = None
    else:
        x = r.x[:, 0]
        right = x >= x.max() - 1e-12
        out["phi_outlet"] = float(np.mean(phi[right]))
        out["volume_mismatch"] = _finite(r.meta.get("totals", {}).get("volume_mismatch"))
    return out


def _soft_injection(r):
    """The annulus's largest radial displacement, the porosity of its inner ring (the cavity's
    when the damage opens one) and of its outer ring, and the largest damage."""
    x = r.x
    rad = np.hypot(x[:, 0], x[:, 1])
    u = (r["u_x"][-1] * x[:, 0] + r["u_y"][-1] * x[:, 1]) / rad
    phi = r["phi"][-1]
    inner, outer = rad <= rad.min() + 1e-9, rad >= rad.max() - 1e-9
    return {"u_max": float(np.max(u)), "phi_inner": float(np.mean(phi[inner])), "phi_outer": float(np.mean(phi[outer])),
            "d_max": float(np.max(r["d"][-1])),
            "volume_mismatch": _finite(r.meta.get("totals", {}).get("volume_mismatch"))}


def _front(r):
    from .diagnostics import front_position
    if r.meta["domain"].get("dim", 1) != 1:
        return {}
    return {"front": front_position(r.x, r["S_g"][-1])}


def _injection(r):
    info = r.meta.get("stop_info") or {}
    return {"breakthrough_time": _finite(info.get("breakthrough_time"))}


#: scene -> (report(result) -> {name: scalar}, the main number's name, the name of a label drawn
#: beside it in study.png's map or None)
REPORTS = {
    "formation": (_formation, "count", "state"),
    "collapse": (_collapse, "sigma_plat", None),
    "gas-liquid": (_gas_liquid, "domain_size", None),
    "liquid-solid": (_liquid_solid, "phi_outlet", None),
    "soft-injection": (_soft_injection, "u_max", None),
    "rigid-imbibition": (_front, "front", None),
    "rigid-flow": (_front, "front", None),
    "injection": (_injection, "breakthrough_time", None),
}


def main_number(scene):
    """The name of the number ``study.png`` draws for ``scene``."""
    return REPORTS[scene][1]


def main_label(scene):
    """The name of the label ``study.png`` writes beside the main number (or None)."""
    return REPORTS[scene][2]


def report(result):
    """The scene's numbers for one run (``{}`` for a failed run without snapshots; a report that
    cannot be computed from a run's fields gives ``report_error`` instead of stopping the study)."""
    scene = result.meta["scene"]
    if scene not in REPORTS or not len(result.t):
        return {}
    try:
        return REPORTS[scene][0](result)
    except Exception as err:  # noqa: BLE001 - one odd run must not lose the others' table
        return {"report_error": f"{type(err).__name__}: {err}"}

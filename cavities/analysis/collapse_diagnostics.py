"""Diagnostics of a ``collapse`` run (thesis §4.1.2, Figs 4.2-4.4): per snapshot the cavity
size, the invaded region, its gas saturation and the confining stress; over the run the
piston positions delta_1 (first pore invasion) and delta_2 (collapse complete) and the
plateau stress sigma_plat.

Fields are on the mapped mesh x* in [0, 1]; a snapshot's physical positions are
x = delta + (1 - delta) x* with the piston position ``delta`` recorded in the snapshot's
totals (``result.meta["totals"][i]["delta"]``).  Definitions and thresholds:

* **cavity** (solid-free gas): the run of cells at the right wall where the solid fraction
  phi_s = 1 - phi is below ``solid_free`` (0.5) times the relaxed 1 - phi_0 (the midpoint
  of the packing-cavity jump of phi_s); Delta_g is the physical distance from the
  interpolated crossing of that level to the wall, 0 when the last cell holds solid.
  ``cavity_total`` adds every solid-free run, wherever it is (on retraction a cavity can
  re-form inside the packing, away from the wall).
* **gas-rich region**: the run of cells at the right wall with gas saturation
  S_g = phi_g/phi above ``gas_rich`` (0.5); the **invaded region** is its part that holds
  solid, of size B = (gas-rich size) - Delta_g, and S_g bar is the mean S_g over it
  (physical length weighted; NaN while B is below one cell); S_g core is the mean over its
  cells more than 3 sqrt(Gamma) from both ends (the diffuse edges left out).
* **confining stress** sigma bar = -sigma'_xx at the piston (the first cell: the order
  parameters have zero gradient there), compression positive, so that it rises as the
  piston advances (Fig 4.3; the toy model's sigma_bar = -sigma^u, §4.3.1).
* **invasion detected** (``delta_invaded``): the first snapshot where B exceeds
  ``invaded_min`` (default 4 sqrt(Gamma), a few interface widths: before invasion B stays
  below ~2 sqrt(Gamma), the offset of the two crossings across the diffuse cavity edge).
* **delta_2**: the first snapshot after that with no cavity left (Delta_g = 0); the cavity
  vanishes at a small nonzero size (§4.1.2), so delta_2 is known to one snapshot spacing.
* **sigma_plat**: the mean of sigma bar over the snapshots with delta in
  [delta_inv + f (delta_2 - delta_inv), delta_2 - f (delta_2 - delta_inv)], f = ``trim`` (0.1),
  which leaves out the rounded onset and the drop when the cavity vanishes; its standard
  deviation there is ``sigma_plat_spread``.  Without a collapse the plateau runs to the
  last advancing snapshot.  The spread has two parts: ``sigma_plat_trend``, the change of
  the least-squares line through the plateau from its first to its last snapshot (the
  plateau is flat if it is small), and ``sigma_plat_ripple``, the standard deviation about
  that line: a mesh ripple, periodic in delta with about one cell's advance, as the
  invasion front crosses the cells (2.3e-4 sigma_plat peak to peak at 500 cells, five
  times smaller at 1000; docs/collapse.md).
* **delta_breakthrough**: the first advancing snapshot where the gas saturation in the cell
  at the piston exceeds ``gas_rich``: the gas has crossed the packing and leaves through the
  permeable piston (4.5a); the packing there relaxes and sigma bar drops (the Fig 4.3 runs at
  delta ~ 0.3995, as all liquid is expelled near phi_0 (1 - Delta_g0) = 0.41).  NaN if never.
* **delta_1** (first pore invasion): where the pre-invasion stress line meets the plateau,
  sigma bar = a + b delta fitted on delta in [delta_inv/4, 3 delta_inv/4] (past the start-up
  adjustment, before the rounding of the kink); the kink of Fig 4.3, independent of the
  snapshot spacing.  ``delta_invaded`` if the fit is not possible.

:func:`diagnose_region` reuses the run/crossing logic of :mod:`cavities.analysis.diagnostics`.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Dict, List, Optional

import numpy as np

from .. import physics
from ..parameters import Parameters, from_mapping
from .diagnostics import crossing_between, true_runs


@dataclass
class CollapseState:
    """One snapshot (physical lengths)."""

    t: float
    delta: float
    cavity_size: float      # Delta_g
    gas_rich_size: float    # cavity + invaded region
    invaded_size: float     # B
    S_g_invaded: float      # S_g bar over the invaded region
    sigma_bar: float        # -sigma'_xx at the piston
    gas: float              # physical totals
    solid: float
    S_g_core: float = math.nan   # S_g over the invaded region without its diffuse edges
    cavity_total: float = math.nan   # solid-free length anywhere (a cavity may re-form inside)


@dataclass
class CollapseDiagnostics:
    states: List[CollapseState] = field(default_factory=list)
    delta_1: float = math.nan
    delta_invaded: float = math.nan
    delta_2: float = math.nan
    sigma_plat: float = math.nan
    sigma_plat_spread: float = math.nan
    sigma_plat_trend: float = math.nan
    sigma_plat_ripple: float = math.nan
    delta_breakthrough: float = math.nan
    thresholds: Dict[str, float] = field(default_factory=dict)

    def column(self, name):
        return np.array([getattr(s, name) for s in self.states])

    def as_dict(self):
        out = asdict(self)
        out.pop("states")
        out.update({k: self.column(k).tolist() for k in CollapseState.__dataclass_fields__})
        return out


def _wall_run(mask):
    """(start, n) of the run of True cells that ends at the last cell, or None."""
    n = len(mask)
    runs = [(a, b) for a, b in true_runs(mask, periodic=False) if b == n]
    return runs[0] if runs else None


def _size_at_wall(x, f, level, above, x_left):
    """(length, first cell) of the run of cells at the wall x = 1 where f is above
    (``above``) or below ``level``, measured from the interpolated crossing (from the
    piston ``x_left`` if the run fills the domain); (0, n) if there is no such run."""
    run = _wall_run(f > level if above else f < level)
    if run is None:
        return 0.0, len(x)
    a, _ = run
    if a == 0:
        return float(1.0 - x_left), 0
    return float(1.0 - crossing_between(x, f, a - 1, a, level, math.inf)), a


def solid_free_length(x, phi_s, level, x_left):
    """Total physical length where phi_s < ``level``, every run measured between its
    interpolated crossings (from the piston ``x_left`` or to the wall x = 1 at the ends)."""
    total, n = 0.0, len(x)
    for a, b in true_runs(phi_s < level, periodic=False):
        left = x_left if a == 0 else crossing_between(x, phi_s, a - 1, a, level, math.inf)
        right = 1.0 if b == n else crossing_between(x, phi_s, b - 1, b, level, math.inf)
        total += right - left
    return float(total)


def diagnose_region(x_star, fields, delta, p, solid_free=0.5, gas_rich=0.5, edge=None):
    """(Delta_g, gas-rich size, B, S_g bar, sigma bar, S_g core, solid-free length anywhere) of
    one snapshot on the mapped mesh.  S_g core is the mean S_g over the invaded cells farther
    than ``edge`` (default 3 sqrt(Gamma), where the profiles have settled to 1e-3) from both of
    its ends: the uniform state that the plateau coexistence predicts
    (:mod:`cavities.analysis.coexistence`)."""
    if edge is None:
        edge = 3.0 * math.sqrt(max(p.Gamma, 0.0))
    phi_g, phi = (np.asarray(fields[k], float) for k in ("phi_g", "phi"))
    sigma = fields.get("sigma")
    if sigma is None:
        sigma = physics.effective_stress(phi, np.asarray(fields["d"], float), p)
    L = 1.0 - delta
    x = delta + L * np.asarray(x_star, float)
    phi_s, S = 1.0 - phi, phi_g / phi
    level = solid_free * (1.0 - p.phi0)
    cavity, a_cav = _size_at_wall(x, phi_s, level, False, delta)
    rich, a_rich = _size_at_wall(x, S, gas_rich, True, delta)
    invaded = max(rich - cavity, 0.0)
    S_bar = S_core = math.nan
    if a_rich < a_cav:
        cells = slice(a_rich, a_cav)
        S_bar = float(np.mean(S[cells]))
        core = (x > 1.0 - rich + edge) & (x < 1.0 - cavity - edge)
        if core.any():
            S_core = float(np.mean(S[core]))
    anywhere = solid_free_length(x, phi_s, level, delta)
    return cavity, rich, invaded, S_bar, float(-np.asarray(sigma)[0]), S_core, anywhere


def piston_positions(result):
    """delta of each snapshot: from the snapshot totals, else from the schedule in the meta."""
    totals = result.meta.get("totals") or []
    if len(totals) == len(result.t) and all("delta" in t for t in totals):
        return np.array([t["delta"] for t in totals])
    knots = np.array(result.meta["domain"]["schedule"]["knots"], float)
    return np.interp(result.t, knots[:, 0], knots[:, 1])


def diagnose_collapse(result, p: Optional[Parameters] = None, solid_free=0.5, gas_rich=0.5,
                      invaded_min=None, trim=0.1):
    """:class:`CollapseDiagnostics` of a collapse :class:`~cavities.results.Result`."""
    if p is None:
        p = from_mapping(result.meta["parameters"])
    if invaded_min is None:
        invaded_min = 4.0 * math.sqrt(max(p.Gamma, 0.0))
    deltas = piston_positions(result)
    totals = result.meta.get("totals") or [{}] * len(result.t)
    out = CollapseDiagnostics(thresholds=dict(solid_free=solid_free, gas_rich=gas_rich,
                                              invaded_min=invaded_min, trim=trim))
    for i, (t, delta) in enumerate(zip(result.t, deltas)):
        fields = {k: v[i] for k, v in result.fields.items()}
        cav, rich, inv, S_bar, sig, S_core, anywhere = diagnose_region(result.x, fields, delta, p,
                                                                        solid_free, gas_rich)
        tot = totals[i] if i < len(totals) else {}
        out.states.append(CollapseState(float(t), float(delta), cav, rich, inv, S_bar, sig,
                                        float(tot.get("gas", math.nan)), float(tot.get("solid", math.nan)),
                                        S_core, anywhere))
    B, cav, d, sig = (out.column(k) for k in ("invaded_size", "cavity_size", "delta", "sigma_bar"))
    advancing = np.concatenate([[True], np.diff(d) >= 0])
    at_piston = np.asarray(result.fields["phi_g"])[:, 0] / np.asarray(result.fields["phi"])[:, 0]
    through = np.flatnonzero((at_piston > gas_rich) & advancing)
    if through.size:
        out.delta_breakthrough = float(d[int(through[0])])
    first = np.flatnonzero((B > invaded_min) & advancing)
    if not first.size:
        return out
    i_inv = int(first[0])
    out.delta_invaded = d_inv = float(d[i_inv])
    later = (np.arange(len(d)) > i_inv) & advancing
    gone = np.flatnonzero((cav <= 0.0) & later)
    if gone.size:
        out.delta_2 = float(d[int(gone[0])])
        end = out.delta_2
    else:
        end = float(d[later].max()) if later.any() else d_inv
    lo, hi = d_inv + trim * (end - d_inv), end - trim * (end - d_inv) if gone.size else end
    plateau = (d >= lo) & (d <= hi) & advancing
    if plateau.any():
        out.sigma_plat = float(np.mean(sig[plateau]))
        out.sigma_plat_spread = float(np.std(sig[plateau]))
    if plateau.sum() >= 3 and np.ptp(d[plateau]) > 0:
        slope, icpt = np.polyfit(d[plateau], sig[plateau], 1)
        out.sigma_plat_trend = float(slope * np.ptp(d[plateau]))
        out.sigma_plat_ripple = float(np.std(sig[plateau] - (icpt + slope * d[plateau])))
    pre = advancing & (d >= 0.25 * d_inv) & (d <= 0.75 * d_inv)
    out.delta_1 = d_inv
    if pre.sum() >= 2 and math.isfinite(out.sigma_plat):
        slope, icpt = np.polyfit(d[pre], sig[pre], 1)
        if slope > 0:
            out.delta_1 = float(min(max((out.sigma_plat - icpt) / slope, 0.0), d_inv))
    return out

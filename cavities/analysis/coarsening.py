"""Coarsening of a phase-separating field on a periodic square grid (the 2D Fig 2.4,
docs/model-2d.md): the length of the interface (the level set phi = level), the domain size
2 A / P it gives (the period, for stripes), and the growth exponent of that size."""
from __future__ import annotations

import numpy as np

from .. import physics
from ..parameters import Parameters


def grid_shape(centres):
    """(ny, nx) of a square-cell grid from its cell centres (FiPy's order: x fastest)."""
    x = np.asarray(centres, float)
    nx = len(np.unique(np.round(x[:, 0], 12)))
    ny = len(x) // nx
    if nx * ny != len(x):
        raise ValueError("the cell centres are not those of a rectangular grid")
    return ny, nx


def interface_length(values, shape, spacing, level=0.5):
    """Total length of the contour ``values == level`` of a cell field on a periodic grid of
    ``shape`` (ny, nx) and cell size ``spacing``: marching squares (matplotlib's contouring)
    between cell centres, with the first row and column repeated past the last, so that
    contours crossing the periodic seam are closed and counted once."""
    import contourpy  # matplotlib's contouring library (a dependency of matplotlib >= 3.6)
    u = np.pad(np.asarray(values, float).reshape(shape), ((0, 1), (0, 1)), mode="wrap")
    lines = contourpy.contour_generator(z=u, name="serial").lines(level)
    return float(spacing * sum(np.sum(np.hypot(*np.diff(seg, axis=0).T)) for seg in lines))


def domain_sizes(result, field="phi_g", level=0.5):
    """Interface length per unit area P/A and the domain size 2A/P (inf before an interface
    exists) of every snapshot of ``field`` of a periodic 2D grid run."""
    shape = grid_shape(result.x)
    area = float(np.sum(result.geometry["volume"]))
    spacing = float(np.sqrt(result.geometry["volume"][0]))
    per_area = np.array([interface_length(v, shape, spacing, level) / area for v in result.fields[field]])
    with np.errstate(divide="ignore"):
        size = np.where(per_area > 0, 2.0 / per_area, np.inf)
    return per_area, size


def growth_exponent(t, size, t_from, t_to):
    """Least-squares slope of log(size) against log(t) over the snapshots in [t_from, t_to]."""
    t, size = np.asarray(t, float), np.asarray(size, float)
    m = (t >= t_from * (1 - 1e-9)) & (t <= t_to * (1 + 1e-9)) & np.isfinite(size)
    if m.sum() < 2:
        raise ValueError(f"fewer than two snapshots with an interface in [{t_from:g}, {t_to:g}]")
    return float(np.polyfit(np.log(t[m]), np.log(size[m]), 1)[0])


def _histogram_peak(values, lo_edge, hi_edge, bins=200):
    """Centre of the most populated of ``bins`` bins on [lo_edge, hi_edge]: a bulk phase."""
    counts, edges = np.histogram(values, bins=bins, range=(lo_edge, hi_edge))
    k = int(np.argmax(counts))
    return float(0.5 * (edges[k] + edges[k + 1]))


def spinodal_summary(result):
    """The numbers of a periodic 2D gas-liquid run (fig2d_spinodal): the interface length per
    area and domain size of every snapshot; where the spinodal stage ends (the longest
    interface) and the size's growth exponent from the next snapshot on; the binodal of (2.20)
    and the histogram peaks of the last snapshot's phi_g; the gas's share of the area; the
    mass drift; the energy law; and the bulk energy (the binodal phases in the lever rule's
    proportions, so that F minus it is the interfaces')."""
    p = Parameters(**result.meta["parameters"])
    lo, hi = physics.gas_liquid_binodal(p)
    per_area, size = domain_sizes(result)
    onset = int(np.argmax(per_area))
    t, phi = result.t, result["phi_g"]
    exponent = growth_exponent(t, size, t[onset + 1], t[-1]) if onset + 2 < len(t) else None
    final, volume = phi[-1], result.geometry["volume"]
    mass = phi @ volume
    e = result.series["energy"]
    area = float(np.sum(volume))
    x_gas = (mass[0] / area - lo) / (hi - lo)
    bulk = area * (x_gas * physics.mixing_energy(hi, 1.0, p) + (1 - x_gas) * physics.mixing_energy(lo, 1.0, p))
    return dict(times=t.tolist(), interface_per_area=per_area.tolist(),
                domain_size=[float(x) if np.isfinite(x) else None for x in size],
                coarsening_from=float(t[onset]), interface_per_area_max=float(per_area[onset]),
                growth_exponent=exponent, binodal=[lo, hi],
                final_min=float(final.min()), final_max=float(final.max()),
                peak_liquid=_histogram_peak(final, 0.0, 0.5), peak_gas=_histogram_peak(final, 0.5, 1.0),
                gas_fraction_of_area=float(np.sum(volume[final >= 0.5]) / area),
                mass_drift=float(np.max(np.abs(mass - mass[0])) / mass[0]),
                energy_never_rose=bool(np.all(np.diff(e) <= 0)), energy_start=float(e[0]), energy_end=float(e[-1]),
                energy_bulk=float(bulk))

"""Coarsening of a phase-separating field on a periodic square grid (the 2D Fig 2.4,
docs/model-2d.md): the length of the interface (the level set phi = level), the domain size
2 A / P it gives (the period, for stripes), and the growth exponent of that size."""
from __future__ import annotations

import numpy as np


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

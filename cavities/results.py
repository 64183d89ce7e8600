"""Results on disk: ``result.npz`` (arrays) + ``result.json`` (everything that made them).

``result.npz`` holds ``x`` (the cell centres: shape (N,) in 1D, (N, dim) on a 2D mesh), ``t``
(snapshot times), one array per field of shape ``(len(t), N)``, the geometry (``volume`` (N,) of
each cell; on a 2D mesh ``vertices`` (V, 2) and ``cell_vertices`` (N, k), each cell's vertex
indices, -1 padded, from which ParaView and the plots draw it; on the piston-mapped domain, where x
is the fixed mesh x*, ``delta`` (len(t),), from which :class:`Result` derives the physical
positions ``x_phys`` = delta + (1 - delta) x (len(t), N), not stored)
and the per-step series (``energy_t``, ``energy``:
the discrete free energy after every accepted step, the physical total on a mapped domain;
``energy_dissipation``, ``energy_power``: the two rates of its balance dF/dt = -dissipation
+ boundary power at the same states); ``result.json`` holds the parameters, the
scene and its options, resolution, package version, wall time, step statistics
and the run status (``complete``, ``steady`` or ``failed`` with the message).
A figure is re-plotted from these two files alone.
"""
from __future__ import annotations

import contextlib
import json
import os
from dataclasses import dataclass, field
from typing import Any, Dict

import numpy as np

from . import __version__


#: statuses of a run that ended as asked (at t_end, at steady state, when cavities formed, when
#: the injected fluid reached the outlet)
FINISHED = ("complete", "steady", "formed", "breakthrough")

#: storage precision of the snapshot fields in result.npz: "double" (float64, the default) or
#: "single" (float32: a tenth of the size once compressed, for sweeps whose figures read
#: thresholds and means; x, t and the series stay float64)
PRECISIONS = {"double": np.float64, "single": np.float32}

#: arrays of result.npz that place the cells (``Domain.geometry``) or describe the medium
#: (``Model.static_fields``: a heterogeneous chi'), not fields
GEOMETRY = ("volume", "vertices", "cell_vertices", "delta", "x_phys", "chi_prime")

#: geometry that :class:`Result` derives from the stored arrays, so never writes (files
#: written before 2026-12-18 hold x_phys; it is read back and re-derived the same)
DERIVED_GEOMETRY = ("x_phys",)

#: arrays of result.npz that are per-step series, not snapshot fields
SERIES = ("energy_t", "energy", "energy_dissipation", "energy_power")

#: the files a run writes into its folder (result.h5: the XDMF's heavy data; movie.gif: --movie)
RUN_FILES = ("result.npz", "result.json", "result.xdmf", "result.h5", "movie.gif")


def remove_run_files(out):
    """Delete the files of a run in folder ``out`` (:data:`RUN_FILES` and their half-written
    ``.tmp`` copies), leaving anything else there."""
    for name in RUN_FILES:
        for path in (os.path.join(out, name), os.path.join(out, name + ".tmp")):
            if os.path.exists(path):
                os.remove(path)


@dataclass
class Result:
    x: np.ndarray
    t: np.ndarray
    fields: Dict[str, np.ndarray]
    meta: Dict[str, Any] = field(default_factory=dict)
    #: per-step series (:data:`SERIES`), not snapshots
    series: Dict[str, np.ndarray] = field(default_factory=dict)
    #: cell volumes and positions (:data:`GEOMETRY`)
    geometry: Dict[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self):
        if "delta" in self.geometry and "x_phys" not in self.geometry:
            self.geometry["x_phys"] = physical_positions(self.x, self.geometry["delta"])

    def __getitem__(self, name):
        """A field's snapshots, or an array of the geometry (``x_phys``, ``volume``, ...)."""
        if name in self.fields:
            return self.fields[name]
        if name in self.geometry:
            return self.geometry[name]
        raise KeyError(f"{name!r} is neither a field ({', '.join(self.fields)}) nor geometry "
                       f"({', '.join(self.geometry)}) of this result")

    @property
    def final(self):
        return {k: v[-1] for k, v in self.fields.items()}

    def save(self, out, fmt="npz", precision="double", compress=True):
        """Write ``result.npz`` (compressed unless ``compress=False``, the fields at
        ``precision``: :data:`PRECISIONS`) and ``result.json`` (and ``result.xdmf`` for
        ``fmt="xdmf"``) into ``out``, each written whole and then renamed: a kill leaves the
        previous complete files, never half of one."""
        check_precision(precision)
        os.makedirs(out, exist_ok=True)
        dtype = PRECISIONS[precision]
        fields = {k: np.asarray(v).astype(dtype, copy=False) for k, v in self.fields.items()}
        stored = {k: v for k, v in self.geometry.items() if k not in DERIVED_GEOMETRY}
        arrays = dict(x=self.x, t=self.t, **fields, **self.series, **stored)
        with _replacing(os.path.join(out, "result.npz"), "wb") as fh:
            (np.savez_compressed if compress else np.savez)(fh, **arrays)
        meta = dict(self.meta, version=__version__, fields=sorted(self.fields), precision=precision)
        with _replacing(os.path.join(out, "result.json"), "w") as fh:
            json.dump(jsonable(meta), fh, indent=2, sort_keys=True)
        if fmt == "xdmf":
            write_xdmf(self, os.path.join(out, "result.xdmf"))
        return out

    @classmethod
    def load(cls, out):
        with np.load(os.path.join(out, "result.npz")) as data:
            arrays = {k: data[k] for k in data.files}
        with open(os.path.join(out, "result.json")) as fh:
            meta = json.load(fh)
        x, t = arrays.pop("x"), arrays.pop("t")
        series = {k: arrays.pop(k) for k in SERIES if k in arrays}
        geometry = {k: arrays.pop(k) for k in GEOMETRY if k in arrays}
        return cls(x=x, t=t, fields=arrays, meta=meta, series=series, geometry=geometry)


def physical_positions(x_star, delta):
    """The cells' physical positions x = delta + (1 - delta) x* on the piston-mapped mesh
    (the inverse of (4.6)): one row per piston position ``delta``."""
    delta = np.asarray(delta, float)[:, None]
    return delta + (1.0 - delta) * np.asarray(x_star, float)[None, :]


@contextlib.contextmanager
def _replacing(path, mode):
    """Open ``path + ".tmp"`` for writing and rename it to ``path`` once written whole."""
    tmp = path + ".tmp"
    with open(tmp, mode) as fh:
        yield fh
    os.replace(tmp, path)


def check_precision(precision):
    if precision not in PRECISIONS:
        from .parameters import ParameterError
        raise ParameterError(f"precision = {precision!r} is not allowed; allowed: {', '.join(PRECISIONS)}")


def finite_or_none(value):
    """``value`` as a float, or None if it is None, NaN or infinite (JSON has no NaN)."""
    return None if value is None or not np.isfinite(value) else float(value)


def jsonable(obj):
    """``obj`` with numpy arrays and scalars, tuples and dict keys made JSON-ready."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def write_xdmf(result, path):
    """A time series ParaView opens: in 1D, line cells between the cell faces; on a 2D mesh,
    its cells from ``vertices`` and ``cell_vertices`` (quads, triangles or both)."""
    import meshio

    x = np.asarray(result.x)
    if x.ndim == 1:
        dx = np.diff(x)
        faces = np.concatenate([[x[0] - dx[0] / 2], (x[:-1] + x[1:]) / 2, [x[-1] + dx[-1] / 2]])
        points = np.column_stack([faces, np.zeros_like(faces), np.zeros_like(faces)])
        cells = [("line", np.column_stack([np.arange(len(x)), np.arange(1, len(x) + 1)]))]
        order = np.arange(len(x))
    else:
        vertices, ids = result.geometry["vertices"], result.geometry["cell_vertices"]
        points = np.column_stack([vertices, np.zeros(len(vertices))]) if vertices.shape[1] == 2 else vertices
        corners = np.sum(ids >= 0, axis=1)
        cells, blocks = [], []
        for k, kind in ((3, "triangle"), (4, "quad")):
            rows = np.flatnonzero(corners == k)
            if rows.size:
                cells.append((kind, ids[rows, :k]))
                blocks.append(rows)
        if sum(len(b) for b in blocks) != len(ids):
            raise ValueError("write_xdmf: only triangles and quadrilaterals can be written")
        order = np.concatenate(blocks)  # meshio's cell blocks: cell data in the same order
    # meshio writes the heavy-data .h5 into the working directory and references it by
    # its bare name, so write from the output folder to keep the pair together
    here = os.getcwd()
    os.chdir(os.path.dirname(os.path.abspath(path)))
    try:
        with meshio.xdmf.TimeSeriesWriter(os.path.basename(path)) as writer:
            writer.write_points_cells(points, cells)
            for i, t in enumerate(result.t):
                data = {k: np.asarray(v[i]) for k, v in result.fields.items()}
                data.update(_xdmf_vectors_and_tensors(data))
                writer.write_data(float(t), cell_data={k: _split(v[order], cells) for k, v in data.items()})
    finally:
        os.chdir(here)


#: the vector and tensor fields written to XDMF (besides their components) from the components a
#: run records: the displacement of the 2D solid (z = 0) and its in-plane effective stress
#: (ParaView reads 3 components as a vector and 9 as a tensor; sigma_zz is not recorded and is
#: written as 0)
XDMF_VECTORS = {"u": ("u_x", "u_y")}
XDMF_TENSORS = {"stress": ("sigma", "sigma_xy", "sigma_yy")}


def _xdmf_vectors_and_tensors(data):
    out = {}
    for name, (x, y) in XDMF_VECTORS.items():
        if x in data and y in data:
            out[name] = np.column_stack([data[x], data[y], np.zeros_like(data[x])])
    for name, (xx, xy, yy) in XDMF_TENSORS.items():
        if xx in data and xy in data and yy in data:
            z = np.zeros_like(data[xx])
            out[name] = np.column_stack([data[xx], data[xy], z, data[xy], data[yy], z, z, z, z])
    return out


def _split(values, cells):
    """Cell data split into meshio's cell blocks."""
    ends = np.cumsum([len(c[1]) for c in cells])[:-1]
    return np.split(values, ends)

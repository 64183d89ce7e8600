"""Domains: a FiPy mesh plus what the models need to know about its boundaries.

The models write every term with FiPy operators, so the dimension is a property
of the mesh.  What a model needs beyond the mesh is:

* ``x``: cell-centre coordinates along the flow direction;
* ``flow_direction``: the unit vector of the imposed flux (``+x``);
* ``interior_faces``: mask for advective fluxes that boundaries replace;
* :meth:`Domain.boundary_weights`: per-cell weights that turn a prescribed
  normal flux through one side into a cell source (a finite-volume divergence).

Periodic and bounded domains in 1D and on 2D grids (:func:`periodic`, :func:`bounded`
choose by the cell count: N or (nx, ny)) take the same interface.  The piston-mapped domain of thesis §4.1.1
(:class:`PistonMapped1D`) extends :class:`Bounded1D` with a time-dependent map
x = delta(t) + (1 - delta(t)) x* of a fixed mesh x* in [0, 1]; a model asks any
domain for its :meth:`Domain.map_factors` each step (a fixed domain answers
L* = 1 and no mapping velocity).
"""
from __future__ import annotations

import math
import os
from typing import NamedTuple

import numpy as np
import fipy as fp

from .parameters import ParameterError, Range, check


class Domain:
    """Base class: a mesh with a flow direction along x."""

    kind = "domain"
    periodic = False

    def __init__(self, mesh, length):
        self.mesh = mesh
        self.length = float(length)

    @property
    def dim(self):
        return self.mesh.dim

    @property
    def x(self):
        """Cell-centre coordinates along x (thesis x in [0, L])."""
        return np.asarray(self.mesh.cellCenters[0])

    @property
    def ncells(self):
        return self.mesh.numberOfCells

    @property
    def centres(self):
        """Cell centres: (N,) x coordinates in 1D, (N, dim) otherwise (``result.npz``'s ``x``)."""
        c = np.asarray(self.mesh.cellCenters, float)
        return c[0].copy() if self.dim == 1 else c.T.copy()

    def output_mesh(self):
        """The mesh whose vertices and cell-vertex lists draw and export the cells."""
        return self.mesh

    def geometry(self, times):
        """The arrays of ``result.npz`` that place the cells (``times``: the snapshot times):
        ``volume`` (N,) and, on a mesh of dimension > 1, its ``vertices`` (V, dim) and
        ``cell_vertices`` (N, k: each cell's vertex indices in order, -1 padding), which
        ParaView and the plots draw the cells from."""
        out = {"volume": np.asarray(self.mesh.cellVolumes, float).copy()}
        if self.dim > 1:
            mesh = self.output_mesh()
            out["vertices"] = np.asarray(mesh.vertexCoords, float).T.copy()
            ids = mesh._orderedCellVertexIDs
            out["cell_vertices"] = np.ma.filled(np.ma.asarray(ids), -1).T.astype(np.int64)
        return out

    @property
    def interior_faces(self):
        return np.asarray(self.mesh.interiorFaces)

    def flow_velocity(self, speed):
        """Face array (dim, faces) of ``speed * e_x`` on interior faces (boundaries
        carry their fluxes as sources, see :meth:`boundary_weights`)."""
        value = np.zeros((self.dim, self.mesh.numberOfFaces))
        value[0] = speed * self.interior_faces
        return value

    def side_faces(self, side):
        faces = {"left": self.mesh.facesLeft, "right": self.mesh.facesRight}
        if side not in faces:
            raise ParameterError(f"side = {side!r} is not one of 'left', 'right'")
        return np.asarray(faces[side])

    def boundary_weights(self, side):
        """Cell array w with sum_f (n_f . e_x) A_f / V_c over the faces of ``side``.

        A flux F e_x through those faces contributes -w F to d(phi)/dt: w < 0 at
        the left (inflow for F > 0), w > 0 at the right (outflow)."""
        mesh = self.mesh
        mask = self.side_faces(side)
        cells = np.asarray(mesh.faceCellIDs[0])[mask]
        normals = np.asarray(mesh.faceNormals)[0][mask]  # outward on exterior faces
        areas = np.asarray(mesh._faceAreas)[mask]
        w = np.zeros(mesh.numberOfCells)
        np.add.at(w, cells, normals * areas)
        return w / np.asarray(mesh.cellVolumes)

    def integrate(self, values):
        """Volume integral of a cell array."""
        return float(np.sum(np.asarray(values) * np.asarray(self.mesh.cellVolumes)))

    def describe(self):
        return {"kind": self.kind, "cells": int(self.ncells), "length": self.length,
                "dim": int(self.dim)}

    #: True for a domain whose mesh coordinates are mapped onto a moving physical domain
    mapped = False

    def map_factors(self, t, dt=0.0):
        """(L*, L*_old, rate) of the step from t - dt to t: a fixed domain has L* = 1 and
        no mapping velocity (see :meth:`PistonMapped1D.map_factors`)."""
        return MapFactors(1.0, 1.0, 0.0)


class Periodic1D(Domain):
    """x in [0, L) with periodic ends (thesis §2.2.1, §3.1)."""

    kind = "periodic-1d"
    periodic = True

    def __init__(self, cells, length=1.0):
        check("cells", cells, Range(8, 10**7, integer=True))
        check("length", length, Range(0.0, np.inf, open_lo=True))
        super().__init__(fp.PeriodicGrid1D(nx=int(cells), dx=length / cells), length)


class Bounded1D(Domain):
    """x in [0, L] with flux boundaries at both ends (thesis §2.2.2, §2.2.3).

    ``refine=(x_fine, dx_fine)`` uses cells of width ``dx_fine`` on [0, x_fine]
    (where an interface is expected) and ``cells`` uniform cells on the rest."""

    kind = "bounded-1d"

    def __init__(self, cells, length=1.0, refine=None):
        check("cells", cells, Range(8, 10**7, integer=True))
        check("length", length, Range(0.0, np.inf, open_lo=True))
        self.refine = refine
        if refine is None:
            mesh = fp.Grid1D(nx=int(cells), dx=length / cells)
        else:
            x_fine, dx_fine = refine
            check("refine_x", x_fine, Range(0.0, length, open_lo=True, open_hi=True))
            check("refine_dx", dx_fine, Range(0.0, x_fine, open_lo=True))
            fine = np.linspace(0.0, x_fine, int(np.ceil(x_fine / dx_fine)) + 1)
            coarse = np.linspace(x_fine, length, int(cells) + 1)[1:]
            mesh = fp.Grid1D(dx=np.diff(np.concatenate([fine, coarse])))
        super().__init__(mesh, length)

    def describe(self):
        return dict(super().describe(), refine=self.refine)


def grid_shape(cells):
    """(nx, ny) of a 2D cell count: a pair of whole numbers, nx in [8, 10^5], ny in [1, 10^5]."""
    if isinstance(cells, (int, np.integer)) and not isinstance(cells, bool):
        cells = (int(cells), int(cells))
    if not (isinstance(cells, (tuple, list)) and len(cells) == 2):
        raise ParameterError(f"cells = {cells!r} is not allowed on a 2D grid; allowed: (nx, ny), "
                             "nx in [8, 100000], ny in [1, 100000] (command line: NXxNY)")
    check("cells (nx)", cells[0], Range(8, 10**5, integer=True))
    check("cells (ny)", cells[1], Range(1, 10**5, integer=True))
    return int(cells[0]), int(cells[1])


class Grid2DDomain(Domain):
    """A rectangle [0, L] x [0, ny L/nx] of square cells (``cells`` = (nx, ny), or one number
    for a square); flow direction x.  Subclasses name the FiPy grid (``grid``)."""

    grid = staticmethod(fp.Grid2D)  # FiPy's Grid2D is a function: not to be bound as a method

    def __init__(self, cells, length=1.0):
        nx, ny = grid_shape(cells)
        check("length", length, Range(0.0, np.inf, open_lo=True))
        self.shape = (nx, ny)
        super().__init__(self.grid(nx=nx, ny=ny, dx=length / nx, dy=length / nx), length)

    @property
    def width(self):
        return self.length * self.shape[1] / self.shape[0]

    def output_mesh(self):
        """The plain (non-periodic) grid with this one's cells in the same order: its vertices
        and cell-vertex lists draw and export the cells (a periodic grid's wrap across the domain)."""
        nx, ny = self.shape
        return fp.Grid2D(nx=nx, ny=ny, dx=self.length / nx, dy=self.length / nx)

    def describe(self):
        return dict(super().describe(), shape=list(self.shape), width=self.width)


class Periodic2D(Grid2DDomain):
    """A doubly periodic rectangle (the 2D version of :class:`Periodic1D`)."""

    kind = "periodic-2d"
    periodic = True
    grid = staticmethod(fp.PeriodicGrid2D)


class Bounded2D(Grid2DDomain):
    """A rectangle with flux boundaries on its left and right sides, closed top and bottom
    (the 2D version of :class:`Bounded1D`)."""

    kind = "bounded-2d"


class Strip2D(Grid2DDomain):
    """A strip [0, L] x [0, W] with flux boundaries on its left and right sides and periodic in
    y: the 2D version of :class:`Bounded1D` whose y-invariant states are the 1D ones.  It carries
    the staggered layout of the 2D solid (:attr:`staggered`)."""

    kind = "strip-2d"
    grid = staticmethod(fp.PeriodicGrid2DTopBottom)

    @property
    def staggered(self):
        from .mechanics.grid import StaggeredGrid
        nx, ny = self.shape
        h = self.length / nx
        return StaggeredGrid(nx, ny, h, h, periodic_x=False, periodic_y=True)

    def walls(self, params, options):
        """The liquid-solid strip's boundary: the liquid enters at x = 0 and leaves at x = L at
        the rate Q0; the permeable wall at x = L holds the packing (no slip; without it a
        periodic strip could slide rigidly along y), the inlet side lets it slide along y."""
        from .mechanics.grid import Walls
        g = self.staggered
        I, _ = g.vertex_IJ
        return Walls(held=I == g.nx, flux=np.where(g.boundary_faces & (g.face_normal_axis == 0), params.Q0, 0.0))


def annulus_shape(cells):
    """(nr, ntheta) of an annulus's cell count: nr in [2, 10^4] rings, ntheta in [8, 10^5] sectors."""
    if not (isinstance(cells, (tuple, list)) and len(cells) == 2):
        raise ParameterError(f"cells = {cells!r} is not allowed on an annulus; allowed: (nr, ntheta), nr in "
                             "[2, 10000], ntheta in [8, 100000] (command line: NRxNTHETA)")
    check("cells (nr)", cells[0], Range(2, 10**4, integer=True))
    check("cells (ntheta)", cells[1], Range(8, 10**5, integer=True))
    return int(cells[0]), int(cells[1])


class Annulus2D(Domain):
    """The annulus inner <= r <= outer about the origin, cut into ``cells`` = (nr, ntheta)
    quadrilaterals: nr rings of equal width and ntheta equal sectors (their straight edges make
    a polygonal annulus).  FiPy's mesh has the cells in the order of the staggered layout
    (:class:`cavities.mechanics.grid.MappedGrid`, ring index fastest) and is orthogonal: the line
    between two neighbouring cell centres crosses their face at a right angle, so FiPy's two-point
    fluxes are consistent on it.  The liquid enters through the inner circle and leaves through
    the outer one (:meth:`walls`)."""

    kind = "annulus-2d"

    def __init__(self, cells, inner=0.2, outer=1.0):
        cells = annulus_shape(cells)
        check("inner_radius", inner, Range(0.0, np.inf, open_lo=True))
        check("outer_radius", outer, Range(inner, np.inf, open_lo=True))
        from .mechanics.grid import MappedGrid, annulus_positions
        nr, nt = int(cells[0]), int(cells[1])
        self.shape, self.inner, self.outer = (nr, nt), float(inner), float(outer)
        self.staggered = MappedGrid(nr, nt, 1.0, 1.0, periodic_x=False, periodic_y=True,
                                    positions=annulus_positions(nr, nt, inner, outer))
        super().__init__(mesh_from_polygons(self.staggered.positions, self.staggered._corners), outer - inner)

    def geometry(self, times):
        """As :meth:`Domain.geometry`, the cells' vertices in the staggered layout's order
        (counter-clockwise quads)."""
        return {"volume": np.asarray(self.mesh.cellVolumes, float).copy(),
                "vertices": self.staggered.positions.copy(),
                "cell_vertices": self.staggered._corners.astype(np.int64)}

    @property
    def radius(self):
        """The cells' centres' distance from the centre."""
        return np.hypot(*np.asarray(self.mesh.cellCenters))

    def walls(self, params, options):
        """Liquid injected through the inner circle at ``options["rate"]`` (volume per unit time
        and depth) and drained through the outer one; no solid crosses either.  The outer wall
        holds the packing (no slip), the inner one too if ``options["inner_wall"] == "no-slip"``,
        else the packing slides along it.  Radially the packing may still leave the inner wall:
        its first ring of cells then empties (phi -> 1), the diffuse cavity of a free edge."""
        from .mechanics.grid import Walls
        g = self.staggered
        I, _ = g.vertex_IJ
        Ifaces = np.concatenate([g.xface_Ij[0], np.full(g.nyfaces, -1)])
        inner_faces, outer_faces = g.boundary_faces & (Ifaces == 0), g.boundary_faces & (Ifaces == g.nx)
        q = float(options["rate"])
        flux = np.zeros(g.nfaces)
        flux[inner_faces] = q / g.face_areas[inner_faces].sum()
        flux[outer_faces] = q / g.face_areas[outer_faces].sum()
        held = (I == g.nx) | ((I == 0) if options["inner_wall"] == "no-slip" else False)
        return Walls(held=held, flux=flux)

    def describe(self):
        return dict(super().describe(), shape=list(self.shape), inner_radius=self.inner, outer_radius=self.outer)


def mesh_from_polygons(points, polygons):
    """A FiPy 2D mesh from vertex coordinates (V, 2 or 3) and cells (each an array of vertex
    indices: triangles, quads or any polygons): faces are the cells' edges, each once; every
    cell is made counter-clockwise."""
    from fipy.meshes.mesh2D import Mesh2D
    pts = np.asarray(points, float)[:, :2]
    edges, cell_faces = {}, []
    for poly in polygons:
        poly = np.asarray(poly, int)
        x, y = pts[poly, 0], pts[poly, 1]
        if np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) < 0:
            poly = poly[::-1]
        ids = []
        for a, b in zip(poly, np.roll(poly, -1)):
            ids.append(edges.setdefault((min(a, b), max(a, b)), len(edges)))
        cell_faces.append(ids)
    faces = np.array(list(edges), int).T
    cf = np.ma.masked_all((max(len(c) for c in cell_faces), len(cell_faces)), int)
    for j, c in enumerate(cell_faces):
        cf[:len(c), j] = c
    return Mesh2D(vertexCoords=pts.T, faceVertexIDs=faces, cellFaceIDs=cf)


class MeshFile2D(Domain):
    """An unstructured 2D mesh read from a file (any format meshio reads: Gmsh ``.msh`` 2.2 or
    4.1, VTK, ...; its triangles and quadrilaterals), every boundary closed unless the scene
    makes it an outlet.  ``length`` and ``width``: the extent of its bounding box; the mesh
    keeps the file's coordinates."""

    kind = "mesh-2d"

    def __init__(self, path):
        import meshio
        if not os.path.isfile(str(path)):
            raise ParameterError(f"mesh = {path!r} is not a file; allowed: a 2D mesh file meshio reads (Gmsh .msh, ...)")
        try:
            m = meshio.read(str(path))
        except (Exception, SystemExit) as err:  # meshio's ReadError, KeyError, ...; its gmsh reader may exit
            raise ParameterError(f"mesh = {path!r} could not be read as a mesh: {err}") from None
        polygons = [c for block in m.cells if block.type in ("triangle", "quad") for c in block.data]
        if not polygons:
            raise ParameterError(f"mesh = {path!r} has no triangles or quadrilaterals (cells: "
                                 f"{', '.join(sorted({b.type for b in m.cells})) or 'none'}); allowed: a 2D mesh")
        used = np.unique(np.concatenate([np.asarray(p) for p in polygons]))
        if m.points.shape[1] > 2 and np.ptp(m.points[used, 2]) > 1e-12 * max(1.0, np.ptp(m.points[used, :2])):
            raise ParameterError(f"mesh = {path!r} is not planar (z varies); allowed: a 2D mesh in the x-y plane")
        self.path = os.path.abspath(str(path))
        mesh = mesh_from_polygons(m.points, polygons)
        lo, hi = m.points[used, :2].min(axis=0), m.points[used, :2].max(axis=0)
        self.origin, self.width = lo, float(hi[1] - lo[1])
        super().__init__(mesh, float(hi[0] - lo[0]))

    def describe(self):
        return dict(super().describe(), path=self.path, width=self.width, origin=[float(v) for v in self.origin])


def gmsh_disk(radius, cell_size):
    """A :class:`MeshFile2D` of a Gmsh disk of ``radius`` (triangles of size ``cell_size``, centred
    at (radius, radius)), meshed in a temporary file."""
    import os
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        domain = MeshFile2D(disk_mesh_file(os.path.join(tmp, "disk.msh"), radius, cell_size))
    domain.path = f"gmsh disk, radius {radius:g}, cell size {cell_size:g}"
    return domain


def disk_mesh_file(path, radius, cell_size):
    """Write a Gmsh mesh of triangles of a disk of ``radius`` centred at (radius, radius), cell
    size ``cell_size`` (the ``gmsh`` package's own kernel, no executable), to ``path``."""
    import gmsh
    check("radius", radius, Range(0.0, np.inf, open_lo=True))
    check("cell_size", cell_size, Range(0.0, radius, open_lo=True))
    gmsh.initialize(["-noenv"], readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("disk")
        gmsh.model.occ.addDisk(radius, radius, 0.0, radius, radius)
        gmsh.model.occ.synchronize()
        gmsh.model.addPhysicalGroup(2, [1], 1)
        gmsh.option.setNumber("Mesh.MeshSizeMin", cell_size)
        gmsh.option.setNumber("Mesh.MeshSizeMax", cell_size)
        gmsh.model.mesh.generate(2)
        gmsh.write(str(path))
    finally:
        gmsh.finalize()
    return path


def periodic(cells, length=1.0):
    """:class:`Periodic1D` for a cell count, :class:`Periodic2D` for (nx, ny)."""
    return Periodic1D(cells, length) if np.ndim(cells) == 0 else Periodic2D(cells, length)


def bounded(cells, length=1.0, refine=None):
    """:class:`Bounded1D` for a cell count, :class:`Bounded2D` for (nx, ny) (no refinement)."""
    if np.ndim(cells) == 0:
        return Bounded1D(cells, length, refine)
    if refine is not None:
        raise ParameterError(f"refine = {refine!r} is not allowed on a 2D grid; allowed: None")
    return Bounded2D(cells, length)


class MapFactors(NamedTuple):
    """What a model needs from a (possibly moving) domain for one step from t - dt to t."""

    L: float        #: L* = 1 - delta at the new time (1 on a fixed domain)
    L_old: float    #: L* at the start of the step
    rate: float     #: (delta(t) - delta(t - dt))/dt, the piston speed over the step


class PistonSchedule:
    """A piecewise-linear piston position delta(t) through the knots (t_i, delta_i)
    (thesis §4.1.1: delta = delta_dot t up to delta*; §4.2: hold and retraction).

    Times must increase strictly from t_0 = 0 and 0 <= delta_i < 1; delta is held at
    its last value after the last knot.  ``delta_dot(t)`` is the slope of the segment
    that starts at or before t (right derivative at a knot; 0 after the last knot)."""

    def __init__(self, knots):
        knots = [(float(t), float(d)) for t, d in knots]
        if not knots:
            raise ParameterError("knots = [] is outside the allowed range: at least one (t, delta)")
        check("knot time t_0", knots[0][0], Range(0.0, 0.0))
        for i, (t, d) in enumerate(knots):
            check(f"delta at knot {i}", d, Range(0.0, 1.0, open_hi=True))
            if i:
                check(f"time of knot {i}", t, Range(knots[i - 1][0], math.inf, open_lo=True))
        self.knots = tuple(knots)
        self._t = np.array([t for t, _ in knots])
        self._d = np.array([d for _, d in knots])

    @classmethod
    def advance_hold_retract(cls, speed, delta_star, hold=0.0, retract_to=None):
        """Advance at ``speed`` from 0 to ``delta_star``, hold for ``hold``, then (if
        ``retract_to`` is given) retract at the same speed to ``retract_to`` < delta_star."""
        check("piston_speed", speed, Range(0.0, math.inf, open_lo=True))
        check("delta_star", delta_star, Range(0.0, 1.0, open_hi=True))
        check("hold", hold, Range(0.0, math.inf))
        clean = lambda t: float(f"{t:.12g}")  # 0.3/1e-4 -> 3000, not 2999.9999999999995
        knots = [(0.0, 0.0)]
        t = 0.0
        if delta_star > 0:
            t = clean(delta_star / speed)
            knots.append((t, delta_star))
        if hold > 0:
            t = clean(t + hold)
            knots.append((t, delta_star))
        if retract_to is not None:
            check("retract_to", retract_to, Range(0.0, delta_star, open_hi=True))
            knots.append((clean(t + (delta_star - retract_to) / speed), retract_to))
        return cls(knots)

    @property
    def t_end(self):
        """The time of the last knot."""
        return float(self._t[-1])

    @property
    def knot_times(self):
        return tuple(float(t) for t in self._t)

    def delta(self, t):
        return float(np.interp(t, self._t, self._d))

    def L_star(self, t):
        """L* = 1 - delta(t), the physical length of the domain [delta, 1]."""
        return 1.0 - self.delta(t)

    def delta_dot(self, t):
        i = int(np.searchsorted(self._t, t, side="right")) - 1
        if i < 0 or i >= len(self._t) - 1:
            return 0.0
        return float((self._d[i + 1] - self._d[i]) / (self._t[i + 1] - self._t[i]))

    def describe(self):
        return {"knots": [list(k) for k in self.knots]}


class PistonMapped1D(Bounded1D):
    """The piston domain x in [delta(t), 1] of thesis §4.1.1 on a fixed mesh x* in [0, 1],
    x* = (x - delta)/(1 - delta) (4.6): the piston at x* = 0, the fixed wall at x* = 1.

    Every x-derivative is (1/L*) d/dx* (4.7a) and the time derivative at fixed x* picks
    up the mapping advection (4.7b), whose face velocity is :meth:`mapping_velocity`."""

    kind = "piston-mapped-1d"
    mapped = True

    def __init__(self, cells, schedule, refine=None):
        if not isinstance(schedule, PistonSchedule):
            raise ParameterError(f"schedule = {schedule!r} is not a PistonSchedule")
        self.schedule = schedule
        super().__init__(cells, 1.0, refine=refine)
        self.x_faces = np.asarray(self.mesh.faceCenters[0])

    def delta(self, t):
        return self.schedule.delta(t)

    def L_star(self, t):
        return self.schedule.L_star(t)

    def delta_dot(self, t):
        return self.schedule.delta_dot(t)

    def positions(self, t, x_star=None):
        """Physical positions x = delta + (1 - delta) x* (cell centres by default)."""
        x_star = self.x if x_star is None else np.asarray(x_star)
        d = self.delta(t)
        return d + (1.0 - d) * x_star

    def geometry(self, times):
        """As :meth:`Domain.geometry` (``volume`` on the mapped mesh x*), plus the piston
        position ``delta`` (one per snapshot); the physical positions follow from it
        (:func:`cavities.results.physical_positions`)."""
        out = super().geometry(times)
        out["delta"] = np.array([self.delta(t) for t in np.asarray(times, float)])
        return out

    def map_factors(self, t, dt=0.0):
        """(L*(t), L*(t - dt), rate) with rate the secant (delta(t) - delta(t - dt))/dt, so
        that a step moves the piston by exactly delta(t) - delta(t - dt) (dt = 0: delta_dot(t))."""
        if dt > 0:
            d_new, d_old = self.delta(t), self.delta(t - dt)
            return MapFactors(1.0 - d_new, 1.0 - d_old, (d_new - d_old) / dt)
        d = self.delta(t)
        return MapFactors(1.0 - d, 1.0 - d, self.delta_dot(t))

    def mapping_velocity(self, L, rate):
        """Face array of u = -(1 - x*) rate/L* e_x on interior faces (zero on both ends: the
        piston face carries its whole flux as a boundary source), so that (4.7b) reads
        d h/dt|_x = d h/dt|_x* + u dh/dx* = dh/dt|_x* + div(u h) - h rate/L*."""
        value = np.zeros((1, self.mesh.numberOfFaces))
        value[0] = -(1.0 - self.x_faces) * rate / L * self.interior_faces
        return value

    def integrate_physical(self, values, t):
        """Integral over the physical domain [delta, 1]: L* times the x* integral."""
        return self.L_star(t) * self.integrate(values)

    def describe(self):
        return dict(super().describe(), schedule=self.schedule.describe())


DOMAINS = {cls.kind: cls for cls in (Periodic1D, Bounded1D, Periodic2D, Bounded2D, PistonMapped1D)}

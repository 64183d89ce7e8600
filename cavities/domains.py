"""Domains: a FiPy mesh plus what the models need to know about its boundaries.

The models write every term with FiPy operators, so the dimension is a property
of the mesh.  What a model needs beyond the mesh is:

* ``x``: cell-centre coordinates along the flow direction;
* ``flow_direction``: the unit vector of the imposed flux (``+x``);
* ``interior_faces``: mask for advective fluxes that boundaries replace;
* :meth:`Domain.boundary_weights`: per-cell weights that turn a prescribed
  normal flux through one side into a cell source (a finite-volume divergence).

Periodic and bounded 1D domains are here; ``Grid2D``/``PeriodicGrid2D`` domains
take the same interface.  The piston-mapped domain of thesis §4.1.1 extends
:class:`Bounded1D` with a time-dependent map (a later issue).
"""
from __future__ import annotations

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


class Periodic2D(Domain):
    """A doubly periodic rectangle; flow direction x.  For scenes without 1D-only terms."""

    kind = "periodic-2d"
    periodic = True

    def __init__(self, cells, length=1.0, aspect=1.0):
        check("cells", cells, Range(8, 10**5, integer=True))
        ny = max(1, int(round(cells * aspect)))
        mesh = fp.PeriodicGrid2D(nx=int(cells), ny=ny, dx=length / cells, dy=length / cells)
        super().__init__(mesh, length)


class Bounded2D(Domain):
    """A rectangle with flux boundaries on its left and right sides, closed top/bottom."""

    kind = "bounded-2d"

    def __init__(self, cells, length=1.0, aspect=1.0):
        check("cells", cells, Range(8, 10**5, integer=True))
        ny = max(1, int(round(cells * aspect)))
        mesh = fp.Grid2D(nx=int(cells), ny=ny, dx=length / cells, dy=length / cells)
        super().__init__(mesh, length)


DOMAINS = {cls.kind: cls for cls in (Periodic1D, Bounded1D, Periodic2D, Bounded2D)}

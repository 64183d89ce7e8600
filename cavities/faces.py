"""Face geometry of a FiPy mesh, read once per mesh: the two-point stencil that FiPy's
DiffusionTerm is built on (interior faces, their cells, areas, cell-centre distances), shared
by the discrete energies (``models.GradientEnergy``) and the faster builds
(:mod:`cavities.fipy_fast`).  Reads FiPy's mesh arrays, overrides nothing."""
from __future__ import annotations

import numpy as np


def per_mesh(mesh, name, build):
    """``build(mesh)``, made once per mesh and kept on it (a mesh's geometry does not change)."""
    value = mesh.__dict__.get(name)
    if value is None:
        value = build(mesh)
        setattr(mesh, name, value)
    return value


class _FaceGeometry:
    """The face arrays FiPy's face terms and face gradients index on every build, taken
    once per mesh (FiPy recomputes them as masked arrays each time): interior faces for
    the term matrices, all faces (``all_*``) for the gradients.  ``gradient_in_numpy``:
    the mesh has no face tangents (1D) and each exterior face has one cell, where
    :func:`cavities.fipy_fast._face_grad_value` is FiPy's face gradient."""

    def __init__(self, mesh):
        self.all_id1, self.all_id2 = (np.asarray(ids) for ids in mesh._adjacentCellIDs)
        self.all_distances = np.asarray(mesh._cellDistances)
        self.normals = np.asarray(mesh._orientedFaceNormals)
        exterior = np.asarray(mesh.exteriorFaces, dtype=bool)
        self.gradient_in_numpy = bool(not np.any(np.asarray(mesh._faceTangents1))
                                      and not np.any(np.asarray(mesh._faceTangents2))
                                      and np.array_equal(self.all_id1[exterior], self.all_id2[exterior]))
        self.interior = np.nonzero(np.asarray(mesh.interiorFaces))[0]
        self.id1, self.id2 = self.all_id1[self.interior], self.all_id2[self.interior]
        self.areas = np.asarray(mesh._faceAreas)[self.interior]
        self.distances = self.all_distances[self.interior]
        self.projections = np.asarray(mesh._orientedAreaProjections)[:, self.interior]
        self.cells = np.arange(mesh.numberOfCells)
        self.zero_cells = np.zeros(mesh.numberOfCells)
        self.nonzeros_per_row = np.asarray(mesh._neighborsPerCell)[..., mesh._localNonOverlappingCellIDs] + 1
        for array in vars(self).values():  # shared by every build (the matrix keeps references)
            if isinstance(array, np.ndarray):
                array.flags.writeable = False


def face_geometry(mesh):
    """The interior faces of ``mesh`` (``interior``, their cells ``id1``, ``id2``, ``areas``,
    cell-centre ``distances``), made once per mesh and read-only: the two-point stencil of
    DiffusionTerm, for discrete energies that match it."""
    return per_mesh(mesh, "_cavities_face_geometry", _FaceGeometry)

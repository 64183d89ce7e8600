"""The staggered (MAC) layout of the 2D solid on a rectangular grid of FiPy's cell order: cell
unknowns at the centres (FiPy's), the solid's normal velocity on the faces, its displacement at
the vertices, and the sparse operators between them.  No FiPy: the grid is (nx, ny, dx, dy) and
which directions are periodic; :meth:`StaggeredGrid.fipy_faces` maps FiPy's face numbering to
this one for the coefficients that FiPy's terms need.

Numbering (x fastest, FiPy's cell order):

* cell (i, j), i < nx, j < ny: ``i + nx j``;
* vertex (I, J) at (I dx, J dy), I < nvx, J < nvy (nvx = nx if x is periodic, else nx + 1):
  ``I + nvx J``;
* x-face (I, j) at x = I dx, between cells (I - 1, j) and (I, j), normal +x: ``I + nvx j``;
* y-face (i, J) at y = J dy, between cells (i, J - 1) and (i, J), normal +y: ``i + nx J``
  (nvy of them per column).

On a bounded side the outermost faces are boundary faces (one cell), and the outermost vertices
lie on the boundary."""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.sparse as sp


@dataclass(frozen=True)
class Walls:
    """The mechanical and hydraulic boundary of a 2D solid: ``held`` (nvertices,) the vertices
    that do not move (a wall that holds the packing: no slip), ``flux`` (nfaces,) the liquid's
    flux along each boundary face's normal (:attr:`StaggeredGrid.face_normals`; zero on the
    interior faces and on closed walls).  No solid crosses a boundary face."""

    held: np.ndarray
    flux: np.ndarray


@dataclass(frozen=True)
class StaggeredGrid:
    nx: int
    ny: int
    dx: float
    dy: float
    periodic_x: bool = False
    periodic_y: bool = False

    # -- counts ---------------------------------------------------------------------------
    @property
    def ncells(self):
        return self.nx * self.ny

    @property
    def nvx(self):
        return self.nx if self.periodic_x else self.nx + 1

    @property
    def nvy(self):
        return self.ny if self.periodic_y else self.ny + 1

    @property
    def nvertices(self):
        return self.nvx * self.nvy

    @property
    def nxfaces(self):
        return self.nvx * self.ny

    @property
    def nyfaces(self):
        return self.nx * self.nvy

    @property
    def nfaces(self):
        """x-faces first, then y-faces (the order of the face velocity unknowns)."""
        return self.nxfaces + self.nyfaces

    @property
    def cell_volume(self):
        return self.dx * self.dy

    @cached_property
    def cell_volumes(self):
        """(ncells,): every cell's area."""
        return np.full(self.ncells, self.cell_volume)

    @property
    def vertex_row_scale(self):
        """The factor of the displacement rows of the Newton system (a volume: only its size
        matters, the rows' solution is the same for any positive factor)."""
        return self.cell_volume

    # -- index helpers --------------------------------------------------------------------
    def cell(self, i, j):
        i, j = np.asarray(i), np.asarray(j)
        return (i % self.nx) + self.nx * (j % self.ny)

    def vertex(self, I, J):
        return (np.asarray(I) % self.nvx) + self.nvx * (np.asarray(J) % self.nvy)

    def xface(self, I, j):
        return (np.asarray(I) % self.nvx) + self.nvx * (np.asarray(j) % self.ny)

    def yface(self, i, J):
        return self.nxfaces + (np.asarray(i) % self.nx) + self.nx * (np.asarray(J) % self.nvy)

    @cached_property
    def cell_ij(self):
        j, i = np.divmod(np.arange(self.ncells), self.nx)
        return i, j

    @cached_property
    def vertex_IJ(self):
        J, I = np.divmod(np.arange(self.nvertices), self.nvx)
        return I, J

    @cached_property
    def vertex_positions(self):
        I, J = self.vertex_IJ
        return np.column_stack([I * self.dx, J * self.dy])

    @cached_property
    def xface_Ij(self):
        j, I = np.divmod(np.arange(self.nxfaces), self.nvx)
        return I, j

    @cached_property
    def yface_iJ(self):
        J, i = np.divmod(np.arange(self.nyfaces), self.nx)
        return i, J

    @cached_property
    def boundary_faces(self):
        """Faces on a bounded side (one adjacent cell), as a boolean mask over all faces."""
        mask = np.zeros(self.nfaces, bool)
        if not self.periodic_x:
            I, _ = self.xface_Ij
            mask[:self.nxfaces] = (I == 0) | (I == self.nx)
        if not self.periodic_y:
            _, J = self.yface_iJ
            mask[self.nxfaces:] = (J == 0) | (J == self.ny)
        return mask

    @cached_property
    def face_cells(self):
        """(minus, plus): the cells on either side of each face along its normal (the one cell
        twice on a boundary face), and ``areas``, ``distances`` of the faces."""
        I, j = self.xface_Ij
        i, J = self.yface_iJ
        minus = np.concatenate([self.cell(np.where(I == 0, 0, I - 1) if not self.periodic_x else I - 1, j),
                                self.cell(i, np.where(J == 0, 0, J - 1) if not self.periodic_y else J - 1)])
        plus = np.concatenate([self.cell(np.where(I == self.nx, self.nx - 1, I), j),
                               self.cell(i, np.where(J == self.ny, self.ny - 1, J))])
        return minus, plus

    @cached_property
    def face_areas(self):
        return np.concatenate([np.full(self.nxfaces, self.dy), np.full(self.nyfaces, self.dx)])

    @cached_property
    def face_distances(self):
        return np.concatenate([np.full(self.nxfaces, self.dx), np.full(self.nyfaces, self.dy)])

    @cached_property
    def face_normal_axis(self):
        """0 for x-faces, 1 for y-faces."""
        return np.concatenate([np.zeros(self.nxfaces, int), np.ones(self.nyfaces, int)])

    @cached_property
    def face_normals(self):
        """(nfaces, 2): each face's unit normal, from its minus cell to its plus cell (+x for the
        x-faces, +y for the y-faces)."""
        n = np.zeros((self.nfaces, 2))
        n[np.arange(self.nfaces), self.face_normal_axis] = 1.0
        return n

    @cached_property
    def face_volumes(self):
        """(nfaces,): A_f d_f, the volume a face's two-point difference stands for (the cell
        area on this grid)."""
        return self.face_areas * self.face_distances

    def normal_stretch(self, G):
        """b_nn of the faces' shape (G (nfaces, 2, 2) on the faces) along their normals and its
        gradient in G (:func:`cavities.mechanics.cell.shape_stretch`)."""
        from .cell import shape_stretch
        xf = self.face_normal_axis == 0
        bx, dbx = shape_stretch(G, 0)
        by, dby = shape_stretch(G, 1)
        return np.where(xf, bx, by), np.where(xf[:, None, None], dbx, dby)

    @cached_property
    def lower_boundary_faces(self):
        """Boundary faces at the lower end of their index direction (I = 0 or J = 0): their
        normal points into the domain; the other boundary faces' normal points out."""
        I, _ = self.xface_Ij
        _, J = self.yface_iJ
        return self.boundary_faces & np.concatenate([I == 0, J == 0])

    # -- operators ------------------------------------------------------------------------
    @cached_property
    def divergence(self):
        """(ncells x nfaces): the divergence of normal face fluxes, (1/V) sum_f A_f (n_f . n_out)
        F_f (boundary faces included: their fluxes are whatever the caller puts there)."""
        minus, plus = self.face_cells
        A, V = self.face_areas, self.cell_volumes
        f = np.arange(self.nfaces)
        rows = np.concatenate([minus, plus])
        cols = np.concatenate([f, f])
        vals = np.concatenate([A / V[minus], -A / V[plus]])
        bnd = self.boundary_faces
        I, _ = self.xface_Ij
        i, J = self.yface_iJ
        # a boundary face is outflow of its one cell if it is the upper end, inflow if the lower
        lower = np.concatenate([I == 0, J == 0]) & bnd
        upper = np.concatenate([I == self.nx, J == self.ny]) & bnd
        keep_minus = ~lower   # at a lower boundary face there is no cell below
        keep_plus = ~upper
        sel = np.concatenate([keep_minus, keep_plus])
        return sp.csr_matrix((vals[sel], (rows[sel], cols[sel])), shape=(self.ncells, self.nfaces))

    @cached_property
    def gradient(self):
        """(nfaces x ncells): (c_plus - c_minus)/d_f on interior faces, zero rows on boundary
        faces (minus the transposed divergence times V/(A d): the pair of a gradient flow)."""
        minus, plus = self.face_cells
        d = self.face_distances
        interior = ~self.boundary_faces
        f = np.flatnonzero(interior)
        return sp.csr_matrix((np.concatenate([1.0 / d[f], -1.0 / d[f]]),
                              (np.concatenate([f, f]), np.concatenate([plus[f], minus[f]]))),
                             shape=(self.nfaces, self.ncells))

    @cached_property
    def face_average(self):
        """(nfaces x ncells): the arithmetic mean of the two cells of a face (the cell's value
        on a boundary face), FiPy's arithmeticFaceValue on a uniform grid."""
        minus, plus = self.face_cells
        f = np.arange(self.nfaces)
        return sp.csr_matrix((np.full(2 * self.nfaces, 0.5), (np.concatenate([f, f]), np.concatenate([minus, plus]))),
                             shape=(self.nfaces, self.ncells))

    @cached_property
    def cell_gradient_of_vertices(self):
        """(dx_op, dy_op), each (ncells x nvertices): the cell-average x- and y-derivative of a
        bilinear vertex field (exact for the cell's bilinear interpolant: its gradient at the
        centre), d/dx = [(v(I+1,J) + v(I+1,J+1)) - (v(I,J) + v(I,J+1))]/(2 dx)."""
        i, j = self.cell_ij
        c = np.arange(self.ncells)
        ops = []
        for axis, h in ((0, self.dx), (1, self.dy)):
            rows, cols, vals = [], [], []
            for (a, b), s in (((1, 0), 1), ((1, 1), 1), ((0, 0), -1), ((0, 1), -1)):
                I, J = (i + a, j + b) if axis == 0 else (i + b, j + a)
                rows.append(c)
                cols.append(self.vertex(I, J))
                vals.append(np.full(self.ncells, s / (2.0 * h)))
            ops.append(sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                                     shape=(self.ncells, self.nvertices)))
        return tuple(ops)

    @cached_property
    def cell_average_of_vertices(self):
        """(ncells x nvertices): the mean of a cell's four vertex values (its bilinear
        interpolant at the centre)."""
        i, j = self.cell_ij
        c = np.repeat(np.arange(self.ncells), 4)
        cols = np.stack([self.vertex(i + a, j + b) for a in (0, 1) for b in (0, 1)], axis=1).ravel()
        return sp.csr_matrix((np.full(4 * self.ncells, 0.25), (c, cols)), shape=(self.ncells, self.nvertices))

    @cached_property
    def vertex_velocity(self):
        """(vx_op, vy_op): (nvertices x nfaces) each, the vertex velocity components from the
        normal face velocities: v_x the mean of the two x-faces that meet at the vertex, v_y the
        mean of the two y-faces (the one face of a vertex on a bounded side)."""
        I, J = self.vertex_IJ
        v = np.arange(self.nvertices)
        ops = []
        for axis in (0, 1):
            rows, cols, vals = [], [], []
            if axis == 0:  # x-faces (I, J - 1) and (I, J)
                lo_ok = np.ones(self.nvertices, bool) if self.periodic_y else J > 0
                hi_ok = np.ones(self.nvertices, bool) if self.periodic_y else J < self.ny
                lo, hi = self.xface(I, J - 1), self.xface(I, J)
            else:          # y-faces (I - 1, J) and (I, J)
                lo_ok = np.ones(self.nvertices, bool) if self.periodic_x else I > 0
                hi_ok = np.ones(self.nvertices, bool) if self.periodic_x else I < self.nx
                lo, hi = self.yface(I - 1, J), self.yface(I, J)
            w = 1.0 / (lo_ok.astype(float) + hi_ok)
            for ok, f in ((lo_ok, lo), (hi_ok, hi)):
                rows.append(v[ok])
                cols.append(f[ok])
                vals.append(w[ok])
            ops.append(sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                                     shape=(self.nvertices, self.nfaces)))
        return tuple(ops)

    @cached_property
    def velocity_defect(self):
        """(nfaces x nfaces): a face's normal velocity minus the mean of the same component at
        its two end vertices (:attr:`vertex_velocity`).  Zero for a linear velocity field (O(h^2)
        for a smooth one) and the face velocity itself for the pattern that the vertex average
        cannot see: normal velocities alternating in sign across the faces of a row (y-faces
        along x, x-faces along y), which move no vertex and change no cell's volume.  The 2D
        solid damps it (docs/model-2d.md)."""
        ends = self.vertex_face_neighbours
        vx, vy = self.vertex_velocity
        rows_x = sp.diags(self.face_normals[:, 0])
        rows_y = sp.diags(self.face_normals[:, 1])
        E0 = sp.csr_matrix((np.ones(self.nfaces), (np.arange(self.nfaces), ends[0])), shape=(self.nfaces, self.nvertices))
        E1 = sp.csr_matrix((np.ones(self.nfaces), (np.arange(self.nfaces), ends[1])), shape=(self.nfaces, self.nvertices))
        mean = 0.5 * (rows_x @ (E0 + E1) @ vx + rows_y @ (E0 + E1) @ vy)
        return (sp.identity(self.nfaces, format="csr") - mean).tocsr()

    @cached_property
    def vertex_gradient(self):
        """(dx_op, dy_op): (nvertices x nvertices) each, central differences of a vertex field at
        the vertices, (v(I+1) - v(I-1))/(2h); one-sided on a bounded side."""
        I, J = self.vertex_IJ
        v = np.arange(self.nvertices)
        ops = []
        for axis, (K, n, h, periodic) in enumerate(((I, self.nvx, self.dx, self.periodic_x),
                                                    (J, self.nvy, self.dy, self.periodic_y))):
            step = (lambda k: self.vertex(I + k, J)) if axis == 0 else (lambda k: self.vertex(I, J + k))
            if periodic:
                hi, lo, width = step(1), step(-1), np.full(self.nvertices, 2.0 * h)
            else:
                hi = np.where(K < n - 1, step(1), v)
                lo = np.where(K > 0, step(-1), v)
                width = np.where((K > 0) & (K < n - 1), 2.0 * h, h)
            ops.append(sp.csr_matrix((np.concatenate([1.0 / width, -1.0 / width]),
                                      (np.concatenate([v, v]), np.concatenate([hi, lo]))),
                                     shape=(self.nvertices, self.nvertices)))
        return tuple(ops)

    @cached_property
    def vertex_face_neighbours(self):
        """For the damage-gradient energy: the two vertices at the ends of each face (x-face
        (I, j): vertices (I, j), (I, j + 1); y-face (i, J): (i, J), (i + 1, J))."""
        I, j = self.xface_Ij
        i, J = self.yface_iJ
        return (np.concatenate([self.vertex(I, j), self.vertex(i, J)]),
                np.concatenate([self.vertex(I, j + 1), self.vertex(i + 1, J)]))

    # -- FiPy's numbering -----------------------------------------------------------------------
    def fipy_faces(self, mesh):
        """The index into this grid's faces of each of FiPy's faces of ``mesh`` (FiPy keeps the
        duplicate faces of a periodic side: those map to the face they duplicate)."""
        centres = np.asarray(mesh.faceCenters).T
        normals = np.asarray(mesh.faceNormals).T
        vertical = np.abs(normals[:, 0]) > 0.5  # normal along x: an x-face
        out = np.empty(len(centres), int)
        I = np.rint(centres[vertical, 0] / self.dx).astype(int)
        j = np.floor(centres[vertical, 1] / self.dy).astype(int)
        out[vertical] = self.xface(I, j)
        i = np.floor(centres[~vertical, 0] / self.dx).astype(int)
        J = np.rint(centres[~vertical, 1] / self.dy).astype(int)
        out[~vertical] = self.yface(i, J)
        return out


@dataclass(frozen=True)
class MappedGrid(StaggeredGrid):
    """The staggered layout of :class:`StaggeredGrid` on a logically rectangular grid of
    quadrilaterals whose vertices sit at ``positions`` (nvertices, 2) in the same numbering: the
    annulus of ``soft-injection`` (I radial, J azimuthal and periodic: a ring, whose positions
    close up without a seam), or any smooth map of the rectangle.  A periodic direction must
    be such a ring (no shift across a seam); ``dx``, ``dy`` are not used.

    What changes with the geometry, and how (each exact for a uniform or linear field, and equal
    to the Cartesian grid's when the positions are Cartesian, tested):

    * cells: area by the shoelace formula, centre the mean of the vertices (FiPy's for quads);
    * faces: length, unit normal from the minus to the plus cell, the distance between the two
      cells' centres (twice the centre-to-face distance on a boundary face);
    * the cell gradient of a vertex field: the bilinear (isoparametric) interpolant's at the
      cell's centre, K^T (f_s, f_t) with K the inverse of the map's Jacobian there;
    * the vertex velocity: the least-squares vector of the normal velocities of the faces that
      meet at a vertex, (sum n n^T)^-1 sum n v_f (the mean of each pair on a Cartesian grid);
    * the vertex gradient: index-space central differences turned by the map's Jacobian at the
      vertex."""

    positions: np.ndarray = field(default=None, compare=False, repr=False)

    def __post_init__(self):
        pos = np.asarray(self.positions, float)
        if pos.shape != (self.nvertices, 2):
            raise ValueError(f"positions must be ({self.nvertices}, 2) for this grid, got {pos.shape}")
        object.__setattr__(self, "positions", pos)
        if np.min(self.cell_volumes) <= 0.0:
            raise ValueError("the positions make a cell of non-positive area (vertices not counter-clockwise)")

    @property
    def cell_volume(self):
        raise AttributeError("a mapped grid has no single cell volume: use cell_volumes")

    @property
    def vertex_row_scale(self):
        return float(np.mean(self.cell_volumes))

    @cached_property
    def vertex_positions(self):
        return self.positions

    @cached_property
    def _corners(self):
        """The vertices of every cell (ncells, 4) in the order (i, j), (i + 1, j), (i + 1, j + 1),
        (i, j + 1): counter-clockwise."""
        i, j = self.cell_ij
        return np.stack([self.vertex(i, j), self.vertex(i + 1, j), self.vertex(i + 1, j + 1), self.vertex(i, j + 1)], axis=1)

    @cached_property
    def cell_volumes(self):
        p = self.positions[self._corners]
        x, y = p[..., 0], p[..., 1]
        return 0.5 * np.sum(x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y, axis=1)

    @cached_property
    def cell_centres(self):
        return self.positions[self._corners].mean(axis=1)

    @cached_property
    def _face_ends(self):
        return self.vertex_face_neighbours

    @cached_property
    def face_areas(self):
        a, b = self._face_ends
        return np.linalg.norm(self.positions[b] - self.positions[a], axis=1)

    @cached_property
    def face_normals(self):
        a, b = self._face_ends
        t = (self.positions[b] - self.positions[a]) / self.face_areas[:, None]
        xf = (self.face_normal_axis == 0)[:, None]
        # x-faces run along +J: the normal towards +I is t turned clockwise; y-faces run along +I:
        # the normal towards +J is t turned counter-clockwise
        return np.where(xf, np.column_stack([t[:, 1], -t[:, 0]]), np.column_stack([-t[:, 1], t[:, 0]]))

    @cached_property
    def face_distances(self):
        minus, plus = self.face_cells
        c = self.cell_centres
        d = np.linalg.norm(c[plus] - c[minus], axis=1)
        a, b = self._face_ends
        mid = 0.5 * (self.positions[a] + self.positions[b])
        to_face = 2.0 * np.abs(np.sum((mid - c[minus]) * self.face_normals, axis=1))
        return np.where(self.boundary_faces, to_face, d)

    def normal_stretch(self, G):
        """b_nn = n^T (adj G adj G^T / det G) n along each face's normal, and its gradient in G."""
        G = np.asarray(G, float)
        n = self.face_normals
        det = G[..., 0, 0] * G[..., 1, 1] - G[..., 0, 1] * G[..., 1, 0]
        adj = adjugate_of(G)
        row = np.einsum("fi,fij->fj", n, adj)            # n^T adj
        num = np.sum(row * row, axis=-1)
        # d(n^T adj)_j/dG_kl: adj = [[G11, -G01], [-G10, G00]]
        dnum = np.zeros(G.shape)
        dnum[:, 1, 1] = 2.0 * row[:, 0] * n[:, 0]
        dnum[:, 0, 1] = -2.0 * row[:, 1] * n[:, 0]
        dnum[:, 1, 0] = -2.0 * row[:, 0] * n[:, 1]
        dnum[:, 0, 0] = 2.0 * row[:, 1] * n[:, 1]
        cof = np.swapaxes(adj, -1, -2)
        return num / det, dnum / det[:, None, None] - (num / det**2)[:, None, None] * cof

    @cached_property
    def _cell_inverse_jacobian(self):
        """K = (d x/d(s, t))^-1 at every cell's centre (ncells, 2, 2)."""
        p = self.positions[self._corners]
        xs = 0.5 * ((p[:, 1] + p[:, 2]) - (p[:, 0] + p[:, 3]))
        xt = 0.5 * ((p[:, 3] + p[:, 2]) - (p[:, 0] + p[:, 1]))
        return np.linalg.inv(np.stack([xs, xt], axis=-1))   # columns x_s, x_t

    @cached_property
    def cell_gradient_of_vertices(self):
        K = self._cell_inverse_jacobian
        c4 = self._corners
        rows = np.repeat(np.arange(self.ncells), 4)
        ws = np.array([-0.5, 0.5, 0.5, -0.5])   # d/ds of the corners' weights at the centre
        wt = np.array([-0.5, -0.5, 0.5, 0.5])
        ops = []
        for b in range(2):   # d/dx_b = K[0, b] d/ds + K[1, b] d/dt
            vals = K[:, 0, b, None] * ws + K[:, 1, b, None] * wt
            ops.append(sp.csr_matrix((vals.ravel(), (rows, c4.ravel())), shape=(self.ncells, self.nvertices)))
        return tuple(ops)

    @cached_property
    def vertex_velocity(self):
        I, J = self.vertex_IJ
        nV = self.nvertices
        faces, ok = [], []
        for f, good in ((self.xface(I, J - 1), np.ones(nV, bool) if self.periodic_y else J > 0),
                        (self.xface(I, J), np.ones(nV, bool) if self.periodic_y else J < self.ny),
                        (self.yface(I - 1, J), np.ones(nV, bool) if self.periodic_x else I > 0),
                        (self.yface(I, J), np.ones(nV, bool) if self.periodic_x else I < self.nx)):
            faces.append(f)
            ok.append(good)
        faces, ok = np.stack(faces, axis=1), np.stack(ok, axis=1)
        n = self.face_normals[faces] * ok[..., None]          # (nV, 4, 2)
        Minv = np.linalg.inv(np.einsum("vfi,vfj->vij", n, n))
        weights = np.einsum("vij,vfj->vfi", Minv, n)          # u_i = sum_f weights[v, f, i] v_f
        rows = np.repeat(np.arange(nV), 4)
        return tuple(sp.csr_matrix(((weights[..., i] * ok).ravel(), (rows, faces.ravel())), shape=(nV, self.nfaces))
                     for i in range(2))

    @cached_property
    def vertex_gradient(self):
        DI, DJ = StaggeredGrid(self.nx, self.ny, 1.0, 1.0, self.periodic_x, self.periodic_y).vertex_gradient
        xI, xJ = DI @ self.positions, DJ @ self.positions
        K = np.linalg.inv(np.stack([xI, xJ], axis=-1))
        return tuple((sp.diags(K[:, 0, b]) @ DI + sp.diags(K[:, 1, b]) @ DJ).tocsr() for b in range(2))

    def fipy_faces(self, mesh):
        """The index into this grid's faces of each of FiPy's faces of a mesh built on the same
        vertices (:func:`cavities.domains.mesh_from_polygons`), matched by their end vertices."""
        a, b = self._face_ends
        key = {(min(p, q), max(p, q)): f for f, (p, q) in enumerate(zip(a.tolist(), b.tolist()))}
        fv = np.asarray(mesh.faceVertexIDs)
        return np.array([key[(min(p, q), max(p, q))] for p, q in zip(fv[0].tolist(), fv[1].tolist())])


def adjugate_of(G):
    from ..physics import adjugate
    return adjugate(G)


def annulus_positions(nr, ntheta, inner, outer, centre=(0.0, 0.0)):
    """The vertices of an annulus inner <= r <= outer cut into nr rings of equal width and
    ntheta equal sectors, in :class:`MappedGrid`'s numbering (I radial, J azimuthal)."""
    r = np.linspace(inner, outer, nr + 1)
    theta = 2.0 * np.pi * np.arange(ntheta) / ntheta
    R, T = np.meshgrid(r, theta)   # (ntheta, nr + 1): I fastest
    return np.column_stack([centre[0] + (R * np.cos(T)).ravel(), centre[1] + (R * np.sin(T)).ravel()])

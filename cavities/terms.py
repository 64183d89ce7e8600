"""FiPy building blocks for Newton-linearised split Cahn-Hilliard equations.

Two measured facts (``shared/FIPY_NOTES.md``) shape this module:

* FiPy's :class:`~fipy.terms.implicitSourceTerm.ImplicitSourceTerm` puts a
  coefficient in the matrix only where its sign strengthens the diagonal and
  lags it elsewhere; inside a spinodal, or in an off-diagonal block, that turns
  Newton's method into a slow fixed-point iteration.  :class:`NewtonSourceTerm`
  is always implicit.
* Linearising the mobility as well (a convection term in the evolved variable
  with velocity M'(phi) grad mu) restores quadratic convergence of the sweeps.
"""
from __future__ import annotations

import contextlib

import numpy as np
import fipy as fp
from fipy.terms.binaryTerm import _BinaryTerm
from fipy.terms.coupledBinaryTerm import _CoupledBinaryTerm
from fipy.terms.cellTerm import CellTerm
from fipy.terms.faceTerm import FaceTerm
from fipy.terms.term import Term as _Term
from fipy.tools import inline as _inline
from fipy.tools import numerix
from fipy.tools.dimensions.physicalField import PhysicalField as _PhysicalField
from fipy.variables.faceGradVariable import _FaceGradVariable
from fipy.variables.meshVariable import MeshVariable as _MeshVariable
from fipy.variables.variable import Variable as _Variable


_NDARRAY, _MASKED_ARRAY = type(numerix.array(1)), type(numerix.MA.array(1))


def _make_value(self, value, unit=None, array=None):
    """FiPy 4.0's ``Variable._makeValue``, with the types it compares against made once.

    FiPy builds ``numerix.MA.array(1)`` (a masked array, about 5 us) on every call, just
    to take its type, and it is called each time any variable is set or an operator
    variable is re-evaluated: about 400 times per three-phase sweep, a tenth of it
    (benchmarks/sweep_cost.py).  Everything else is FiPy's code, line for line."""
    if _inline.doInline and hasattr(value, 'iscontiguous') and not value.iscontiguous():
        value = value.copy()
    if isinstance(value, _Variable):
        value = value.value
    PF = _PhysicalField
    if not isinstance(value, PF):
        if getattr(self, '_value', None) is not None:
            v = self._value
            if isinstance(v, PF):
                v = self._value.value
            if type(value) in (int, float):
                if isinstance(v, _NDARRAY):
                    if len(v.shape) > 0:
                        value = numerix.resize(value, v.shape).astype(v.dtype)
        if (unit is not None or isinstance(value, (str, tuple, list))):
            value = PF(value=value, unit=unit, array=array)
        elif array is not None:
            array[:] = value
            value = array
        elif type(value) not in (type(None), _NDARRAY, _MASKED_ARRAY):
            value = numerix.array(value)
    if isinstance(value, PF) and value.unit.isDimensionless():
        value = value.numericValue
    return value


def _global_to_local_value(self, value):
    """FiPy 4.0's ``MeshVariable._globalToLocalValue`` for a numpy array: the same
    indexing, in numpy.  FiPy wraps the array in a constant variable and indexes that,
    which makes an operator variable and a new class on every ``setValue`` of a mesh
    variable (about 50 per three-phase sweep, a tenth of it).  Anything but a plain
    array goes to FiPy's own code."""
    if type(value) is not _NDARRAY:
        return _MeshVariable._fipy_global_to_local_value(self, value)
    if value.ndim > 0 and value.shape[-1] == self._globalNumberOfElements and value.shape[-1] != 0:
        return value[..., self._globalOverlappingIDs]
    return value


def _face_grad_value(self):
    """FiPy 4.0's face gradient (``_FaceGradVariable._calcValueNoInline``) in numpy for an
    unconstrained scalar variable on a mesh without face tangents (1D).

    FiPy's value there is n_f (v[id2] - v[id1]) / d_f plus tangential parts that are zero,
    the exterior faces taking the face value, which for an unconstrained variable is the
    adjacent cell's own value.  FiPy evaluates it through masked arrays and the cell
    gradient, a sixth of a 1D three-phase sweep.  Equal to FiPy's values (tested), up to
    the sign of a zero gradient.  Everything else is FiPy's own code."""
    var = self.var
    g = _face_geometry(self.mesh)
    value = var.value if g.gradient_in_numpy and var.rank == 0 else None
    if type(value) is not _NDARRAY or var.arithmeticFaceValue.constraints:  # (not: e.g. units)
        return self._fipy_calc_value_no_inline()
    N = (value[g.all_id2] - value[g.all_id1]) / g.all_distances
    return g.normals * N[np.newaxis]


def _install_overhead_fixes():
    """Use :func:`_make_value`, :func:`_global_to_local_value` and :func:`_face_grad_value`
    for FiPy 4.0.x, whose functions they copy (other FiPy versions keep their own); tested
    to give FiPy's values (tests/test_terms.py)."""
    if not fp.__version__.startswith("4.0."):
        return
    if not hasattr(_Variable, "_fipy_make_value"):
        _Variable._fipy_make_value = _Variable._makeValue
        _MeshVariable._fipy_global_to_local_value = _MeshVariable._globalToLocalValue
        _FaceGradVariable._fipy_calc_value_no_inline = _FaceGradVariable._calcValueNoInline
    _Variable._makeValue = _make_value
    _MeshVariable._globalToLocalValue = _global_to_local_value
    _FaceGradVariable._calcValueNoInline = _face_grad_value


_install_overhead_fixes()
_numpy_builds = True  # False within fipys_own_builds()


@contextlib.contextmanager
def fipys_own_builds():
    """Within: FiPy's own face-term builds, ``_makeValue``, ``_globalToLocalValue``, face
    gradients, cell-term coefficient values and offset matrix classes (the zero-constraint
    shortcut and the numpy cell-term arithmetic stay); for comparisons (tests,
    benchmarks/sweep_cost.py)."""
    global _numpy_builds
    _numpy_builds = False
    if hasattr(_Variable, "_fipy_make_value"):
        _Variable._makeValue = _Variable._fipy_make_value
        _MeshVariable._globalToLocalValue = _MeshVariable._fipy_global_to_local_value
        _FaceGradVariable._calcValueNoInline = _FaceGradVariable._fipy_calc_value_no_inline
    try:
        yield
    finally:
        _numpy_builds = True
        _install_overhead_fixes()


class NewtonSourceTerm(fp.ImplicitSourceTerm):
    """``coeff * var`` always in the matrix, whatever the sign of ``coeff``."""

    def _getWeight(self, var, transientGeomCoeff=None, diffusionGeomCoeff=None):
        zeros = numerix.zeros(var.shape, "d")
        return {"diagonal": numerix.ones(var.shape, "d"), "old value": zeros,
                "b vector": zeros, "new value": zeros}


def _unconstrained(var):
    """True when neither the face values nor the face gradients of ``var`` have constraints
    (the lists FiPy's constraint masks are made from; reading a mask itself re-registers
    every face constraint with it, which would grow with each build)."""
    return not (var.arithmeticFaceValue.constraints or var.faceGrad.constraints)


def _per_mesh(mesh, name, build):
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
    :func:`_face_grad_value` is FiPy's face gradient."""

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


def _face_geometry(mesh):
    return _per_mesh(mesh, "_cavities_face_geometry", _FaceGeometry)


def face_geometry(mesh):
    """The interior faces of ``mesh`` (``interior``, their cells ``id1``, ``id2``, ``areas``,
    cell-centre ``distances``), made once per mesh and read-only: the two-point stencil of
    DiffusionTerm, for discrete energies that match it."""
    return _face_geometry(mesh)


def _face_values(coeff, mesh, rank):
    """The numpy values of a face coefficient of the given rank, or None when it is not a
    plain face field (or a scalar, for rank 0) that the numpy builds below can take.  A
    value with physical units is left to FiPy, which puts its number in the coefficient's
    own unit into the matrix (numpy would take it in SI units)."""
    if not _numpy_builds:
        return None
    if isinstance(coeff, fp.FaceVariable):
        if coeff.rank != rank or coeff.mesh is not mesh:
            return None
    elif not (rank == 0 and isinstance(coeff, fp.Variable) and not isinstance(coeff, _MeshVariable)
              and coeff.shape == ()):
        return None
    value = coeff.value
    return value if type(value) is _NDARRAY else None


class DiffusionTerm(fp.DiffusionTerm):
    """FiPy's DiffusionTerm, built from numpy arrays for an unconstrained scalar variable.

    For a second-order term with an isotropic coefficient, an unconstrained scalar
    variable and no old-style boundary conditions, the matrix is FiPy's own (the
    orthogonal two-point flux of ``_isotropicOrthogonalCoeff`` and
    ``_getCoefficientMatrix``): -coeff A_f / d_f on the diagonals of the two cells of
    each interior face, +coeff A_f / d_f off them, the same products in the same order
    (tested: identical matrices).  FiPy evaluates it through operator variables and
    masked index arrays, and adds constraint expressions (divergences of masked face
    values) that are zero when nothing is constrained; together about half of a
    three-phase sweep.  Every other case, including a variable constrained after the
    first build, is FiPy's own build (without the zero constraint expressions of an
    unconstrained scalar variable)."""

    def _calcConstraints(self, var):
        zeroed = isinstance(self.constraintL.get(var), np.ndarray)  # ours; FiPy's are Variables
        if var.rank == 0 and _unconstrained(var):
            if not zeroed:
                self.constraintL[var] = self.constraintB[var] = np.zeros(var.mesh.numberOfCells)
            return
        if zeroed:  # constrained since: build FiPy's expressions
            del self.constraintL[var], self.constraintB[var]
        super()._calcConstraints(var)

    def _buildMatrix(self, var, SparseMatrix, boundaryConditions=(), dt=None,
                     transientGeomCoeff=None, diffusionGeomCoeff=None):
        coeff = None
        if self.order == 2 and var.rank == 0 and not boundaryConditions and _unconstrained(var):
            coeff = _face_values(self.nthCoeff, var.mesh, rank=0)
        if coeff is None:
            return super()._buildMatrix(var, SparseMatrix, boundaryConditions=boundaryConditions, dt=dt,
                                        transientGeomCoeff=transientGeomCoeff,
                                        diffusionGeomCoeff=diffusionGeomCoeff)
        mesh = var.mesh
        g = _face_geometry(mesh)
        if coeff.ndim:
            coeff = coeff[g.interior]
        c = -(coeff * g.areas / g.distances)  # FiPy's 'cell 1 diag'
        L = self._getMatrix(SparseMatrix=SparseMatrix, mesh=mesh, nonZerosPerRow=g.nonzeros_per_row)
        L.addAt(c, g.id1, g.id1)
        L.addAt(-c, g.id1, g.id2)
        L.addAt(-c, g.id2, g.id1)
        L.addAt(c, g.id2, g.id2)
        # FiPy adds the (zero) constraint diagonal.  Kept: without these triplets the
        # duplicates of the coupled matrix are summed in another order, and runs then
        # differ from FiPy's build in the last bits (measured: 1e-10 after 800 steps)
        L.addAt(g.zero_cells, g.cells, g.cells)
        return (var, L, np.zeros(mesh.numberOfCells))


class CentralDifferenceConvectionTerm(fp.CentralDifferenceConvectionTerm):
    """FiPy's CentralDifferenceConvectionTerm, built from numpy arrays for an unconstrained
    scalar variable (see :class:`DiffusionTerm`).

    The matrix is FiPy's central-difference stencil (weight 1/2 on either cell) for the
    face flux (u . n) A_f of a rank-1 face-field velocity, with the same products in the
    same order; other cases are FiPy's own build."""

    def _buildMatrix(self, var, SparseMatrix, boundaryConditions=(), dt=None,
                     transientGeomCoeff=None, diffusionGeomCoeff=None):
        u = None
        if var.rank == 0 and not boundaryConditions and _unconstrained(var):
            u = _face_values(self.coeff, var.mesh, rank=1)
        if u is None:
            if var.rank == 0 and _unconstrained(var):  # no constraint expressions (all zero)
                return FaceTerm._buildMatrix(self, var, SparseMatrix, boundaryConditions=boundaryConditions,
                                             dt=dt, transientGeomCoeff=transientGeomCoeff,
                                             diffusionGeomCoeff=diffusionGeomCoeff)
            return super()._buildMatrix(var, SparseMatrix, boundaryConditions=boundaryConditions, dt=dt,
                                        transientGeomCoeff=transientGeomCoeff,
                                        diffusionGeomCoeff=diffusionGeomCoeff)
        mesh = var.mesh
        g = _face_geometry(mesh)
        flux = (u[:, g.interior] * g.projections).sum(0)  # FiPy's geometric coefficient
        L = self._getMatrix(SparseMatrix=SparseMatrix, mesh=mesh, nonZerosPerRow=g.nonzeros_per_row)
        L.addAt(flux * 0.5, g.id1, g.id1)
        L.addAt(flux * 0.5, g.id1, g.id2)
        L.addAt(flux * -0.5, g.id2, g.id1)
        L.addAt(flux * -0.5, g.id2, g.id2)
        return (var, L, np.zeros(mesh.numberOfCells))


class CellCoefficient(fp.CellVariable):
    """A cell coefficient whose value a model sets from numpy each sweep."""


def face_variable(mesh, value=0.0, rank=0):
    return fp.FaceVariable(mesh=mesh, value=value, rank=rank)


class FaceDivergence:
    """``div_h F = (1/V_P) sum_f (F . n)_f A_f`` of a numpy face vector, on any FiPy mesh.

    The sums of FiPy's ``FaceVariable.divergence``, as one sparse product: FiPy
    evaluates each divergence variable through masked-array takes, which cost
    more than the rest of a 1D Newton update (FIPY_NOTES: operator-variable
    expressions are the cost of a 1D sweep).  Same numbers up to summation order."""

    def __init__(self, mesh):
        import scipy.sparse as sp
        ids = mesh.cellFaceIDs
        valid = ~np.ma.getmaskarray(ids)
        cells = np.broadcast_to(np.arange(mesh.numberOfCells), valid.shape)
        weights = np.asarray(mesh._cellToFaceOrientations) / np.asarray(mesh.cellVolumes)
        self.matrix = sp.csr_matrix((weights[valid], (cells[valid], np.asarray(ids)[valid])),
                                    shape=(mesh.numberOfCells, mesh.numberOfFaces))
        self.projections = np.asarray(mesh._orientedAreaProjections)

    def __call__(self, face_vector):
        return self.matrix @ np.sum(np.asarray(face_vector) * self.projections, axis=0)


def face_divergence(mesh):
    """The :class:`FaceDivergence` of ``mesh`` (built once per mesh)."""
    return _per_mesh(mesh, "_cavities_divergence", FaceDivergence)


class NewtonFlux:
    """The divergence of ``sum_k M_k(fields) grad mu_k - a c``, Newton-linearised.

    ``M_k grad mu_k ~ M_k* grad mu_k + sum_v dM_k/dv* grad mu_k* (v - v*)``: a
    :class:`~fipy.terms.diffusionTerm.DiffusionTerm` in each potential ``mu_k``,
    one central-difference convection term per field ``v`` with velocity
    ``u_v = sum_k dM_k/dv grad mu_k*``, and the explicit divergence of
    ``sum_v u_v v*`` (which cancels at convergence).  Face values are arithmetic
    means, as in the convection term, so the cancellation is exact.  An imposed
    advection velocity ``a`` of one field ``c`` (``advection=(name, face array)``)
    shares that field's convection term.  All coefficients are numpy arrays set in
    :meth:`update` (FIPY_NOTES: operator-variable expressions are the cost of a
    1D sweep).

    ``mobility(face_values) -> [(M_k, {name: dM_k/dname}), ...]``, one pair per
    potential, on numpy arrays of the fields' face values (a dict by name).
    """

    def __init__(self, fields, potentials, mobility, scale=1.0, newton=True, advection=None):
        self.fields, self.potentials, self.mobility = dict(fields), list(potentials), mobility
        self.scale, self.newton = scale, newton
        mesh = next(iter(self.fields.values())).mesh
        self.advected, adv = (None, None) if advection is None else advection
        self.advection = np.zeros((mesh.dim, mesh.numberOfFaces)) if adv is None else np.asarray(adv)
        self.M = [face_variable(mesh) for _ in self.potentials]
        self.velocity = {name: face_variable(mesh, rank=1) for name in self.fields}
        if self.advected is not None:
            self.velocity[self.advected].setValue(-self.advection)
        self.divergence = face_divergence(mesh)
        self.newton_source = CellCoefficient(mesh=mesh)  # div of the Newton flux, from numpy
        term = DiffusionTerm(coeff=self.M[0], var=self.potentials[0])
        for M, mu in zip(self.M[1:], self.potentials[1:]):
            term = term + DiffusionTerm(coeff=M, var=mu)
        for name, var in self.fields.items():
            if newton or name == self.advected:
                term = term + CentralDifferenceConvectionTerm(coeff=self.velocity[name], var=var)
        if newton:
            term = term - self.newton_source
        self.term = term

    def update(self):
        faces = {name: np.asarray(var.arithmeticFaceValue) for name, var in self.fields.items()}
        pairs = self.mobility(faces)
        grads = [np.asarray(mu.faceGrad) for mu in self.potentials] if self.newton else None
        u = {name: 0.0 for name in self.fields}
        for (M, dM), Mvar, k in zip(pairs, self.M, range(len(pairs))):
            Mvar.setValue(self.scale * M)
            if self.newton:
                for name, d in dM.items():
                    u[name] = u[name] + self.scale * d * grads[k]
        if not self.newton:
            return
        flux = 0.0
        for name, var in self.velocity.items():
            var.setValue(u[name] - (self.advection if name == self.advected else 0.0))
            flux = flux + u[name] * faces[name]
        self.newton_source.setValue(self.divergence(flux))


class NewtonMobilityFlux(NewtonFlux):
    """``div(M(phi) grad mu - a phi)``: one field, one potential (see :class:`NewtonFlux`);
    ``mobility(phi_face) -> (M, dM/dphi)``."""

    def __init__(self, phi, mu, mobility, scale=1.0, newton=True, advection=None):
        def pairs(faces):
            M, dM = mobility(faces["phi"])
            return [(M, {"phi": dM})]
        super().__init__({"phi": phi}, [mu], pairs, scale=scale, newton=newton,
                         advection=None if advection is None else ("phi", advection))


class _SparseBinaryTerm(_BinaryTerm):
    """FiPy's sum of two terms, assembled without the blocks that are zero.

    When a coupled system is assembled, FiPy builds every term of every equation once
    per coupled variable; a term that does not involve that variable returns a freshly
    allocated zero matrix, which is then added.  With five unknowns that is four zero
    matrices per term and sweep (about a quarter of a 1D sweep, measured in
    benchmarks/sweep_cost.py).  Here a child term that involves neither ``var`` nor an
    unassigned variable is skipped for ``var``; the assembled matrix and right-hand side
    are the same (tested: identical sweeps)."""

    def _buildAndAddMatrices(self, var, SparseMatrix, boundaryConditions=(), dt=None,
                             transientGeomCoeff=None, diffusionGeomCoeff=None, buildExplicitIfOther=True):
        if buildExplicitIfOther:  # explicit contributions of other variables are wanted: FiPy's way
            return _BinaryTerm._buildAndAddMatrices(self, var, SparseMatrix, boundaryConditions, dt,
                                                    transientGeomCoeff, diffusionGeomCoeff,
                                                    buildExplicitIfOther)
        matrix = self._getMatrix(SparseMatrix=SparseMatrix, mesh=var.mesh, var=var)
        RHSvector = 0
        for term in (self.term, self.other):
            involved = term._vars
            if all(v is not None for v in involved) and not any(v is var for v in involved):
                continue
            _, tmpMatrix, tmpRHSvector = term._buildAndAddMatrices(
                var, SparseMatrix, boundaryConditions=boundaryConditions, dt=dt,
                transientGeomCoeff=transientGeomCoeff, diffusionGeomCoeff=diffusionGeomCoeff,
                buildExplicitIfOther=buildExplicitIfOther)
            matrix += tmpMatrix
            RHSvector += tmpRHSvector
            term._buildCache(tmpMatrix, tmpRHSvector)
        return (var, matrix, RHSvector)


class _NumpyCellTerm:
    """Mixin for FiPy's cell terms (transient, sources): the build of a scalar
    variable's diagonal and right-hand side from the numpy values of the
    coefficient vectors.

    FiPy's non-inline build combines them as operator variables (a product, an
    index, a sum, each a new variable and class), about 2 ms per term and sweep,
    most of the rest of a 1D sweep.  The arithmetic here is FiPy's, on arrays:
    b += old coeff_old / dt + coeff_b, diagonal coeff_new / dt + coeff_diag."""

    def _calcCoeffVectors_(self, var, transientGeomCoeff=None, diffusionGeomCoeff=None):
        """FiPy's ``CellTerm._calcCoeffVectors_`` (the four coefficient vectors, geometric
        coefficient times weight, as operator variables), keeping the factors of each
        product for :meth:`_coeff_values`."""
        coeff = self._getGeomCoeff(var)
        weight = self._getWeight(var, transientGeomCoeff, diffusionGeomCoeff)
        old = coeff.old if hasattr(coeff, 'old') else coeff
        factors = {'diagonal': (coeff, weight['diagonal']), 'old value': (old, weight['old value']),
                   'b vector': (coeff, weight['b vector']), 'new value': (coeff, weight['new value'])}
        self.coeffVectors = {key: a * w for key, (a, w) in factors.items()}
        self._coeff_factors = {key: (a, w if isinstance(w, _Variable) else numerix.array(w))
                               for key, (a, w) in factors.items()}

    def _coeff_values(self, coeffVectors):
        """The values of ``coeffVectors``: FiPy's products (a * w of the factors' values),
        each factor evaluated once.  FiPy evaluates each product as an operator variable, and
        the geometric coefficient, which FiPy never caches, once per product: about 0.15 ms
        per term and sweep.  Anything but plain arrays is left to FiPy."""
        factors = getattr(self, "_coeff_factors", None)
        if not _numpy_builds or factors is None or coeffVectors is not self.coeffVectors:
            return {key: np.asarray(value, dtype=float) for key, value in coeffVectors.items()}
        values = {}
        for a, w in factors.values():
            for f in (a, w):
                if id(f) not in values:
                    values[id(f)] = f.value if isinstance(f, _Variable) else f
        if not all(type(v) is _NDARRAY for v in values.values()):
            return {key: np.asarray(value, dtype=float) for key, value in coeffVectors.items()}
        return {key: np.asarray(values[id(a)] * values[id(w)], dtype=float) for key, (a, w) in factors.items()}

    def _buildMatrixNoInline_(self, L, oldArray, b, dt, coeffVectors):
        if oldArray.rank != 0:
            return super()._buildMatrixNoInline_(L, oldArray, b, dt, coeffVectors)
        n = oldArray.shape[-1]
        c = {key: v if v.shape == (n,) else np.broadcast_to(v, (n,))
             for key, v in self._coeff_values(coeffVectors).items()}
        b += np.asarray(oldArray.value) * c["old value"] / dt
        b += c["b vector"]
        ids = np.arange(n)
        L.addAt(c["new value"] / dt + c["diagonal"], ids, ids)


_NUMPY_CELL_TERM_CLASSES = {}


def _numpy_cell_term_class(cls):
    if cls not in _NUMPY_CELL_TERM_CLASSES:
        _NUMPY_CELL_TERM_CLASSES[cls] = type(cls.__name__, (_NumpyCellTerm, cls), {})
    return _NUMPY_CELL_TERM_CLASSES[cls]


_OFFSET_MATRIX_CLASSES = {}


class _CoupledTerm(_CoupledBinaryTerm):
    """FiPy's coupled equations, with each offset matrix class made once.

    FiPy's ``OffsetSparseMatrix`` defines a new class on every call, and the coupled build
    calls it once per block and sweep (31 class definitions per sweep of the five-unknown
    model, about 7 % of it).  The class depends only on its arguments, so it is kept."""

    def _offsetMatrix(self, SparseMatrix, equationIndex=0, varIndex=0):
        if not _numpy_builds:  # within fipys_own_builds()
            return super()._offsetMatrix(SparseMatrix, equationIndex, varIndex)
        key = (SparseMatrix, len(self._vars), len(self._uncoupledTerms), equationIndex, varIndex)
        if key not in _OFFSET_MATRIX_CLASSES:
            _OFFSET_MATRIX_CLASSES[key] = super()._offsetMatrix(SparseMatrix, equationIndex, varIndex)
        return _OFFSET_MATRIX_CLASSES[key]


def couple(*equations, variables, sparse=True):
    """``eq_1 & eq_2 & ...`` solved for ``variables`` (in the same order: variable i
    is the diagonal block of equation i).

    FiPy pairs an equation without a TransientTerm or a DiffusionTerm in a free
    variable with one taken from a ``set`` of variables, whose order depends on memory
    addresses: the block order, hence the LU's rounding, then changed from one process
    to the next, and runs that cross thresholds (sweep counts, accepted steps) were not
    reproducible.  Fixing the order makes them bit-for-bit reproducible.

    With ``sparse`` every sum inside is assembled as a :class:`_SparseBinaryTerm` (same
    matrices, fewer zero blocks), every cell term builds from numpy values
    (:class:`_NumpyCellTerm`, same numbers) and the offset matrix classes are made once
    (:class:`_CoupledTerm`)."""
    if len(variables) != len(equations):
        raise ValueError("one variable per equation")
    coupled = equations[0]
    for eq in equations[1:]:
        coupled = coupled & eq
    coupled._internalVars = list(variables)
    if sparse:
        if type(coupled) is _CoupledBinaryTerm:
            coupled.__class__ = _CoupledTerm
        stack, seen = [coupled], set()
        while stack:
            node = stack.pop()
            if id(node) in seen:
                continue
            seen.add(id(node))
            if type(node) is _BinaryTerm:
                node.__class__ = _SparseBinaryTerm
            elif isinstance(node, CellTerm) and not isinstance(node, _NumpyCellTerm):
                node.__class__ = _numpy_cell_term_class(type(node))
            stack.extend(getattr(node, "_uncoupledTerms", ()))
            stack.extend(t for t in (getattr(node, "term", None), getattr(node, "other", None))
                         if isinstance(t, _Term))
    return coupled

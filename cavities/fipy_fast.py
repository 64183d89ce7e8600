"""Faster FiPy builds for 1D split Cahn-Hilliard systems: every override of FiPy's private
code in the package, in one place, pinned to :data:`SUPPORTED_VERSIONS` and switched on
explicitly (:func:`enable`; the runner calls :func:`from_environment` before it builds a
model), never by import.

FiPy's Python assembly, not the LU, is the cost of a 1D sweep (docs/performance.md,
``benchmarks/sweep_cost.py``).  What is here, each giving FiPy's numbers (tested,
``tests/test_terms.py``):

* value handling: :func:`_make_value`, :func:`_global_to_local_value` and the 1D face gradient
  :func:`_face_grad_value`, installed on FiPy's ``Variable``, ``MeshVariable`` and
  ``_FaceGradVariable`` while on;
* :class:`DiffusionTerm` and :class:`CentralDifferenceConvectionTerm`: FiPy's terms, built
  from numpy arrays for unconstrained scalar variables;
* the coupled assembly (:func:`speed_up`): sparse sums, numpy cell terms, offset matrix
  classes made once;
* the LU solver's matrix (:class:`LinearLUSolver`): entries collected as triplets, one CSR
  matrix when read, instead of a CSR sum per ``addAt`` and per term.

With the builds off (``CAVITIES_FIPY=stock``, :func:`disable`, or an unsupported FiPy) every
class here runs FiPy's own code: the results are FiPy's (to the last bits of the summation
order), only slower.
"""
from __future__ import annotations

import contextlib
import os
import warnings

import numpy as np
import fipy as fp
import scipy.sparse as sp
from fipy.matrices.scipyMatrix import _ScipyMatrix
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

from . import linalg
from .faces import face_geometry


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
    g = face_geometry(self.mesh)
    value = var.value if g.gradient_in_numpy and var.rank == 0 else None
    if type(value) is not _NDARRAY or var.arithmeticFaceValue.constraints:  # (not: e.g. units)
        return self._fipy_calc_value_no_inline()
    N = (value[g.all_id2] - value[g.all_id1]) / g.all_distances
    return g.normals * N[np.newaxis]


#: the FiPy versions the overrides below were written for and tested on (tests/test_terms.py,
#: tests/test_fipy_fast.py); on any other version :func:`enable` leaves FiPy alone
SUPPORTED_VERSIONS = ("4.0.3",)

#: "fast": every override below; "fipy-builds": FiPy's own face-term builds and value handling
#: (:func:`fipys_own_builds`, for bit-for-bit comparisons); "off": FiPy's own code throughout
_mode = "off"
_warned = False


def supported(version=None):
    return (fp.__version__ if version is None else version) in SUPPORTED_VERSIONS


def active():
    """Whether the faster builds are on (:func:`enable`)."""
    return _mode == "fast"


def shortcuts_on():
    """Whether the shortcuts that stay on within :func:`fipys_own_builds` (the zero-constraint
    shortcut, the sparse coupled assembly, the numpy cell-term arithmetic, the triplet matrix)
    are on: off only in FiPy's own code throughout (stock mode)."""
    return _mode != "off"


def _install():
    if not hasattr(_Variable, "_fipy_make_value"):
        _Variable._fipy_make_value = _Variable._makeValue
        _MeshVariable._fipy_global_to_local_value = _MeshVariable._globalToLocalValue
        _FaceGradVariable._fipy_calc_value_no_inline = _FaceGradVariable._calcValueNoInline
    _Variable._makeValue = _make_value
    _MeshVariable._globalToLocalValue = _global_to_local_value
    _FaceGradVariable._calcValueNoInline = _face_grad_value


def _uninstall():
    if hasattr(_Variable, "_fipy_make_value"):
        _Variable._makeValue = _Variable._fipy_make_value
        _MeshVariable._globalToLocalValue = _MeshVariable._fipy_global_to_local_value
        _FaceGradVariable._calcValueNoInline = _FaceGradVariable._fipy_calc_value_no_inline


def enable():
    """Switch the faster builds on, if this FiPy is one of :data:`SUPPORTED_VERSIONS`
    (otherwise one warning, and FiPy's own code runs); returns whether they are on.  Models
    built while they are on get the sparse coupled assembly (:func:`speed_up`)."""
    global _mode, _warned
    if not supported():
        if not _warned:
            warnings.warn(f"cavities: FiPy {fp.__version__} is not one of the versions the faster builds "
                          f"were tested on ({', '.join(SUPPORTED_VERSIONS)}); running FiPy's own code "
                          "(the same results, slower)", RuntimeWarning, stacklevel=2)
            _warned = True
        return False
    _install()
    _mode = "fast"
    return True


def disable():
    """FiPy's own code throughout (also for models built while the faster builds were on)."""
    global _mode
    _uninstall()
    _mode = "off"


#: environment variable that selects FiPy's own code for runs (``stock``) instead of the faster
#: builds (``fast``, the default)
ENVIRONMENT = "CAVITIES_FIPY"


def from_environment():
    """:func:`enable`, unless ``CAVITIES_FIPY=stock`` asks for FiPy's own code (then
    :func:`disable`); returns whether the faster builds are on.  Called by the runner before
    a model is built."""
    choice = os.environ.get(ENVIRONMENT, "fast")
    if choice not in ("fast", "stock"):
        from .parameters import ParameterError
        raise ParameterError(f"{ENVIRONMENT} = {choice!r} is not allowed; allowed: fast, stock")
    if choice == "stock":
        disable()
        return False
    return enable()


@contextlib.contextmanager
def stock():
    """Within: FiPy's own code throughout; the previous mode afterwards."""
    before = _mode
    disable()
    try:
        yield
    finally:
        if before == "fast":
            enable()


@contextlib.contextmanager
def fipys_own_builds():
    """Within: FiPy's own face-term builds, ``_makeValue``, ``_globalToLocalValue``, face
    gradients, cell-term coefficient values and offset matrix classes (the zero-constraint
    shortcut, the sparse sums and the numpy cell-term arithmetic stay, so that the sweeps can
    be compared bit for bit); for comparisons (tests, benchmarks/sweep_cost.py)."""
    global _mode
    before = _mode
    _uninstall()
    _mode = "fipy-builds"
    try:
        yield
    finally:
        _mode = before
        if before == "fast":
            _install()


def _unconstrained(var):
    """True when neither the face values nor the face gradients of ``var`` have constraints
    (the lists FiPy's constraint masks are made from; reading a mask itself re-registers
    every face constraint with it, which would grow with each build)."""
    return not (var.arithmeticFaceValue.constraints or var.faceGrad.constraints)


def _face_values(coeff, mesh, rank):
    """The numpy values of a face coefficient of the given rank, or None when it is not a
    plain face field (or a scalar, for rank 0) that the numpy builds below can take.  A
    value with physical units is left to FiPy, which puts its number in the coefficient's
    own unit into the matrix (numpy would take it in SI units)."""
    if not active():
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
        if shortcuts_on() and var.rank == 0 and _unconstrained(var):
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
        g = face_geometry(mesh)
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
            if shortcuts_on() and var.rank == 0 and _unconstrained(var):  # no constraint expressions (all zero)
                return FaceTerm._buildMatrix(self, var, SparseMatrix, boundaryConditions=boundaryConditions,
                                             dt=dt, transientGeomCoeff=transientGeomCoeff,
                                             diffusionGeomCoeff=diffusionGeomCoeff)
            return super()._buildMatrix(var, SparseMatrix, boundaryConditions=boundaryConditions, dt=dt,
                                        transientGeomCoeff=transientGeomCoeff,
                                        diffusionGeomCoeff=diffusionGeomCoeff)
        mesh = var.mesh
        g = face_geometry(mesh)
        flux = (u[:, g.interior] * g.projections).sum(0)  # FiPy's geometric coefficient
        L = self._getMatrix(SparseMatrix=SparseMatrix, mesh=mesh, nonZerosPerRow=g.nonzeros_per_row)
        L.addAt(flux * 0.5, g.id1, g.id1)
        L.addAt(flux * 0.5, g.id1, g.id2)
        L.addAt(flux * -0.5, g.id2, g.id1)
        L.addAt(flux * -0.5, g.id2, g.id2)
        return (var, L, np.zeros(mesh.numberOfCells))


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
        if buildExplicitIfOther or not shortcuts_on():  # explicit contributions of other variables: FiPy's way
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
        if not active() or factors is None or coeffVectors is not self.coeffVectors:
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
        if oldArray.rank != 0 or not shortcuts_on():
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
        if not active():  # within fipys_own_builds(), or FiPy's own code
            return super()._offsetMatrix(SparseMatrix, equationIndex, varIndex)
        key = (SparseMatrix, len(self._vars), len(self._uncoupledTerms), equationIndex, varIndex)
        if key not in _OFFSET_MATRIX_CLASSES:
            _OFFSET_MATRIX_CLASSES[key] = super()._offsetMatrix(SparseMatrix, equationIndex, varIndex)
        return _OFFSET_MATRIX_CLASSES[key]


def speed_up(coupled):
    """Give the coupled equations ``coupled`` (and every term inside) the sparse assembly:
    each sum a :class:`_SparseBinaryTerm` (same matrices, fewer zero blocks), each cell term
    the numpy build (:class:`_NumpyCellTerm`, same numbers), the offset matrix classes made
    once (:class:`_CoupledTerm`).  Each of them runs FiPy's own code when the faster builds
    are off, so a model built with them stays usable in stock mode."""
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


# -- the LU solver's matrix ------------------------------------------------------------
_TRIPLET_MATRIX_CLASSES = {}


def triplet_matrix_class(base):
    """``base`` (a SciPy mesh matrix class) that collects its entries as triplets.

    FiPy builds one matrix per term and variable and adds them up: every
    ``addAt`` and every ``+=`` of two term matrices is a SciPy CSR sum, about
    250 per sweep of the three-phase model, each dominated by SciPy's per-call
    overhead rather than by its size.  Here ``addAt`` and ``+=`` only append
    (values, rows, columns) to a list, and the list becomes one CSR matrix, with
    duplicates summed, when the matrix is read (by the solver, or by any FiPy
    operation this class does not defer).  ``zeroEntries`` starts an empty
    matrix instead of writing zeros into the stored pattern.  The matrix holds
    the same entries (sums of the same numbers, in another order), and the same pattern: the
    entries that sum to zero are dropped, as SciPy's CSR sums in FiPy's own assembly drop them.
    (Kept, they made the pattern depend on the model's history: a model's first assembly held
    none, later ones the zero Newton couplings of cells without tension, and the LU's
    fill-reducing ordering follows the pattern, so a run resumed in a fresh model differed from
    the uninterrupted one in the last bits: 1e-9 after 150 steps of a formation run.)
    """
    if base not in _TRIPLET_MATRIX_CLASSES:
        class TripletMatrix(base):
            # _csr: the assembled part (None: empty); _pending: (values, rows, cols) to add
            @property
            def matrix(self):
                pending, self._pending = self._pending, []
                if pending:
                    data, rows, cols = (np.concatenate(a) for a in zip(*pending))
                    added = sp.csr_matrix((data, (rows, cols)), shape=self._dims)
                    added.eliminate_zeros()  # as FiPy's CSR sums do: see the class's docstring
                    self._csr = added if self._csr is None else self._csr + added
                elif self._csr is None:
                    self._csr = sp.csr_matrix(self._dims)
                return self._csr

            @matrix.setter
            def matrix(self, value):
                self._csr, self._pending, self._dims = value, [], value.shape

            @matrix.deleter
            def matrix(self):
                self._csr, self._pending = None, []

            @property
            def _shape(self):
                return self._dims

            def addAt(self, vector, id1, id2):
                vector, id1, id2 = (np.asarray(a).ravel() for a in (vector, id1, id2))
                assert len(id1) == len(id2) == len(vector)
                self._pending.append((vector.astype(float, copy=False), id1, id2))

            def _iadd(self, other, sign=1):
                if not isinstance(other, TripletMatrix) or other._dims != self._dims:
                    return super()._iadd(other, sign)
                csr, pending = other._csr, list(other._pending)  # a snapshot: other may be self
                if csr is not None and csr.nnz:
                    coo = csr.tocoo()
                    self._pending.append((sign * coo.data, coo.row, coo.col))
                self._pending.extend(pending if sign == 1 else [(sign * v, r, c) for v, r, c in pending])
                return self

            def zeroEntries(self):
                self._csr, self._pending = None, []

        TripletMatrix.__name__ = f"Triplet{base.__name__}"
        _TRIPLET_MATRIX_CLASSES[base] = TripletMatrix
    return _TRIPLET_MATRIX_CLASSES[base]


class LinearLUSolver(fp.LinearLUSolver):
    """FiPy's LU solver; with the SciPy suite, unless in stock mode, its matrices collect
    their entries as triplets (:func:`triplet_matrix_class`), otherwise FiPy's own."""

    @property
    def _matrixClass(self):
        base = super()._matrixClass
        return triplet_matrix_class(base) if shortcuts_on() and issubclass(base, _ScipyMatrix) else base


class SymmetricOrderLUSolver(LinearLUSolver):
    """LU for meshes of dimension > 1 (:func:`cavities.linalg.symmetric_order_lu`): FiPy's solve
    (scaled by the largest diagonal entry, iterative refinement to the tolerance) with a
    symmetric fill-reducing ordering and diagonal pivots instead of COLAMD with partial
    pivoting.  In stock mode FiPy's own LU runs."""

    def _solve_(self, L, x, b):
        if not shortcuts_on():
            return super()._solve_(L, x, b)
        maxdiag = max(numerix.absolute(L.diagonal()))
        L, b = L * (1 / maxdiag), b * (1 / maxdiag)
        tolerance_scale, _ = self._adaptTolerance(L, x, b)
        LU = linalg.symmetric_order_lu(L)
        for iteration in range(min(self.iterations, 10)):
            residual_vector, residual = self._residualVectorAndNorm(L, x, b)
            if residual <= self.tolerance * tolerance_scale:
                break
            x[:] = x - LU.solve(residual_vector)
        self._setConvergence(suite="scipy", code=0, iterations=iteration + 1, residual=residual)
        self.convergence.warn()
        return x


class SchurAMGSolver(LinearLUSolver):
    """FiPy's solver interface to :class:`cavities.linalg.SchurAMG`, GMRES on the exact Schur
    complement of a coupled Cahn-Hilliard pair with a factored AMG preconditioner
    (``--solver schur-amg``); any other system, and a solve GMRES does not converge on, is solved
    by :class:`SymmetricOrderLUSolver` (and so are the next ``lu_after_failure`` solves: none,
    since the restarts made failures rare; ``stats`` counts them).  ``rtol``, ``restart``,
    ``maxiter`` and ``reuse`` are the algorithm's (set per solver).  In stock mode FiPy's LU."""

    rtol, restart, maxiter, reuse = (linalg.SchurAMG.rtol, linalg.SchurAMG.restart, linalg.SchurAMG.maxiter,
                                     linalg.SchurAMG.reuse)
    #: after a solve GMRES did not converge on, this many solves go straight to LU
    lu_after_failure = 0

    def _solve_(self, L, x, b):
        if not shortcuts_on():
            return super()._solve_(L, x, b)
        A = L.matrix.tocsr() if hasattr(L, "matrix") else sp.csr_matrix(L)
        blocks = linalg.cahn_hilliard_blocks(A)
        self.stats = getattr(self, "stats", {"solves": 0, "iterations": 0, "lu_fallbacks": 0, "lu_direct": 0})
        self.stats["solves"] += 1
        if blocks is None:
            return SymmetricOrderLUSolver._solve_(self, L, x, b)
        if getattr(self, "_lu_solves_left", 0) > 0:
            self._lu_solves_left -= 1
            self.stats["lu_direct"] += 1
            return SymmetricOrderLUSolver._solve_(self, L, x, b)
        schur = getattr(self, "_schur", None)
        if schur is None:
            schur = self._schur = linalg.SchurAMG()
        schur.rtol, schur.restart, schur.maxiter, schur.reuse = self.rtol, self.restart, self.maxiter, self.reuse
        solved, iterations, residual = schur.solve(blocks, x, b)
        self.stats["iterations"] += iterations
        if solved is None:  # far inside the spinodal at a large step the preconditioner is poor: LU,
            self.stats["lu_fallbacks"] += 1  # and LU for the next solves too before GMRES is tried again
            self._lu_solves_left = self.lu_after_failure
            return SymmetricOrderLUSolver._solve_(self, L, x, b)
        self._setConvergence(suite="scipy", code=0, iterations=iterations, residual=residual)
        return solved


class ExtendedSystemSolver(LinearLUSolver):
    """FiPy's solver interface for a coupled FiPy system that a model extends by unknowns and
    equations of its own (the 2D solid's displacement, face velocities and pore potential):
    ``_solve_`` hands FiPy's assembled matrix (CSR), start vector and right-hand side to
    ``extension(A, x, b)``, which solves the whole Newton system and returns FiPy's part of the
    solution.  One linear system per sweep, FiPy's terms assembled by FiPy.  In stock mode too
    (FiPy's matrices are SciPy matrices either way)."""

    extension = None

    def _solve_(self, L, x, b):
        A = L.matrix.tocsr() if hasattr(L, "matrix") else sp.csr_matrix(L)
        x[:] = self.extension(A, np.asarray(x), np.asarray(b))
        self._setConvergence(suite="scipy", code=0, iterations=1, residual=0.0)
        return x

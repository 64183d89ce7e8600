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


class CapillaryPotential:
    """``-Gamma [(1 - phi) lap phi + (1/2)|grad phi|^2]``, Newton-linearised in phi.

    The gradient part of mu_g in (2.47) and of Psi in (2.49) (each is Psi_alpha
    plus the Korteweg stress K_xx of (2.45) for two phases).  Written as
    T(phi) = div((1-phi) grad phi) + (3/2)|grad phi|^2 and discretised with

        |grad phi|^2 ~ G(phi) = div_h(phi_f grad_f phi) - phi lap_h phi
                              = sum_f (A_f d_f / 2V) (grad_f phi . n_f)^2,

    a face average of squared face gradients, whose Jacobian FiPy terms express
    exactly: 2 [div(d grad_f phi*) - d lap_h phi*] (central convection + source).
    So the linearisation about phi*,

        div((1-phi*)_f grad d) + 2 div(d grad_f phi*) - 3 d lap_h phi*,   d = phi - phi*,

    is the exact Jacobian of the discrete operator and the sweeps converge
    quadratically; the explicit remainder R = T(phi*) - L(phi*) makes a converged
    sweep solve T exactly.  (Lagging the coefficients instead stalls the sweeps
    at updates ~1e-5 once interfaces form.)
    """

    def __init__(self, phi, Gamma, newton=True, source=None):
        """``source``: an existing cell coefficient of a NewtonSourceTerm in phi in
        the same equation, to which the Newton source of this term is added
        (one matrix term fewer per sweep); by default this term makes its own."""
        mesh = phi.mesh
        self.phi, self.Gamma, self.newton = phi, float(Gamma), newton
        self.coeff = face_variable(mesh)
        self.velocity = face_variable(mesh, rank=1)
        self._own_source = source is None
        self.source = CellCoefficient(mesh=mesh) if source is None else source
        self.remainder = CellCoefficient(mesh=mesh)
        self.divergence = face_divergence(mesh)
        self.term = -DiffusionTerm(coeff=self.coeff, var=phi) - self.remainder
        if newton:
            self.term = self.term - CentralDifferenceConvectionTerm(coeff=self.velocity, var=phi)
            if self._own_source:
                self.term = self.term - NewtonSourceTerm(coeff=self.source, var=phi)

    def update(self):
        G, phi = self.Gamma, np.asarray(self.phi.value)
        face, grad = np.asarray(self.phi.arithmeticFaceValue), np.asarray(self.phi.faceGrad)
        self.coeff.setValue(G * (1.0 - face))
        lap, div_phi_grad = self.divergence(grad), self.divergence(face * grad)
        if not self.newton:  # Picard: lagged coefficient and lagged |grad phi|^2
            self.remainder.setValue(1.5 * G * (div_phi_grad - phi * lap))
            return
        self.velocity.setValue(2.0 * G * grad)
        if self._own_source:
            self.source.setValue(-3.0 * G * lap)
        else:  # the owner has set its own part of the coefficient this sweep
            self.source.setValue(np.asarray(self.source.value) + 3.0 * G * lap)
        # R = (3/2) G(phi*) - 2 div(phi* grad phi*) + 3 phi* lap phi*
        self.remainder.setValue(G * (-0.5 * div_phi_grad + 1.5 * phi * lap))


class GradientPotentials:
    """Gradient parts of several chemical potentials, each a bilinear form

        T = sum L[f, g] f lap_h g + sum B[f, g] B_h(f, g)

    in the unknowns (see :func:`cavities.physics.gradient_forms`), discretised with
    ``lap_h g = div_h(grad_f g)`` and ``B_h(f, g) = div_h(f_f grad_f g) - f lap_h g``,
    the face sum ``sum_f (A_f d_f / 2V)(grad_f f)(grad_f g)``, symmetric in f, g and
    the discrete ``grad f . grad g``.  Its exact Newton linearisation is made of FiPy
    terms only, per unknown v: a DiffusionTerm, a central-difference convection term
    and a source, using

        d[f lap g] = df lap g* + div(f*_f grad dg) - div(dg_f grad f*) + dg lap f*,
        d B(f, g)  = div(df_f grad g*) - df lap g* + div(dg_f grad f*) - dg lap f*,

    and the explicit remainder ``R = T(*) - L(*)``, so that a converged sweep solves
    the discrete T exactly (the two-field :class:`CapillaryPotential` is the case
    of one unknown).  The quantities shared by the potentials (face values, face
    gradients, laplacians and div(f_f grad g)) are evaluated once per sweep.

    ``sources[name][v]``: the cell coefficient of an existing NewtonSourceTerm in v
    of potential ``name``'s equation, to which this term's source is added (the
    owner sets its own part first, each sweep).  ``scale`` multiplies every form (1/L*^2
    on a piston-mapped mesh), as :class:`NewtonFlux`'s ``scale`` does its mobilities.
    """

    def __init__(self, unknowns, forms, sources, scale=1.0):
        self.unknowns = dict(unknowns)
        self.forms = dict(forms)
        self.scale = scale
        self.sources = sources
        mesh = next(iter(self.unknowns.values())).mesh
        names = list(self.unknowns)
        self.divergence = face_divergence(mesh)
        # div(f_f grad g) only for the pairs of the B forms (B is symmetric: one order each)
        self._pairs = sorted({key for _, B in self.forms.values() for key in B})
        self.D, self.U, self.R, self.terms, self.values = {}, {}, {}, {}, {}
        for name in self.forms:
            self.D[name] = {v: face_variable(mesh) for v in names}
            self.U[name] = {v: face_variable(mesh, rank=1) for v in names}
            self.R[name] = CellCoefficient(mesh=mesh)
            term = self.R[name]
            for v, var in self.unknowns.items():
                term = (DiffusionTerm(coeff=self.D[name][v], var=var)
                        + CentralDifferenceConvectionTerm(coeff=self.U[name][v], var=var) + term)
            self.terms[name] = term

    def update(self):
        u = {v: np.asarray(var.value) for v, var in self.unknowns.items()}
        uf = {v: np.asarray(var.arithmeticFaceValue) for v, var in self.unknowns.items()}
        grad = {v: np.asarray(var.faceGrad) for v, var in self.unknowns.items()}
        lap = {g: self.divergence(grad[g]) for g in u}
        div = {(f, g): self.divergence(uf[f] * grad[g]) for f, g in self._pairs}
        for name, (L, B) in self.forms.items():
            D = {v: 0.0 for v in u}
            U = {v: 0.0 for v in u}
            S = {v: 0.0 for v in u}
            T = 0.0
            for (f, g), c in L.items():
                c = self.scale * c
                if f == "1":
                    D[g] = D[g] + c
                    T = T + c * lap[g]
                    continue
                S[f] = S[f] + c * lap[g]
                D[g] = D[g] + c * uf[f]
                U[g] = U[g] - c * grad[f]
                S[g] = S[g] + c * lap[f]
                T = T + c * u[f] * lap[g]
            for (f, g), c in B.items():
                c = self.scale * c
                U[f] = U[f] + c * grad[g]
                S[f] = S[f] - c * lap[g]
                U[g] = U[g] + c * grad[f]
                S[g] = S[g] - c * lap[f]
                T = T + c * (div[(f, g)] - u[f] * lap[g])
            # the linear part at the current iterate: div(sum_v D_v grad v + U_v v_f) + sum_v S_v v
            lin = self.divergence(sum(D[v] * grad[v] + U[v] * uf[v] for v in u)) + sum(S[v] * u[v] for v in u)
            self.R[name].setValue(T - lin)
            self.values[name] = T
            for v in u:
                self.D[name][v].setValue(D[v])
                self.U[name][v].setValue(U[v])
                src = self.sources[name][v]
                src.setValue(np.asarray(src.value) + S[v])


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

"""FiPy building blocks for Newton-linearised split Cahn-Hilliard equations (the science
terms; FiPy's faster builds are :mod:`cavities.fipy_fast`).

Two facts of FiPy 4.0.3, measured (docs/numerics.md, docs/performance.md), shape this module:

* FiPy's :class:`~fipy.terms.implicitSourceTerm.ImplicitSourceTerm` puts a
  coefficient in the matrix only where its sign strengthens the diagonal and
  lags it elsewhere; inside a spinodal, or in an off-diagonal block, that turns
  Newton's method into a slow fixed-point iteration.  :class:`NewtonSourceTerm`
  is always implicit.
* Linearising the mobility as well (a convection term in the evolved variable
  with velocity M'(phi) grad mu) restores quadratic convergence of the sweeps.
"""
from __future__ import annotations

import numpy as np
import fipy as fp
from fipy.tools import numerix

from . import fipy_fast
from .faces import per_mesh
# FiPy's DiffusionTerm and CentralDifferenceConvectionTerm, with the faster builds when they are on
from .fipy_fast import CentralDifferenceConvectionTerm, DiffusionTerm  # noqa: F401


class NewtonSourceTerm(fp.ImplicitSourceTerm):
    """``coeff * var`` always in the matrix, whatever the sign of ``coeff``."""

    def _getWeight(self, var, transientGeomCoeff=None, diffusionGeomCoeff=None):
        zeros = numerix.zeros(var.shape, "d")
        return {"diagonal": numerix.ones(var.shape, "d"), "old value": zeros,
                "b vector": zeros, "new value": zeros}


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
    return per_mesh(mesh, "_cavities_divergence", FaceDivergence)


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

    ``interior_only``: the Newton part on interior faces only.  Where a potential is fixed
    on a boundary (a Dirichlet pressure) its face gradient there is not zero, but FiPy's
    convection term has no flux through an exterior face of an unconstrained field, so the
    implicit and explicit Newton parts would not cancel there; with this flag the boundary
    faces keep the mobility of the last iterate (a Picard step on those faces only).
    """

    def __init__(self, fields, potentials, mobility, factor=1.0, newton=True, advection=None,
                 interior_only=False):
        self.fields, self.potentials, self.mobility = dict(fields), list(potentials), mobility
        self.factor, self.newton = factor, newton
        mesh = next(iter(self.fields.values())).mesh
        self.newton_faces = np.asarray(mesh.interiorFaces, float) if interior_only else 1.0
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
            Mvar.setValue(self.factor * M)
            if self.newton:
                for name, d in dM.items():
                    u[name] = u[name] + self.factor * d * grads[k] * self.newton_faces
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

    def __init__(self, phi, mu, mobility, factor=1.0, newton=True, advection=None):
        def pairs(faces):
            M, dM = mobility(faces["phi"])
            return [(M, {"phi": dM})]
        super().__init__({"phi": phi}, [mu], pairs, factor=factor, newton=newton,
                         advection=None if advection is None else ("phi", advection))


def couple(*equations, variables, sparse=True):
    """``eq_1 & eq_2 & ...`` solved for ``variables`` (in the same order: variable i
    is the diagonal block of equation i).

    FiPy pairs an equation without a TransientTerm or a DiffusionTerm in a free
    variable with one taken from a ``set`` of variables, whose order depends on memory
    addresses: the block order, hence the LU's rounding, then changed from one process
    to the next, and runs that cross thresholds (sweep counts, accepted steps) were not
    reproducible.  Fixing the order makes them bit-for-bit reproducible.

    With ``sparse``, unless FiPy's own code runs throughout (stock mode), the coupled
    system gets the sparse assembly (:func:`cavities.fipy_fast.speed_up`: same matrices,
    fewer zero blocks)."""
    if len(variables) != len(equations):
        raise ValueError("one variable per equation")
    coupled = equations[0]
    for eq in equations[1:]:
        coupled = coupled & eq
    coupled._internalVars = list(variables)
    if sparse and fipy_fast.shortcuts_on():
        fipy_fast.speed_up(coupled)
    return coupled

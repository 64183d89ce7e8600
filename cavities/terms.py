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

import numpy as np
import fipy as fp
from fipy.tools import numerix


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


class NewtonMobilityFlux:
    """The divergence of ``M(phi) grad mu - a phi``, Newton-linearised in (phi, mu).

    ``M(phi) grad mu ~ M(phi*) grad mu + M'(phi*) grad mu* (phi - phi*)``:
    a :class:`~fipy.terms.diffusionTerm.DiffusionTerm` in ``mu`` plus a central
    difference convection term in ``phi`` with velocity ``u = M'(phi*) grad mu*``,
    minus its value at ``phi*`` (which cancels at convergence).  Face values are
    arithmetic means, as in the convection term, so the cancellation is exact.
    An imposed advection velocity ``a`` (a rank-1 face array, e.g. Q0 e_x on
    interior faces) shares the same convection term, so the pair costs one
    matrix term.  All coefficients are numpy arrays set in :meth:`update`
    (FIPY_NOTES: operator-variable expressions are the cost of a 1D sweep).

    ``mobility(phi_face) -> (M, dM/dphi)`` works on numpy arrays.
    """

    def __init__(self, phi, mu, mobility, scale=1.0, newton=True, advection=None):
        self.phi, self.mu, self.mobility, self.scale = phi, mu, mobility, scale
        mesh = phi.mesh
        self.newton = newton
        self.advection = (np.zeros((mesh.dim, mesh.numberOfFaces)) if advection is None
                          else np.asarray(advection))
        self.M = face_variable(mesh)
        self.velocity = face_variable(mesh, rank=1, value=-self.advection)
        self.newton_flux = face_variable(mesh, rank=1)
        self.term = (fp.DiffusionTerm(coeff=self.M, var=mu)
                     + fp.CentralDifferenceConvectionTerm(coeff=self.velocity, var=phi))
        if newton:
            self.term = self.term - self.newton_flux.divergence

    def update(self):
        phi_f = np.asarray(self.phi.arithmeticFaceValue)
        M, dM = self.mobility(phi_f)
        self.M.setValue(self.scale * M)
        if self.newton:
            u = self.scale * dM * np.asarray(self.mu.faceGrad)
            self.velocity.setValue(u - self.advection)
            self.newton_flux.setValue(u * phi_f)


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
        self._lap = phi.faceGrad.divergence
        self._div_phi_grad = (phi.arithmeticFaceValue * phi.faceGrad).divergence
        self.term = -fp.DiffusionTerm(coeff=self.coeff, var=phi) - self.remainder
        if newton:
            self.term = self.term - fp.CentralDifferenceConvectionTerm(coeff=self.velocity, var=phi)
            if self._own_source:
                self.term = self.term - NewtonSourceTerm(coeff=self.source, var=phi)

    def update(self):
        G, phi = self.Gamma, np.asarray(self.phi.value)
        self.coeff.setValue(G * (1.0 - np.asarray(self.phi.arithmeticFaceValue)))
        lap, div_phi_grad = np.asarray(self._lap), np.asarray(self._div_phi_grad)
        if not self.newton:  # Picard: lagged coefficient and lagged |grad phi|^2
            self.remainder.setValue(1.5 * G * (div_phi_grad - phi * lap))
            return
        self.velocity.setValue(2.0 * G * np.asarray(self.phi.faceGrad))
        if self._own_source:
            self.source.setValue(-3.0 * G * lap)
        else:  # the owner has set its own part of the coefficient this sweep
            self.source.setValue(np.asarray(self.source.value) + 3.0 * G * lap)
        # R = (3/2) G(phi*) - 2 div(phi* grad phi*) + 3 phi* lap phi*
        self.remainder.setValue(G * (-0.5 * div_phi_grad + 1.5 * phi * lap))

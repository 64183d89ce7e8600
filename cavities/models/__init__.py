"""FiPy models: coupled CellVariables and split (second-order) equations, one module per physics
(:mod:`.base`: the machinery every model shares; :mod:`.cahn_hilliard`; :mod:`.darcy`: rigid media;
:mod:`.solid1d`: the models with a solid, in 1D; :mod:`.solid2d`: the liquid-solid model in 2D,
its mechanics assembled around FiPy's equations; :mod:`.piston`: the piston-mapped domain).

Each fourth-order Cahn-Hilliard-type equation is split into an evolution
equation for a volume fraction and an equation for its chemical potential; the
pairs (and the damage equation, where there is a solid) are coupled with ``&``
and swept together.  Every model is the gradient flow of its free energy
(:class:`GradientEnergy` plus the local energies of :mod:`cavities.physics`): the
potentials are the exact derivatives of the discrete energy (local part plus
DiffusionTerm Laplacians), the face mobilities are positive semi-definite, so the
discrete energy (``Model.energy``) can only fall, up to the time discretisation.
Every nonlinearity is Newton-linearised about the current iterate: the local
potentials through :class:`~cavities.terms.NewtonSourceTerm`, the mobilities
through :class:`~cavities.terms.NewtonFlux`.

A model creates only the variables its scene needs:

==================  ==========================  ============================
model               unknowns                    thesis
==================  ==========================  ============================
CahnHilliardModel   c, mu                       any free energy f(c), mobility M(c)
GasLiquidModel      phi_g, mu_x                 (2.46)-(2.47) (a CahnHilliardModel)
LiquidSolidModel    phi, mu_p, d                (2.38), (2.48)-(2.49)
LiquidSolid2DModel  phi, mu_p, d; assembled:    (A.26b-c), (A.27), (A.28), (A.31),
                    mu, v (faces), u (vertices) (A.33) without gas; a periodic strip
RigidModel          S_g, mu                     (2.54)-(2.56)
DarcyTwoPhaseModel  S_g, mu, p                  (2.54) with the pressure solved
                                                (A.26)-(A.27); any mesh
ThreePhaseModel     phi_g, phi, mu_x, mu_p, d   (2.36)-(2.45); on a piston-mapped
                                                domain (4.8)-(4.9), (4.1)-(4.5)
==================  ==========================  ============================

Time-dependent coefficients: the stepper calls :meth:`Model.set_time` with the time it
steps to (and the step size) before the sweeps of every attempt, and with the accepted
time after a rejected one; a model reads whatever depends on time (the piston map of
:class:`~cavities.domains.PistonMapped1D`) in its per-sweep ``update_coefficients``.
"""
from __future__ import annotations
from .base import GradientEnergy, Model, mu_equation
from .cahn_hilliard import CahnHilliardModel, GasLiquidModel
from .darcy import CLOSED_PRESSURE_PIN, DarcyTwoPhaseModel, RigidModel
from .piston import PistonMapping
from .solid1d import DamageEquation, LiquidSolidModel, ThreePhaseModel, UniaxialMechanics
from .solid2d import LiquidSolid2DModel

__all__ = ["CLOSED_PRESSURE_PIN", "CahnHilliardModel", "DamageEquation", "DarcyTwoPhaseModel", "GasLiquidModel",
           "GradientEnergy", "LiquidSolid2DModel", "LiquidSolidModel", "Model", "PistonMapping", "RigidModel", "ThreePhaseModel",
           "UniaxialMechanics", "mu_equation"]

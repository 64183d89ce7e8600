"""FiPy models: coupled CellVariables and split (second-order) equations.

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

from typing import Dict

import numpy as np
import fipy as fp

from . import physics
from .errors import InadmissibleState
from .parameters import ParameterError
from .terms import (CellCoefficient, DiffusionTerm, NewtonFlux, NewtonMobilityFlux, NewtonSourceTerm, couple,
                    face_divergence, face_variable)


class Model:
    """Common machinery: variables, sweeps, state save/restore, admissibility."""

    #: names of the evolved (conserved) fields, the ones checked for convergence
    evolved: tuple = ()
    #: names of the fields that must stay in the open interval (0, 1)
    fractions: tuple = ()
    #: evolved fields whose change per step is limited (not the algebraic damage field)
    rate_limited: tuple = None

    def limited_fields(self):
        return self.evolved if self.rate_limited is None else self.rate_limited

    def __init__(self, domain, params, options):
        self.domain, self.params, self.options = domain, params, dict(options)
        self.mesh = domain.mesh
        self.variables: Dict[str, fp.CellVariable] = {}
        self._fluxes = []
        self.flux = {}  # {evolved field: its NewtonFlux}, for the dissipation
        self.equation = None
        self.time, self.step_dt = 0.0, 0.0
        self.factors = domain.map_factors(0.0)

    def set_time(self, t, dt=0.0):
        """The time ``t`` the next sweeps step to, from ``t - dt`` (called by the stepper
        before the sweeps of an attempt; ``dt = 0`` when it resets to an accepted time).
        Stores the domain's map factors (L*, L*_old, rate) for ``update_coefficients``."""
        self.time, self.step_dt = float(t), float(dt)
        self.factors = self.domain.map_factors(self.time, self.step_dt)

    def set_history(self, weight, c=0.0, older=None, dt=None, dt_old=None):
        """The time discretisation of the next attempt, from the accepted state u_n (the
        model's current values): every transient term is ``weight (u - u_n)/dt - H`` with
        H = c (u_n - u_{n-1})/dt (:meth:`transient`; ``older`` holds u_{n-1}, ``dt_old`` the
        step that led to u_n).  Backward Euler is weight 1, c = 0; variable-step BDF2 (the
        stepper's ``time_order=2``) weight (1 + 2w)/(1 + w), c = w^2/(1 + w), w = dt/dt_old.
        (On a piston-mapped domain H is part of the mapping source, :meth:`ThreePhaseModel._update_mapping`.)"""
        self._time_weight.setValue(weight)
        self._multistep = None if c == 0.0 else (weight, c, older, dt, dt_old)
        for name, source in self._history.items():
            source.setValue(c * (np.asarray(self.variables[name].value) - older[name]) / dt if c else 0.0)

    def crossed_switch(self, before):
        """Whether a cell crossed the tension switch J = 1 (phi = phi0, where damage switches
        on and the stress-strain slope jumps) between the state ``before`` and now: the
        solution is not smooth in time there, and a multistep method restarts."""
        if self.damage is None:
            return False
        phi0 = self.params.phi0
        return bool(np.any((np.asarray(before["phi"]) > phi0) != (np.asarray(self.phi.value) > phi0)))

    # -- building -----------------------------------------------------------
    def transient(self, var):
        """The transient term of ``var``'s evolution equation, with the weight and history
        source that :meth:`set_history` sets (backward Euler until it is called)."""
        if not hasattr(self, "_time_weight"):
            self._time_weight = self.coefficient(1.0)
            self._history = {}
            self._multistep = None
        if self.domain.mapped:  # the history is in the mapping source (ThreePhaseModel._update_mapping)
            return fp.TransientTerm(coeff=self._time_weight, var=var)
        self._history[var.name] = self.coefficient(0.0)
        return fp.TransientTerm(coeff=self._time_weight, var=var) - self._history[var.name]

    def cell_variable(self, name, value=0.0, old=True):
        var = fp.CellVariable(mesh=self.mesh, name=name, value=value, hasOld=old)
        self.variables[name] = var
        return var

    def coefficient(self, value=0.0):
        return CellCoefficient(mesh=self.mesh, value=value)

    def mobility_flux(self, phi, mu, mobility, scale=1.0, advection=None):
        """div(M(phi) grad mu - a phi), Newton-linearised (see NewtonMobilityFlux)."""
        flux = NewtonMobilityFlux(phi, mu, mobility, scale=scale, advection=advection,
                                  newton=self.options.get("newton_mobility", True))
        self._fluxes.append(flux)
        self.flux[phi.name] = flux
        return flux.term

    # -- stepping -----------------------------------------------------------
    #: {field: the potential that is its energy derivative}, set by each model
    potential_of: Dict[str, str] = {}
    #: the model's DamageEquation, or None
    damage = None
    #: 1/L*^2 of the gradient terms on a piston-mapped mesh (1 otherwise)
    scale = 1.0

    def update_coefficients(self):
        """Refresh every coefficient from the current iterate (before each sweep)."""
        self._update_homogeneous()
        for flux in self._fluxes:
            flux.update()

    def _local_potentials(self):
        """``{potential: (h, {field: dh/dfield})}``: the local part of each potential (the
        derivative of the local energy, plus anything else that is not a Laplacian) and its
        partial derivatives, at the current state."""
        raise NotImplementedError

    def _newton_coefficients(self, fields):
        """The cell coefficients of the Newton-linearised local potentials: ``{potential:
        {field: coefficient}}`` for the ``fields`` each depends on, and ``{potential:
        constant}``; their FiPy terms are ``_mu_equation``'s."""
        self.h = {mu: {v: self.coefficient() for v in vs} for mu, vs in fields.items()}
        self.h_const = {mu: self.coefficient() for mu in fields}

    def _potential_equation(self, mu, laplacian):
        """mu = h* + sum_v dh/dv (v - v*) + the Laplacians, as FiPy terms."""
        newton = [(c, self.variables[v]) for v, c in self.h[mu].items()]
        return _mu_equation(self.variables[mu], (newton, self.h_const[mu]), laplacian)

    def _update_homogeneous(self):
        for mu, (h, dh) in self._local_potentials().items():
            const = h
            for v, coeff in self.h[mu].items():
                coeff.setValue(dh[v])
                const = const - dh[v] * np.asarray(self.variables[v].value)
            self.h_const[mu].setValue(const)
        if self.damage is not None:
            self.damage.update()

    def potentials(self):
        """Every potential of the current fields, evaluated directly: the derivatives of
        :meth:`energy` per cell volume."""
        local = self._local_potentials()
        fields = {v: self.variables[v] for v in self.potential_of}
        lap = self.gradient_energy.laplacians(fields, self.scale)
        return {mu: local[mu][0] + lap[v] for v, mu in self.potential_of.items()}

    def _start(self):
        """The coefficients, and each potential consistent with the initial state."""
        self.update_coefficients()
        for mu, value in self.potentials().items():
            self.variables[mu].setValue(value)

    def update_old(self):
        for var in self.variables.values():
            if var._old is not None:
                var.updateOld()

    #: fields projected onto [0, 1] after each sweep (their exact solutions lie there)
    bounded: tuple = ()

    def sweep(self, dt, solver):
        self.update_coefficients()
        residual = self.equation.sweep(dt=dt, solver=solver)
        for name in self.bounded:  # a Newton update may overshoot: d = 1.7 would make g(d) grow
            var = self.variables[name]
            var.setValue(np.clip(np.asarray(var.value), 0.0, 1.0))
        return residual

    def get_state(self):
        return {name: np.array(var.value) for name, var in self.variables.items()}

    def set_state(self, state, old=True):
        for name, value in state.items():
            var = self.variables[name]
            var.setValue(value)
            if old and var._old is not None:
                var.updateOld()

    def check_admissible(self):
        for name, var in self.variables.items():
            v = np.asarray(var.value)
            if not np.all(np.isfinite(v)):
                raise InadmissibleState(f"{name} is not finite ({np.sum(~np.isfinite(v))} cells)",
                                        reason=f"{name} not finite")
        for name in self.fractions:
            v = np.asarray(self.variables[name].value)
            if v.min() <= 0.0 or v.max() >= 1.0:
                raise InadmissibleState(f"{name} left (0, 1): min {v.min():.3g}, max {v.max():.3g}",
                                        reason=f"{name} left (0, 1)")

    def evolved_values(self):
        return {name: np.array(self.variables[name].value) for name in self.evolved}

    # -- output -------------------------------------------------------------
    def fields(self) -> Dict[str, np.ndarray]:
        raise NotImplementedError

    def totals(self) -> Dict[str, float]:
        """Domain integrals of the conserved quantities."""
        raise NotImplementedError

    def static_fields(self) -> Dict[str, np.ndarray]:
        """Cell arrays that do not change during a run (a heterogeneous medium's chi'): saved
        once with the geometry of the result."""
        return {}

    def local_energy(self) -> np.ndarray:
        """The local (non-gradient) free energy per unit volume of each cell."""
        raise NotImplementedError

    def energy(self) -> float:
        """The discrete free energy of the current state (the one the potentials derive from):
        the local energy plus the gradient energies, the physical total on a mapped mesh."""
        fields = {name: np.asarray(v.value) for name, v in self.variables.items()
                  if name in self.potential_of or name == "d"}
        local = float(np.sum(self.gradient_energy.volumes * self.local_energy()))
        return self.factors.L * (local + self.gradient_energy.energy(fields, self.scale))

    # -- the energy balance: dF/dt = -dissipation + boundary power (docs/numerics.md) --------
    def dissipation(self) -> float:
        """The rate at which the fluxes dissipate free energy, int grad mu . M grad mu, as the
        interior-face sum s sum_f A_f d_f (D mu)^T M(phi_f) (D mu) of the discrete fluxes
        (s = 1/L*^2 and times L* for the physical total on a mapped mesh).  Non-negative:
        M is positive semi-definite."""
        ge = self.gradient_energy
        total = 0.0
        for name, flux in self.flux.items():
            faces = {n: ge.face_values(np.asarray(v.value)) for n, v in flux.fields.items()}
            flow = sum(M * ge.differences(np.asarray(mu.value))
                       for (M, _), mu in zip(flux.mobility(faces), flux.potentials))
            conjugate = ge.differences(np.asarray(self.variables[self.potential_of[name]].value))
            total += flux.scale * float(np.sum(ge.weights * conjugate * flow))
        return self.factors.L * total

    def boundary_power(self) -> float:
        """The rate at which the boundaries do work on the system (imposed fluxes, a moving
        wall): dF/dt = -dissipation + boundary_power.  Zero for a closed or periodic domain."""
        return 0.0


def _mu_equation(mu, homogeneous, capillary):
    """mu = h(x*) + sum_j dh/dx_j (x_j - x_j*) + capillary terms, as FiPy terms.

    ``homogeneous`` is a list of (coefficient variable, unknown) pairs for the
    Newton part plus a constant coefficient holding h* - sum_j dh_j x_j*."""
    newton_terms, constant = homogeneous
    rhs = constant
    for coeff, var in newton_terms:
        rhs = NewtonSourceTerm(coeff=coeff, var=var) + rhs
    return fp.ImplicitSourceTerm(coeff=1.0, var=mu) == rhs + capillary


class UniaxialMechanics:
    """The solid mechanics of the models with a solid, as one replaceable part: the thesis's 1D
    closures, the uniaxial effective stress sigma'_xx(J) (:func:`~cavities.physics.effective_stress`;
    its energy is part of :func:`~cavities.physics.bulk_energy`, the one home of the energy) and
    the damage equation (2.38) with the Lagrangian d_XX = J d/dx(J dd/dx)
    (:class:`DamageEquation`).  On a mesh of another dimension these would be silently wrong,
    so :meth:`require` stops the model's construction there.  A 2D mechanics (a displacement
    solve) is another class with these methods, passed as ``mechanics=`` to the models."""

    name = "uniaxial"
    dims = (1,)

    def require(self, domain, model):
        if domain.dim not in self.dims:
            raise ParameterError(f"{model} on a {domain.dim}D mesh: its mechanics (uniaxial sigma'_xx(J), "
                                 "the Lagrangian damage gradient) are 1D only; allowed: a 1D domain (the "
                                 "solid-free scenes gas-liquid and rigid-imbibition run on any mesh)")

    def damage_equation(self, model, phi, d):
        return DamageEquation(model, phi, d)

    def stress(self, phi, d, params):
        """sigma'_xx of the porosity and damage (the ``sigma`` field of a run)."""
        return physics.effective_stress(phi, d, params)


class DamageEquation:
    """The damage equation (2.38) divided by kappa_c J, Newton-linearised in (phi, d):

        [(1 + a W^+)/J] d - div(4 L_d J_f grad d) - [a (1-d) dW^+/dphi / J] phi = a [W^+ - (1-d) dW^+/dphi phi*] / J,

    with a = 4(1-Theta)/kappa_c and the Lagrangian d_XX = J d/dx(J dd/dx) (1/J lagged).
    ``scale`` multiplies the diffusion coefficient: 1/L*^2 on a piston-mapped mesh (4.7a)."""

    def __init__(self, model, phi, d):
        self.model, self.phi, self.d = model, phi, d
        self.scale = 1.0
        self.diag, self.dphi, self.const = model.coefficient(), model.coefficient(), model.coefficient()
        self.face = face_variable(model.mesh)
        self.equation = (NewtonSourceTerm(coeff=self.diag, var=d)
                         - DiffusionTerm(coeff=self.face, var=d)
                         - NewtonSourceTerm(coeff=self.dphi, var=phi) == self.const)

    def update(self):
        p = self.model.params
        phi, d = np.asarray(self.phi.value), np.asarray(self.d.value)
        W, dW = physics.tensile_energy_of_porosity(phi, p)
        J = physics.jacobian(phi, p.phi0)
        a = 4.0 * (1.0 - p.Theta) / p.kappa_c
        self.diag.setValue((1.0 + a * W) / J)
        self.dphi.setValue(a * (1.0 - d) * dW / J)
        self.const.setValue(a * (W - (1.0 - d) * dW * phi) / J)
        self.face.setValue(4.0 * p.L_d * self.scale
                           * physics.jacobian(np.asarray(self.phi.arithmeticFaceValue), p.phi0))


class CahnHilliardModel(Model):
    """One conserved field c with a free energy passed in: the split Cahn-Hilliard pair

        dc/dt = div(s M(c) grad mu),   mu = f'(c) - kappa lap c,

    the gradient flow of sum V f(c) + (kappa/2) sum A d (Dc)^2 (mu its exact discrete
    derivative, :class:`GradientEnergy`), Newton-linearised in f' and in M.  ``energy(c) ->
    (f, f', f'')`` and ``mobility(c) -> (M, M')`` act on numpy arrays (cells, faces); ``scale`` is
    s.  The gas-liquid scene is one (:class:`GasLiquidModel`); ``benchmarks/pfhub_bm1.py`` another
    (the PFHub benchmark 1a's polynomial energy)."""

    def __init__(self, domain, params, options, c0, energy, mobility, kappa, field="c", potential="mu",
                 scale=1.0):
        super().__init__(domain, params, options)
        self.evolved = (field,)  # fractions (kept in (0, 1)): a subclass says (GasLiquidModel)
        self.field, self.potential = field, potential
        self._energy_of, self.kappa = energy, float(kappa)
        c = self.cell_variable(field, c0)
        mu = self.cell_variable(potential, 0.0, old=False)
        self.c, self.mu = c, mu
        self.potential_of = {field: potential}
        self._newton_coefficients({potential: (field,)})
        self.gradient_energy = GradientEnergy(self.mesh, params, {(field, field): self.kappa})
        laplacian = self.gradient_energy.laplacian_terms({field: c}, {field: mu})[mu]
        evolution = self.transient(c) == self.mobility_flux(c, mu, mobility, scale=scale)
        potential_eq = self._potential_equation(potential, laplacian)
        self.equation = couple(evolution, potential_eq, variables=(c, mu),
                               sparse=self.options.get("sparse_assembly", True))
        self._start()

    def _local_potentials(self):
        _, df, d2f = self._energy_of(np.asarray(self.c.value))
        return {self.potential: (df, {self.field: d2f})}

    def local_energy(self):
        return self._energy_of(np.asarray(self.c.value))[0]

    def fields(self):
        return {self.field: np.array(self.c.value)}

    def totals(self):
        return {self.field: self.domain.integrate(self.c.value)}


class GasLiquidModel(CahnHilliardModel):
    """Gas-liquid phase separation without solid (thesis (2.46)-(2.47)), as the gradient flow
    of the mixing and interfacial energy psi(phi_g) + (Gamma/2)|grad phi_g|^2 (2.20), (2.25)
    with phi = 1:

    dphi_g/dt = Mr div[phi_g (1-phi_g) grad mu_x],   mu_x = dpsi/dphi_g - Gamma lap phi_g,

    (2.46)-(2.47) rewritten: grad mu_g = (1 - phi_g) grad mu_x for the printed
    mu_g = log phi_g + chi_gl (1-phi_g)^2 - Gamma[(1/2)|grad phi_g|^2 + (1-phi_g) lap phi_g].
    mu_x is exactly the derivative of the discrete energy (:meth:`energy`).
    """

    evolved = ("phi_g",)
    fractions = ("phi_g",)

    def __init__(self, domain, params, options, phi_g0):
        def energy(f):
            e = physics.mixing_energy_derivatives(f, 1.0, params)
            return physics.mixing_energy(f, 1.0, params), e["a"], e["aa"]

        super().__init__(domain, params, options, phi_g0, energy, lambda f: (f * (1 - f), 1 - 2 * f),
                         params.Gamma, field="phi_g", potential="mu_x", scale=params.Mr)
        self.phi_g, self.mu_x = self.c, self.mu

    def totals(self):
        return {"gas": self.domain.integrate(self.phi_g.value)}


class LiquidSolidModel(Model):
    """Fluid-driven deformation of a saturated packing (thesis (2.38), (2.48)-(2.49)), as the
    gradient flow of m phi log phi + (g(d) W^+ + W^-)/J + kappa_c (d^2/4 + L_d d_X^2)/J +
    (Gamma_2/2)|grad phi|^2 (no gas), with the through-flow Q0:

    dphi/dt + Q0 dphi/dx = d/dx[phi (1-phi)^2 d mu_p/dx],   mu_p = de/dphi - Gamma_2 lap phi,
    4(1-Theta)(1-d)W^+ + 4 kappa_c L_d d_XX = kappa_c d,   d_XX = J d/dx(J dd/dx),

    (2.48)-(2.49) rewritten: grad mu = (1 - phi) grad mu_p for the printed
    mu = sigma'_xx + m Pi_l - Gamma_2 [(1-phi) lap phi + (1/2)|grad phi|^2] (where d solves
    the damage equation).  ``m`` is the scene option ``mixing`` (1 in the printed (2.49)); see
    ``docs/thesis-errata.md`` for why Fig 2.5 needs m = 0.  Boundaries: the liquid
    flux relative to the solid is Q0 at both ends, so the porosity flux is Q0 in
    at the left and Q0 out at the right and no solid crosses (2.53).
    """

    evolved = ("phi", "d")
    fractions = ("phi",)
    rate_limited = ("phi",)  # d follows phi instantly (elliptic (2.38)): any tension damages

    def __init__(self, domain, params, options, phi_init, d_init=None, mechanics=None):
        self.mechanics = mechanics or UniaxialMechanics()
        self.mechanics.require(domain, "LiquidSolidModel")
        super().__init__(domain, params, options)
        p = params
        self.mixing = float(options.get("mixing", 1.0))
        phi = self.cell_variable("phi", phi_init)
        mu = self.cell_variable("mu_p", 0.0, old=False)
        d0 = physics.damage_local(np.asarray(phi.value), p) if d_init is None else d_init
        d = self.cell_variable("d", d0)
        self.phi, self.mu_p, self.d = phi, mu, d
        self.potential_of = {"phi": "mu_p"}
        self._newton_coefficients({"mu_p": ("phi", "d")})
        self.gradient_energy = GradientEnergy(self.mesh, p, {("phi", "phi"): p.Gamma2}, damage=True)
        laplacian = self.gradient_energy.laplacian_terms({"phi": phi}, {"phi": mu})[mu]
        self.damage = self.mechanics.damage_equation(self, phi, d)

        Q0 = p.Q0
        # porosity flux Q0 in at the left (-w_left Q0 > 0), Q0 out at the right
        inflow = -Q0 * (domain.boundary_weights("left") + domain.boundary_weights("right"))
        evolution = (self.transient(phi)
                     == self.mobility_flux(phi, mu, lambda f: (f * (1 - f) ** 2, (1 - f) * (1 - 3 * f)),
                                           advection=domain.flow_velocity(Q0))
                     + self.coefficient(inflow))
        potential = self._potential_equation("mu_p", laplacian)
        self.equation = couple(evolution, potential, self.damage.equation, variables=(phi, mu, d),
                               sparse=self.options.get("sparse_assembly", True))
        self._start()

    def _local_potentials(self):
        """de/dphi of e(phi, d) = m phi log phi + mechanical energy, plus the damage-gradient part."""
        p, phi, d = self.params, np.asarray(self.phi.value), np.asarray(self.d.value)
        mix = physics.mixing_energy_derivatives(np.zeros_like(phi), phi, p)
        e = physics.mechanical_energy_derivatives(phi, d, p)
        h = e["b"] + self.mixing * mix["b"] + self.gradient_energy.damage_porosity_source(phi, d)
        return {"mu_p": (h, {"phi": e["bb"] + self.mixing * mix["bb"], "d": e["bd"]})}

    def local_energy(self):
        p, phi, d = self.params, np.asarray(self.phi.value), np.asarray(self.d.value)
        return self.mixing * physics.mixing_energy(np.zeros_like(phi), phi, p) + physics.mechanical_energy(phi, d, p)

    def boundary_power(self):
        """The work of the through-flow: with the porosity flux Q0 at both ends and zero
        gradients there, dF/dt = -dissipation + Q0 [g(0) - g(L)], g = (1 - phi) mu_p + e
        (e the local energy; docs/numerics.md, "Energy balance"), from the boundary cells."""
        phi = np.asarray(self.phi.value)
        g = (1.0 - phi) * np.asarray(self.mu_p.value) + self.local_energy()
        sides = self.domain.boundary_weights("left") + self.domain.boundary_weights("right")
        return -self.params.Q0 * float(np.sum(self.gradient_energy.volumes * sides * g))

    def fields(self):
        phi, d = np.array(self.phi.value), np.array(self.d.value)
        return {"phi": phi, "d": d, "sigma": self.mechanics.stress(phi, d, self.params)}

    def totals(self):
        return {"solid": self.domain.integrate(1.0 - np.asarray(self.phi.value))}


class RigidModel(Model):
    """Two-phase flow in a rigid medium of porosity phi (thesis (2.54)-(2.56)).

    phi dS/dt + Q0 dS/dx + d/dx[(1-S) w_g - S w_l] = 0 (the phi on dS/dt is
    missing in the printed (2.54); see docs/thesis-errata.md).  With (2.55)-(2.56)
    the capillary flux is -phi S(1-S) d/dx(Mr mu_g - mu_l), so one potential
    mu = Mr mu_g - mu_l = Mr log S - log(1-S) + chi'[Mr(1-S) - S] - (Mr+1) Gamma' lap S
    carries it.  Boundaries: only liquid enters at the left (gas flux 0); at
    the right the mixture leaves by advection (gas flux Q0 S); no capillary flux
    and dS/dx = 0 at both ends.
    """

    evolved = ("S_g",)
    fractions = ("S_g",)

    def __init__(self, domain, params, options, S_init):
        super().__init__(domain, params, options)
        p = params
        self.chi_prime = float(options["chi_prime"])
        self.Gamma_prime = float(options["Gamma_prime"])
        S = self.cell_variable("S_g", S_init)
        mu = self.cell_variable("mu", 0.0, old=False)
        self.S, self.mu = S, mu
        self.potential_of = {"S_g": "mu"}
        self._newton_coefficients({"mu": ("S_g",)})
        speed = p.Q0 / p.phi0
        outflow = speed * domain.boundary_weights("right")
        evolution = (self.transient(S) + NewtonSourceTerm(coeff=self.coefficient(outflow), var=S)
                     == self.mobility_flux(S, mu, lambda f: (f * (1 - f), 1 - 2 * f),
                                           advection=domain.flow_velocity(speed)))
        self.gradient_energy = GradientEnergy(self.mesh, p, {("S_g", "S_g"): (p.Mr + 1.0) * self.Gamma_prime})
        laplacian = self.gradient_energy.laplacian_terms({"S_g": S}, {"S_g": mu})[mu]
        potential = self._potential_equation("mu", laplacian)
        self.equation = couple(evolution, potential, variables=(S, mu),
                               sparse=self.options.get("sparse_assembly", True))
        self._start()

    def _local_potentials(self):
        S, Mr = np.asarray(self.S.value), self.params.Mr
        mu_g, mu_l, dmu_g, dmu_l = physics.rigid_potentials(S, self.chi_prime)
        return {"mu": (Mr * mu_g - mu_l, {"S_g": Mr * dmu_g - dmu_l})}

    def local_energy(self):
        """The energy whose derivative mu is (:func:`~cavities.physics.rigid_energy`; the
        interfacial part is (Mr + 1) Gamma'/2 |grad S|^2): a Lyapunov function of the run when
        Q0 = 0 (the imposed flow does work otherwise, :meth:`boundary_power`)."""
        return physics.rigid_energy(np.asarray(self.S.value), self.chi_prime, self.params.Mr)

    def boundary_power(self):
        """The work of the imposed flow: liquid only in at the left (S flux 0), the mixture out
        by advection at the right (S flux (Q0/phi0) S), zero gradients at both ends, so
        dF/dt = -dissipation + (Q0/phi0) [e(0) - S(0) mu(0) - e(L)] (docs/numerics.md)."""
        S, mu, e = np.asarray(self.S.value), np.asarray(self.mu.value), self.local_energy()
        dom = self.domain
        per_cell = dom.boundary_weights("left") * (e - S * mu) + dom.boundary_weights("right") * e
        return -self.params.Q0 / self.params.phi0 * float(np.sum(self.gradient_energy.volumes * per_cell))

    def fields(self):
        return {"S_g": np.array(self.S.value)}

    def totals(self):
        return {"gas": self.params.phi0 * self.domain.integrate(self.S.value)}


#: a closed medium's pressure equation gets -eps p (eps = this): the Neumann problem fixes p only
#: up to a constant, and LU on the singular matrix loses the gas balance (7.6e-8 in 100 steps);
#: p stays ~eps^-1 x the net source = 0, the saturation equation is untouched
CLOSED_PRESSURE_PIN = 1e-9


class DarcyTwoPhaseModel(Model):
    """Two-phase Darcy flow in a rigid medium with the pressure solved (docs/model-2d.md,
    "Rigid flow with the pressure solved"; thesis (A.26)-(A.27) with phi = phi0, v_s = 0):

        dS/dt = div[Mr S grad(p + mu)] + s_g,
        0     = div[lambda grad p + Mr S grad mu] + s,          lambda = Mr S + 1 - S,
        mu    = log(S/(1-S)) + chi'(x)(1 - 2S) - 2 Gamma' lap S,

    with S the gas saturation, p the liquid pressure (p + mu the gas's) and mu = Psi_g - Psi_l
    the capillary potential of (2.55)-(2.56), so that in 1D at M_r = 1 this is the printed rigid
    model exactly (:class:`RigidModel`).  Fluxes are per unit porosity; the sources s_g (gas)
    and s (all fluid) are injected volume rates per unit volume divided by phi.  Unknowns
    (S_g, mu, p): three coupled equations, each a FiPy evolution, potential or elliptic
    equation.  The energy sum V [e(S) + chi'...] + Gamma' sum A d (DS)^2, e the regular solution
    of :func:`~cavities.physics.rigid_mixing_energy` with the cell's chi', is what mu derives
    from; in a closed medium it can only fall (dissipation sum A d [Mr S |D(p + mu)|^2 + (1 - S)
    |Dp|^2]).

    ``outlet``: exterior faces where p = 0 (fluid leaves at the fractional flow f(S) q, no
    capillary flux); every other exterior face is closed.  ``sources``: {"gas": s_g, "total": s}
    cell arrays (or absent)."""

    evolved = ("S_g",)
    fractions = ("S_g",)

    def __init__(self, domain, params, options, S_init, chi_prime, outlet=None, sources=None):
        super().__init__(domain, params, options)
        p = params
        Mr = p.Mr
        self.chi_prime = np.broadcast_to(np.asarray(chi_prime, float), (domain.ncells,)).copy()
        self.Gamma_prime = float(options["Gamma_prime"])
        S = self.cell_variable("S_g", S_init)
        mu = self.cell_variable("mu", 0.0, old=False)
        pressure = self.cell_variable("p", 0.0, old=False)
        self.S, self.mu, self.p = S, mu, pressure
        self.outlet = np.zeros(self.mesh.numberOfFaces, bool) if outlet is None else np.asarray(outlet, bool)
        if self.outlet.any():
            pressure.constrain(0.0, where=self.outlet)
        sources = sources or {}
        self.gas_source = np.asarray(sources.get("gas", 0.0)) * np.ones(domain.ncells)
        self.total_source = np.asarray(sources.get("total", 0.0)) * np.ones(domain.ncells)
        self.potential_of = {"S_g": "mu"}
        self._newton_coefficients({"mu": ("S_g",)})
        newton = self.options.get("newton_mobility", True)

        def gas(f):
            M, dM = physics.darcy_mobilities(f["S_g"], Mr)["gas"]
            return [(M, {"S_g": dM}), (M, {"S_g": dM})]

        def total(f):
            m = physics.darcy_mobilities(f["S_g"], Mr)
            return [(m["total"][0], {"S_g": m["total"][1]}), (m["gas"][0], {"S_g": m["gas"][1]})]

        self.gas_flux = NewtonFlux({"S_g": S}, [pressure, mu], gas, newton=newton, interior_only=True)
        self.total_flux = NewtonFlux({"S_g": S}, [pressure, mu], total, newton=newton, interior_only=True)
        self._fluxes += [self.gas_flux, self.total_flux]
        self.flux = {"S_g": self.gas_flux}
        self.gradient_energy = GradientEnergy(self.mesh, p, {("S_g", "S_g"): 2.0 * self.Gamma_prime})
        laplacian = self.gradient_energy.laplacian_terms({"S_g": S}, {"S_g": mu})[mu]
        gas_src, total_src = self.coefficient(self.gas_source), self.coefficient(self.total_source)
        evolution = self.transient(S) == self.gas_flux.term + gas_src
        potential = self._potential_equation("mu", laplacian)
        pressure_eq = self.total_flux.term + total_src == 0.0
        if not self.outlet.any():  # closed: p is fixed only up to a constant; pin its mean
            pressure_eq = pressure_eq - NewtonSourceTerm(coeff=self.coefficient(CLOSED_PRESSURE_PIN), var=pressure)
        self.equation = couple(evolution, potential, pressure_eq, variables=(S, mu, pressure),
                               sparse=self.options.get("sparse_assembly", True))
        faces = np.flatnonzero(self.outlet)
        self.outlet_cells = np.asarray(self.mesh.faceCellIDs[0])[faces]
        self._outlet_conductance = (np.asarray(self.mesh._faceAreas)[faces]
                                    / np.asarray(self.mesh._cellDistances)[faces])
        self._start()

    def _local_potentials(self):
        h, dh = physics.rigid_capillary_potential(np.asarray(self.S.value), self.chi_prime)
        return {"mu": (h, {"S_g": dh})}

    def local_energy(self):
        return physics.rigid_mixing_energy(np.asarray(self.S.value), self.chi_prime)

    def _outlet_fluxes(self):
        """(gas, liquid) volume fluxes per unit porosity through each outlet face, as the
        discrete fluxes of the FiPy terms give them: A_f M(S_P) (p_P - 0)/d_P (no capillary
        flux at p = 0 faces), with P the cell beside the face."""
        c = self.outlet_cells
        m = physics.darcy_mobilities(np.asarray(self.S.value)[c], self.params.Mr)
        drop = self._outlet_conductance * np.asarray(self.p.value)[c]
        return m["gas"][0] * drop, m["liquid"][0] * drop

    def outlet_saturation(self):
        """S_g in the cells beside the outlet (empty for a closed medium)."""
        return np.asarray(self.S.value)[self.outlet_cells]

    def outflow(self):
        """(gas, all fluid) volume rates per unit porosity through the outlet."""
        if not self.outlet_cells.size:
            return 0.0, 0.0
        gas, liquid = self._outlet_fluxes()
        return float(np.sum(gas)), float(np.sum(gas + liquid))

    def injection(self):
        """(gas, all fluid) volume rates per unit porosity of the sources."""
        V = np.asarray(self.mesh.cellVolumes)
        return float(np.sum(V * self.gas_source)), float(np.sum(V * self.total_source))

    def dissipation(self):
        """sum_f A_f d_f [Mr S_f |D(p + mu)|^2 + (1 - S_f)|Dp|^2] over interior faces (the
        outlet's share is part of :meth:`boundary_power`)."""
        ge = self.gradient_energy
        m = physics.darcy_mobilities(ge.face_values(np.asarray(self.S.value)), self.params.Mr)
        Dp = ge.differences(np.asarray(self.p.value))
        Dg = Dp + ge.differences(np.asarray(self.mu.value))
        return float(np.sum(ge.weights * (m["gas"][0] * Dg**2 + m["liquid"][0] * Dp**2)))

    def boundary_power(self):
        """The work of the sources and the outlet: sum V (mu + p) s_g + sum V p (s - s_g) (the
        injected fluids enter at their pressures) minus what leaves through the outlet,
        sum over its faces of the gas flux times mu_P and the liquid flux times p_P (the
        discrete dF/dt = -dissipation + this, docs/model-2d.md)."""
        V = np.asarray(self.mesh.cellVolumes)
        mu, p = np.asarray(self.mu.value), np.asarray(self.p.value)
        power = float(np.sum(V * ((mu + p) * self.gas_source + p * (self.total_source - self.gas_source))))
        if self.outlet_cells.size:
            c = self.outlet_cells
            gas, liquid = self._outlet_fluxes()
            power -= float(np.sum(gas * (p[c] + mu[c]) + liquid * p[c]))
        return power

    def fields(self):
        return {"S_g": np.array(self.S.value), "p": np.array(self.p.value)}

    def static_fields(self):
        return {"chi_prime": self.chi_prime.copy()}

    def totals(self):
        return {"gas": self.params.phi0 * self.domain.integrate(self.S.value)}


def _three_phase_mobilities(Mr):
    """Face mobilities of (2.36)-(2.37) in the potentials (mu_x, mu_p), with their derivatives
    in (phi_g, phi): the rows (M11, M12) and (M12, M22) of
    :func:`~cavities.physics.three_phase_mobility`."""

    def rows(f):
        M = physics.three_phase_mobility(f["phi_g"], f["phi"], Mr)
        pair = lambda k: (M[k][0], {"phi_g": M[k][1], "phi": M[k][2]})
        return [pair("11"), pair("12")], [pair("12"), pair("22")]

    return (lambda f: rows(f)[0]), (lambda f: rows(f)[1])


class GradientEnergy:
    """The gradient energies on a FiPy mesh, interfacial (2.25) and damage (2.23), written as
    sums over interior faces of the two-point face gradients (the differences DiffusionTerm is
    built from), so that the discrete Laplacians of the potential equations are exactly the
    derivatives of this energy:

        E_grad = s sum_f A_f d_f [(1/2) sum_ij K_ij Du_i Du_j + kappa_c L_d J(phi_f) (Dd)^2],
        Du = (u_2 - u_1)/d_f,

    ``K``: the symmetric interfacial matrix keyed by pairs of field names (each pair once);
    ``damage``: whether the damage-gradient energy is part of it (fields "phi" and "d");
    s = 1/L*^2 on a piston-mapped mesh (1 otherwise)."""

    def __init__(self, mesh, params, K, damage=False):
        from .faces import face_geometry
        self.mesh, self.p, self.K, self.damage = mesh, params, dict(K), damage
        self.g = face_geometry(mesh)
        self.alpha = np.asarray(mesh._faceToCellDistanceRatio)[self.g.interior]
        self.weights = self.g.areas * self.g.distances  # the face 'volumes' A_f d_f
        self.volumes = np.asarray(mesh.cellVolumes)

    def differences(self, values):
        g = self.g
        return (values[g.id2] - values[g.id1]) / g.distances

    def face_values(self, values):
        g = self.g
        return values[g.id1] + self.alpha * (values[g.id2] - values[g.id1])

    def energy(self, values, scale=1.0):
        """E_grad of the fields ``values`` (numpy arrays by name)."""
        D = {name: self.differences(v) for name, v in values.items()}
        quad = sum((0.5 if i == j else 1.0) * c * D[i] * D[j] for (i, j), c in self.K.items())
        if self.damage:
            p = self.p
            quad = quad + p.kappa_c * p.L_d * physics.jacobian(self.face_values(values["phi"]), p.phi0) * D["d"] ** 2
        return scale * float(np.sum(self.weights * quad))

    def damage_porosity_source(self, phi, d, scale=1.0):
        """dE_grad/dphi_i / V_i of the damage-gradient part (through J(phi_f)): a cell array,
        part of the porosity potential (tiny, kappa_c L_d; kept so that the potential is the
        exact derivative of the energy)."""
        p, g = self.p, self.g
        w = (scale * self.weights * p.kappa_c * p.L_d
             * physics.djacobian_dphi(self.face_values(phi), p.phi0) * self.differences(d) ** 2)
        n = self.mesh.numberOfCells
        out = (np.bincount(g.id1, w * (1.0 - self.alpha), minlength=n)
               + np.bincount(g.id2, w * self.alpha, minlength=n))
        return out / self.volumes

    def laplacian_terms(self, variables, potentials):
        """``{potential: -sum_j K_ij lap u_j}`` as DiffusionTerms, with ``potentials`` naming the
        potential of each field (``{field: potential}``).  Their coefficients are face variables
        holding -K s (a plain face field: a negated term's coefficient would be an operator
        variable, which FiPy re-evaluates on every build); :meth:`set_scale` changes s."""
        self.coefficients = {}
        terms = {}
        for (i, j), c in self.K.items():
            face = self.coefficients[i, j] = face_variable(self.mesh, -c)
            for mu_of, var in ((i, variables[j]), (j, variables[i])) if i != j else ((i, variables[j]),):
                mu = potentials[mu_of]
                term = DiffusionTerm(coeff=face, var=var)
                terms[mu] = term if mu not in terms else terms[mu] + term
        return terms

    def set_scale(self, s):
        for key, face in self.coefficients.items():
            face.setValue(-s * self.K[key])

    def laplacians(self, variables, scale=1.0):
        """``{field: -sum_j K_ij lap u_j}`` of the current values, from numpy (for the initial
        potentials)."""
        div = face_divergence(self.mesh)
        lap = {name: div(np.asarray(var.faceGrad)) for name, var in variables.items()}
        out = {name: 0.0 for name in variables}
        for (i, j), c in self.K.items():
            out[i] = out[i] - scale * c * lap[j]
            if i != j:
                out[j] = out[j] - scale * c * lap[i]
        return out


class ThreePhaseModel(Model):
    """The full gas-liquid-solid model (thesis (2.36)-(2.45)), periodic or bounded, as the
    gradient flow of the free energy (2.17) that it is (docs/numerics.md):

    dphi_g/dt = div(M11 grad mu_x + M12 grad mu_p)                              (2.36)
    dphi/dt   = div(M12 grad mu_x + M22 grad mu_p)                              (2.37)
    mu_x = de/dphi_g - K_aa lap phi_g - K_ab lap phi,   mu_p = de/dphi - K_ab lap phi_g - K_bb lap phi,

    with e the local energy (:func:`~cavities.physics.bulk_energy`), K the interfacial matrix
    (2.25) and M = P^T diag(Mr phi_g, phi_l) P (:func:`~cavities.physics.three_phase_mobility`).
    This is (2.36)-(2.45) rewritten: the thesis's potentials satisfy grad mu_g = (1 - phi_g)
    grad mu_x + (1 - phi) grad mu_p and grad mu_l = -phi_g grad mu_x + (1 - phi) grad mu_p
    (Pi_alpha, sigma'_xx and K_xx included), so the fluxes are the thesis's.  Discretised this
    way, mu_x and mu_p are exactly the derivatives of the discrete energy (:meth:`energy`) and
    the face mobility is positive semi-definite, so the discrete energy cannot rise except by
    the time discretisation; the earlier discretisation of K_xx had neither property and held
    solid inside the Fig 3.1 cavities in a spurious steady state.  The damage equation (2.38)
    (:class:`DamageEquation`) is the stationarity of the same energy in d.  Q0 advects both
    fractions.

    On a :class:`~cavities.domains.PistonMapped1D` (thesis §4.1.1) the same equations
    are solved in the mapped frame (4.8)-(4.9), with L* = 1 - delta and r the piston
    speed over the step (docs/collapse.md):

    * every x-derivative is d/dx*/L*: the fluxes d/dx[M dmu/dx] -> (1/L*^2), the
      Laplacians of the potentials -> (1/L*^2), the damage d_XX -> (1/L*^2);
    * the mapping advection (1 - x*) r/L* dh/dx* = -div(u h) + (r/L*) h_old, with
      u = -(1 - x*) r/L* (:meth:`~cavities.domains.PistonMapped1D.mapping_velocity`),
      in the convection term the Newton flux already has; h_old makes the discrete
      physical totals L* int h dx* change by exactly dt times the piston flux;
    * the piston (x* = 0) lets no solid through (v_s = r): the porosity flux relative
      to the piston is -r, and the gas flux is w_g of (4.5a), -Mr phi_g r/(Mr phi_g + phi_l),
      Newton-linearised in the boundary cell; all other fluxes and gradients vanish at
      both ends (4.1), (4.3).
    """

    evolved = ("phi_g", "phi", "d")
    fractions = ("phi_g", "phi")
    rate_limited = ("phi_g", "phi")
    bounded = ("d",)

    def __init__(self, domain, params, options, phi_g_init, phi_init, d_init=None, mechanics=None):
        self.mechanics = mechanics or UniaxialMechanics()
        self.mechanics.require(domain, "ThreePhaseModel")
        super().__init__(domain, params, options)
        p = params
        self.mapped = bool(domain.mapped)
        if self.mapped and p.Q0:
            raise ParameterError(f"Q0 = {p.Q0!r} is outside the allowed range [0, 0] on a piston-mapped "
                                 "domain (the right wall fixes q = 0, §4.1.1)")
        phi_g = self.cell_variable("phi_g", phi_g_init)
        phi = self.cell_variable("phi", phi_init)
        mu_x = self.cell_variable("mu_x", 0.0, old=False)
        mu_p = self.cell_variable("mu_p", 0.0, old=False)
        d0 = physics.damage_local(np.asarray(phi.value), p) if d_init is None else d_init
        d = self.cell_variable("d", d0)
        self.phi_g, self.phi, self.mu_x, self.mu_p, self.d = phi_g, phi, mu_x, mu_p, d
        unknowns = {"phi_g": phi_g, "phi": phi}
        self.gradient_energy = GradientEnergy(self.mesh, p, physics.interface_matrix(p), damage=True)
        self.potential_of = {"phi_g": "mu_x", "phi": "mu_p"}
        self._newton_coefficients({"mu_x": ("phi_g", "phi"),  # de/dphi_g does not depend on d
                                   "mu_p": ("phi_g", "phi", "d")})
        laplacians = self.gradient_energy.laplacian_terms(unknowns, {"phi_g": mu_x, "phi": mu_p})
        gas, porosity = _three_phase_mobilities(p.Mr)
        advect = domain.flow_velocity(p.Q0) if p.Q0 else None
        if self.mapped:  # the mapping velocity, set each step, shares the flux's convection term
            advect = np.zeros((domain.dim, self.mesh.numberOfFaces))
        terms = []
        for var, mobility in ((phi_g, gas), (phi, porosity)):
            flux = NewtonFlux(unknowns, [mu_x, mu_p], mobility,
                              newton=self.options.get("newton_mobility", True),
                              advection=None if advect is None else (var.name, advect))
            self._fluxes.append(flux)
            self.flux[var.name] = flux
            rhs = flux.term
            if self.mapped:
                rhs = rhs + self._piston_terms(var)
            terms.append(self.transient(var) == rhs)
        potentials = [self._potential_equation(name, laplacians[mu]) for name, mu in (("mu_x", mu_x), ("mu_p", mu_p))]
        self.damage = self.mechanics.damage_equation(self, phi, d)
        self.equation = couple(terms[0], terms[1], potentials[0], potentials[1], self.damage.equation,
                               variables=(phi_g, phi, mu_x, mu_p, d),
                               sparse=self.options.get("sparse_assembly", True))
        self._start()

    def _local_potentials(self):
        """de/dphi_g and de/dphi (plus the damage-gradient part of the latter) and their
        partial derivatives at the current state."""
        a, b, d = (np.asarray(v.value) for v in (self.phi_g, self.phi, self.d))
        e = physics.bulk_energy_derivatives(a, b, d, self.params)
        extra = self.gradient_energy.damage_porosity_source(b, d, self.scale)
        return {"mu_x": (e["a"], {"phi_g": e["aa"], "phi": e["ab"]}),
                "mu_p": (e["b"] + extra, {"phi_g": e["ab"], "phi": e["bb"], "d": e["bd"]})}

    def local_energy(self):
        """The local part of the free energy (2.17) (:func:`~cavities.physics.bulk_energy`);
        :meth:`energy` adds the gradient energies, L* times the mapped integral on a
        piston-mapped mesh: the energy whose derivatives mu_x, mu_p are."""
        a, b, d = (np.asarray(v.value) for v in (self.phi_g, self.phi, self.d))
        return physics.bulk_energy(a, b, d, self.params)

    def boundary_power(self):
        """On a piston-mapped domain, the work of the piston (physical frame, piston at X_p
        moving at r, zero gradients there): the domain loses r e(X_p), and the fluxes through
        it, j_g = F + r phi_g (F the gas flux relative to the piston, (4.5a)) and
        j_phi = r (phi - 1) (no solid crosses), carry mu_x j_g + mu_p j_phi in, so
        dF/dt = -dissipation + r [mu_x phi_g + mu_p (phi - 1) - e] + mu_x F at X_p
        (docs/numerics.md, "Energy balance").  Periodic or closed: zero.  (Through-flow Q0 on
        a bounded domain, which no scene uses, is not derived: NaN.)"""
        if not self.mapped:
            return 0.0 if (self.params.Q0 == 0 or getattr(self.domain, "periodic", False)) else float("nan")
        r = self.factors.rate
        cell = int(np.argmax(self._piston["w_left"] != 0))
        a, b = np.asarray(self.phi_g.value)[cell], np.asarray(self.phi.value)[cell]
        mu_x, mu_p = np.asarray(self.mu_x.value)[cell], np.asarray(self.mu_p.value)[cell]
        F = self.piston_gas_flux(a, b, r)[0]
        return float(r * (mu_x * a + mu_p * (b - 1.0) - self.local_energy()[cell]) + mu_x * F)

    # -- piston-mapped domain (§4.1.1) ----------------------------------------------
    def _piston_terms(self, var):
        """Explicit source (mapping source and piston flux) of ``var``'s evolution equation,
        plus, for the gas, the Newton terms of the (4.5a) flux in (phi_g, phi)."""
        if not hasattr(self, "_piston"):
            self._piston = {"src": {}, "w_left": self.domain.boundary_weights("left")}
            self._piston["c_g"], self._piston["c_phi"] = self.coefficient(), self.coefficient()
        src = self._piston["src"][var.name] = self.coefficient()
        if var.name != "phi_g":
            return src
        return (src + NewtonSourceTerm(coeff=self._piston["c_g"], var=self.phi_g)
                + NewtonSourceTerm(coeff=self._piston["c_phi"], var=self.phi))

    def piston_gas_flux(self, phi_g=None, phi=None, rate=None):
        """(F, dF/dphi_g, dF/dphi): the gas flux through the piston relative to it, w_g of
        (4.5a) = -Mr phi_g r/(Mr phi_g + phi_l), from the boundary cell (zero gradients)."""
        a = np.asarray(self.phi_g.value)[0] if phi_g is None else phi_g
        b = np.asarray(self.phi.value)[0] if phi is None else phi
        r = self.factors.rate if rate is None else rate
        Mr = self.params.Mr
        G = Mr * a + b - a
        return -Mr * a * r / G, -r * Mr * b / G**2, r * Mr * a / G**2

    def _update_mapping(self):
        """Set every coefficient that depends on the piston map at the step's new time."""
        L, _, r = self.factors
        s = 1.0 / L**2
        for flux in self.flux.values():
            flux.scale = s
        self.damage.scale = s
        if s != self.scale:
            self.scale = s
            self.gradient_energy.set_scale(s)
        u = self.domain.mapping_velocity(L, r)
        for name, flux in self.flux.items():
            flux.advection = u
            if not flux.newton:  # NewtonFlux sets the advected velocity only with Newton terms
                flux.velocity[name].setValue(-u)
        w = self._piston["w_left"]
        # the mapping source h rate/L* (old value) - w F/L*, F the flux relative to the piston
        old = {name: np.asarray(self.variables[name].old.value) for name in ("phi_g", "phi")}
        mapping = {name: r / L * h for name, h in old.items()}
        if self._multistep is not None:
            mapping = self._mapped_history(old)
        self._piston["src"]["phi"].setValue(mapping["phi"] + w * r / L)
        a, b = np.asarray(self.phi_g.value), np.asarray(self.phi.value)
        F, F_a, F_b = self.piston_gas_flux(a, b, r)
        self._piston["c_g"].setValue(-w * F_a / L)
        self._piston["c_phi"].setValue(-w * F_b / L)
        self._piston["src"]["phi_g"].setValue(mapping["phi_g"] - w * (F - F_a * a - F_b * b) / L)

    def _mapped_history(self, old):
        """BDF2 on the physical amounts L* h: a (L h - L_n h_n) - c (L_n h_n - L_{n-1} h_{n-1}) =
        dt L (the rest), so the transient term a (h - h_n)/dt takes the source
        [a (L_n - L) h_n + c (L_n h_n - L_{n-1} h_{n-1})]/(L dt); with a = 1, c = 0 it is backward
        Euler's r h_n/L.  The physical totals then follow BDF2 of the piston flux exactly."""
        weight, c, older, dt, dt_old = self._multistep
        L, L_n, _ = self.factors
        L_older = self.domain.map_factors(self.time - dt - dt_old).L
        return {name: (weight * (L_n - L) * h + c * (L_n * h - L_older * older[name])) / (L * dt)
                for name, h in old.items()}

    def _update_homogeneous(self):
        if self.mapped:
            self._update_mapping()
        super()._update_homogeneous()

    def check_admissible(self):
        super().check_admissible()
        phi_l = np.asarray(self.phi.value) - np.asarray(self.phi_g.value)
        if phi_l.min() <= 0.0:
            raise InadmissibleState(f"phi_l = phi - phi_g left (0, 1): min {phi_l.min():.3g}",
                                    reason="phi_l = phi - phi_g left (0, 1)")

    def fields(self):
        a, b, d = (np.array(v.value) for v in (self.phi_g, self.phi, self.d))
        return {"phi_g": a, "phi": b, "d": d, "sigma": self.mechanics.stress(b, d, self.params)}

    def totals(self):
        """Gas and solid in the physical domain (L* times the mapped integrals); on a
        piston-mapped domain also the piston position ``delta`` and ``L_star`` at the
        model's time (so each snapshot records where the piston was)."""
        L = self.factors.L
        out = {"gas": L * self.domain.integrate(self.phi_g.value) if self.mapped
               else self.domain.integrate(self.phi_g.value),
               "solid": L * self.domain.integrate(1.0 - np.asarray(self.phi.value)) if self.mapped
               else self.domain.integrate(1.0 - np.asarray(self.phi.value))}
        if self.mapped:
            out.update(delta=self.domain.delta(self.time), L_star=L)
        return out

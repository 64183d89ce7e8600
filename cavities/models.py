"""FiPy models: coupled CellVariables and split (second-order) equations.

Each fourth-order Cahn-Hilliard-type equation is split into an evolution
equation for a volume fraction and an equation for its chemical potential; the
pairs (and the damage equation, where there is a solid) are coupled with ``&``
and swept together.  Every nonlinearity is Newton-linearised about the current
iterate: the homogeneous potentials through :class:`~cavities.terms.NewtonSourceTerm`,
the mobilities through :class:`~cavities.terms.NewtonMobilityFlux`.  The
capillary (gradient) terms through :class:`~cavities.terms.CapillaryPotential`.

A model creates only the variables its scene needs:

==================  ==========================  ============================
model               unknowns                    thesis
==================  ==========================  ============================
GasLiquidModel      phi_g, mu_g                 (2.46)-(2.47)
LiquidSolidModel    phi, mu_l, d                (2.38), (2.48)-(2.49)
RigidModel          S_g, mu                     (2.54)-(2.56)
ThreePhaseModel     phi_g, phi, mu_g, mu_l, d   (2.36)-(2.45); on a piston-mapped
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
from .parameters import ParameterError
from .terms import (CapillaryPotential, CellCoefficient, DiffusionTerm, GradientPotentials, NewtonFlux,
                    NewtonMobilityFlux, NewtonSourceTerm, couple, face_variable)


class InadmissibleState(RuntimeError):
    """A sweep produced NaN or a volume fraction outside (0, 1)."""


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
        self.equation = None
        self.time, self.step_dt = 0.0, 0.0
        self.factors = domain.map_factors(0.0)

    def set_time(self, t, dt=0.0):
        """The time ``t`` the next sweeps step to, from ``t - dt`` (called by the stepper
        before the sweeps of an attempt; ``dt = 0`` when it resets to an accepted time).
        Stores the domain's map factors (L*, L*_old, rate) for ``update_coefficients``."""
        self.time, self.step_dt = float(t), float(dt)
        self.factors = self.domain.map_factors(self.time, self.step_dt)

    # -- building -----------------------------------------------------------
    def cell_variable(self, name, value=0.0, old=True):
        var = fp.CellVariable(mesh=self.mesh, name=name, value=value, hasOld=old)
        self.variables[name] = var
        return var

    def coefficient(self, value=0.0):
        return CellCoefficient(mesh=self.mesh, value=value)

    def capillary(self, phi, Gamma, source=None):
        """-Gamma[(1-phi) lap phi + |grad phi|^2/2], Newton-linearised (CapillaryPotential);
        ``source``: the coefficient of the equation's NewtonSourceTerm in phi, shared."""
        cap = CapillaryPotential(phi, Gamma, newton=self.options.get("newton_capillary", True),
                                 source=source)
        self._fluxes.append(cap)
        return cap.term

    def mobility_flux(self, phi, mu, mobility, scale=1.0, advection=None):
        """div(M(phi) grad mu - a phi), Newton-linearised (see NewtonMobilityFlux)."""
        flux = NewtonMobilityFlux(phi, mu, mobility, scale=scale, advection=advection,
                                  newton=self.options.get("newton_mobility", True))
        self._fluxes.append(flux)
        return flux.term

    # -- stepping -----------------------------------------------------------
    def update_coefficients(self):
        """Refresh every coefficient from the current iterate (before each sweep)."""
        self._update_homogeneous()
        for flux in self._fluxes:  # after: capillary terms add to the Newton sources
            flux.update()

    def _update_homogeneous(self):
        pass

    def _homogeneous(self):
        """(h, partial derivatives...) of the homogeneous potential at the current state."""
        raise NotImplementedError

    def _start(self, mu):
        """Set the coefficients and the potential ``mu`` consistently with the initial state."""
        self.update_coefficients()
        mu.setValue(self._homogeneous()[0])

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
                raise InadmissibleState(f"{name} is not finite")
        for name in self.fractions:
            v = np.asarray(self.variables[name].value)
            if v.min() <= 0.0 or v.max() >= 1.0:
                raise InadmissibleState(
                    f"{name} left (0, 1): min {v.min():.3g}, max {v.max():.3g}")

    def evolved_values(self):
        return {name: np.array(self.variables[name].value) for name in self.evolved}

    # -- output -------------------------------------------------------------
    def fields(self) -> Dict[str, np.ndarray]:
        raise NotImplementedError

    def totals(self) -> Dict[str, float]:
        """Domain integrals of the conserved quantities."""
        raise NotImplementedError


def _mu_equation(mu, homogeneous, capillary):
    """mu = h(x*) + sum_j dh/dx_j (x_j - x_j*) + capillary terms, as FiPy terms.

    ``homogeneous`` is a list of (coefficient variable, unknown) pairs for the
    Newton part plus a constant coefficient holding h* - sum_j dh_j x_j*."""
    newton_terms, constant = homogeneous
    rhs = constant
    for coeff, var in newton_terms:
        rhs = NewtonSourceTerm(coeff=coeff, var=var) + rhs
    return fp.ImplicitSourceTerm(coeff=1.0, var=mu) == rhs + capillary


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


class GasLiquidModel(Model):
    """Gas-liquid phase separation without solid (thesis (2.46)-(2.47)).

    dphi_g/dt = Mr d/dx[phi_g d mu_g/dx],
    mu_g = log phi_g + chi_gl (1-phi_g)^2 - Gamma[(1/2)|grad phi_g|^2 + (1-phi_g) lap phi_g],
    written as (1-phi) lap phi = div((1-phi) grad phi) + |grad phi|^2.
    """

    evolved = ("phi_g",)
    fractions = ("phi_g",)

    def __init__(self, domain, params, options, phi_g0):
        super().__init__(domain, params, options)
        p = params
        phi = self.cell_variable("phi_g", phi_g0)
        mu = self.cell_variable("mu_g", 0.0, old=False)
        self.h_phi, self.h_const = self.coefficient(), self.coefficient()
        Mr = p.Mr
        evolution = fp.TransientTerm(var=phi) == self.mobility_flux(
            phi, mu, lambda f: (f, np.ones_like(f)), scale=Mr)
        potential = _mu_equation(mu, ([(self.h_phi, phi)], self.h_const), self.capillary(phi, p.Gamma, source=self.h_phi))
        self.equation = couple(evolution, potential, variables=(phi, mu),
                               sparse=self.options.get("sparse_assembly", True))
        self.phi_g, self.mu_g = phi, mu
        self._start(mu)

    def _homogeneous(self):
        return physics.gas_liquid_potential(np.asarray(self.phi_g.value), self.params)

    def _update_homogeneous(self):
        phi = np.asarray(self.phi_g.value)
        h, dh = self._homogeneous()
        self.h_phi.setValue(dh)
        self.h_const.setValue(h - dh * phi)

    def fields(self):
        return {"phi_g": np.array(self.phi_g.value)}

    def totals(self):
        return {"gas": self.domain.integrate(self.phi_g.value)}


class LiquidSolidModel(Model):
    """Fluid-driven deformation of a saturated packing (thesis (2.38), (2.48)-(2.49)).

    dphi/dt + Q0 dphi/dx = d/dx[(1-phi) phi d mu/dx],   mu = sigma'_xx(phi, d) + Psi,
    Psi = m Pi_l(phi) - Gamma_2 [(1-phi) lap phi + (1/2)|grad phi|^2],
    4(1-Theta)(1-d)W^+ + 4 kappa_c L_d d_XX = kappa_c d,   d_XX = J d/dx(J dd/dx).

    ``m`` is the scene option ``mixing`` (1 in the printed (2.49)); see
    ``docs/thesis-errata.md`` for why Fig 2.5 needs m = 0.  Boundaries: the liquid
    flux relative to the solid is Q0 at both ends, so the porosity flux is Q0 in
    at the left and Q0 out at the right and no solid crosses (2.53).
    """

    evolved = ("phi", "d")
    fractions = ("phi",)
    rate_limited = ("phi",)  # d follows phi instantly (elliptic (2.38)): any tension damages

    def __init__(self, domain, params, options, phi_init, d_init=None):
        super().__init__(domain, params, options)
        p = params
        self.mixing = float(options.get("mixing", 1.0))
        phi = self.cell_variable("phi", phi_init)
        mu = self.cell_variable("mu_l", 0.0, old=False)
        d0 = physics.damage_local(np.asarray(phi.value), p) if d_init is None else d_init
        d = self.cell_variable("d", d0)
        self.phi, self.mu, self.d = phi, mu, d
        # potential equation coefficients
        self.h_phi, self.h_d, self.h_const = self.coefficient(), self.coefficient(), self.coefficient()
        self.damage = DamageEquation(self, phi, d)

        Q0 = p.Q0
        # porosity flux Q0 in at the left (-w_left Q0 > 0), Q0 out at the right
        inflow = -Q0 * (domain.boundary_weights("left") + domain.boundary_weights("right"))
        evolution = (fp.TransientTerm(var=phi)
                     == self.mobility_flux(phi, mu, lambda f: (f * (1 - f), 1 - 2 * f),
                                           advection=domain.flow_velocity(Q0))
                     + self.coefficient(inflow))
        potential = _mu_equation(mu, ([(self.h_phi, phi), (self.h_d, d)], self.h_const),
                                 self.capillary(phi, p.Gamma2, source=self.h_phi))
        self.equation = couple(evolution, potential, self.damage.equation, variables=(phi, mu, d),
                               sparse=self.options.get("sparse_assembly", True))
        self._start(mu)

    def _homogeneous(self):
        """h(phi, d) = sigma'_xx + m Pi_l and its partial derivatives."""
        p, phi, d = self.params, np.asarray(self.phi.value), np.asarray(self.d.value)
        s = physics.effective_stress(phi, d, p)
        ds_dphi, ds_dd = physics.effective_stress_derivatives(phi, d, p)
        Pi, dPi = physics.liquid_solid_potential(phi, p)
        return s + self.mixing * Pi, ds_dphi + self.mixing * dPi, ds_dd

    def _update_homogeneous(self):
        phi, d = np.asarray(self.phi.value), np.asarray(self.d.value)
        h, h_phi, h_d = self._homogeneous()
        self.h_phi.setValue(h_phi)
        self.h_d.setValue(h_d)
        self.h_const.setValue(h - h_phi * phi - h_d * d)
        self.damage.update()

    def fields(self):
        phi, d = np.array(self.phi.value), np.array(self.d.value)
        return {"phi": phi, "d": d, "sigma": physics.effective_stress(phi, d, self.params)}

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
        self.h_S, self.h_const = self.coefficient(), self.coefficient()
        speed = p.Q0 / p.phi0
        outflow = speed * domain.boundary_weights("right")
        evolution = (fp.TransientTerm(var=S) + NewtonSourceTerm(coeff=self.coefficient(outflow), var=S)
                     == self.mobility_flux(S, mu, lambda f: (f * (1 - f), 1 - 2 * f),
                                           advection=domain.flow_velocity(speed)))
        capillary = -DiffusionTerm(coeff=(p.Mr + 1.0) * self.Gamma_prime, var=S)
        potential = _mu_equation(mu, ([(self.h_S, S)], self.h_const), capillary)
        self.equation = couple(evolution, potential, variables=(S, mu),
                               sparse=self.options.get("sparse_assembly", True))
        self._start(mu)

    def _homogeneous(self):
        S, Mr = np.asarray(self.S.value), self.params.Mr
        mu_g, mu_l, dmu_g, dmu_l = physics.rigid_potentials(S, self.chi_prime)
        return Mr * mu_g - mu_l, Mr * dmu_g - dmu_l

    def _update_homogeneous(self):
        h, dh = self._homogeneous()
        self.h_S.setValue(dh)
        self.h_const.setValue(h - dh * np.asarray(self.S.value))

    def fields(self):
        return {"S_g": np.array(self.S.value)}

    def totals(self):
        return {"gas": self.params.phi0 * self.domain.integrate(self.S.value)}


def _three_phase_mobilities(Mr):
    """Face mobilities of (2.36)-(2.37) and their derivatives in (phi_g, phi):
    gas flux Mr(1-phi_g)phi_g grad mu_g - phi_g phi_l grad mu_l, porosity flux
    Mr(1-phi)phi_g grad mu_g + (1-phi)phi_l grad mu_l."""

    def gas(f):
        a, b = f["phi_g"], f["phi"]
        return [(Mr * (1 - a) * a, {"phi_g": Mr * (1 - 2 * a)}),
                (-a * (b - a), {"phi_g": 2 * a - b, "phi": -a})]

    def porosity(f):
        a, b = f["phi_g"], f["phi"]
        return [(Mr * (1 - b) * a, {"phi_g": Mr * (1 - b), "phi": -Mr * a}),
                ((1 - b) * (b - a), {"phi_g": b - 1, "phi": 1 - 2 * b + a})]

    return gas, porosity


class ThreePhaseModel(Model):
    """The full gas-liquid-solid model (thesis (2.36)-(2.45)), periodic or bounded.

    dphi_g/dt = d/dx[Mr(1-phi_g)phi_g d mu_g/dx - phi_g phi_l d mu_l/dx]   (2.36)
    dphi/dt   = d/dx[Mr(1-phi)phi_g d mu_g/dx + (1-phi)phi_l d mu_l/dx]    (2.37)
    mu_alpha  = Pi_alpha + sigma'_xx + K_xx + gradient part of Psi_alpha    (2.39)-(2.45)
    and the damage equation (2.38) (:class:`DamageEquation`).  Q0 advects both
    fractions.  Every gradient term is a bilinear form (physics.gradient_forms),
    linearised exactly by :class:`~cavities.terms.GradientPotentials`.

    On a :class:`~cavities.domains.PistonMapped1D` (thesis §4.1.1) the same equations
    are solved in the mapped frame (4.8)-(4.9), with L* = 1 - delta and r the piston
    speed over the step (docs/collapse.md):

    * every x-derivative is d/dx*/L*: the fluxes d/dx[M dmu/dx] -> (1/L*^2), the
      gradient parts of mu (second derivatives) -> (1/L*^2), the damage d_XX -> (1/L*^2);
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

    def __init__(self, domain, params, options, phi_g_init, phi_init, d_init=None):
        super().__init__(domain, params, options)
        p = params
        self.mapped = bool(domain.mapped)
        if self.mapped and p.Q0:
            raise ParameterError(f"Q0 = {p.Q0!r} is outside the allowed range [0, 0] on a piston-mapped "
                                 "domain (the right wall fixes q = 0, §4.1.1)")
        phi_g = self.cell_variable("phi_g", phi_g_init)
        phi = self.cell_variable("phi", phi_init)
        mu_g = self.cell_variable("mu_g", 0.0, old=False)
        mu_l = self.cell_variable("mu_l", 0.0, old=False)
        d0 = physics.damage_local(np.asarray(phi.value), p) if d_init is None else d_init
        d = self.cell_variable("d", d0)
        self.phi_g, self.phi, self.mu_g, self.mu_l, self.d = phi_g, phi, mu_g, mu_l, d
        unknowns = {"phi_g": phi_g, "phi": phi}
        # Newton coefficients of the homogeneous potentials, per potential and unknown
        self.h = {mu: {v: self.coefficient() for v in ("phi_g", "phi", "d")} for mu in ("mu_g", "mu_l")}
        self.h_const = {mu: self.coefficient() for mu in ("mu_g", "mu_l")}
        gradients = GradientPotentials(unknowns, physics.gradient_forms(p),
                                       {mu: {v: self.h[mu][v] for v in unknowns} for mu in self.h})
        self._fluxes.append(gradients)
        self.gradients = gradients
        gas, porosity = _three_phase_mobilities(p.Mr)
        advect = domain.flow_velocity(p.Q0) if p.Q0 else None
        if self.mapped:  # the mapping velocity, set each step, shares the flux's convection term
            advect = np.zeros((domain.dim, self.mesh.numberOfFaces))
        terms = []
        self.flux = {}
        for var, mobility in ((phi_g, gas), (phi, porosity)):
            flux = NewtonFlux(unknowns, [mu_g, mu_l], mobility,
                              newton=self.options.get("newton_mobility", True),
                              advection=None if advect is None else (var.name, advect))
            self._fluxes.append(flux)
            self.flux[var.name] = flux
            rhs = flux.term
            if self.mapped:
                rhs = rhs + self._piston_terms(var)
            terms.append(fp.TransientTerm(var=var) == rhs)
        variables = {"phi_g": phi_g, "phi": phi, "d": d}
        potentials = []
        for name, mu in (("mu_g", mu_g), ("mu_l", mu_l)):
            newton = [(self.h[name][v], variables[v]) for v in ("phi_g", "phi", "d")]
            potentials.append(_mu_equation(mu, (newton, self.h_const[name]), gradients.terms[name]))
        self.damage = DamageEquation(self, phi, d)
        self.equation = couple(terms[0], terms[1], potentials[0], potentials[1], self.damage.equation,
                               variables=(phi_g, phi, mu_g, mu_l, d),
                               sparse=self.options.get("sparse_assembly", True))
        self.update_coefficients()
        for name, mu in (("mu_g", mu_g), ("mu_l", mu_l)):
            mu.setValue(self._homogeneous()[name][0] + gradients.values[name])

    def _homogeneous(self):
        """{mu: (h, dh/dphi_g, dh/dphi, dh/dd)} with h = Pi_alpha + sigma'_xx (2.40)-(2.41)."""
        p = self.params
        a, b, d = (np.asarray(v.value) for v in (self.phi_g, self.phi, self.d))
        Pi_g, Pi_l = physics.interaction_potentials(a, b, p)
        (gg, gf), (lg, lf) = physics.interaction_potential_derivatives(a, b, p)
        s = physics.effective_stress(b, d, p)
        s_phi, s_d = physics.effective_stress_derivatives(b, d, p)
        return {"mu_g": (Pi_g + s, gg, gf + s_phi, s_d), "mu_l": (Pi_l + s, lg, lf + s_phi, s_d)}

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
        self.gradients.scale = s
        u = self.domain.mapping_velocity(L, r)
        for name, flux in self.flux.items():
            flux.advection = u
            if not flux.newton:  # NewtonFlux sets the advected velocity only with Newton terms
                flux.velocity[name].setValue(-u)
        w = self._piston["w_left"]
        # h rate/L* (old value) - w F/L*, F the flux relative to the piston through x* = 0
        old = {name: np.asarray(self.variables[name].old.value) for name in ("phi_g", "phi")}
        self._piston["src"]["phi"].setValue(r / L * old["phi"] + w * r / L)
        a, b = np.asarray(self.phi_g.value), np.asarray(self.phi.value)
        F, F_a, F_b = self.piston_gas_flux(a, b, r)
        self._piston["c_g"].setValue(-w * F_a / L)
        self._piston["c_phi"].setValue(-w * F_b / L)
        self._piston["src"]["phi_g"].setValue(r / L * old["phi_g"] - w * (F - F_a * a - F_b * b) / L)

    def _update_homogeneous(self):
        if self.mapped:
            self._update_mapping()
        a, b, d = (np.asarray(v.value) for v in (self.phi_g, self.phi, self.d))
        for name, (h, h_g, h_f, h_d) in self._homogeneous().items():
            c = self.h[name]
            c["phi_g"].setValue(h_g)
            c["phi"].setValue(h_f)
            c["d"].setValue(h_d)
            self.h_const[name].setValue(h - h_g * a - h_f * b - h_d * d)
        self.damage.update()

    def check_admissible(self):
        super().check_admissible()
        phi_l = np.asarray(self.phi.value) - np.asarray(self.phi_g.value)
        if phi_l.min() <= 0.0:
            raise InadmissibleState(f"phi_l = phi - phi_g left (0, 1): min {phi_l.min():.3g}")

    def fields(self):
        a, b, d = (np.array(v.value) for v in (self.phi_g, self.phi, self.d))
        return {"phi_g": a, "phi": b, "d": d, "sigma": physics.effective_stress(b, d, self.params)}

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

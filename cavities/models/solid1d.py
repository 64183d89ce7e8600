"""The models with a solid, in 1D: the uniaxial mechanics and the damage equation (2.38)
(:class:`UniaxialMechanics`, :class:`DamageEquation`), fluid-driven compression (2.38),
(2.48)-(2.49) (:class:`LiquidSolidModel`) and the full three-phase model (2.36)-(2.45)
(:class:`ThreePhaseModel`, also on the piston-mapped domain of Chapter 4: :mod:`.piston`)."""
from __future__ import annotations

import numpy as np

from .. import physics
from ..errors import InadmissibleState
from ..parameters import ParameterError
from ..terms import DiffusionTerm, NewtonFlux, NewtonSourceTerm, couple, face_variable
from .base import GradientEnergy, Model
from .piston import PistonMapping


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
    ``metric`` multiplies the diffusion coefficient: 1/L*^2 on a piston-mapped mesh (4.7a)."""

    def __init__(self, model, phi, d):
        self.model, self.phi, self.d = model, phi, d
        self.metric = 1.0
        self.diag, self.dphi, self.const = model.coefficient(), model.coefficient(), model.coefficient()
        self.face = face_variable(model.mesh)
        self.equation = (NewtonSourceTerm(coeff=self.diag, var=d)
                         - DiffusionTerm(coeff=self.face, var=d)
                         - NewtonSourceTerm(coeff=self.dphi, var=phi) == self.const)

    def update(self):
        params = self.model.params
        phi, d = np.asarray(self.phi.value), np.asarray(self.d.value)
        W, dW = physics.tensile_energy_of_porosity(phi, params)
        J = physics.jacobian(phi, params.phi0)
        a = 4.0 * (1.0 - params.Theta) / params.kappa_c
        self.diag.setValue((1.0 + a * W) / J)
        self.dphi.setValue(a * (1.0 - d) * dW / J)
        self.const.setValue(a * (W - (1.0 - d) * dW * phi) / J)
        self.face.setValue(4.0 * params.L_d * self.metric
                           * physics.jacobian(np.asarray(self.phi.arithmeticFaceValue), params.phi0))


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
        self.mixing = float(options.get("mixing", 1.0))
        phi = self.cell_variable("phi", phi_init)
        mu = self.cell_variable("mu_p", 0.0, old=False)
        d0 = physics.damage_local(np.asarray(phi.value), params) if d_init is None else d_init
        d = self.cell_variable("d", d0)
        self.phi, self.mu_p, self.d = phi, mu, d
        self.potential_of = {"phi": "mu_p"}
        self._newton_coefficients({"mu_p": ("phi", "d")})
        self.gradient_energy = GradientEnergy(self.mesh, params, {("phi", "phi"): params.Gamma2}, damage=True)
        laplacian = self.gradient_energy.laplacian_terms({"phi": phi}, {"phi": mu})[mu]
        self.damage = self.mechanics.damage_equation(self, phi, d)

        Q0 = params.Q0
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
        params, phi, d = self.params, np.asarray(self.phi.value), np.asarray(self.d.value)
        mix = physics.mixing_energy_derivatives(np.zeros_like(phi), phi, params)
        e = physics.mechanical_energy_derivatives(phi, d, params)
        h = e["phi"] + self.mixing * mix["phi"] + self.gradient_energy.damage_porosity_source(phi, d)
        return {"mu_p": (h, {"phi": e["phi", "phi"] + self.mixing * mix["phi", "phi"], "d": e["phi", "d"]})}

    def local_energy(self):
        params, phi, d = self.params, np.asarray(self.phi.value), np.asarray(self.d.value)
        return (self.mixing * physics.mixing_energy(np.zeros_like(phi), phi, params)
                + physics.mechanical_energy(phi, d, params))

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


def _three_phase_mobilities(Mr):
    """Face mobilities of (2.36)-(2.37) in the potentials (mu_x, mu_p), with their derivatives
    in (phi_g, phi): the rows (M11, M12) and (M12, M22) of
    :func:`~cavities.physics.three_phase_mobility`."""

    def rows(f):
        M = physics.three_phase_mobility(f["phi_g"], f["phi"], Mr)
        pair = lambda k: (M[k][0], {"phi_g": M[k][1], "phi": M[k][2]})
        return [pair("11"), pair("12")], [pair("12"), pair("22")]

    return (lambda f: rows(f)[0]), (lambda f: rows(f)[1])


class ThreePhaseModel(PistonMapping, Model):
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
        self.mapped = bool(domain.mapped)
        if self.mapped and params.Q0:
            raise ParameterError(f"Q0 = {params.Q0!r} is outside the allowed range [0, 0] on a piston-mapped "
                                 "domain (the right wall fixes q = 0, §4.1.1)")
        phi_g = self.cell_variable("phi_g", phi_g_init)
        phi = self.cell_variable("phi", phi_init)
        mu_x = self.cell_variable("mu_x", 0.0, old=False)
        mu_p = self.cell_variable("mu_p", 0.0, old=False)
        d0 = physics.damage_local(np.asarray(phi.value), params) if d_init is None else d_init
        d = self.cell_variable("d", d0)
        self.phi_g, self.phi, self.mu_x, self.mu_p, self.d = phi_g, phi, mu_x, mu_p, d
        unknowns = {"phi_g": phi_g, "phi": phi}
        self.gradient_energy = GradientEnergy(self.mesh, params, physics.interface_matrix(params), damage=True)
        self.potential_of = {"phi_g": "mu_x", "phi": "mu_p"}
        self._newton_coefficients({"mu_x": ("phi_g", "phi"),  # de/dphi_g does not depend on d
                                   "mu_p": ("phi_g", "phi", "d")})
        laplacians = self.gradient_energy.laplacian_terms(unknowns, {"phi_g": mu_x, "phi": mu_p})
        gas, porosity = _three_phase_mobilities(params.Mr)
        advect = domain.flow_velocity(params.Q0) if params.Q0 else None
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
        extra = self.gradient_energy.damage_porosity_source(b, d, self.metric)
        return {"mu_x": (e["phi_g"], {"phi_g": e["phi_g", "phi_g"], "phi": e["phi_g", "phi"]}),
                "mu_p": (e["phi"] + extra, {"phi_g": e["phi_g", "phi"], "phi": e["phi", "phi"], "d": e["phi", "d"]})}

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

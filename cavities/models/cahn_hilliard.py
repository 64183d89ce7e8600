"""Cahn-Hilliard models: one conserved field and its potential, any free energy
(:class:`CahnHilliardModel`), and the gas-liquid model (2.46)-(2.47) (:class:`GasLiquidModel`)."""
from __future__ import annotations

import numpy as np

from .. import physics
from ..terms import couple
from .base import GradientEnergy, Model


class CahnHilliardModel(Model):
    """One conserved field c with a free energy passed in: the split Cahn-Hilliard pair

        dc/dt = div(s M(c) grad mu),   mu = f'(c) - kappa lap c,

    the gradient flow of sum V f(c) + (kappa/2) sum A d (Dc)^2 (mu its exact discrete
    derivative, :class:`GradientEnergy`), Newton-linearised in f' and in M.  ``energy(c) ->
    (f, f', f'')`` and ``mobility(c) -> (M, M')`` act on numpy arrays (cells, faces); ``mobility_factor``
    is s.  The gas-liquid scene is one (:class:`GasLiquidModel`); ``benchmarks/pfhub_bm1.py`` another
    (the PFHub benchmark 1a's polynomial energy)."""

    def __init__(self, domain, params, options, c0, energy, mobility, kappa, field="c", potential="mu",
                 mobility_factor=1.0):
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
        evolution = self.transient(c) == self.mobility_flux(c, mu, mobility, factor=mobility_factor)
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
            return physics.mixing_energy(f, 1.0, params), e["phi_g"], e["phi_g", "phi_g"]

        super().__init__(domain, params, options, phi_g0, energy, lambda f: (f * (1 - f), 1 - 2 * f),
                         params.Gamma, field="phi_g", potential="mu_x", mobility_factor=params.Mr)
        self.phi_g, self.mu_x = self.c, self.mu

    def totals(self):
        return {"gas": self.domain.integrate(self.phi_g.value)}

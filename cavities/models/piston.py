"""The piston-mapped domain of Chapter 4 (§4.1.1) as a part of the three-phase model: the
mapped frame's coefficients (4.7)-(4.9) and the piston's fluxes (4.5), set at each step's new
time (:class:`PistonMapping`, mixed into :class:`~cavities.models.solid1d.ThreePhaseModel`;
the domain itself is :class:`~cavities.domains.PistonMapped1D`, docs/collapse.md)."""
from __future__ import annotations

import numpy as np

from ..terms import NewtonSourceTerm


class PistonMapping:
    """The piston-map terms of a model on a :class:`~cavities.domains.PistonMapped1D` (the
    model's ``phi_g``, ``phi``, ``flux``, ``damage``, ``gradient_energy`` and ``factors``)."""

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
            flux.factor = s
        self.damage.metric = s
        if s != self.metric:
            self.metric = s
            self.gradient_energy.set_metric(s)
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

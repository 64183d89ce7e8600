"""Two-phase flow in a rigid medium: the printed rigid model (2.54)-(2.56) (:class:`RigidModel`)
and Darcy flow with the pressure solved, (A.26)-(A.27) at v_s = 0 (:class:`DarcyTwoPhaseModel`)."""
from __future__ import annotations

import numpy as np

from .. import physics
from ..terms import NewtonFlux, NewtonSourceTerm, couple
from .base import GradientEnergy, Model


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
        self.chi_prime = float(options["chi_prime"])
        self.Gamma_prime = float(options["Gamma_prime"])
        S = self.cell_variable("S_g", S_init)
        mu = self.cell_variable("mu", 0.0, old=False)
        self.S, self.mu = S, mu
        self.potential_of = {"S_g": "mu"}
        self._newton_coefficients({"mu": ("S_g",)})
        speed = params.Q0 / params.phi0
        outflow = speed * domain.boundary_weights("right")
        evolution = (self.transient(S) + NewtonSourceTerm(coeff=self.coefficient(outflow), var=S)
                     == self.mobility_flux(S, mu, lambda f: (f * (1 - f), 1 - 2 * f),
                                           advection=domain.flow_velocity(speed)))
        self.gradient_energy = GradientEnergy(self.mesh, params, {("S_g", "S_g"): (params.Mr + 1.0) * self.Gamma_prime})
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
        Mr = params.Mr
        self.chi_prime = np.broadcast_to(np.asarray(chi_prime, float), (domain.ncells,)).copy()
        self.Gamma_prime = float(options["Gamma_prime"])
        S = self.cell_variable("S_g", S_init)
        mu = self.cell_variable("mu", 0.0, old=False)
        pressure = self.cell_variable("p", 0.0, old=False)
        self.S, self.mu, self.pressure = S, mu, pressure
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
        self.gradient_energy = GradientEnergy(self.mesh, params, {("S_g", "S_g"): 2.0 * self.Gamma_prime})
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
        drop = self._outlet_conductance * np.asarray(self.pressure.value)[c]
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
        Dp = ge.differences(np.asarray(self.pressure.value))
        Dg = Dp + ge.differences(np.asarray(self.mu.value))
        return float(np.sum(ge.weights * (m["gas"][0] * Dg**2 + m["liquid"][0] * Dp**2)))

    def boundary_power(self):
        """The work of the sources and the outlet: sum V (mu + p) s_g + sum V p (s - s_g) (the
        injected fluids enter at their pressures) minus what leaves through the outlet,
        sum over its faces of the gas flux times mu_P and the liquid flux times p_P (the
        discrete dF/dt = -dissipation + this, docs/model-2d.md)."""
        V = np.asarray(self.mesh.cellVolumes)
        mu, p = np.asarray(self.mu.value), np.asarray(self.pressure.value)
        power = float(np.sum(V * ((mu + p) * self.gas_source + p * (self.total_source - self.gas_source))))
        if self.outlet_cells.size:
            c = self.outlet_cells
            gas, liquid = self._outlet_fluxes()
            power -= float(np.sum(gas * (p[c] + mu[c]) + liquid * p[c]))
        return power

    def fields(self):
        return {"S_g": np.array(self.S.value), "p": np.array(self.pressure.value)}

    def static_fields(self):
        return {"chi_prime": self.chi_prime.copy()}

    def totals(self):
        return {"gas": self.params.phi0 * self.domain.integrate(self.S.value)}

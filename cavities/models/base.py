"""The base of every model: variables, sweeps, state, admissibility, the energy balance
(:class:`Model`), the potential equation (:func:`mu_equation`) and the gradient energies as
face sums (:class:`GradientEnergy`).  The package docstring (:mod:`cavities.models`) lists the
models."""
from __future__ import annotations

from typing import Dict

import numpy as np
import fipy as fp

from .. import physics
from ..errors import InadmissibleState
from ..terms import (CellCoefficient, DiffusionTerm, NewtonMobilityFlux, NewtonSourceTerm,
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

    def mobility_flux(self, phi, mu, mobility, factor=1.0, advection=None):
        """div(M(phi) grad mu - a phi), Newton-linearised (see NewtonMobilityFlux)."""
        flux = NewtonMobilityFlux(phi, mu, mobility, factor=factor, advection=advection,
                                  newton=self.options.get("newton_mobility", True))
        self._fluxes.append(flux)
        self.flux[phi.name] = flux
        return flux.term

    # -- stepping -----------------------------------------------------------
    #: {field: the potential that is its energy derivative}, set by each model
    potential_of: Dict[str, str] = {}
    #: the model's DamageEquation, or None
    damage = None
    #: the metric factor 1/L*^2 of the second derivatives on a piston-mapped mesh (1 otherwise)
    metric = 1.0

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
        constant}``; their FiPy terms are :func:`mu_equation`'s."""
        self.h = {mu: {v: self.coefficient() for v in vs} for mu, vs in fields.items()}
        self.h_const = {mu: self.coefficient() for mu in fields}

    def _potential_equation(self, mu, laplacian):
        """mu = h* + sum_v dh/dv (v - v*) + the Laplacians, as FiPy terms."""
        newton = [(c, self.variables[v]) for v, c in self.h[mu].items()]
        return mu_equation(self.variables[mu], (newton, self.h_const[mu]), laplacian)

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
        lap = self.gradient_energy.laplacians(fields, self.metric)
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
        return self.factors.L * (local + self.gradient_energy.energy(fields, self.metric))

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
            total += flux.factor * float(np.sum(ge.weights * conjugate * flow))
        return self.factors.L * total

    def boundary_power(self) -> float:
        """The rate at which the boundaries do work on the system (imposed fluxes, a moving
        wall): dF/dt = -dissipation + boundary_power.  Zero for a closed or periodic domain."""
        return 0.0


def mu_equation(mu, homogeneous, capillary):
    """mu = h(x*) + sum_j dh/dx_j (x_j - x_j*) + capillary terms, as FiPy terms.

    ``homogeneous`` is a list of (coefficient variable, unknown) pairs for the
    Newton part plus a constant coefficient holding h* - sum_j dh_j x_j*."""
    newton_terms, constant = homogeneous
    rhs = constant
    for coeff, var in newton_terms:
        rhs = NewtonSourceTerm(coeff=coeff, var=var) + rhs
    return fp.ImplicitSourceTerm(coeff=1.0, var=mu) == rhs + capillary


class GradientEnergy:
    """The gradient energies on a FiPy mesh, interfacial (2.25) and damage (2.23), written as
    sums over interior faces of the two-point face gradients (the differences DiffusionTerm is
    built from), so that the discrete Laplacians of the potential equations are exactly the
    derivatives of this energy:

        E_grad = s sum_f A_f d_f [(1/2) sum_ij K_ij Du_i Du_j + kappa_c L_d J(phi_f) (Dd)^2],
        Du = (u_2 - u_1)/d_f,

    ``K``: the symmetric interfacial matrix keyed by pairs of field names (each pair once);
    ``damage``: whether the damage-gradient energy is part of it (fields "phi" and "d");
    s = 1/L*^2 on a piston-mapped mesh (1 otherwise), the ``metric``."""

    def __init__(self, mesh, params, K, damage=False):
        from ..faces import face_geometry
        self.mesh, self.params, self.K, self.damage = mesh, params, dict(K), damage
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

    def energy(self, values, metric=1.0):
        """E_grad of the fields ``values`` (numpy arrays by name)."""
        D = {name: self.differences(v) for name, v in values.items()}
        quad = sum((0.5 if i == j else 1.0) * c * D[i] * D[j] for (i, j), c in self.K.items())
        if self.damage:
            params = self.params
            J_f = physics.jacobian(self.face_values(values["phi"]), params.phi0)
            quad = quad + params.kappa_c * params.L_d * J_f * D["d"] ** 2
        return metric * float(np.sum(self.weights * quad))

    def damage_porosity_source(self, phi, d, metric=1.0):
        """dE_grad/dphi_i / V_i of the damage-gradient part (through J(phi_f)): a cell array,
        part of the porosity potential (tiny, kappa_c L_d; kept so that the potential is the
        exact derivative of the energy)."""
        params, g = self.params, self.g
        w = (metric * self.weights * params.kappa_c * params.L_d
             * physics.djacobian_dphi(self.face_values(phi), params.phi0) * self.differences(d) ** 2)
        n = self.mesh.numberOfCells
        out = (np.bincount(g.id1, w * (1.0 - self.alpha), minlength=n)
               + np.bincount(g.id2, w * self.alpha, minlength=n))
        return out / self.volumes

    def laplacian_terms(self, variables, potentials):
        """``{potential: -sum_j K_ij lap u_j}`` as DiffusionTerms, with ``potentials`` naming the
        potential of each field (``{field: potential}``).  Their coefficients are face variables
        holding -K s (a plain face field: a negated term's coefficient would be an operator
        variable, which FiPy re-evaluates on every build); :meth:`set_metric` changes s."""
        self.coefficients = {}
        terms = {}
        for (i, j), c in self.K.items():
            face = self.coefficients[i, j] = face_variable(self.mesh, -c)
            for mu_of, var in ((i, variables[j]), (j, variables[i])) if i != j else ((i, variables[j]),):
                mu = potentials[mu_of]
                term = DiffusionTerm(coeff=face, var=var)
                terms[mu] = term if mu not in terms else terms[mu] + term
        return terms

    def set_metric(self, s):
        for key, face in self.coefficients.items():
            face.setValue(-s * self.K[key])

    def laplacians(self, variables, metric=1.0):
        """``{field: -sum_j K_ij lap u_j}`` of the current values, from numpy (for the initial
        potentials)."""
        div = face_divergence(self.mesh)
        lap = {name: div(np.asarray(var.faceGrad)) for name, var in variables.items()}
        out = {name: 0.0 for name in variables}
        for (i, j), c in self.K.items():
            out[i] = out[i] - metric * c * lap[j]
            if i != j:
                out[j] = out[j] - metric * c * lap[i]
        return out

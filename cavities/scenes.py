"""Scenes: what a run models (phases, domain, initial state, boundaries, outputs).

A scene names its model, its domain, its options (with defaults and allowed
ranges, settable with ``--set`` like the parameters), its default resolution,
end time, output times and step control.  :func:`run` turns a scene plus
parameters into a :class:`~cavities.results.Result`.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from typing import Any, Callable, Dict, Optional, Tuple

import numpy as np

from . import domains, models, physics
from .results import jsonable
from .parameters import FIG4_2_DELTAS, OPEN_UNIT, POSITIVE, Choice, ParameterError, Parameters, Range, check, preset
from .stepper import StepperOptions
from .trackers import SteadyState, Tracker


@dataclass(frozen=True)
class Option:
    default: Any
    allowed: Optional[Range]
    doc: str

    def validate(self, name, value):
        if self.allowed is not None and value is not None:
            check(name, value, self.allowed)
        return value


@dataclass(frozen=True)
class Scene:
    name: str
    description: str
    equations: str
    preset: str
    #: ``domain(cells, options)``: cells is N (1D) or (nx, ny) (a 2D grid, if 2 is in ``dims``)
    domain: Callable[[Any, Dict[str, Any]], domains.Domain]
    options: Dict[str, Option]
    cells: int
    t_end: float
    times: Tuple[float, ...]
    stepper: StepperOptions
    build: Callable[["Scene", domains.Domain, Parameters, Dict[str, Any]], models.Model]
    steady: bool = False  # stop at steady state (and record it) before t_end
    steady_rate: float = 1e-5
    #: optional ``stop(domain, params, options) -> Tracker or None``: a tracker that may end
    #: the run early; it has ``reached`` (the time, or None) and ``status`` (saved as the
    #: result's status, e.g. "steady" or "formed").  Default: SteadyState if ``steady``.
    stop: Optional[Callable] = None
    #: optional ``t_end_from_options(options) -> t_end`` used when no t_end is given (a
    #: scene whose duration follows from its options, e.g. a piston schedule), and
    #: ``times_from_options(options, t_end) -> times`` used when no times are given
    t_end_from_options: Optional[Callable] = None
    times_from_options: Optional[Callable] = None
    #: optional ``check(params, options)``: raises ParameterError for settings that are each
    #: in range but not together (called by :func:`setup`, before any work)
    check: Optional[Callable] = None
    #: optional ``params_from_options(params, options) -> params``: the parameters a run
    #: actually uses when an option derives one of them (applied by :func:`setup`, so the
    #: saved parameters, the cache rule and the model all see the same values)
    params_from_options: Optional[Callable] = None
    #: the discretisation's version, saved with each run and part of the cache rule: runs made
    #: by an older discretisation of the same equations are recomputed, not reused.  None: the
    #: original one (unchanged for the rigid scene).
    discretisation: Optional[str] = None
    #: optional ``interfaces(params, options) -> {name: Gamma}``: the interfacial coefficients
    #: whose sqrt sets the interface widths (a run warns when the mesh does not resolve them)
    interfaces: Optional[Callable] = None
    #: the dimensions the scene runs in: (1,), or (1, 2) for a scene whose physics carries
    #: over to a 2D grid unchanged (no 1D closure in it)
    dims: Tuple[int, ...] = (1,)
    #: whether the scene runs on a mesh read from a file (``--mesh FILE``): its boundaries are
    #: all alike (closed, or all an outlet), so any 2D shape will do
    mesh_files: bool = False
    #: ``uses(options) -> names``: the parameters that change this scene's results with these
    #: options (the others drop out of its equations, e.g. D without a solid); ``--set`` refuses
    #: the rest (tests/test_runs.py checks each list against runs).  None: all of them
    uses: Optional[Callable[[Dict[str, Any]], Tuple[str, ...]]] = None

    def parameters_used(self, options) -> Tuple[str, ...]:
        """The parameters this scene's results depend on, with ``options``, in the order of
        :class:`~cavities.parameters.Parameters`."""
        names = tuple(Parameters.__dataclass_fields__)
        if self.uses is None:
            return names
        used = set(self.uses(options))
        return tuple(n for n in names if n in used)

    def stop_tracker(self, domain, params, options):
        if self.stop is not None:
            return self.stop(domain, params, options)
        if self.steady:
            from .trackers import SteadyState
            return SteadyState(self.steady_rate)
        return None

    def resolve_options(self, given: Dict[str, Any]) -> Dict[str, Any]:
        unknown = set(given) - set(self.options)
        if unknown:
            raise ParameterError(unknown_names_message(self, sorted(unknown)))
        out = {k: o.default for k, o in self.options.items()}
        out.update(given)
        for k, o in self.options.items():
            o.validate(k, out[k])
        return out

    def stepper_options(self, opts):
        """The scene's step control with any ``tol``/``dt_max``/... options applied."""
        over = {k: opts[k] for k in ("tol", "dt_max", "dt0", "max_change", "time_rtol", "time_atol", "time_order")
                if opts.get(k) is not None}
        return self.stepper.replace(**over)


def unknown_names_message(scene, unknown):
    """The message for ``--set`` names that are neither a parameter nor an option of ``scene``:
    the close matches first, then every name the scene takes."""
    import difflib
    params = list(Parameters.__dataclass_fields__) + ["Gamma"]
    known = params + list(scene.options)
    hints = []
    for name in unknown:
        close = difflib.get_close_matches(name, known, n=3, cutoff=0.6)
        if close:
            hints.append(f"{name!r}: did you mean {' or '.join(close)}?")
    return (f"unknown parameter or option {', '.join(map(repr, unknown))} for scene {scene.name!r}"
            + (f" ({'; '.join(hints)})" if hints else "")
            + f"; its parameters: {', '.join(scene.parameters_used(setup(scene.name)[2]))}"
            + f"; its options: {', '.join(scene.options)} (cavities list)")


_STEP_OPTIONS = {
    "tol": Option(None, Range(1e-15, 1e-1), "sweep tolerance (max-norm of the Newton update)"),
    "dt_max": Option(None, Range(0.0, math.inf, open_lo=True), "largest time step"),
    "max_change": Option(None, Range(1e-6, 1.0), "largest change of a field per step"),
    "time_rtol": Option(None, Range(1e-6, 10.0),
                        "local time error allowed, relative to the change per step (formation: 0.006 with BDF2; "
                        "growth-rate error about 0.7 time_rtol with backward Euler, 1.4 time_rtol with BDF2)"),
    "time_order": Option(None, Range(1, 2, integer=True),
                         "1: backward Euler, 2: variable-step BDF2"),
    "time_atol": Option(None, Range(0.0, 1.0),
                        "absolute floor of the local time error (default 1e-13); keep it above the "
                        "round-off drift of a step (~1e-13) and below the noise amplitude"),
}


# -- gas-liquid (2.46)-(2.47) ---------------------------------------------------
def _check_gas_liquid(p, o):
    if not 0.0 < o["phi_g0"] - o["amplitude"] < o["phi_g0"] + o["amplitude"] < 1.0:
        raise ParameterError(f"amplitude = {o['amplitude']!r} is outside the allowed range [0, "
                             f"{min(o['phi_g0'], 1 - o['phi_g0']):g}) for phi_g0 = {o['phi_g0']:g}: the initial "
                             "gas fraction phi_g0 +- amplitude must lie in (0, 1)")


def _build_gas_liquid(scene, domain, p, o):
    rng = np.random.default_rng(int(o["seed"]))
    noise = o["amplitude"] * (2.0 * rng.random(domain.ncells) - 1.0)
    return models.GasLiquidModel(domain, p, o, o["phi_g0"] + noise)


# -- liquid-solid through-flow (2.38), (2.48)-(2.49) ----------------------------
def _liquid_solid_params(p, o):
    if o["L_d_over_Gamma2"] is not None:
        p = p.replace(L_d=o["L_d_over_Gamma2"] * p.Gamma2)
    if p.Q0 == 0:
        raise ParameterError("Q0 = 0 is outside the allowed range (0, inf) for scene 'liquid-solid'")
    return p


def _build_liquid_solid(scene, domain, p, o):
    return models.LiquidSolidModel(domain, p, o, np.full(domain.ncells, p.phi0))


# -- rigid imbibition (2.54)-(2.56) ----------------------------------------------
def rigid_groups(p, o):
    """chi' = phi[chi_gl + chi_gsl(1 - phi)] and Gamma' = phi Gamma/2, unless given: the values
    (2.55)-(2.56) take from (2.39)-(2.40) at fixed phi (the printed chi_gs and phi Gamma are
    typos, docs/thesis-errata.md 4b; Fig 2.6 gives both directly)."""
    chi = o["chi_prime"] if o["chi_prime"] is not None else p.phi0 * (p.chi_gl + p.chi_gsl * (1 - p.phi0))
    gam = o["Gamma_prime"] if o["Gamma_prime"] is not None else 0.5 * p.phi0 * p.Gamma
    return chi, gam


def _build_rigid(scene, domain, p, o):
    chi, gam = rigid_groups(p, o)
    if gam <= 0:
        raise ParameterError(f"Gamma_prime = {gam!r} is outside the allowed range (0, inf)")
    return models.RigidModel(domain, p, dict(o, chi_prime=chi, Gamma_prime=gam),
                             np.full(domain.ncells, 1.0 - o["S_l0"]))


# -- rigid flow with the pressure solved: rigid-flow, injection (docs/model-2d.md) ----------
def random_field(centres, correlation, seed, modes=2000):
    """A seeded Gaussian random field of zero mean, unit variance and correlation
    exp(-r^2 / (2 correlation^2)), evaluated at ``centres`` ((N,) or (N, dim)) as a sum of
    ``modes`` random Fourier modes sqrt(2/modes) cos(k.x + theta), k ~ N(0, 1/correlation^2):
    the same seed gives the same field on every mesh (so a medium can be refined)."""
    x = np.asarray(centres, float)
    x = x[:, None] if x.ndim == 1 else x
    rng = np.random.default_rng(int(seed))
    k = rng.normal(0.0, 1.0 / correlation, size=(modes, x.shape[1]))
    theta = 2.0 * np.pi * rng.random(modes)
    out = np.zeros(len(x))
    for start in range(0, modes, 250):  # in blocks: N x 250 at a time
        sl = slice(start, start + 250)
        out += np.cos(x @ k[sl].T + theta[sl]).sum(axis=1)
    return np.sqrt(2.0 / modes) * out


def medium_chi_prime(domain, o):
    """chi'(x) of a rigid scene: ``chi_prime`` plus ``chi_spread`` times a random field of
    correlation length ``chi_correlation`` (seed ``seed``); chi' > 2 everywhere (else the
    medium's two fluids would mix there and no front exists), checked here, before the run."""
    chi = np.full(domain.ncells, float(o["chi_prime"]))
    if o["chi_spread"]:
        chi = chi + o["chi_spread"] * random_field(domain.centres, o["chi_correlation"], o["seed"])
    if chi.min() <= 2.0:
        raise ParameterError(
            f"chi_spread = {o['chi_spread']!r} is outside the allowed range for chi_prime = {o['chi_prime']:g}: "
            f"chi' reaches {chi.min():.3g}; it must stay above 2 in every cell (lower chi_spread, or raise chi_prime)")
    return chi


def _check_rigid_medium(p, o):
    if not o["chi_prime"] > 2.0:
        raise ParameterError(f"chi_prime = {o['chi_prime']!r} is outside the allowed range (2, inf): "
                             "below 2 the two fluids mix and no displacement front exists")


def _initial_saturation(o, chi, inject_gas=True):
    """The resident fluid at its binodal (mu = 0 in every cell, whatever chi'), unless S_init is given."""
    if o["S_init"] is not None:
        return np.full(len(chi), float(o["S_init"]))
    low = physics.symmetric_binodal_low(chi)
    return low if inject_gas else 1.0 - low


def _build_rigid_flow(scene, domain, p, o):
    chi = medium_chi_prime(domain, o)
    gas = o["inject"] == "gas"
    inflow = -domain.boundary_weights("left") * p.Q0 / p.phi0  # per unit porosity
    return models.DarcyTwoPhaseModel(domain, p, o, _initial_saturation(o, chi, gas), chi,
                                     outlet=domain.side_faces("right"),
                                     sources={"gas": inflow if gas else 0.0, "total": inflow})


def _injection_domain(cells, o):
    if o["geometry"] == "square":
        return domains.bounded(cells, o["length"])
    if np.ndim(cells) == 0:
        raise ParameterError(f"cells = {cells!r} is not allowed with geometry = 'disk'; allowed: NXxNY "
                             "(the disk's cell size is length/NX)")
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        path = domains.disk_mesh_file(os.path.join(tmp, "disk.msh"), o["length"] / 2.0, o["length"] / cells[0])
        domain = domains.MeshFile2D(path)
    domain.path = f"gmsh disk, radius {o['length'] / 2.0:g}, cell size {o['length'] / cells[0]:g}"
    return domain


def inlet_cells(domain, radius):
    """The cells of the injection inlet: centres within ``radius`` of the domain's centre (at
    least the cells nearest to it)."""
    c = np.atleast_2d(np.asarray(domain.centres, float).T).T
    middle = 0.5 * (c.min(axis=0) + c.max(axis=0))
    r = np.sqrt(np.sum((c - middle) ** 2, axis=1))
    return r <= max(radius, r.min() * (1 + 1e-9))


def _build_injection(scene, domain, p, o):
    chi = medium_chi_prime(domain, o)
    inlet = inlet_cells(domain, o["inlet_radius"])
    V = np.asarray(domain.mesh.cellVolumes)
    source = np.where(inlet, o["rate"] / (p.phi0 * np.sum(V[inlet])), 0.0)
    return models.DarcyTwoPhaseModel(domain, p, o, _initial_saturation(o, chi), chi,
                                     outlet=np.asarray(domain.mesh.exteriorFaces),
                                     sources={"gas": source, "total": source})


class Breakthrough(Tracker):
    """The volume balance of a run with sources and an outlet, and its breakthrough: after every
    accepted step, the gas in the medium, the gas injected and the gas that has left (the
    outlet's discrete flux times the step: backward Euler's own balance, exact to the solver
    tolerance), and the time the injected ``fluid`` first reaches the outlet (its saturation
    above 1/2 in a cell beside it).
    With ``stop``, the run ends there.  ``info``: the balance and the breakthrough time."""

    status = "breakthrough"

    def __init__(self, stop=True, fluid="gas"):
        self.stop_at_breakthrough, self.fluid = stop, fluid
        self.reached, self.info = None, None
        self.t, self.gas, self.injected, self.out = [], [], [], []

    def _record(self, stepper, dt):
        m = stepper.model
        phi = m.params.phi0
        gas_in, _ = m.injection()
        gas_out, _ = m.outflow()
        self.t.append(stepper.t)
        self.gas.append(m.totals()["gas"])
        self.injected.append((self.injected[-1] if self.injected else 0.0) + phi * gas_in * dt)
        self.out.append((self.out[-1] if self.out else 0.0) + phi * gas_out * dt)

    def start(self, stepper):
        if not self.t:
            self._record(stepper, 0.0)

    def checkpoint_state(self):
        return {"record": json.dumps({"t": self.t, "gas": self.gas, "injected": self.injected, "out": self.out,
                                      "reached": self.reached, "info": self.info})}

    def restore_checkpoint(self, state):
        record = json.loads(str(state["record"]))
        self.t, self.gas, self.injected, self.out = (record[k] for k in ("t", "gas", "injected", "out"))
        self.reached, self.info = record["reached"], record["info"]

    def after_step(self, stepper, info):
        self._record(stepper, info.dt)
        S_out = stepper.model.outlet_saturation()
        S_out = S_out if S_out.size else np.zeros(1)
        arrived = S_out.max() > 0.5 if self.fluid == "gas" else S_out.min() < 0.5
        broke = self.reached is None and arrived
        if broke:
            self.reached = stepper.t
        self.info = self.balance()
        return bool(broke and self.stop_at_breakthrough)

    def balance(self):
        """{t, gas, injected, out, error}: the gas volume's budget at the last step; error is
        (gas - gas_0 + out - injected)/injected."""
        change = self.gas[-1] - self.gas[0]
        inj = self.injected[-1]
        return {"t": self.t[-1], "gas": self.gas[-1], "gas_start": self.gas[0], "injected": inj,
                "out": self.out[-1], "breakthrough_time": self.reached,
                "error": (change + self.out[-1] - inj) / inj if inj else float("nan")}


def _rigid_flow_stop(domain, params, options):
    return Breakthrough(stop=options["stop"] == "breakthrough", fluid=options.get("inject", "gas"))


_MEDIUM_OPTIONS = {
    "chi_prime": Option(5.0, Range(2.0, math.inf, open_lo=True), "mean chi' of the medium (> 2)"),
    "chi_spread": Option(0.0, Range(0.0, math.inf), "standard deviation of chi' (a random field; 0: homogeneous)"),
    "chi_correlation": Option(0.05, Range(0.0, math.inf, open_lo=True), "correlation length of the chi' field"),
    "seed": Option(0, Range(0, 2**32 - 1, integer=True), "seed of the chi' field"),
    "Gamma_prime": Option(2.5e-4, Range(0.0, math.inf, open_lo=True),
                          "Gamma' (printed-form convention: mu = ... - 2 Gamma' lap S)"),
    "S_init": Option(None, OPEN_UNIT, "initial gas saturation (default: the resident fluid's binodal)"),
    "stop": Option("breakthrough", Choice(("breakthrough", "t_end")),
                   "end the run when gas reaches the outlet, or at t_end"),
}


# -- spontaneous cavity formation: full model (2.36)-(2.45), (3.1)-(3.2) -------------
def formation_noise(x, length, amplitude, modes, seed):
    """nu(x) of (3.1): a sum of ``modes`` sinusoids sin(2 pi n x/L + theta_n), n = 1..modes,
    with amplitudes and phases uniform random (seeded), scaled so that max|nu| = amplitude.
    Whole wavelengths only, so nu is periodic with zero mean (the gas total is S0 phi0 L);
    the same seed gives the same nu on every mesh."""
    rng = np.random.default_rng(int(seed))
    amp = rng.random(modes)
    phase = 2.0 * np.pi * rng.random(modes)
    n = np.arange(1, modes + 1)
    fine = np.linspace(0.0, length, 4096, endpoint=False)
    scale = np.abs(np.sin(2 * np.pi * np.outer(fine, n) / length + phase) @ amp).max()
    return amplitude * (np.sin(2 * np.pi * np.outer(x, n) / length + phase) @ amp) / scale


def _build_formation(scene, domain, p, o):
    if p.Q0 != 0:
        raise ParameterError(f"Q0 = {p.Q0!r} is outside the allowed range [0, 0] for scene 'formation' "
                             "(a through-flow on a periodic domain is a bulk translation, §3.1)")
    phi_g0, phi0p = p.S0 * p.phi0, p.phi0 - abs(p.phi_star)
    if not 0 < phi_g0 - o["amplitude"] < phi_g0 + o["amplitude"] < phi0p:
        raise ParameterError(
            f"amplitude = {o['amplitude']!r} is outside the allowed range: S0 phi0 +- amplitude must lie "
            f"in (0, phi0 - phi_star) = (0, {phi0p:g})")
    phi_g = phi_g0 + formation_noise(domain.x, domain.length, o["amplitude"], o["modes"], o["seed"])
    return models.ThreePhaseModel(domain, p, o, phi_g, np.full(domain.ncells, phi0p))


class CavitiesFormed(Tracker):
    """Stop the run when cavities have formed: at the first accepted step where every
    region with phi_g above its mean (by half the ``uniform_spread`` of
    :func:`cavities.analysis.diagnostics.diagnose`, 0.01) is solid-free (state "cavities").
    This is the moment Fig 3.4 measures Delta_g, the width of those regions at that level:
    after the separation, before coarsening.  ``info`` keeps the diagnosis of that state."""

    status = "formed"

    def __init__(self, domain, params):
        self.domain, self.params = domain, params
        self.reached, self.info = None, None

    def checkpoint_state(self):
        return {"record": json.dumps({"reached": self.reached, "info": jsonable(self.info)})}

    def restore_checkpoint(self, state):
        record = json.loads(str(state["record"]))
        self.reached, self.info = record["reached"], record["info"]

    def after_step(self, stepper, info):
        from .analysis.diagnostics import diagnose
        fields = stepper.model.fields()
        level = self.domain.integrate(fields["phi_g"]) / self.domain.integrate(1.0 + 0 * fields["phi_g"]) + 0.01
        dg = diagnose(self.domain.x, fields, self.params, length=self.domain.length,
                      periodic=self.domain.periodic, energies=False, level=level)
        if dg.state != "cavities":
            return False
        self.reached = stepper.t
        self.info = {"count": len(dg.regions), "sizes": dg.sizes, "packing_phi_s": dg.packing_phi_s,
                     "starts": [r.start for r in dg.regions], "level": level}
        return True


class SeparatedSteadyState(SteadyState):
    """Steady state, counted only once phi_g has separated (range above 0.02, the
    diagnostics' uniform spread): in the linear stage the tiny noise changes slowly
    too, and a plain rate test would stop the run there."""

    def after_step(self, stepper, info):
        done = super().after_step(stepper, info)
        if np.ptp(np.asarray(stepper.model.variables["phi_g"].value)) < 0.02:
            self.count, self.reached = 0, None
            return False
        return done


def _formation_stop(domain, params, options):
    if options["stop"] == "formed":
        return CavitiesFormed(domain, params)
    if options["stop"] == "steady":
        return SeparatedSteadyState(options["steady_rate"])
    return None


#: the parameters of the full model (2.36)-(2.45) that both three-phase scenes use (Q0 must be 0)
_THREE_PHASE = ("phi0", "Mr", "D", "varsigma", "chi_gs", "chi_gl", "chi_gsl", "Gamma1", "Gamma2", "Gamma3",
                "kappa_c", "L_d", "Theta")


def _three_phase_interfaces(p):
    return {k: v for k, v in (("Gamma1", p.Gamma1), ("Gamma2", p.Gamma2), ("Gamma3", p.Gamma3)) if v > 0}


SCENES: Dict[str, Scene] = {}

#: the potentials are the derivatives of the discrete energy (docs/numerics.md, 2026-12-18)
GRADIENT_FLOW = "gradient-flow-1"
#: the same, with BDF2 (time_order 2, time_rtol 0.006) as the formation scene's default
GRADIENT_FLOW_BDF2 = "gradient-flow-1+bdf2"
#: the collapse scene's, since its Newton sweeps may take 16 (not 10) before a step is cut: a
#: default that changes every run's step sequence changes the tag, so cached runs are remade
GRADIENT_FLOW_16_SWEEPS = "gradient-flow-1+16-sweeps"


def _register(scene):
    SCENES[scene.name] = scene
    return scene


_register(Scene(
    name="gas-liquid",
    description="gas-liquid spinodal decomposition and coarsening, periodic (Fig 2.4)",
    equations="(2.46)-(2.47)",
    preset="fig2_4",
    domain=lambda n, o: domains.periodic(n),
    options={"phi_g0": Option(0.55, OPEN_UNIT, "mean initial gas fraction"),
             "amplitude": Option(0.01, Range(0.0, 0.5), "half-width of the uniform initial noise"),
             "seed": Option(0, Range(0, 2**32 - 1, integer=True), "noise seed"),
             **_STEP_OPTIONS},
    cells=500, t_end=0.1,
    times=(0.0, 1e-5, 2e-5, 4e-5, 1e-4, 1e-3, 1e-2, 0.1),
    stepper=StepperOptions(dt0=1e-8, dt_max=1e-3, max_change=0.5),
    build=_build_gas_liquid, check=_check_gas_liquid, discretisation=GRADIENT_FLOW,
    interfaces=lambda p, o: {"Gamma": p.Gamma},
    uses=lambda o: ("Mr", "chi_gl", "Gamma1", "Gamma2", "Gamma3"),
    dims=(1, 2), mesh_files=True,
))

_register(Scene(
    name="liquid-solid",
    description="through-flow compression of a saturated packing to steady state (Fig 2.5)",
    equations="(2.38), (2.48)-(2.49)",
    preset="fig2_5",
    domain=lambda n, o: domains.Bounded1D(
        n, refine=None if o["refine_dx"] is None else (o["refine_x"], o["refine_dx"])),
    options={"refine_dx": Option(None, Range(0.0, 0.1, open_lo=True),
                                 "cell width on [0, refine_x] (default: uniform mesh)"),
             "refine_x": Option(0.3, Range(0.0, 1.0, open_lo=True, open_hi=True),
                                "extent of the refined region (the cavity and its interface)"),
             "L_d_over_Gamma2": Option(0.1, Range(0.0, math.inf),
                                       "if set, L_d = this * Gamma2 (Fig 2.5: 0.1); None keeps L_d"),
             "mixing": Option(0.0, Range(0.0, 1.0),
                              "weight of the mixing potential Pi_l in (2.49): 1 as printed, 0 for "
                              "the sharp-interface comparison (docs/thesis-errata.md)"),
             **_STEP_OPTIONS},
    cells=500, t_end=20.0, times=(0.0, 0.1, 0.5, 2.0, 20.0),
    stepper=StepperOptions(dt0=1e-5, dt_max=1.0, max_change=0.5),
    build=_build_liquid_solid, steady=True, steady_rate=1e-5, params_from_options=_liquid_solid_params,
    discretisation=GRADIENT_FLOW, interfaces=lambda p, o: {"Gamma2": p.Gamma2},
    # no gas: the chi's multiply phi_g; L_d follows Gamma2 unless L_d_over_Gamma2 is None
    uses=lambda o: ("phi0", "D", "varsigma", "Gamma2", "kappa_c", "Theta", "Q0")
                   + (("L_d",) if o["L_d_over_Gamma2"] is None else ()),
))

_register(Scene(
    name="rigid-imbibition",
    description="liquid injection into a rigid gas-saturated medium (Fig 2.6)",
    equations="(2.54)-(2.56)",
    preset="fig2_6",
    domain=lambda n, o: domains.Bounded1D(n),
    options={"chi_prime": Option(None, Range(), "chi' (default phi[chi_gl + chi_gsl(1-phi)], errata 4b)"),
             "Gamma_prime": Option(None, Range(0.0, math.inf, open_lo=True),
                                   "Gamma' (default phi Gamma/2, errata 4b)"),
             "S_l0": Option(1e-4, OPEN_UNIT, "initial liquid saturation"),
             **_STEP_OPTIONS},
    cells=500, t_end=0.95, times=(0.0, 0.05, 0.15, 0.35, 0.55, 0.75, 0.95),
    stepper=StepperOptions(dt0=1e-6, dt_max=0.01, max_change=0.5),
    build=_build_rigid, interfaces=lambda p, o: {"Gamma_prime": rigid_groups(p, o)[1]},
    uses=lambda o: (("phi0", "Q0", "Mr") + (("chi_gl", "chi_gsl") if o["chi_prime"] is None else ())
                    + (("Gamma1", "Gamma2", "Gamma3") if o["Gamma_prime"] is None else ())),
))


_register(Scene(
    name="rigid-flow",
    description="drainage or imbibition of a rigid medium with the pressure solved, inflow at x = 0, "
                "outlet at x = L (1D, or a 2D strip)",
    equations="(2.54) with (A.26)-(A.27): Darcy flow, elliptic pressure (docs/model-2d.md)",
    preset="fig2_6",
    domain=lambda n, o: domains.bounded(n),
    options={**_MEDIUM_OPTIONS,
             "inject": Option("liquid", Choice(("liquid", "gas")),
                              "the fluid entering at x = 0 at the rate Q0 (liquid: imbibition, gas: drainage)"),
             "stop": Option("t_end", Choice(("breakthrough", "t_end")),
                            "end the run when the injected fluid's gas reaches the outlet, or at t_end"),
             **_STEP_OPTIONS},
    cells=500, t_end=0.95, times=(0.0, 0.05, 0.15, 0.35, 0.55, 0.75, 0.95),
    stepper=StepperOptions(dt0=1e-6, dt_max=0.01, max_change=0.5),
    build=_build_rigid_flow, check=_check_rigid_medium, stop=_rigid_flow_stop,
    interfaces=lambda p, o: {"Gamma_prime": o["Gamma_prime"]}, dims=(1, 2),
    uses=lambda o: ("phi0", "Q0", "Mr"),
))

_register(Scene(
    name="injection",
    description="non-wetting fluid injected at a constant rate at the centre of a rigid medium "
                "saturated with the wetting one, outlet at p = 0 on the boundary (§6.1.1)",
    equations="(2.54) with (A.26)-(A.27): Darcy flow, elliptic pressure (docs/model-2d.md)",
    preset="injection",
    domain=lambda n, o: _injection_domain(n, o),
    options={**_MEDIUM_OPTIONS,
             "geometry": Option("square", Choice(("square", "disk")),
                                "square: the NX x NY grid of --cells; disk: a Gmsh triangle mesh of diameter "
                                "length, cell size length/NX"),
             "rate": Option(1.0, Range(0.0, math.inf, open_lo=True),
                            "injected gas volume per unit time (per unit depth in 2D)"),
             "inlet_radius": Option(0.02, Range(0.0, math.inf), "radius of the inlet (cells within it)"),
             "length": Option(1.0, Range(0.0, 100.0, open_lo=True), "side of the square (length in 1D)"),
             **_STEP_OPTIONS},
    cells=(128, 128), t_end=1.0, times=(0.0, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.75, 1.0),
    # tol 1e-5 and up to 8 sweeps before a step shrinks: 40 % fewer sweeps than 1e-6 / 6 on a
    # 64^2 run to t = 0.1, front radius the same to 1e-4 (docs/performance.md, "Injection")
    stepper=StepperOptions(dt0=1e-6, dt_max=0.01, max_change=0.5, damping=True, tol=1e-5,
                           easy_sweeps=5, hard_sweeps=8, max_sweeps=12),
    build=_build_injection, check=_check_rigid_medium, stop=_rigid_flow_stop,
    interfaces=lambda p, o: {"Gamma_prime": o["Gamma_prime"]}, dims=(1, 2), mesh_files=True,
    uses=lambda o: ("phi0", "Mr"),  # the rate is the option rate, not Q0
))


_register(Scene(
    name="formation",
    description="spontaneous cavity formation from gas spread through the pores, periodic (Fig 3.1)",
    equations="(2.36)-(2.45), (3.1)-(3.2)",
    preset="fig3_1",
    domain=lambda n, o: domains.Periodic1D(n, o["length"]),
    options={"length": Option(1.0, Range(0.0, 100.0, open_lo=True),
                              "domain length L (thesis: 1); a shorter periodic cell holds fewer cavities"),
             "amplitude": Option(1e-10, Range(0.0, 0.5, open_lo=True),
                                "max |nu| of the initial noise (3.1); 1e-10 (far above round-off: the pattern does "
                                "not depend on the summation order) opens Fig 3.1's cavities at t ~ 0.0045"),
             "modes": Option(100, Range(1, 10**5, integer=True), "number of sinusoids in the noise"),
             "seed": Option(0, Range(0, 2**32 - 1, integer=True), "noise seed"),
             "stop": Option("t_end", Choice(("t_end", "formed", "steady")),
                            "end the run at t_end, when cavities have formed (Fig 3.4), or at steady state"),
             "steady_rate": Option(1e-4, POSITIVE, "steady state: max |d field/dt| below this for 5 steps"),
             **_STEP_OPTIONS},
    cells=500, t_end=1.0, times=(0.0, 0.004, 0.006, 0.008, 1.0), stop=_formation_stop,
    stepper=StepperOptions(dt0=1e-7, dt_max=0.05, max_change=0.3, time_rtol=0.006, time_order=2, tol=1e-5,
                           max_sweeps=10, hard_sweeps=7, damping=True),
    build=_build_formation, discretisation=GRADIENT_FLOW_BDF2, interfaces=lambda p, o: _three_phase_interfaces(p),
    uses=lambda o: _THREE_PHASE + ("S0", "phi_star"),
))


# -- deformation-driven cavity collapse: piston-mapped domain (4.1)-(4.10) ---------


def collapse_schedule(o):
    """The piston schedule of the collapse options: advance at ``piston_speed`` to
    ``delta_star``, hold for ``hold``, then retract to ``retract_to`` (if set)."""
    return domains.PistonSchedule.advance_hold_retract(o["piston_speed"], o["delta_star"],
                                                       o["hold"], o["retract_to"])


def _collapse_t_end(o):
    return collapse_schedule(o).t_end


def _collapse_times(o, t_end):
    """``snapshots`` equally spaced times on [0, t_end], the schedule's knots and the times
    at which the advancing piston passes the Fig 4.2 positions."""
    sched = collapse_schedule(o)
    extra = list(sched.knot_times) + [d / o["piston_speed"] for d in FIG4_2_DELTAS if d <= o["delta_star"]]
    times = np.linspace(0.0, t_end, int(o["snapshots"])).tolist() + [t for t in extra if t <= t_end]
    return tuple(sorted({min(float(f"{t:.12g}"), t_end) for t in times}))


def collapse_initial_state(x, p, o):
    """(4.10) smoothed: a cavity on [1 - Delta_g0, 1] (phi_g = phi = 1) beside a relaxed
    liquid-saturated packing (phi_g = 0, phi = phi0), joined by H = (1 + tanh((x - x_c)/w))/2
    with x_c = 1 - Delta_g0 and w = ``width`` (default sqrt(Gamma)); the absent phases keep
    a fraction ``floor`` (the logarithms of (2.40) need every fraction in (0, 1)).  d = phi."""
    w = o["width"] if o["width"] is not None else math.sqrt(p.Gamma)
    eps = o["floor"]
    H = 0.5 * (1.0 + np.tanh((np.asarray(x) - (1.0 - o["Delta_g0"])) / w))
    phi_g = eps + (1.0 - 3.0 * eps) * H      # packing: eps gas; cavity: 1 - 2 eps gas
    phi = p.phi0 + (1.0 - eps - p.phi0) * H  # cavity: eps liquid, eps solid
    return phi_g, phi, phi.copy()


def _check_collapse(p, o):
    if p.Q0 != 0:
        raise ParameterError(f"Q0 = {p.Q0!r} is outside the allowed range [0, 0] for scene 'collapse' "
                             "(the impermeable right wall fixes q = 0, §4.1.1)")
    if not o["floor"] < p.phi0 - o["floor"]:
        raise ParameterError(f"floor = {o['floor']!r} is outside the allowed range (0, phi0/2) = "
                             f"(0, {p.phi0 / 2:g})")
    # the piston cannot squeeze the solid into less than its own volume: x in [delta, 1]
    # must hold the solid of the initial state, (1 - phi0)(1 - Delta_g0) + floor Delta_g0
    solid = (1.0 - p.phi0) * (1.0 - o["Delta_g0"]) + o["floor"] * o["Delta_g0"]
    if not o["delta_star"] < 1.0 - solid:
        raise ParameterError(
            f"delta_star = {o['delta_star']!r} is outside the allowed range [0, {1.0 - solid:.4g}) for "
            f"phi0 = {p.phi0:g}, Delta_g0 = {o['Delta_g0']:g}: the solid (volume {solid:.4g}) cannot be "
            "compressed into less than its own volume")


def _build_collapse(scene, domain, p, o):
    phi_g, phi, d = collapse_initial_state(domain.x, p, o)
    return models.ThreePhaseModel(domain, p, o, phi_g, phi, d_init=d)


_register(Scene(
    name="collapse",
    description="deformation-driven collapse of a cavity by a fluid-permeable piston (Figs 4.2-4.4)",
    equations="(2.36)-(2.45) mapped: (4.1)-(4.10)",
    preset="fig4_2",
    domain=lambda n, o: domains.PistonMapped1D(n, collapse_schedule(o)),
    check=_check_collapse,
    options={"Delta_g0": Option(0.18, Range(0.0, 0.9, open_lo=True), "initial cavity size (4.10)"),
             "piston_speed": Option(1e-4, Range(0.0, 0.1, open_lo=True), "piston speed delta_dot"),
             "delta_star": Option(0.3, Range(0.0, 0.9), "maximum piston displacement delta*"),
             "hold": Option(0.0, Range(0.0, math.inf), "time the piston rests at delta*"),
             "retract_to": Option(None, Range(0.0, 0.9),
                                  "if set, retract at the same speed to this delta (< delta*), §4.2"),
             "width": Option(None, Range(0.0, 0.1, open_lo=True),
                             "tanh width of the initial interface (default sqrt(Gamma))"),
             "floor": Option(0.01, Range(0.0, 0.1, open_lo=True),
                             "fraction of each absent phase in the initial pure regions"),
             "snapshots": Option(121, Range(2, 10**5, integer=True),
                                 "equally spaced snapshots on [0, t_end] (plus knots and Fig 4.2 times)"),
             **_STEP_OPTIONS},
    cells=500, t_end=3000.0, times=(0.0,),
    t_end_from_options=_collapse_t_end, times_from_options=_collapse_times,
    # max_sweeps 16: where the solid recompacts, a cell's damage switches branch (d 0.998 -> 0.02)
    # and Newton needs 9-16 sweeps at any dt; with 10, every run cut 15-320 steps for it and two
    # Fig 4.7 runs failed (docs/collapse.md); Fig 4.2: 327 -> 276 steps, numbers to 1e-6
    stepper=StepperOptions(dt0=1e-4, dt_max=1e6, max_change=0.3, tol=1e-5,
                           max_sweeps=16, hard_sweeps=7, damping=True),
    build=_build_collapse, discretisation=GRADIENT_FLOW_16_SWEEPS,
    interfaces=lambda p, o: _three_phase_interfaces(p),
    uses=lambda o: _THREE_PHASE,
))

def get(name) -> Scene:
    if name not in SCENES:
        raise ParameterError(f"unknown scene {name!r}; known scenes: {', '.join(SCENES)}")
    return SCENES[name]


def check_cells(scene, cells):
    """The resolution of a run of ``scene``: a whole number N in [8, 10^7] (1D) or, where
    the scene runs in 2D, a pair (nx, ny) (nx in [8, 10^5], ny in [1, 10^5]); returned as an
    int or a tuple of two ints."""
    if np.ndim(cells) == 0:
        check("cells", cells, Range(8, 10**7, integer=True))
        return int(cells)
    if 2 not in scene.dims:
        raise ParameterError(f"cells = {tuple(cells)!r} (a 2D grid) is not allowed for scene {scene.name!r}: "
                             "its physics is 1D only; allowed: a whole number of cells in [8, 10000000] "
                             f"(2D scenes: {', '.join(s.name for s in SCENES.values() if 2 in s.dims)})")
    return domains.grid_shape(tuple(cells))


def check_mesh(scene, mesh):
    """A mesh file for ``scene`` (``--mesh FILE``): allowed only for the scenes that take one."""
    if mesh is None:
        return None
    if not scene.mesh_files:
        raise ParameterError(f"mesh = {mesh!r} is not allowed for scene {scene.name!r}: its boundaries are "
                             "sides of a grid; scenes that run on a mesh file: "
                             + ", ".join(s.name for s in SCENES.values() if s.mesh_files))
    if not os.path.isfile(str(mesh)):
        raise ParameterError(f"mesh = {mesh!r} is not a file; allowed: a 2D mesh file meshio reads (Gmsh .msh, ...)")
    return str(mesh)


def check_parameters_used(scene, param_changes, options):
    """Refuse a parameter set for ``scene`` that its results do not depend on (D in a scene
    without a solid): it would be recorded in result.json while changing nothing."""
    used = set(scene.parameters_used(options))
    unused = []
    for name in param_changes:
        group = ("Gamma1", "Gamma2", "Gamma3") if name == "Gamma" else (name,)
        if not used.intersection(group):
            unused.append(name)
    if not unused:
        return
    why = ""
    if scene.name == "liquid-solid" and "L_d" in unused:
        why = (f"; L_d = L_d_over_Gamma2 * Gamma2 here (L_d_over_Gamma2 = {options['L_d_over_Gamma2']:g}): "
               "set L_d_over_Gamma2=None to set L_d itself")
    raise ParameterError(
        f"{', '.join(unused)} {'is' if len(unused) == 1 else 'are'} not used by scene {scene.name!r} "
        f"with these options (its results do not depend on {'it' if len(unused) == 1 else 'them'}){why}; "
        f"its parameters: {', '.join(sorted(used, key=list(Parameters.__dataclass_fields__).index))}")


def setup(scene_name, preset_name=None, set_values=None, cells=None, t_end=None, times=None):
    """Validate everything a run needs, before any work: returns (scene, params,
    options, cells, t_end, times).  ``set_values`` mixes parameters and options."""
    scene = get(scene_name)
    params, preset_options = preset(preset_name or scene.preset)
    # a preset's scene options apply to the scenes that have them
    options = {k: v for k, v in preset_options.items() if k in scene.options}
    set_values = dict(set_values or {})
    param_names = set(Parameters.__dataclass_fields__) | {"Gamma"}
    param_changes = {k: v for k, v in set_values.items() if k in param_names}
    option_changes = {k: v for k, v in set_values.items() if k not in param_names}
    unknown = sorted(set(option_changes) - set(scene.options))
    if unknown:
        raise ParameterError(unknown_names_message(scene, unknown))
    params = params.replace(**param_changes)
    options = scene.resolve_options({**options, **option_changes})
    check_parameters_used(scene, param_changes, options)
    cells = check_cells(scene, scene.cells if cells is None else cells)
    if t_end is None and times is not None and scene.t_end_from_options is None:
        t_end = max(float(t) for t in times)  # --times alone: end at the last requested time
    if t_end is None:
        t_end = scene.t_end if scene.t_end_from_options is None else scene.t_end_from_options(options)
    check("t_end", t_end, Range(0.0, math.inf, open_lo=True))
    if times is None and scene.times_from_options is not None:
        times = scene.times_from_options(options, t_end)
    if times is None:
        times = tuple(t for t in scene.times if t <= t_end) + ((t_end,) if t_end not in scene.times else ())
    times = tuple(sorted(float(t) for t in times))
    for t in times:
        check("times", t, Range(0.0, t_end))
    scene.stepper_options(options)  # validates step options now
    if scene.params_from_options is not None:
        params = scene.params_from_options(params, options)
    if scene.check is not None:
        scene.check(params, options)
    return scene, params, options, cells, float(t_end), times

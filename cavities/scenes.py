"""Scenes: what a run models (phases, domain, initial state, boundaries, outputs).

A scene names its model, its domain, its options (with defaults and allowed
ranges, settable with ``--set`` like the parameters), its default resolution,
end time, output times and step control.  :func:`run` turns a scene plus
parameters into a :class:`~cavities.results.Result`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Dict, Optional, Tuple

import numpy as np

from . import domains, models
from .parameters import OPEN_UNIT, ParameterError, Parameters, Range, check, preset
from .stepper import StepperOptions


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
    domain: Callable[[int, Dict[str, Any]], domains.Domain]
    options: Dict[str, Option]
    cells: int
    t_end: float
    times: Tuple[float, ...]
    stepper: StepperOptions
    build: Callable[["Scene", domains.Domain, Parameters, Dict[str, Any]], models.Model]
    steady: bool = False  # stop at steady state (and record it) before t_end
    steady_rate: float = 1e-5

    def resolve_options(self, given: Dict[str, Any]) -> Dict[str, Any]:
        unknown = set(given) - set(self.options)
        if unknown:
            raise ParameterError(f"unknown option(s) {sorted(unknown)} for scene {self.name!r}; "
                                 f"known: {', '.join(self.options)}")
        out = {k: o.default for k, o in self.options.items()}
        out.update(given)
        for k, o in self.options.items():
            o.validate(k, out[k])
        return out

    def stepper_options(self, opts):
        """The scene's step control with any ``tol``/``dt_max``/... options applied."""
        over = {k: opts[k] for k in ("tol", "dt_max", "dt0", "max_change", "time_rtol")
                if opts.get(k) is not None}
        return self.stepper.replace(**over)


_STEP_OPTIONS = {
    "tol": Option(None, Range(1e-15, 1e-1), "sweep tolerance (max-norm of the Newton update)"),
    "dt_max": Option(None, Range(0.0, math.inf, open_lo=True), "largest time step"),
    "max_change": Option(None, Range(1e-6, 1.0), "largest change of a field per step"),
    "time_rtol": Option(None, Range(1e-6, 10.0),
                        "local time error allowed, relative to the change per step (formation: 0.1)"),
}


# -- gas-liquid (2.46)-(2.47) ---------------------------------------------------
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
    return models.LiquidSolidModel(domain, _liquid_solid_params(p, o), o, np.full(domain.ncells, p.phi0))


# -- rigid imbibition (2.54)-(2.56) ----------------------------------------------
def rigid_groups(p, o):
    """chi' = phi[chi_gl + chi_gs(1 - phi)] and Gamma' = phi Gamma (§2.2.3), unless given."""
    chi = o["chi_prime"] if o["chi_prime"] is not None else p.phi0 * (p.chi_gl + p.chi_gs * (1 - p.phi0))
    gam = o["Gamma_prime"] if o["Gamma_prime"] is not None else p.phi0 * p.Gamma
    return chi, gam


def _build_rigid(scene, domain, p, o):
    chi, gam = rigid_groups(p, o)
    if gam <= 0:
        raise ParameterError(f"Gamma_prime = {gam!r} is outside the allowed range (0, inf)")
    return models.RigidModel(domain, p, dict(o, chi_prime=chi, Gamma_prime=gam),
                             np.full(domain.ncells, 1.0 - o["S_l0"]))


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


SCENES: Dict[str, Scene] = {}


def _register(scene):
    SCENES[scene.name] = scene
    return scene


_register(Scene(
    name="gas-liquid",
    description="gas-liquid spinodal decomposition and coarsening, periodic (Fig 2.4)",
    equations="(2.46)-(2.47)",
    preset="fig2_4",
    domain=lambda n, o: domains.Periodic1D(n),
    options={"phi_g0": Option(0.55, OPEN_UNIT, "mean initial gas fraction"),
             "amplitude": Option(0.01, Range(0.0, 0.5), "half-width of the uniform initial noise"),
             "seed": Option(0, Range(0, 2**32 - 1, integer=True), "noise seed"),
             **_STEP_OPTIONS},
    cells=500, t_end=0.1,
    times=(0.0, 1e-5, 2e-5, 4e-5, 1e-4, 1e-3, 1e-2, 0.1),
    stepper=StepperOptions(dt0=1e-8, dt_max=1e-3, max_change=0.5),
    build=_build_gas_liquid,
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
    build=_build_liquid_solid, steady=True, steady_rate=1e-5,
))

_register(Scene(
    name="rigid-imbibition",
    description="liquid injection into a rigid gas-saturated medium (Fig 2.6)",
    equations="(2.54)-(2.56)",
    preset="fig2_6",
    domain=lambda n, o: domains.Bounded1D(n),
    options={"chi_prime": Option(None, Range(), "chi' (default phi[chi_gl + chi_gs(1-phi)])"),
             "Gamma_prime": Option(None, Range(0.0, math.inf, open_lo=True),
                                   "Gamma' (default phi Gamma)"),
             "S_l0": Option(1e-4, OPEN_UNIT, "initial liquid saturation"),
             **_STEP_OPTIONS},
    cells=500, t_end=0.95, times=(0.0, 0.05, 0.15, 0.35, 0.55, 0.75, 0.95),
    stepper=StepperOptions(dt0=1e-6, dt_max=0.01, max_change=0.5),
    build=_build_rigid,
))


_register(Scene(
    name="formation",
    description="spontaneous cavity formation from gas spread through the pores, periodic (Fig 3.1)",
    equations="(2.36)-(2.45), (3.1)-(3.2)",
    preset="fig3_1",
    domain=lambda n, o: domains.Periodic1D(n),
    options={"amplitude": Option(5e-14, Range(0.0, 0.5, open_lo=True),
                                "max |nu| of the initial noise (3.1); 5e-14 puts the separation at t ~ 0.006 (Fig 3.1)"),
             "modes": Option(100, Range(1, 10**5, integer=True), "number of sinusoids in the noise"),
             "seed": Option(0, Range(0, 2**32 - 1, integer=True), "noise seed"),
             **_STEP_OPTIONS},
    cells=500, t_end=1.0, times=(0.0, 0.004, 0.006, 0.008, 1.0),
    stepper=StepperOptions(dt0=1e-7, dt_max=0.05, max_change=0.3, time_rtol=0.1, tol=1e-5,
                           max_sweeps=10, hard_sweeps=7, damping=True),
    build=_build_formation,
))


def get(name) -> Scene:
    if name not in SCENES:
        raise ParameterError(f"unknown scene {name!r}; known scenes: {', '.join(SCENES)}")
    return SCENES[name]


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
    params = params.replace(**param_changes)
    options = scene.resolve_options({**options, **option_changes})
    cells = scene.cells if cells is None else cells
    check("cells", cells, Range(8, 10**7, integer=True))
    t_end = scene.t_end if t_end is None else t_end
    check("t_end", t_end, Range(0.0, math.inf, open_lo=True))
    if times is None:
        times = tuple(t for t in scene.times if t <= t_end) + ((t_end,) if t_end not in scene.times else ())
    times = tuple(sorted(float(t) for t in times))
    for t in times:
        check("times", t, Range(0.0, t_end))
    scene.stepper_options(options)  # validates step options now
    return scene, params, options, int(cells), float(t_end), times

"""The rigid-medium scenes: imbibition as printed (2.54)-(2.56) (Fig 2.6), and two-phase Darcy
flow with the pressure solved, in a strip (rigid-flow) or injected at the centre of a square
or disk (injection, §6.1.1), in a medium whose chi' may be a random field."""
from __future__ import annotations

import math

import numpy as np

from .. import domains, models, physics
from ..parameters import OPEN_UNIT, Choice, ParameterError, Range
from ..random_fields import random_field
from ..stepper import StepperOptions
from ..trackers import Breakthrough
from .base import STEP_OPTIONS, Option, Scene


# -- rigid imbibition (2.54)-(2.56) ----------------------------------------------
def rigid_groups(params, options):
    """chi' = phi[chi_gl + chi_gsl(1 - phi)] and Gamma' = phi Gamma/2, unless given: the values
    (2.55)-(2.56) take from (2.39)-(2.40) at fixed phi (the printed chi_gs and phi Gamma are
    typos, docs/thesis-errata.md 4b; Fig 2.6 gives both directly)."""
    chi = (options["chi_prime"] if options["chi_prime"] is not None
           else params.phi0 * (params.chi_gl + params.chi_gsl * (1 - params.phi0)))
    gam = options["Gamma_prime"] if options["Gamma_prime"] is not None else 0.5 * params.phi0 * params.Gamma
    return chi, gam


def _build_rigid(scene, domain, params, options):
    chi, gam = rigid_groups(params, options)
    if gam <= 0:
        raise ParameterError(f"Gamma_prime = {gam!r} is outside the allowed range (0, inf)")
    return models.RigidModel(domain, params, dict(options, chi_prime=chi, Gamma_prime=gam),
                             np.full(domain.ncells, 1.0 - options["S_l0"]))


# -- rigid flow with the pressure solved: rigid-flow, injection (docs/model-2d.md) ----------

def medium_chi_prime(domain, options):
    """chi'(x) of a rigid scene: ``chi_prime`` plus ``chi_spread`` times a random field of
    correlation length ``chi_correlation`` (seed ``seed``); chi' > 2 everywhere (else the
    medium's two fluids would mix there and no front exists), checked here, before the run."""
    chi = np.full(domain.ncells, float(options["chi_prime"]))
    if options["chi_spread"]:
        chi = chi + options["chi_spread"] * random_field(domain.centres, options["chi_correlation"], options["seed"])
    if chi.min() <= 2.0:
        raise ParameterError(
            f"chi_spread = {options['chi_spread']!r} is outside the allowed range for "
            f"chi_prime = {options['chi_prime']:g}: "
            f"chi' reaches {chi.min():.3g}; it must stay above 2 in every cell (lower chi_spread, or raise chi_prime)")
    return chi


def _check_rigid_medium(params, options):
    if not options["chi_prime"] > 2.0:
        raise ParameterError(f"chi_prime = {options['chi_prime']!r} is outside the allowed range (2, inf): "
                             "below 2 the two fluids mix and no displacement front exists")


def _initial_saturation(options, chi, inject_gas=True):
    """The resident fluid at its binodal (mu = 0 in every cell, whatever chi'), unless S_init is given."""
    if options["S_init"] is not None:
        return np.full(len(chi), float(options["S_init"]))
    low = physics.symmetric_binodal_low(chi)
    return low if inject_gas else 1.0 - low


def _build_rigid_flow(scene, domain, params, options):
    chi = medium_chi_prime(domain, options)
    gas = options["inject"] == "gas"
    inflow = -domain.boundary_weights("left") * params.Q0 / params.phi0  # per unit porosity
    return models.DarcyTwoPhaseModel(domain, params, options, _initial_saturation(options, chi, gas), chi,
                                     outlet=domain.side_faces("right"),
                                     sources={"gas": inflow if gas else 0.0, "total": inflow})


def _injection_domain(cells, options):
    if options["geometry"] == "square":
        return domains.bounded(cells, options["length"])
    if np.ndim(cells) == 0:
        raise ParameterError(f"cells = {cells!r} is not allowed with geometry = 'disk'; allowed: NXxNY "
                             "(the disk's cell size is length/NX)")
    return domains.gmsh_disk(options["length"] / 2.0, options["length"] / cells[0])


def inlet_cells(domain, radius):
    """The cells of the injection inlet: centres within ``radius`` of the domain's centre (at
    least the cells nearest to it)."""
    c = np.atleast_2d(np.asarray(domain.centres, float).T).T
    middle = 0.5 * (c.min(axis=0) + c.max(axis=0))
    r = np.sqrt(np.sum((c - middle) ** 2, axis=1))
    return r <= max(radius, r.min() * (1 + 1e-9))


def _build_injection(scene, domain, params, options):
    chi = medium_chi_prime(domain, options)
    inlet = inlet_cells(domain, options["inlet_radius"])
    V = np.asarray(domain.mesh.cellVolumes)
    source = np.where(inlet, options["rate"] / (params.phi0 * np.sum(V[inlet])), 0.0)
    return models.DarcyTwoPhaseModel(domain, params, options, _initial_saturation(options, chi), chi,
                                     outlet=np.asarray(domain.mesh.exteriorFaces),
                                     sources={"gas": source, "total": source})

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

RIGID_IMBIBITION = Scene(
    name="rigid-imbibition",
    description="liquid injection into a rigid gas-saturated medium (Fig 2.6)",
    equations="(2.54)-(2.56)",
    preset="fig2_6",
    domain=lambda n, options: domains.Bounded1D(n),
    options={"chi_prime": Option(None, Range(), "chi' (default phi[chi_gl + chi_gsl(1-phi)], errata 4b)"),
             "Gamma_prime": Option(None, Range(0.0, math.inf, open_lo=True),
                                   "Gamma' (default phi Gamma/2, errata 4b)"),
             "S_l0": Option(1e-4, OPEN_UNIT, "initial liquid saturation"),
             **STEP_OPTIONS},
    cells=500, t_end=0.95, times=(0.0, 0.05, 0.15, 0.35, 0.55, 0.75, 0.95),
    stepper=StepperOptions(dt0=1e-6, dt_max=0.01, max_change=0.5),
    build=_build_rigid, interfaces=lambda params, options: {"Gamma_prime": rigid_groups(params, options)[1]},
    uses=lambda options, params: (("phi0", "Q0", "Mr") + (("chi_gl", "chi_gsl") if options["chi_prime"] is None else ())
                    + (("Gamma1", "Gamma2", "Gamma3") if options["Gamma_prime"] is None else ())),
)


RIGID_FLOW = Scene(
    name="rigid-flow",
    description="drainage or imbibition of a rigid medium with the pressure solved, inflow at x = 0, "
                "outlet at x = L (1D, or a 2D strip)",
    equations="(2.54) with (A.26)-(A.27): Darcy flow, elliptic pressure (docs/model-2d.md)",
    preset="fig2_6",
    domain=lambda n, options: domains.bounded(n),
    options={**_MEDIUM_OPTIONS,
             "inject": Option("liquid", Choice(("liquid", "gas")),
                              "the fluid entering at x = 0 at the rate Q0 (liquid: imbibition, gas: drainage)"),
             "stop": Option("t_end", Choice(("breakthrough", "t_end")),
                            "end the run when the injected fluid's gas reaches the outlet, or at t_end"),
             **STEP_OPTIONS},
    cells=500, t_end=0.95, times=(0.0, 0.05, 0.15, 0.35, 0.55, 0.75, 0.95),
    stepper=StepperOptions(dt0=1e-6, dt_max=0.01, max_change=0.5),
    build=_build_rigid_flow, check=_check_rigid_medium, stop=_rigid_flow_stop,
    interfaces=lambda params, options: {"Gamma_prime": options["Gamma_prime"]}, dims=(1, 2),
    uses=lambda options, params: ("phi0", "Q0", "Mr"),
)


INJECTION = Scene(
    name="injection",
    description="non-wetting fluid injected at a constant rate at the centre of a rigid medium "
                "saturated with the wetting one, outlet at p = 0 on the boundary (§6.1.1)",
    equations="(2.54) with (A.26)-(A.27): Darcy flow, elliptic pressure (docs/model-2d.md)",
    preset="injection",
    domain=lambda n, options: _injection_domain(n, options),
    options={**_MEDIUM_OPTIONS,
             "geometry": Option("square", Choice(("square", "disk")),
                                "square: the NX x NY grid of --cells; disk: a Gmsh triangle mesh of diameter "
                                "length, cell size length/NX"),
             "rate": Option(1.0, Range(0.0, math.inf, open_lo=True),
                            "injected gas volume per unit time (per unit depth in 2D)"),
             "inlet_radius": Option(0.02, Range(0.0, math.inf), "radius of the inlet (cells within it)"),
             "length": Option(1.0, Range(0.0, 100.0, open_lo=True), "side of the square (length in 1D)"),
             **STEP_OPTIONS},
    cells=(128, 128), t_end=1.0, times=(0.0, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.75, 1.0),
    # tol 1e-5 and up to 8 sweeps before a step shrinks: 40 % fewer sweeps than 1e-6 / 6 on a
    # 64^2 run to t = 0.1, front radius the same to 1e-4 (docs/performance.md, "Injection")
    stepper=StepperOptions(dt0=1e-6, dt_max=0.01, max_change=0.5, damping=True, tol=1e-5,
                           easy_sweeps=5, hard_sweeps=8, max_sweeps=12),
    build=_build_injection, check=_check_rigid_medium, stop=_rigid_flow_stop,
    interfaces=lambda params, options: {"Gamma_prime": options["Gamma_prime"]}, dims=(1, 2), mesh_files=True,
    uses=lambda options, params: ("phi0", "Mr"),  # the rate is the option rate, not Q0
)

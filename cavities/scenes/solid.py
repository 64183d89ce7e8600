"""The scenes with a solid: through-flow compression (2.38), (2.48)-(2.49) (Fig 2.5), spontaneous
cavity formation (2.36)-(2.45), (3.1)-(3.2) (Chapter 3) and deformation-driven collapse on the
piston-mapped domain (4.1)-(4.10) (Chapter 4)."""
from __future__ import annotations

import math

import numpy as np

from .. import domains, models
from ..parameters import FIG4_2_DELTAS, POSITIVE, Choice, ParameterError, Range
from ..stepper import StepperOptions
from ..trackers import CavitiesFormed, SeparatedSteadyState
from .base import GRADIENT_FLOW, GRADIENT_FLOW_16_SWEEPS, GRADIENT_FLOW_BDF2, STEP_OPTIONS, Option, Scene


# -- liquid-solid through-flow (2.38), (2.48)-(2.49) ----------------------------
def _damage_length(params, options):
    """L_d = L_d_over_Gamma2 * Gamma2 unless that option is None (the 2D solid's scenes)."""
    if options["L_d_over_Gamma2"] is not None:
        params = params.replace(L_d=options["L_d_over_Gamma2"] * params.Gamma2)
    return params


def _solid_2d_options(only=""):
    """The 2D solid's numerical options (``only``: a prefix saying where they apply)."""
    return {"stabilisation": Option(models.LiquidSolid2DModel.STABILISATION, Range(0.0, math.inf),
                                    f"{only}friction eta on the face velocities that the vertices cannot see; a "
                                    "grid-scale mode of a damaged skeleton grows at about 1.1/eta (docs/model-2d.md, "
                                    "'The damaged annulus's unstable modes')"),
            "factorisation": Option(models.LiquidSolid2DModel.FACTORISATION, Choice(("every-sweep", "reuse")),
                                    f"{only}the Newton matrix's LU: new every sweep, or reused over sweeps and steps "
                                    "while the updates contract fourfold a sweep (a chord iteration; the same converged "
                                    "states; docs/performance.md, 'Reusing the solid's factors')"),
            "split_band": Option(0.0, Range(0.0, 0.1),
                                 f"{only}half-width of the C2 blend of the tension/compression split in the squared "
                                 "stretches (0: the sharp split; docs/model-2d.md, 'Newton at the split's switch')")}


def _liquid_solid_params(params, options):
    params = _damage_length(params, options)
    if params.Q0 == 0:
        raise ParameterError("Q0 = 0 is outside the allowed range (0, inf) for scene 'liquid-solid'")
    return params


def _liquid_solid_domain(cells, options):
    """[0, 1] (refined on request) for N cells; the strip [0, 1] x [0, ny/nx], periodic in y, for
    NXxNY (its y-invariant states are the 1D ones)."""
    if np.ndim(cells) == 0:
        return domains.Bounded1D(
            cells, refine=None if options["refine_dx"] is None else (options["refine_x"], options["refine_dx"]))
    if options["refine_dx"] is not None:
        raise ParameterError(f"refine_dx = {options['refine_dx']!r} is not allowed on a 2D grid; allowed: None "
                             "(a uniform strip)")
    return domains.Strip2D(cells)


def _build_liquid_solid(scene, domain, params, options):
    if domain.mesh.dim == 2:
        return models.LiquidSolid2DModel(domain, params, options, np.full(domain.ncells, params.phi0))
    return models.LiquidSolidModel(domain, params, options, np.full(domain.ncells, params.phi0))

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


def _build_formation(scene, domain, params, options):
    if params.Q0 != 0:
        raise ParameterError(f"Q0 = {params.Q0!r} is outside the allowed range [0, 0] for scene 'formation' "
                             "(a through-flow on a periodic domain is a bulk translation, §3.1)")
    phi_g0, phi0p = params.S0 * params.phi0, params.phi0 - abs(params.phi_star)
    if not 0 < phi_g0 - options["amplitude"] < phi_g0 + options["amplitude"] < phi0p:
        raise ParameterError(
            f"amplitude = {options['amplitude']!r} is outside the allowed range: S0 phi0 +- amplitude must lie "
            f"in (0, phi0 - phi_star) = (0, {phi0p:g})")
    phi_g = phi_g0 + formation_noise(domain.x, domain.length, options["amplitude"], options["modes"], options["seed"])
    return models.ThreePhaseModel(domain, params, options, phi_g, np.full(domain.ncells, phi0p))

def _formation_stop(domain, params, options):
    if options["stop"] == "formed":
        return CavitiesFormed(domain, params)
    if options["stop"] == "steady":
        return SeparatedSteadyState(options["steady_rate"])
    return None


#: the parameters of the full model (2.36)-(2.45) that both three-phase scenes use (Q0 must be 0)
_THREE_PHASE = ("phi0", "Mr", "D", "varsigma", "chi_gs", "chi_gl", "chi_gsl", "Gamma1", "Gamma2", "Gamma3",
                "kappa_c", "L_d", "Theta")


def _three_phase_interfaces(params):
    return {k: v for k, v in (("Gamma1", params.Gamma1), ("Gamma2", params.Gamma2), ("Gamma3", params.Gamma3)) if v > 0}

# -- deformation-driven cavity collapse: piston-mapped domain (4.1)-(4.10) ---------


def collapse_schedule(options):
    """The piston schedule of the collapse options: advance at ``piston_speed`` to
    ``delta_star``, hold for ``hold``, then retract to ``retract_to`` (if set)."""
    return domains.PistonSchedule.advance_hold_retract(options["piston_speed"], options["delta_star"],
                                                       options["hold"], options["retract_to"])


def _collapse_t_end(options):
    return collapse_schedule(options).t_end


def _collapse_times(options, t_end):
    """``snapshots`` equally spaced times on [0, t_end], the schedule's knots and the times
    at which the advancing piston passes the Fig 4.2 positions."""
    sched = collapse_schedule(options)
    extra = list(sched.knot_times) + [d / options["piston_speed"] for d in FIG4_2_DELTAS if d <= options["delta_star"]]
    times = np.linspace(0.0, t_end, int(options["snapshots"])).tolist() + [t for t in extra if t <= t_end]
    return tuple(sorted({min(float(f"{t:.12g}"), t_end) for t in times}))


def collapse_initial_state(x, params, options):
    """(4.10) smoothed: a cavity on [1 - Delta_g0, 1] (phi_g = phi = 1) beside a relaxed
    liquid-saturated packing (phi_g = 0, phi = phi0), joined by H = (1 + tanh((x - x_c)/w))/2
    with x_c = 1 - Delta_g0 and w = ``width`` (default sqrt(Gamma)); the absent phases keep
    a fraction ``floor`` (the logarithms of (2.40) need every fraction in (0, 1)).  d = phi."""
    w = options["width"] if options["width"] is not None else math.sqrt(params.Gamma)
    eps = options["floor"]
    H = 0.5 * (1.0 + np.tanh((np.asarray(x) - (1.0 - options["Delta_g0"])) / w))
    phi_g = eps + (1.0 - 3.0 * eps) * H      # packing: eps gas; cavity: 1 - 2 eps gas
    phi = params.phi0 + (1.0 - eps - params.phi0) * H  # cavity: eps liquid, eps solid
    return phi_g, phi, phi.copy()


def _check_collapse(params, options):
    if params.Q0 != 0:
        raise ParameterError(f"Q0 = {params.Q0!r} is outside the allowed range [0, 0] for scene 'collapse' "
                             "(the impermeable right wall fixes q = 0, §4.1.1)")
    if not options["floor"] < params.phi0 - options["floor"]:
        raise ParameterError(f"floor = {options['floor']!r} is outside the allowed range (0, phi0/2) = "
                             f"(0, {params.phi0 / 2:g})")
    # the piston cannot squeeze the solid into less than its own volume: x in [delta, 1]
    # must hold the solid of the initial state, (1 - phi0)(1 - Delta_g0) + floor Delta_g0
    solid = (1.0 - params.phi0) * (1.0 - options["Delta_g0"]) + options["floor"] * options["Delta_g0"]
    if not options["delta_star"] < 1.0 - solid:
        raise ParameterError(
            f"delta_star = {options['delta_star']!r} is outside the allowed range [0, {1.0 - solid:.4g}) for "
            f"phi0 = {params.phi0:g}, Delta_g0 = {options['Delta_g0']:g}: the solid (volume {solid:.4g}) cannot be "
            "compressed into less than its own volume")


def _build_collapse(scene, domain, params, options):
    phi_g, phi, d = collapse_initial_state(domain.x, params, options)
    return models.ThreePhaseModel(domain, params, options, phi_g, phi, d_init=d)

LIQUID_SOLID = Scene(
    name="liquid-solid",
    description="through-flow compression of a saturated packing to steady state (Fig 2.5)",
    equations="(2.38), (2.48)-(2.49)",
    preset="fig2_5",
    domain=_liquid_solid_domain, dims=(1, 2),
    options={"refine_dx": Option(None, Range(0.0, 0.1, open_lo=True),
                                 "cell width on [0, refine_x] (default: uniform mesh)"),
             "refine_x": Option(0.3, Range(0.0, 1.0, open_lo=True, open_hi=True),
                                "extent of the refined region (the cavity and its interface)"),
             "L_d_over_Gamma2": Option(0.1, Range(0.0, math.inf),
                                       "if set, L_d = this * Gamma2 (Fig 2.5: 0.1); None keeps L_d"),
             "mixing": Option(0.0, Range(0.0, 1.0),
                              "weight of the mixing potential Pi_l in (2.49): 1 as printed, 0 for "
                              "the sharp-interface comparison (docs/thesis-errata.md)"),
             **_solid_2d_options("2D strip only: "),
             **STEP_OPTIONS},
    cells=500, t_end=20.0, times=(0.0, 0.1, 0.5, 2.0, 20.0),
    stepper=StepperOptions(dt0=1e-5, dt_max=1.0, max_change=0.5),
    build=_build_liquid_solid, steady=True, steady_rate=1e-5, params_from_options=_liquid_solid_params,
    discretisation=GRADIENT_FLOW, interfaces=lambda params, options: {"Gamma2": params.Gamma2},
    # no gas: the chi's multiply phi_g; L_d follows Gamma2 unless L_d_over_Gamma2 is None
    uses=lambda options, params: ("phi0", "D", "varsigma", "Gamma2", "kappa_c", "Theta", "Q0")
                   + (("L_d",) if options["L_d_over_Gamma2"] is None else ()),
)


# -- liquid injected into a soft annulus (issue 25): the 2D solid on a mapped grid -------
def _check_soft_injection(params, options):
    if not options["inner_radius"] < options["outer_radius"]:
        raise ParameterError(f"inner_radius = {options['inner_radius']!r} is outside the allowed range "
                             f"(0, outer_radius = {options['outer_radius']!r})")


def _build_soft_injection(scene, domain, params, options):
    return models.LiquidSolid2DModel(domain, params, options, np.full(domain.ncells, params.phi0))


SOFT_INJECTION = Scene(
    name="soft-injection",
    description="liquid injected through the inner wall of a soft annulus to steady state (2D solid)",
    equations="(A.26b-c), (A.27), (A.28), (A.31), (A.33)",
    preset="soft_injection",
    domain=lambda cells, options: domains.Annulus2D(cells, options["inner_radius"], options["outer_radius"]),
    dims=(2,), shape=domains.annulus_shape,
    options={"rate": Option(0.2, Range(0.0, math.inf, open_lo=True),
                            "injected volume per unit time and unit depth, q (the largest with a steady state: "
                            "analysis.radial.largest_rate)"),
             "inner_radius": Option(0.2, Range(0.0, math.inf, open_lo=True), "radius of the inner wall a"),
             "outer_radius": Option(1.0, Range(0.0, math.inf, open_lo=True),
                                    "radius of the outer wall b (it holds the packing and drains the liquid)"),
             "inner_wall": Option("no-slip", Choice(("no-slip", "slip")),
                                  "the inner wall holds the packing's tangential motion (no-slip) or lets it "
                                  "slide (slip); no solid crosses it either way"),
             "L_d_over_Gamma2": Option(0.1, Range(0.0, math.inf),
                                       "if set, L_d = this * Gamma2; None keeps L_d"),
             "mixing": Option(0.0, Range(0.0, 1.0),
                              "weight of the mixing potential Pi_l in (2.49) (0: the sharp comparison)"),
             **_solid_2d_options(),
             **STEP_OPTIONS},
    cells=(16, 64), t_end=20.0, times=(0.0, 0.1, 0.5, 2.0, 20.0),
    stepper=StepperOptions(dt0=1e-4, dt_max=1.0, max_change=0.5),
    build=_build_soft_injection, steady=True, steady_rate=1e-5, params_from_options=_damage_length,
    check=_check_soft_injection, discretisation=GRADIENT_FLOW,
    interfaces=lambda params, options: {"Gamma2": params.Gamma2} if params.Theta < 1.0 else {},
    # Theta = 1 (the preset): no damage, so neither its cohesion nor its length enters
    uses=lambda options, params: ("phi0", "D", "varsigma", "Gamma2", "Theta")
                   + ((("kappa_c",) + (("L_d",) if options["L_d_over_Gamma2"] is None else ())) if params.Theta < 1 else ()),
)


FORMATION = Scene(
    name="formation",
    description="spontaneous cavity formation from gas spread through the pores, periodic (Fig 3.1)",
    equations="(2.36)-(2.45), (3.1)-(3.2)",
    preset="fig3_1",
    domain=lambda n, options: domains.Periodic1D(n, options["length"]),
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
             **STEP_OPTIONS},
    cells=500, t_end=1.0, times=(0.0, 0.004, 0.006, 0.008, 1.0), stop=_formation_stop,
    stepper=StepperOptions(dt0=1e-7, dt_max=0.05, max_change=0.3, time_rtol=0.006, time_order=2, tol=1e-5,
                           max_sweeps=10, hard_sweeps=7, damping=True),
    build=_build_formation, discretisation=GRADIENT_FLOW_BDF2,
    interfaces=lambda params, options: _three_phase_interfaces(params),
    uses=lambda options, params: _THREE_PHASE + ("S0", "phi_star"),
)


COLLAPSE = Scene(
    name="collapse",
    description="deformation-driven collapse of a cavity by a fluid-permeable piston (Figs 4.2-4.4)",
    equations="(2.36)-(2.45) mapped: (4.1)-(4.10)",
    preset="fig4_2",
    domain=lambda n, options: domains.PistonMapped1D(n, collapse_schedule(options)),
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
             **STEP_OPTIONS},
    cells=500, t_end=3000.0, times=(0.0,),
    t_end_from_options=_collapse_t_end, times_from_options=_collapse_times,
    # max_sweeps 16: where the solid recompacts, a cell's damage switches branch (d 0.998 -> 0.02)
    # and Newton needs 9-16 sweeps at any dt; with 10, every run cut 15-320 steps for it and two
    # Fig 4.7 runs failed (docs/collapse.md); Fig 4.2: 327 -> 276 steps, numbers to 1e-6
    stepper=StepperOptions(dt0=1e-4, dt_max=1e6, max_change=0.3, tol=1e-5,
                           max_sweeps=16, hard_sweeps=7, damping=True),
    build=_build_collapse, discretisation=GRADIENT_FLOW_16_SWEEPS,
    interfaces=lambda params, options: _three_phase_interfaces(params),
    uses=lambda options, params: _THREE_PHASE,
)

"""The gas-liquid scene (2.46)-(2.47): spinodal decomposition and coarsening without solid
(Fig 2.4; in 2D fig2d_spinodal)."""
from __future__ import annotations

import numpy as np

from .. import domains, models
from ..parameters import OPEN_UNIT, ParameterError, Range
from ..stepper import StepperOptions
from .base import GRADIENT_FLOW, STEP_OPTIONS, Option, Scene


def _check_gas_liquid(params, options):
    if not 0.0 < options["phi_g0"] - options["amplitude"] < options["phi_g0"] + options["amplitude"] < 1.0:
        phi_g0 = options["phi_g0"]
        raise ParameterError(f"amplitude = {options['amplitude']!r} is outside the allowed range [0, "
                             f"{min(phi_g0, 1 - phi_g0):g}) for phi_g0 = {phi_g0:g}: the initial "
                             "gas fraction phi_g0 +- amplitude must lie in (0, 1)")


def _build_gas_liquid(scene, domain, params, options):
    rng = np.random.default_rng(int(options["seed"]))
    noise = options["amplitude"] * (2.0 * rng.random(domain.ncells) - 1.0)
    return models.GasLiquidModel(domain, params, options, options["phi_g0"] + noise)

GAS_LIQUID = Scene(
    name="gas-liquid",
    description="gas-liquid spinodal decomposition and coarsening, periodic (Fig 2.4)",
    equations="(2.46)-(2.47)",
    preset="fig2_4",
    domain=lambda n, options: domains.periodic(n),
    options={"phi_g0": Option(0.55, OPEN_UNIT, "mean initial gas fraction"),
             "amplitude": Option(0.01, Range(0.0, 0.5), "half-width of the uniform initial noise"),
             "seed": Option(0, Range(0, 2**32 - 1, integer=True), "noise seed"),
             **STEP_OPTIONS},
    cells=500, t_end=0.1,
    times=(0.0, 1e-5, 2e-5, 4e-5, 1e-4, 1e-3, 1e-2, 0.1),
    stepper=StepperOptions(dt0=1e-8, dt_max=1e-3, max_change=0.5),
    build=_build_gas_liquid, check=_check_gas_liquid, discretisation=GRADIENT_FLOW,
    interfaces=lambda params, options: {"Gamma": params.Gamma},
    uses=lambda options, params: ("Mr", "chi_gl", "Gamma1", "Gamma2", "Gamma3"),
    dims=(1, 2), mesh_files=True,
)

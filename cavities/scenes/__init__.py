"""Scenes: what a run models (phases, domain, initial state, boundaries, outputs).

A scene names its model, its domain, its options (with defaults and allowed
ranges, settable with ``--set`` like the parameters), its default resolution,
end time, output times and step control.  :func:`run` turns a scene plus
parameters into a :class:`~cavities.results.Result`.
"""
from .base import (GRADIENT_FLOW, GRADIENT_FLOW_16_SWEEPS, GRADIENT_FLOW_BDF2, SCENES, STEP_OPTIONS, Option, Scene,
                   check_cells, check_mesh, check_parameters_used, get, register, setup, unknown_names_message)
from . import fluids, rigid, solid
from .fluids import GAS_LIQUID
from .rigid import INJECTION, RIGID_FLOW, RIGID_IMBIBITION, inlet_cells, medium_chi_prime, rigid_groups
from .solid import (COLLAPSE, FORMATION, LIQUID_SOLID, SOFT_INJECTION, collapse_initial_state, collapse_schedule,
                    formation_noise)
from ..random_fields import random_field
from ..parameters import preset

for _scene in (GAS_LIQUID, LIQUID_SOLID, SOFT_INJECTION, RIGID_IMBIBITION, RIGID_FLOW, INJECTION, FORMATION, COLLAPSE):
    register(_scene)

__all__ = ["COLLAPSE", "FORMATION", "GAS_LIQUID", "GRADIENT_FLOW", "GRADIENT_FLOW_16_SWEEPS", "GRADIENT_FLOW_BDF2",
           "INJECTION", "LIQUID_SOLID", "SOFT_INJECTION", "RIGID_FLOW", "RIGID_IMBIBITION", "SCENES", "STEP_OPTIONS", "Option", "Scene",
           "check_cells", "check_mesh", "check_parameters_used", "collapse_initial_state", "collapse_schedule",
           "fluids", "formation_noise", "get", "inlet_cells", "medium_chi_prime", "preset", "random_field",
           "register", "rigid", "rigid_groups", "setup", "solid", "unknown_names_message"]

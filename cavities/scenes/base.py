"""What every scene shares: :class:`Option`, :class:`Scene`, the step-control options, the
registry :data:`SCENES` and the validation of a run's settings before any work
(:func:`setup`, :func:`check_cells`, :func:`check_mesh`, :func:`check_parameters_used`)."""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any, Callable, Dict, Optional, Tuple

import numpy as np

from .. import domains, models
from ..parameters import ParameterError, Parameters, Range, check, preset
from ..stepper import StepperOptions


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
    #: ``shape(cells) -> (n1, n2)``: checks a 2D cell count (default :func:`cavities.domains.grid_shape`)
    shape: Optional[Callable] = None
    #: whether the scene runs on a mesh read from a file (``--mesh FILE``): its boundaries are
    #: all alike (closed, or all an outlet), so any 2D shape will do
    mesh_files: bool = False
    #: ``uses(options) -> names``: the parameters that change this scene's results with these
    #: options and parameters (the others drop out of its equations, e.g. D without a solid, the
    #: damage's cohesion with Theta = 1); ``--set`` refuses the rest
    #: (tests/test_scene_parameters.py checks each list against runs).  None: all of them
    uses: Optional[Callable[[Dict[str, Any], Parameters], Tuple[str, ...]]] = None

    def parameters_used(self, options, params=None) -> Tuple[str, ...]:
        """The parameters this scene's results depend on, with ``options`` and ``params``
        (default: the scene's preset's), in the order of :class:`~cavities.parameters.Parameters`."""
        names = tuple(Parameters.__dataclass_fields__)
        if self.uses is None:
            return names
        if params is None:
            params = preset(self.preset)[0]
        used = set(self.uses(options, params))
        return tuple(n for n in names if n in used)

    def stop_tracker(self, domain, params, options):
        if self.stop is not None:
            return self.stop(domain, params, options)
        if self.steady:
            from ..trackers import SteadyState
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


STEP_OPTIONS = {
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

SCENES: Dict[str, Scene] = {}

#: the potentials are the derivatives of the discrete energy (docs/numerics.md, 2026-12-18)
GRADIENT_FLOW = "gradient-flow-1"
#: the same, with BDF2 (time_order 2, time_rtol 0.006) as the formation scene's default
GRADIENT_FLOW_BDF2 = "gradient-flow-1+bdf2"
#: the collapse scene's, since its Newton sweeps may take 16 (not 10) before a step is cut: a
#: default that changes every run's step sequence changes the tag, so cached runs are remade
GRADIENT_FLOW_16_SWEEPS = "gradient-flow-1+16-sweeps"

def register(scene):
    """Add ``scene`` to :data:`SCENES` (in the order of ``cavities list``)."""
    SCENES[scene.name] = scene
    return scene


def get(name) -> Scene:
    if name not in SCENES:
        raise ParameterError(f"unknown scene {name!r}; known scenes: {', '.join(SCENES)}")
    return SCENES[name]


def check_cells(scene, cells):
    """The resolution of a run of ``scene``: a whole number N in [8, 10^7] (1D) or, where
    the scene runs in 2D, a pair (nx, ny) (nx in [8, 10^5], ny in [1, 10^5]); returned as an
    int or a tuple of two ints."""
    if np.ndim(cells) == 0 and 1 not in scene.dims:
        return (scene.shape or domains.grid_shape)(cells)
    if np.ndim(cells) == 0:
        check("cells", cells, Range(8, 10**7, integer=True))
        return int(cells)
    if 2 not in scene.dims:
        raise ParameterError(f"cells = {tuple(cells)!r} (a 2D grid) is not allowed for scene {scene.name!r}: "
                             "its physics is 1D only; allowed: a whole number of cells in [8, 10000000] "
                             f"(2D scenes: {', '.join(s.name for s in SCENES.values() if 2 in s.dims)})")
    return (scene.shape or domains.grid_shape)(tuple(cells))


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


def check_parameters_used(scene, param_changes, options, params=None):
    """Refuse a parameter set for ``scene`` that its results do not depend on (D in a scene
    without a solid): it would be recorded in result.json while changing nothing."""
    used = set(scene.parameters_used(options, params))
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
        f"with these options and parameters (its results do not depend on {'it' if len(unused) == 1 else 'them'}){why}; "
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
    check_parameters_used(scene, param_changes, options, params)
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

"""Run a scene: build its model, step it with trackers, and keep the results.

Everything is validated (:func:`cavities.scenes.setup`) before the mesh is
made.  Nothing computed is lost: every snapshot is written to ``out`` as it is
taken (status ``running``; after a ``kill -9`` the folder loads with every
snapshot so far); if the stepper gives up, or SIGINT or SIGTERM arrives, the
snapshots and the last accepted state are written with status ``failed`` or
``interrupted`` before the error is raised again.
"""
from __future__ import annotations

import os
import signal
import sys
import time

import numpy as np

from . import fipy_fast
from . import scenes as scenes_mod
from .interrupts import Interrupted, stop_on_signals
from .parameters import ParameterError
from .results import Result, check_precision
from .solvers import SOLVERS, default_solver
from .stepper import Stepper
from .trackers import Checkpoint, Energy, Progress, Snapshots, Tracker
from .errors import RunFailed
MIN_INTERFACE_CELLS = 2.0


def resolution_warnings(scene, params, options, domain):
    """Warnings for interfaces the mesh does not resolve: sqrt(Gamma) under
    MIN_INTERFACE_CELLS of the smallest cell (the results then depend on the grid)."""
    dx = float(np.min(np.asarray(domain.mesh.cellVolumes))) ** (1.0 / domain.dim)
    out = []
    coefficients = scene.interfaces(params, options) if scene.interfaces else {}
    for name, value in coefficients.items():
        if value and value > 0 and np.sqrt(value) < MIN_INTERFACE_CELLS * dx:
            out.append(f"the interface width sqrt({name}) = {np.sqrt(value):.3g} is {np.sqrt(value) / dx:.2g} "
                       f"cells (dx = {dx:.3g}); below {MIN_INTERFACE_CELLS:g} cells the results depend on "
                       f"the grid: raise cells to at least {int(np.ceil(MIN_INTERFACE_CELLS * domain.length / np.sqrt(value)))}")
    return out


def run(scene_name, preset=None, set_values=None, cells=None, t_end=None, times=None,
        out=None, fmt="npz", progress=True, checkpoint=None, resume=False, solver=None,
        precision="double", mesh=None, solver_rtol=None):
    """Run a scene and return its :class:`~cavities.results.Result` (saved to ``out`` if given,
    its fields at ``precision``, :data:`cavities.results.PRECISIONS`).

    ``checkpoint``: path of an ``.npz`` checkpoint written during the run;
    ``resume=True`` continues from it when it exists.  ``solver``: a name of
    :data:`cavities.solvers.SOLVERS` or a FiPy solver (default by the mesh's dimension).
    ``mesh``: a 2D mesh file (Gmsh .msh or any format meshio reads) instead of ``cells``, for the
    scenes that take one (``Scene.mesh_files``).  ``solver_rtol``: GMRES's relative tolerance
    of the "schur-amg" solver."""
    scene, params, options, cells, t_end, times = scenes_mod.setup(
        scene_name, preset, set_values, cells, t_end, times)
    mesh = scenes_mod.check_mesh(scene, mesh)
    check_precision(precision)
    if isinstance(solver, str) and solver not in SOLVERS:
        raise ParameterError(f"solver = {solver!r} is not allowed; allowed: {', '.join(SOLVERS)}")
    fipy_fast.from_environment()  # FiPy's faster builds, unless CAVITIES_FIPY=stock
    wall0 = time.perf_counter()
    if mesh is not None:
        from .domains import MeshFile2D
        domain = MeshFile2D(mesh)
        cells = int(domain.ncells)
    else:
        domain = scene.domain(cells, options)
    if solver is None or isinstance(solver, str):
        solver = default_solver(dim=domain.dim, name=solver, cells=domain.ncells, rtol=solver_rtol)
    warnings_ = resolution_warnings(scene, params, options, domain)
    for w in warnings_:
        print(f"{scene.name}: warning: {w}", file=sys.stderr, flush=True)
    model = scene.build(scene, domain, params, options)
    stepper = Stepper(model, scene.stepper_options(options), solver=solver)
    snaps = Snapshots(times)
    energy = Energy()
    trackers = [snaps, energy]
    stop = scene.stop_tracker(domain, model.params, options)
    if stop:
        trackers.append(stop)
    if progress:
        trackers.append(Progress(t_end, label=f"{scene.name}: ", energy=energy))
    if checkpoint:
        if resume and os.path.exists(checkpoint):
            if not Checkpoint.load(checkpoint, stepper, snapshots=snaps, energy=energy):
                # an older checkpoint without the snapshots so far: the result starts here
                snaps.times = [t for t in snaps.times if t > stepper.t]
        trackers.append(Checkpoint(checkpoint, snapshots=snaps, energy=energy))

    meta = {"scene": scene.name, "equations": scene.equations, "preset": preset or scene.preset,
            "parameters": model.params.as_dict(), "options": options, "cells": cells,
            "t_end": t_end, "times": list(times), "domain": domain.describe(),
            "discretisation": scene.discretisation, "warnings": warnings_,
            "solver": type(stepper.solver).__name__, "solver_rtol": getattr(stepper.solver, "rtol", None)}

    def result(status, message=""):
        """The run's Result so far (``status`` "running" while it is under way)."""
        m = dict(meta, status=status, message=message, t_reached=stepper.t,
                 steady_time=stop.reached if stop and stop.status == "steady" else None,
                 stop_time=stop.reached if stop else None,
                 stop_info=getattr(stop, "info", None),
                 wall_time=time.perf_counter() - wall0,
                 stats={"steps": stepper.stats.steps, "sweeps": stepper.stats.sweeps,
                        "rejected": stepper.stats.rejected, "damped": stepper.stats.damped,
                        "over_time_error": stepper.stats.over_time_error,
                        "first_order_steps": stepper.stats.first_order_steps,
                        "rejection_reasons": dict(stepper.stats.reasons)},
                 totals=list(snaps.totals),
                 solver_stats=dict(getattr(stepper.solver, "stats", None) or {}) or None)
        return Result(x=domain.centres, t=np.array(snaps.t),
                      fields={k: np.array(v) for k, v in snaps.fields.items()}, meta=m,
                      series=energy.series(), geometry=dict(domain.geometry(snaps.t), **model.static_fields()))

    if out:  # every snapshot reaches the disk as it is taken: a killed run keeps them
        trackers.append(_Autosave(snaps, lambda: result("running").save(out, fmt="npz", precision=precision,
                                                                        compress=False)))
    status, message, sig = "complete", "", None
    try:
        with stop_on_signals():
            stepper.run(t_end, trackers)
        if stop and stop.reached is not None:
            status = stop.status
            if not snaps.t or snaps.t[-1] < stepper.t:
                snaps.record(stepper)
    except RunFailed as err:
        status, message = "failed", str(err)
        snaps.record(stepper)  # the last accepted state
    except KeyboardInterrupt as err:  # Ctrl-C, SIGINT or SIGTERM: keep what was computed, then stop
        sig = getattr(err, "signal", signal.SIGINT)
        status, message = "interrupted", f"interrupted by {signal.Signals(sig).name} at t = {stepper.t:.6g}"
        snaps.record(stepper)
    final = result(status, message)
    if out:
        final.save(out, fmt=fmt, precision=precision)
    if status == "interrupted":
        raise Interrupted(message + (f"; results so far saved in {out}" if out else ""), sig)
    if status == "failed":
        where = f"; results up to t = {stepper.t:.6g} saved in {out}" if out else ""
        raise RunFailed(message + where, stepper.t)
    return final


class _Autosave(Tracker):
    """Write the result so far each time a snapshot is taken (``save()``; written whole, then
    renamed by :meth:`~cavities.results.Result.save`)."""

    def __init__(self, snaps, save):
        self.snaps, self.save, self.saved = snaps, save, 0

    def _check(self):
        if len(self.snaps.t) > self.saved:
            self.saved = len(self.snaps.t)
            self.save()

    def start(self, stepper):
        self._check()

    def after_step(self, stepper, info):
        self._check()
        return False

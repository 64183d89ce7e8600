"""Run a scene: build its model, step it with trackers, and keep the results.

Everything is validated (:func:`cavities.scenes.setup`) before the mesh is
made.  Nothing computed is lost: every snapshot is written to ``out`` as it is
taken (status ``running``; after a ``kill -9`` the folder loads with every
snapshot so far); if the stepper gives up, or SIGINT or SIGTERM arrives, the
snapshots and the last accepted state are written with status ``failed`` or
``interrupted`` before the error is raised again.
"""
from __future__ import annotations

import json
import os
import signal
import sys
import time

import numpy as np

from . import fipy_fast
from . import scenes as scenes_mod
from .interrupts import Interrupted, stop_on_signals
from .parameters import ParameterError
from .results import RUN_FILES, Result, check_precision, jsonable, remove_run_files
from .solvers import SOLVERS, default_solver
from .stepper import Stepper
from .trackers import Checkpoint, Energy, Progress, Snapshots, Tracker
from .errors import RunFailed
MIN_INTERFACE_CELLS = 2.0


def _resolving_cells(domain, dx, width):
    """The --cells that put MIN_INTERFACE_CELLS cells across ``width``: N on a 1D or square grid
    of side ``length``, and a grid of NX x NY cells (an annulus's NR x NTHETA) refined by the
    factor its smallest cell needs."""
    shape = getattr(domain, "shape", None)
    if domain.dim == 2 and shape is not None and len(shape) == 2:
        f = MIN_INTERFACE_CELLS * dx / width
        return "x".join(str(int(np.ceil(n * f))) for n in shape)
    return str(int(np.ceil(MIN_INTERFACE_CELLS * domain.length / width)))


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
                       f"the grid: raise cells to at least {_resolving_cells(domain, dx, np.sqrt(value))}")
    return out


#: what makes two runs the same run, for the sweep's cache (:func:`cavities.sweep.settings_match`),
#: a checkpoint's ``--resume`` and a reused ``--out`` folder: :func:`run_settings`
SETTINGS = ("scene", "preset", "discretisation", "cells", "mesh", "t_end", "times", "parameters", "options")


def run_settings(scene, preset, params, options, cells, t_end, times, mesh=None):
    """The settings that make a run what it is (:data:`SETTINGS`), JSON-ready, as result.json
    records them; ``mesh``: a mesh file, identified by its contents (SHA-256)."""
    return jsonable({"scene": scene.name, "preset": preset or scene.preset, "discretisation": scene.discretisation,
                     "cells": cells, "mesh": None if mesh is None else _file_hash(mesh), "t_end": t_end,
                     "times": list(times), "parameters": params.as_dict(), "options": options})


def _file_hash(path):
    import hashlib
    with open(path, "rb") as fh:
        return "sha256:" + hashlib.sha256(fh.read()).hexdigest()


#: settings that a record may lack because it predates them, meaning None: runs from before
#: meshes were read from files, and runs of a scene's original discretisation (its tag None)
UNRECORDED_IS_NONE = ("mesh", "discretisation")


def settings_differences(saved, asked, ignore=()):
    """How the settings ``saved`` (a result.json or a checkpoint's record) differ from
    ``asked`` (:func:`run_settings`), as readable lines; empty if they are the same run.  A
    parameter or option that ``saved`` does not list is one added later, whose default keeps
    the old behaviour, so it counts as the same; so does a record without ``mesh`` or
    ``discretisation`` where these are None (:data:`UNRECORDED_IS_NONE`)."""
    out = []
    for key in SETTINGS:
        if key in ignore:
            continue
        if key in ("parameters", "options"):
            have = saved.get(key) or {}
            out += [f"{k} = {have[k]!r} there, {v!r} here" for k, v in asked[key].items() if have.get(k, v) != v]
        elif saved.get(key, None if key in UNRECORDED_IS_NONE else "(not recorded)") != asked[key]:
            out.append(f"{key} = {saved.get(key, '(not recorded)')!r} there, {asked[key]!r} here")
    return out


def _check_resume(checkpoint, settings):
    """The record of the run that wrote ``checkpoint`` and its time, after checking that it is
    the run asked for (:func:`settings_differences`, the end time and the output times before
    the checkpoint aside); ParameterError naming what differs otherwise."""
    try:
        info, t_ck = Checkpoint.read_info(checkpoint)
    except (OSError, ValueError, KeyError) as err:
        raise ParameterError(f"checkpoint = {checkpoint!r} cannot be read ({err}); delete it to start afresh") from None
    if not info or "settings" not in info:
        raise ParameterError(f"checkpoint = {checkpoint!r} holds no record of the run that wrote it (written "
                             "before 2026-12-23), so it cannot be checked against this run; delete it to start afresh")
    diffs = settings_differences(info["settings"], settings, ignore=("t_end", "times"))
    if diffs:
        raise ParameterError(f"checkpoint = {checkpoint!r} belongs to another run ({'; '.join(diffs)}): "
                             "resume with the settings it was made with, or name another --checkpoint")
    if settings["t_end"] < t_ck * (1 - 1e-12):
        raise ParameterError(f"t_end = {settings['t_end']!r} is outside the allowed range [{t_ck:g}, inf) for "
                             f"resuming checkpoint = {checkpoint!r}: the run is already at t = {t_ck:g}")
    before = lambda times: [t for t in times if t <= t_ck * (1 + 1e-12)]
    had, asked = before(info["settings"]["times"]), before(settings["times"])
    if len(had) != len(asked) or not np.allclose(had, asked, rtol=1e-12, atol=0):
        raise ParameterError(f"times differ from those of checkpoint = {checkpoint!r} before its t = {t_ck:g} "
                             f"({had} there): a resumed run can only add "
                             "output times after the checkpoint")
    return info, t_ck


def _check_out(out, settings, overwrite, resuming):
    """Before a run writes into ``out``: refuse a folder that holds another run's results
    (unless ``overwrite``), then remove the old run's files (:data:`~cavities.results.RUN_FILES`),
    so that no stale XDMF or movie stays beside the new result."""
    if not any(os.path.exists(os.path.join(out, name)) for name in RUN_FILES):
        return
    try:
        with open(os.path.join(out, "result.json")) as fh:
            saved = json.load(fh)
        diffs = settings_differences(saved, settings, ignore=("t_end", "times") if resuming else ())
    except (OSError, ValueError):
        saved, diffs = {}, ["no readable result.json"]
    if diffs and not overwrite:
        raise ParameterError(
            f"out = {out!r} holds the results of another run (scene {saved.get('scene', '?')!r}, status "
            f"{saved.get('status', '?')!r}: {'; '.join(diffs[:6])}{'; ...' if len(diffs) > 6 else ''}); "
            "pass --overwrite (overwrite=True) to replace them, or choose another --out")
    remove_run_files(out)


def run(scene_name, preset=None, set_values=None, cells=None, t_end=None, times=None,
        out=None, fmt="npz", progress=True, checkpoint=None, resume=False, solver=None,
        precision="double", mesh=None, solver_rtol=None, overwrite=False):
    """Run a scene and return its :class:`~cavities.results.Result` (saved to ``out`` if given,
    its fields at ``precision``, :data:`cavities.results.PRECISIONS`).

    ``checkpoint``: path of an ``.npz`` checkpoint written during the run (every 30 s and when it
    ends, is interrupted or fails); ``resume=True`` continues from it when it exists, after
    checking that it belongs to this run (:func:`settings_differences`; a later ``t_end`` and
    more output times after it are allowed): the result is then the whole run, the same steps as
    without the break, its statistics and wall time summed over the parts (``parts`` in
    result.json).  ``out``: a folder that holds another run's results is refused unless
    ``overwrite``; the old run's files are removed before the new run writes.  ``solver``: a name of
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
    if resume and not checkpoint:
        raise ParameterError("resume = True needs a checkpoint file (--checkpoint FILE) to resume from")
    settings = run_settings(scene, preset, params, options, cells, t_end, times, mesh)
    earlier, t_resumed = ({}, None)
    if resume and os.path.exists(checkpoint):
        earlier, t_resumed = _check_resume(checkpoint, settings)
    if out:
        _check_out(out, settings, overwrite, resuming=t_resumed is not None)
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
    kept = {"snapshots": snaps, "energy": energy, **({"stop": stop} if stop else {})}  # in a checkpoint
    if t_resumed is not None:
        Checkpoint.load(checkpoint, stepper, trackers=kept)
    if progress:
        trackers.append(Progress(t_end, label=f"{scene.name}: ", energy=energy))
    parts = list(earlier.get("parts", []))
    part = {"t_start": stepper.t, "steps_start": stepper.stats.steps}
    solver_stats0 = dict(earlier.get("solver_stats") or {})

    def parts_so_far():
        """The parts of the run: those of the checkpoint and this one, so far."""
        return parts + [{"t_start": part["t_start"], "t_end": stepper.t,
                         "steps": stepper.stats.steps - part["steps_start"],
                         "wall_time": time.perf_counter() - wall0}]

    def solver_stats():
        now = dict(getattr(stepper.solver, "stats", None) or {})
        total = {k: solver_stats0.get(k, 0) + now.get(k, 0) for k in {**solver_stats0, **now}}
        return total or None

    if checkpoint:
        trackers.append(Checkpoint(checkpoint, trackers=kept, info=lambda: {
            "settings": settings, "parts": parts_so_far(), "solver_stats": solver_stats()}))

    meta = {"scene": scene.name, "equations": scene.equations, "preset": preset or scene.preset,
            "parameters": model.params.as_dict(), "options": options, "cells": cells,
            "mesh": settings["mesh"], "mesh_file": mesh,
            "t_end": t_end, "times": list(times), "domain": domain.describe(),
            "discretisation": scene.discretisation, "warnings": warnings_,
            "solver": type(stepper.solver).__name__, "solver_rtol": getattr(stepper.solver, "rtol", None),
            "resumed": None if t_resumed is None else {"checkpoint": checkpoint, "t": t_resumed}}

    def result(status, message=""):
        """The run's Result so far (``status`` "running" while it is under way)."""
        every = parts_so_far()
        m = dict(meta, status=status, message=message, t_reached=stepper.t,
                 steady_time=stop.reached if stop and stop.status == "steady" else None,
                 stop_time=stop.reached if stop else None,
                 stop_info=getattr(stop, "info", None),
                 wall_time=sum(p["wall_time"] for p in every), parts=every,
                 stats={"steps": stepper.stats.steps, "sweeps": stepper.stats.sweeps,
                        "rejected": stepper.stats.rejected, "damped": stepper.stats.damped,
                        "over_time_error": stepper.stats.over_time_error,
                        "first_order_steps": stepper.stats.first_order_steps,
                        "rejection_reasons": dict(stepper.stats.reasons)},
                 totals=list(snaps.totals), solver_stats=solver_stats())
        return Result(x=domain.centres, t=np.array(snaps.t),
                      fields={k: np.array(v) for k, v in snaps.fields.items()}, meta=m,
                      series=energy.series(), geometry=dict(domain.geometry(snaps.t), **model.static_fields()))

    if out:  # every snapshot reaches the disk as it is taken: a killed run keeps them
        trackers.append(_Autosave(snaps, lambda: result("running").save(out, fmt="npz", precision=precision,
                                                                        compress=False)))
    status, message, sig = "complete", "", None
    try:
        with stop_on_signals():
            if not (stop and stop.reached is not None):  # (a resumed run that had already stopped)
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
        raise Interrupted(message + (f"; results so far saved in {out}" if out else "")
                          + (f"; continue with --checkpoint {checkpoint} --resume" if checkpoint else ""), sig)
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

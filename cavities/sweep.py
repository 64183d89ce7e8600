"""Parameter sweeps: many scene runs in parallel processes, each cached on disk, resumable.

``run_sweep(cases, out_dir)`` runs :class:`Case` objects (one scene run each) with
:func:`cavities.runner.run` on any ``concurrent.futures``-style executor: by
default a local process pool (``spawn`` context, so no FiPy state is inherited),
or a Dask ``distributed.Client`` (``pip install "cavities[dask]"``) for sweeps
that outgrow one machine.

Cache layout (the figures' too: :func:`cavities.figures.compute`)::

    <out_dir>/<case name>/result.npz, result.json   one finished (or failed) case
    <out_dir>/<case name>.partial/                  a case being written (never read)
    <out_dir>/sweep.json                            what the last sweep did

A worker writes into ``<case>.partial`` and renames it into place when the run
ends, so an interrupted sweep never leaves a half-written case that looks
finished: rerunning computes only what is missing.  A case is reused when its
``result.json`` matches its settings (:func:`settings_match`).

Failure policy: a case whose run fails (``RunFailed``, or any exception raised
by the run) is saved with ``status: failed`` and its message, and the sweep goes
on.  Runs are deterministic, so by default a failed case with unchanged settings
is *not* rerun on the next sweep (it would fail again at the same cost); pass
``retry_failed=True`` after changing the code or the environment.  Errors of the
executor itself (a worker process killed, a lost Dask worker) are reported but
not cached, so those cases are rerun next time.
"""
from __future__ import annotations

import concurrent.futures as cf
import contextlib
import json
import multiprocessing
import os
import shutil
import sys
import time
import traceback
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Dict

from .fipy_env import import_fipy_cleanly
from .interrupts import stop_on_signals

#: each worker process should stay below this peak RSS (the sweep warns above it)
RSS_LIMIT_MIB = 1024.0
#: cavities.results.FINISHED, repeated: importing results (numpy) here would load numpy in a
#: worker before _init_worker pins its threads
FINISHED_STATUSES = ("complete", "steady", "formed", "breakthrough")
_SUFFIXES = (".partial", ".old")


@dataclass(frozen=True)
class Case:
    """One scene run of a sweep (or behind a figure): ``scene`` with ``set_values`` over
    ``preset`` at ``cells``, to ``t_end`` with snapshots at ``times`` (None: the scene's)."""

    name: str
    scene: str
    set_values: Dict
    cells: int
    t_end: float = None
    times: tuple = None
    preset: str = None  # None: the scene's own preset
    #: storage precision of the saved fields (``cavities.results.PRECISIONS``): "single" for
    #: large sweeps whose figures read thresholds and means (Fig 4.7)
    precision: str = "double"


def settings_match(meta, case):
    """A cached run is reused when its status is a finished one and its settings
    (:data:`cavities.runner.SETTINGS`: preset, parameters and scene options, all of them,
    defaults included, resolution, end time and output times, the scene's current
    discretisation, ``Scene.discretisation``) are what ``case`` resolves to now: a changed
    default is recomputed, not silently reused, and a run found under another case's name must
    agree in every parameter, not only in those the case sets
    (:func:`cavities.runner.settings_differences`; a parameter or option the cached run does not
    list is one added later, whose default keeps the old behaviour)."""
    from .runner import run_settings, settings_differences  # imports FiPy: the caller has imported it cleanly
    from .scenes import setup
    if meta.get("scene") != case.scene or meta.get("status") not in FINISHED_STATUSES:
        return False
    scene, resolved, options, cells, t_end, times = setup(case.scene, case.preset, case.set_values,
                                                          case.cells, case.t_end, case.times)
    return not settings_differences(meta, run_settings(scene, case.preset, resolved, options, cells, t_end, times))


class SweepResults(dict):
    """``{case name: Result}`` in case order, plus what the sweep did.

    ``cached``: names loaded from disk; ``computed``: names run now;
    ``failed``: ``{name: message}`` (run now or loaded as failed);
    ``peak_rss_mib``: ``{name: peak RSS of the worker process that ran it}``.
    """

    def __init__(self):
        super().__init__()
        self.cached, self.computed, self.failed, self.peak_rss_mib = [], [], {}, {}


# -- worker side ------------------------------------------------------------------
def _init_worker():
    """Clean argv/env for FiPy before it (or numpy) is imported in this process."""
    import_fipy_cleanly()


def _peak_rss_mib():
    import resource
    # ru_maxrss is in KiB on Linux, in bytes on macOS
    scale = 1.0 / 2**20 if sys.platform == "darwin" else 1.0 / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * scale


def _move_into_place(partial, out):
    """Replace ``out`` by ``partial`` so that a finished case is always on disk."""
    old = out + ".old"
    shutil.rmtree(old, ignore_errors=True)
    if os.path.exists(out):
        os.replace(out, old)
    os.replace(partial, out)
    shutil.rmtree(old, ignore_errors=True)


def _save_error(partial, spec, err):
    """A failure record for an exception other than RunFailed (nothing else was saved)."""
    import numpy as np
    from . import scenes
    from .results import Result
    meta = {"scene": spec["scene"], "cells": spec["cells"], "t_end": spec["t_end"],
            "times": spec["times"], "parameters": {}, "options": dict(spec["set_values"])}
    try:
        _, params, options, cells, t_end, times = scenes.setup(
            spec["scene"], None, spec["set_values"], spec["cells"], spec["t_end"], spec["times"])
        meta.update(parameters=params.as_dict(), options=options, cells=cells, t_end=t_end,
                    times=list(times))
    except Exception:  # noqa: BLE001 - the record is written whatever the settings
        pass
    meta.update(status="failed", message=f"{type(err).__name__}: {err}", t_reached=None,
                traceback=traceback.format_exc())
    Result(x=np.zeros(0), t=np.zeros(0), fields={}, meta=meta).save(partial)
    return meta["message"]


def run_case(spec, out):
    """Run one case (``spec``: the fields of a Case) into ``out``; executed in a worker.

    Returns a small dict (``out``, ``status``, ``message``, ``peak_rss_mib``,
    ``pid``); the results themselves stay on disk."""
    _init_worker()  # also for executors without an initializer (Dask)
    from . import runner
    from .errors import RunFailed

    done = _finished_on_disk(spec, out)
    if done is not None:  # a task run again after its worker died between saving and reporting
        return {"out": out, "status": done, "message": "", "peak_rss_mib": _peak_rss_mib(), "pid": os.getpid(),
                "found_on_disk": True}
    partial = out + ".partial"
    shutil.rmtree(partial, ignore_errors=True)
    try:
        res = runner.run(spec["scene"], preset=spec.get("preset"), set_values=spec["set_values"], cells=spec["cells"],
                         t_end=spec["t_end"], times=spec["times"], out=partial, progress=False,
                         precision=spec.get("precision", "double"))
        status, message = res.meta["status"], ""
    except RunFailed as err:  # runner saved the partial results with status failed
        status, message = "failed", str(err).replace(partial, out)
    except Exception as err:  # noqa: BLE001 - any error of the run is recorded, not raised
        status, message = "failed", _save_error(partial, spec, err)
    _move_into_place(partial, out)
    return {"out": out, "status": status, "message": message,
            "peak_rss_mib": _peak_rss_mib(), "pid": os.getpid()}


def _finished_on_disk(spec, out):
    """The status of a finished run of ``spec``'s settings already in ``out``, or None.  The parent
    submits only cases it has not found, so this is a task that a scheduler runs again (Dask
    reruns the tasks of a lost worker, also one that had saved its case but not yet reported it):
    the case is not computed twice."""
    saved = _load(out)  # the whole result must read back (not a truncated file), not only its JSON
    if saved is None:
        return None
    meta = saved.meta
    case = Case(os.path.basename(out), spec["scene"], spec["set_values"], spec["cells"], spec["t_end"],
                spec["times"], spec.get("preset"), spec.get("precision", "double"))
    return meta["status"] if settings_match(meta, case) else None


# -- parent side ------------------------------------------------------------------
def _spec(case):
    return {"scene": case.scene, "preset": case.preset, "set_values": dict(case.set_values), "cells": case.cells,
            "t_end": case.t_end, "times": None if case.times is None else tuple(case.times),
            "precision": getattr(case, "precision", "double")}


def validate(cases):
    """Names and settings of every case, before any work (ParameterError otherwise)."""
    from . import scenes
    from .parameters import ParameterError

    seen = set()
    for case in cases:
        name = case.name
        if (not isinstance(name, str) or name in ("", ".", "..") or os.sep in name
                or (os.altsep and os.altsep in name) or name.endswith(_SUFFIXES)
                or name == "sweep.json"):
            raise ParameterError(f"case name {name!r} is not usable as a folder name")
        if name in seen:
            raise ParameterError(f"case name {name!r} appears twice in the sweep")
        seen.add(name)
        try:
            scenes.setup(case.scene, case.preset, case.set_values, case.cells, case.t_end, case.times)
        except ParameterError as err:
            raise ParameterError(f"case {name!r}: {err}") from None


def _load(out):
    from .results import Result
    try:
        return Result.load(out)
    except Exception:  # noqa: BLE001 - missing, truncated or foreign files: not cached
        return None


def _settings_match(meta, case):
    """The cache rule of :func:`settings_match` without its status test."""
    return settings_match(dict(meta, status="complete"), case)


def _failure_result(case, message):
    import numpy as np
    from .results import Result
    return Result(x=np.zeros(0), t=np.zeros(0), fields={},
                  meta={"scene": case.scene, "cells": case.cells, "status": "failed",
                        "message": message})


def _as_executor(executor):
    """A ``distributed.Client`` becomes its concurrent.futures executor."""
    if type(executor).__module__.startswith("distributed") and hasattr(executor, "get_executor"):
        return executor.get_executor(pure=False), "Dask cluster"
    return executor, type(executor).__name__


def local_pool(workers=None):
    """The sweeps' default executor: a ``spawn`` process pool (no FiPy state is inherited) of
    ``workers`` processes (default one per core), each started by :func:`_init_worker`."""
    workers = workers or os.cpu_count() or 1
    return cf.ProcessPoolExecutor(max_workers=workers, initializer=_init_worker,
                                  mp_context=multiprocessing.get_context("spawn"))


#: seconds a Dask scheduler address has to answer before the sweep gives up (nothing started)
SCHEDULER_TIMEOUT = 3.0


@contextlib.contextmanager
def scheduler_executor(scheduler, timeout=SCHEDULER_TIMEOUT):
    """The executor of ``--scheduler``: None (the default local process pool, chosen by
    :func:`run_sweep`), ``"local:N"`` (a Dask ``LocalCluster`` of N single-threaded worker
    processes, started here and closed at the end) or the address of a running Dask scheduler
    (``tcp://host:8786``; its workers must import cavities and see the output folder).  An
    address that does not answer within ``timeout`` seconds is a ParameterError."""
    from .parameters import ParameterError
    if scheduler is None:
        yield None
        return
    if not isinstance(scheduler, str) or not scheduler.strip():
        raise ParameterError(f"scheduler = {scheduler!r} is not allowed; allowed: local:N or a Dask "
                             "scheduler's address (tcp://host:8786)")
    try:
        import distributed
    except ImportError:
        raise ParameterError(f"scheduler = {scheduler!r} needs Dask: pip install 'cavities[dask]'") from None
    import logging
    if scheduler.startswith("local:"):
        n = scheduler.split(":", 1)[1]
        if not n.isdigit() or int(n) < 1:
            raise ParameterError(f"scheduler = {scheduler!r}: local:N needs a whole number N >= 1 of workers")
        cluster = distributed.LocalCluster(n_workers=int(n), threads_per_worker=1, processes=True,
                                           dashboard_address=None, silence_logs=logging.ERROR)
        try:
            with distributed.Client(cluster) as client:
                yield client
        finally:
            cluster.close()
        return
    try:
        client = distributed.Client(scheduler, timeout=timeout)
    except (OSError, TimeoutError, ValueError) as err:
        raise ParameterError(f"scheduler = {scheduler!r} does not answer within {timeout:g} s "
                             f"({type(err).__name__}); start one (dask scheduler; dask worker ADDRESS) "
                             "or use local:N") from None
    try:
        yield client
    finally:
        client.close()


def stop_pool(pool):
    """End a local pool now: end running workers, cancel what has not started."""
    if hasattr(pool, "terminate_workers"):  # Python >= 3.14
        pool.terminate_workers()
        return
    procs = list((getattr(pool, "_processes", None) or {}).values())  # gone after shutdown
    for proc in procs:
        if proc.is_alive():
            proc.terminate()
    pool.shutdown(wait=False, cancel_futures=True)


def _clock(seconds):
    seconds = int(round(seconds))
    return f"{seconds // 3600}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


def _find_shared(case, share, exclude=None):
    """A finished run of ``case``'s settings saved under any folder of ``share`` (each a
    sweep folder: ``<dir>/<name>/result.json``), other than ``exclude``, or None.  Only the
    JSON is read to match."""
    for base in share:
        if not os.path.isdir(base):
            continue
        for name in sorted(os.listdir(base)):
            path = os.path.join(base, name)
            if exclude is not None and os.path.abspath(path) == os.path.abspath(exclude):
                continue
            try:
                with open(os.path.join(path, "result.json")) as fh:
                    meta = json.load(fh)
            except (OSError, ValueError):
                continue
            if meta.get("status") in FINISHED_STATUSES and _settings_match(meta, case):
                return path
    return None


def signature(case):
    """What a run computes, whatever the case is called: the resolved scene, preset,
    parameters, options, resolution, end time and output times."""
    from . import scenes
    from .results import jsonable
    scene, params, options, cells, t_end, times = scenes.setup(case.scene, case.preset, case.set_values,
                                                               case.cells, case.t_end, case.times)
    return json.dumps(jsonable([scene.name, case.preset or scene.preset, params.as_dict(), options,
                                 cells, t_end, list(times)]), sort_keys=True, default=repr)


def run_sweep(cases, out_dir, executor=None, max_workers=None, progress=True, retry_failed=False,
              share=()):
    """Run every case not already on disk, in parallel; returns a :class:`SweepResults`.

    ``cases``: :class:`Case` objects with distinct names; each
    is saved as ``<out_dir>/<name>/result.{npz,json}``.  ``executor``: any
    ``concurrent.futures``-style executor or a ``distributed.Client`` (which must
    see ``out_dir`` on a shared file system); default a ``spawn`` process pool of
    ``max_workers`` (default ``min(cases to run, cpu count)``) processes.
    ``progress``: one line per finished case on stderr (count, elapsed, ETA)
    and a summary, under a tqdm bar of the cases on a terminal; ``False`` prints only the
    failed cases and RSS warnings, if any.  A sweep that finds every case on disk leaves
    ``sweep.json`` as the sweep that computed them wrote it.
    ``retry_failed``: rerun cases saved as failed (default: report them again).
    ``share``: other sweep folders; a case not cached in ``out_dir`` whose settings match a
    finished run saved in one of them (under any name) is copied from there, not rerun
    (figures that share a run, e.g. the reference case of Figs 4.2, 4.3 and 4.7).  Cases of
    this sweep with the same settings under different names run once; the others are copies.
    A KeyboardInterrupt, SIGINT or SIGTERM stops the workers and is raised again; finished
    cases stay on disk and the next call resumes from them.
    """
    import_fipy_cleanly()  # validation builds no mesh but imports the scenes (FiPy)
    cases = list(cases)
    validate(cases)
    os.makedirs(out_dir, exist_ok=True)
    t0 = time.perf_counter()
    say = (lambda text: print(text, file=sys.stderr, flush=True)) if progress else (lambda text: None)

    found, todo, log = {}, [], {}
    for case in cases:
        here = os.path.join(out_dir, case.name)
        cached = _load(here)
        if cached is None or not _settings_match(cached.meta, case):
            # another sweep's run, or one saved in this sweep's folder under another name
            others = [d for d in share if os.path.abspath(d) != os.path.abspath(out_dir)]
            source = _find_shared(case, others + [out_dir], exclude=here)
            if source is not None:
                shutil.rmtree(here, ignore_errors=True)
                shutil.copytree(source, here)
                say(f"sweep: {case.name}: same settings as {source}; copied")
                cached = _load(here)
        if cached is None or not _settings_match(cached.meta, case):
            todo.append(case)
        elif cached.meta.get("status") in FINISHED_STATUSES:
            found[case.name] = cached
        elif retry_failed:
            todo.append(case)
        else:
            found[case.name] = cached
    n_cached_failed = sum(r.meta.get("status") == "failed" for r in found.values())
    # the same run under several names: run the first, copy it to the others when it is done
    copies, first_of = {}, {}
    for case in list(todo):
        sig = signature(case)
        if sig in first_of:
            copies.setdefault(first_of[sig], []).append(case)
            todo.remove(case)
        else:
            first_of[sig] = case.name

    own = executor is None and bool(todo)
    label = ""
    if own:
        workers = max_workers or min(len(todo), os.cpu_count() or 1)
        executor = local_pool(workers)
        label = f"{workers} process{'es' if workers > 1 else ''}"
    elif todo:
        executor, label = _as_executor(executor)
    say(f"sweep: {len(cases)} cases in {out_dir}: {len(found)} from cache"
        + (f" ({n_cached_failed} failed earlier; retry_failed=True reruns them)" if n_cached_failed else "")
        + (f", {len(todo)} to run on {label}" if todo else ""))

    bar = None
    if progress and todo and getattr(sys.stderr, "isatty", lambda: False)():
        from tqdm import tqdm  # on a terminal: a bar of the cases (done, ETA), the lines above it
        bar = tqdm(total=len(todo), desc="sweep", unit="case", file=sys.stderr, dynamic_ncols=True)
        say = lambda text: bar.write(text, file=sys.stderr)  # noqa: E731
    computed, rss = {}, {}
    futures, done = {}, 0
    signals = contextlib.ExitStack()  # SIGTERM and SIGINT stop the sweep as Ctrl-C does
    signals.enter_context(stop_on_signals())
    try:
        for c in todo:
            futures[executor.submit(run_case, _spec(c), os.path.join(out_dir, c.name))] = c
        for fut in cf.as_completed(futures):
            case = futures[fut]
            try:
                info = fut.result()
                res = _load(info["out"])
                if res is None:
                    res = _failure_result(case, f"no readable result in {info['out']}")
                rss[case.name] = info["peak_rss_mib"]
            except Exception as err:  # noqa: BLE001 - the executor failed, not the run: not cached
                hint = ""
                if own and isinstance(err, BrokenProcessPool):
                    hint = (" [a worker died: out of memory, killed, or a script that starts a sweep "
                            "without `if __name__ == '__main__':` (spawned workers re-import it)]")
                info = {"status": "failed", "message": f"{type(err).__name__}: {err}{hint} (not cached)"}
                res = _failure_result(case, info["message"])
            computed[case.name] = res
            done += 1
            wall = res.meta.get("wall_time")
            if done == 1:  # on a shared pool this sweep's cases may have waited for another's:
                started = max(t0, time.perf_counter() - (wall or 0.0))  # rate from its first start
            elapsed = time.perf_counter() - t0
            eta = (time.perf_counter() - started) / done * (len(todo) - done)
            say(f"sweep: [{len(found) + done}/{len(cases)}] {case.name}: {res.meta.get('status')}"
                + (f" in {wall:.1f} s" if wall is not None else "")
                + (f", worker {rss[case.name]:.0f} MiB" if case.name in rss else "")
                + f"; elapsed {_clock(elapsed)}, ETA {_clock(eta)}")
            if bar is not None:
                bar.update(1)
            source = "run (found saved by a lost worker's run)" if info.get("found_on_disk") else "run"
            log[case.name] = {"source": source, "status": res.meta.get("status"),
                              "message": res.meta.get("message", ""), "wall_time": wall,
                              "peak_rss_mib": rss.get(case.name), "pid": info.get("pid")}
            for dup in copies.get(case.name, ()):
                here = os.path.join(out_dir, dup.name)
                shutil.rmtree(here, ignore_errors=True)
                if os.path.isdir(info.get("out", "")):
                    shutil.copytree(info["out"], here)
                computed[dup.name] = _load(here) or res
                log[dup.name] = dict(log[case.name], source=f"copy of {case.name} (same settings)")
                say(f"sweep: {dup.name}: same settings as {case.name}; copied")
    except KeyboardInterrupt:
        for fut in futures:
            fut.cancel()
        if own:
            stop_pool(executor)
        _write_log(out_dir, cases, found, log, time.perf_counter() - t0, interrupted=True)
        print(f"sweep: interrupted; {len(found) + done} of {len(cases)} cases are saved in "
              f"{out_dir}; run again to compute the other {len(todo) - done}", file=sys.stderr)
        raise
    finally:
        signals.close()
        if bar is not None:
            bar.close()
        if own:
            executor.shutdown(wait=True)

    results = SweepResults()
    for case in cases:
        res = found.get(case.name) or computed[case.name]
        results[case.name] = res
        (results.cached if case.name in found else results.computed).append(case.name)
        if res.meta.get("status") == "failed":
            results.failed[case.name] = res.meta.get("message", "")
    results.peak_rss_mib.update(rss)
    elapsed = time.perf_counter() - t0
    if todo or not os.path.isfile(os.path.join(out_dir, "sweep.json")):
        # a sweep that ran nothing keeps the log of the one that computed the cases (and a
        # clone's tracked figures/data/*/sweep.json unchanged)
        _write_log(out_dir, cases, found, log, elapsed)

    say(f"sweep: done in {_clock(elapsed)}: {len(results.cached)} from cache, "
        f"{len(results.computed)} computed, {len(results.failed)} failed"
        + (f"; worker peak RSS up to {max(rss.values()):.0f} MiB" if rss else ""))
    if results.failed:
        print(f"sweep: failed cases ({len(results.failed)}) in {out_dir}:", file=sys.stderr)
        for name, message in results.failed.items():
            print(f"  {name}: {message}", file=sys.stderr)
    over = {n: m for n, m in rss.items() if m > RSS_LIMIT_MIB}
    if over:
        print(f"sweep: warning: worker peak RSS above {RSS_LIMIT_MIB:.0f} MiB for {sorted(over)}",
              file=sys.stderr)
    return results


def _write_log(out_dir, cases, found, log, elapsed, interrupted=False):
    entries = {}
    for case in cases:
        if case.name in found:
            m = found[case.name].meta
            entries[case.name] = {"source": "cache", "status": m.get("status"),
                                  "message": m.get("message", ""), "wall_time": m.get("wall_time")}
        elif case.name in log:
            entries[case.name] = log[case.name]
        else:
            entries[case.name] = {"source": None, "status": "not run"}
    with open(os.path.join(out_dir, "sweep.json"), "w") as fh:
        json.dump({"elapsed": elapsed, "interrupted": interrupted, "cases": entries}, fh, indent=2)

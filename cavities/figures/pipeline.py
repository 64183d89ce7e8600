"""The figure pipeline: compute what is missing, save the data, plot from the data.

Each :class:`Figure` has a ``cases`` step (the scene runs behind it, :class:`~cavities.sweep.Case`;
every case is cached as ``<data>/<figure>/<case>/result.{npz,json}`` and reused when its
settings match, :func:`cavities.sweep.settings_match`) and a ``plot`` step that reads only
those files and writes ``<out>/<figure>.png`` plus ``<out>/<figure>.json`` with the numbers
the figure shows.  An :class:`AnalyticFigure` computes arrays instead of runs
(``<data>/<figure>/data.{npz,json}``).  ``quick=True`` makes a low-resolution version (for
tests and previews) into ``<out>/quick``.  The chapter modules :func:`register` their
figures in :data:`FIGURES`.
"""
from __future__ import annotations

import json
import os
import sys
from dataclasses import dataclass
from typing import Callable, Dict, List

import numpy as np

from ..errors import RunFailed
from ..interrupts import stop_on_signals
from ..parameters import ParameterError
from ..results import Result, jsonable
from ..sweep import Case, local_pool, run_sweep, signature, stop_pool
from . import style

#: every figure by id, filled by the chapter modules (:func:`register`)
FIGURES: Dict[str, object] = {}


def register(*figures):
    """Add figures to :data:`FIGURES` (each id once)."""
    for fig in figures:
        if fig.id in FIGURES:
            raise ValueError(f"figure {fig.id!r} is registered twice")
        FIGURES[fig.id] = fig


@dataclass(frozen=True)
class Figure:
    id: str
    chapter: int
    caption: str
    cases: Callable[[bool], List[Case]]
    plot: Callable[[Dict[str, Result], str, bool], Dict]


@dataclass(frozen=True)
class AnalyticFigure:
    """A figure of the semi-analytic models: no scene runs, just arrays.

    ``data(quick)`` returns ``(arrays, meta)``: a dict of numpy arrays and a
    JSON-ready dict (parameters, settings, notes).  Both are saved as
    ``<data>/<figure>/data.{npz,json}``; ``plot(arrays, meta, png)`` reads only
    those and returns the summary written to ``<out>/<figure>.json``.  A figure that draws
    another's results names it in ``uses``; its ``data(quick, used)`` then receives
    {id: that figure's summary from the same output folder, or None if not made there}.
    """

    id: str
    chapter: int
    caption: str
    data: Callable[..., tuple]
    plot: Callable[[Dict[str, np.ndarray], Dict, str], Dict]
    uses: tuple = ()


#: what an analytic figure's data.json records of the computation that made it, not of the data
VOLATILE_META = ("wall_time",)
#: recomputed analytic data within this of the saved (relative to an array's largest value) is
#: the same data: another CPU's round-off (Fig 2.2's energy landscape differs by 1.4e-17 at 5 of
#: 29161 points on an AMD EPYC) does not rewrite the committed files
SAME_DATA_RTOL = 1e-12


def _same_data(folder, arrays, meta):
    """Whether ``folder`` already holds these arrays (to round-off, :data:`SAME_DATA_RTOL`; other
    dtypes exactly) and this meta (but for :data:`VOLATILE_META`)."""
    try:
        old_arrays, old_meta = load_data(folder)
    except (OSError, ValueError, KeyError):
        return False
    strip = lambda m: {k: v for k, v in m.items() if k not in VOLATILE_META}  # noqa: E731
    if strip(old_meta) != strip(json.loads(json.dumps(jsonable(meta), sort_keys=True))):
        return False
    def equal(a, b):
        a = np.asarray(a)
        if a.dtype != b.dtype or a.shape != b.shape:
            return False
        if not np.issubdtype(a.dtype, np.floating):
            return bool(np.array_equal(a, b))
        if not np.array_equal(np.isnan(a), np.isnan(b)):
            return False
        finite = ~np.isnan(a)
        scale = np.max(np.abs(b[finite]), initial=0.0)
        return bool(np.all(np.abs(a[finite] - b[finite]) <= SAME_DATA_RTOL * scale))
    return set(old_arrays) == set(arrays) and all(equal(arrays[k], old_arrays[k]) for k in arrays)


def save_data(folder, arrays, meta):
    """Write ``data.{npz,json}``, unless the folder holds the same data already (then the files,
    and a clone's tracked copies, stay as they are: only the wall time would change)."""
    if _same_data(folder, arrays, meta):
        return
    os.makedirs(folder, exist_ok=True)
    np.savez_compressed(os.path.join(folder, "data.npz"), **arrays)
    with open(os.path.join(folder, "data.json"), "w") as fh:
        json.dump(jsonable(meta), fh, indent=2, sort_keys=True)


def load_data(folder):
    with np.load(os.path.join(folder, "data.npz")) as z:
        arrays = {k: z[k] for k in z.files}
    with open(os.path.join(folder, "data.json")) as fh:
        meta = json.load(fh)
    return arrays, meta


def check_workers(workers):
    """``workers`` must be None (one per core) or a whole number >= 1."""
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ParameterError(f"workers={workers!r} is not allowed; allowed: a whole number >= 1")


def select_cases(cases, patterns):
    """The cases whose names match any of the shell-style ``patterns`` (all if none); a
    pattern that matches no case is an error that lists the case names."""
    import fnmatch
    if not patterns:
        return list(cases)
    for pat in patterns:
        if not any(fnmatch.fnmatchcase(c.name, pat) for c in cases):
            raise ParameterError(f"cases={pat!r} matches no case; the cases are: "
                                 + ", ".join(c.name for c in cases))
    return [c for c in cases if any(fnmatch.fnmatchcase(c.name, pat) for pat in patterns)]


def compute(fig, data_dir, quick=False, progress=True, executor=None, cases=None, workers=None):
    """Run (or reuse) every case of ``fig`` (or those matching the name patterns ``cases``);
    returns {case name: Result}.

    The cases run in parallel with :func:`cavities.sweep.run_sweep` (a local process pool
    of ``workers`` processes, default one per core, or ``executor``: any concurrent.futures
    executor or a Dask client).  A cached case is reused when :func:`cavities.sweep.settings_match` accepts it;
    failed cases are rerun; a case that another figure under ``data_dir`` has already run with the
    same settings is copied from there.  If any case fails, the others still finish and are saved,
    then ``RunFailed`` names the failed ones."""

    # a run another figure of the same data folder already made (same settings) is copied
    share = [os.path.join(data_dir, d) for d in sorted(os.listdir(data_dir))] if os.path.isdir(data_dir) else []
    results = run_sweep(select_cases(fig.cases(quick), cases), os.path.join(data_dir, fig.id), executor=executor,
                        max_workers=workers, progress=progress, retry_failed=True, share=share)
    if results.failed:
        raise RunFailed("; ".join(f"{name}: {msg}" for name, msg in results.failed.items()),
                        min(results[name].meta.get("t_reached") or 0.0 for name in results.failed))
    return dict(results)


def compute_together(fig_ids, out_dir="figures", quick=False, progress=True, workers=None, executor=None):
    """Run the cases of several figures at once on one local pool of ``workers`` processes
    (default one per core), so that no core idles while one figure's last long case runs
    (Chapter 2: the four Fig 2.5 cases beside Figs 2.4 and 2.6).  Each figure's sweep runs in
    a thread of this process and submits to the shared pool; figures that share a run (the same
    settings) go one after another in one thread, so the later ones copy it.  The cases stay in
    their figures' folders, and :func:`make` then plots each figure from the cache.  Returns
    {figure id: RunFailed} for the figures with failed cases; the other cases are all saved.
    Ctrl-C stops the pool's workers and is raised again.  ``executor`` (a Dask client,
    :func:`cavities.sweep.scheduler_executor`) replaces the local pool; it is not closed here."""
    import concurrent.futures as cf
    from ..fipy_env import import_fipy_cleanly
    import_fipy_cleanly()  # the case signatures resolve the scenes (FiPy) in this process
    check_workers(workers)
    figs = [FIGURES[i] for i in fig_ids if not isinstance(FIGURES[i], AnalyticFigure)]
    if not figs:
        return {}
    runs = {f.id: {signature(c) for c in f.cases(quick)} for f in figs}
    chains = []
    for f in figs:
        linked = [ch for ch in chains if any(runs[f.id] & runs[g.id] for g in ch)]
        chains = [ch for ch in chains if ch not in linked] + [[g for ch in linked for g in ch] + [f]]
    data_dir = os.path.join(os.path.join(out_dir, "quick") if quick else out_dir, "data")
    errors = {}
    own = executor is None
    pool = local_pool(workers) if own else executor

    def run_chain(chain):
        for fig in chain:
            try:
                compute(fig, data_dir, quick, progress, executor=pool)
            except RunFailed as err:
                errors[fig.id] = err

    try:
        with stop_on_signals(), cf.ThreadPoolExecutor(max_workers=len(chains)) as threads:
            futures = [threads.submit(run_chain, chain) for chain in chains]
            try:
                for fut in cf.as_completed(futures):
                    fut.result()
            except KeyboardInterrupt:
                if own:
                    stop_pool(pool)  # the threads' sweeps then see their futures fail and return
                print("figures: interrupted; the finished cases are saved (the sweeps above list the "
                      "stopped ones as failed, not cached); run again to compute the others",
                      file=sys.stderr, flush=True)
                raise
    finally:
        if own:
            pool.shutdown(wait=True)
    return errors


def make(fig_id, out_dir="figures", quick=False, progress=True, cases=None, workers=None, formats=(),
         executor=None):
    """Compute and plot one figure; returns the path of the PNG.  With ``cases`` (shell-style
    name patterns) only the matching cases are computed, and the figure is plotted from every
    case on disk: a large sweep can be filled in a part at a time.  ``workers``: processes of
    the local pool (default one per core; 1 leaves the other cores free).  ``formats``: vector
    formats written beside the PNG (:data:`~cavities.figures.style.VECTOR_FORMATS`).  ``executor``:
    instead of the local pool, e.g. a Dask client (:func:`cavities.sweep.scheduler_executor`)."""
    if fig_id not in FIGURES:
        raise ParameterError(f"unknown figure {fig_id!r}; known figures: {', '.join(FIGURES)}")
    check_workers(workers)
    check_formats(formats)
    fig = FIGURES[fig_id]
    base = os.path.join(out_dir, "quick") if quick else out_dir
    if isinstance(fig, AnalyticFigure):
        import time
        from .. import __version__
        t0 = time.perf_counter()
        if fig.uses:
            arrays, meta = fig.data(quick, {i: _summary(base, i) for i in fig.uses})
        else:
            arrays, meta = fig.data(quick)
        meta = dict(meta, figure=fig_id, quick=quick, version=__version__,
                    wall_time=time.perf_counter() - t0)
        save_data(os.path.join(base, "data", fig_id), arrays, meta)
        return replot(fig_id, base, quick=quick, formats=formats)
    results = compute(fig, os.path.join(base, "data"), quick, progress, cases=cases, workers=workers,
                      executor=executor)
    return replot(fig_id, base, None if cases else results, quick, formats=formats)


def _summary(base, fig_id):
    """The summary ``<base>/<fig_id>.json`` of a figure made there, or None."""
    try:
        with open(os.path.join(base, f"{fig_id}.json")) as fh:
            return json.load(fh)
    except (OSError, ValueError):
        return None


def check_formats(formats):
    """Each of ``formats`` must be "png" (always written) or a vector format of
    :data:`~cavities.figures.style.VECTOR_FORMATS`."""
    bad = [f for f in formats if f != "png" and f not in style.VECTOR_FORMATS]
    if bad:
        raise ParameterError(f"format = {bad[0]!r} is not allowed; allowed: png, {', '.join(style.VECTOR_FORMATS)}")


def replot(fig_id, base, results=None, quick=False, formats=()):
    """Plot a figure from its saved data alone (also in the vector ``formats``)."""
    import matplotlib
    matplotlib.use("Agg")
    if fig_id not in FIGURES:
        raise ParameterError(f"unknown figure {fig_id!r}; known figures: {', '.join(FIGURES)}")
    fig = FIGURES[fig_id]
    os.makedirs(base, exist_ok=True)
    png = os.path.join(base, f"{fig_id}.png")
    check_formats(formats)
    with style.vector_formats([f for f in formats if f != "png"]):
        summary = _plot(fig, base, png, results, quick)
    with open(os.path.join(base, f"{fig_id}.json"), "w") as fh:
        json.dump(jsonable(dict(summary, figure=fig_id, caption=fig.caption)), fh, indent=2)
    return png


def _plot(fig, base, png, results, quick):
    fig_id = fig.id
    if isinstance(fig, AnalyticFigure):
        summary = fig.plot(*load_data(os.path.join(base, "data", fig_id)), png)
    else:
        if results is None:  # the cases on disk (a sweep may have run fewer realisations)
            folder = os.path.join(base, "data", fig_id)
            results = {c.name: Result.load(os.path.join(folder, c.name)) for c in fig.cases(quick)
                       if os.path.exists(os.path.join(folder, c.name, "result.json"))}
            if not results:
                raise ParameterError(f"no saved runs of {fig_id!r} in {folder}; make the figure first")
        summary = fig.plot(results, png)
    return summary

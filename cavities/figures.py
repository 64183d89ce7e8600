"""Thesis figures: compute what is missing, save the data, plot from the data.

Each figure has a ``compute`` step (runs scenes; every case is cached as
``<data>/<figure>/<case>/result.{npz,json}`` and reused when its settings match)
and a ``plot`` step that reads only those files and writes ``<out>/<figure>.png``
plus ``<out>/<figure>.json`` with the numbers the figure shows.  ``quick=True``
runs a low-resolution version (for tests and previews) into separate folders.
"""
from __future__ import annotations

import json
import os
import sys
from dataclasses import dataclass
from typing import Callable, Dict, List

import numpy as np

from .parameters import ParameterError, Parameters
from .interrupts import stop_on_signals
from .results import FINISHED, Result, _jsonable


@dataclass(frozen=True)
class Case:
    """One scene run behind a figure."""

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
    those and returns the summary written to ``<out>/<figure>.json``.
    """

    id: str
    chapter: int
    caption: str
    data: Callable[[bool], tuple]
    plot: Callable[[Dict[str, np.ndarray], Dict, str], Dict]


def save_data(folder, arrays, meta):
    os.makedirs(folder, exist_ok=True)
    np.savez_compressed(os.path.join(folder, "data.npz"), **arrays)
    with open(os.path.join(folder, "data.json"), "w") as fh:
        json.dump(_jsonable(meta), fh, indent=2, sort_keys=True)


def load_data(folder):
    with np.load(os.path.join(folder, "data.npz")) as z:
        arrays = {k: z[k] for k in z.files}
    with open(os.path.join(folder, "data.json")) as fh:
        meta = json.load(fh)
    return arrays, meta


def _matches(meta, case):
    """A cached run is reused when its status is a finished one and its preset, parameters
    and scene options (all of them, defaults included), resolution, end time and output
    times are what ``case`` resolves to now, made by the scene's current discretisation
    (``Scene.discretisation``): a changed default is recomputed, not silently
    reused, and a run found under another case's name must agree in every parameter, not
    only in those the case sets.  A parameter or option the cached run does not list is one
    added later, whose default keeps the old behaviour."""
    from .scenes import setup
    if meta.get("scene") != case.scene or meta.get("status") not in FINISHED:
        return False
    scene, resolved, options, cells, t_end, times = setup(case.scene, case.preset, case.set_values,
                                                          case.cells, case.t_end, case.times)
    params, opts = meta.get("parameters", {}), meta.get("options", {})
    return (meta.get("preset") == (case.preset or scene.preset)
            and meta.get("discretisation") == scene.discretisation
            and meta.get("cells") == cells and meta.get("t_end") == t_end
            and meta.get("times") == list(times)
            and all(params.get(k, v) == v for k, v in _jsonable(resolved.as_dict()).items())
            and all(opts.get(k, v) == v for k, v in _jsonable(options).items()))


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
    executor or a Dask client).  A cached case is reused when :func:`_matches` accepts it;
    failed cases are rerun; a case that another figure under ``data_dir`` has already run with the
    same settings is copied from there.  If any case fails, the others still finish and are saved,
    then ``RunFailed`` names the failed ones."""
    from .sweep import run_sweep

    # a run another figure of the same data folder already made (same settings) is copied
    share = [os.path.join(data_dir, d) for d in sorted(os.listdir(data_dir))] if os.path.isdir(data_dir) else []
    results = run_sweep(select_cases(fig.cases(quick), cases), os.path.join(data_dir, fig.id), executor=executor,
                        max_workers=workers, progress=progress, retry_failed=True, share=share)
    if results.failed:
        from .stepper import RunFailed  # FiPy is imported (cleanly) by run_sweep
        raise RunFailed("; ".join(f"{name}: {msg}" for name, msg in results.failed.items()),
                        min(results[name].meta.get("t_reached") or 0.0 for name in results.failed))
    return dict(results)


def compute_together(fig_ids, out_dir="figures", quick=False, progress=True, workers=None):
    """Run the cases of several figures at once on one local pool of ``workers`` processes
    (default one per core), so that no core idles while one figure's last long case runs
    (Chapter 2: the four Fig 2.5 cases beside Figs 2.4 and 2.6).  Each figure's sweep runs in
    a thread of this process and submits to the shared pool; figures that share a run (the same
    settings) go one after another in one thread, so the later ones copy it.  The cases stay in
    their figures' folders, and :func:`make` then plots each figure from the cache.  Returns
    {figure id: RunFailed} for the figures with failed cases; the other cases are all saved.
    Ctrl-C stops the pool's workers and is raised again."""
    import concurrent.futures as cf
    from .stepper import RunFailed
    from .sweep import _signature, _stop_pool, local_pool
    from .cli import _import_fipy_cleanly
    check_workers(workers)
    figs = [FIGURES[i] for i in fig_ids if not isinstance(FIGURES[i], AnalyticFigure)]
    if not figs:
        return {}
    _import_fipy_cleanly()  # the case signatures resolve the scenes (FiPy) in this process
    runs = {f.id: {_signature(c) for c in f.cases(quick)} for f in figs}
    chains = []
    for f in figs:
        linked = [ch for ch in chains if any(runs[f.id] & runs[g.id] for g in ch)]
        chains = [ch for ch in chains if ch not in linked] + [[g for ch in linked for g in ch] + [f]]
    data_dir = os.path.join(os.path.join(out_dir, "quick") if quick else out_dir, "data")
    errors = {}
    pool = local_pool(workers)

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
                _stop_pool(pool)  # the threads' sweeps then see their futures fail and return
                print("figures: interrupted; the finished cases are saved (the sweeps above list the "
                      "stopped ones as failed, not cached); run again to compute the others",
                      file=sys.stderr, flush=True)
                raise
    finally:
        pool.shutdown(wait=True)
    return errors


def make(fig_id, out_dir="figures", quick=False, progress=True, cases=None, workers=None):
    """Compute and plot one figure; returns the path of the PNG.  With ``cases`` (shell-style
    name patterns) only the matching cases are computed, and the figure is plotted from every
    case on disk: a large sweep can be filled in a part at a time.  ``workers``: processes of
    the local pool (default one per core; 1 leaves the other cores free)."""
    if fig_id not in FIGURES:
        raise ParameterError(f"unknown figure {fig_id!r}; known figures: {', '.join(FIGURES)}")
    check_workers(workers)
    fig = FIGURES[fig_id]
    base = os.path.join(out_dir, "quick") if quick else out_dir
    if isinstance(fig, AnalyticFigure):
        import time
        from . import __version__
        t0 = time.perf_counter()
        arrays, meta = fig.data(quick)
        meta = dict(meta, figure=fig_id, quick=quick, version=__version__,
                    wall_time=time.perf_counter() - t0)
        save_data(os.path.join(base, "data", fig_id), arrays, meta)
        return replot(fig_id, base, quick=quick)
    results = compute(fig, os.path.join(base, "data"), quick, progress, cases=cases, workers=workers)
    return replot(fig_id, base, None if cases else results, quick)


def replot(fig_id, base, results=None, quick=False):
    """Plot a figure from its saved data alone."""
    import matplotlib
    matplotlib.use("Agg")
    if fig_id not in FIGURES:
        raise ParameterError(f"unknown figure {fig_id!r}; known figures: {', '.join(FIGURES)}")
    fig = FIGURES[fig_id]
    os.makedirs(base, exist_ok=True)
    png = os.path.join(base, f"{fig_id}.png")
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
    with open(os.path.join(base, f"{fig_id}.json"), "w") as fh:
        json.dump(_jsonable(dict(summary, figure=fig_id, caption=fig.caption)), fh, indent=2)
    return png


#: the computed figures of each chapter, in the order ``runs/chapterN.py`` makes them
CHAPTERS = {
    2: ("fig2_2", "fig2_4", "fig2_5", "fig2_6"),
    3: ("fig3_1", "fig3_2", "fig3_3", "fig3_4", "fig3_4_lsa", "fig3_6", "fig3_7", "fig3_8"),
    4: ("fig4_2", "fig4_3", "fig4_4", "fig4_5", "fig4_6", "fig4_7", "fig4_9"),
    5: ("fig5_6", "fig5_7", "fig5_8", "fig5_9"),
}


def chapter_main(chapter, argv=None, out="figures"):
    """The body of ``runs/chapterN.py``: make each figure of the chapter
    (``--quick``, ``--out``, ``--quiet``, ``--only``, ``--cases``, ``--workers``)."""
    import argparse
    import time
    fig_ids = CHAPTERS[chapter]
    ap = argparse.ArgumentParser(
        description=f"Regenerate the computed figures of thesis Chapter {chapter}: {', '.join(fig_ids)}.")
    ap.add_argument("--quick", action="store_true", help="low-resolution preview, into <out>/quick/")
    ap.add_argument("--out", default=out)
    ap.add_argument("--quiet", action="store_true")
    ap.add_argument("--only", nargs="*", metavar="ID", help="only these figures")
    ap.add_argument("--cases", nargs="+", metavar="PATTERN",
                    help="only the cases whose names match these shell patterns (e.g. 'a:D=0.35,*'); "
                         "the figure is plotted from all its cases on disk")
    ap.add_argument("--workers", type=int, metavar="N",
                    help="processes for the simulation sweeps (default: one per core)")
    args = ap.parse_args(argv)
    if args.workers is not None and args.workers < 1:
        ap.error(f"--workers {args.workers}: allowed range is a whole number >= 1")
    for fig_id in args.only or fig_ids:
        if fig_id not in fig_ids:
            ap.error(f"figure {fig_id!r} is not one of {', '.join(fig_ids)}")
    if args.cases and len(args.only or ()) != 1:
        ap.error("--cases needs exactly one figure in --only")
    total = time.perf_counter()
    chosen = args.only or fig_ids
    failed = {}
    if not args.cases and sum(not isinstance(FIGURES[i], AnalyticFigure) for i in chosen) > 1:
        # all the figures' runs first, on one pool; then each figure is plotted from the cache
        failed = compute_together(chosen, args.out, quick=args.quick, progress=not args.quiet,
                                  workers=args.workers)
        print(f"runs of {', '.join(i for i in chosen if not isinstance(FIGURES[i], AnalyticFigure))}: "
              f"{time.perf_counter() - total:.1f} s", flush=True)
    for fig_id in chosen:
        if fig_id in failed:
            print(f"{fig_id}: not plotted: {failed[fig_id]}", file=sys.stderr, flush=True)
            continue
        t0 = time.perf_counter()
        png = make(fig_id, args.out, quick=args.quick, progress=not args.quiet, cases=args.cases,
                   workers=args.workers)
        print(f"{fig_id}: {os.path.relpath(png)} ({time.perf_counter() - t0:.1f} s)", flush=True)
    print(f"total {time.perf_counter() - total:.1f} s", flush=True)
    if failed:
        raise next(iter(failed.values()))


def _shades(n, cmap):
    import matplotlib.pyplot as plt
    return [plt.get_cmap(cmap)(0.3 + 0.7 * i / max(1, n - 1)) for i in range(n)]


# -- Fig 2.4 --------------------------------------------------------------------
def _cases_2_4(quick):
    return [Case("gas-liquid", "gas-liquid", {}, cells=200 if quick else 500,
                 t_end=0.01 if quick else None)]


def _plot_2_4(results, png):
    import matplotlib.pyplot as plt
    from . import physics
    r = results["gas-liquid"]
    p = Parameters(**r.meta["parameters"])
    lo, hi = physics.gas_liquid_binodal(p)
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for t, phi, c in zip(r.t, r["phi_g"], _shades(len(r.t), "Reds")):
        ax.plot(r.x, phi, color=c, lw=1, label=f"t = {t:g}")
    for b in (lo, hi):
        ax.axhline(b, color="k", ls=":", lw=0.8)
    ax.set(xlabel="x", ylabel=r"$\phi_g$", ylim=(0, 1), xlim=(0, 1),
           title=rf"gas-liquid separation, $M_r$={p.Mr:g}, $\chi_{{gl}}$={p.chi_gl:g}, $\Gamma$={p.Gamma:g}")
    ax.legend(fontsize=7, ncol=4, loc="upper center", bbox_to_anchor=(0.5, -0.2))
    fig.tight_layout()
    fig.savefig(png, dpi=150)
    plt.close(fig)
    final = r["phi_g"][-1]
    return {"binodal": [lo, hi], "final_min": float(final.min()), "final_max": float(final.max()),
            "times": r.t.tolist()}


# -- Fig 2.5 --------------------------------------------------------------------
FIG2_5_GAMMAS = (1e-6, 1e-5, 1e-4, 1e-3)
FIG2_5_QUICK_GAMMAS = (1e-3, 3e-4)


def fig2_5_case(Gamma2, quick=False):
    """Resolution: >= 4 cells per sqrt(Gamma2) on [0, 0.3] (cavity + interface)."""
    if quick:
        return Case(f"Gamma2={Gamma2:g}", "liquid-solid", {"Gamma2": Gamma2}, cells=200, t_end=10.0)
    dx = min(2e-3, np.sqrt(Gamma2) / 4)
    settings = {"Gamma2": Gamma2}
    if dx < 2e-3:
        settings["refine_dx"] = float(dx)
    return Case(f"Gamma2={Gamma2:g}", "liquid-solid", settings, cells=350)


def _cases_2_5(quick):
    return [fig2_5_case(g, quick) for g in (FIG2_5_QUICK_GAMMAS if quick else FIG2_5_GAMMAS)]


def rms_against_sharp(result):
    """Volume-weighted RMS of phi(x) - phi_sharp(x) over the domain at the final time."""
    from .analysis import sharp_interface
    p = Parameters(**result.meta["parameters"])
    sharp = sharp_interface.solve(p)
    x = result.x
    faces = np.concatenate([[0.0], (x[:-1] + x[1:]) / 2, [result.meta["domain"]["length"]]])
    dx = np.diff(faces)
    err = result["phi"][-1] - sharp.porosity(x)
    return float(np.sqrt(np.sum(dx * err**2) / np.sum(dx))), sharp


def _plot_2_5(results, png):
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.5, 4))
    names = sorted(results, key=lambda n: -results[n].meta["parameters"]["Gamma2"])
    gammas, errs = [], []
    sharp = None
    for name, c in zip(names, _shades(len(names), "viridis_r")):
        r = results[name]
        e, sharp = rms_against_sharp(r)
        G = r.meta["parameters"]["Gamma2"]
        gammas.append(G)
        errs.append(e)
        ax.plot(r.x, r["phi"][-1], color=c, lw=1.2, label=rf"$\Gamma_2$ = {G:g}")
    xs = np.linspace(0, 1, 801)
    ax.plot(xs, sharp.porosity(xs), color="tab:orange", ls="--", lw=1.5, label="sharp interface (App. B)")
    ax.set(xlabel="x", ylabel=r"$\phi$", xlim=(0, 1), ylim=(0.2, 1.02))
    ax.legend(fontsize=8, loc="upper right")
    inset = ax.inset_axes([0.42, 0.5, 0.25, 0.3])
    inset.loglog(gammas, errs, "ko-", ms=3)
    inset.set_xlabel(r"$\Gamma_2$", fontsize=8)
    inset.set_ylabel(r"$\bar e_{rms}$", fontsize=8)
    inset.tick_params(labelsize=7)
    fig.tight_layout()
    fig.savefig(png, dpi=150)
    plt.close(fig)
    order = np.argsort(gammas)
    return {"Gamma2": [gammas[i] for i in order], "rms": [errs[i] for i in order],
            "delta_sharp": sharp.delta, "phi_right_sharp": sharp.phi_right}


# -- Fig 2.6 --------------------------------------------------------------------
def _cases_2_6(quick):
    return [Case("rigid-imbibition", "rigid-imbibition", {}, cells=200 if quick else 500,
                 t_end=0.35 if quick else None)]


def front_position(x, S_g, level=0.5):
    """First x where S_g rises through ``level`` (linear interpolation)."""
    i = int(np.argmax(S_g > level))
    if i == 0:
        return float(x[0])
    return float(x[i - 1] + (level - S_g[i - 1]) * (x[i] - x[i - 1]) / (S_g[i] - S_g[i - 1]))


def _plot_2_6(results, png):
    import matplotlib.pyplot as plt
    r = results["rigid-imbibition"]
    fig, ax = plt.subplots(figsize=(6.5, 3.5))
    fronts = []
    for t, S, c in zip(r.t, r["S_g"], _shades(len(r.t), "Blues")):
        fronts.append(front_position(r.x, S))
        if t > 0:
            ax.plot(r.x, 1 - S, color=c, lw=1.2, label=f"t = {t:g}")
    ax.set(xlabel="x", ylabel=r"$S_l$", xlim=(0, 1), ylim=(0, 1.05), title="imbibition into a rigid medium")
    ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    fig.savefig(png, dpi=150)
    plt.close(fig)
    return {"times": r.t.tolist(), "front": fronts}


# -- Fig 3.1 --------------------------------------------------------------------
#: the quick version: 48 cells (cavities only 2-3 cells wide), a 1e-3 noise so that the
#: separation comes at t ~ 8e-4, and looser step control with backward Euler (about a
#: minute on one core)
FIG3_1_QUICK = dict(cells=48, t_end=1.5e-3, times=(0.0, 6e-4, 8e-4, 1e-3, 1.5e-3),
                    set_values={"amplitude": 1e-3, "time_rtol": 0.3, "max_change": 0.5, "time_order": 1})


def _cases_3_1(quick):
    if quick:
        q = FIG3_1_QUICK
        return [Case("formation", "formation", q["set_values"], cells=q["cells"], t_end=q["t_end"],
                     times=q["times"])]
    return [Case("formation", "formation", {}, cells=500, t_end=1.0, times=(0.0, 0.004, 0.006, 0.008, 1.0))]


def _plot_3_1(results, png):
    import matplotlib.pyplot as plt
    from .analysis import diagnostics
    r = results["formation"]
    p = Parameters(**r.meta["parameters"])
    fig, axes = plt.subplots(4, 1, figsize=(7, 8.5), sharex=True)
    shades = _shades(len(r.t), "viridis_r")
    panels = (("phi_g", r"$\phi_g$", lambda f: f["phi_g"]), ("phi_s", r"$\phi_s$", lambda f: 1 - f["phi"]),
              ("d", r"$d$", lambda f: f["d"]), ("sigma", r"$\sigma'_{xx}$", lambda f: f["sigma"]))
    states = []
    for i, t in enumerate(r.t):
        snap = {k: r[k][i] for k in ("phi_g", "phi", "d", "sigma")}
        diag = diagnostics.diagnose(r.x, snap, p, length=r.meta["domain"]["length"])
        states.append(dict(t=float(t), state=diag.state, count=len(diag.regions), sizes=diag.sizes,
                           packing_phi_s=diag.packing_phi_s, packing_phi_s_spread=diag.packing_phi_s_spread,
                           max_abs_stress_in_cavities=diag.max_abs_stress_in_cavities,
                           max_phi_g=float(snap["phi_g"].max()), min_phi_s=float(1 - snap["phi"].max()),
                           energies=diag.energies))
        for ax, (_, label, get) in zip(axes, panels):
            ax.plot(r.x, get(snap), color=shades[i], lw=1.1, label=f"t = {t:g}")
    for ax, (_, label, _) in zip(axes, panels):
        ax.set_ylabel(label)
    axes[0].legend(fontsize=7, ncol=5, loc="upper center", bbox_to_anchor=(0.5, 1.35))
    axes[-1].set_xlabel("x")
    axes[-1].set_xlim(0, r.meta["domain"]["length"])
    fig.tight_layout()
    fig.savefig(png, dpi=150)
    plt.close(fig)
    gas = [t["gas"] for t in r.meta["totals"]]
    solid = [t["solid"] for t in r.meta["totals"]]
    return {"snapshots": states, "gas_drift": float(np.ptp(gas)), "solid_drift": float(np.ptp(solid)),
            "cells": r.meta["cells"], "stats": r.meta["stats"], "wall_time": r.meta["wall_time"]}


# -- Fig 3.2 --------------------------------------------------------------------
#: Fig 3.2: the (D, chi_gs) grid (shared with the reduced model's Fig 3.7) run from the
#: noise of (3.1) (the scene's default amplitude, as Fig 3.1) to t = 1, the end time of
#: Fig 3.1 ("steady with respect to the length of our simulation").  Every grid point is
#: linearly unstable (s* ~ 900-10^4), so the separation starts by t ~ 0.03.  (A rate-based
#: steady-state stop would fire in the linear stage, where the tiny noise changes slowly.)
FIG3_2 = dict(cells=500, t_end=1.0, set_values={}, D=None, chi_gs=None)  # None: the grid of Fig 3.7
#: the quick version: two opposite corners of the grid on a periodic cell of length 0.25
#: (64 cells, dx = 0.004), a 1e-3 noise, to t = 0.05 with looser step control
FIG3_2_QUICK = dict(cells=64, t_end=0.05, D=(0.05, 4.0), chi_gs=(0.5, 4.0),
                    set_values={"length": 0.25, "amplitude": 1e-3, "time_rtol": 0.3, "max_change": 0.5,
                                "time_order": 1})


def _grid_3_2(quick):
    from .analysis.reduced_figures import FIG3_2_GRID
    q = FIG3_2_QUICK if quick else FIG3_2
    return tuple(q[k] if q[k] is not None else FIG3_2_GRID[k] for k in ("D", "chi_gs"))


def _cases_3_2(quick):
    q = FIG3_2_QUICK if quick else FIG3_2
    Ds, chis = _grid_3_2(quick)
    pairs = list(zip(Ds, chis)) if quick else [(D, c) for D in Ds for c in chis]
    return [Case(f"D={D:g},chi_gs={c:g}", "formation", dict(q["set_values"], D=D, chi_gs=c),
                 cells=q["cells"], t_end=q["t_end"], times=(0.0, q["t_end"]), preset="fig3_2")
            for D, c in pairs]


def _final_diagnosis(r):
    from .analysis import diagnostics
    p = Parameters(**r.meta["parameters"])
    return diagnostics.diagnose(r.x, {k: r[k][-1] for k in ("phi_g", "phi", "d", "sigma")}, p,
                                length=r.meta["domain"]["length"])


def _plot_3_2(results, png):
    import matplotlib.pyplot as plt
    rs = list(results.values())
    Ds = sorted({r.meta["parameters"]["D"] for r in rs})
    chis = sorted({r.meta["parameters"]["chi_gs"] for r in rs})
    fig, axes = plt.subplots(len(Ds), len(chis), figsize=(2.2 * len(chis), 1.5 * len(Ds)),
                             sharex=True, sharey=True, squeeze=False)
    points = []
    for ax in axes.flat:
        ax.set_facecolor("0.95")  # grid points not run (the quick version runs two corners)
    for r in rs:
        p = r.meta["parameters"]
        i, j = Ds.index(p["D"]), chis.index(p["chi_gs"])
        axes[i, j].set_facecolor("white")
        diag = _final_diagnosis(r)
        ax = axes[i, j]
        ax.plot(r.x, r["phi_g"][-1], color="tab:red", lw=0.9)
        ax.plot(r.x, 1 - r["phi"][-1], color="tab:blue", lw=0.9)
        ax.text(0.02, 0.96, diag.state, transform=ax.transAxes, fontsize=7, va="top",
                bbox=dict(fc="white", ec="none", alpha=0.7, pad=1))
        points.append(dict(D=p["D"], chi_gs=p["chi_gs"], state=diag.state, count=len(diag.regions),
                           sizes=diag.sizes, kinds=[g.kind for g in diag.regions],
                           phi_g_range=[float(r["phi_g"][-1].min()), float(r["phi_g"][-1].max())],
                           min_phi_s=float(1 - r["phi"][-1].max()), packing_phi_s=diag.packing_phi_s,
                           t=float(r.t[-1]), status=r.meta["status"], wall_time=r.meta["wall_time"],
                           steps=r.meta["stats"]["steps"], sweeps=r.meta["stats"]["sweeps"]))
    for i, D in enumerate(Ds):
        axes[i, 0].set_ylabel(rf"$\mathcal{{D}}$={D:g}", fontsize=8)
    for j, c in enumerate(chis):
        axes[0, j].set_title(rf"$\chi_{{gs}}$={c:g}", fontsize=8)
        axes[-1, j].set_xlabel("x", fontsize=8)
    for ax in axes.flat:
        ax.set(xlim=(0, rs[0].meta["domain"]["length"]), ylim=(0, 1))
        ax.tick_params(labelsize=6)
    fig.suptitle(rf"$\phi_g$ (red) and $\phi_s$ (blue) at t = {rs[0].t[-1]:g}", fontsize=9)
    fig.tight_layout()
    fig.savefig(png, dpi=150)
    plt.close(fig)
    points.sort(key=lambda q: (q["D"], q["chi_gs"]))
    return {"points": points, "D": Ds, "chi_gs": chis}


# -- Fig 3.4 (simulations) ----------------------------------------------------------
#: Fig 3.4: at each D, ``realisations`` seeds of the noise (3.1) with the Fig 3.1
#: parameters, each run until cavities have formed (scene option stop="formed").  The
#: noise is 1e-6, not the scene's 1e-10: near the critical D growth is slow (s* = 20 at
#: D = 1.1), and a 5e-14 noise (the default until 2026-12-18) sat so close to the round-off drift of a step (~1e-13)
#: that the time-error control (atol 1e-13) chased round-off at dt ~ 3e-4; with 1e-6 and
#: atol 1e-9 the noise stays far above round-off and far above the error floor.
#: time_rtol is 0.2, not the scene's 0.1: over 5 seeds at each D
#: (benchmarks/fig3_4_tolerance.py, docs/performance.md) it takes 36 % fewer sweeps and moves
#: a run's cavity size by at most 0.0022 on average (D = 1.1, about one cell), against a spread
#: between realisations of 0.0003-0.016; the formation time comes 7-8 % earlier (backward
#: Euler's growth rate is over-predicted more at s dt ~ 0.28).  So Fig 3.4 keeps backward Euler
#: (time_order 1), the integrator that table measured; the size at formation is what it plots.
FIG3_4 = dict(cells=500, t_end=2.0, realisations=50, D=(0.8, 1.1, 1.25, 1.5, 2.0, 3.0, 4.0, 5.0),
              set_values={"stop": "formed", "amplitude": 1e-6, "time_atol": 1e-9, "time_rtol": 0.2,
                          "time_order": 1})
#: the quick version: a periodic cell of length 0.25 with 64 cells (dx = 0.004, N = 250 on L = 1),
#: one realisation at two D, a 1e-3 noise and looser step control
FIG3_4_QUICK = dict(cells=64, t_end=0.5, realisations=1, D=(1.5, 3.0),
                    set_values={"length": 0.25, "amplitude": 1e-3, "stop": "formed", "time_rtol": 0.3,
                                "max_change": 0.5, "time_order": 1})


def _cases_3_4(quick):
    q = FIG3_4_QUICK if quick else FIG3_4
    # seed-major order: an interrupted sweep has the same number of realisations at every D
    return [Case(f"D={D:g},seed={k}", "formation", dict(q["set_values"], D=D, seed=k),
                 cells=q["cells"], t_end=q["t_end"], times=(0.0,))
            for k in range(q["realisations"]) for D in q["D"]]


def cavity_size_statistics(results):
    """Fig 3.4 data: per D, the mean cavity size of each realisation at its formation
    moment (runs that formed cavities), and their mean and standard deviation; also the
    half spacing L/(2 n) of the n cavities, the other reading of Delta_g."""
    by_D = {}
    for r in results.values():
        D = r.meta["parameters"]["D"]
        row = by_D.setdefault(D, dict(sizes=[], half_spacing=[], formed=0, runs=0, t_formed=[]))
        row["runs"] += 1
        info = r.meta.get("stop_info")
        if r.meta["status"] == "formed" and info and info["count"]:
            row["formed"] += 1
            row["sizes"].append(float(np.mean(info["sizes"])))
            row["half_spacing"].append(r.meta["domain"]["length"] / (2 * info["count"]))
            row["t_formed"].append(float(r.meta["stop_time"]))
    out = []
    for D in sorted(by_D):
        row = by_D[D]
        stats = lambda v: (float(np.mean(v)), float(np.std(v))) if v else (float("nan"), float("nan"))
        (m, sd), (hm, hsd) = stats(row["sizes"]), stats(row["half_spacing"])
        out.append(dict(D=D, runs=row["runs"], formed=row["formed"], mean=m, std=sd,
                        half_spacing_mean=hm, half_spacing_std=hsd, t_formed=stats(row["t_formed"])[0]))
    return out


def _plot_3_4(results, png):
    import matplotlib.pyplot as plt
    from .analysis import stability
    p = Parameters(**next(iter(results.values())).meta["parameters"])
    rows = cavity_size_statistics(results)
    D_c = stability.critical_D(p)
    Ds = [q["D"] for q in rows]
    lsa = stability.lsa_cavity_size_curve(p, np.linspace(min(0.5, min(Ds)), max(Ds), 200))
    at = stability.lsa_cavity_size_curve(p, Ds)["delta_g"]
    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    D = np.array(Ds)
    m, sd = np.array([q["mean"] for q in rows]), np.array([q["std"] for q in rows])
    ok = np.isfinite(m)
    ax.fill_between(D[ok], (m - sd)[ok], (m + sd)[ok], color="0.8", lw=0)
    ax.plot(D[ok], m[ok], "k.-", label=r"simulations: cavity width at formation (mean $\pm$ sd)")
    hm = np.array([q["half_spacing_mean"] for q in rows])
    ax.plot(D[ok], hm[ok], "k.:", lw=0.8, label=r"simulations: half spacing $L/2n$")
    fin = np.isfinite(lsa["delta_g"])
    ax.plot(lsa["D"][fin], lsa["delta_g"][fin], color="tab:orange", lw=1.8, label=r"LSA, $\pi/k^*$")
    ax.axvline(D_c, color="k", ls="--", lw=1, label=rf"critical $\mathcal{{D}}_c$ = {D_c:.3f}")
    for q in rows:
        if q["formed"] < q["runs"]:
            ax.annotate(f"{q['formed']}/{q['runs']}", (q["D"], 0.005), fontsize=8, ha="center")
    counts = sorted({q["runs"] for q in rows})
    per_D = (f"{counts[0]} realisation{'s' if counts[0] > 1 else ''} per D" if len(counts) == 1 else
             "realisations per D: " + ", ".join(f"{q['runs']}" for q in rows))
    ax.set(xlabel=r"$\mathcal{D}$", ylabel=r"$\Delta_g$", ylim=(0, 0.2), xlim=(min(Ds) - 0.2, max(Ds) + 0.2),
           title=f"{per_D}; labels: runs that formed cavities")
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(png, dpi=150)
    plt.close(fig)
    for q, a in zip(rows, at):
        q["lsa_delta_g"] = float(a) if np.isfinite(a) else None
    return {"rows": rows, "D_c": D_c, "cells": next(iter(results.values())).meta["cells"]}


FIGURES: Dict[str, object] = {
    "fig2_4": Figure("fig2_4", 2, "Gas-liquid phase separation (2.46)-(2.47)", _cases_2_4, _plot_2_4),
    "fig2_5": Figure("fig2_5", 2, "Steady through-flow compression against Appendix B",
                     _cases_2_5, _plot_2_5),
    "fig2_6": Figure("fig2_6", 2, "Liquid injection into a rigid porous medium", _cases_2_6, _plot_2_6),
    "fig3_1": Figure("fig3_1", 3, "Spontaneous cavity formation (2.36)-(2.45) from (3.1)-(3.2)",
                     _cases_3_1, _plot_3_1),
    "fig3_2": Figure("fig3_2", 3, "Steady states over D and chi_gs, classified (cavities / pore-bubbles / "
                     "uniform)", _cases_3_2, _plot_3_2),
    "fig3_4": Figure("fig3_4", 3, "Cavity size at formation against D: simulations over noise "
                     "realisations and the linear stability estimate pi/k*", _cases_3_4, _plot_3_4),
}


#: modules that contribute figures of the semi-analytic models (each defines FIGURES)
ANALYTIC_FIGURE_MODULES = (".analysis.reduced_figures", ".analysis.toy_figures", ".analysis.stability_figures", ".collapse_figures")


def _register_analytic_figures():
    from importlib import import_module
    for name in ANALYTIC_FIGURE_MODULES:
        FIGURES.update(import_module(name, __package__).FIGURES)


_register_analytic_figures()

"""Parameter studies: a scene over the Cartesian product of parameter grids (``cavities study``).

A study is a sweep (:func:`cavities.sweep.run_sweep`): each case a run cached under
``<out>/<case name>/``, reused when its settings match, resumable after an interrupt, on the
local cores or on a Dask cluster (:func:`cavities.sweep.scheduler_executor`).  At the end it
writes

    <out>/study.json   what the study is (scene, preset, --set, grid, repeats, resolution)
    <out>/study.csv    one row per case: its grid values, status, wall time, steps, and the
                       scene's numbers (:mod:`cavities.analysis.reports`)
    <out>/study.png    the scene's main number against the first one or two grid axes

Grid axes (:func:`parse_axis`): ``NAME=v1,v2,...`` (any values), ``NAME=start:stop:num``
(``num`` values evenly spaced, ends included) and ``NAME=start:stop:num:log`` (geometrically
spaced); NAME is a parameter or a scene option (``cavities list``).
"""
from __future__ import annotations

import csv
import itertools
import json
import os

from .cli_options import parse_value as _value
from .parameters import ParameterError

#: the columns of study.csv before the grid axes' values and the scene's numbers
RUN_COLUMNS = ("status", "wall_time", "steps", "t_reached")


def _clean(v):
    """A grid value as the number it prints as (12 significant digits: linspace's round-off off
    the case names and the CSV)."""
    if isinstance(v, float):
        return float(f"{v:.12g}")
    return v


def _label(v):
    return f"{v:g}" if isinstance(v, float) else str(v)


def parse_axis(text):
    """``NAME=v1,v2,...``, ``NAME=start:stop:num`` or ``NAME=start:stop:num:log`` -> (NAME, values)."""
    import numpy as np
    form = "NAME=v1,v2,... or NAME=start:stop:num[:log]"
    if "=" not in text:
        raise ParameterError(f"--grid {text!r}: expected {form}")
    name, spec = (s.strip() for s in text.split("=", 1))
    if not name:
        raise ParameterError(f"--grid {text!r}: expected {form}")
    if ":" in spec:
        parts = spec.split(":")
        log = len(parts) == 4 and parts[3].strip().lower() == "log"
        if len(parts) not in (3, 4) or (len(parts) == 4 and not log):
            raise ParameterError(f"--grid {name}={spec!r}: expected start:stop:num or start:stop:num:log")
        try:
            start, stop = float(parts[0]), float(parts[1])
            num = int(parts[2])
        except ValueError:
            raise ParameterError(f"--grid {name}={spec!r}: start and stop must be numbers, num a whole "
                                 "number") from None
        if num < 1:
            raise ParameterError(f"--grid {name}={spec!r}: num = {num} is outside the allowed range [1, inf)")
        if log and not (start > 0 and stop > 0):
            raise ParameterError(f"--grid {name}={spec!r}: a log axis needs start > 0 and stop > 0")
        values = np.geomspace(start, stop, num) if log else np.linspace(start, stop, num)
        values = [_clean(float(v)) for v in values]
    else:
        values = [_clean(_value(v)) for v in spec.split(",") if v.strip() != ""]
    if not values:
        raise ParameterError(f"--grid {name}=: the axis is empty; give at least one value ({form})")
    if len(set(map(repr, values))) != len(values):
        raise ParameterError(f"--grid {name}={spec!r}: a value appears twice")
    return name, values


def parse_grid(items):
    """The axes of ``--grid`` items, in order: {name: values}."""
    grid = {}
    for item in items or ():
        name, values = parse_axis(item)
        if name in grid:
            raise ParameterError(f"--grid {name}: the axis is given twice")
        grid[name] = values
    if not grid:
        raise ParameterError("--grid is empty: give at least one axis, e.g. --grid D=0.5,1,2")
    return grid


def study_cases(scene, grid, set_values=None, preset=None, cells=None, t_end=None, times=None,
                repeat=None, seed_from=0, precision="double"):
    """The cases of a study: the Cartesian product of ``grid``'s axes (the first varying
    slowest), each with ``set_values`` and, with ``repeat`` = N, N realisations seeded
    ``seed_from`` ... ``seed_from + N - 1`` (the scene's ``seed`` option).  Returns
    (cases, {case name: {axis: value}})."""
    from . import scenes
    from .sweep import Case
    set_values = dict(set_values or {})
    overlap = sorted(set(grid) & set(set_values))
    if overlap:
        raise ParameterError(f"{overlap[0]} is both a --grid axis and a --set value: give it once")
    axes = dict(grid)
    if repeat is not None:
        if isinstance(repeat, bool) or not isinstance(repeat, int) or repeat < 1:
            raise ParameterError(f"repeat = {repeat!r} is outside the allowed range: a whole number >= 1")
        if "seed" not in scenes.get(scene).options:
            raise ParameterError(f"repeat: scene {scene!r} has no seed option (its initial state is not random)")
        if "seed" in grid or "seed" in set_values:
            raise ParameterError("repeat and seed exclude each other: --repeat N --seed-from K sets the seeds")
        if isinstance(seed_from, bool) or not isinstance(seed_from, int) or seed_from < 0:
            raise ParameterError(f"seed_from = {seed_from!r} is outside the allowed range: a whole number >= 0")
        axes["seed"] = list(range(seed_from, seed_from + repeat))
    cases, values = [], {}
    for combo in itertools.product(*axes.values()):
        point = dict(zip(axes, combo))
        name = ",".join(f"{k}={_label(v)}" for k, v in point.items())
        cases.append(Case(name, scene, dict(set_values, **point), cells=cells, t_end=t_end, times=times,
                          preset=preset, precision=precision))
        values[name] = point
    return cases, values


def _spec(scene, grid, set_values, preset, cells, t_end, times, repeat, seed_from):
    from .results import jsonable
    return jsonable({"scene": scene, "preset": preset, "set": dict(set_values or {}), "grid": grid,
                     "cells": cells, "t_end": t_end, "times": None if times is None else list(times),
                     "repeat": repeat, "seed_from": seed_from if repeat else None})


def _check_folder(out, spec, overwrite):
    """A folder that holds another study (another scene or other fixed settings; the grid may grow)
    is refused unless ``overwrite``."""
    path = os.path.join(out, "study.json")
    if overwrite or not os.path.isfile(path):
        return
    with open(path) as fh:
        old = json.load(fh)
    differ = [k for k in spec if k not in ("grid", "repeat", "seed_from") and old.get(k) != spec[k]]
    if differ:
        k = differ[0]
        raise ParameterError(f"out = {out!r} holds another study ({k} = {old.get(k)!r} there, {spec[k]!r} here); "
                             "pass --overwrite to recompute its cases, or choose another --out")


def run_study(scene, grid, out, set_values=None, preset=None, cells=None, t_end=None, times=None,
              repeat=None, seed_from=0, executor=None, workers=None, progress=True, retry_failed=False,
              overwrite=False, precision="double"):
    """Run (or reuse) every case of the study and write study.json, study.csv and study.png in
    ``out``; returns the CSV's rows (dicts).  Every case is validated before any work."""
    from .fipy_env import import_fipy_cleanly
    from .sweep import run_sweep
    import_fipy_cleanly()
    cases, values = study_cases(scene, grid, set_values, preset, cells, t_end, times, repeat, seed_from,
                                precision)
    spec = _spec(scene, grid, set_values, preset, cells, t_end, times, repeat, seed_from)
    _check_folder(out, spec, overwrite)
    from .sweep import validate
    validate(cases)  # before study.json: a refused study leaves the folder as it was
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "study.json"), "w") as fh:
        json.dump(spec, fh, indent=2)
    results = run_sweep(cases, out, executor=executor, max_workers=workers, progress=progress,
                        retry_failed=retry_failed or overwrite)
    rows = table(results, values)
    write_csv(rows, os.path.join(out, "study.csv"))
    plot(rows, list(grid), scene, os.path.join(out, "study.png"), repeated=bool(repeat))
    return rows


def table(results, values):
    """One row per case: the case name, its grid values, the run's status, wall time, steps and
    end time, and the scene's numbers."""
    from .analysis.reports import report
    rows = []
    for name, point in values.items():
        r = results[name]
        m = r.meta
        row = {"case": name, **point, "status": m.get("status"),
               "wall_time": None if m.get("wall_time") is None else round(float(m["wall_time"]), 3),
               "steps": (m.get("stats") or {}).get("steps"), "t_reached": m.get("t_reached")}
        row.update(report(r))
        rows.append(row)
    return rows


def write_csv(rows, path):
    columns = []
    for row in rows:
        columns += [k for k in row if k not in columns]
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=columns)
        w.writeheader()
        for row in rows:
            w.writerow({k: ("" if row.get(k) is None else row[k]) for k in columns})


def read_csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def plot(rows, axes, scene, png, repeated=False):
    """The scene's main number against the first grid axis (a curve; the mean and the spread
    over repeats and the other axes) or the first two (a map of the mean, each cell labelled)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from .analysis.reports import main_label, main_number
    key, label_key = main_number(scene), main_label(scene)

    def number(row):
        v = row.get(key)
        return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) else np.nan

    others = [a for a in axes[2:]] + (["seed"] if repeated else [])
    note = f" (mean over {', '.join(others)})" if others else ""
    fig, ax = plt.subplots(figsize=(6, 4.5))
    first = list(dict.fromkeys(row[axes[0]] for row in rows))
    if len(axes) == 1:
        groups = [[number(r) for r in rows if r[axes[0]] == v] for v in first]
        means, lo, hi = ([f(g) for g in groups] for f in (np.nanmean, np.nanmin, np.nanmax))
        numeric = all(isinstance(v, (int, float)) for v in first)
        xs = first if numeric else range(len(first))
        ax.plot(xs, means, "o-", color="k")
        if others:
            ax.fill_between(xs, lo, hi, color="0.8", label="range")
            ax.legend()
        if not numeric:
            ax.set_xticks(list(xs), [str(v) for v in first])
        ax.set_xlabel(axes[0])
        ax.set_ylabel(key + note)
    else:
        second = list(dict.fromkeys(row[axes[1]] for row in rows))
        grid = np.full((len(second), len(first)), np.nan)
        for i, b in enumerate(second):
            for j, a in enumerate(first):
                vals = [number(r) for r in rows if r[axes[0]] == a and r[axes[1]] == b]
                if vals and not np.all(np.isnan(vals)):
                    grid[i, j] = np.nanmean(vals)
        mesh = ax.pcolormesh(np.arange(len(first) + 1) - 0.5, np.arange(len(second) + 1) - 0.5,
                             np.ma.masked_invalid(grid), cmap="viridis", shading="flat")
        fig.colorbar(mesh, ax=ax, label=key + note)
        for i, b in enumerate(second):
            for j, a in enumerate(first):
                text = "failed" if np.isnan(grid[i, j]) else f"{grid[i, j]:.3g}"
                labels = {str(r.get(label_key)) for r in rows if r[axes[0]] == a and r[axes[1]] == b} \
                    if label_key else set()
                if len(labels) == 1 and not np.isnan(grid[i, j]):
                    text += "\n" + labels.pop()
                ax.text(j, i, text, ha="center", va="center", fontsize=8,
                        color="w" if np.isnan(grid[i, j]) or grid[i, j] < np.nanmean(grid) else "k")
        ax.set_xticks(range(len(first)), [_label(v) for v in first])
        ax.set_yticks(range(len(second)), [_label(v) for v in second])
        ax.set_xlabel(axes[0])
        ax.set_ylabel(axes[1])
    failed = sum(r["status"] not in ("complete", "steady", "formed", "breakthrough") for r in rows)
    ax.set_title(f"{scene}: {key}" + (f" ({failed} of {len(rows)} runs failed)" if failed else ""))
    fig.tight_layout()
    fig.savefig(png, dpi=120)
    plt.close(fig)
    return png


def summary_line(rows, out):
    done = sum(r["status"] in ("complete", "steady", "formed", "breakthrough") for r in rows)
    return (f"study: {done} of {len(rows)} cases finished; {os.path.join(out, 'study.csv')}, "
            f"{os.path.join(out, 'study.png')}")

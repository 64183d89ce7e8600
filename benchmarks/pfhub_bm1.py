"""The PFHub benchmark 1a (spinodal decomposition, periodic square) with our split-equation
and stepper machinery: :class:`cavities.models.CahnHilliardModel` with the benchmark's
polynomial free energy passed in (not a copy of the model), the scene-independent
:class:`cavities.stepper.Stepper` (variable-step BDF2, time-error control) and the 2D LU solver.

    python benchmarks/pfhub_bm1.py --t-end 10000 --out pfhub1a      # the benchmark
    python benchmarks/pfhub_bm1.py --cells 100 --t-end 100 --out q   # a cheaper look

Writes ``DIR/free_energy.csv`` (columns t,F, one row per accepted step, flushed as it goes:
an interrupted run keeps its rows), ``DIR/free_energy.png`` (F(t), log-log, beside the
published codes' F(t) of ``benchmarks/results/pfhub1a/published/``) and ``DIR/summary.json``;
prints a table of F at t = 1, 10, 100, 1000, 10000 (the steps land on them) and the cost.

Benchmark (PFHub 1a): f = rho (c - c_a)^2 (c_b - c)^2, rho = 5, c_a = 0.3, c_b = 0.7, kappa = 2,
M = 5, on [0, 200]^2 periodic; c(x, y, 0) = c0 + eps [cos(0.105 x) cos(0.11 y) +
(cos(0.13 x) cos(0.087 y))^2 + cos(0.025 x - 0.15 y) cos(0.07 x - 0.02 y)], c0 = 0.5,
eps = 0.01; F = int f + (kappa/2)|grad c|^2 (our discrete energy: the exact one the scheme
dissipates, face differences for the gradient).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

RHO, C_A, C_B, KAPPA, MOBILITY, C0, EPS, SIDE = 5.0, 0.3, 0.7, 2.0, 5.0, 0.5, 0.01, 200.0
REPORT_TIMES = (1.0, 10.0, 100.0, 1000.0, 10000.0)


def free_energy(c):
    """f, f', f'' of the benchmark's double well."""
    u, v = c - C_A, C_B - c
    return RHO * u * u * v * v, 2.0 * RHO * u * v * (v - u), 2.0 * RHO * ((v - u) ** 2 - 2.0 * u * v)


def initial_condition(x, y):
    return C0 + EPS * (np.cos(0.105 * x) * np.cos(0.11 * y) + (np.cos(0.13 * x) * np.cos(0.087 * y)) ** 2
                       + np.cos(0.025 * x - 0.15 * y) * np.cos(0.07 * x - 0.02 * y))


class CSVEnergy:
    """A tracker writing ``t,F`` after every accepted step (and at the start), flushed; the
    steps land on ``land_on`` (the report times), so F there is computed, not interpolated
    between steps of up to dt_max (at time_rtol 0.05: F(10) 295.870 interpolated in the
    committed run, 296.296 landed, a 0.14 % difference)."""

    def __init__(self, path, land_on=()):
        self.fh = open(path, "w")
        self.fh.write("t,F\n")
        self.rows = []
        self.land_on = sorted(land_on)

    def start(self, stepper):
        self._write(stepper)

    def next_time(self, stepper):
        return next((s for s in self.land_on if s > stepper.t * (1 + 1e-12)), math.inf)

    def after_step(self, stepper, info):
        self._write(stepper)
        return False

    def _write(self, stepper):
        F = float(stepper.model.energy())
        self.rows.append((stepper.t, F))
        self.fh.write(f"{stepper.t:.10g},{F:.12g}\n")
        self.fh.flush()

    def finish(self, stepper):
        self.fh.close()


def at_times(rows, times):
    """F at ``times``: the accepted step there (the run lands on them), else by log-linear
    interpolation in t between the accepted steps."""
    t, F = np.array(rows).T
    out = {}
    for s in times:
        if s <= t[-1] and s >= t[1]:
            out[s] = float(np.interp(np.log(s), np.log(t[1:]), F[1:]))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=10000.0)
    ap.add_argument("--out", required=True)
    ap.add_argument("--cells", type=int, default=200, help="cells per side (the benchmark: 200, dx = 1)")
    ap.add_argument("--time-rtol", type=float, default=0.005,
                    help="BDF2 local time error per step (0.005: F(10) within 0.1 %% of converged, docs/performance.md)")
    ap.add_argument("--tol", type=float, default=1e-6, help="Newton tolerance (max-norm of an update)")
    ap.add_argument("--dt-max", type=float, default=200.0)
    ap.add_argument("--solver", default=None, help="lu, lu-symmetric or schur-amg (default: the 2D default "
                    "for the size, schur-amg from 100^2)")
    ap.add_argument("--solver-rtol", type=float, default=None, help="schur-amg's GMRES tolerance (default 1e-8)")
    args = ap.parse_args(argv)
    from cavities.fipy_env import import_fipy_cleanly
    import_fipy_cleanly()
    from cavities import domains, fipy_fast, models
    from cavities.parameters import ParameterError, Parameters, Range, check
    from cavities.solvers import default_solver
    from cavities.stepper import Stepper, StepperOptions
    from cavities.trackers import Progress
    try:
        check("t_end", args.t_end, Range(0.0, math.inf, open_lo=True))
        check("cells", args.cells, Range(8, 4000, integer=True))
        check("time_rtol", args.time_rtol, Range(1e-6, 10.0))
        check("tol", args.tol, Range(1e-15, 1e-1))
        check("dt_max", args.dt_max, Range(0.0, math.inf, open_lo=True))
        solver = default_solver(dim=2, name=args.solver, cells=args.cells ** 2, rtol=args.solver_rtol)
    except ParameterError as err:
        ap.error(str(err))
    fipy_fast.from_environment()
    os.makedirs(args.out, exist_ok=True)
    domain = domains.Periodic2D((args.cells, args.cells), length=SIDE)
    x, y = np.asarray(domain.mesh.cellCenters)
    model = models.CahnHilliardModel(domain, Parameters(), {}, initial_condition(x, y), free_energy,
                                     lambda c: (np.full_like(c, MOBILITY), np.zeros_like(c)), KAPPA)
    options = StepperOptions(dt0=1e-3, dt_max=args.dt_max, max_change=0.2, tol=args.tol,
                             time_rtol=args.time_rtol, time_atol=1e-10, time_order=2)
    stepper = Stepper(model, options, solver=solver)
    csv = CSVEnergy(os.path.join(args.out, "free_energy.csv"), land_on=REPORT_TIMES)
    mean0 = domain.integrate(model.c.value) / SIDE ** 2
    wall = time.perf_counter()
    stepper.run(args.t_end, [csv, Progress(args.t_end, label="pfhub 1a: ")])
    wall = time.perf_counter() - wall
    F = at_times(csv.rows, REPORT_TIMES)
    mass = domain.integrate(model.c.value) / SIDE ** 2
    summary = {"cells": args.cells, "t_end": args.t_end, "F0": csv.rows[0][1], "F": {f"{k:g}": v for k, v in F.items()},
               "F_end": csv.rows[-1][1], "mean_c_start": mean0, "mean_c_end": mass, "steps": stepper.stats.steps,
               "sweeps": stepper.stats.sweeps, "rejected": stepper.stats.rejected, "wall_time": wall,
               "solver": type(stepper.solver).__name__, "solver_rtol": getattr(stepper.solver, "rtol", None),
               "solver_stats": dict(getattr(stepper.solver, "stats", {})),
               "time_rtol": args.time_rtol, "tol": args.tol,
               "energy_never_rose": bool(np.all(np.diff([r[1] for r in csv.rows]) <= 1e-9 * abs(csv.rows[0][1])))}
    with open(os.path.join(args.out, "summary.json"), "w") as fh:
        json.dump(summary, fh, indent=2)
    _plot(csv.rows, os.path.join(args.out, "free_energy.png"), args)
    print(f"\nPFHub 1a, {args.cells}^2 cells, to t = {args.t_end:g}: {stepper.stats.steps} steps, "
          f"{stepper.stats.sweeps} sweeps, {wall:.0f} s ({type(stepper.solver).__name__})")
    print("| t | F |\n|---|---|")
    print(f"| 0 | {csv.rows[0][1]:.3f} |")
    for k, v in F.items():
        print(f"| {k:g} | {v:.3f} |")
    print(f"mean c at the end {mass:.14f} (start {mean0:.14f}), energy never rose: {summary['energy_never_rose']}")


PUBLISHED = os.path.join(os.path.dirname(os.path.abspath(__file__)), "results", "pfhub1a", "published")


def published(folder=PUBLISHED):
    """The published codes' F(t) (``benchmarks/results/pfhub1a/published/*.csv``: a ``# code``
    line, a ``t,F`` header, the values; sources in its README): {"code (upload)": (t, F)}."""
    out = {}
    for name in sorted(os.listdir(folder)) if os.path.isdir(folder) else ():
        if name.endswith(".csv"):
            path = os.path.join(folder, name)
            with open(path) as fh:
                code = fh.readline().lstrip("# ").strip()
            t, F = np.loadtxt(path, delimiter=",", skiprows=2, unpack=True)
            out[f"{code} ({name[:-4]})"] = (t, F)
    return out


def _plot(rows, png, args):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    t, F = np.array(rows).T
    fig, ax = plt.subplots(figsize=(5.5, 4.0))
    for k, (name, (tp, Fp)) in enumerate(sorted(published().items())):
        ax.loglog(tp, Fp, "-", color=plt.cm.tab10(k % 10), lw=0.8, alpha=0.8, label=name)
    ax.loglog(t[1:], F[1:], "k-", lw=1.6, label=f"cavities (FiPy), {args.cells}$^2$, time_rtol {args.time_rtol:g}")
    ax.set_xlim(0.5, max(2e4, t[-1]))
    ax.set(xlabel="t", ylabel="free energy F", title="PFHub benchmark 1a (periodic)")
    ax.legend(fontsize=6.5, loc="lower left")
    fig.tight_layout()
    fig.savefig(png, dpi=130)
    plt.close(fig)


if __name__ == "__main__":
    main()

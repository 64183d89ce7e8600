"""Where a 1D Newton sweep's time goes (issue 28's "measure first"): one formation sweep and one
collapse sweep at N = 500, split into the coefficient evaluation (``Model.update_coefficients``:
the physics of the Newton linearisation, written to FiPy's coefficient variables), FiPy's matrix
and right-hand side (``_prepareLinearSystem``: every term's build, one pass for both), the LU
(factorisation and solve, ``_solve_``) and the rest of FiPy's sweep (the residual, the
variables' update, the model's clipping).

    python benchmarks/sweep_profile.py [--cells 500] [--sweeps 40]

Each scene first runs some steps so the sweeps see a state of the run (formation: the linear
stage to t = 0.004, collapse: the piston's first advance to t = 20), then times ``--sweeps``
sweeps at dt = 1e-7 (formation) or the run's last dt (collapse), with FiPy's faster builds on as
in a run.  Prints the median per sweep and each part's share of the total.
"""
import argparse
import os
import statistics
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
os.environ.setdefault("OMP_NUM_THREADS", "1")

WARM = {"formation": 0.004, "collapse": 20.0}


def _timed(store, key, fn):
    def wrapper(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            store[key] += time.perf_counter() - t0
    return wrapper


def profile(scene_name, cells, sweeps):
    from cavities import scenes
    from cavities.stepper import Stepper
    sc, params, options, cells, _, _ = scenes.setup(scene_name, cells=cells)
    model = sc.build(sc, sc.domain(cells, options), params, options)
    stepper = Stepper(model, sc.stepper_options(options))
    stepper.run(WARM[scene_name])
    dt = stepper.dt if scene_name == "collapse" else 1e-7
    solver = stepper.solver
    parts = {"coefficients": 0.0, "assembly": 0.0, "lu": 0.0}
    model.update_coefficients = _timed(parts, "coefficients", model.update_coefficients)
    model.equation._prepareLinearSystem = _timed(parts, "assembly", model.equation._prepareLinearSystem)
    solver._solve_ = _timed(parts, "lu", solver._solve_)
    model.update_old()
    model.sweep(dt, solver)  # the first sweep after update_old builds caches
    totals, shares = [], {k: [] for k in (*parts, "rest")}
    for _ in range(sweeps):
        for k in parts:
            parts[k] = 0.0
        t0 = time.perf_counter()
        model.sweep(dt, solver)
        total = time.perf_counter() - t0
        totals.append(total)
        for k in parts:
            shares[k].append(parts[k])
        shares["rest"].append(total - sum(parts.values()))
    return len(model.variables), statistics.median(totals), {k: statistics.median(v) for k, v in shares.items()}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cells", type=int, default=500)
    ap.add_argument("--sweeps", type=int, default=40)
    args = ap.parse_args()
    from cavities.fipy_env import import_fipy_cleanly
    import_fipy_cleanly()
    from cavities import fipy_fast
    fipy_fast.from_environment()
    print(f"N = {args.cells}, median of {args.sweeps} sweeps (ms; share of the sweep)")
    print("| scene | unknowns | sweep | coefficients | matrix + RHS | LU | rest of FiPy's sweep |")
    print("|---|---|---|---|---|---|---|")
    for name in ("formation", "collapse"):
        n_vars, total, parts = profile(name, args.cells, args.sweeps)
        cell = lambda k: f"{1e3 * parts[k]:.2f} ({100 * parts[k] / total:.0f} %)"  # noqa: E731
        print(f"| {name} | {n_vars} | {1e3 * total:.2f} | {cell('coefficients')} | {cell('assembly')} | "
              f"{cell('lu')} | {cell('rest')} |", flush=True)


if __name__ == "__main__":
    main()

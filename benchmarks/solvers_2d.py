"""Whole runs of the gas-liquid scene (2.46)-(2.47) on n x n periodic grids with each linear
solver: wall time, steps and sweeps, GMRES iterations and LU fallbacks of schur-amg, and how far
each solver's final field is from the first's (docs/performance.md, "2D").

    python benchmarks/solvers_2d.py [--runs 32:5e-4 64:2e-4 128:5e-5] [--solvers lu-symmetric schur-amg]
                                    [--rtols 1e-8]

Each run starts from the scene's noise (preset fig2_4: sqrt(Gamma) = 0.0141, 1.8 cells at
128^2) and runs in this process, one after another; ``--rtols`` repeats schur-amg at each GMRES
tolerance."""
import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", nargs="+", default=["32:5e-4", "64:2e-4", "128:5e-5"], help="n:t_end pairs")
    ap.add_argument("--solvers", nargs="+", default=["lu-symmetric", "schur-amg"])
    ap.add_argument("--rtols", nargs="+", type=float, default=[1e-8], help="schur-amg's GMRES tolerances")
    args = ap.parse_args(argv)
    from cavities.fipy_env import import_fipy_cleanly
    import_fipy_cleanly()
    from cavities import runner, solvers
    print(f"{'n^2':>6} {'t_end':>7} {'solver':>22} {'wall s':>7} {'steps':>5} {'sweeps':>6} "
          f"{'GMRES its/solve':>15} {'LU solves':>9} {'max |dphi|':>10}")
    for spec in args.runs:
        n, t_end = int(spec.split(":")[0]), float(spec.split(":")[1])
        first = None
        for name in args.solvers:
            for rtol in (args.rtols if name == "schur-amg" else [None]):
                solver = solvers.default_solver(dim=2, name=name, rtol=rtol)
                t0 = time.perf_counter()
                r = runner.run("gas-liquid", cells=(n, n), t_end=t_end, times=(0.0, t_end), solver=solver,
                               progress=False)
                wall = time.perf_counter() - t0
                final = r["phi_g"][-1]
                first = final if first is None else first
                st = getattr(solver, "stats", None)
                its = f"{st['iterations'] / max(st['solves'] - st['lu_fallbacks'] - st['lu_direct'], 1):.1f}" if st else "-"
                lu = f"{st['lu_fallbacks'] + st['lu_direct']}" if st else "all"
                label = name if rtol is None else f"{name} rtol {rtol:g}"
                print(f"{n:4d}^2 {t_end:7.0e} {label:>22} {wall:7.1f} {r.meta['stats']['steps']:5d} "
                      f"{r.meta['stats']['sweeps']:6d} {its:>15} {lu:>9} {np.abs(final - first).max():10.1e}", flush=True)


if __name__ == "__main__":
    main()

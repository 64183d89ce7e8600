"""Work-precision table for the liquid-solid through-flow scene (Fig 2.5 physics).

For each resolution N and sweep tolerance: wall time, steps, sweeps, cost per
sweep and per step, RMS difference from the Appendix B solution and from the
finest run.  Prints a markdown table (paste into docs/performance.md).

    python benchmarks/liquid_solid.py [--Gamma2 1e-3] [--cells 100,200,500,1000] [--tols 1e-4,1e-6,1e-8]
"""
import argparse
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--Gamma2", type=float, default=1e-3)
    ap.add_argument("--cells", default="100,200,500,1000")
    ap.add_argument("--tols", default="1e-4,1e-6,1e-8")
    ap.add_argument("--t-end", type=float, default=10.0)
    args = ap.parse_args()
    from cavities.fipy_env import import_fipy_cleanly
    import_fipy_cleanly()
    from cavities import runner
    from cavities.analysis.sharp_interface import rms_against_sharp

    cells = [int(c) for c in args.cells.split(",")]
    tols = [float(t) for t in args.tols.split(",")]
    runs = {}
    for n in cells:
        for tol in tols:
            t0 = time.perf_counter()
            r = runner.run("liquid-solid", set_values={"Gamma2": args.Gamma2, "tol": tol}, cells=n,
                           t_end=args.t_end, progress=False)
            wall = time.perf_counter() - t0
            runs[n, tol] = (r, wall)
            print(f"# N={n} tol={tol:g}: {wall:.1f} s", file=sys.stderr, flush=True)
    finest = runs[max(cells), min(tols)][0]
    xf, ff = finest.x, finest["phi"][-1]
    print(f"liquid-solid, Gamma2 = {args.Gamma2:g}, t_end = {args.t_end:g} "
          f"(Fig 2.5 parameters), scipy LU, 2 cores\n")
    print("| N | tol | wall [s] | steps | sweeps | rejected | ms/sweep | ms/step | RMS vs App. B | RMS vs finest |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for (n, tol), (r, wall) in runs.items():
        s = r.meta["stats"]
        e_sharp, _ = rms_against_sharp(r)
        e_fine = float(np.sqrt(np.mean((np.interp(xf, r.x, r["phi"][-1]) - ff) ** 2)))
        print(f"| {n} | {tol:g} | {wall:.1f} | {s['steps']} | {s['sweeps']} | {s['rejected']} | "
              f"{1e3 * wall / s['sweeps']:.0f} | {1e3 * wall / s['steps']:.0f} | {e_sharp:.4f} | "
              f"{e_fine:.2e} |")


if __name__ == "__main__":
    main()

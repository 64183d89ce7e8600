"""Work-precision of Fig 3.4 in the time tolerance: the cavity size at formation over a few
realisations of the noise, for each ``time_rtol`` setting, against the smallest one.

    python benchmarks/fig3_4_tolerance.py [--seeds 5] [--time-rtol 0.1 0.2] [--workers 2]

Each case is a Fig 3.4 run (N = 500, the figure's noise and stop, ``cavities.figures.chapter3.FIG3_4``) with
``time_rtol`` set; runs are cached under benchmarks/out/fig3_4_tolerance/ (delete to re-time).
Columns per D and setting: the mean sweeps and wall time of a run, runs that formed cavities,
the mean and spread (std) over the seeds of the mean cavity size Delta_g, and the mean
|difference| of a seed's size from the same seed at the smallest ``time_rtol`` (the error
the setting costs, to compare with the spread between realisations); likewise the formation
time.
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import numpy as np  # noqa: E402

from cavities.figures.chapter3 import FIG3_4
from cavities.sweep import Case  # noqa: E402
from cavities.sweep import run_sweep  # noqa: E402


def size(result):
    info = result.meta.get("stop_info")
    if result.meta["status"] != "formed" or not info or not info["count"]:
        return float("nan"), float("nan")
    return float(np.mean(info["sizes"])), float(result.meta["stop_time"])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--time-rtol", type=float, nargs="+", default=[0.1, 0.2])
    ap.add_argument("--D", type=float, nargs="+", default=list(FIG3_4["D"]))
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    rtols = sorted(args.time_rtol)
    name = lambda D, k, r: f"D={D:g},seed={k},time_rtol={r:g}"
    cases = [Case(name(D, k, r), "formation", dict(FIG3_4["set_values"], D=D, seed=k, time_rtol=r),
                  cells=FIG3_4["cells"], t_end=FIG3_4["t_end"], times=(0.0,))
             for k in range(args.seeds) for D in args.D for r in rtols]
    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "out", "fig3_4_tolerance")
    res = run_sweep(cases, out, max_workers=args.workers)
    print(f"\n{args.seeds} seeds, {args.workers} run(s) at a time; differences against time_rtol = {rtols[0]:g}\n")
    print("| D | time_rtol | sweeps per run | wall per run [s] | formed | mean Delta_g | std over seeds "
          "| mean abs diff of Delta_g | mean formation time | mean rel diff of formation time |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    total = {r: [0, 0.0] for r in rtols}
    for D in args.D:
        ref = {k: size(res[name(D, k, rtols[0])]) for k in range(args.seeds) if name(D, k, rtols[0]) in res}
        for r in rtols:
            runs = {k: res[name(D, k, r)] for k in range(args.seeds) if name(D, k, r) in res}
            sweeps = [q.meta["stats"]["sweeps"] for q in runs.values()]
            walls = [q.meta["wall_time"] for q in runs.values()]
            total[r][0] += sum(sweeps)
            total[r][1] += sum(walls)
            s = {k: size(q) for k, q in runs.items()}
            ok = [k for k in s if not np.isnan(s[k][0])]
            sizes = [s[k][0] for k in ok]
            dsize = [abs(s[k][0] - ref[k][0]) for k in ok if k in ref and not np.isnan(ref[k][0])]
            dtime = [abs(s[k][1] / ref[k][1] - 1) for k in ok if k in ref and not np.isnan(ref[k][0])]
            f = lambda v, fmt: format(np.mean(v), fmt) if v else "-"
            print(f"| {D:g} | {r:g} | {np.mean(sweeps):.0f} | {np.mean(walls):.1f} | {len(ok)}/{len(runs)} "
                  f"| {f(sizes, '.4f')} | {np.std(sizes) if sizes else float('nan'):.4f} | {f(dsize, '.4f')} "
                  f"| {f([s[k][1] for k in ok], '.4g')} | {f(dtime, '.3f')} |")
    for r in rtols:
        print(f"\ntime_rtol = {r:g}: {total[r][0]} sweeps, {total[r][1]:.0f} s of worker time in all")
    if res.failed:
        print("\nfailed:", ", ".join(sorted(res.failed)))


if __name__ == "__main__":
    main()

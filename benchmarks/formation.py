"""Work-precision table of the formation scene (Fig 3.1 run): wall time against accuracy,
for the resolution N and the time integrator and tolerance, first and second order side by
side.

    python benchmarks/formation.py [--workers 2] [--cells 250 500 1000] [--t-end 1]
        [--settings 2:0.024 2:0.012 2:0.003 1:0.1 1:0.025]

Runs are cached under benchmarks/out/formation/ (delete to re-time).  Columns: wall time,
steps, sweeps, rejected steps; the growth-rate error of the linear stage against the linear
stability analysis (a separate run of the same setting with noise 1e-7,
``benchmarks/growth_rate.py``; mean over the modes within 10 % of the fastest); the discrete
free energy at t_end; at t = 0.008 and at t_end: number of cavities, mean cavity size
Delta_g and the packing's solid fraction; the differences are against the finest N at the
default setting (BDF2, time_rtol 0.006).  Times of runs made while another job shared the
machine are not comparable between rows (the table says how many ran at once).
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import numpy as np  # noqa: E402

from cavities.analysis import diagnostics  # noqa: E402
from cavities.sweep import Case  # noqa: E402
from cavities.parameters import Parameters  # noqa: E402
from cavities.scenes import SCENES  # noqa: E402
from cavities.sweep import run_sweep  # noqa: E402
from growth_rate import measure as growth_rate_error  # noqa: E402

TIMES = (0.0, 0.004, 0.006, 0.008)


def summary(result, i):
    p = Parameters(**result.meta["parameters"])
    snap = {k: result[k][i] for k in ("phi_g", "phi", "d", "sigma")}
    d = diagnostics.diagnose(result.x, snap, p)
    sizes = [r.size for r in d.regions if r.kind == "cavity"]
    return len(sizes), (float(np.mean(sizes)) if sizes else float("nan")), d.packing_phi_s


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", type=int, nargs="*", default=[250, 500, 1000])
    ap.add_argument("--settings", nargs="*", default=["2:0.024", "2:0.012", "2:0.003", "1:0.1", "1:0.025"],
                    help="extra ORDER:TIME_RTOL settings, run at N = 500")
    ap.add_argument("--t-end", type=float, default=1.0)
    ap.add_argument("--workers", type=int, default=1)
    args = ap.parse_args(argv)
    times = TIMES + (args.t_end,)
    cases = [Case(f"N={n}", "formation", {}, cells=n, t_end=args.t_end, times=times) for n in args.cells]
    settings = [(int(o), float(r)) for o, r in (s.split(":") for s in args.settings)]
    cases += [Case(f"N=500,time_order={o},time_rtol={r:g}", "formation", {"time_order": o, "time_rtol": r},
                   cells=500, t_end=args.t_end, times=times) for o, r in settings]
    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "out", "formation")
    res = run_sweep(cases, out, max_workers=args.workers)
    finest = res[f"N={max(args.cells)}"]
    ref = {i: summary(finest, i) for i in (3, 4)}
    print(f"\n{args.workers} run(s) at a time\n")
    print("| run | wall [s] | steps | sweeps | rejected | growth-rate error | F(t_end) "
          "| t=0.008: cavities, mean Delta_g, phi_s packing "
          "| t_end: cavities, mean Delta_g, phi_s packing | diff from finest at t_end (size, phi_s) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for c in cases:
        r = res.get(c.name)
        if r is None:
            print(f"| {c.name} | failed: {res.failed.get(c.name)} |")
            continue
        st = r.meta["stats"]
        a, b = summary(r, 3), summary(r, 4)
        o = SCENES["formation"].stepper_options(r.meta["options"])  # the setting, defaults resolved
        growth = growth_rate_error(o.time_order, o.time_rtol, c.cells)[0]
        print(f"| {c.name} | {r.meta['wall_time']:.0f} | {st['steps']} | {st['sweeps']} | {st['rejected']} "
              f"| {100 * growth:.2f} % | {r.series['energy'][-1]:.7f} "
              f"| {a[0]}, {a[1]:.4f}, {a[2]:.4f} | {b[0]}, {b[1]:.4f}, {b[2]:.4f} "
              f"| {abs(b[1] - ref[4][1]):.4f}, {abs(b[2] - ref[4][2]):.4f} |")


if __name__ == "__main__":
    main()

"""Work-precision table of the collapse scene (Fig 4.2 run): wall time against the
difference from the finest run, for the number of cells and the sweep tolerance.

    python benchmarks/collapse.py [--workers 2] [--cells 250 500 1000] [--tols 1e-4 1e-6]

Runs are cached under benchmarks/out/collapse/ (delete to re-time).  Columns: wall time,
steps, sweeps, rejected steps; delta_1, delta_2, sigma_plat and the pre-invasion slope of
:func:`cavities.analysis.collapse_diagnostics.diagnose_collapse`; the largest difference of
sigma bar(delta) from the finest run (more cells, default tolerance) over all snapshots and
over the plateau.  The extra tolerances run at 500 cells.  Times of runs made while another
job shared the machine are not comparable between rows (the table says how many ran at once).
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import numpy as np  # noqa: E402

from cavities.analysis import collapse_diagnostics as cd  # noqa: E402
from cavities.analysis.collapse_summary import plateau_mask, pre_invasion_slope  # noqa: E402
from cavities.sweep import Case  # noqa: E402
from cavities.sweep import run_sweep  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", type=int, nargs="*", default=[250, 500, 1000])
    ap.add_argument("--tols", type=float, nargs="*", default=[1e-4, 1e-6],
                    help="extra sweep tolerances (default 1e-5), run at 500 cells")
    ap.add_argument("--delta-star", type=float, default=0.3)
    ap.add_argument("--workers", type=int, default=1)
    args = ap.parse_args(argv)
    base = {"delta_star": args.delta_star}
    cases = [Case(f"N={n}", "collapse", dict(base), cells=n) for n in args.cells]
    cases += [Case(f"N=500,tol={t:g}", "collapse", dict(base, tol=t), cells=500) for t in args.tols]
    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "out", "collapse")
    # the 500-cell run at delta* = 0.3 is the committed Fig 4.2 run: reused, with its wall time
    share = [os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "figures", "data", "fig4_2")]
    res = run_sweep(cases, out, max_workers=args.workers, share=share)
    finest = cd.diagnose_collapse(res[f"N={max(args.cells)}"])
    d_ref, s_ref = finest.column("delta"), finest.column("sigma_bar")
    plat = plateau_mask(finest)
    print(f"\n{args.workers} run(s) at a time, delta* = {args.delta_star:g}\n")
    print("| run | wall [s] | steps | sweeps | rejected | delta_1 | delta_2 | sigma_plat | pre slope "
          "| max diff sigma bar (all, plateau) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for c in cases:
        r = res.get(c.name)
        if r is None or r.meta.get("status") == "failed":
            print(f"| {c.name} | failed: {res.failed.get(c.name)} |")
            continue
        st = r.meta["stats"]
        g = cd.diagnose_collapse(r)
        diff = np.abs(np.interp(d_ref, g.column("delta"), g.column("sigma_bar")) - s_ref)
        print(f"| {c.name} | {r.meta['wall_time']:.0f} | {st['steps']} | {st['sweeps']} | {st['rejected']} "
              f"| {g.delta_1:.4f} | {g.delta_2:.4f} | {g.sigma_plat:.4f} | {pre_invasion_slope(g):.2f} "
              f"| {diff.max():.2e}, {diff[plat].max() if plat.any() else float('nan'):.2e} |")


if __name__ == "__main__":
    main()

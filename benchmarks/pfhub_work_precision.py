"""PFHub 1a work-precision: the benchmark (``benchmarks/pfhub_bm1.py``) at several time_rtol,
F at t = 1, 10, 100, 1000, 10^4 against the tightest run's and the wall time of each.

    python benchmarks/pfhub_work_precision.py --time-rtol 0.05 0.02 0.01 0.005 0.002 --out DIR
    python benchmarks/pfhub_work_precision.py --t-end 10 --time-rtol 0.05 0.01 0.002 0.0005 --out DIR

Each run is its own process, one after the other (run them on an idle machine: the wall times
are the table's point), into ``DIR/rtol=<value>/``; a run already there with the same settings
is read, not repeated, so the table can be extended one tolerance at a time.  Writes
``DIR/work_precision.md`` and ``.json``.  The "converged" column is the tightest run's; its own
error is of the order of the difference between it and the next tightest (the table shows both).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
BENCHMARK = os.path.join(HERE, "pfhub_bm1.py")


def run_one(rtol, out, t_end, cells, extra=()):
    """Run the benchmark at ``rtol`` into ``out`` unless a run with these settings is there;
    return its summary."""
    path = os.path.join(out, "summary.json")
    if os.path.exists(path):
        s = json.load(open(path))
        if s.get("time_rtol") == rtol and s.get("t_end") == t_end and s.get("cells") == cells:
            return s
    cmd = [sys.executable, BENCHMARK, "--time-rtol", repr(rtol), "--t-end", repr(t_end), "--cells", str(cells),
           "--out", out, *extra]
    subprocess.run(cmd, check=True)
    return json.load(open(path))


def table(summaries):
    """Markdown rows: per run its cost and F at each report time with its relative difference
    from the tightest run's."""
    ref = min(summaries, key=lambda s: s["time_rtol"])
    times = list(ref["F"])
    head = ["time_rtol", "steps", "sweeps", "rejected", "wall s"] + [f"F({t})" for t in times]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for s in sorted(summaries, key=lambda s: -s["time_rtol"]):
        cells = [f"{s['time_rtol']:g}", str(s["steps"]), str(s["sweeps"]), str(s["rejected"]), f"{s['wall_time']:.0f}"]
        for t in times:
            F, F_ref = s["F"].get(t), ref["F"][t]
            if F is None:
                cells.append("-")
            elif s is ref:
                cells.append(f"{F:.4f} (converged)")
            else:
                cells.append(f"{F:.4f} ({100 * (F / F_ref - 1):+.3f} %)")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--time-rtol", nargs="+", type=float, required=True)
    ap.add_argument("--t-end", type=float, default=10000.0)
    ap.add_argument("--cells", type=int, default=200)
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    if len(args.time_rtol) < 2:
        ap.error("--time-rtol: give at least two tolerances (the tightest is the reference)")
    os.makedirs(args.out, exist_ok=True)
    summaries = [run_one(r, os.path.join(args.out, f"rtol={r:g}"), args.t_end, args.cells) for r in args.time_rtol]
    text = (f"PFHub 1a, {args.cells}^2 cells, to t = {args.t_end:g}: F at the report times (the steps land on "
            f"them) against the tightest run (time_rtol {min(args.time_rtol):g}).\n\n" + table(summaries) + "\n")
    with open(os.path.join(args.out, "work_precision.md"), "w") as fh:
        fh.write(text)
    with open(os.path.join(args.out, "work_precision.json"), "w") as fh:
        json.dump([{k: s[k] for k in ("time_rtol", "steps", "sweeps", "rejected", "wall_time", "F", "F_end")}
                   for s in summaries], fh, indent=2)
    print(text)


if __name__ == "__main__":
    main()

"""Regenerate the computed figures of thesis Chapter 2 (Figs 2.4, 2.5, 2.6).

    python runs/chapter2.py            # default resolution, into figures/
    python runs/chapter2.py --quick    # low-resolution preview, into figures/quick/

Each case is cached under figures/data/ (or figures/quick/data/) and reused;
delete a case's folder to recompute it.  Fig 2.2 (a ternary plot of the mixing
energy) belongs to the semi-analytic models and is not computed here yet.
"""
import argparse
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from cavities.cli import _import_fipy_cleanly  # noqa: E402

CHAPTER2 = ("fig2_4", "fig2_5", "fig2_6")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="low-resolution preview")
    ap.add_argument("--out", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "figures"))
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args(argv)
    _import_fipy_cleanly()
    from cavities import figures
    for fig_id in CHAPTER2:
        t0 = time.perf_counter()
        png = figures.make(fig_id, args.out, quick=args.quick, progress=not args.quiet)
        print(f"{fig_id}: {os.path.relpath(png)} ({time.perf_counter() - t0:.1f} s)", flush=True)


if __name__ == "__main__":
    main()

"""``runs/chapterN.py``: the computed figures of each chapter and the command line that makes them."""
from __future__ import annotations

import os
import sys

from ..cli_options import add_figure_options
from ..parameters import ParameterError
from . import pipeline
from .pipeline import AnalyticFigure, check_formats, compute_together, make



#: the computed figures of each chapter, in the order ``runs/chapterN.py`` makes them
CHAPTERS = {
    2: ("fig2_2", "fig2_4", "fig2_5", "fig2_6"),
    3: ("fig3_1", "fig3_2", "fig3_3", "fig3_4", "fig3_4_lsa", "fig3_6", "fig3_7", "fig3_8"),
    4: ("fig4_2", "fig4_3", "fig4_4", "fig4_5", "fig4_6", "fig4_7", "fig4_9"),
    5: ("fig5_6", "fig5_7", "fig5_8", "fig5_9"),
    6: ("fig2d_spinodal", "fig2d_injection", "fig2d_soft_injection"),  # beyond the thesis, in 2D: Fig 2.4; §6.1.1's injection
}


def chapter_main(chapter, argv=None, out=None):
    """The body of ``runs/chapterN.py``: make each figure of the chapter
    (``--quick``, ``--out`` (default: the repository's figures/), ``--quiet``, ``--only``, ``--cases``,
    ``--workers`` or ``--scheduler``, ``--format``)."""
    import argparse
    import time
    fig_ids = CHAPTERS[chapter]
    ap = argparse.ArgumentParser(
        description=f"Regenerate the computed figures of thesis Chapter {chapter}: {', '.join(fig_ids)}.")
    add_figure_options(ap, out)
    ap.add_argument("--only", nargs="*", metavar="ID", help="only these figures")
    args = ap.parse_args(argv)
    try:
        check_formats(args.format)
    except ParameterError as err:
        ap.error(str(err))
    if args.workers is not None and args.workers < 1:
        ap.error(f"--workers {args.workers}: allowed range is a whole number >= 1")
    if args.workers is not None and args.scheduler is not None:
        ap.error("--workers and --scheduler exclude each other (local:N sets the workers of a local Dask cluster)")
    for fig_id in args.only or fig_ids:
        if fig_id not in fig_ids:
            ap.error(f"figure {fig_id!r} is not one of {', '.join(fig_ids)}")
    if args.cases and len(args.only or ()) != 1:
        ap.error("--cases needs exactly one figure in --only")
    from ..sweep import scheduler_executor
    try:
        with scheduler_executor(args.scheduler) as executor:
            _make_chapter(args, fig_ids, executor)
    except ParameterError as err:
        ap.exit(2, f"{ap.prog}: error: {err}\n")


def _make_chapter(args, fig_ids, executor):
    import time
    total = time.perf_counter()
    chosen = args.only or fig_ids
    failed = {}
    if not args.cases and sum(not isinstance(pipeline.FIGURES[i], AnalyticFigure) for i in chosen) > 1:
        # all the figures' runs first, on one pool; then each figure is plotted from the cache
        failed = compute_together(chosen, args.out, quick=args.quick, progress=not args.quiet,
                                  workers=args.workers, executor=executor)
        print(f"runs of {', '.join(i for i in chosen if not isinstance(pipeline.FIGURES[i], AnalyticFigure))}: "
              f"{time.perf_counter() - total:.1f} s", flush=True)
    for fig_id in chosen:
        if fig_id in failed:
            print(f"{fig_id}: not plotted: {failed[fig_id]}", file=sys.stderr, flush=True)
            continue
        t0 = time.perf_counter()
        png = make(fig_id, args.out, quick=args.quick, progress=not args.quiet, cases=args.cases,
                   workers=args.workers, formats=args.format, executor=executor)
        print(f"{fig_id}: {os.path.relpath(png)} ({time.perf_counter() - t0:.1f} s)", flush=True)
    print(f"total {time.perf_counter() - total:.1f} s", flush=True)
    if failed:
        raise next(iter(failed.values()))

"""Command-line options shared by ``cavities`` (:mod:`cavities.cli`) and ``runs/chapterN.py``
(:mod:`cavities.figures.chapters`), in a module of their own so that neither imports the other."""
from __future__ import annotations

import os


def parse_value(text):
    """A command-line value: None/null, true/false, an int, a float, or else the text itself."""
    low = text.strip().lower()
    if low in ("none", "null"):
        return None
    if low in ("true", "false"):
        return low == "true"
    try:
        return int(text) if low.lstrip("+-").isdigit() else float(text)
    except ValueError:
        return text


def default_figures_dir():
    """Where figures and their data live by default: the repository's ``figures/`` when the
    package runs from a clone (an editable install), whatever the current folder; otherwise
    ``./figures``."""
    repo = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    here = os.path.join(repo, "figures")
    if os.path.isfile(os.path.join(repo, "setup.cfg")) and os.path.isdir(here):
        return here
    return "figures"


def out_help(default):
    return (f"folder of the figures and their data (default: {default}; with --quick its quick/ "
            "subfolder)")


def add_figure_options(ap, out=None):
    """The options of making figures, shared by ``cavities figure`` and ``runs/chapterN.py``."""
    out = out or default_figures_dir()
    ap.add_argument("--quick", action="store_true", help="low-resolution preview, into <out>/quick/")
    ap.add_argument("--out", default=out, help=out_help(out))
    ap.add_argument("--quiet", action="store_true", help="no progress lines")
    ap.add_argument("--cases", nargs="+", metavar="PATTERN",
                    help="compute only the cases whose names match these shell patterns (e.g. 'a:D=0.35,*'); "
                         "plot from all the figure's cases on disk")
    ap.add_argument("--workers", type=int, metavar="N",
                    help="processes for the simulation sweeps (default: one per core)")
    add_scheduler_option(ap)
    ap.add_argument("--format", nargs="+", default=[], metavar="FMT",
                    help="also write the figure as pdf and/or svg (the PNG is always written)")


def add_scheduler_option(ap):
    ap.add_argument("--scheduler", metavar="ADDRESS",
                    help="run the cases on Dask: local:N (a local cluster of N single-threaded worker "
                         "processes) or a running scheduler's address (tcp://host:8786; its workers must "
                         "import cavities and see --out); default: a local process pool (docs/sweeps.md)")

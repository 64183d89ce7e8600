"""Regenerate the computed figures of thesis Chapter 5 (Figs 5.6-5.9: extended toy model).

    python runs/chapter5.py            # default resolution, into figures/
    python runs/chapter5.py --quick    # low-resolution preview, into figures/quick/
    python runs/chapter5.py --only fig5_6

Each simulation case is cached under figures/data/ (or figures/quick/data/) and
reused; delete a case's folder to recompute it.  ``cavities replot ID`` re-plots
a figure from its saved data alone.
"""

import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from cavities.fipy_env import import_fipy_cleanly  # noqa: E402

if __name__ == "__main__":
    import_fipy_cleanly()
    from cavities import figures
    figures.chapter_main(5, out=os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "figures"))

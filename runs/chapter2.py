"""Regenerate the computed figures of thesis Chapter 2 (Figs 2.2, 2.4, 2.5, 2.6).

    python runs/chapter2.py            # default resolution, into figures/
    python runs/chapter2.py --quick    # low-resolution preview, into figures/quick/
    python runs/chapter2.py --only fig2_5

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
    figures.chapter_main(2, out=os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "figures"))

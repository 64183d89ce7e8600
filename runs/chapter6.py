"""Figures beyond the thesis, in 2D: Fig 2.4's gas-liquid separation on a periodic square
(fig2d_spinodal, 256^2, about 7 min on one core) and its §6.1.1 future work, injection into a
rigid medium (fig2d_injection, 7 runs at 64^2, about 6 min).

    python runs/chapter6.py            # default resolution, into figures/
    python runs/chapter6.py --quick    # low-resolution preview, into figures/quick/
    python runs/chapter6.py --only fig2d_injection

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
    figures.chapter_main(6, out=os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "figures"))

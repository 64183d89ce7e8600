"""Regenerate the computed figures of thesis Chapter 4: Figs 4.2, 4.3, 4.4, 4.7 (phase-field
simulations of the ``collapse`` scene, ``cavities/figures/chapter4.py``) and Figs 4.5, 4.6, 4.9
(reduced and toy models).  The full simulation figures take hours (fig4_7: ~100 runs).

    python runs/chapter4.py            # default resolution, into figures/
    python runs/chapter4.py --quick    # low-resolution preview, into figures/quick/
    python runs/chapter4.py --only fig4_5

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
    figures.chapter_main(4, out=os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "figures"))

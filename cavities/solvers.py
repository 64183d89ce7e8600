"""The linear solvers of the sweeps (the place for the 2D solvers): direct LU, FiPy's, with
the triplet matrix of :mod:`cavities.fipy_fast` when the faster builds are on."""
from __future__ import annotations

import fipy as fp

from . import fipy_fast


def default_solver(stock=False):
    """Direct LU (FIPY_NOTES: fastest in 1D).  The tolerance is absolute and tiny:
    FiPy's default RHS-relative tolerance can skip the solve and stall sweeps.
    ``stock``: FiPy's own LinearLUSolver and matrix class, with the same settings
    (for comparisons)."""
    solver = fp.LinearLUSolver if stock else fipy_fast.LinearLUSolver
    return solver(tolerance=1e-12, criterion="unscaled", iterations=3)

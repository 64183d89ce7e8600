"""The linear solvers of the sweeps (the place for the 2D solvers): direct LU, FiPy's, with
the triplet matrix of :mod:`cavities.fipy_fast` when the faster builds are on."""
from __future__ import annotations

import fipy as fp

from . import fipy_fast
from .parameters import ParameterError


#: the linear solvers by name (``--solver``): "lu", FiPy's LU (COLAMD ordering, partial
#: pivoting; the 1D default), and "lu-symmetric", LU with a minimum-degree ordering of A^T + A
#: and diagonal pivots (the 2D default: about 3x faster there, docs/performance.md)
SOLVERS = ("lu", "lu-symmetric")


def default_solver(stock=False, dim=1, name=None):
    """The sweeps' linear solver: ``name`` from :data:`SOLVERS`, by default "lu" on a 1D mesh
    and "lu-symmetric" on a mesh of higher dimension.  The tolerance is absolute and tiny:
    FiPy's default RHS-relative tolerance can skip the solve and stall sweeps.  ``stock``:
    FiPy's own LinearLUSolver and matrix class, with the same settings (for comparisons)."""
    name = name or ("lu" if dim == 1 else "lu-symmetric")
    if name not in SOLVERS:
        raise ParameterError(f"solver = {name!r} is not allowed; allowed: {', '.join(SOLVERS)}")
    if stock:
        solver = fp.LinearLUSolver
    else:
        solver = fipy_fast.LinearLUSolver if name == "lu" else fipy_fast.SymmetricOrderLUSolver
    return solver(tolerance=1e-12, criterion="unscaled", iterations=3)

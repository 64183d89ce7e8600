"""The linear solvers of the sweeps (the place for the 2D solvers): direct LU, FiPy's, with
the triplet matrix of :mod:`cavities.fipy_fast` when the faster builds are on."""
from __future__ import annotations

import fipy as fp

from . import fipy_fast
from .parameters import ParameterError, Range, check

#: the allowed GMRES tolerances of "schur-amg" (``solver_rtol``, relative to the right-hand side)
SOLVER_RTOL_RANGE = Range(1e-14, 1e-4)


#: the linear solvers by name (``--solver``): "lu", FiPy's LU (COLAMD ordering, partial
#: pivoting; the 1D default), and "lu-symmetric", LU with a minimum-degree ordering of A^T + A
#: and diagonal pivots (the 2D default: about 3x faster there, docs/performance.md), and
#: "schur-amg", GMRES on the Schur complement of a coupled Cahn-Hilliard pair with a factored
#: AMG preconditioner (:class:`cavities.fipy_fast.SchurAMGSolver`; 2D pairs only, LU otherwise)
SOLVERS = ("lu", "lu-symmetric", "schur-amg")


#: from this many cells on, a 2D run's default is "schur-amg" (the gas-liquid scene, whole short
#: runs, 2026-12-21: a tie at 64^2, 9.6 s against lu-symmetric's 10.0 s; at 128^2 11.8 s against
#: 40.5 s; docs/performance.md, "2D")
AMG_FROM_CELLS = 100 * 100


def default_solver(stock=False, dim=1, name=None, cells=None, rtol=None):
    """The sweeps' linear solver: ``name`` from :data:`SOLVERS`, by default "lu" on a 1D mesh,
    and on a mesh of higher dimension "lu-symmetric", or "schur-amg" from :data:`AMG_FROM_CELLS`
    ``cells`` on (it solves a coupled Cahn-Hilliard pair; any other system goes to LU).  The tolerance is absolute and tiny:
    FiPy's default RHS-relative tolerance can skip the solve and stall sweeps.  ``stock``:
    FiPy's own LinearLUSolver and matrix class, with the same settings (for comparisons).
    ``rtol``: GMRES's relative tolerance for "schur-amg" (default
    :attr:`~cavities.fipy_fast.SchurAMGSolver.rtol`, 1e-8; docs/performance.md, "2D", for what
    it costs and changes); refused for the direct solvers."""
    if name is None:
        name = "lu" if dim == 1 else ("schur-amg" if cells is not None and cells >= AMG_FROM_CELLS else "lu-symmetric")
    if name not in SOLVERS:
        raise ParameterError(f"solver = {name!r} is not allowed; allowed: {', '.join(SOLVERS)}")
    if rtol is not None:
        if name != "schur-amg":
            raise ParameterError(f"solver_rtol is for the iterative solver schur-amg, not {name!r}")
        check("solver_rtol", rtol, SOLVER_RTOL_RANGE)
    if stock:
        solver = fp.LinearLUSolver
    else:
        solver = {"lu": fipy_fast.LinearLUSolver, "lu-symmetric": fipy_fast.SymmetricOrderLUSolver,
                  "schur-amg": fipy_fast.SchurAMGSolver}[name]
    solver = solver(tolerance=1e-12, criterion="unscaled", iterations=3)
    if rtol is not None and not stock:
        solver.rtol = float(rtol)
    return solver

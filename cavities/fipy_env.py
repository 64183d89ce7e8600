"""FiPy's import: FiPy parses ``sys.argv`` (``--petsc``, ``--inline``, ...) and reads
FIPY_SOLVERS when it is first imported, so every entry point imports it here first, with
its own arguments hidden and the direct scipy solvers chosen unless the environment says
otherwise.  No FiPy import at module level: importing this module costs nothing."""
from __future__ import annotations

import os
import sys

#: the environment FiPy is imported with unless already set (one thread per process: the
#: sweeps run one process per core)
FIPY_ENVIRONMENT = {"FIPY_SOLVERS": "scipy", "OMP_NUM_THREADS": "1"}


def import_fipy_cleanly():
    """Import FiPy with :data:`FIPY_ENVIRONMENT` as defaults and without the caller's argv."""
    for k, v in FIPY_ENVIRONMENT.items():
        os.environ.setdefault(k, v)
    argv, sys.argv = sys.argv, sys.argv[:1]
    try:
        import fipy  # noqa: F401
    finally:
        sys.argv = argv

import os
import sys

os.environ.setdefault("FIPY_SOLVERS", "scipy")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MPLBACKEND", "Agg")
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

# FiPy's faster builds for the tests that build models themselves (the runner switches them
# on for runs), unless CAVITIES_FIPY=stock asks for FiPy's own code (CI runs a subset so)
from cavities.fipy_env import import_fipy_cleanly  # noqa: E402

import_fipy_cleanly()  # FiPy reads sys.argv on import: not pytest's
from cavities import fipy_fast  # noqa: E402

fipy_fast.from_environment()

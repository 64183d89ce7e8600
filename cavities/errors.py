"""The errors a run raises: :class:`RunFailed` (the step control gave up; the runner saves
what was computed first), :class:`InadmissibleState` (a state outside the model's domain,
which the stepper answers with a smaller step) and :class:`NoConvergence` (Newton sweeps that
did not converge; also answered with a smaller step).  No FiPy here: the sweeps and figures
catch these without loading it."""
from __future__ import annotations

class RunFailed(RuntimeError):
    """Repeated step failure; ``t`` is the time reached."""

    def __init__(self, message, t):
        super().__init__(message)
        self.t = t


class InadmissibleState(RuntimeError):
    """A state outside the model's domain (a fraction outside (0, 1), a non-finite value)."""


class NoConvergence(RuntimeError):
    """Newton sweeps that did not converge within the step's allowed sweeps."""

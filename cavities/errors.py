"""The errors a run raises: :class:`RunFailed` (the step control gave up; the runner saves
what was computed first) and :class:`StepRejected`, the attempts the stepper answers with a
smaller step: :class:`InadmissibleState` (a state outside the model's domain) and
:class:`NoConvergence` (Newton sweeps that did not converge), with the subclasses the step
control reads (:class:`TimeErrorTooLarge`).  Each rejection carries ``reason``, its category
without the numbers (the step statistics count by it), while its message keeps the numbers that
explain it.  No FiPy here: the sweeps and figures catch these without loading it."""
from __future__ import annotations


class RunFailed(RuntimeError):
    """Repeated step failure; ``t`` is the time reached."""

    def __init__(self, message, t):
        super().__init__(message)
        self.t = t


class StepRejected(RuntimeError):
    """A step attempt that failed and is retried with a smaller step.  ``reason`` is the
    category the step statistics count (no numbers in it); the message says what happened."""

    reason = "step rejected"

    def __init__(self, message, reason=None):
        super().__init__(message)
        if reason is not None:
            self.reason = reason


class InadmissibleState(StepRejected):
    """A state outside the model's domain (a fraction outside (0, 1), a non-finite value)."""

    reason = "inadmissible state"


class NoConvergence(StepRejected):
    """Newton sweeps that did not converge within the step's allowed sweeps."""

    reason = "no convergence in max_sweeps sweeps"


class TimeErrorTooLarge(NoConvergence):
    """The step's estimated local time error is above what ``time_rtol`` allows: the retry's
    step follows from the error (``Stepper._error_step_factor``), not from the plain shrink."""

    reason = "time error > 1"


class ChangeTooLarge(NoConvergence):
    """The step changed a field by more than ``max_change``."""

    reason = "change per step > max_change"


class StepTooSmall(NoConvergence):
    """The step that converged is below ``dt_min``."""

    reason = "dt below dt_min"

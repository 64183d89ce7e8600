"""The contract between a model and what runs it, written down: :class:`SteppedModel` is every
call the stepper (:class:`cavities.stepper.Stepper`) makes, :class:`RecordedModel` adds what the
trackers and the runner read.  The FiPy models (:class:`cavities.models.Model` and its
subclasses) satisfy both (tested); a model with hand-assembled blocks (the 2D solid) need only
provide these methods to be stepped, checkpointed and recorded like the others.  No FiPy here."""
from __future__ import annotations

from typing import Any, Dict, Mapping, Optional, Protocol, Sequence, runtime_checkable

import numpy as np


@runtime_checkable
class SteppedModel(Protocol):
    """A model the stepper can advance: its state, one Newton sweep, the time discretisation
    and the tests a step must pass."""

    def get_state(self) -> Dict[str, np.ndarray]:
        """Every unknown's values (a copy): what a rejected step goes back to, a checkpoint keeps."""

    def set_state(self, state: Mapping[str, np.ndarray], old: bool = True) -> None:
        """Set the unknowns (``old``: also as the previous time level)."""

    def set_time(self, t: float, dt: float = 0.0) -> None:
        """The time the next sweeps step to, from t - dt (dt = 0: reset to an accepted time)."""

    def set_history(self, weight: float, c: float = 0.0, older: Optional[Mapping[str, np.ndarray]] = None,
                    dt: Optional[float] = None, dt_old: Optional[float] = None) -> None:
        """The time discretisation of the next attempt: transient terms weight (u - u_n)/dt minus
        c (u_n - u_{n-1})/dt (backward Euler: 1, 0; BDF2: see :meth:`cavities.models.Model.set_history`)."""

    def update_old(self) -> None:
        """Take the current state as the previous time level."""

    def sweep(self, dt: float, solver: Any) -> float:
        """One Newton sweep of the coupled equations at step dt; returns the residual."""

    def check_admissible(self) -> None:
        """Raise :class:`~cavities.errors.InadmissibleState` for a state outside the model's domain."""

    def evolved_values(self) -> Dict[str, np.ndarray]:
        """The evolved fields' values (the Newton updates and the time error are measured on them)."""

    def limited_fields(self) -> Sequence[str]:
        """The evolved fields whose change per step is limited and error-controlled."""

    def crossed_switch(self, before: Mapping[str, np.ndarray]) -> bool:
        """Whether the step from ``before`` crossed a non-smooth switch of the model (BDF2 may
        restart there)."""


@runtime_checkable
class RecordedModel(SteppedModel, Protocol):
    """A model the trackers and the runner can record: its output fields, conserved totals and
    the terms of its energy balance dF/dt = -dissipation + boundary power."""

    params: Any

    def fields(self) -> Dict[str, np.ndarray]:
        """The output fields of a snapshot (cell arrays by name)."""

    def totals(self) -> Dict[str, float]:
        """Domain integrals of the conserved quantities (and what a snapshot must note)."""

    def static_fields(self) -> Dict[str, np.ndarray]:
        """Cell arrays that do not change during a run (saved once with the geometry)."""

    def energy(self) -> float:
        """The discrete free energy of the current state."""

    def dissipation(self) -> float:
        """The rate at which the fluxes dissipate the energy (non-negative)."""

    def boundary_power(self) -> float:
        """The rate at which the boundaries do work on the system."""

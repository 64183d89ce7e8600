"""Time stepping: Newton sweeps, adaptive steps and retries (trackers: :mod:`cavities.trackers`).

One step: remember the state, tell the model the time it steps to
(``model.set_time(t + dt, dt)``, for time-dependent coefficients such as a moving
piston; ``set_time(t)`` again after a rejection), sweep the coupled equations until the Newton
update of the evolved fields falls below ``tol`` (max norm), reject the step
(halve dt and retry) when the sweeps do not converge, the state leaves (0, 1)
or turns non-finite, or the step changes a field by more than ``max_change``.
After an accepted step dt grows when few sweeps were needed and shrinks when
many were.  ``max_failures`` rejections in a row stop the run with
:class:`RunFailed`; the caller (``cavities.runner``) saves what was computed.

Trackers (:mod:`cavities.trackers`) see the run after every accepted step.
"""
from __future__ import annotations

import math
import re
import time
from dataclasses import asdict, dataclass, field, replace
from typing import Dict, List, Optional, Sequence

import numpy as np

from .contract import SteppedModel
from .errors import (ChangeTooLarge, InadmissibleState, NoConvergence, RunFailed, StepRejected, StepTooSmall,
                     TimeErrorTooLarge)
from .parameters import POSITIVE, Range, check
from .trackers import Tracker
from .solvers import default_solver


#: A step whose Newton sweeps converged on its last allowed attempt, after a time-error
#: rejection, is accepted when its time error is at most this.  Near a non-smooth event (damage
#: switching on as cavities open) the predictor's error estimate can stop falling with dt: four
#: of the 400 Fig 3.4 runs sat at 1.01-1.07 over their last 11 attempts, while dt fell by 4x,
#: and failed.  No run that succeeds otherwise is changed (a step on its last attempt with an
#: error above 1 failed the run); such steps are counted in ``Stats.over_time_error``.
LAST_ATTEMPT_TIME_ERROR = 2.0

#: The step factor after a time-error test aims at this error (a safety factor below 1).
#: The error is measured relative to the step's own change, so it is of first order in dt
#: (about s dt / (2 time_rtol) for a mode growing at rate s); see ``_error_step_factor``.
ERROR_TARGET = 0.7


@dataclass(frozen=True)
class StepperOptions:
    """Step control.  ``tol`` is the sweep tolerance (max-norm of the Newton update)."""

    dt0: float = 1e-6
    dt_min: float = 1e-13
    dt_max: float = 1.0
    tol: float = 1e-6
    max_sweeps: int = 8
    easy_sweeps: int = 4
    hard_sweeps: int = 6
    grow: float = 1.5
    shrink: float = 0.5
    max_change: float = 0.5
    max_failures: int = 12
    predictor: bool = True
    #: relative time-accuracy control (None: off).  The local error of backward
    #: Euler, estimated from the predictor, must stay below ``time_rtol`` times the
    #: step's own change (plus ``time_atol``): for a mode growing at rate s, backward
    #: Euler's error is s dt / (2 time_rtol), so the steps settle at s dt = 2 ERROR_TARGET
    #: time_rtol (1.4 time_rtol), whatever the mode's amplitude.
    time_rtol: Optional[float] = None
    time_atol: float = 1e-13
    #: halve a sweep's update while it leaves the admissible set (instead of rejecting the step)
    damping: bool = False
    #: 1: backward Euler; 2: variable-step BDF2 (backward Euler for the first two steps and after
    #: a restart; see ``Stepper._order``)
    time_order: int = 1
    #: BDF2 only: take a backward Euler step after a step in which a cell crossed a switch of
    #: the model (J = 1).  Off by default: on the Fig 3.1 run it doubled the sweeps (2464
    #: against 1150 at time_rtol 0.008) for the same energy law; the error estimate already
    #: shrinks the steps across the switch (docs/numerics.md)
    restart_on_switch: bool = False

    def __post_init__(self):
        check("dt0", self.dt0, POSITIVE)
        check("dt_min", self.dt_min, POSITIVE)
        check("dt_max", self.dt_max, Range(self.dt_min, math.inf))
        check("tol", self.tol, Range(1e-15, 1e-1))
        check("max_sweeps", self.max_sweeps, Range(1, 100, integer=True))
        check("grow", self.grow, Range(1.0, 10.0))
        check("shrink", self.shrink, Range(0.01, 0.99))
        check("max_change", self.max_change, Range(1e-6, 1.0))
        check("max_failures", self.max_failures, Range(1, 1000, integer=True))
        if self.time_rtol is not None:
            check("time_rtol", self.time_rtol, Range(1e-6, 10.0))
        check("time_atol", self.time_atol, Range(0.0, 1.0))
        check("time_order", self.time_order, Range(1, 2, integer=True))

    def replace(self, **kw):
        d = asdict(self)
        d.update(kw)
        return StepperOptions(**d)


@dataclass
class StepInfo:
    t: float
    dt: float
    sweeps: int
    change: float
    residual: float
    time_error: float = math.nan  # estimated local error / allowed (<= 1 when controlled)


@dataclass
class Stats:
    steps: int = 0
    sweeps: int = 0
    rejected: int = 0
    damped: int = 0
    #: steps accepted on their last allowed attempt with a time error in (1, LAST_ATTEMPT_TIME_ERROR]
    over_time_error: int = 0
    #: accepted steps taken by backward Euler (all of them with time_order 1)
    first_order_steps: int = 0
    reasons: Dict[str, int] = field(default_factory=dict)
    wall: float = 0.0
    sweep_history: List[int] = field(default_factory=list)


class Stepper:
    """Advances a model (anything that satisfies :class:`~cavities.contract.SteppedModel`) by
    accepted steps; see the module docstring."""

    def __init__(self, model: SteppedModel, options: StepperOptions = StepperOptions(), solver=None):
        self.model, self.options = model, options
        self.solver = solver or default_solver(dim=getattr(getattr(model, "mesh", None), "dim", 1))
        self.stats = Stats()
        self.t = 0.0
        self.dt = options.dt0
        self._previous = None  # (state, dt) of the last accepted step, for the predictor
        self._previous2 = None  # the same for the step before it (BDF2)
        self._nonsmooth = False  # the last accepted step crossed a switch (BDF2 falls back to BE)
        self.order = 1  # the order of the current attempt
        self._error_shrink = options.shrink

    def predictor_history(self):
        """What the next step takes from the accepted steps before it: ``previous`` and
        ``previous2``, the (state, dt) of the last two (or None), and ``nonsmooth``, whether the
        last crossed a switch.  A checkpoint keeps them, so that a resumed run (BDF2 included)
        continues as the uninterrupted one."""
        return {"previous": self._previous, "previous2": self._previous2, "nonsmooth": self._nonsmooth}

    def restore_predictor_history(self, history):
        """Set what :meth:`predictor_history` returned (from a checkpoint)."""
        self._previous, self._previous2 = history.get("previous"), history.get("previous2")
        self._nonsmooth = bool(history.get("nonsmooth", False))

    def _predict(self, dt):
        """Linear extrapolation of the last step (the first Newton iterate); returns it."""
        m = self.model
        now = m.get_state()
        guess = self._extrapolate(dt, now)
        m.set_state(guess, old=False)
        try:
            m.check_admissible()
        except InadmissibleState:  # start from the old state instead
            m.set_state(now, old=False)
        return guess

    def _damp(self, before):
        """Newton globalisation: if a sweep left the admissible set (a fraction outside
        (0, 1)), halve the update until it is admissible (at most 8 halvings, else raise).
        Returns True if the update was damped (the sweep then cannot count as converged)."""
        m = self.model
        try:
            m.check_admissible()
            return False
        except InadmissibleState as err:
            after, first = m.get_state(), err
        lam = 1.0
        for _ in range(8):
            lam *= 0.5
            m.set_state({k: before[k] + lam * (after[k] - before[k]) for k in after}, old=False)
            try:
                m.check_admissible()
                self.stats.damped += 1
                return True
            except InadmissibleState:
                continue
        raise first

    def _extrapolate(self, dt, now=None):
        """The predictor: linear extrapolation of the last step, or (BDF2 steps) quadratic
        extrapolation through the last three accepted states."""
        state0, dt_prev = self._previous
        now = self.model.get_state() if now is None else now
        if self.order == 1:
            return {k: now[k] + (dt / dt_prev) * (now[k] - state0[k]) for k in now}
        state00, dt_prev2 = self._previous2
        w0, w1, w2 = _quadratic_extrapolation_weights(dt, dt_prev, dt_prev2)
        return {k: w0 * now[k] + w1 * state0[k] + w2 * state00[k] for k in now}

    def _order(self):
        """2 (BDF2) when asked for, with two earlier accepted steps (and, with
        ``restart_on_switch``, no switch crossed in the last one); 1 (backward Euler) otherwise."""
        o = self.options
        ok = o.time_order == 2 and self._previous2 is not None and not (o.restart_on_switch and self._nonsmooth)
        return 2 if ok else 1

    def _set_time_discretisation(self, dt):
        """Tell the model the transient weight and history of this attempt."""
        m = self.model
        if self.order == 1:
            m.set_history(1.0)
            return
        older, dt_prev = self._previous
        w = dt / dt_prev
        m.set_history((1.0 + 2.0 * w) / (1.0 + w), w * w / (1.0 + w), older, dt, dt_prev)

    def _lte_weight(self, dt):
        """The factor that turns |x - x_pred| into the local error estimate of this step."""
        dt_prev = self._previous[1]
        if self.order == 1:
            return dt / (dt + dt_prev)
        return _bdf2_error_weight(dt, dt_prev, self._previous2[1])

    def _time_error(self, dt, start, new, guess):
        """The local error, ``_lte_weight`` |x - x_pred| (backward Euler: dt/(dt + dt_prev)),
        over what is allowed."""
        o = self.options
        names = self.model.limited_fields()
        lte = max(float(np.max(np.abs(new[k] - guess[k]))) for k in names) * self._lte_weight(dt)
        change = max(float(np.max(np.abs(new[k] - start[k]))) for k in names)
        self._error_parts = (lte, change)
        return lte / (o.time_atol + o.time_rtol * change)

    def _error_step_factor(self):
        """The factor f on dt that brings the last time error to ``ERROR_TARGET``.

        The local error of backward Euler grows as dt^2, the step's change as dt, so at f dt
        the error is f^2 lte / (atol + rtol f change): first order in dt where the relative
        part dominates, second order where atol does.  f is the positive root of
        lte f^2 - target rtol change f - target atol = 0.  (The square-root rule used
        before this assumed second order throughout: after a rejection it shrank dt too
        little, and the retry failed again in more than half the cases near a cavity's
        opening.)"""
        o = self.options
        lte, change = self._error_parts
        if lte <= 0.0:
            return math.inf
        b, c = ERROR_TARGET * o.time_rtol * change, ERROR_TARGET * o.time_atol
        if self.order == 1:
            return (b + math.sqrt(b * b + 4.0 * lte * c)) / (2.0 * lte)
        # BDF2: the error grows as dt^3, so f is the positive root of lte f^3 - b f - c = 0
        # (Newton from above, where the cubic is increasing and convex)
        f = max(math.sqrt(b / lte), (c / lte) ** (1.0 / 3.0)) * 1.5 + 1e-300
        for _ in range(60):
            g, dg = lte * f**3 - b * f - c, 3.0 * lte * f * f - b
            step = g / dg
            f -= step
            if abs(step) <= 1e-12 * f:
                break
        return f

    def _reject_for_time_error(self, err, note=""):
        """Set the retry's step factor from the last time error (at most 0.9, at least 0.2)
        and reject the step."""
        self._error_shrink = max(0.2, min(self._error_step_factor(), 0.9))
        raise TimeErrorTooLarge(f"time error {err:.3g} > 1{note}")

    def _attempt(self, dt, last=False):
        """One step of size dt; returns StepInfo or raises InadmissibleState/NoConvergence.
        ``last``: the step's last allowed attempt, after a time-error rejection (see ``step``)."""
        m, o = self.model, self.options
        self.order = self._order()
        self._set_time_discretisation(dt)  # from the accepted state, before update_old
        m.update_old()
        m.set_time(self.t + dt, dt)  # time-dependent coefficients (a moving piston) at the new time
        start = m.evolved_values()
        guess = None
        if (o.predictor or o.time_rtol is not None) and self._previous is not None:
            guess = self._predict(dt) if o.predictor else self._extrapolate(dt)
        prev = start
        residual = math.nan
        last_change = math.inf
        n_damped = 0
        for sweep in range(1, o.max_sweeps + 1):
            before = m.get_state() if o.damping else None
            residual = float(m.sweep(dt, self.solver))
            if o.damping:
                damped = self._damp(before)
            else:
                m.check_admissible()
                damped = False
            n_damped += bool(damped)
            new = m.evolved_values()
            change = max(float(np.max(np.abs(new[k] - prev[k]))) for k in new)
            self.stats.sweeps += 1
            if o.time_rtol is not None and guess is not None and sweep > 1 and not damped and not last:
                # reject before convergence when the error is certain to exceed 1: the Newton
                # updates still to come move the iterate by about this update (at most twice it
                # while they contract by half), so bound the error from below by that much
                update = max(float(np.max(np.abs(new[k] - prev[k]))) for k in m.limited_fields())
                err = self._time_error(dt, start, new, guess)
                lte, step_change = self._error_parts
                w = self._lte_weight(dt)
                if lte - 2.0 * w * update > o.time_atol + o.time_rtol * (step_change + 2.0 * update):
                    self._reject_for_time_error(err, f" (after {sweep} sweeps)")
            prev = new
            # converged when this update, or the next one predicted from the
            # observed contraction (change/last_change), is below tol
            if not damped and (change < o.tol or (sweep > 1 and change * min(1.0, change / last_change) < o.tol)):
                step_change = max(float(np.max(np.abs(new[k] - start[k]))) for k in m.limited_fields())
                if step_change > o.max_change:
                    raise ChangeTooLarge(f"change per step {step_change:.3g} > max_change = {o.max_change:g}")
                err = math.nan
                if o.time_rtol is not None and guess is not None:
                    err = self._time_error(dt, start, new, guess)
                    if err > 1.0 and not (last and err <= LAST_ATTEMPT_TIME_ERROR):
                        self._reject_for_time_error(err)
                return StepInfo(self.t + dt, dt, sweep, step_change, residual, err)
            last_change = change
        # a damped update never counts as converged: say so, a tiny update is then not the issue
        damped_note = (f": {n_damped} of them damped to keep the fractions in (0, 1)" if n_damped else "")
        raise NoConvergence(f"no convergence in {o.max_sweeps} sweeps (update {change:.3g}){damped_note}")

    def step(self, dt_limit=math.inf):
        """Advance by one accepted step (at most ``dt_limit``)."""
        o, m = self.options, self.model
        saved = m.get_state()
        stats = replace(self.stats, reasons=dict(self.stats.reasons))  # (sweep_history grows only on acceptance)
        dt_start, shrink_start = self.dt, self._error_shrink
        failures = 0
        time_error_before = False
        while True:
            dt = min(self.dt, dt_limit, o.dt_max)
            try:
                info = self._attempt(dt, last=time_error_before and failures == o.max_failures - 1)
                if dt < o.dt_min:
                    raise StepTooSmall(f"accepted step dt = {dt:.3g} below dt_min = {o.dt_min:.3g}")
            except (StepRejected, RuntimeError, FloatingPointError) as err:
                m.set_state(saved)
                m.set_time(self.t)
                self.stats.rejected += 1
                reason = rejection_reason(err)
                self.stats.reasons[reason] = self.stats.reasons.get(reason, 0) + 1
                failures += 1
                time_error_before = isinstance(err, TimeErrorTooLarge)
                self.dt = dt * (self._error_shrink if time_error_before else o.shrink)
                if failures >= o.max_failures or self.dt < o.dt_min:
                    raise RunFailed(
                        f"step from t = {self.t:.6g} failed {failures} times, last with dt = "
                        f"{dt:.3g}: {err}", self.t) from err
                continue
            except BaseException:  # Ctrl-C or a signal mid-step: back to the accepted state and its
                m.set_state(saved)  # statistics, so that what the runner and the checkpoint save is the
                m.set_time(self.t)  # run at t, and a resumed run repeats this step as the uninterrupted one
                self.stats, self.dt, self._error_shrink = stats, dt_start, shrink_start
                raise
            self._previous2, self._previous = self._previous, (saved, dt)
            if o.restart_on_switch:
                self._nonsmooth = bool(m.crossed_switch(saved))
            self.stats.first_order_steps += self.order == 1
            self.t = info.t
            self.stats.steps += 1
            self.stats.over_time_error += info.time_error > 1.0
            self.stats.sweep_history.append(info.sweeps)
            if dt >= self.dt * (1 - 1e-12):  # a full step: adapt
                if info.sweeps <= o.easy_sweeps and info.change < 0.5 * o.max_change:
                    grow = o.grow
                    if not math.isnan(info.time_error):
                        grow = min(o.grow, self._error_step_factor())
                    self.dt = dt * max(grow, 1.0)
                elif info.sweeps >= o.hard_sweeps:
                    self.dt = dt * 0.7
            return info

    def run(self, t_end, trackers: Sequence[Tracker] = ()):
        """Step to ``t_end`` (or until a tracker stops the run)."""
        check("t_end", t_end, Range(self.t, math.inf))
        wall0 = time.perf_counter()
        for tr in trackers:
            tr.start(self)
        stop = False
        try:
            while self.t < t_end * (1 - 1e-12) and not stop:
                limit = t_end - self.t
                for tr in trackers:
                    limit = min(limit, tr.next_time(self) - self.t)
                info = self.step(dt_limit=max(limit, self.options.dt_min))
                for tr in trackers:
                    stop = tr.after_step(self, info) or stop
        finally:
            self.stats.wall += time.perf_counter() - wall0
            for tr in trackers:
                tr.finish(self)
        return self


def rejection_reason(err):
    """The category under which the step statistics count a rejected attempt: the ``reason`` of
    a :class:`~cavities.errors.StepRejected`; for another error (a solver's), its class and its
    message with the numbers masked."""
    if isinstance(err, StepRejected):
        return err.reason
    return f"{type(err).__name__}: " + re.sub(r"[-+]?\d[\d.e+-]*", "#", str(err).split(":")[0])


def _quadratic_extrapolation_weights(dt, dt1, dt2):
    """Weights (w0, w1, w2) of u(t_n), u(t_n - dt1), u(t_n - dt1 - dt2) in the quadratic through
    them, at t_n + dt."""
    t0, t1, t2 = -dt, -(dt + dt1), -(dt + dt1 + dt2)  # the nodes relative to t_n + dt
    return (t1 * t2 / ((t0 - t1) * (t0 - t2)), t0 * t2 / ((t1 - t0) * (t1 - t2)),
            t0 * t1 / ((t2 - t0) * (t2 - t1)))


def _bdf2_error_weight(dt, dt1, dt2):
    """K with BDF2's local error = K (x - x_pred) for the quadratic predictor (Milne's device):
    for a constant third derivative, BDF2's error is -R/a with R = a dt^3/6 - c((dt + dt1)^3 -
    dt^3)/6 (its residual on t^3/6; a = (1 + 2w)/(1 + w), c = w^2/(1 + w), w = dt/dt1), the
    predictor's is -dt (dt + dt1)(dt + dt1 + dt2)/6, and K = e_bdf/(e_bdf - e_pred): 2/11 for
    equal steps."""
    w = dt / dt1
    a, c = (1.0 + 2.0 * w) / (1.0 + w), w * w / (1.0 + w)
    e_bdf = -(a * dt**3 - c * ((dt + dt1) ** 3 - dt**3)) / (6.0 * a)
    e_pred = -dt * (dt + dt1) * (dt + dt1 + dt2) / 6.0
    return e_bdf / (e_bdf - e_pred)



"""Trackers: small objects with one job each (in the manner of py-pde) that see a run after
every accepted step of :class:`cavities.stepper.Stepper`: snapshots at requested times
(:class:`Snapshots`), the energy and its balance (:class:`Energy`), a progress line
(:class:`Progress`), steady-state detection (:class:`SteadyState`) and checkpoints
(:class:`Checkpoint`).  ``cavities.runner`` adds the autosave."""
from __future__ import annotations

import dataclasses
import json
import math
import os
import sys
import time
from typing import Any, Dict, List, Mapping, Optional

import numpy as np

from .parameters import POSITIVE, check
from .results import SERIES, jsonable

class Tracker:
    def start(self, stepper):
        pass

    def checkpoint_state(self) -> Optional[Dict[str, Any]]:
        """What a checkpoint must keep of this tracker for a resumed run to go on as the
        uninterrupted one (numpy arrays and JSON-ready values), or None if nothing."""
        return None

    def restore_checkpoint(self, state: Dict[str, Any]):
        """Take back what :meth:`checkpoint_state` returned."""

    def next_time(self, stepper):
        """The next time the run must land on exactly (inf if none)."""
        return math.inf

    def after_step(self, stepper, info) -> bool:
        """Return True to stop the run."""
        return False

    def finish(self, stepper):
        pass


class Snapshots(Tracker):
    """Record the model's output fields at the requested times (t = start included)."""

    def __init__(self, times):
        self.times = sorted(float(t) for t in times)
        self.t: List[float] = []
        self.fields: Dict[str, List[np.ndarray]] = {}
        self.totals: List[Dict[str, float]] = []

    def record(self, stepper):
        self.t.append(stepper.t)
        for k, v in stepper.model.fields().items():
            self.fields.setdefault(k, []).append(np.array(v))
        self.totals.append(stepper.model.totals())

    def checkpoint_state(self):
        return {"t": np.array(self.t), "totals": json.dumps(self.totals),
                **{f"field_{k}": np.array(v) for k, v in self.fields.items()}}

    def restore_checkpoint(self, state):
        self.t = [float(t) for t in state["t"]]
        self.totals = json.loads(str(state["totals"]))
        self.fields = {k[len("field_"):]: list(v) for k, v in state.items() if k.startswith("field_")}

    def _due(self, stepper):
        """Requested times not yet recorded that the run has reached."""
        return [t for t in self.times[len(self.t):] if t <= stepper.t * (1 + 1e-12) + 1e-300]

    def start(self, stepper):
        if self._due(stepper):
            self.record(stepper)

    def next_time(self, stepper):
        rest = self.times[len(self.t):]
        return rest[0] if rest else math.inf

    def after_step(self, stepper, info):
        if self._due(stepper):
            self.record(stepper)
        return False


class Energy(Tracker):
    """The model's discrete free energy (``model.energy()``) at the start and after every
    accepted step: the record of the energy law (a gradient flow's energy never rises), with
    the two rates of the energy balance dF/dt = -dissipation + boundary power
    (``model.dissipation()``, ``model.boundary_power()``) at the same states, so that a run
    with imposed fluxes or a moving wall can be checked against the work done on it."""

    #: result.npz / checkpoint names of the series, in the order of :meth:`series`
    NAMES = SERIES

    def __init__(self):
        self.t: List[float] = []
        self.energy: List[float] = []
        self.dissipation: List[float] = []
        self.power: List[float] = []

    def record(self, stepper):
        m = stepper.model
        self.t.append(stepper.t)
        self.energy.append(float(m.energy()))
        self.dissipation.append(float(m.dissipation()))
        self.power.append(float(m.boundary_power()))

    def series(self) -> Dict[str, np.ndarray]:
        return {name: np.array(v) for name, v in zip(self.NAMES, (self.t, self.energy, self.dissipation, self.power))}

    def checkpoint_state(self):
        return self.series()

    def restore_checkpoint(self, state):
        """Continue the record held in ``state`` (:meth:`series`)."""
        self.t, self.energy, self.dissipation, self.power = (
            [float(v) for v in state[name]] for name in self.NAMES)

    def start(self, stepper):
        if not self.t or self.t[-1] < stepper.t:
            self.record(stepper)

    def after_step(self, stepper, info):
        self.record(stepper)
        return False


class Progress(Tracker):
    """The run's progress on stderr: on a terminal a tqdm bar of the time reached (with dt, the
    step counts and the free energy when an :class:`Energy` tracker is given); otherwise (a log
    file, CI) a line every ``interval`` seconds of wall time, at least 15 s apart."""

    def __init__(self, t_end, interval=2.0, stream=None, label="", energy: Optional[Energy] = None):
        self.t_end, self.interval, self.label, self.energy = t_end, interval, label, energy
        self.stream = stream or sys.stderr
        self._tty = getattr(self.stream, "isatty", lambda: False)()
        if not self._tty:
            self.interval = max(interval, 15.0)
        self._last = 0.0
        self._t0 = 0.0
        self._bar = None

    def start(self, stepper):
        self._t0 = self._last = time.perf_counter()
        if self._tty:
            from tqdm import tqdm
            self._bar = tqdm(total=self.t_end, initial=min(stepper.t, self.t_end), file=self.stream,
                             desc=self.label.rstrip(": ") or None, dynamic_ncols=True, mininterval=0.5,
                             bar_format="{desc}: {percentage:3.0f}%|{bar}| t={n:.4g}/{total:.4g} "
                                        "[{elapsed}<{remaining}{postfix}]")

    def _counts(self, stepper):
        s = stepper.stats
        return f"dt={stepper.dt:.2e} steps={s.steps} sweeps={s.sweeps} rejected={s.rejected}{self._energy()}"

    def _line(self, stepper, end="\r"):
        frac = min(1.0, stepper.t / self.t_end) if self.t_end > 0 else 1.0
        bar = "#" * int(30 * frac)
        self.stream.write(f"{self.label}[{bar:<30}] t={stepper.t:.4g}/{self.t_end:.4g} "
                          f"{self._counts(stepper)} {time.perf_counter() - self._t0:.1f}s{end}")
        self.stream.flush()

    def _energy(self):
        return f" F={self.energy.energy[-1]:.7g}" if self.energy is not None and self.energy.energy else ""

    def after_step(self, stepper, info):
        if self._bar is not None:
            self._bar.set_postfix_str(self._counts(stepper), refresh=False)
            self._bar.update(min(stepper.t, self.t_end) - self._bar.n)
            return False
        now = time.perf_counter()
        if now - self._last >= self.interval:
            self._last = now
            self._line(stepper, end="\n")
        return False

    def finish(self, stepper):
        if self._bar is not None:
            self._bar.set_postfix_str(self._counts(stepper), refresh=False)
            self._bar.update(min(stepper.t, self.t_end) - self._bar.n)
            self._bar.close()
            self._bar = None
            return
        self._line(stepper, end="\n")


class SteadyState(Tracker):
    """Stop when max |d(evolved)/dt| < ``rate_tol`` over ``patience`` successive steps."""

    status = "steady"

    def __init__(self, rate_tol=1e-6, patience=5):
        check("rate_tol", rate_tol, POSITIVE)
        self.rate_tol, self.patience = rate_tol, patience
        self.count = 0
        self.reached: Optional[float] = None
        self._prev = None

    def start(self, stepper):
        if self._prev is None:  # (a resumed run has it from the checkpoint)
            self._prev = stepper.model.evolved_values()

    def checkpoint_state(self):
        return {"count": self.count, "reached": json.dumps(self.reached),
                **{f"prev_{k}": v for k, v in (self._prev or {}).items()}}

    def restore_checkpoint(self, state):
        self.count, self.reached = int(state["count"]), json.loads(str(state["reached"]))
        self._prev = {k[len("prev_"):]: np.array(v) for k, v in state.items() if k.startswith("prev_")} or None

    def after_step(self, stepper, info):
        new = stepper.model.evolved_values()
        rate = max(float(np.max(np.abs(new[k] - self._prev[k]))) for k in new) / info.dt
        self._prev = new
        self.count = self.count + 1 if rate < self.rate_tol else 0
        self.last_rate = rate
        if self.count >= self.patience:
            self.reached = stepper.t
            return True
        return False


class Checkpoint(Tracker):
    """Save the run to ``path`` every ``every`` seconds of wall time and when it ends (also
    when it is interrupted: the stepper is back at its last accepted state then): the model's
    state, t, dt, the predictor's last two steps, the step statistics, the state of each tracker
    in ``trackers`` (``{name: tracker}``; ``snapshots`` and ``energy`` are two of them, so that a
    resumed run's result holds the whole record) and ``info()`` (a JSON-ready dict: the runner's
    settings of the run and the wall time of its parts).  A run resumed from it takes the same
    steps as the uninterrupted run."""

    def __init__(self, path, every=30.0, snapshots: Optional["Snapshots"] = None,
                 energy: Optional[Energy] = None, trackers: Optional[Mapping[str, Tracker]] = None,
                 info=None):
        self.path, self.every, self.info = path, every, info
        self.trackers = {k: v for k, v in (("snapshots", snapshots), ("energy", energy)) if v is not None}
        self.trackers.update(trackers or {})
        self._last = 0.0

    def start(self, stepper):
        self._last = time.perf_counter()

    def save(self, stepper):
        state = {f"state_{k}": v for k, v in stepper.model.get_state().items()}
        history = stepper.predictor_history()  # the last two steps, so that a resume is exact
        for key, prefix in (("previous", "prev"), ("previous2", "prev2")):
            if history[key] is not None:
                prev, prev_dt = history[key]
                state.update({f"{prefix}_{k}": v for k, v in prev.items()}, **{f"{prefix}_dt": prev_dt})
        state["nonsmooth"] = history["nonsmooth"]
        stats = dataclasses.asdict(stepper.stats)
        state["stats"] = json.dumps(stats)
        for name, tracker in self.trackers.items():
            for key, value in (tracker.checkpoint_state() or {}).items():
                state[f"tracker__{name}__{key}"] = value
        if self.info is not None:
            state["info"] = json.dumps(self.info())
        tmp = self.path + ".tmp.npz"   # written whole, then renamed: a kill never leaves half a file
        np.savez(tmp, t=stepper.t, dt=stepper.dt, **state)
        os.replace(tmp, self.path)

    def after_step(self, stepper, info):
        if time.perf_counter() - self._last >= self.every:
            self._last = time.perf_counter()
            self.save(stepper)
        return False

    def finish(self, stepper):
        self.save(stepper)

    @staticmethod
    def read_info(path):
        """The ``info`` saved with the checkpoint at ``path`` and its time: (info or None, t),
        without reading its fields."""
        with np.load(path) as data:
            info = json.loads(str(data["info"])) if "info" in data.files else None
            return info, float(data["t"])

    @staticmethod
    def load(path, stepper, snapshots: Optional["Snapshots"] = None, energy: Optional[Energy] = None,
             trackers: Optional[Mapping[str, Tracker]] = None):
        """Restore ``stepper`` (its model, time, step, predictor history and statistics) and each
        tracker (``snapshots``, ``energy`` and ``trackers``, under the names they were saved
        with) from ``path``."""
        every = {k: v for k, v in (("snapshots", snapshots), ("energy", energy)) if v is not None}
        every.update(trackers or {})
        with np.load(path) as npz:
            data = {k: npz[k] for k in npz.files}
        state = {k[len("state_"):]: v for k, v in data.items() if k.startswith("state_")}
        stepper.model.set_state(state)
        stepper.t = float(data["t"])
        stepper.dt = float(data["dt"])
        stepper.model.set_time(stepper.t)
        history = {"nonsmooth": bool(data["nonsmooth"])}
        for key, prefix in (("previous", "prev"), ("previous2", "prev2")):
            if f"{prefix}_dt" in data:
                prev = {k[len(prefix) + 1:]: v for k, v in data.items()
                        if k.startswith(prefix + "_") and k != f"{prefix}_dt"}
                history[key] = (prev, float(data[f"{prefix}_dt"]))
        stepper.restore_predictor_history(history)
        stepper.stats = type(stepper.stats)(**json.loads(str(data["stats"])))
        for name, tracker in every.items():
            prefix = f"tracker__{name}__"
            saved = {k[len(prefix):]: v for k, v in data.items() if k.startswith(prefix)}
            if saved:
                tracker.restore_checkpoint(saved)


class Breakthrough(Tracker):
    """The volume balance of a run with sources and an outlet, and its breakthrough: after every
    accepted step, the gas in the medium, the gas injected and the gas that has left (the
    outlet's discrete flux times the step: backward Euler's own balance, exact to the solver
    tolerance), and the time the injected ``fluid`` first reaches the outlet (its saturation
    above 1/2 in a cell beside it).
    With ``stop``, the run ends there.  ``info``: the balance and the breakthrough time."""

    status = "breakthrough"

    def __init__(self, stop=True, fluid="gas"):
        self.stop_at_breakthrough, self.fluid = stop, fluid
        self.reached, self.info = None, None
        self.t, self.gas, self.injected, self.out = [], [], [], []

    def _record(self, stepper, dt):
        m = stepper.model
        phi = m.params.phi0
        gas_in, _ = m.injection()
        gas_out, _ = m.outflow()
        self.t.append(stepper.t)
        self.gas.append(m.totals()["gas"])
        self.injected.append((self.injected[-1] if self.injected else 0.0) + phi * gas_in * dt)
        self.out.append((self.out[-1] if self.out else 0.0) + phi * gas_out * dt)

    def start(self, stepper):
        if not self.t:
            self._record(stepper, 0.0)

    def checkpoint_state(self):
        return {"record": json.dumps({"t": self.t, "gas": self.gas, "injected": self.injected, "out": self.out,
                                      "reached": self.reached, "info": self.info})}

    def restore_checkpoint(self, state):
        record = json.loads(str(state["record"]))
        self.t, self.gas, self.injected, self.out = (record[k] for k in ("t", "gas", "injected", "out"))
        self.reached, self.info = record["reached"], record["info"]

    def after_step(self, stepper, info):
        self._record(stepper, info.dt)
        S_out = stepper.model.outlet_saturation()
        S_out = S_out if S_out.size else np.zeros(1)
        arrived = S_out.max() > 0.5 if self.fluid == "gas" else S_out.min() < 0.5
        broke = self.reached is None and arrived
        if broke:
            self.reached = stepper.t
        self.info = self.balance()
        return bool(broke and self.stop_at_breakthrough)

    def balance(self):
        """{t, gas, injected, out, error}: the gas volume's budget at the last step; error is
        (gas - gas_0 + out - injected)/injected."""
        change = self.gas[-1] - self.gas[0]
        inj = self.injected[-1]
        return {"t": self.t[-1], "gas": self.gas[-1], "gas_start": self.gas[0], "injected": inj,
                "out": self.out[-1], "breakthrough_time": self.reached,
                "error": (change + self.out[-1] - inj) / inj if inj else float("nan")}


class CavitiesFormed(Tracker):
    """Stop the run when cavities have formed: at the first accepted step where every
    region with phi_g above its mean (by half the ``uniform_spread`` of
    :func:`cavities.analysis.diagnostics.diagnose`, 0.01) is solid-free (state "cavities").
    This is the moment Fig 3.4 measures Delta_g, the width of those regions at that level:
    after the separation, before coarsening.  ``info`` keeps the diagnosis of that state."""

    status = "formed"

    def __init__(self, domain, params):
        self.domain, self.params = domain, params
        self.reached, self.info = None, None

    def checkpoint_state(self):
        return {"record": json.dumps({"reached": self.reached, "info": jsonable(self.info)})}

    def restore_checkpoint(self, state):
        record = json.loads(str(state["record"]))
        self.reached, self.info = record["reached"], record["info"]

    def after_step(self, stepper, info):
        from .analysis.diagnostics import diagnose
        fields = stepper.model.fields()
        level = self.domain.integrate(fields["phi_g"]) / self.domain.integrate(1.0 + 0 * fields["phi_g"]) + 0.01
        dg = diagnose(self.domain.x, fields, self.params, length=self.domain.length,
                      periodic=self.domain.periodic, energies=False, level=level)
        if dg.state != "cavities":
            return False
        self.reached = stepper.t
        self.info = {"count": len(dg.regions), "sizes": dg.sizes, "packing_phi_s": dg.packing_phi_s,
                     "starts": [r.start for r in dg.regions], "level": level}
        return True


class SeparatedSteadyState(SteadyState):
    """Steady state, counted only once phi_g has separated (range above 0.02, the
    diagnostics' uniform spread): in the linear stage the tiny noise changes slowly
    too, and a plain rate test would stop the run there."""

    def after_step(self, stepper, info):
        done = super().after_step(stepper, info)
        if np.ptp(np.asarray(stepper.model.variables["phi_g"].value)) < 0.02:
            self.count, self.reached = 0, None
            return False
        return done

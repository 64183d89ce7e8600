"""Runs, files, failure handling, checkpoints and the command line."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from cavities import cli, runner, scenes
from cavities.parameters import ParameterError
from cavities.results import Result
from cavities.stepper import Stepper
from cavities.trackers import Checkpoint
from cavities.errors import RunFailed


def test_run_writes_fields_with_documented_shapes(tmp_path, monkeypatch):
    r = runner.run("rigid-imbibition", cells=40, t_end=0.02, times=(0.0, 0.01, 0.02),
                   out=str(tmp_path), fmt="xdmf", progress=False)
    with np.load(tmp_path / "result.npz") as data:
        assert set(data.files) == {"x", "t", "S_g", "energy_t", "energy", "energy_dissipation", "energy_power",
                                   "volume"}
        np.testing.assert_allclose(data["volume"], 1.0 / 40, rtol=1e-12)
        assert data["S_g"].shape == (3, 40)
        # the energy after every accepted step, from t = 0
        assert data["energy_t"][0] == 0.0 and data["energy_t"][-1] == pytest.approx(0.02)
        assert len(data["energy"]) == len(data["energy_t"]) == r.meta["stats"]["steps"] + 1
        np.testing.assert_allclose(data["t"], [0.0, 0.01, 0.02], rtol=0, atol=1e-15)  # landed exactly
    meta = json.loads((tmp_path / "result.json").read_text())
    assert meta["scene"] == "rigid-imbibition" and meta["parameters"]["Q0"] == 0.5
    assert meta["options"]["chi_prime"] == 5.0 and "wall_time" in meta and "version" in meta
    import meshio
    monkeypatch.chdir(tmp_path)  # meshio resolves the .h5 beside the .xdmf from the cwd
    with meshio.xdmf.TimeSeriesReader("result.xdmf") as reader:
        points, cells = reader.read_points_cells()
        assert len(points) == 41 and reader.num_steps == 3
        t, _, cell_data = reader.read_data(2)
        np.testing.assert_allclose(cell_data["S_g"][0], r["S_g"][2])


def test_liquid_solid_result_has_stress_and_damage(tmp_path):
    """The through-flow run saves phi, d and sigma'_xx: the flow has compressed the packing at the
    outlet (phi < phi0, sigma' < 0 there), sigma' is the law (2.41) of the saved phi and d, and
    the solid is conserved."""
    from cavities import physics
    from cavities.parameters import Parameters
    r = runner.run("liquid-solid", cells=24, t_end=0.01, out=str(tmp_path), progress=False)
    assert set(r.fields) == {"phi", "d", "sigma"}
    p = Parameters(**r.meta["parameters"])
    assert r["phi"][-1][-1] < p.phi0 - 0.005 and r["sigma"][-1][-1] < -0.01
    np.testing.assert_allclose(r["sigma"], physics.effective_stress(r["phi"], r["d"], p), rtol=1e-12, atol=1e-15)
    assert np.all((r["d"] >= 0) & (r["d"] <= 1))
    solid = [t["solid"] for t in r.meta["totals"]]
    assert np.ptp(solid) < 1e-14


def test_failed_run_stops_with_message_and_keeps_results(tmp_path):
    """A through-flow that crushes the packing to zero porosity has no solution: the run
    cuts its step, then stops clearly and saves what it computed."""
    with pytest.raises(RunFailed, match=r"failed .* times.*phi left \(0, 1\).*saved in"):
        runner.run("liquid-solid", cells=32, t_end=5.0, set_values={"Q0": 30.0},
                   out=str(tmp_path), progress=False)
    saved = Result.load(str(tmp_path))
    assert saved.meta["status"] == "failed" and saved.meta["t_reached"] > 0
    assert np.all(np.isfinite(saved["phi"])) and saved["phi"].min() > 0


def _ctrl_c_at_step(n, calls):
    """A Stepper.step that records each step's start time in ``calls`` and raises
    KeyboardInterrupt (Ctrl-C) at the n-th step."""
    real_step = Stepper.step

    def step(self, *args, **kwargs):
        calls.append(self.t)
        if len(calls) == n:
            raise KeyboardInterrupt
        return real_step(self, *args, **kwargs)
    return step


def test_an_interrupted_run_saves_what_it_computed(tmp_path, monkeypatch):
    """Ctrl-C (KeyboardInterrupt) in the middle of a run: the accepted steps are saved with
    status "interrupted" (which no sweep or figure cache reuses), then the interrupt goes on."""
    calls = []
    monkeypatch.setattr(Stepper, "step", _ctrl_c_at_step(6, calls))
    with pytest.raises(KeyboardInterrupt, match="interrupted by SIGINT at t = .*saved in"):
        runner.run("rigid-imbibition", cells=40, t_end=0.02, times=(0.0, 0.01, 0.02),
                   out=str(tmp_path), progress=False)
    saved = Result.load(str(tmp_path))
    assert saved.meta["status"] == "interrupted" and saved.meta["t_reached"] == calls[-1] > 0
    assert saved.t[-1] == calls[-1] and np.all(np.isfinite(saved["S_g"]))
    from cavities.results import FINISHED
    assert "interrupted" not in FINISHED


@pytest.mark.parametrize("set_values", [
    {"phi_g0": 0.02, "amplitude": 0.01},   # near phi_g = 0 (the logarithm)
    {"phi_g0": 0.98, "amplitude": 0.01},   # near phi_g = 1
    {"Mr": 1.0}, {"Mr": 100.0},
])
def test_extremes_complete_or_fail_clearly_never_nan(set_values, tmp_path):
    """Near the logarithms' singularities and at extreme mobility ratios the gas-liquid run
    reaches its end time (a failure at t = 0 would save the valid initial state, so reaching
    t_end is asserted), with phi_g inside (0, 1), the gas conserved to round-off and the free
    energy falling at every step."""
    r = runner.run("gas-liquid", cells=100, t_end=2e-4, set_values=set_values, out=str(tmp_path), progress=False)
    assert r.meta["status"] == "complete" and r.meta["t_reached"] == pytest.approx(2e-4)
    assert r.meta["stats"]["steps"] >= 20
    f = r["phi_g"]
    assert np.all(np.isfinite(f)) and f.min() > 0 and f.max() < 1
    gas = [t["gas"] for t in r.meta["totals"]]
    assert np.ptp(gas) < 1e-14 * max(gas)
    assert np.all(np.diff(r.series["energy"]) <= 1e-14 * np.abs(r.series["energy"]).max())


def test_tiny_theta_through_flow_runs():
    """A tensile stiffness of 1e-6 (Theta) runs to the end and is the Theta -> 0 limit: the
    porosity within 2e-4 of the Theta = 1e-4 run (2e-5 in the compressed packing), where
    Theta = 0.5 moves it by more than 1e-2."""
    phi = {}
    for theta in (1e-6, 1e-4, 0.5):
        r = runner.run("liquid-solid", cells=60, t_end=0.2, set_values={"Theta": theta, "Gamma2": 1e-3},
                       progress=False)
        assert r.meta["status"] in ("complete", "steady") and r.meta["t_reached"] == pytest.approx(0.2)
        phi[theta] = r["phi"][-1]
    compressed = phi[1e-6] < r.meta["parameters"]["phi0"]
    assert compressed.sum() > 30
    assert np.max(np.abs(phi[1e-6] - phi[1e-4])) < 2e-4
    assert np.max(np.abs(phi[1e-6] - phi[1e-4])[compressed]) < 5e-5
    assert np.max(np.abs(phi[1e-6] - phi[0.5])) > 1e-2


def test_checkpoint_resume_continues_the_same_trajectory(tmp_path):
    ck = str(tmp_path / "ck.npz")
    sc, p, o, cells, _, _ = scenes.setup("rigid-imbibition", cells=40)
    straight = sc.build(sc, sc.domain(cells, o), p, o)
    st0 = Stepper(straight, sc.stepper_options(o))
    st0.run(0.01)
    st0.run(0.02)
    first = sc.build(sc, sc.domain(cells, o), p, o)
    st = Stepper(first, sc.stepper_options(o))
    st.run(0.01, [Checkpoint(ck)])
    again = sc.build(sc, sc.domain(cells, o), p, o)
    st2 = Stepper(again, sc.stepper_options(o))
    Checkpoint.load(ck, st2)
    assert st2.t == pytest.approx(0.01)
    st2.run(0.02)
    np.testing.assert_allclose(again.S.value, straight.S.value, rtol=0, atol=1e-12)


def test_a_bdf2_run_resumed_from_its_checkpoint_is_the_uninterrupted_run(tmp_path):
    """BDF2 reads the last two accepted steps: the checkpoint keeps both (and whether the last
    crossed a switch), so the resumed run takes the same steps to the same state, bit for bit
    (before 2026-12-18 it kept one: 79 steps instead of 74 and a difference of 1.3e-3)."""
    ck = str(tmp_path / "ck.npz")
    sc, p, o, cells, _, _ = scenes.setup("gas-liquid", cells=64,
                                         set_values={"Gamma": 1e-3, "time_order": 2, "time_rtol": 0.01})
    fresh = lambda: sc.build(sc, sc.domain(cells, o), p, o)
    straight = fresh()
    st0 = Stepper(straight, sc.stepper_options(o))
    st0.run(1e-4)
    st0.run(2e-4)
    st1 = Stepper(fresh(), sc.stepper_options(o))
    st1.run(1e-4, [Checkpoint(ck)])
    again = fresh()
    st2 = Stepper(again, sc.stepper_options(o))
    Checkpoint.load(ck, st2)
    st2.run(2e-4)
    assert st0.stats.first_order_steps < st0.stats.steps  # BDF2 steps were taken
    assert st2.stats.steps == st0.stats.steps  # the statistics come with the checkpoint: the whole run's
    assert 0 < st1.stats.steps < st2.stats.steps
    np.testing.assert_array_equal(np.asarray(again.phi_g.value), np.asarray(straight.phi_g.value))


def test_an_interrupted_run_resumed_from_its_checkpoint_has_the_whole_record(tmp_path, monkeypatch):
    """Ctrl-C, then `--resume`: the result holds every snapshot (those before the interrupt
    come from the checkpoint) and equals an uninterrupted run's."""
    kw = dict(cells=40, t_end=0.02, times=(0.0, 0.005, 0.01, 0.015, 0.02), progress=False)
    straight = runner.run("rigid-imbibition", **kw)
    ck, calls = str(tmp_path / "ck.npz"), []
    with monkeypatch.context() as m:
        m.setattr(Stepper, "step", _ctrl_c_at_step(25, calls))
        with pytest.raises(KeyboardInterrupt):
            runner.run("rigid-imbibition", checkpoint=ck, out=str(tmp_path / "a"), **kw)
    assert 0.005 < calls[-1] < 0.02   # interrupted after some snapshots, before the end
    resumed = runner.run("rigid-imbibition", checkpoint=ck, resume=True, out=str(tmp_path / "a"), **kw)
    np.testing.assert_allclose(resumed.t, straight.t, rtol=0, atol=1e-15)
    np.testing.assert_allclose(resumed["S_g"], straight["S_g"], rtol=0, atol=1e-10)
    assert len(resumed.meta["totals"]) == len(straight.t)


def test_changed_coefficient_changes_the_matrix():
    """FiPy 4.0.3 has a known stale-stencil problem for convection terms: check that our
    per-sweep coefficient updates reach the assembled matrix."""
    sc, p, o, cells, _, _ = scenes.setup("rigid-imbibition", cells=16)
    m = sc.build(sc, sc.domain(cells, o), p, o)
    m.update_old()
    m.update_coefficients()
    from cavities.solvers import default_solver
    s1 = default_solver()
    m.equation._prepareLinearSystem(var=None, solver=s1, boundaryConditions=(), dt=1e-3)
    A1 = s1.matrix.matrix.toarray().copy()
    m.S.setValue(np.linspace(0.2, 0.8, cells))
    m.mu.setValue(np.linspace(0.0, 3.0, cells))
    m.update_coefficients()
    s2 = default_solver()
    m.equation._prepareLinearSystem(var=None, solver=s2, boundaryConditions=(), dt=1e-3)
    A2 = s2.matrix.matrix.toarray()
    conv_block = slice(0, cells)
    assert np.abs(A2[conv_block, conv_block] - A1[conv_block, conv_block]).max() > 1e-3
    # and it is right: the matrix of a model built afresh at the new state
    fresh = sc.build(sc, sc.domain(cells, o), p, o)
    fresh.update_old()
    fresh.S.setValue(np.linspace(0.2, 0.8, cells))
    fresh.mu.setValue(np.linspace(0.0, 3.0, cells))
    fresh.update_coefficients()
    s3 = default_solver()
    fresh.equation._prepareLinearSystem(var=None, solver=s3, boundaryConditions=(), dt=1e-3)
    np.testing.assert_allclose(A2, s3.matrix.matrix.toarray(), rtol=1e-13, atol=1e-13)


def _cli(*args):
    env = dict(os.environ, PYTHONPATH=os.path.join(os.path.dirname(__file__), ".."))
    return subprocess.run([sys.executable, "-m", "cavities", *args], capture_output=True, text=True,
                          env=env, timeout=300)


def test_cli_list_and_named_errors(tmp_path):
    out = _cli("list")
    assert out.returncode == 0 and "gas-liquid" in out.stdout and "fig2_5" in out.stdout
    bad = _cli("run", "gas-liquid", "--set", "phi0=1.5", "--out", str(tmp_path))
    assert bad.returncode == 2 and "phi0 = 1.5 is outside the allowed range (0, 1)" in bad.stderr
    bad = _cli("run", "nowhere")
    assert bad.returncode == 2 and "unknown scene 'nowhere'" in bad.stderr


def test_cli_run(tmp_path):
    out = _cli("run", "rigid-imbibition", "--cells", "32", "--t-end", "0.01", "--times", "0,0.005,0.01",
               "--set", "chi_prime=4", "--out", str(tmp_path), "--quiet")
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["status"] == "complete"
    meta = json.loads((tmp_path / "result.json").read_text())
    assert meta["options"]["chi_prime"] == 4


def test_our_flags_never_collide_with_fipy_flags():
    ours = set()
    for action in cli.build_parser()._subparsers._group_actions[0].choices.values():
        for a in action._actions:
            ours.update(s for s in a.option_strings if s.startswith("--"))
    assert not any(f in o or o in f for f in cli.FIPY_FLAGS for o in ours)


def test_repeated_set_flags_accumulate():
    # `--set a=1 --set b=2` must keep both (argparse's default for a repeated nargs="*"
    # flag keeps only the last, which silently dropped settings).
    args = cli.build_parser().parse_args(["run", "collapse", "--set", "D=0.3", "--set", "chi_gs=2", "Mr=3"])
    assert cli._set_pairs(args.set) == {"D": 0.3, "chi_gs": 2, "Mr": 3}


class _Stub:
    """The parts of :class:`cavities.contract.SteppedModel` the one-cell test models share."""

    def set_history(self, weight, c=0.0, older=None, dt=None, dt_old=None): pass
    def crossed_switch(self, before): return False


class _PinnedAtTheEdge(_Stub):
    """A one-cell 'model' whose every sweep tries to push its fraction to 1: each update is
    damped back inside (0, 1), so no sweep may count as converged, however small it gets."""

    evolved = ("f",)

    def __init__(self):
        self.f = np.array([0.999])

    def update_old(self): pass
    def set_time(self, t, dt=None): pass
    def limited_fields(self): return ("f",)
    def evolved_values(self): return {"f": self.f.copy()}
    def get_state(self): return {"f": self.f.copy()}
    def set_state(self, state, old=True): self.f = state["f"].copy()

    def sweep(self, dt, solver):
        self.f = self.f + 2 * (1.0 - self.f)  # overshoots 1 by as much as it was below it
        return 0.0

    def check_admissible(self):
        from cavities.errors import InadmissibleState
        if not (0 < self.f[0] < 1):
            raise InadmissibleState("f left (0, 1)")


def test_a_step_whose_updates_are_all_damped_fails_saying_so():
    from cavities.stepper import StepperOptions
    st = Stepper(_PinnedAtTheEdge(), StepperOptions(damping=True, max_sweeps=4, max_failures=2, dt0=1.0),
                 solver=object())
    with pytest.raises(RunFailed, match=r"no convergence in 4 sweeps \(update .*\): 4 of them damped"):
        st.step()
    assert st.stats.reasons == {"no convergence in max_sweeps sweeps": 2}  # the category is unchanged


class _Relaxing(_Stub):
    """A one-cell 'model' relaxing towards 1/2: every sweep converges at once."""

    def __init__(self):
        self.f, self.old = np.array([0.1]), np.array([0.1])

    def update_old(self): self.old = self.f.copy()
    def set_time(self, t, dt=None): pass
    def limited_fields(self): return ("f",)
    def evolved_values(self): return {"f": self.f.copy()}
    def get_state(self): return {"f": self.f.copy()}
    def set_state(self, state, old=True): self.f = state["f"].copy()
    def check_admissible(self): pass

    def sweep(self, dt, solver):
        self.f = (self.old + dt * 0.5) / (1 + dt)  # backward Euler for f' = 1/2 - f
        return 0.0


@pytest.mark.parametrize("stuck_error, accepted", [(1.05, True), (2.5, False)])
def test_a_time_error_that_does_not_fall_with_dt_is_accepted_on_the_last_attempt(stuck_error, accepted):
    """Near a non-smooth event the predictor's error estimate can stop falling with dt
    (four Fig 3.4 runs sat at 1.01-1.07 for 11 attempts).  On the last allowed attempt a
    converged step with an error up to stepper.LAST_ATTEMPT_TIME_ERROR is accepted and
    counted; a larger error still fails the run."""
    from cavities.stepper import ERROR_TARGET, LAST_ATTEMPT_TIME_ERROR, StepperOptions
    assert 1.05 < LAST_ATTEMPT_TIME_ERROR < 2.5
    st = Stepper(_Relaxing(), StepperOptions(time_rtol=0.1, dt0=1e-3, max_failures=6), solver=object())
    st.step()  # the first step has no predictor, hence no time error
    change = 1e-3

    def stuck(*args):  # an error that stays put whatever dt
        st._error_parts = (stuck_error * (st.options.time_atol + 0.1 * change), change)
        return stuck_error

    st._time_error = stuck
    if not accepted:
        with pytest.raises(RunFailed, match="failed 6 times.*time error 2.5 > 1"):
            st.step()
        return
    info = st.step()
    assert st.stats.rejected == 5 and st.stats.over_time_error == 1 and st.stats.steps == 2
    assert info.time_error == stuck_error
    shrink = ERROR_TARGET / stuck_error  # atol (1e-13) is a 1e-9 share of what is allowed
    assert info.dt == pytest.approx(1e-3 * 1.5 * shrink ** 5, rel=1e-6)


class _Growing(_Relaxing):
    """A one-cell 'model' f' = s f, backward Euler; each sweep halves the distance to the
    step's solution (a Newton iteration that contracts by 1/2)."""

    s = 100.0

    def __init__(self):
        self.f, self.old = np.array([1e-6]), np.array([1e-6])

    def sweep(self, dt, solver):
        self.f = self.f + 0.5 * (self.old / (1 - self.s * dt) - self.f)
        return 0.0


def test_time_error_control_settles_at_its_target_for_a_growing_mode():
    """Backward Euler's error estimate for f' = s f is s dt / (2 time_rtol) (the step's own
    change sets the scale), first order in dt.  The step control brings it to
    stepper.ERROR_TARGET: s dt settles at 2 ERROR_TARGET time_rtol.  (The square-root rule
    it replaced settled at 1.62 time_rtol, and its retries after a rejection failed again.)"""
    from cavities.stepper import ERROR_TARGET, StepperOptions
    model = _Growing()
    st = Stepper(model, StepperOptions(time_rtol=0.1, time_atol=1e-20, dt0=1e-5, tol=1e-14, max_sweeps=60,
                                       easy_sweeps=60, hard_sweeps=61), solver=object())
    errors = [st.step().time_error for _ in range(40)]
    assert errors[-1] == pytest.approx(ERROR_TARGET, rel=1e-6)
    assert model.s * st.dt == pytest.approx(2 * ERROR_TARGET * 0.1, rel=1e-6)
    assert st.stats.rejected == 0


def test_a_step_whose_time_error_is_certain_to_fail_is_rejected_before_converging():
    """After each sweep the Newton updates still to come are bounded by the last update
    (twice it, contracting by 1/2); a step whose error exceeds 1 even then is rejected at
    once, and its retry, at the step the error model predicts, is accepted."""
    from cavities.stepper import StepperOptions
    model = _Growing()
    st = Stepper(model, StepperOptions(time_rtol=0.1, time_atol=1e-20, dt0=1e-4, tol=1e-14, max_sweeps=60),
                 solver=object())
    st.step()
    st.dt = 3e-3  # s dt = 0.3: error about 1.5
    sweeps = st.stats.sweeps
    info = st.step()
    assert st.stats.reasons == {"time error > 1": 1}
    assert st.stats.sweeps - sweeps < 20 + 10  # the converged attempt alone takes ~ 40 sweeps
    assert info.time_error < 1.0 and info.dt < 3e-3


def test_an_under_resolved_interface_is_reported_before_the_run(capsys):
    """Gamma = 1e-5 on 300 cells: sqrt(Gamma) = 0.0032 is 0.95 cells (the issue's example)."""
    from cavities import scenes
    scene, p, o, cells, *_ = scenes.setup("formation", "fig3_1", {"Gamma": 1e-5}, 300)
    w = runner.resolution_warnings(scene, p, o, scene.domain(cells, o))
    assert len(w) == 3 and "0.95 cells" in w[0] and "at least 633" in w[0]
    scene, p, o, cells, *_ = scenes.setup("formation", "fig3_1", None, 500)
    assert runner.resolution_warnings(scene, p, o, scene.domain(cells, o)) == []  # 5 cells
    r = runner.run("gas-liquid", set_values={"Gamma": 1e-6}, cells=100, t_end=1e-6, progress=False)
    assert "warning: the interface width sqrt(Gamma)" in capsys.readouterr().err
    assert len(r.meta["warnings"]) == 1
    # on a 2D grid the suggestion is a grid (an annulus's NR x NTHETA) that resolves the interface
    scene, p, o, cells, *_ = scenes.setup("soft-injection", None, {"Theta": 1e-4}, (16, 64))
    w = runner.resolution_warnings(scene, p, o, scene.domain(cells, o))
    suggested = tuple(int(n) for n in w[0].rsplit("at least ", 1)[1].split("x"))
    assert len(suggested) == 2 and suggested[0] > 16 and suggested[1] > 64
    assert runner.resolution_warnings(scene, p, o, scene.domain(suggested, o)) == []


def test_single_precision_storage_keeps_the_fields_to_float32(tmp_path):
    """--precision single: the fields stored as float32 (the saved file is compressed), x, t
    and the energy series as float64; the stored fields are the run's to float32 rounding."""
    r = runner.run("rigid-imbibition", cells=40, t_end=0.02, times=(0.0, 0.02), out=str(tmp_path),
                   progress=False, precision="single")
    back = Result.load(str(tmp_path))
    assert back.meta["precision"] == "single"
    assert back["S_g"].dtype == np.float32 and back.t.dtype == np.float64
    assert back.series["energy"].dtype == np.float64
    np.testing.assert_allclose(back["S_g"], r["S_g"], rtol=1e-7, atol=0)
    assert not np.array_equal(back["S_g"].astype(float), r["S_g"])  # really rounded


def test_an_unknown_precision_stops_before_any_work(tmp_path):
    with pytest.raises(ParameterError, match="precision = 'half' is not allowed; allowed: double, single"):
        runner.run("rigid-imbibition", cells=40, t_end=0.02, out=str(tmp_path), progress=False, precision="half")
    assert not any(tmp_path.iterdir())


# -- nothing lost: signals and kill -9 (subprocess runs) ----------------------------------
def _background_run(out, ignore_sigint=False):
    """A Fig 3.1 run (about 30 s) in its own process, snapshots every 1e-4 from t = 0."""
    import signal as sig
    env = dict(os.environ, PYTHONPATH=os.path.join(os.path.dirname(__file__), ".."), OMP_NUM_THREADS="1")
    times = ",".join(f"{i * 1e-4:g}" for i in range(0, 200))
    pre = (lambda: sig.signal(sig.SIGINT, sig.SIG_IGN)) if ignore_sigint else None  # as `cmd &` in a script
    return subprocess.Popen([sys.executable, "-m", "cavities", "run", "formation", "--preset", "fig3_1",
                             "--t-end", "1", "--times", times, "--out", str(out), "--quiet"],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=pre)


def _wait_for_snapshots(out, proc, n=3, timeout=120):
    """Wait until the run's folder holds at least ``n`` snapshots; returns how many it held."""
    import time
    t0 = time.time()
    while time.time() - t0 < timeout:
        assert proc.poll() is None, proc.stderr.read()
        try:
            held = len(Result.load(str(out)).t)
            if held >= n:
                return held
        except (OSError, ValueError, KeyError):  # not written yet
            pass
        time.sleep(0.2)
    raise AssertionError(f"no {n} snapshots in {timeout} s")


@pytest.mark.parametrize("signame, ignore_sigint", [("SIGTERM", False), ("SIGINT", True)])
def test_a_signal_stops_a_run_and_keeps_everything(tmp_path, signame, ignore_sigint):
    """SIGTERM (timeout, a batch scheduler, a container stop) and SIGINT, also to a background
    process that started with SIGINT ignored, stop the run within seconds, with status
    "interrupted", every snapshot so far and the last accepted state on disk."""
    import signal as sig
    proc = _background_run(tmp_path, ignore_sigint)
    try:
        held = _wait_for_snapshots(tmp_path, proc)
        proc.send_signal(getattr(sig, signame))
        _, err = proc.communicate(timeout=20)
    finally:  # never leave the run going when the test fails
        proc.kill()
    assert proc.returncode == 128 + getattr(sig, signame), err
    assert f"interrupted by {signame}" in err
    saved = Result.load(str(tmp_path))
    assert saved.meta["status"] == "interrupted"
    assert len(saved.t) >= held + 1  # the snapshots taken, plus the last accepted state
    assert saved.t[-1] == saved.meta["t_reached"] > 0 and np.all(np.isfinite(saved["phi_g"]))


def test_kill_9_leaves_a_folder_that_loads_with_every_snapshot(tmp_path):
    """After kill -9 (no handler runs) the folder holds the snapshots written as they were
    taken (status "running"), each file whole."""
    import signal as sig
    proc = _background_run(tmp_path)
    try:
        held = _wait_for_snapshots(tmp_path, proc, n=4)
        proc.send_signal(sig.SIGKILL)
        proc.communicate(timeout=20)
    finally:
        proc.kill()
    saved = Result.load(str(tmp_path))
    assert saved.meta["status"] == "running"
    assert len(saved.t) >= held and saved.t[0] == 0.0
    np.testing.assert_allclose(saved.t, [i * 1e-4 for i in range(len(saved.t))], rtol=1e-9, atol=1e-15)
    assert saved["phi_g"].shape == (len(saved.t), 500) and np.all(np.isfinite(saved["phi_g"]))


def test_a_collapse_result_carries_the_piston_and_the_physical_positions(tmp_path):
    """On the piston-mapped mesh x is x*; result.npz adds delta per snapshot (the schedule's)
    and Result derives x_phys = delta + (1 - delta) x* per snapshot from it (not stored: it
    would be most of a compressed Fig 4.7 run)."""
    r = runner.run("collapse", cells=60, t_end=40.0, times=(0.0, 20.0, 40.0), out=str(tmp_path), progress=False)
    back = Result.load(str(tmp_path))
    delta = back.geometry["delta"]
    assert delta.shape == (3,) and delta[0] == 0.0 and 0 < delta[1] < delta[2]
    np.testing.assert_allclose(delta, [tot["delta"] for tot in r.meta["totals"]], rtol=0, atol=1e-15)
    assert back.geometry["x_phys"].shape == (3, 60)
    np.testing.assert_allclose(back.geometry["x_phys"], delta[:, None] + (1 - delta[:, None]) * back.x[None, :],
                               rtol=0, atol=1e-15)
    assert back.geometry["x_phys"][-1][0] > back.x[0]  # the cells moved with the piston
    with np.load(str(tmp_path / "result.npz")) as stored:
        assert "delta" in stored.files and "x_phys" not in stored.files
    assert back.geometry["volume"].sum() == pytest.approx(1.0)


def test_the_refined_1d_mesh_gives_the_fine_uniform_mesh_result():
    """refine_dx (Fig 2.5's small Gamma2 cases): cells of 2.5e-3 on [0, 0.3] (the cavity and its
    interface, 4 per sqrt(Gamma2)) and 5.8e-3 beyond, 240 in all, give the RMS distance from the
    sharp-interface solution of a uniform 400-cell mesh of 2.5e-3 to 1e-4 (measured 3e-6) and
    its outlet porosity to 1e-3 (2.3e-4; the coarse part's error), conserving the solid."""
    from cavities.analysis.sharp_interface import rms_against_sharp
    runs = {name: runner.run("liquid-solid", progress=False, t_end=5.0, cells=cells, set_values=values)
            for name, cells, values in (("refined", 120, {"Gamma2": 1e-4, "refine_dx": 2.5e-3}),
                                        ("uniform", 400, {"Gamma2": 1e-4}))}
    dx = np.diff(runs["refined"].x)
    assert len(runs["refined"].x) == 240 and dx.min() == pytest.approx(2.5e-3) and dx.max() > 2 * dx.min()
    rms = {k: rms_against_sharp(r)[0] for k, r in runs.items()}
    assert rms["refined"] == pytest.approx(rms["uniform"], rel=1e-4)
    assert runs["refined"]["phi"][-1][-1] == pytest.approx(runs["uniform"]["phi"][-1][-1], abs=1e-3)
    for r in runs.values():
        assert np.ptp([t["solid"] for t in r.meta["totals"]]) < 1e-12

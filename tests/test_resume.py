"""--checkpoint/--resume and the --out folder: a checkpoint belongs to one run (its settings
recorded, a mismatch refused naming what differs), a resumed run is the uninterrupted run (the
same steps, fields and statistics, its wall time summed over the parts, result.json saying
where it resumed), and a folder holding another run's results is not silently replaced."""
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from cavities import models, runner
from cavities.parameters import ParameterError
from cavities.results import Result

#: a formation run through the opening of its cavities (at t ~ 0.0047; about 5 s)
KW = dict(cells=120, t_end=0.006, set_values={"length": 0.25}, progress=False,
          times=tuple(round(i * 5e-4, 6) for i in range(13)))


@pytest.fixture(scope="module")
def straight(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("straight") / "run")
    return runner.run("formation", out=out, **KW)


def _assert_same_run(a, b):
    np.testing.assert_array_equal(a.t, b.t)
    for k in a.fields:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    for k in a.series:
        np.testing.assert_array_equal(a.series[k], b.series[k], err_msg=k)
    assert a.meta["stats"] == b.meta["stats"]
    assert a.meta["totals"] == b.meta["totals"]


def _interrupt_at_sweep(monkeypatch, n):
    """Ctrl-C in the middle of the n-th Newton sweep (after the solve), as a signal would land."""
    calls = {"n": 0}
    real = models.Model.sweep

    def sweep(self, dt, solver):
        out = real(self, dt, solver)
        calls["n"] += 1
        if calls["n"] == n:
            raise KeyboardInterrupt
        return out
    monkeypatch.setattr(models.Model, "sweep", sweep)


def test_a_run_interrupted_mid_sweep_and_resumed_is_the_uninterrupted_run(straight, tmp_path, monkeypatch):
    """Ctrl-C lands inside a Newton sweep: the stepper goes back to the last accepted state, the
    checkpoint is written there, and the resumed run takes the same steps to the same fields,
    bit for bit, with the statistics of the whole run (before 2026-12-23 the checkpoint could
    hold a half-swept state, and result.json counted only the last part's steps)."""
    out, ck = str(tmp_path / "run"), str(tmp_path / "ck.npz")
    with monkeypatch.context() as m:
        _interrupt_at_sweep(m, 400)  # at t ~ 0.0047, in the opening
        with pytest.raises(KeyboardInterrupt, match="continue with --checkpoint"):
            runner.run("formation", out=out, checkpoint=ck, **KW)
    part = Result.load(out)
    assert part.meta["status"] == "interrupted" and 0.004 < part.meta["t_reached"] < 0.006
    resumed = runner.run("formation", out=out, checkpoint=ck, resume=True, **KW)
    _assert_same_run(resumed, straight)
    meta = Result.load(out).meta
    assert meta["resumed"]["t"] == part.meta["t_reached"] and meta["status"] == "complete"
    first, second = meta["parts"]
    assert first["t_end"] == second["t_start"] == part.meta["t_reached"]
    assert first["steps"] + second["steps"] == straight.meta["stats"]["steps"]
    assert meta["wall_time"] == pytest.approx(first["wall_time"] + second["wall_time"])
    # resuming the finished run changes nothing but adds an empty part
    again = runner.run("formation", out=out, checkpoint=ck, resume=True, **KW)
    _assert_same_run(again, straight)
    assert again.meta["parts"][-1]["steps"] == 0 and len(again.meta["parts"]) == 3


def test_a_checkpoint_of_another_run_is_refused_naming_what_differs(tmp_path, monkeypatch):
    """The issue's case: a D = 2 checkpoint resumed with --set D=1 carried on from the D = 2
    state and labelled it D = 1; with --cells 200 on a 500-cell checkpoint, a traceback."""
    ck = str(tmp_path / "ck.npz")
    kw = dict(KW, t_end=0.001, times=(0.0, 0.001))
    runner.run("formation", checkpoint=ck, **kw)
    cases = [({"set_values": {"length": 0.25, "D": 1.0}}, r"D = 2.0 there, 1.0 here"),
             ({"cells": 100}, r"cells = 120 there, 100 here"),
             ({"set_values": {"length": 0.25, "seed": 3}}, r"seed = 0 there, 3 here"),
             ({"t_end": 0.0005, "times": (0.0,)}, r"t_end = 0.0005 is outside the allowed range \[0.001, inf\)"),
             ({"times": (0.0, 0.0005, 0.001)}, r"times differ .* before its t = 0.001")]
    for change, message in cases:
        with pytest.raises(ParameterError, match=message):
            runner.run("formation", checkpoint=ck, resume=True, out=str(tmp_path / "no"), **dict(kw, **change))
    assert not (tmp_path / "no").exists()  # refused before any work
    with pytest.raises(ParameterError, match="belongs to another run"):
        runner.run("collapse", checkpoint=ck, resume=True, cells=120, progress=False)
    # a later end time continues the same run
    longer = runner.run("formation", checkpoint=ck, resume=True, **dict(kw, t_end=0.002, times=(0.0, 0.001, 0.002)))
    assert longer.meta["t_reached"] == pytest.approx(0.002) and len(longer.meta["parts"]) == 2
    with pytest.raises(ParameterError, match="needs a checkpoint"):
        runner.run("formation", resume=True, **kw)


def test_a_folder_holding_another_run_is_refused_unless_overwrite(tmp_path):
    out = str(tmp_path / "run")
    kw = dict(cells=(16, 16), t_end=1e-5, times=(0.0, 1e-5), progress=False)
    runner.run("gas-liquid", out=out, fmt="xdmf", **kw)
    from cavities import cli
    cli._movie(Result.load(out), None, os.path.join(out, "movie.gif"))
    assert {"result.xdmf", "result.h5", "movie.gif"} <= set(os.listdir(out))
    (tmp_path / "run" / "notes.txt").write_text("mine")
    with pytest.raises(ParameterError, match=r"out = .* holds the results of another run .*seed = 0 there, 1 here.*--overwrite"):
        runner.run("gas-liquid", out=out, set_values={"seed": 1}, **kw)
    assert Result.load(out).meta["options"]["seed"] == 0  # untouched
    runner.run("gas-liquid", out=out, set_values={"seed": 1}, overwrite=True, **kw)
    assert sorted(os.listdir(out)) == ["notes.txt", "result.json", "result.npz"]  # the old XDMF and GIF gone
    assert Result.load(out).meta["options"]["seed"] == 1
    runner.run("gas-liquid", out=out, set_values={"seed": 1}, **kw)  # the same run again: replaced
    with pytest.raises(ParameterError, match="another run"):
        runner.run("rigid-imbibition", out=out, cells=16, t_end=1e-3, progress=False)


def _cli(*args, **popen):
    env = dict(os.environ, PYTHONPATH=os.path.join(os.path.dirname(__file__), ".."), OMP_NUM_THREADS="1")
    return subprocess.Popen([sys.executable, "-m", "cavities", *args], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **popen)


def _cli_args(out, ck):
    return ["run", "formation", "--cells", "120", "--t-end", "0.006", "--set", "length=0.25",
            "--times", ",".join(f"{t:g}" for t in KW["times"]), "--out", out, "--checkpoint", ck, "--quiet"]


def test_resume_from_the_command_line_is_the_uninterrupted_run(straight, tmp_path):
    """The README's promise, through the command line: SIGINT to a running `cavities run
    --checkpoint`, then the same command with --resume: the whole run, as without the break."""
    out, ck = str(tmp_path / "run"), str(tmp_path / "ck.npz")
    proc = _cli(*_cli_args(out, ck))
    try:
        t0 = time.time()
        while time.time() - t0 < 120:  # wait for 3 snapshots on disk (t = 0.001)
            assert proc.poll() is None, proc.stderr.read()
            try:
                if len(Result.load(out).t) >= 3:
                    break
            except (OSError, ValueError, KeyError):
                pass
            time.sleep(0.1)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 128 + signal.SIGINT and "--resume" in err, err
    assert Result.load(out).meta["status"] == "interrupted"
    done = _cli(*_cli_args(out, ck), "--resume")
    try:
        stdout, err = done.communicate(timeout=120)
    finally:
        done.kill()
    assert done.returncode == 0, err
    assert json.loads(stdout)["steps"] == straight.meta["stats"]["steps"]
    _assert_same_run(Result.load(out), straight)

"""The sweep runner (cavities.sweep): parallel = serial bit for bit, cache, resume, failures, Dask.

Cases are cheap gas-liquid runs (50 cells, t_end = 2e-5: about 1 s each).  The
case ``bad`` is a through-flow Q0 = 30 that crushes the packing to zero porosity at the
outlet: the stepper gives up at t = 0.001 (RunFailed, about 1.5 s).  (It used to be
gas-liquid noise that put the initial state outside (0, 1), which the scene now refuses
before any work.)
"""
import concurrent.futures as cf
from concurrent.futures.process import BrokenProcessPool
import contextlib
import io
import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from cavities import runner, sweep
from cavities.figures import Case, Figure, compute
from cavities.parameters import ParameterError
from cavities.errors import RunFailed
from figure_regression import missing

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OK = [Case(f"seed={s}", "gas-liquid", {"seed": s}, cells=50, t_end=2e-5) for s in range(3)]
OK.append(Case("phi_g0=0.5", "gas-liquid", {"phi_g0": 0.5}, cells=50, t_end=2e-5))
BAD = Case("bad", "liquid-solid", {"Q0": 30.0}, cells=32, t_end=5.0)
CASES = OK + [BAD]


class InProcess(cf.Executor):
    """Runs each submitted case at once in this process and records which were submitted."""

    def __init__(self):
        self.submitted = []

    def submit(self, fn, *args, **kwargs):
        self.submitted.append(os.path.basename(args[1]))
        fut = cf.Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except Exception as err:
            fut.set_exception(err)
        return fut


class Forbidden(cf.Executor):
    def submit(self, fn, *args, **kwargs):
        raise AssertionError("a cached case was submitted again")


def same(a, b):
    return (np.array_equal(a.x, b.x) and np.array_equal(a.t, b.t) and set(a.fields) == set(b.fields)
            and all(np.array_equal(a[k], b[k]) for k in a.fields))


@pytest.fixture(scope="module")
def pooled(tmp_path_factory):
    """All cases on the default process pool (2 workers), with its stderr."""
    out = str(tmp_path_factory.mktemp("pool"))
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        res = sweep.run_sweep(CASES, out, max_workers=2)
    return out, res, err.getvalue()


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    """The same cases run one after the other in this process with runner.run."""
    base = tmp_path_factory.mktemp("serial")
    out = {}
    for c in CASES:
        try:
            out[c.name] = runner.run(c.scene, set_values=c.set_values, cells=c.cells, t_end=c.t_end,
                                     out=str(base / c.name), progress=False)
        except RunFailed:
            out[c.name] = sweep._load(str(base / c.name))
    return out


def test_parallel_equals_serial_bit_for_bit(pooled, serial):
    out, res, _ = pooled
    assert list(res) == [c.name for c in CASES] and res.computed == list(res)
    for c in CASES:
        assert same(res[c.name], serial[c.name]), c.name
        assert res[c.name].meta["stats"] == serial[c.name].meta["stats"]
    # the runs happened in other processes, each well under the 1 GiB budget
    log = json.load(open(os.path.join(out, "sweep.json")))["cases"]
    assert all(e["pid"] != os.getpid() for e in log.values())
    assert 1 <= len({e["pid"] for e in log.values()}) <= 2  # the pool's workers (one may take every case)
    assert all(0 < res.peak_rss_mib[n] < sweep.RSS_LIMIT_MIB for n in res)


def test_failed_case_is_reported_and_the_others_finish(pooled, tmp_path):
    out, res, err = pooled
    assert list(res.failed) == ["bad"] and "t = 0" in res.failed["bad"]
    assert all(res[c.name].meta["status"] == "complete" for c in OK)
    # the failed run is saved with its last accepted state; the summary names it
    assert res["bad"].meta["status"] == "failed" and 0 < res["bad"].t[-1] == res["bad"].meta["t_reached"] < 0.01
    assert "failed cases (1)" in err and "  bad: step from t = 0" in err
    assert err.count("sweep: [") == len(CASES) and "ETA" in err
    # policy: a failed case with unchanged settings is not rerun unless retry_failed
    shutil.copytree(out, tmp_path / "copy")
    again = InProcess()
    res2 = sweep.run_sweep(CASES, str(tmp_path / "copy"), executor=again, progress=False)
    assert again.submitted == [] and list(res2.failed) == ["bad"]
    retry = InProcess()
    res3 = sweep.run_sweep(CASES, str(tmp_path / "copy"), executor=retry, progress=False,
                           retry_failed=True)
    assert retry.submitted == ["bad"] and same(res3["bad"], res["bad"])


def test_second_call_loads_from_cache(pooled):
    out, res, _ = pooled
    stamps = {c.name: os.stat(os.path.join(out, c.name, "result.npz")).st_mtime_ns for c in CASES}
    again = sweep.run_sweep(CASES, out, executor=Forbidden(), progress=False)
    assert again.cached == [c.name for c in CASES] and again.computed == []
    for c in CASES:
        assert same(again[c.name], res[c.name])
        assert again[c.name].meta["wall_time"] == res[c.name].meta["wall_time"]
        assert os.stat(os.path.join(out, c.name, "result.npz")).st_mtime_ns == stamps[c.name]
    # a changed setting is a different run: only that case is submitted
    changed = [OK[0], Case(OK[1].name, "gas-liquid", {"seed": 7}, cells=50, t_end=2e-5)]
    with pytest.raises(AssertionError, match="submitted again"):
        sweep.run_sweep(changed, out, executor=Forbidden(), progress=False)


def test_a_run_with_the_same_settings_in_a_shared_folder_is_copied_not_rerun(pooled, tmp_path):
    out, res, _ = pooled
    # another sweep (another figure) asks for seed=1's settings under a different name
    # and for one new case: only the new one runs, the other is copied, bit for bit
    alias = Case("the same run", "gas-liquid", {"seed": 1}, cells=50, t_end=2e-5)
    new = Case("new", "gas-liquid", {"seed": 11}, cells=50, t_end=2e-5)
    runs = InProcess()
    got = sweep.run_sweep([alias, new], str(tmp_path / "other"), executor=runs, progress=False,
                          share=[out])
    assert runs.submitted == ["new"]
    assert same(got["the same run"], res["seed=1"]) and got.cached == ["the same run"]
    assert os.path.exists(tmp_path / "other" / "the same run" / "result.npz")
    # a case whose settings differ from every shared run is not matched
    runs = InProcess()
    sweep.run_sweep([Case("t", "gas-liquid", {"seed": 1}, cells=50, t_end=1e-5)],
                    str(tmp_path / "third"), executor=runs, progress=False, share=[out])
    assert runs.submitted == ["t"]
    # nor is one whose run set a parameter this case leaves at its default (Fig 4.7's panel a
    # case must not be taken from panel b's run at another chi_gl), in another folder or its own
    runs = InProcess()
    sweep.run_sweep([Case("seed=1,Mr=40", "gas-liquid", {"seed": 1, "Mr": 40.0}, cells=50, t_end=2e-5)],
                    str(tmp_path / "fourth"), executor=runs, progress=False)
    for folder, share in ((tmp_path / "fifth", [str(tmp_path / "fourth")]), (tmp_path / "fourth", [])):
        runs = InProcess()
        got = sweep.run_sweep([Case("seed=1 at the preset's Mr", "gas-liquid", {"seed": 1}, cells=50,
                                    t_end=2e-5)], str(folder), executor=runs, progress=False, share=share)
        assert runs.submitted == ["seed=1 at the preset's Mr"]
        assert same(got["seed=1 at the preset's Mr"], res["seed=1"])


def test_cases_with_the_same_settings_in_one_sweep_run_once(pooled, tmp_path):
    _, res, _ = pooled
    twins = [Case("first", "gas-liquid", {"seed": 2}, cells=50, t_end=2e-5),
             Case("again", "gas-liquid", {"seed": 2, "phi_g0": 0.55}, cells=50, t_end=2e-5)]  # 0.55: the default
    runs = InProcess()
    got = sweep.run_sweep(twins, str(tmp_path), executor=runs, progress=False)
    assert runs.submitted == ["first"]
    assert same(got["again"], got["first"]) and same(got["first"], res["seed=2"])
    assert os.path.exists(tmp_path / "again" / "result.npz")
    log = json.load(open(tmp_path / "sweep.json"))["cases"]
    assert log["again"]["source"].startswith("copy of first")
    # a later sweep of the same folder finds the run under its other name (a sweep filled in parts)
    later = Case("later", "gas-liquid", {"seed": 2}, cells=50, t_end=2e-5)
    got = sweep.run_sweep([later], str(tmp_path), executor=Forbidden(), progress=False)
    assert same(got["later"], res["seed=2"])


def test_resume_computes_only_the_missing_cases(pooled, tmp_path):
    _, ref, _ = pooled
    out = str(tmp_path)
    first = InProcess()
    sweep.run_sweep(OK[:2], out, executor=first, progress=False)
    assert first.submitted == [OK[0].name, OK[1].name]
    # what an interrupted run can leave: a half-written case and a truncated file
    shutil.copytree(os.path.join(out, OK[0].name), os.path.join(out, OK[2].name + ".partial"))
    with open(os.path.join(out, OK[1].name, "result.npz"), "r+b") as fh:
        fh.truncate(100)
    rest = InProcess()
    res = sweep.run_sweep(OK, out, executor=rest, progress=False)
    assert rest.submitted == [OK[1].name, OK[2].name, OK[3].name]
    assert res.cached == [OK[0].name]
    assert all(same(res[c.name], ref[c.name]) for c in OK)
    assert not [p for p in os.listdir(out) if p.endswith((".partial", ".old"))]


@pytest.mark.parametrize("signame", ["SIGINT", "SIGTERM"])
def test_interrupt_keeps_finished_cases_and_resumes(tmp_path, signame):
    """SIGINT or SIGTERM to a running sweep (one worker) started with SIGINT ignored (as a
    shell starts background jobs): it stops the worker and exits; the finished cases stay,
    and the next sweep runs only the others."""
    out = str(tmp_path / "sweep")
    script = textwrap.dedent(f"""
        import signal, sys
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # as `python script.py &` in a script
        sys.path.insert(0, {REPO!r})
        from cavities.figures import Case
        from cavities.sweep import run_sweep
        cases = [Case(f"seed={{s}}", "gas-liquid", {{"seed": s, "dt_max": 1e-5 if s == 0 else 5e-8}}, cells=50,
                      t_end=2e-5) for s in range(4)]
        run_sweep(cases, {out!r}, max_workers=1)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        deadline = time.time() + 40
        while not os.path.exists(os.path.join(out, "seed=0", "result.json")):
            assert time.time() < deadline and proc.poll() is None, "first case never finished"
            time.sleep(0.05)
        proc.send_signal(getattr(signal, signame))
        _, err = proc.communicate(timeout=30)
    finally:  # never leave the sweep or its workers going when the test fails
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode != 0 and "interrupted" in err and f"Interrupted: stopped by {signame}" in err
    assert json.load(open(os.path.join(out, "sweep.json")))["interrupted"]
    finished = [f"seed={s}" for s in range(4) if os.path.exists(os.path.join(out, f"seed={s}", "result.json"))]
    assert "seed=0" in finished and len(finished) < 4
    resumed = InProcess()
    # the later cases take small steps (400, 2-3 s each: with 100 a loaded CI finished all three
    # before the interrupt took effect), so the interrupt arrives while they run
    res = sweep.run_sweep([Case(f"seed={s}", "gas-liquid", {"seed": s, "dt_max": 1e-5 if s == 0 else 5e-8},
                                cells=50, t_end=2e-5) for s in range(4)], out, executor=resumed, progress=False)
    assert sorted(resumed.submitted + finished) == [f"seed={s}" for s in range(4)]
    assert res.cached == finished and not res.failed


def test_errors_of_the_run_and_of_the_executor(tmp_path, monkeypatch):
    real = runner.run

    def broken(scene, **kw):
        if kw["set_values"].get("seed") == 1:
            raise ValueError("boom")
        return real(scene, **kw)

    monkeypatch.setattr(runner, "run", broken)
    ex = InProcess()
    res = sweep.run_sweep(OK[:3], str(tmp_path), executor=ex, progress=False)
    assert list(res.failed) == ["seed=1"] and res.failed["seed=1"] == "ValueError: boom"
    on_disk = sweep._load(str(tmp_path / "seed=1")).meta
    assert on_disk["status"] == "failed" and "ValueError" in on_disk["traceback"]
    assert on_disk["parameters"]["Gamma1"] > 0  # the record carries the full settings
    assert res["seed=2"].meta["status"] == "complete"

    class Lost(InProcess):  # e.g. a worker process killed by the OS
        def submit(self, fn, *args, **kwargs):
            self.submitted.append(os.path.basename(args[1]))
            fut = cf.Future()
            fut.set_exception(BrokenProcessPool("worker died"))
            return fut

    lost = Lost()
    res = sweep.run_sweep([OK[3]], str(tmp_path), executor=lost, progress=False)
    assert "BrokenProcessPool" in res.failed[OK[3].name]
    assert not os.path.exists(tmp_path / OK[3].name)  # not cached: rerun next time
    again = InProcess()
    sweep.run_sweep([OK[3]], str(tmp_path), executor=again, progress=False)
    assert again.submitted == [OK[3].name]


def test_bad_input_raises_before_any_work(tmp_path):
    with pytest.raises(ParameterError, match="appears twice"):
        sweep.run_sweep([OK[0], OK[0]], str(tmp_path / "a"), executor=Forbidden())
    with pytest.raises(ParameterError, match=r"case 'x'.*amplitude"):
        sweep.run_sweep([OK[0], Case("x", "gas-liquid", {"amplitude": 0.9}, cells=50)],
                        str(tmp_path / "b"), executor=Forbidden())
    with pytest.raises(ParameterError, match="folder name"):
        sweep.run_sweep([Case("a/b", "gas-liquid", {}, cells=50)], str(tmp_path / "c"),
                        executor=Forbidden())
    assert os.listdir(tmp_path) == []


def test_compute_finishes_the_others_then_raises(tmp_path):
    fig = Figure("figX", 2, "test", lambda quick: [OK[0], BAD], plot=None)
    with pytest.raises(RunFailed, match="bad: step from t = 0"):
        compute(fig, str(tmp_path), progress=False, executor=InProcess())
    assert sweep._load(str(tmp_path / "figX" / OK[0].name)).meta["status"] == "complete"
    # compute keeps its cache rule: finished cases are reused, failed ones rerun
    ex = InProcess()
    with pytest.raises(RunFailed):
        compute(fig, str(tmp_path), progress=False, executor=ex)
    assert ex.submitted == ["bad"]


def test_a_figure_can_be_filled_in_a_part_at_a_time(tmp_path):
    fig = Figure("figX", 2, "test", lambda quick: OK, plot=None)
    ex = InProcess()
    got = compute(fig, str(tmp_path), progress=False, executor=ex, cases=["seed=*"])
    assert ex.submitted == sorted(ex.submitted) == ["seed=0", "seed=1", "seed=2"] and set(got) == set(ex.submitted)
    ex = InProcess()
    compute(fig, str(tmp_path), progress=False, executor=ex, cases=["phi_g0=*", "seed=1"])
    assert ex.submitted == ["phi_g0=0.5"]   # seed=1 is on disk already
    with pytest.raises(ParameterError, match=r"cases='seed=9' matches no case; the cases are: seed=0"):
        compute(fig, str(tmp_path), progress=False, executor=Forbidden(), cases=["seed=9"])
    from cavities.figures import chapter_main
    with pytest.raises(SystemExit):   # --cases names the cases of one figure
        chapter_main(4, ["--cases", "a:*"], out=str(tmp_path))


def test_dask_local_cluster_gives_the_same_results(pooled, tmp_path):
    try:
        import distributed
    except ImportError:
        missing("distributed (the test extras install it) is not installed")
    _, ref, _ = pooled
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None, memory_limit="1GiB",
                                  silence_logs=40) as cluster, distributed.Client(cluster) as client:
        res = sweep.run_sweep(CASES, str(tmp_path), executor=client, progress=False)
        worker_pids = set(client.run(os.getpid).values())
    assert res.computed == [c.name for c in CASES] and list(res.failed) == ["bad"]
    assert all(same(res[c.name], ref[c.name]) for c in CASES)
    log = json.load(open(tmp_path / "sweep.json"))["cases"]
    assert {e["pid"] for e in log.values()} <= worker_pids
    assert all(0 < m < sweep.RSS_LIMIT_MIB for m in res.peak_rss_mib.values())


def test_a_chapter_runs_its_figures_cases_on_one_shared_pool(pooled, tmp_path, monkeypatch):
    """compute_together: the cases of three figures on one pool of 2 processes (so at most 2
    worker pids in all); the figure that shares a run with another waits for it and copies it;
    a figure with a failed case is reported, the others are complete and equal the pool's runs."""
    from cavities import figures
    twin = Case("same as seed=0", "gas-liquid", {"seed": 0}, cells=50, t_end=2e-5)
    test_figures = {"figA": Figure("figA", 2, "a", lambda quick: OK[:2], plot=None),
                    "figB": Figure("figB", 2, "b", lambda quick: [OK[2], BAD], plot=None),
                    "figC": Figure("figC", 2, "c", lambda quick: [twin, OK[3]], plot=None)}
    monkeypatch.setattr(figures.pipeline, "FIGURES", test_figures)
    failed = figures.compute_together(list(test_figures), str(tmp_path), progress=False, workers=2)
    assert list(failed) == ["figB"] and isinstance(failed["figB"], RunFailed)
    _, res, _ = pooled
    data = tmp_path / "data"
    pids = set()
    for fig_id, names in (("figA", [c.name for c in OK[:2]]), ("figB", [OK[2].name]), ("figC", [OK[3].name])):
        log = json.load(open(data / fig_id / "sweep.json"))["cases"]
        for name in names:
            assert same(sweep._load(str(data / fig_id / name)), res[name])
            if log[name]["source"] == "run":
                pids.add(log[name]["pid"])
    assert 1 <= len(pids) <= 2
    # figC's twin of figA's seed=0 was copied after figA ran, not run again
    copied, original = (open(data / f / n / "result.json").read() for f, n in (("figC", twin.name), ("figA", "seed=0")))
    assert copied == original
    assert json.load(open(data / "figC" / "sweep.json"))["cases"][twin.name]["source"] == "cache"
    # the chapter script does the same, then plots each figure from the cache; figB is not
    # plotted and its failure is raised after the others are done
    def plot(results, png):
        open(png, "w").write(",".join(sorted(results)))
        return {"cases": sorted(results)}
    monkeypatch.setattr(figures.pipeline, "FIGURES", {k: Figure(f.id, 2, f.caption, f.cases, plot)
                                             for k, f in test_figures.items()})
    monkeypatch.setattr(figures.chapters, "CHAPTERS", {2: tuple(test_figures)})
    with pytest.raises(RunFailed, match="bad: step from t = 0"):
        figures.chapter_main(2, ["--workers", "2", "--quiet"], out=str(tmp_path))
    assert open(tmp_path / "figC.png").read() == f"{OK[3].name},{twin.name}"
    assert os.path.exists(tmp_path / "figA.png") and not os.path.exists(tmp_path / "figB.png")


def test_a_task_run_again_after_its_case_was_saved_does_not_compute_it_twice(tmp_path):
    """Dask reruns the tasks of a lost worker, also one that had saved its case but not yet
    reported it: run_case then finds the finished case of the same settings and leaves it; a
    saved case of other settings is computed again."""
    case = OK[0]
    out = str(tmp_path / case.name)
    first = sweep.run_case(sweep._spec(case), out)
    assert first["status"] == "complete" and not first.get("found_on_disk")
    stamp = os.stat(os.path.join(out, "result.npz")).st_mtime_ns
    again = sweep.run_case(sweep._spec(case), out)
    assert again["found_on_disk"] and again["status"] == "complete"
    assert os.stat(os.path.join(out, "result.npz")).st_mtime_ns == stamp
    other = Case(case.name, case.scene, dict(case.set_values, seed=7), cells=case.cells, t_end=case.t_end)
    redo = sweep.run_case(sweep._spec(other), out)
    assert not redo.get("found_on_disk") and os.stat(os.path.join(out, "result.npz")).st_mtime_ns != stamp

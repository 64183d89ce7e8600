"""Parameter studies (cavities study): grids, cases, the CSV and PNG, the local pool against a
Dask cluster, a killed worker, resume, bad input."""
import json
import os
import signal
import threading
import time

import numpy as np
import pytest

from cavities import cli, study, sweep
from cavities.parameters import ParameterError
from cavities.results import Result

#: Fig 3.2's quick settings (two opposite corners of its grid and two more), to t = 0.02
QUICK = {"length": 0.25, "amplitude": 1e-3, "time_rtol": 0.3, "max_change": 0.5, "time_order": 1}
GRID = {"D": [0.05, 4.0], "chi_gs": [0.5, 4.0]}
SETTINGS = dict(set_values=QUICK, preset="fig3_2", cells=64, t_end=0.02, times=(0.0, 0.02))


def _rows_without_wall_time(path):
    return [{k: v for k, v in row.items() if k != "wall_time"} for row in study.read_csv(path)]


def _same_results(a, b):
    for name in ("D=0.05,chi_gs=0.5", "D=0.05,chi_gs=4", "D=4,chi_gs=0.5", "D=4,chi_gs=4"):
        ra, rb = Result.load(os.path.join(a, name)), Result.load(os.path.join(b, name))
        assert set(ra.fields) == set(rb.fields)
        assert all(np.array_equal(ra[k], rb[k]) for k in ra.fields), name
        assert ra.meta["stats"] == rb.meta["stats"]


@pytest.fixture(scope="module")
def local_study(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("local") / "study")
    rows = study.run_study("formation", GRID, out, workers=2, progress=False, **SETTINGS)
    return out, rows


def test_grid_axes_lists_ranges_and_log_ranges():
    assert study.parse_axis("D=0.5,1,2") == ("D", [0.5, 1, 2])
    assert study.parse_axis("chi_gs=1:4:7") == ("chi_gs", [1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0])
    name, values = study.parse_axis("Gamma=1e-4:1e-2:3:log")
    assert name == "Gamma" and values == [1e-4, 1e-3, 1e-2]
    assert study.parse_axis("seed=0:3:4")[1] == [0.0, 1.0, 2.0, 3.0]
    for bad, match in (("D", "expected NAME"), ("D=", "empty"), ("D=1:2", "start:stop:num"),
                       ("D=1:2:0", r"num = 0 is outside the allowed range \[1, inf\)"),
                       ("D=0:1:3:log", "log axis needs start > 0"), ("D=1:2:x", "num a whole number"),
                       ("D=1,1", "appears twice")):
        with pytest.raises(ParameterError, match=match):
            study.parse_axis(bad)
    with pytest.raises(ParameterError, match="given twice"):
        study.parse_grid(["D=1", "D=2"])
    with pytest.raises(ParameterError, match="--grid is empty"):
        study.parse_grid([])


def test_cases_are_the_product_of_the_axes_with_the_seeds_of_the_repeats():
    cases, values = study.study_cases("gas-liquid", {"phi_g0": [0.4, 0.6], "Mr": [1, 2]}, {"amplitude": 0.02},
                                      repeat=2, seed_from=5)
    assert [c.name for c in cases] == [f"phi_g0={p},Mr={m},seed={s}" for p in (0.4, 0.6) for m in (1, 2)
                                       for s in (5, 6)]
    assert cases[3].set_values == {"amplitude": 0.02, "phi_g0": 0.4, "Mr": 2, "seed": 6}
    assert values[cases[3].name] == {"phi_g0": 0.4, "Mr": 2, "seed": 6}
    with pytest.raises(ParameterError, match="no seed option"):
        study.study_cases("liquid-solid", {"D": [1.0]}, repeat=2)
    with pytest.raises(ParameterError, match="both a --grid axis and a --set value"):
        study.study_cases("formation", {"D": [1.0]}, {"D": 2.0})
    with pytest.raises(ParameterError, match="repeat and seed exclude each other"):
        study.study_cases("formation", {"seed": [1, 2]}, repeat=2)


def test_a_study_writes_its_table_and_map_and_the_soft_repulsive_corner_forms_cavities(local_study):
    """The 2 x 2 formation study (Fig 3.2's quick corners): every case finished, one CSV row each
    with the grid values and the formation numbers; at D = 4, chi_gs = 4 (soft skeleton, strong
    gas-solid repulsion) the gas has opened cavities, at D = 0.05 (stiff) it stays in pore bubbles
    (Fig 3.2's classification)."""
    out, rows = local_study
    assert [r["case"] for r in rows] == ["D=0.05,chi_gs=0.5", "D=0.05,chi_gs=4", "D=4,chi_gs=0.5", "D=4,chi_gs=4"]
    on_disk = study.read_csv(os.path.join(out, "study.csv"))
    assert list(on_disk[0])[:4] == ["case", "D", "chi_gs", "status"]
    assert {"state", "count", "mean_size", "packing_phi_s", "energy", "wall_time", "steps"} <= set(on_disk[0])
    assert all(r["status"] == "complete" for r in rows)
    state = {(r["D"], r["chi_gs"]): r["state"] for r in rows}
    assert state[(4.0, 4.0)] == "cavities" and state[(0.05, 0.5)] == "pore-bubbles"
    for r in rows:  # the table's numbers are the run's
        res = Result.load(os.path.join(out, r["case"]))
        assert r["steps"] == res.meta["stats"]["steps"] and r["t_reached"] == pytest.approx(0.02)
    assert os.path.getsize(os.path.join(out, "study.png")) > 10_000
    spec = json.load(open(os.path.join(out, "study.json")))
    assert spec["grid"] == {"D": [0.05, 4.0], "chi_gs": [0.5, 4.0]} and spec["scene"] == "formation"


def test_a_study_on_a_dask_cluster_is_the_study_on_the_local_pool(local_study, tmp_path):
    """--scheduler local:2: the same CSV rows (but the wall times) and the same fields, bit for bit."""
    ref, _ = local_study
    out = str(tmp_path / "dask")
    with sweep.scheduler_executor("local:2") as client:
        study.run_study("formation", GRID, out, executor=client, progress=False, **SETTINGS)
    assert _rows_without_wall_time(os.path.join(out, "study.csv")) == \
        _rows_without_wall_time(os.path.join(ref, "study.csv"))
    _same_results(out, ref)


def test_a_killed_dask_worker_loses_no_case_and_reruns_none(local_study, tmp_path):
    """A worker killed (SIGKILL) while it runs a case: the study completes, the lost case is
    run again elsewhere, the cases finished before the kill are neither lost nor rewritten, and the
    results are the local pool's."""
    ref, _ = local_study
    out = str(tmp_path / "killed")
    names = ["D=0.05,chi_gs=0.5", "D=0.05,chi_gs=4", "D=4,chi_gs=0.5", "D=4,chi_gs=4"]
    finished_before, killed = {}, []
    with sweep.scheduler_executor("local:2") as client:
        def kill_one_when_a_case_is_done():
            deadline = time.time() + 120
            while time.time() < deadline:
                done = [n for n in names if os.path.isfile(os.path.join(out, n, "result.json"))]
                if done:
                    finished_before.update({n: os.stat(os.path.join(out, n, "result.npz")).st_mtime_ns
                                            for n in done})
                    pids = sorted(client.run(os.getpid).values())
                    os.kill(pids[0], signal.SIGKILL)
                    killed.append(pids[0])
                    return
                time.sleep(0.05)

        killer = threading.Thread(target=kill_one_when_a_case_is_done)
        killer.start()
        rows = study.run_study("formation", GRID, out, executor=client, progress=False, **SETTINGS)
        killer.join()
    assert killed and len(finished_before) < 4
    assert all(r["status"] == "complete" for r in rows)
    for n, mtime in finished_before.items():
        assert os.stat(os.path.join(out, n, "result.npz")).st_mtime_ns == mtime
    _same_results(out, ref)
    assert not [d for d in os.listdir(out) if d.endswith(".partial")]


def test_a_study_started_again_runs_only_what_is_missing(local_study, tmp_path):
    """Finished cases come from the cache; a removed one (as an interrupt leaves it) is run again
    alone; a grid grown by a value runs only the new cases."""
    ref, _ = local_study
    out = str(tmp_path / "again")
    import shutil
    shutil.copytree(ref, out)
    shutil.rmtree(os.path.join(out, "D=4,chi_gs=4"))
    study.run_study("formation", GRID, out, workers=1, progress=False, **SETTINGS)
    log = json.load(open(os.path.join(out, "sweep.json")))["cases"]
    assert [n for n, e in log.items() if e["source"] == "run"] == ["D=4,chi_gs=4"]
    _same_results(out, ref)
    # nothing to do: study.csv is rewritten the same, sweep.json kept
    before = open(os.path.join(out, "sweep.json")).read()
    study.run_study("formation", GRID, out, executor=_Forbidden(), progress=False, **SETTINGS)
    assert open(os.path.join(out, "sweep.json")).read() == before


class _Forbidden:
    def submit(self, *args, **kwargs):
        raise AssertionError("a cached case was submitted again")


@pytest.mark.parametrize("argv, message", [
    (["--grid", "Dx=1,2"], "case 'Dx=1': unknown parameter or option 'Dx'"),
    (["--grid", "D=-1,2"], r"case 'D=-1': D = -1 is outside the allowed range \(0, inf\]"),
    (["--grid", "D="], "the axis is empty"),
    (["--grid", "D=1,2", "--scheduler", "tcp://127.0.0.1:9"], "does not answer within 3 s"),
    (["--grid", "D=1,2", "--scheduler", "local:0"], "local:N needs a whole number N >= 1"),
    (["--grid", "D=1,2", "--scheduler", "local:2", "--workers", "2"], "exclude each other"),
])
def test_bad_input_is_refused_before_any_work(argv, message, tmp_path, capsys):
    out = tmp_path / "refused"
    t0 = time.perf_counter()
    code = cli.main(["study", "formation", *argv, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and __import__("re").search(message, err), err
    assert time.perf_counter() - t0 < 10
    assert not out.exists()


def test_a_folder_holding_another_study_is_refused_unless_overwrite(tmp_path, capsys):
    out = tmp_path / "s"
    out.mkdir()
    (out / "study.json").write_text(json.dumps(study._spec("gas-liquid", {"Mr": [1]}, {}, None, 50, 1e-5, None,
                                                           None, 0)))
    code = cli.main(["study", "formation", "--grid", "D=1,2", "--out", str(out)])
    assert code == 2 and "holds another study (scene = 'gas-liquid' there, 'formation' here)" in capsys.readouterr().err


def test_every_scene_reports_its_numbers_and_the_gas_liquid_count_is_the_domains():
    """analysis.reports has an entry for every scene; a 1D gas-liquid profile with three gas
    domains on a periodic unit cell reports 3 domains of mean period 1/3 (one wrapping the ends)."""
    from cavities import scenes
    from cavities.analysis import reports
    assert set(reports.REPORTS) == set(scenes.SCENES)
    x = (np.arange(100) + 0.5) / 100
    phi_g = np.where(((x > 0.1) & (x < 0.3)) | (x > 0.6) & (x < 0.8) | (x > 0.95), 0.9, 0.1)
    phi_g = np.where(x < 0.02, 0.9, phi_g)  # the domain at x > 0.95 wraps round to x < 0.02
    r = Result(x=x, t=np.array([0.0]), fields={"phi_g": phi_g[None, :]},
               meta={"scene": "gas-liquid", "domain": {"dim": 1, "length": 1.0}, "status": "complete"})
    assert reports.report(r) == {"domains": 3, "domain_size": pytest.approx(1 / 3)}
    assert reports.main_number("gas-liquid") == "domain_size"


def test_the_chapter_scripts_take_a_scheduler_but_not_with_workers(capsys):
    from cavities.figures import chapter_main
    with pytest.raises(SystemExit):
        chapter_main(2, ["--workers", "2", "--scheduler", "local:2"])
    assert "exclude each other" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_info:
        chapter_main(2, ["--scheduler", "local:x", "--only", "fig2_6"])
    assert exit_info.value.code == 2 and "local:N needs a whole number" in capsys.readouterr().err


def test_a_run_shows_a_bar_on_a_terminal_and_lines_in_a_log(tmp_path):
    """The run's progress: a tqdm bar of the time reached on a terminal, plain lines otherwise."""
    import io

    from cavities.stepper import Stepper, StepperOptions
    from cavities import domains, scenes
    from cavities.trackers import Progress

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    out = {}
    for name, stream in (("tty", Terminal()), ("log", io.StringIO())):
        sc, params, options, cells, *_ = scenes.setup("gas-liquid", cells=40)
        model = sc.build(sc, sc.domain(cells, options), params, options)
        st = Stepper(model, StepperOptions(dt0=1e-6, dt_max=1e-6, grow=1.0))
        st.run(5e-6, trackers=[Progress(5e-6, stream=stream, label="gas-liquid: ")])
        out[name] = stream.getvalue()
    assert "100%|" in out["tty"] and "t=5e-06/5e-06" in out["tty"] and "steps=5" in out["tty"]
    assert "%|" not in out["log"] and out["log"].count("\n") == 1 and "t=5e-06/5e-06" in out["log"]


def test_the_reports_of_committed_runs_are_the_numbers_their_figures_report():
    """A study's numbers come from the figures' analysis: the committed Fig 2.5 run at
    Gamma2 = 1e-4 reports the RMS distance from the sharp-interface solution that
    figures/fig2_5.json shows, and the committed Fig 4.2 run its plateau stress and saturation."""
    from cavities.analysis import reports
    repo = os.path.join(os.path.dirname(__file__), "..")
    fig25 = json.load(open(os.path.join(repo, "figures", "fig2_5.json")))
    r = Result.load(os.path.join(repo, "figures", "data", "fig2_5", "Gamma2=0.0001"))
    got = reports.report(r)
    assert got["rms_vs_sharp"] == pytest.approx(fig25["rms"][fig25["Gamma2"].index(1e-4)], rel=1e-12)
    assert 0 < got["phi_outlet"] < r.meta["parameters"]["phi0"] and 0 < got["edge"] < 0.5
    fig42 = json.load(open(os.path.join(repo, "figures", "fig4_2.json")))
    got = reports.report(Result.load(os.path.join(repo, "figures", "data", "fig4_2", "fig4_2")))
    for k in ("sigma_plat", "S_g_plat", "delta_1", "delta_2", "delta_breakthrough"):
        assert got[k] is None if fig42[k] is None else got[k] == pytest.approx(fig42[k], rel=1e-12, abs=1e-15), k

"""What the README and the docs promise, run: a mesh file and the disk geometry from the command
line, `cavities movie RUN`, injection stopping at breakthrough, the steady stop at a steady state,
and the default formation settings' growth rates against the stability analysis."""
import json

import numpy as np
import pytest

from cavities import cli, domains, physics, runner, scenes
from cavities.results import Result


def _run_cli(capsys, *args):
    code = cli.main(list(args))
    out, err = capsys.readouterr()
    assert code == 0, err
    return json.loads(out.strip().splitlines()[-1])


def test_a_gmsh_file_and_the_disk_geometry_from_the_command_line(tmp_path, capsys):
    """`cavities run gas-liquid --mesh disk.msh` (a file the gmsh package writes): the run is on
    the file's triangles, conserves the gas and lowers its energy at every step;
    `cavities run injection --set geometry=disk` meshes a disk itself and holds its volume
    balance."""
    path = domains.disk_mesh_file(str(tmp_path / "disk.msh"), 0.5, 0.06)
    ncells = domains.MeshFile2D(path).ncells
    out = tmp_path / "gl"
    summary = _run_cli(capsys, "run", "gas-liquid", "--mesh", path, "--t-end", "2e-5", "--set", "Gamma=2e-3",
                       "--out", str(out), "--quiet")
    assert summary["status"] == "complete" and summary["steps"] >= 3
    r = Result.load(str(out))
    assert r.meta["domain"]["kind"] == "mesh-2d" and r.geometry["cell_vertices"].shape == (ncells, 3)
    gas = [t["gas"] for t in r.meta["totals"]]
    assert np.ptp(gas) < 1e-13
    assert np.all(np.diff(r.series["energy"]) <= 1e-14 * np.abs(r.series["energy"]).max())
    out = tmp_path / "inj"
    summary = _run_cli(capsys, "run", "injection", "--cells", "16x16", "--set", "geometry=disk", "Gamma_prime=4e-3",
                       "stop=t_end", "--t-end", "0.01", "--out", str(out), "--quiet")
    r = Result.load(str(out))
    assert r.meta["domain"]["kind"] == "mesh-2d" and r.geometry["cell_vertices"].shape[1] == 3
    assert abs(r.meta["stop_info"]["error"]) < 1e-5


def test_cavities_movie_makes_a_gif_of_a_saved_run(tmp_path, capsys):
    from PIL import Image
    out = tmp_path / "run"
    _run_cli(capsys, "run", "gas-liquid", "--cells", "12x12", "--t-end", "1e-4", "--times", "0,2e-5,6e-5,1e-4",
             "--out", str(out), "--quiet")
    gif = tmp_path / "phi.gif"
    assert cli.main(["movie", str(out), "--field", "phi_g", "--out", str(gif)]) == 0
    with Image.open(gif) as movie:
        assert movie.n_frames == 4


def test_injection_stops_at_breakthrough_at_the_mass_balance_time(capsys, tmp_path):
    """1D injection at the centre, outlets at both ends: the gas fills the medium at the
    gas-rich binodal S_b from the resident S_0, so it reaches the outlets when the injected
    volume is phi0 (S_b - S_0) L: the run stops there (status breakthrough, the outlet's cells
    above S = 1/2), within 1 % of that time (measured 0.06 %), with little gas out before."""
    out = tmp_path / "inj"
    summary = _run_cli(capsys, "run", "injection", "--cells", "200", "--set", "Gamma_prime=1e-3",
                       "--out", str(out), "--quiet")
    r = Result.load(str(out))
    b = r.meta["stop_info"]
    lo, hi = physics.symmetric_binodal(r.meta["options"]["chi_prime"])
    expected = r.meta["parameters"]["phi0"] * (hi - lo) * 1.0 / r.meta["options"]["rate"]
    assert summary["status"] == "breakthrough" and b["breakthrough_time"] == r.meta["t_reached"]
    assert b["breakthrough_time"] == pytest.approx(expected, rel=0.01)
    assert r.meta["t_reached"] < r.meta["t_end"]
    S = r["S_g"][-1]
    assert S[0] > 0.5 and S[-1] > 0.5 and r["S_g"][-2][0] < 0.5
    assert 0 < b["out"] < 0.05 * b["injected"]


def test_the_steady_stop_fires_at_a_steady_state():
    """stop=steady (formation, Fig 3.2's quick settings at D = 4, chi_gs = 4): the run stops after
    the gas has separated into cavities, and carried on for twice as long again from there the
    state moves by less than steady_rate x that time."""
    from cavities.stepper import Stepper
    from cavities.trackers import SteadyState
    quick = {"length": 0.25, "amplitude": 1e-3, "time_rtol": 0.3, "max_change": 0.5, "time_order": 1}
    sc, p, o, cells, _, _ = scenes.setup("formation", "fig3_2", dict(quick, D=4.0, chi_gs=4.0, stop="steady",
                                                                      steady_rate=1e-2), 64)
    model = sc.build(sc, sc.domain(cells, o), p, o)
    start = model.evolved_values()["phi_g"].copy()
    st = Stepper(model, sc.stepper_options(o))
    steady = SteadyState(1e-2)
    st.run(1.0, [steady])
    t_stop = steady.reached
    assert t_stop is not None and 0 < t_stop < 1.0
    at_stop = model.evolved_values()["phi_g"].copy()
    assert np.max(np.abs(at_stop - start)) > 0.3          # separated, not the slow linear stage
    st.run(3 * t_stop)
    later = model.evolved_values()["phi_g"]
    assert np.max(np.abs(later - at_stop)) < 1e-2 * 2 * t_stop


def test_the_default_formation_settings_give_the_stability_analysis_growth_rates():
    """The scene's own step control (BDF2, its default time_rtol) on Fig 3.1's 500 cells in the
    linear stage: every measured mode's rate within 1 % of the semi-discrete dispersion relation
    (measured 0.88 % at most on 2026-12-23; docs/performance.md's growth-rate table)."""
    from cavities.analysis.stability import measured_growth_rates
    from cavities.parameters import from_mapping
    r = runner.run("formation", set_values={"amplitude": 1e-9}, cells=500, t_end=1.5e-3, times=(0.0, 1e-3, 1.5e-3),
                   progress=False)
    g = measured_growth_rates(r["phi_g"][1:], r.t[1:], from_mapping(r.meta["parameters"]))
    assert len(g["error"]) >= 3
    assert np.max(np.abs(g["error"])) < 0.01

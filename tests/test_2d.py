"""Two dimensions (issue 17): the gas-liquid scene on 2D grids from ``cells=(nx, ny)`` /
``--cells NXxNY``, its results (cell centres (N, 2), vertices and cell-vertex lists) and
their XDMF export, and the checks that a y-invariant 2D run is the 1D run."""
import os
import subprocess
import sys

import meshio
import numpy as np
import pytest

from cavities import cli, models, runner, scenes
from figure_regression import compare_nested
from cavities.parameters import ParameterError
from cavities.results import Result
from cavities.stepper import Stepper
from cavities.trackers import Snapshots


def test_a_y_invariant_2d_gas_liquid_run_is_the_1d_run():
    """(2.46)-(2.47) on a 64 x 3 periodic grid from the 1D run's initial state copied along y:
    the same steps and the same fields at every snapshot to round-off as the spinodal
    instability amplifies it (measured on 48 cells: noise grown 44-fold, difference 6e-12), the energy per area the
    same."""
    t_end, times, values = 2e-4, (0.0, 1e-4, 2e-4), {"Gamma": 1e-3}
    one = runner.run("gas-liquid", cells=64, t_end=t_end, times=times, progress=False, set_values=values)
    scene, p, o, cells, _, _ = scenes.setup("gas-liquid", cells=(64, 3), set_values=values)
    domain = scene.domain(cells, o)
    model = models.GasLiquidModel(domain, p, o, np.tile(one["phi_g"][0], 3))
    snaps = Snapshots(times)
    stepper = Stepper(model, scene.stepper_options(o))
    stepper.run(t_end, [snaps])
    assert stepper.stats.steps == one.meta["stats"]["steps"]
    two = np.array(snaps.fields["phi_g"]).reshape(len(times), 3, 64)
    assert np.ptp(one["phi_g"][-1]) > 10 * np.ptp(one["phi_g"][0])  # the separation has grown
    for k in range(3):
        np.testing.assert_allclose(two[:, k, :], one["phi_g"], rtol=0, atol=1e-10)
    width = domain.describe()["width"]
    assert model.energy() / width == pytest.approx(one.series["energy"][-1], rel=1e-10)


def test_a_2d_run_saves_centres_and_cells_and_exports_them_to_xdmf(tmp_path, monkeypatch):
    """cells=(16, 12): fields (len t, 192), x the cell centres (192, 2), volume, vertices and
    quads; gas conserved, energy falling at every step; the XDMF series reads back with meshio."""
    r = runner.run("gas-liquid", cells=(16, 12), t_end=1e-4, times=(0.0, 5e-5, 1e-4), out=str(tmp_path),
                   fmt="xdmf", progress=False, set_values={"amplitude": 0.05})
    back = Result.load(str(tmp_path))
    assert back["phi_g"].shape == (3, 192) and back.x.shape == (192, 2)
    assert back.meta["cells"] == [16, 12] and back.meta["domain"]["shape"] == [16, 12]
    g = back.geometry
    assert g["vertices"].shape == (17 * 13, 2) and g["cell_vertices"].shape == (192, 4)
    assert g["volume"].sum() == pytest.approx(12 / 16)
    corners = g["vertices"][g["cell_vertices"]]           # each quad's corners surround its centre
    np.testing.assert_allclose(corners.mean(axis=1), back.x, atol=1e-12)
    gas = [tot["gas"] for tot in r.meta["totals"]]
    assert np.ptp(gas) < 1e-13
    assert np.all(np.diff(back.series["energy"]) < 0)
    monkeypatch.chdir(tmp_path)
    with meshio.xdmf.TimeSeriesReader("result.xdmf") as reader:
        points, cells = reader.read_points_cells()
        assert cells[0].type == "quad" and len(cells[0].data) == 192 and points.shape == (17 * 13, 3)
        t, _, cell_data = reader.read_data(reader.num_steps - 1)
    assert t == pytest.approx(1e-4)
    np.testing.assert_array_equal(cell_data["phi_g"][0], back["phi_g"][-1])


def test_a_1d_only_scene_refuses_a_2d_grid_before_any_work():
    with pytest.raises(ParameterError, match=r"cells = \(32, 32\).*scene 'formation'.*allowed: a whole number"):
        scenes.setup("formation", cells=(32, 32))
    with pytest.raises(ParameterError, match=r"cells \(nx\) = 4 is outside the allowed range"):
        scenes.setup("gas-liquid", cells=(4, 4))


def test_the_command_line_reads_nx_by_ny():
    assert cli._cells("128x64") == (128, 64) and cli._cells("500") == 500
    for bad in ("128x", "x", "12x3x4", "abc"):
        with pytest.raises(ParameterError, match="--cells expects N or NXxNY"):
            cli._cells(bad)
    proc = subprocess.run([sys.executable, "-m", "cavities", "run", "formation", "--cells", "32x32", "--quiet",
                           "--out", os.devnull], capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0 and "is not allowed for scene 'formation'" in proc.stderr


def test_both_lu_solvers_give_the_same_2d_run_to_their_tolerance():
    """lu (COLAMD, partial pivoting) and lu-symmetric (minimum degree on A^T + A, diagonal
    pivots, refined to the same absolute tolerance): on one fixed step schedule (so the
    comparison does not hang on an adaptive step count, which round-off can change) the fields
    agree to 1e-10 on a 24 x 24 grid as the noise smooths and separates; the runner names the
    solver it used; an unknown solver name stops the run before any work."""
    from cavities.solvers import default_solver
    from cavities.stepper import Stepper
    sc, p, o, cells, _, _ = scenes.setup("gas-liquid", cells=(24, 24), set_values={"Gamma": 4e-3})
    fields = {}
    for name in ("lu", "lu-symmetric"):
        m = sc.build(sc, sc.domain(cells, o), p, o)
        start = np.array(m.evolved_values()["phi_g"])
        st = Stepper(m, sc.stepper_options(o).replace(dt0=5e-6, dt_max=5e-6, grow=1.0, time_rtol=None),
                     solver=default_solver(dim=2, name=name))
        st.run(1e-4)
        assert st.stats.steps == 20 and st.stats.rejected == 0
        fields[name] = np.array(m.evolved_values()["phi_g"])
    assert np.abs(fields["lu"] - start).max() > 1e-3  # the noise has been reshaped
    np.testing.assert_allclose(fields["lu-symmetric"], fields["lu"], rtol=0, atol=1e-10)
    kw = dict(cells=(8, 8), t_end=1e-6, times=(0.0, 1e-6), progress=False, set_values={"Gamma": 4e-2})
    a, b = (runner.run("gas-liquid", solver=name, **kw) for name in ("lu", "lu-symmetric"))
    assert a.meta["solver"] == "LinearLUSolver" and b.meta["solver"] == "SymmetricOrderLUSolver"
    with pytest.raises(ParameterError, match="solver = .umfpack. is not allowed; allowed: lu, lu-symmetric, schur-amg"):
        runner.run("gas-liquid", solver="umfpack", **kw)


def test_a_gmsh_disk_is_read_and_runs(tmp_path):
    """A Gmsh disk (the gmsh package writes it, meshio reads it, ``domains.MeshFile2D`` makes the
    FiPy mesh): its area is pi R^2 to the polygon's error; gas injected at its centre is held
    (volume balance to 1e-6) and the run's cells are triangles in result.npz and in the XDMF."""
    from cavities import domains
    path = domains.disk_mesh_file(str(tmp_path / "disk.msh"), 0.5, 0.05)
    d = domains.MeshFile2D(path)
    assert d.integrate(np.ones(d.ncells)) == pytest.approx(np.pi * 0.25, rel=5e-3)
    out = tmp_path / "run"
    r = runner.run("injection", mesh=path, t_end=0.02, times=(0.0, 0.02), progress=False, out=str(out),
                   fmt="xdmf", set_values={"Gamma_prime": 4e-3})
    assert abs(r.meta["stop_info"]["error"]) < 1e-6
    assert r.geometry["cell_vertices"].shape == (d.ncells, 3) and r.meta["domain"]["kind"] == "mesh-2d"
    with meshio.xdmf.TimeSeriesReader(str(out / "result.xdmf")) as reader:
        _, cells = reader.read_points_cells()
        assert cells[0].type == "triangle" and len(cells[0].data) == d.ncells


def test_a_mesh_file_is_refused_where_it_cannot_be_used(tmp_path):
    with pytest.raises(ParameterError, match="mesh"):
        runner.run("collapse", mesh=str(tmp_path / "none.msh"), progress=False)
    with pytest.raises(ParameterError, match="is not a file"):
        runner.run("injection", mesh=str(tmp_path / "none.msh"), progress=False)
    (tmp_path / "bad.msh").write_text("not a mesh")
    with pytest.raises(ParameterError, match="could not be read"):
        runner.run("injection", mesh=str(tmp_path / "bad.msh"), progress=False)


def test_a_2d_run_writes_a_movie_of_its_snapshots(tmp_path):
    """``cavities run ... --movie``: one GIF frame per snapshot (read back with Pillow)."""
    from PIL import Image
    out = tmp_path / "run"
    assert cli.main(["run", "gas-liquid", "--cells", "16x16", "--t-end", "1e-4", "--times", "0,5e-5,1e-4",
                     "--out", str(out), "--quiet", "--movie"]) == 0
    with Image.open(out / "movie.gif") as gif:
        assert gif.n_frames == 3
    assert cli.main(["movie", str(out), "--field", "nope"]) == 2


def test_schur_amg_gives_the_lu_run_and_leaves_other_systems_to_lu():
    """GMRES on the exact Schur complement with the factored AMG preconditioner
    (``--solver schur-amg``): the gas-liquid run of LU, same steps, fields to 1e-7 (GMRES's
    rtol 1e-8 on each solve, against the sweeps' 1e-6), every solve by GMRES through the spinodal
    stage (one restart cycle alone ended a hair above rtol and fell to LU on 38 of these 44 solves,
    until 2026-12-21); on the three-field Darcy system it hands
    the solve to LU (the same run to round-off); the default from 100^2 cells on."""
    from cavities import fipy_fast, solvers
    kw = dict(cells=(32, 32), t_end=1e-4, times=(0.0, 1e-4), progress=False, set_values={"Gamma": 4e-3})
    lu = runner.run("gas-liquid", solver="lu-symmetric", **kw)
    fipy_fast.from_environment()
    amg_solver = solvers.default_solver(dim=2, name="schur-amg")
    amg = runner.run("gas-liquid", solver=amg_solver, **kw)
    assert amg.meta["solver"] == "SchurAMGSolver" and amg.meta["stats"]["steps"] == lu.meta["stats"]["steps"]
    assert amg_solver.stats["iterations"] > 0
    assert amg_solver.stats["lu_fallbacks"] == 0 and amg_solver.stats["lu_direct"] == 0
    # the shift that zeroes the residual's sum conserves the gas to round-off at any rtol
    gas = amg["phi_g"] @ amg.geometry["volume"]
    assert np.abs(gas - gas[0]).max() < 1e-13 * gas[0] and amg.meta["solver_rtol"] == 1e-8
    assert np.abs(lu["phi_g"][-1] - lu["phi_g"][0]).max() > 1e-3
    np.testing.assert_allclose(amg["phi_g"], lu["phi_g"], rtol=0, atol=1e-7)
    # the same run again gives the same bits: pyamg's random start is seeded (it was not until
    # 2026-12-23, and two identical runs differed in the last bits)
    again = runner.run("gas-liquid", solver="schur-amg", **kw)
    np.testing.assert_array_equal(again["phi_g"], amg["phi_g"])
    kw = dict(cells=(16, 16), t_end=0.005, times=(0.0, 0.005), progress=False, set_values={"Gamma_prime": 4e-3})
    a, b = (runner.run("injection", solver=name, **kw) for name in ("lu-symmetric", "schur-amg"))
    np.testing.assert_allclose(b["S_g"], a["S_g"], rtol=0, atol=1e-12)
    assert type(solvers.default_solver(dim=2, cells=128 * 128)).__name__ == "SchurAMGSolver"
    assert type(solvers.default_solver(dim=2, cells=64 * 64)).__name__ == "SymmetricOrderLUSolver"


def test_interface_length_of_a_circle_across_the_periodic_seam_and_of_stripes():
    """The contour length that measures coarsening: a circle of radius 0.2 centred near the
    corner of a periodic unit square (so cut by both seams) has length 2 pi 0.2 to 1e-4;
    two periods of stripes have length 4."""
    from cavities.analysis.coarsening import grid_shape, interface_length
    n = 128
    h = 1.0 / n
    X, Y = np.meshgrid((np.arange(n) + 0.5) * h, (np.arange(n) + 0.5) * h)
    r = np.hypot((X - 0.02 + 0.5) % 1 - 0.5, (Y - 0.01 + 0.5) % 1 - 0.5)
    circle = 0.5 * (1 - np.tanh((r - 0.2) / 0.02))
    assert grid_shape(np.column_stack([X.ravel(), Y.ravel()])) == (n, n)
    assert interface_length(circle.ravel(), (n, n), h) == pytest.approx(2 * np.pi * 0.2, rel=1e-4)
    stripes = 0.5 * (1 + np.sin(4 * np.pi * X))
    assert interface_length(stripes.ravel(), (n, n), h) == pytest.approx(4.0, rel=1e-12)


def _check_spinodal_summary(s):
    lo, hi = s["binodal"]
    assert s["energy_never_rose"] and s["mass_drift"] < 1e-6
    # the bulk phases sit at the binodal (the histogram's peaks, bins of 0.0025), to the shift
    # mu/f'' of potentials not yet uniform while the domains coarsen (0.006 at 256^2, t = 1e-3)
    assert abs(s["peak_liquid"] - lo) < 0.008 and abs(s["peak_gas"] - hi) < 0.008
    # after the spinodal stage (the longest interface) the domains coarsen: the interface
    # shortens at every snapshot, the size grows between t^(1/4) and t^(1/3) (0.2-0.4 allowed)
    k = s["times"].index(s["coarsening_from"])
    assert 0 < k < len(s["times"]) - 2
    assert np.all(np.diff(s["interface_per_area"][k:]) < 0)
    assert 0.2 < s["growth_exponent"] < 0.4
    # the gas's share of the area is the lever rule's (the interfaces cut it a little)
    assert s["gas_fraction_of_area"] == pytest.approx((0.55 - lo) / (hi - lo), abs=0.03)


def test_quick_2d_spinodal_figure(tmp_path):
    """The quick fig2d_spinodal (48^2, Gamma = 2e-3): the binodal reached in the bulk, gas
    conserved, the energy falling at every step, coarsening after the spinodal stage;
    re-plotting gives the same numbers."""
    import json
    from cavities import figures
    png = figures.make("fig2d_spinodal", str(tmp_path), quick=True, progress=False)
    assert os.path.getsize(png) > 10_000
    s = json.load(open(os.path.join(tmp_path, "quick", "fig2d_spinodal.json")))
    _check_spinodal_summary(s)
    figures.replot("fig2d_spinodal", os.path.join(tmp_path, "quick"), quick=True)
    assert json.load(open(os.path.join(tmp_path, "quick", "fig2d_spinodal.json"))) == s


def test_the_committed_2d_spinodal_figure(tmp_path):
    """figures/fig2d_spinodal.json (256^2, the thesis's Fig 2.4 parameters), re-plotted from
    its committed run: the same checks as the quick one, and the same numbers again."""
    import json
    import shutil
    from cavities import figures
    repo = os.path.join(os.path.dirname(__file__), "..")
    s = json.load(open(os.path.join(repo, "figures", "fig2d_spinodal.json")))
    assert s["cells"] == [256, 256]
    _check_spinodal_summary(s)
    shutil.copytree(os.path.join(repo, "figures", "data", "fig2d_spinodal"),
                    os.path.join(tmp_path, "data", "fig2d_spinodal"))
    figures.replot("fig2d_spinodal", str(tmp_path))
    # the same numbers, to the last bits a BLAS or LAPACK build may change (the fit's lstsq)
    compare_nested(json.load(open(os.path.join(tmp_path, "fig2d_spinodal.json"))), s, rel=1e-12)


def test_the_gmres_tolerance_is_checked_before_any_work():
    """``solver_rtol`` (``--solver-rtol``) is schur-amg's alone and has a range; a wrong one stops
    the run before it starts, naming the parameter."""
    kw = dict(cells=(8, 8), t_end=1e-6, progress=False)
    with pytest.raises(ParameterError, match="solver_rtol = 1.0 is outside the allowed range"):
        runner.run("gas-liquid", solver="schur-amg", solver_rtol=1.0, **kw)
    with pytest.raises(ParameterError, match="solver_rtol is for the iterative solver schur-amg, not 'lu-symmetric'"):
        runner.run("gas-liquid", solver_rtol=1e-9, **kw)


def test_a_solve_gmres_cannot_finish_is_done_by_lu():
    """schur-amg allowed 2 GMRES iterations a solve: the solves they do not finish (the first
    sweeps of each step) fall back to LU, and the run is LU's (the same steps, the fields to
    GMRES's tolerance)."""
    from cavities import fipy_fast, solvers
    kw = dict(cells=(16, 16), t_end=5e-5, times=(0.0, 5e-5), progress=False, set_values={"Gamma": 4e-3})
    lu = runner.run("gas-liquid", solver="lu-symmetric", **kw)
    fipy_fast.from_environment()
    starved = solvers.default_solver(dim=2, name="schur-amg")
    starved.restart, starved.maxiter = 2, 1
    amg = runner.run("gas-liquid", solver=starved, **kw)
    st = amg.meta["solver_stats"]
    assert st["solves"] > st["lu_fallbacks"] >= 10 and amg.meta["stats"]["steps"] == lu.meta["stats"]["steps"]
    np.testing.assert_allclose(amg["phi_g"], lu["phi_g"], rtol=0, atol=1e-7)

"""The 2D solid on a mapped grid: the annulus of the soft-injection scene (cavities.mechanics.grid
MappedGrid, domains.Annulus2D, docs/model-2d.md "Radial injection in the plane").  The grid's
operators against the Cartesian ones and exact fields; the steady state against the independent
axisymmetric solution of cavities.analysis.radial, with the damage off and on.  (The energy law
and the Newton Jacobian on the annulus: tests/test_solid2d.py.)"""
import numpy as np
import pytest

from cavities import domains, runner, scenes
from cavities.analysis import radial
from cavities.mechanics.grid import MappedGrid, StaggeredGrid, annulus_positions
from cavities.parameters import ParameterError, preset


def _dense(a):
    return a.toarray() if hasattr(a, "toarray") else np.asarray(a)


def test_a_mapped_grid_on_cartesian_positions_is_the_cartesian_grid():
    g = StaggeredGrid(5, 4, 0.2, 0.3)
    I, J = g.vertex_IJ
    m = MappedGrid(5, 4, 0.2, 0.3, positions=np.column_stack([I * 0.2, J * 0.3]))
    for name in ("cell_volumes", "face_areas", "face_distances", "face_normals", "divergence", "gradient",
                 "face_average", "velocity_defect"):
        np.testing.assert_allclose(_dense(getattr(m, name)), _dense(getattr(g, name)), rtol=0, atol=1e-14, err_msg=name)
    for name in ("cell_gradient_of_vertices", "vertex_velocity", "vertex_gradient"):
        for a, b in zip(getattr(m, name), getattr(g, name)):
            np.testing.assert_allclose(_dense(a), _dense(b), rtol=0, atol=1e-14, err_msg=name)
    G = np.eye(2) + 0.3 * np.random.default_rng(0).standard_normal((g.nfaces, 2, 2))
    for a, b in zip(m.normal_stretch(G), g.normal_stretch(G)):
        np.testing.assert_allclose(a, b, rtol=1e-14, atol=1e-14)


def test_the_annulus_grid_is_exact_for_uniform_and_linear_fields_and_matches_fipy():
    nr, nt, a, b = 6, 24, 0.2, 1.0
    domain = domains.Annulus2D((nr, nt), a, b)
    g = domain.staggered
    # the polygonal annulus's area: (nt/2) sin(2 pi/nt) (b^2 - a^2)
    assert g.cell_volumes.sum() == pytest.approx(nt / 2 * np.sin(2 * np.pi / nt) * (b * b - a * a), rel=1e-14)
    X = g.vertex_positions
    f = 3.0 * X[:, 0] - 2.0 * X[:, 1] + 1.0
    for ops in (g.cell_gradient_of_vertices, g.vertex_gradient):
        np.testing.assert_allclose(ops[0] @ f, 3.0, atol=1e-13)
        np.testing.assert_allclose(ops[1] @ f, -2.0, atol=1e-13)
    U = np.array([0.3, -0.7])
    v = g.face_normals @ U                       # a uniform velocity's normal components
    np.testing.assert_allclose(g.vertex_velocity[0] @ v, U[0], atol=1e-14)
    np.testing.assert_allclose(g.vertex_velocity[1] @ v, U[1], atol=1e-14)
    np.testing.assert_allclose(g.velocity_defect @ v, 0.0, atol=1e-14)
    ring, _ = g.cell_ij
    np.testing.assert_allclose((g.divergence @ v)[(ring > 0) & (ring < nr - 1)], 0.0, atol=1e-13)
    # FiPy's mesh on the same vertices: the same cells, and FiPy's faces map one to one
    mesh = domain.mesh
    np.testing.assert_allclose(np.asarray(mesh.cellCenters).T, g.cell_centres, atol=1e-15)
    np.testing.assert_allclose(np.asarray(mesh.cellVolumes), g.cell_volumes, atol=1e-15)
    faces = g.fipy_faces(mesh)
    assert sorted(faces) == list(range(g.nfaces))
    np.testing.assert_allclose(np.asarray(mesh._faceAreas), g.face_areas[faces], atol=1e-15)
    inner = np.asarray(mesh.interiorFaces)
    np.testing.assert_allclose(np.asarray(mesh._cellDistances)[inner], g.face_distances[faces][inner], atol=1e-15)


def _profiles(result):
    """Radius, porosity, radial and azimuthal displacement and liquid potential of the last snapshot."""
    x = result.x
    r = np.hypot(x[:, 0], x[:, 1])
    ux, uy = result.fields["u_x"][-1], result.fields["u_y"][-1]
    return r, result.fields["phi"][-1], (ux * x[:, 0] + uy * x[:, 1]) / r, (uy * x[:, 0] - ux * x[:, 1]) / r, \
        result.fields["mu_l"][-1]


def _errors(result, solution):
    r, phi, ur, ut, mu = _profiles(result)
    ref = solution.at(r)
    outer = np.argmax(r)
    return dict(phi=np.max(np.abs(phi - ref["phi"])), u=np.max(np.abs(ur - ref["u"])),
                p=np.max(np.abs((mu - mu[outer]) - (ref["p"] - ref["p"][outer]))), u_theta=np.max(np.abs(ut)))


def test_the_undamaged_steady_state_is_the_radial_solution_and_converges():
    """Theta = 1, q = 0.2 at D = 2: the run stops at a steady state that is axisymmetric to
    round-off and approaches the sharp radial solution with a held inner wall (Gamma2 = 1e-6:
    the mixing potential off and its gradient energy negligible) at about second order.
    Measured: u off by 4.1e-4, 1.3e-4 (of 7.4e-3), p by 6.0e-4, 1.8e-4 (of 0.10), phi by 3.8e-4,
    1.1e-4 at 8 x 32 and 16 x 64 (30 steps, 56 sweeps each)."""
    params, _ = preset("soft_injection")
    solution = radial.solve(params, 0.2, 0.2, 1.0, inner="fixed")
    errs = []
    for cells in ((8, 32), (16, 64)):
        result = runner.run("soft-injection", cells=cells, set_values={"rate": 0.2, "Gamma2": 1e-6}, progress=False)
        assert result.meta["status"] == "steady"
        e = _errors(result, solution)
        assert e["u_theta"] < 1e-14
        errs.append(e)
    assert errs[0]["u"] < 0.07 * 7.4e-3 and errs[0]["p"] < 0.01 * 0.10
    for k in ("u", "p", "phi"):
        assert errs[1][k] < errs[0][k] / 2.5, k


def test_the_quick_figure_with_the_damage_off_and_on_against_the_radial_solutions(tmp_path):
    """The quick fig2d_soft_injection (8 x 32 cells).  Damage off: the radial solution with a held
    inner wall.  Damage on (Theta = 1e-4, kappa_c = 1e-8): the hoop stretch exceeds 1 everywhere
    but at the outer wall, so d -> 1 over the annulus, the hoop stress carries no tension and the
    packing leaves the inner wall: radial.solve(..., damaged=True) with a free edge (a cavity to
    r = 0.2276 at q = 0.2), whose displacement is 3.6 times the undamaged one.  Measured: u off by
    4.1e-4 of 7.2e-3 (off), 1.8e-3 of 2.4e-2 (on, beyond r = 0.3); hoop tension 7e-6 against a
    radial stress of -0.047; the rates 0.02 and 0.5 at D = 2 and 0.5 and 3.5 at D = 2 (J up to 2.7,
    83 % of the largest rate with a steady state) within 6.1 % (u) and 0.64 % (p).  Re-plotted
    from its data alone: the same."""
    import json
    import os
    from cavities import figures
    params, _ = preset("soft_injection")
    damaged = radial.solve(params.replace(Theta=1e-4), 0.2, 0.2, 1.0, inner="free", damaged=True)
    assert damaged.edge == pytest.approx(0.2276, abs=1e-4)
    undamaged = radial.solve(params, 0.2, 0.2, 1.0, inner="fixed")
    assert np.max(np.abs(damaged.profiles()["u"])) > 3.0 * np.max(np.abs(undamaged.profiles()["u"]))
    figures.make("fig2d_soft_injection", str(tmp_path), quick=True, progress=False)
    path = os.path.join(tmp_path, "quick", "fig2d_soft_injection.json")
    s = json.load(open(path))
    off, on = s["cases"]["undamaged"], s["cases"]["damaged"]
    assert off["status"] == on["status"] == "steady"
    assert off["errors"]["u"] < 0.07 * off["u_max"] and off["errors"]["phi"] < 1e-3
    assert off["u_theta_max"] < 1e-8          # axisymmetric (single-precision snapshots)
    assert on["d_min_inside_09"] > 0.999
    assert on["hoop_tension_max_inside_09"] < 1e-3 * abs(on["radial_min"])   # no tension carried
    assert on["errors"]["u"] < 0.1 * on["u_max"] and on["errors"]["phi"] < 3e-3
    # the first ring holds the cavity's edge: the ring's mean of the cavity (phi = 1) and the packing
    edge, a, ring = on["edge"], 0.2, 0.3
    assert on["first_ring_phi"] == pytest.approx(((edge**2 - a**2) + 0.5 * (ring**2 - edge**2)) / (ring**2 - a**2), abs=0.1)
    assert len(s["rates"]) == 5
    assert s["rates"]["D=2,varsigma=0.1,rate=3.5"]["J_range"][1] > 2.6   # a large deformation
    for name, row in s["rates"].items():
        assert row["status"] == "steady" and row["u_rel"] < 0.08 and row["p_rel"] < 0.01, name
    figures.replot("fig2d_soft_injection", os.path.join(tmp_path, "quick"), quick=True)
    assert json.load(open(path)) == s


def test_bad_annulus_settings_are_refused_before_any_work():
    with pytest.raises(ParameterError, match=r"inner_radius = 1.5 is outside the allowed range \(0, outer_radius"):
        scenes.setup("soft-injection", set_values={"inner_radius": 1.5})
    with pytest.raises(ParameterError, match=r"cells \(ntheta\) = 4 is outside"):
        scenes.setup("soft-injection", cells=(8, 4))
    with pytest.raises(ParameterError, match="not allowed on an annulus"):
        scenes.setup("soft-injection", cells=100)
    with pytest.raises(ParameterError, match="Q0 is not used by scene 'soft-injection'"):
        scenes.setup("soft-injection", set_values={"Q0": 0.1})
    with pytest.raises(ParameterError, match="rate = 0"):
        scenes.setup("soft-injection", set_values={"rate": 0.0})


def test_the_committed_soft_injection_figure():
    """figures/fig2d_soft_injection.json, re-plotted from its committed runs (32 x 128 damage off,
    24 x 96 on, 16 x 64 over the rates 0.02-3.5): within 1 % (damage off) and 3 % (on) of the
    radial solutions (u), within 2.5 % at every rate up to 3.5 (J from 0.62 to 2.67),
    second-order convergence seen from the quick figure's 8 x 32 (u 4.1e-4 there, 3.6e-5 here: a
    factor 11 for 4 times the resolution), and the same numbers again from the data alone."""
    import json
    import os
    import shutil
    import tempfile
    from cavities import figures
    from figure_regression import compare_nested
    repo = os.path.join(os.path.dirname(__file__), "..")
    s = json.load(open(os.path.join(repo, "figures", "fig2d_soft_injection.json")))
    off, on = s["cases"]["undamaged"], s["cases"]["damaged"]
    assert off["cells"] == [32, 128] and off["status"] == on["status"] == "steady"
    assert off["errors"]["u"] < 0.01 * off["u_max"] and off["errors"]["phi"] < 1e-4
    assert on["errors"]["u"] < 0.03 * on["u_max"] and on["d_min_inside_09"] > 0.999
    assert on["hoop_tension_max_inside_09"] < 1e-3 * abs(on["radial_min"])
    assert len(s["rates"]) == 13 and all(r["u_rel"] < 0.025 and r["p_rel"] < 0.003 for r in s["rates"].values())
    assert s["rates"]["D=2,varsigma=0.1,rate=3.5"]["J_range"][1] > 2.6   # large deformations, as accurate
    with tempfile.TemporaryDirectory() as tmp:
        shutil.copytree(os.path.join(repo, "figures", "data", "fig2d_soft_injection"),
                        os.path.join(tmp, "data", "fig2d_soft_injection"))
        figures.replot("fig2d_soft_injection", tmp)
        compare_nested(json.load(open(os.path.join(tmp, "fig2d_soft_injection.json"))), s, rel=1e-10)


def test_reused_factors_reach_the_same_steady_state_with_fewer_factorisations():
    """factorisation=reuse (a chord iteration over sweeps and steps) against new factors every
    sweep, damage off and on at 8 x 32: the same steady state to the steady-state test's
    precision, with fewer factorisations than sweeps."""
    for theta in (1.0, 1e-4):
        runs = {f: runner.run("soft-injection", cells=(8, 32), set_values={"Theta": theta, "factorisation": f},
                              progress=False) for f in ("every-sweep", "reuse")}
        a, b = runs["every-sweep"], runs["reuse"]
        assert a.meta["status"] == b.meta["status"] == "steady"
        counts = b.meta["totals"][-1]
        assert counts["factorisations"] + counts["reused"] == b.meta["stats"]["sweeps"]
        assert counts["factorisations"] < 0.6 * b.meta["stats"]["sweeps"]
        for name, tol in (("phi", 2e-5), ("u_x", 2e-5), ("u_y", 2e-5), ("d", 1e-4)):
            np.testing.assert_allclose(b.fields[name][-1], a.fields[name][-1], rtol=0, atol=tol, err_msg=f"{name}, Theta {theta}")

"""Figs 3.2 and 3.4 (the formation scene over parameters and noise realisations), their
stopping rules and the sweep cache rule they rely on."""
import json
import os

import numpy as np
import pytest

from cavities import figures, runner, scenes, sweep
from cavities.parameters import ParameterError
from cavities.results import jsonable

HERE = os.path.dirname(__file__)


def _meta_for(case):
    """The meta a finished run of ``case`` records (what runner.run writes)."""
    scene, params, options, cells, t_end, times = scenes.setup(
        case.scene, case.preset, case.set_values, case.cells, case.t_end, case.times)
    return {"scene": case.scene, "preset": case.preset or scene.preset, "cells": cells,
            "t_end": t_end, "times": list(times), "parameters": params.as_dict(),
            "options": jsonable(options), "status": "complete", "discretisation": scene.discretisation}


def test_cache_reuses_only_runs_with_the_same_resolved_settings():
    case = figures.Case("c", "formation", {"D": 1.5}, cells=64, t_end=0.1, preset="fig3_2")
    meta = _meta_for(case)
    assert sweep.settings_match(meta, case)
    assert not sweep.settings_match(dict(meta, status="failed"), case)
    # an option the case does not set but whose value differs (e.g. a run stopped early)
    assert not sweep.settings_match(dict(meta, options=dict(meta["options"], stop="steady")), case)
    assert not sweep.settings_match(dict(meta, preset="fig3_1"), case)
    assert not sweep.settings_match(dict(meta, parameters=dict(meta["parameters"], D=2.0)), case)
    assert not sweep.settings_match(dict(meta, times=[0.0]), case)
    # a run of the discretisation before the gradient-flow form (no tag) is recomputed
    assert not sweep.settings_match({k: v for k, v in meta.items() if k != "discretisation"}, case)
    # a run made before an option existed: its default is the old behaviour
    older = dict(meta, options={k: v for k, v in meta["options"].items() if k != "stop"})
    assert sweep.settings_match(older, case)


def test_bad_stop_option_is_rejected_before_work():
    with pytest.raises(ParameterError, match="stop"):
        scenes.setup("formation", set_values={"stop": "never"})
    with pytest.raises(ParameterError, match="length"):
        scenes.setup("formation", set_values={"length": 0.0})


def test_steady_stop_waits_for_the_separation():
    """In the linear stage the 1e-10 noise changes at |d phi/dt| ~ 1e-7, far below any
    steady-state rate, yet the state is unstable (s* = 4373): the steady stop must not
    fire before phi_g has separated."""
    r = runner.run("formation", set_values={"amplitude": 1e-10, "stop": "steady", "steady_rate": 1e-2,
                                            "length": 0.25}, cells=32, t_end=2e-3, progress=False)
    assert r.meta["status"] == "complete" and r.meta["stop_time"] is None
    assert r.meta["stats"]["steps"] > 5


def _quick_summary(fig_id, tmp_path_factory):
    out = tmp_path_factory.mktemp(fig_id)
    figures.make(fig_id, str(out), quick=True, progress=False)
    return json.load(open(os.path.join(out, "quick", f"{fig_id}.json")))


@pytest.fixture(scope="module")
def quick_fig3_4(tmp_path_factory):
    return _quick_summary("fig3_4", tmp_path_factory)


def test_quick_fig3_4_cavities_form_at_the_lsa_scale(quick_fig3_4):
    """Every run opens cavities; at formation they are narrower at larger D, as pi/k*, and
    within a factor 2 of it (the opening concentrates the gas of a half wavelength into a
    solid-free core)."""
    rows = quick_fig3_4["rows"]
    assert [q["formed"] for q in rows] == [q["runs"] for q in rows] == [1, 1]
    assert rows[0]["mean"] > rows[1]["mean"]
    for q in rows:
        assert 0.5 < q["mean"] / q["lsa_delta_g"] < 2.0
        assert q["t_formed"] > 0


def test_quick_fig3_4_matches_reference(quick_fig3_4):
    """Regression against tests/reference/fig3_4_quick.json.  Deterministic (seeded noise,
    LU); sizes are interpolated level crossings, so a different BLAS moves them by round-off
    amplified by the instability, far below the 2e-3 allowed (half a cell)."""
    ref = json.load(open(os.path.join(HERE, "reference", "fig3_4_quick.json")))
    assert quick_fig3_4["D_c"] == pytest.approx(ref["D_c"], rel=1e-9)
    for got, want in zip(quick_fig3_4["rows"], ref["rows"]):
        assert got["D"] == want["D"] and got["formed"] == want["formed"]
        assert got["mean"] == pytest.approx(want["mean"], abs=2e-3)
        assert got["t_formed"] == pytest.approx(want["t_formed"], rel=0.05)


@pytest.fixture(scope="module")
def quick_fig3_2(tmp_path_factory):
    return _quick_summary("fig3_2", tmp_path_factory)


def test_quick_fig3_2_regime_corners(quick_fig3_2):
    """§3.1: a stiff medium with weak gas-solid repulsion (D = 0.05, chi_gs = 0.5) opens no
    cavities; a soft one with strong repulsion (D = 4, chi_gs = 4) does."""
    states = {(q["D"], q["chi_gs"]): q for q in quick_fig3_2["points"]}
    assert states[(4.0, 4.0)]["state"] == "cavities"
    assert states[(0.05, 0.5)]["state"] in ("uniform", "pore-bubbles")
    assert states[(0.05, 0.5)]["min_phi_s"] > 0.3


def test_quick_fig3_2_matches_reference(quick_fig3_2):
    """Regression against tests/reference/fig3_2_quick.json (tolerances as Fig 3.4's)."""
    ref = json.load(open(os.path.join(HERE, "reference", "fig3_2_quick.json")))
    got = {(q["D"], q["chi_gs"]): q for q in quick_fig3_2["points"]}
    for want in ref["points"]:
        q = got[(want["D"], want["chi_gs"])]
        assert q["state"] == want["state"] and q["count"] == want["count"]
        np.testing.assert_allclose(sorted(q["sizes"]), sorted(want["sizes"]), atol=2e-3)
        np.testing.assert_allclose(q["phi_g_range"], want["phi_g_range"], atol=1e-2)


@pytest.mark.slow
def test_full_fig3_2_matches_published_data(tmp_path):
    """Full Fig 3.2 (30 runs at N = 500 to t = 1, about 7 min on 2 cores) against
    figures/fig3_2.json: the same classified state at every grid point, the count of gas-rich
    regions to +-1 and their total size to 5 %.  Since 2026-12-18 the noise (amplitude 1e-10)
    is far above the round-off, so the pattern no longer follows the summation order (with
    the old 5e-14, 9 of the 30 counts moved by one between assembly versions,
    docs/performance.md); the margins now cover a changed step sequence (a BLAS or SuperLU
    build that converges in other sweeps), and the published data are remade when the
    discretisation changes (as on 2026-12-18: 18 counts moved)."""
    figures.make("fig3_2", str(tmp_path), progress=False)
    got = {(q["D"], q["chi_gs"]): q for q in json.load(open(os.path.join(tmp_path, "fig3_2.json")))["points"]}
    ref = json.load(open(os.path.join(HERE, "..", "figures", "fig3_2.json")))["points"]
    for want in ref:
        q = got[(want["D"], want["chi_gs"])]
        assert q["state"] == want["state"] and abs(q["count"] - want["count"]) <= 1
        if want["sizes"]:
            assert np.sum(q["sizes"]) == pytest.approx(np.sum(want["sizes"]), rel=0.05)


@pytest.mark.slow
def test_full_fig3_4_matches_published_data(tmp_path, monkeypatch):
    """Full-resolution Fig 3.4, rerunning exactly the committed realisations (all 50 per D:
    about 25 min on 2 cores): the same formed counts and mean sizes to 1e-3."""
    published = os.path.join(HERE, "..", "figures")
    ref = json.load(open(os.path.join(published, "fig3_4.json")))
    names = sorted(n for n in os.listdir(os.path.join(published, "data", "fig3_4"))
                   if os.path.exists(os.path.join(published, "data", "fig3_4", n, "result.json")))
    seeds = 1 + max(int(n.split("seed=")[1]) for n in names)
    monkeypatch.setitem(figures.chapter3.FIG3_4, "realisations", seeds)
    figures.make("fig3_4", str(tmp_path), progress=False, cases=names)
    got = json.load(open(os.path.join(tmp_path, "fig3_4.json")))
    for q, want in zip(got["rows"], ref["rows"]):
        assert (q["D"], q["runs"], q["formed"]) == (want["D"], want["runs"], want["formed"])
        if want["formed"]:
            assert q["mean"] == pytest.approx(want["mean"], abs=1e-3)


def test_sweep_and_figures_agree_on_finished_statuses():
    from cavities import results, sweep
    assert sweep.FINISHED_STATUSES == results.FINISHED

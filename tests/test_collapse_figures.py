"""Chapter 4 simulation figures (Figs 4.2, 4.3, 4.4, 4.7; ``cavities.collapse_figures``).

Fast tests check the helpers on constructed data and re-plot each published figure from
its committed full-resolution runs (figures/data/<id>/), checking the thesis's statements on
what the diagnostics find: a collapse run costs >= 1300 sweeps (about 1 min) whatever the
resolution (docs/collapse.md, "Quick versions"), so the default suite simulates three: the
quick Fig 4.2 run, a cycle of a cavity half its size (collapse, re-formation, hysteresis) and
one Fig 4.7 case (its coexistence plateau, chi_gl's effect).  The slow tests rerun: the quick figures (fewer cases, delta* = 0.27, same resolution) check
physics that can fail (§4.1.2: constant cavity and rising stress before invasion, a plateau,
sigma_plat rising with chi_gs and not with D, the pre-invasion stiffness 2/(D (1 - Delta_g0))
of (4.16) with M = 2/D; §4.2: re-formation at smaller delta and lower stress than the
collapse; signs of the fit exponents of (4.11)-(4.12)) and compare their summaries with
tests/reference/<id>_quick.json; the full figures are rerun against figures/<id>.json.

Regression tolerance: runs are deterministic (direct LU, no noise) but the adaptive step
sequence can change with another BLAS/SuperLU build, and the collapse delta_2 is only known
to one snapshot spacing (delta*/40 in the quick runs); we allow 2 % relative on every number
(sigma_plat moves by 0.2 % from 250 to 500 cells in docs/collapse.md, the differences the
figures show are 20-100 %).  A missing reference file skips the comparison (and says how
to make it) rather than inventing numbers.
"""
import concurrent.futures as cf
import json
import math
import multiprocessing
import os

import numpy as np
import pytest

from cavities.analysis import collapse_summary as cs
from cavities import figures, sweep
from cavities.figures import chapter4 as ch4
from cavities.analysis import collapse_diagnostics as cd
from cavities.analysis import toy
from figure_regression import HERE, compare_nested, missing

REL = 0.02
#: the committed full-resolution figures and their runs
PUBLISHED = os.path.join(HERE, "..", "figures")


# -- fast: helpers --------------------------------------------------------------------
def test_power_law_fit_recovers_a_power_law_and_ignores_undefined_points():
    x = np.array([0.75, 1.0, 1.5, 2.0, 3.0, 4.0])
    y = 0.3 * x**1.44
    y[1] = np.nan  # a run without plateau
    a, b = cs.power_law_fit(x, y)
    assert a == pytest.approx(0.3, rel=1e-12) and b == pytest.approx(1.44, rel=1e-12)
    assert all(math.isnan(v) for v in cs.power_law_fit([1.0], [2.0]))


def test_toy_mapping_reproduces_the_fig4_9_settings():
    """M = 2/D and p_c^e = 0.3 chi_gs^1.44: chi_gs = 1..2 give the p_c^e = 0.3..0.8 of Fig 4.9
    (right; printed 0.3, 0.425, 0.55, 0.675, 0.8) to 0.02."""
    pce = [cs.toy_mapping(0.5, c, 0.18, 0.5)["p_ce"] for c in (1.0, 1.25, 1.5, 1.75, 2.0)]
    np.testing.assert_allclose(pce, [0.3, 0.425, 0.55, 0.675, 0.8], atol=0.02)
    assert cs.toy_mapping(0.5, 1.5, 0.18, 0.5)["M"] == 4.0


def test_fig4_7_delta_star_passes_the_toy_collapse():
    """delta* lies past the toy model's delta_2 (4.19), which rises with chi_gs and D."""
    for D in (0.35, 0.5, 0.65):
        stars = [ch4.fig4_7_delta_star(D, c) for c in (0.75, 1.5, 3.0)]
        assert np.all(np.diff(stars) >= 0) and max(stars) <= 0.85
        _, d2 = toy.simple_thresholds(2 / D, toy.plateau_stress_fit(1.5), 0.18, 0.5)
        assert ch4.fig4_7_delta_star(D, 1.5) > d2


def _diag(delta, cavity, sigma, S=None, inv=math.nan, d2=math.nan):
    n = len(delta)
    S = [math.nan] * n if S is None else S
    states = [cd.CollapseState(float(i), d, c, c, 0.0, s, g, 1.0, 1.0, math.nan, c)
              for i, (d, c, g, s) in enumerate(zip(delta, cavity, sigma, S))]
    return cd.CollapseDiagnostics(states=states, delta_invaded=inv, delta_2=d2,
                                  thresholds=dict(trim=0.15, invaded_min=0.04, solid_free=0.5, gas_rich=0.5))


def test_plateau_window_and_cycle_numbers_on_a_constructed_cycle():
    """A staircase cycle: invasion at 0.1, collapse at 0.2, retraction to 0 with the cavity
    jumping back at 0.05 (hysteresis): with trim 0.15 the plateau window is [0.115, 0.185] and the cycle
    numbers are those of the construction."""
    up = np.round(np.arange(0, 0.3001, 0.01), 10)
    down = up[::-1][1:]
    delta = np.concatenate([up, down])
    cavity = np.where(up < 0.2, 0.18 - np.clip(up - 0.1, 0, None) * 1.8, 0.0)
    cavity = np.concatenate([cavity, np.where(down <= 0.05, 0.17, 0.0)])
    sigma = np.concatenate([np.minimum(5 * up, 0.5) + np.where(up >= 0.2, 6 * (up - 0.2), 0),
                            np.where(down <= 0.05, 5 * down, 6 * (down - 0.2) + 0.45)])
    S = np.where((delta > 0.1) & (delta < 0.2), 0.9, np.nan)
    diag = _diag(delta, cavity, sigma, S, inv=0.1, d2=0.2)
    mask = cs.plateau_mask(diag)
    assert np.allclose(delta[mask], np.round(np.arange(0.12, 0.1801, 0.01), 10))
    assert cs.plateau_saturation(diag) == pytest.approx(0.9)
    cyc = cs.cycle_numbers(diag)
    assert cyc["delta_collapse"] == pytest.approx(0.2) and cyc["sigma_collapse"] == pytest.approx(0.5)
    assert cyc["delta_reform"] == pytest.approx(0.05) and cyc["Delta_g_after_reform"] == pytest.approx(0.17)
    assert cyc["sigma_reform"] == pytest.approx(6 * (0.06 - 0.2) + 0.45)


def test_branch_and_rate_differences_on_constructed_runs():
    """A retraction that retraces the advance differs by 0; one shifted by 0.01 in stress
    differs by 0.01.  Two speeds whose stress curves differ by 0.02 on the plateau give 0.02
    there, and shifted thresholds give the shifts."""
    up = np.round(np.arange(0, 0.2001, 0.01), 10)
    delta = np.concatenate([up, up[::-1][1:]])
    cav = 0.18 - 0.5 * np.clip(delta - 0.1, 0, None)
    sig = np.minimum(5 * delta, 0.5)
    same_way = cs.branch_difference(_diag(delta, cav, sig))
    assert same_way["max_diff_cavity_size"] == pytest.approx(0, abs=1e-12)
    assert same_way["max_diff_sigma_bar"] == pytest.approx(0, abs=1e-12) and same_way["delta_turn"] == 0.2
    back = np.arange(len(delta)) > int(np.argmax(delta))
    shifted = cs.branch_difference(_diag(delta, cav, sig + 0.01 * back))
    assert shifted["max_diff_sigma_bar"] == pytest.approx(0.01)
    fast = _diag(up, cav[:len(up)], sig[:len(up)], inv=0.1, d2=0.3)
    slow = _diag(up, cav[:len(up)], sig[:len(up)] + 0.02 * (up > 0.1), inv=0.1, d2=0.3)
    fast.delta_1, slow.delta_1 = 0.1, 0.104
    fast.sigma_plat, slow.sigma_plat = 0.5, 0.52
    rd = cs.rate_difference(fast, slow)
    assert rd["max_diff_sigma_bar_plateau"] == pytest.approx(0.02) and rd["max_diff_cavity_size"] == 0
    assert rd["shift_delta_1"] == pytest.approx(0.004) and rd["shift_sigma_plat"] == pytest.approx(0.02)


@pytest.mark.parametrize("fig_id", ["fig4_2", "fig4_3", "fig4_4", "fig4_7"])
def test_every_case_is_valid_before_work(fig_id):
    """Full and quick case lists: distinct usable names, valid options (ParameterError first)."""
    for quick in (True, False):
        sweep.validate(figures.FIGURES[fig_id].cases(quick))
    assert fig_id in figures.CHAPTERS[4]


# -- quick figures ---------------------------------------------------------------------
def _quick(fig_id, tmp_path):
    """Run the quick cases on ONE worker process, then make the figure from the cache."""
    with cf.ProcessPoolExecutor(1, initializer=sweep._init_worker,
                                mp_context=multiprocessing.get_context("spawn")) as ex:
        figures.compute(figures.FIGURES[fig_id], os.path.join(tmp_path, "quick", "data"), True,
                        progress=False, executor=ex)
    png = figures.make(fig_id, str(tmp_path), quick=True, progress=False)
    assert os.path.getsize(png) > 10_000
    base = os.path.join(tmp_path, "quick")
    summary = json.load(open(os.path.join(base, f"{fig_id}.json")))
    figures.replot(fig_id, base, quick=True)
    assert json.load(open(os.path.join(base, f"{fig_id}.json"))) == summary
    return summary


def _against_reference(fig_id, summary):
    """The reference holds every number of the quick summary except the costs (wall time,
    steps) and the round-off-level ones (solid drift, plateau spread: asserted by physics)."""
    path = os.path.join(HERE, "reference", f"{fig_id}_quick.json")
    if not os.path.exists(path):
        missing(f"no {path}: create it from a verified `figures.make({fig_id!r}, out, quick=True)`")
    compare_nested(summary, json.load(open(path)), REL)


def _stiffness(q):
    return 2.0 / (q["D"] * (1.0 - q["Delta_g_start"]))


def test_fig4_2_quick(tmp_path):  # one quick collapse run, about 1 min (the others: slow)
    s = _quick("fig4_2", tmp_path)
    panels = s["panels"]
    assert s["status"] == "complete" and len(panels) == 5
    # pre-invasion (panels 1-2): cavity size about constant, stress rising at (4.16)'s stiffness
    assert abs(panels[1]["Delta_g"] - panels[0]["Delta_g"]) < 0.05 * panels[0]["Delta_g"]
    assert panels[0]["sigma_bar"] < panels[1]["sigma_bar"] < panels[2]["sigma_bar"]
    assert s["pre_slope"] == pytest.approx(_stiffness(s), rel=0.25)
    # invasion then collapse: a flat plateau between delta_1 and delta_2, cavity gone at the end
    assert 0 < s["delta_1"] < s["delta_2"] <= 0.25
    assert s["sigma_plat_spread"] < 0.05 * s["sigma_plat"]
    assert panels[3]["Delta_g"] < panels[2]["Delta_g"] and panels[3]["B"] > panels[2]["B"]
    assert abs(s["solid_drift"]) < 1e-8
    # the fresh run's plateau is the free energy's three-state coexistence (an independent
    # computation, analysis.coexistence), not only the snapshot's number
    _agrees_with_coexistence([s])
    _against_reference("fig4_2", s)


@pytest.mark.slow  # minutes of collapse runs
def test_fig4_3_quick(tmp_path):
    s = _quick("fig4_3", tmp_path)
    cases = {(q["D"], q["chi_gs"]): q for q in s["cases"]}
    assert all(q["status"] == "complete" for q in cases.values())
    # D controls the stiffness, not the plateau; chi_gs the plateau, not the stiffness (§4.1.2)
    soft, ref, weak = cases[(0.5, 1.5)], cases[(0.35, 1.5)], cases[(0.5, 1.0)]
    assert ref["pre_slope"] > soft["pre_slope"]
    assert ref["sigma_plat"] == pytest.approx(soft["sigma_plat"], rel=0.1)
    assert weak["sigma_plat"] < soft["sigma_plat"]
    assert weak["pre_slope"] == pytest.approx(soft["pre_slope"], rel=0.15)
    _against_reference("fig4_3", s)


@pytest.mark.slow  # minutes of collapse runs
def test_fig4_4_quick(tmp_path):
    s = _quick("fig4_4", tmp_path)
    assert s["status"] == "complete" and s["delta_collapse"] is not None
    # hysteresis (§4.2): the cavity re-forms later on the way back, at a lower stress
    assert s["delta_reform"] is not None and s["delta_reform"] < s["delta_collapse"]
    assert s["sigma_reform"] < s["sigma_collapse"]
    assert s["Delta_g_final"] > 0.5 * s["Delta_g_start"]
    _against_reference("fig4_4", s)


@pytest.mark.slow  # minutes of collapse runs
def test_fig4_7_quick(tmp_path):
    s = _quick("fig4_7", tmp_path)
    assert s["fit_sigma_plat"]["exponent"] > 0           # plateau rises with chi_gs (4.11)
    assert s["fit_liquid_saturation"]["exponent"] < 0    # residual liquid falls with chi_gl (4.12)
    assert all(0.5 < q["S_g_plat"] < 1 for q in s["b"])
    _against_reference("fig4_7", s)


# -- fast: the retraction and a Fig 4.7 case, simulated ---------------------------------
# The quick Fig 4.4 cycle costs 140 s (9500 sweeps: every cell the re-forming cavity reaches
# is an event), the quick Fig 4.7 four runs; so the default suite simulates a cycle of half
# the cavity (collapse at delta ~ 0.19, 60 s, 4000 sweeps) and one Fig 4.7 case (about 1 min)
# at the full resolution and piston speed.

#: a cycle of the Fig 4.2 preset with half its cavity: collapse, then retraction to delta = 0
SMALL_CYCLE = dict(Delta_g0=0.09, delta_star=0.22, retract_to=0.0, snapshots=41)


def _run(tmp_path, name, **set_values):
    from cavities import runner
    r = runner.run("collapse", preset="fig4_2", set_values=set_values, cells=500,
                   out=str(tmp_path / name), progress=False)
    assert r.meta["status"] == "complete"
    return r


def test_a_small_cavity_collapses_then_re_forms_on_retraction_at_a_lower_stress(tmp_path):
    """§4.2 simulated: the cavity is invaded at the coexistence plateau and collapses; on the
    way back the packing first relaxes along the collapsed branch and the cavity re-forms only
    at a smaller delta and a lower stress (hysteresis), then the stress retraces the advance.
    The collapse point moves with the cavity size as the toy model (4.19) says."""
    r = _run(tmp_path, "cycle", **SMALL_CYCLE)
    diag = cd.diagnose_collapse(r)
    q, cyc = cs.case_numbers(r), cs.cycle_numbers(diag)
    d, cav, sig = (diag.column(k) for k in ("delta", "cavity_total", "sigma_bar"))
    assert np.ptp(diag.column("solid")) < 1e-8                     # solid conserved
    # the plateau is the free energy's three-state coexistence, whatever the cavity size
    assert q["sigma_plat"] == pytest.approx(q["sigma_plat_coexistence"], rel=5e-3)
    # collapse before the turn: no solid-free region left at delta*
    turn = int(np.argmax(d))
    assert cyc["delta_collapse"] is not None and cyc["delta_collapse"] < d[turn] and cav[turn] == 0.0
    # the toy model's delta_2 (M = 2/D, the plateau fit): the shift from the Fig 4.2 cavity
    # (delta_2 = 0.2425, docs/collapse.md; rerun by test_fig4_2_quick) to this one's size
    toy_d2 = lambda g: toy.simple_thresholds(2.0 / 0.5, toy.plateau_stress_fit(1.5), g, 0.5)[1]
    shift_toy = toy_d2(0.18) - toy_d2(q["Delta_g_start"])
    assert 0.2425 - cyc["delta_collapse"] == pytest.approx(shift_toy, rel=0.15)   # 0.0555 vs 0.058
    # hysteresis: re-formation later on the way back, from a lower stress
    assert cyc["delta_reform"] is not None
    assert cyc["delta_reform"] < cyc["delta_collapse"] - 0.02      # measured 0.143 vs 0.187
    assert cyc["sigma_reform"] < 0.8 * cyc["sigma_collapse"]       # measured 0.361 vs 0.546
    # below the re-formation the stress retraces the advance (the elastic branch, (4.16))
    up, down = slice(0, turn + 1), slice(turn, None)
    below = d[up] < cyc["delta_reform"] - 0.03
    back = np.interp(d[up][below], d[down][::-1], sig[down][::-1])
    assert np.max(np.abs(back - sig[up][below])) < 0.02 * sig[up][below].max()
    # and the cavity is back to about its start size when the piston is home
    assert d[-1] == pytest.approx(0.0, abs=1e-12) and cav[-1] == pytest.approx(cav[0], rel=0.05)


def test_fig4_7_case_chi_gl_4_sits_on_its_coexistence_with_more_residual_liquid(tmp_path):
    """One case of the quick Fig 4.7 (b: chi_gl = 4), simulated: its plateau stress and invaded
    saturation are the coexistence of the free energy at chi_gl = 4 (analysis.coexistence), and
    less gas fills the invaded region than at chi_gl = 5 (the quick Fig 4.2 run, the same case
    at chi_gl = 5: tests/reference/fig4_7_quick.json, pinned by test_fig4_2_quick), as (4.12)
    says; the case's numbers equal the quick reference's to REL."""
    case = next(c for c in ch4._cases_4_7(True) if c.name == "b:D=0.5,chi_gs=1.5,chi_gl=4")
    r = _run(tmp_path, "case", **case.set_values)
    q = cs.case_numbers(r)
    _agrees_with_coexistence([q])
    ref = {c["chi_gl"]: c for c in json.load(open(os.path.join(HERE, "reference", "fig4_7_quick.json")))["b"]}
    assert q["S_g_plat"] < ref[5.0]["S_g_plat"] - 0.01             # 0.935 against 0.962
    assert q["S_g_coexistence"] < cs.plateau_coexistence(dict(r.meta["parameters"], chi_gl=5.0)).S_g_bar
    compare_nested({k: q[k] for k in ref[4.0] if k != "name"}, {k: v for k, v in ref[4.0].items() if k != "name"}, REL)


def _without_costs(tree):
    """A summary without the wall times and step counts (machine-dependent)."""
    if isinstance(tree, dict):
        return {k: _without_costs(v) for k, v in tree.items() if k not in ("wall_time", "steps", "caption", "figure")}
    if isinstance(tree, list):
        return [_without_costs(v) for v in tree]
    return tree


@pytest.mark.slow
@pytest.mark.parametrize("fig_id", ["fig4_2", "fig4_3", "fig4_4", "fig4_7"])
def test_full_figure_reproduces_the_published_numbers(fig_id, tmp_path, monkeypatch):
    """Full resolution, rerun from scratch (fig4_7: the grid of the published runs; the
    default grid takes hours): every number of figures/<id>.json to REL."""
    path = os.path.join(PUBLISHED, f"{fig_id}.json")
    if not os.path.exists(path):
        missing(f"{fig_id} is not published yet")
    ref = json.load(open(path))
    if fig_id == "fig4_7":
        for part, keys in (("a", ("chi_gs", "D", "chi_gsl")), ("b", ("chi_gl", "D", "chi_gs"))):
            grid = {k: tuple(sorted({q[k] for q in ref[part]})) for k in keys}
            monkeypatch.setitem(ch4.FIG4_7, part, grid)
    figures.make(fig_id, str(tmp_path), quick=False, progress=False)
    got = json.load(open(os.path.join(tmp_path, f"{fig_id}.json")))
    compare_nested(_without_costs(got), _without_costs(ref), REL)


# -- fast: the published runs, re-diagnosed ---------------------------------------------
# Each collapse run costs >= 1300 sweeps at any resolution (docs/collapse.md, "Quick
# versions"), about 1 min each since the cheaper assembly, so the default suite reruns the
# quick Fig 4.2 run, a small cavity's cycle and one Fig 4.7 case (above). For the figures it
# re-plots each from the committed runs (figures/data/<id>/) and checks the thesis's
# statements on what the diagnostics find; the slow tests above and below rerun their cases.


def _replot_published(fig_id, tmp_path):
    import shutil
    src = os.path.join(PUBLISHED, "data", fig_id)
    if not (os.path.isdir(src) and os.path.exists(os.path.join(PUBLISHED, f"{fig_id}.json"))):
        missing(f"{fig_id} is not published yet (figures/{fig_id}.json and its runs)")
    shutil.copytree(src, os.path.join(tmp_path, "data", fig_id))
    figures.replot(fig_id, str(tmp_path))
    got = json.load(open(os.path.join(tmp_path, f"{fig_id}.json")))
    # the re-diagnosed numbers are the published ones (the diagnostics did not drift)
    compare_nested(got, {k: v for k, v in json.load(open(os.path.join(PUBLISHED, f"{fig_id}.json"))).items()
                         if k not in ("caption", "figure")}, 1e-9)
    return got


def test_fig4_3_published_runs_show_the_three_regimes_and_fit_4_11(tmp_path):
    """§4.1.2 on the nine Fig 4.3 runs (500 cells, delta* = 0.4): sigma_plat independent of D
    (spread < 2 %), rising with chi_gs as the thesis's fit (4.11) 0.3 chi_gs^1.44 (our fit to
    the five D = 0.5 runs within 0.02 in the coefficient and 0.1 in the exponent); softer
    packings invade later with a lower pre-invasion slope; the post-collapse slope exceeds the
    pre-invasion one."""
    s = _replot_published("fig4_3", tmp_path)
    cases = {(q["D"], q["chi_gs"]): q for q in s["cases"]}
    over_D = [cases[(D, 1.5)] for D in (0.2, 0.35, 0.5, 0.65, 0.8)]
    plat = np.array([q["sigma_plat"] for q in over_D])
    assert np.ptp(plat) < 0.02 * plat.mean()
    assert np.all(np.diff([q["pre_slope"] for q in over_D]) < 0)
    assert np.all(np.diff([q["delta_1"] for q in over_D]) > 0)
    over_chi = [cases[(0.5, c)] for c in (1.0, 1.25, 1.5, 1.75, 2.0)]
    a, b = cs.power_law_fit([q["chi_gs"] for q in over_chi], [q["sigma_plat"] for q in over_chi])
    assert a == pytest.approx(0.3, abs=0.02) and b == pytest.approx(1.44, abs=0.1)
    for q in s["cases"]:
        assert q["post_slope"] > q["pre_slope"] and q["sigma_plat_spread"] < 1e-3 * q["sigma_plat"]
        assert q["delta_1"] < q["delta_2"] < q["delta_end"]
        # the gas reaches the permeable piston, if at all, only after the collapse, as all the
        # liquid is expelled (measured: the last snapshot, delta = 0.4, of 3 of the 9 runs)
        if q["delta_breakthrough"] is not None:
            assert q["delta_2"] < q["delta_breakthrough"] <= q["delta_end"]
    assert 0 < sum(q["delta_breakthrough"] is not None for q in s["cases"]) < len(s["cases"])
    _agrees_with_coexistence(s["cases"])


def _agrees_with_coexistence(cases):
    """The plateau is the three-state coexistence of the free energy (analysis.coexistence):
    sigma_plat within 0.5 % of its -sigma'(U) (measured: 0.02-0.23 %, the runs slightly above:
    mesh and piston speed, docs/collapse.md) and the core saturation of the invaded region within
    1e-3 of its S_g (measured <= 4e-4, 7.8e-4 at chi_gs = 0.75; the region mean S_g bar is 4e-3
    to 1e-2 lower, so this separates the two)."""
    for q in cases:
        assert q["sigma_plat"] == pytest.approx(q["sigma_plat_coexistence"], rel=5e-3), q
        # no core: a run that ends just after the invasion, its invaded region shorter than the
        # 6 sqrt(Gamma) = 0.06 a core needs in all but < 3 snapshots (Fig 4.7's D = 0.65,
        # chi_gs = 3: 0.048 at its delta* = 0.358; D = 0.5, chi_gs = 2.5, chi_gsl = 1: 0.089 in
        # its last snapshot only).  A run that reaches the collapse has one.
        if q["S_g_core"] is not None:
            assert q["S_g_core"] == pytest.approx(q["S_g_coexistence"], abs=1e-3), q
        else:
            assert q["delta_2"] is None, q
        assert q["S_g_plat"] < q["S_g_coexistence"] - 3e-3, q


def test_fig4_2_published_run_matches_its_documented_numbers(tmp_path):
    """docs/collapse.md: delta_1 = 0.1198, delta_2 = 0.2425, sigma_plat = 0.5464 (500 cells);
    solid conserved to 1e-9, gas lost through the piston 6 % by delta = 0.3."""
    s = _replot_published("fig4_2", tmp_path)
    assert s["delta_1"] == pytest.approx(0.1198, abs=1e-3) and s["delta_2"] == pytest.approx(0.2425, abs=3e-3)
    assert s["sigma_plat"] == pytest.approx(0.5464, rel=1e-3)
    _agrees_with_coexistence([s])   # 0.5464 against 0.5460
    assert s["post_slope"] > s["pre_slope"] and abs(s["solid_drift"]) < 1e-9
    assert 0.0 < s["gas_lost_fraction"] < 0.08
    # the quasi-static limit: at half the piston speed sigma bar(delta) moves by < 1e-3
    half = s["half_speed"]
    assert half["max_diff_sigma_bar"] < 1e-3 and abs(half["shift_sigma_plat"]) < 1e-3
    assert abs(half["shift_delta_2"]) <= 0.0025  # one snapshot spacing
    # §4.1.3: with chi_gsl = 0 the invading gas spreads through the whole packing and the
    # stress keeps rising where the chi_gsl = 5 run has its plateau; with it, gas stays compact
    none = s["chi_gsl_0"]
    assert none["gas_spread_max"] > 0.95 and s["gas_spread_max"] < 0.6
    assert none["slope_on_ref_plateau"] > 0.25 * none["pre_slope"] and abs(s["slope_on_plateau"]) < 0.01


def test_fig4_7_published_runs_fit_4_11_and_show_s_g_rising_with_chi_gl(tmp_path):
    """Fig 4.7 (the committed part of the grid): our power law for sigma_plat within 0.03 of
    (4.11)'s coefficient and 0.1 of its exponent; S_g bar rising with chi_gl towards 1 on every
    (D, chi_gs) line (the sign of (4.12)'s exponent; its size differs: docs/collapse.md); the
    plateau flat on every run; every run's plateau is the three-state coexistence."""
    s = _replot_published("fig4_7", tmp_path)
    fa, fb = s["fit_sigma_plat"], s["fit_liquid_saturation"]
    assert fa["coefficient"] == pytest.approx(0.3, abs=0.03) and fa["exponent"] == pytest.approx(1.44, abs=0.1)
    lines = {(q["D"], q["chi_gs"]) for q in s["b"]}
    for line in lines:
        b = sorted((q for q in s["b"] if (q["D"], q["chi_gs"]) == line), key=lambda q: q["chi_gl"])
        S = [q["S_g_plat"] for q in b]
        assert np.all(np.diff(S) > 0) and 0.8 < S[0] and S[-1] < 1, line
    assert fb["exponent"] < -1
    # a run without a plateau is one past the critical point where the invaded and uninvaded
    # pore states of the coexistence merge (at chi_gsl = 1: chi_gs = 3 for D = 0.5, chi_gs >= 2.5
    # for D = 0.65; test_coexistence): the gas then spreads into the pores as the piston
    # advances, as with chi_gsl = 0 (§4.1.3); and every run past it has no plateau
    for q in s["a"] + s["b"]:
        assert (q["sigma_plat"] is None) == (q["sigma_plat_coexistence"] is None), q["name"]
    plateaus = [q for q in s["a"] + s["b"] if q["sigma_plat"] is not None]
    assert len(plateaus) >= 0.9 * len(s["a"] + s["b"])
    # flat: the fitted line changes by less than 0.5 % across the plateau (at most 0.23 %,
    # at D = 0.65, chi_gs = 2, chi_gsl = 1 near that critical point); about it, the mesh
    # ripple of the invasion front crossing the cells, below 1e-3 (at most 8.4e-4 at 500
    # cells; five times smaller at 1000: docs/collapse.md)
    # (one run, a:D=0.65,chi_gs=3,chi_gsl=5, stops at delta* 3e-3 past its invasion: a plateau
    # of one snapshot, no line)
    lined = [q for q in plateaus if q["sigma_plat_trend"] is not None]
    assert len(lined) >= len(plateaus) - 1
    for q in lined:
        assert abs(q["sigma_plat_trend"]) < 5e-3 * q["sigma_plat"], q["name"]
        assert q["sigma_plat_ripple"] < 1e-3 * q["sigma_plat"], q["name"]
    _agrees_with_coexistence(plateaus)
    # the thermodynamic exponent of the invaded region's liquid: that of its core, about -3.1;
    # the region mean's -2.4 comes from its diffuse edges (docs/collapse.md)
    assert s["fit_liquid_saturation_core"]["exponent"] == pytest.approx(
        s["fit_liquid_saturation_coexistence"]["exponent"], abs=0.05)
    assert s["fit_liquid_saturation_core"]["exponent"] < fb["exponent"] - 0.5


def test_fig4_4_published_runs_show_hysteresis_and_a_reversible_partial_cycle(tmp_path):
    """§4.2 on the committed Fig 4.4 runs: after complete collapse the cavity re-forms on
    retraction suddenly (inside the packing, away from the wall), at a smaller delta and a lower
    stress than it collapsed (measured: 0.2575 and 0.770 against 0.3617 and 1.461), back to
    about its initial size (0.147 against 0.180); the cycle stopped before the collapse (delta* = 0.224) retraces
    its advance (Delta_g within 5e-3, sigma bar within 0.01; measured 1.2e-3 and 4.6e-3)."""
    s = _replot_published("fig4_4", tmp_path)
    assert s["delta_collapse"] is not None and s["delta_reform"] is not None
    assert s["delta_reform"] < s["delta_collapse"] and s["sigma_reform"] < s["sigma_collapse"]
    assert s["Delta_g_after_reform"] > 0.8 * s["Delta_g_start"]
    _agrees_with_coexistence([s])   # the chi_gs = 3 plateau: 1.4611 against 1.4581
    part = s["partial"]
    assert part["delta_2"] is None and part["delta_turn"] == pytest.approx(0.224)
    assert part["max_diff_cavity_size"] < 5e-3 and part["max_diff_sigma_bar"] < 0.01

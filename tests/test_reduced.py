"""Reduced equilibrium model (thesis §3.3, §4.2) and the Fig 2.2 mixing-energy minima."""
import json
import math
import os

import numpy as np
import pytest

from cavities import figures, physics
from cavities.analysis import reduced
from cavities.parameters import ParameterError, Parameters, preset

HERE = os.path.dirname(__file__)
FIG3_2, _ = preset("fig3_2")
MEANS = (0.52, 0.288, 0.01)  # Fig 3.7: phi_s_bar, phi_g_bar, phi_l^b


def _cases():
    """(params, means): cavity + pore-bubble + solid-rich; two pore-bubbles; pore-bubble +
    homogeneous; a lone cavity."""
    return [(FIG3_2.replace(D=0.2, chi_gs=2.0), MEANS), (FIG3_2.replace(D=1.0, chi_gs=0.5), MEANS),
            (FIG3_2.replace(D=0.45, chi_gs=0.5), MEANS), (FIG3_2.replace(D=2.0, chi_gs=4.0), MEANS)]


# -- constraints and stationarity --------------------------------------------------
@pytest.mark.parametrize("p, means", _cases())
def test_minima_satisfy_constraints_and_are_stationary(p, means):
    sb, gb, lb = means
    eq = reduced.find_minima(p, sb, gb, lb)
    assert eq.global_minimum == eq.local_minima[0]
    assert len(eq.local_minima) >= 1
    f = lambda R, g: float(reduced.total_energy(R, g, lb, sb, gb, p))
    for m in eq.local_minima:
        if m.state == "homogeneous":
            # no bubble of any composition lowers F_T at small R
            g = np.linspace(0.01, 1 - lb, 400)
            assert np.nanmin(reduced.total_energy(1e-5, g, lb, sb, gb, p)) > m.F_T
            continue
        # (3.9), (3.10) and no-void
        phi_s_b = 1 - m.phi_g_b - m.phi_l_b
        assert m.R * m.phi_g_b + (1 - m.R) * m.phi_g_w == pytest.approx(gb, abs=1e-12)
        assert m.R * phi_s_b + (1 - m.R) * m.phi_s_w == pytest.approx(sb, abs=1e-12)
        assert all(0 < x < 1 for x in (m.phi_g_w, m.phi_s_w, 1 - m.phi_g_w - m.phi_s_w))
        h = 1e-6
        dR = (f(m.R + h, m.phi_g_b) - f(m.R - h, m.phi_g_b)) / (2 * h)
        assert abs(dR) < 1e-5
        if m.edge:
            # cavity on phi_s^b = 0: F_T would fall further past the edge (KKT), not stationary
            assert m.state == "cavity" and m.phi_g_b == pytest.approx(1 - lb)
            assert (f(m.R, m.phi_g_b) - f(m.R, m.phi_g_b - h)) / h < -1e-3
        else:
            dg = (f(m.R, m.phi_g_b + h) - f(m.R, m.phi_g_b - h)) / (2 * h)
            assert abs(dg) < 1e-5
            # and a minimum, not a saddle: every neighbour is higher
            for a in np.linspace(0, 2 * np.pi, 8, endpoint=False):
                assert f(m.R + 1e-4 * np.cos(a), m.phi_g_b + 1e-4 * np.sin(a)) > m.F_T


def test_homogeneous_energy_is_the_R_to_0_limit():
    p, (sb, gb, lb) = FIG3_2.replace(D=0.3), MEANS
    F0 = reduced.homogeneous_energy(sb, gb, p)
    assert float(reduced.total_energy(1e-9, 0.7, lb, sb, gb, p)) == pytest.approx(F0, abs=1e-8)
    assert reduced.state_energy(0.0, 0.7, lb, sb, gb, p) == F0


def test_homogeneous_state_is_found_when_gas_is_scarce():
    out = reduced.calculate(FIG3_2.replace(D=1.0, chi_gs=0.5), dict(phi_s_bar=0.5, phi_g_bar=0.05))
    assert out["state"] == "homogeneous" and out["R"] == 0.0


# -- the energies ------------------------------------------------------------------
def test_mixing_energy_is_3_12_and_elastic_energy_is_3_13():
    p = FIG3_2.replace(D=0.7, varsigma=0.3, chi_gsl=2.0)
    R, g, lb, sb, gb = 0.2, 0.8, 0.01, 0.52, 0.288
    gw = (gb - R * g) / (1 - R)
    sw = (sb - R * (1 - g - lb)) / (1 - R)
    lw = 1 - gw - sw

    def FM(pg, pl, ps):  # (3.12) written out
        xl = lambda x: x * math.log(x) if x > 0 else 0.0
        return (xl(pg) + xl(pl) + p.chi_gs * pg * ps + p.chi_gl * pg * pl + p.chi_gsl * pg * ps * pl)

    J = (1 - p.phi0) / sw  # J_w of (3.13)
    FE = (J**2 - 1 - 2 * math.log(J) + p.varsigma * math.log(J) ** 2) / (2 * p.D * J)
    expected = R * FM(g, lb, 1 - g - lb) + (1 - R) * (FM(gw, lw, sw) + FE)
    assert reduced.state_energy(R, g, lb, sb, gb, p) == pytest.approx(expected, rel=1e-13)
    # J_w is the Jacobian (2.44) of the wet porosity
    assert physics.jacobian(1 - sw, p.phi0) == pytest.approx(J, rel=1e-14)


def test_fig3_6_mixing_minimum_at_mean_gas_fraction_and_elastic_energy_grows():
    """Fig 3.6: F_M minimal at R ~ phi_g_bar = 0.3 for every D; F_E >= 0, increasing in R."""
    sb, gb, lb = 0.5, 0.3, 1e-4
    for D in (1.0, 0.3, 0.05):
        p = FIG3_2.replace(D=D, chi_gs=4.0, varsigma=0.0)
        R_mix, _ = reduced.minimise_along_cavity(0, p, sb, gb, lb)
        assert R_mix == pytest.approx(gb, abs=0.01)  # 0.296: a little gas stays wet (entropy)
        R, _, elastic, total = reduced.cavity_energy_curve(p, sb, gb, lb, 300)
        assert np.all(elastic >= 0) and elastic[0] == 0.0
        assert np.all(np.diff(elastic) > 0)
    # the equilibrium cavity shrinks as D falls (1, 0.3, 0.05 of Fig 3.6)
    R_eq = [reduced.minimise_along_cavity(2, FIG3_2.replace(D=D, chi_gs=4.0, varsigma=0.0), sb, gb, lb)[0]
            for D in (1.0, 0.3, 0.05)]
    assert R_eq[0] > R_eq[1] > R_eq[2] > 0


# -- regime statements of §3.3 ---------------------------------------------------
def test_regime_cavity_at_large_D_and_chi_pore_bubble_at_small():
    assert reduced.calculate(FIG3_2.replace(D=4.0, chi_gs=4.0))["state"] == "cavity"
    assert reduced.calculate(FIG3_2.replace(D=2.0, chi_gs=3.0))["state"] == "cavity"
    assert reduced.calculate(FIG3_2.replace(D=0.05, chi_gs=0.5))["state"] == "pore-bubble"
    assert reduced.calculate(FIG3_2.replace(D=0.2, chi_gs=1.0))["state"] == "pore-bubble"
    out = reduced.calculate(FIG3_2.replace(D=0.2, chi_gs=1.0))
    # §3.3.2: the pore-bubble has phi_g^b ~ phi0 = 0.5
    assert out["phi_g_b"] == pytest.approx(0.5, abs=0.05)


def test_fig3_8_crossover_for_chi_gs_2():
    """The thesis states D ~ 0.45; the printed equations give D = 0.261 (not tuned, see errata)."""
    (D,) = reduced.crossover_D(FIG3_2, 2.0, *MEANS, D_range=(0.1, 1.0))
    assert D == pytest.approx(0.2612, abs=2e-3)
    # either side: R_eq of pore-bubbles falls with D, that of cavities rises (Fig 3.8 text)
    R = {d: reduced.calculate(FIG3_2.replace(D=d, chi_gs=2.0)) for d in (0.1, 0.2, 0.4, 1.0)}
    assert R[0.1]["state"] == R[0.2]["state"] == "pore-bubble" and R[0.1]["R"] > R[0.2]["R"]
    assert R[0.4]["state"] == R[1.0]["state"] == "cavity" and R[0.4]["R"] < R[1.0]["R"]
    assert R[0.2]["R"] > R[0.4]["R"]  # the drop at the crossover


def test_regime_map_agrees_with_the_polished_minimiser():
    D, chi = np.array([0.05, 0.5, 4.0]), np.array([0.5, 2.0, 4.0])
    m = reduced.regime_map(FIG3_2, D, chi, *MEANS)
    names = list(reduced.STATE_CODES)
    for i, c in enumerate(chi):
        for k, d in enumerate(D):
            assert names[m["state"][i, k]] == reduced.calculate(FIG3_2.replace(D=d, chi_gs=c))["state"]


# -- §4.2 --------------------------------------------------------------------------
def test_compressed_means_conserve_solid_and_gas():
    d = np.array([0.0, 0.12, 0.3])
    sb, gb = reduced.compressed_means(d, 0.5, 0.18)
    np.testing.assert_allclose((1 - d) * sb, 0.82 * 0.5, rtol=1e-14)
    np.testing.assert_allclose((1 - d) * gb, 0.18, rtol=1e-14)


def test_fig4_initial_cavity_is_near_equilibrium_and_pore_bubble_appears_under_compression():
    p = preset("fig4_2")[0].replace(D=0.5, chi_gs=3.0)
    # §4.1.1: the initial condition (4.10) is close to the delta = 0 equilibrium
    eq0 = reduced.find_minima(p, *reduced.compressed_means(0.0, p.phi0), 0.01)
    assert [m.state for m in eq0.local_minima] == ["cavity"]
    assert eq0.global_minimum.R == pytest.approx(0.18, abs=0.005)
    # Fig 4.5: delta = 0.12 a single (cavity) minimum; delta = 0.28 also a pore-bubble
    b12 = reduced.branch_minima(reduced.find_minima(p, *reduced.compressed_means(0.12, p.phi0), 0.01))
    assert set(b12) == {"cavity"}
    eq28 = reduced.find_minima(p, *reduced.compressed_means(0.28, p.phi0), 0.01)
    b28 = reduced.branch_minima(eq28)
    assert b28["pore-bubble"].phi_g_b == pytest.approx(0.43, abs=0.02)  # thesis: ~0.4
    # compression drives the pore-bubble to become global (thesis: by 0.28; here 0.302)
    eq34 = reduced.find_minima(p, *reduced.compressed_means(0.34, p.phi0), 0.01)
    assert eq34.global_minimum.state == "pore-bubble" and "cavity" in reduced.branch_minima(eq34)


# -- Fig 2.2 -----------------------------------------------------------------------
def test_fig2_2_minima_are_stationary_points_on_the_simplex():
    p = Parameters().replace(chi_gs=5.0, chi_gl=7.0, chi_gsl=6.0)
    mins = reduced.mixing_minima(p)
    assert len(mins) == 2
    f = lambda g, l: float(physics.mixing_energy(g, g + l, p))
    interior = [m for m in mins if not m.edge]
    edge = [m for m in mins if m.edge]
    assert len(interior) == len(edge) == 1
    (m,) = interior  # 'along phi_g = 0': phi_g tiny, phi_l ~ 1/e
    assert m.phi_g < 1e-3 and m.phi_l == pytest.approx(1 / math.e, abs=2e-3)
    dg, dl = reduced.mixing_gradient(m.phi_g, m.phi_l, p)
    assert abs(dg) < 1e-5 and abs(dl) < 1e-5
    h = 1e-3 * m.phi_g
    for a in np.linspace(0, 2 * np.pi, 8, endpoint=False):
        assert f(m.phi_g + h * np.cos(a), m.phi_l + h * np.sin(a)) > m.F
    (e,) = edge  # 'at phi_g = 1': on phi_s = 0
    assert e.phi_g > 0.998 and e.phi_s == 0.0
    x = e.phi_g
    h = 1e-7
    d_edge = (f(x + h, 1 - x - h) - f(x - h, 1 - x + h)) / (2 * h)
    assert abs(d_edge) < 1e-5  # stationary along the edge
    dg, dl = reduced.mixing_gradient(e.phi_g, e.phi_l, p)
    assert dg < 0 and dl < 0  # inward (into phi_s > 0) derivatives -dg, -dl are positive


# -- validation --------------------------------------------------------------------
@pytest.mark.parametrize("settings, name", [
    (dict(phi_s_bar=1.2), "phi_s_bar"), (dict(phi_g_bar=0.0), "phi_g_bar"),
    (dict(phi_s_bar=0.6, phi_g_bar=0.4), "phi_g_bar + phi_s_bar"), (dict(phi_l_b=1.0), "phi_l_b"),
    (dict(phi_l_b="a"), "phi_l_b"), (dict(bubble=0.3), "unknown setting"),
])
def test_invalid_settings_raise(settings, name):
    with pytest.raises(ParameterError, match=name.replace("+", r"\+")):
        reduced.calculate(FIG3_2, settings)


def test_invalid_states_raise():
    with pytest.raises(ParameterError, match="R = 1.5"):
        reduced.state_energy(1.5, 0.9, 0.01, *MEANS[:2], FIG3_2)
    with pytest.raises(ParameterError, match="R = 0.5"):  # beyond R_max = phi_g_bar/phi_g^b
        reduced.state_energy(0.5, 0.9, 0.01, *MEANS[:2], FIG3_2)
    with pytest.raises(ParameterError, match="phi_g_b"):
        reduced.state_energy(0.1, -0.2, 0.01, *MEANS[:2], FIG3_2)
    with pytest.raises(ParameterError, match="delta"):
        reduced.compressed_means(0.7, 0.5, 0.18)
    with pytest.raises(ParameterError, match="D"):
        reduced.regime_map(FIG3_2, [-1.0], [1.0], *MEANS)


def test_calculate_json_keys():
    out = reduced.calculate(FIG3_2.replace(D=0.2, chi_gs=2.0))
    assert {"state", "R", "phi_g_b", "phi_l_b", "F_T", "local_minima"} <= set(out)
    json.dumps(out)
    assert out["local_minima"][0]["F_T"] == out["F_T"]
    assert [m["state"] for m in out["local_minima"]] == ["pore-bubble", "cavity", "solid-rich"]


# -- figure regression -------------------------------------------------------------
# The quick figures are deterministic numpy/scipy computations; the tolerances allow
# only for BLAS/libm rounding and the optimiser's stopping tests: 1e-6 on polished
# minima (xtol 1e-12..1e-14), 1e-4 on bisection results (tol 1e-3 in the quick run,
# compared with the stored midpoint), and 1e-3 on grid crossings of the regime map.
def _close(a, b, tol):
    if isinstance(b, dict):
        assert set(a) == set(b)
        for k in b:
            _close(a[k], b[k], tol)
    elif isinstance(b, list):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            _close(x, y, tol)
    elif isinstance(b, float):
        assert a == pytest.approx(b, abs=tol)
    else:
        assert a == b


TOLERANCES = {"fig2_2": 1e-6, "fig3_6": 1e-6, "fig3_7": 1e-3, "fig3_8": 1e-5, "fig4_5": 1e-5,
              "fig4_6": 1e-4}


@pytest.mark.parametrize("fig_id", sorted(TOLERANCES))
def test_quick_figure_matches_reference(fig_id, tmp_path):
    png = figures.make(fig_id, str(tmp_path), quick=True, progress=False)
    assert os.path.getsize(png) > 10_000
    summary = json.load(open(os.path.join(tmp_path, "quick", f"{fig_id}.json")))
    ref = json.load(open(os.path.join(HERE, "reference", f"{fig_id}_quick.json")))
    summary.pop("used_simulation_points", None), ref.pop("used_simulation_points", None)
    _close(summary, ref, TOLERANCES[fig_id])
    figures.replot(fig_id, os.path.join(tmp_path, "quick"), quick=True)
    again = json.load(open(os.path.join(tmp_path, "quick", f"{fig_id}.json")))
    again.pop("used_simulation_points", None)
    assert again == summary


def test_fig3_7_marks_the_fig3_2_runs_of_its_own_output_folder(tmp_path):
    """Fig 3.7 draws the Fig 3.2 simulation outcomes from the fig3_2.json beside it (the same
    --out, quick or not), never from the repository's figures/ folder; without one, plain markers."""
    points = [dict(D=0.05, chi_gs=0.5, state="cavities"), dict(D=4.0, chi_gs=4.0, state="uniform")]
    quick = tmp_path / "quick"
    quick.mkdir()
    (quick / "fig3_2.json").write_text(json.dumps({"points": points}))
    figures.make("fig3_7", str(tmp_path), quick=True, progress=False)
    _, meta = figures.load_data(str(quick / "data" / "fig3_7"))
    assert meta["simulation_points"] == points
    assert json.load(open(quick / "fig3_7.json"))["used_simulation_points"] is True
    elsewhere = tmp_path / "elsewhere"
    figures.make("fig3_7", str(elsewhere), quick=True, progress=False)
    _, meta = figures.load_data(str(elsewhere / "quick" / "data" / "fig3_7"))
    assert meta["simulation_points"] is None

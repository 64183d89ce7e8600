"""Linear stability analysis (thesis §3.2, Appendix C): cavities.analysis.stability."""
import json
import math

import numpy as np
import pytest

from figure_regression import quick_figure_against_reference

from cavities import physics
from cavities.analysis import stability as st
from cavities.parameters import ParameterError, preset

FIG31, _ = preset("fig3_1")
FIG32, _ = preset("fig3_2")

# parameter sets exercising every term: Fig 3.1; the Fig 3.2 set (chi_gsl = 3.5, varsigma = 0)
# with advection and a stable D; a stronger pre-compression with unequal Gamma_i
CASES = {
    "fig3_1": FIG31,
    "fig3_1_stable_D": FIG31.replace(D=0.5),
    "fig3_2_chi_gsl_Q0": FIG32.replace(D=1.0, chi_gs=2.0, Q0=0.3),
    "precompressed": FIG31.replace(phi_star=0.08, S0=0.4, varsigma=0.7, chi_gsl=-1.2, Mr=3.0,
                                   Gamma1=2e-4, Gamma2=5e-5, Gamma3=1e-4),
}


# -- closed form against a numerical linearisation of (2.36)-(2.37) ---------------------
@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("k", [5.0, 30.0, 59.6, 150.0])   # 150 > k_c: a decaying mode
def test_closed_form_equals_complex_step_linearisation(case, k):
    """Complex-step differentiation has no subtractive cancellation, so the numerical A is
    exact up to rounding in the finite differences: each 3-point Laplacian of the resolved
    mode loses ~(cells/2pi)^2 ~ 26 in relative precision and at most two are nested
    (the k^4 terms), giving ~1e-13; we allow 1e-12 of max|A|.  The closed form is
    evaluated at the discrete symbols 2 sin(k dx/2)/dx (Laplacian) and sin(k dx)/dx
    (advection), for which the identity is exact."""
    p = CASES[case]
    A_num, dx = st.numerical_operator(k, p, cells=32)
    A = st.linear_operator(k, p, dx=dx)
    scale = np.abs(A).max()
    np.testing.assert_allclose(A_num, A, rtol=0, atol=1e-12 * scale)
    # the sign of (3.4) as printed, -U(k^2 H + k^4 N), is not the linearisation
    m = st.matrices(p)
    k2, k1 = st.discrete_symbols(k, dx)
    printed_34 = -m["U"] @ (k2**2 * m["H"] + k2**4 * m["N"]) - 1j * p.Q0 * k1 * np.eye(2)
    assert np.abs(printed_34 - A_num).max() > 1e-6 * scale


def test_discrete_operator_converges_to_continuum_at_second_order():
    k = 40.0
    A = st.linear_operator(k, FIG31)
    errs = [np.abs(st.numerical_operator(k, FIG31, cells=n)[0] - A).max() for n in (32, 64)]
    assert errs[0] / errs[1] == pytest.approx(4.0, rel=0.02)


def test_dispersion_roots_are_the_eigenvalues_of_A():
    k = np.array([0.5, 10.0, 59.6, 94.0, 200.0])
    for p in CASES.values():
        s_plus, s_minus = st.dispersion(k, p)
        eig = np.sort_complex(np.linalg.eigvals(st.linear_operator(k, p)))
        ours = np.sort_complex(np.stack([s_plus, s_minus], axis=-1))
        np.testing.assert_allclose(ours, eig, rtol=1e-10, atol=1e-9 * np.abs(eig).max())
        assert np.all(s_plus.real >= s_minus.real)


# -- stability condition (3.8), band, most unstable mode ----------------------------------
def _brute_force_unstable(p):
    k = np.geomspace(1e-3, 1e3, 20001)
    return bool(np.any(st.growth_rate(k, p) > 0))


def test_condition_38_agrees_with_brute_force_scan():
    D_c = st.critical_D(FIG31)
    points = [(D, S0, chi) for D in (0.3, 0.8, 0.98 * D_c, 1.02 * D_c, 2.0, 5.0)
              for S0 in (0.2, 0.45, 0.55, 0.7, 0.9) for chi in (2.0, 3.0, 4.0)]
    verdicts = []
    for D, S0, chi in points:
        p = FIG31.replace(D=D, S0=S0, chi_gs=chi)
        verdicts.append(st.is_unstable(p))
        assert verdicts[-1] == _brute_force_unstable(p), (D, S0, chi)
        assert verdicts[-1] == (st.unstable_band(p) is not None), (D, S0, chi)
    assert 20 < sum(verdicts) < len(points) - 20          # both sides well represented


def test_band_edges_are_neutral():
    k_a, k_c = st.unstable_band(FIG31)
    assert k_a == 0.0
    assert k_c == pytest.approx(94.439, abs=1e-3)          # sympy derivation: 94.439
    g = st.growth_rate(np.array([0.5 * k_c, k_c * (1 - 1e-6), k_c * (1 + 1e-6)]), FIG31)
    assert g[0] > 0 and g[1] > 0 and g[2] < 0
    c = st.coefficients(FIG31)
    assert c["b1"] + c["b2"] * k_c**2 + c["b3"] * k_c**4 == pytest.approx(0.0, abs=1e-12 * abs(c["b1"]))


def test_most_unstable_mode_maximises_growth():
    k_star, s_star = st.most_unstable(FIG31)
    # independent sympy derivation (/tmp/notes/lsa_output.txt): k* = 59.638, s* = 4373.1595003808
    assert k_star == pytest.approx(59.638, abs=1e-3)
    assert s_star == pytest.approx(4373.1595003808, rel=1e-10)
    k = np.linspace(1e-3, 200, 200001)
    assert st.growth_rate(k, FIG31).max() <= s_star * (1 + 1e-12)
    h = 1e-4 * k_star
    slope = (st.growth_rate(k_star + h, FIG31) - st.growth_rate(k_star - h, FIG31)) / (2 * h)
    assert abs(slope) * k_star < 1e-6 * s_star
    assert st.cavity_size_estimate(FIG31) == pytest.approx(math.pi / k_star)


def test_critical_D_of_fig3_1_set():
    """D_c ~ 1.003 (sympy derivation: 1.0029940080); b1 = 0 is the binding condition of (3.8)."""
    D_c = st.critical_D(FIG31)
    assert D_c == pytest.approx(1.002994008, rel=1e-8)
    assert not st.is_unstable(FIG31.replace(D=D_c * (1 - 1e-6)))
    assert st.is_unstable(FIG31.replace(D=D_c * (1 + 1e-6)))
    c = st.coefficients(FIG31.replace(D=D_c))
    assert abs(c["b1"]) < 1e-9 and c["a1"] > 0


def test_spinodal_points_separate_stable_and_unstable():
    D = np.array([1.5, 2.0, 5.0])
    S = st.spinodal_S0(FIG31, D)
    for d, row in zip(D, S):
        for s in row[np.isfinite(row)]:
            below = st.is_unstable(FIG31.replace(D=float(d), S0=float(s) - 1e-7))
            above = st.is_unstable(FIG31.replace(D=float(d), S0=float(s) + 1e-7))
            assert below != above
    # §3.2.1: for each chi_gs there is a D below which no S0 is unstable, and it falls as chi_gs rises
    D_min = [st.minimum_critical_D(FIG31.replace(chi_gs=c))[0] for c in (2.0, 3.0, 4.0)]
    assert D_min[0] > D_min[1] > D_min[2]
    assert not st.unstable_map(FIG31, 0.99 * D_min[1], np.linspace(0.01, 0.95, 300)).any()


def test_calculate_keys_and_stable_state():
    out = st.calculate(FIG31)
    assert set(out) == {"k_star", "s_star", "k_a", "k_c", "delta_g", "unstable"}
    assert out["unstable"] is True and out["delta_g"] == pytest.approx(math.pi / out["k_star"])
    assert out["delta_g"] == pytest.approx(0.05268, abs=1e-5)          # sympy derivation: 0.0527
    stable = st.calculate(FIG31.replace(D=0.5))
    assert stable == {"k_star": None, "s_star": None, "k_a": None, "k_c": None, "delta_g": None,
                      "unstable": False}
    assert st.calculate(dict(FIG31.as_dict(), D=0.5)) == stable
    json.dumps(out)


# -- printed Appendix C against the exact coefficients ------------------------------------
def _elastic_fd(p):
    """d sigma'_0/d phi at phi0' by central differences of the law's sigma'_0 (2.42), (2.44)."""
    phi0p, h = p.phi0 - p.phi_star, 1e-6
    s = lambda f: physics.skeleton(p).stress_1d(physics.jacobian(f, p.phi0))
    return (s(phi0p + h) - s(phi0p - h)) / (2 * h)


@pytest.mark.parametrize("case", list(CASES))
def test_printed_appendix_c_differs_only_in_documented_terms(case):
    p = CASES[case]
    ex, pr = st.matrices(p), st.appendix_c_printed(p)
    H, Hp = ex["H"], pr["H"]
    phi_g0, phi0p = ex["phi_g0"], ex["phi0p"]
    np.testing.assert_allclose(Hp[:, 0], H[:, 0], rtol=1e-13)          # (C.3a), (C.3c) correct
    np.testing.assert_allclose(pr["N"], ex["N"], rtol=1e-13)           # (C.4) correct
    np.testing.assert_allclose(pr["U"], ex["U"], rtol=1e-13)           # (C.7) correct
    el_exact = _elastic_fd(p)
    el_printed = (2 + p.varsigma) * (1 / (1 - phi0p) + 1 / (1 - p.phi0)) / (2 * p.D)
    # (C.3b): only the elastic term is off
    assert H[0, 1] - Hp[0, 1] == pytest.approx(el_exact - el_printed, abs=1e-8)
    # (C.3d): elastic term, and -phi_g0 chi_gsl should be phi_g0 (4 phi0' - 2 phi_g0 - 3) chi_gsl
    chi_fix = p.chi_gsl * phi_g0 * (4 * phi0p - 2 * phi_g0 - 2)
    assert H[1, 1] - Hp[1, 1] == pytest.approx(el_exact - el_printed + chi_fix, abs=1e-8)
    # (C.5)-(C.6) are right: with the exact H they give the trace/determinant coefficients
    exact = st.coefficients(p)
    for name, v in st.appendix_c_coefficients(H, ex["N"], ex["U"]).items():
        assert v == pytest.approx(float(exact[name]), rel=1e-12, abs=1e-300)
    assert pr["a2"] == pytest.approx(float(exact["a2"]), rel=1e-12)
    assert pr["b3"] == pytest.approx(float(exact["b3"]), rel=1e-12)


def test_printed_elastic_term_is_exact_only_without_precompression():
    p = FIG31.replace(phi_star=0.0)
    assert st.appendix_c_printed(p)["H"][0, 1] == pytest.approx(st.matrices(p)["H"][0, 1], rel=1e-13)
    # Fig 3.1 (sympy derivation): elastic term x D = 4.056957 exact, 4.119231 printed;
    # printed a1 = -0.81129, b1 = -4.4067 against exact -1.0372, -4.4758
    assert _elastic_fd(FIG31) * FIG31.D == pytest.approx(4.056957, abs=1e-6)
    pr = st.appendix_c_printed(FIG31)
    assert (pr["a1"], pr["b1"]) == (pytest.approx(-0.81129, abs=1e-5), pytest.approx(-4.4067, abs=1e-4))


def test_N_is_positive_definite_in_the_stabilising_sign():
    """-N (the k^2 coefficient of the linearised potentials) is the Hessian of the gradient
    energy for equal Gamma_i; with U's positive determinant b3 > 0 and a2 > 0."""
    c = st.coefficients(FIG31)
    assert c["a2"] > 0 and c["b3"] > 0
    assert np.all(np.linalg.eigvals(-st.matrices(FIG31)["N"]).real > 0)


# -- invalid input ----------------------------------------------------------------------
@pytest.mark.parametrize("call, name", [
    (lambda: st.calculate(FIG31.replace(S0=0.97)), "S0"),           # phi_g0 > phi0'
    (lambda: st.dispersion(-1.0, FIG31), "k"),
    (lambda: st.dispersion([1.0, float("nan")], FIG31), "k"),
    (lambda: st.dispersion("abc", FIG31), "k"),
    (lambda: st.spinodal_S0(FIG31, [0.0, 1.0]), "D_values"),
    (lambda: st.unstable_map(FIG31, 1.0, [0.5, 1.2]), "S0"),
    (lambda: st.critical_D(FIG31, D_range=(1.0, 0.5)), "D_range"),
    (lambda: st.calculate("fig3_1"), "mapping"),
    (lambda: st.calculate({"D": -1.0}), "D"),
    (lambda: st.most_unstable(FIG31.replace(Gamma=0.0)), "Gamma"),   # growth unbounded in k
    (lambda: st.numerical_operator(10.0, FIG31, cells=2), "cells"),
])
def test_invalid_input_raises_parameter_error(call, name):
    with pytest.raises(ParameterError, match=name):
        call()


# -- figure regression ------------------------------------------------------------------
# The figure numbers are bisections (60 halvings, to round-off) and bounded Brent searches
# (xatol 1e-10 k_c for k*, 1e-9 for the S0 of the minimal critical D); the minimum's
# location is only determined to ~sqrt(round-off) ~ 1e-8 where the curve is flat, so we
# compare to 1e-6 relative, far below the differences the figures show (the spinodals of
# neighbouring chi_gs differ by ~0.05 in S0 and ~30 % in D_min).
@pytest.mark.parametrize("fig_id", ["fig3_3", "fig3_4_lsa"])
def test_quick_figure_matches_reference(fig_id, tmp_path):
    meta = quick_figure_against_reference(fig_id, tmp_path, rel=1e-6)
    assert meta["notes"] and meta["parameters"]["chi_gsl"] == 0.0


def test_fig3_4_curve_follows_the_thesis_trend():
    """§3.2.2: Delta_g decreases as D increases; stable (no k*) below D_c."""
    D_c = st.critical_D(FIG31)
    curve = st.lsa_cavity_size_curve(FIG31, [0.5, 0.9 * D_c, 1.2 * D_c, 2.0, 3.0, 5.0])
    assert np.all(np.isnan(curve["delta_g"][:2]))
    assert np.all(np.diff(curve["delta_g"][2:]) < 0)

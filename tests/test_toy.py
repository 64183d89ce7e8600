"""Toy models of cavity collapse (thesis §4.3.1, §5.3, Appendix F)."""

import numpy as np
import pytest

from figure_regression import quick_figure_against_reference

from cavities.analysis import toy
from cavities.parameters import ParameterError

#: Fig 4.9's dashed line as this project reads the caption (M = 3, phi0 = 0.5, Delta_g^0 = 0.2 as
#: printed; p_c^e = 0.55 where the caption's 1.5 cannot lie in both panels: the note of
#: cavities/figures/chapter4.py's Fig 4.9 data), a documented value that
#: test_settings_defaults_are_fig4_9 guards the calculator's defaults against
FIG4_9 = dict(M=3.0, p_ce=0.55, delta_g0=0.2, phi0=0.5)
CASES = [FIG4_9, dict(M=2.0, p_ce=1.5, delta_g0=0.2, phi0=0.5),
         dict(M=20.0, p_ce=0.3, delta_g0=0.1, phi0=0.37)]


def _balance(s, delta, sol):
    """Independent residuals of (4.13a), (4.13b), delta + A + B + Delta_g = 1 and (4.14)."""
    gas = sol["Delta_g"] + sol["B"] * sol["phi_i"] - s.delta_g0 / (1 + s.C * sol["p_c"] / s.p_ce)
    solid = ((1 - sol["phi_u"]) * sol["A"] + (1 - sol["phi_i"]) * sol["B"]
             - (1 - s.phi0) * (1 - s.delta_g0))
    geometry = delta + sol["A"] + sol["B"] + sol["Delta_g"] - 1
    sig_u = s.M * (sol["phi_u"] - s.phi0) / (1 - s.phi0)
    sig_i = s.M * (sol["phi_i"] - s.phi0) / (1 - s.phi0)
    return gas, solid, geometry, sig_u, sig_i


@pytest.mark.parametrize("case", CASES)
def test_thresholds_satisfy_4_18_and_4_19(case):
    """delta_1: p_c of (4.16) reaches p_c^e; delta_2: Delta_g = 0 in (4.13) at sigma_bar = p_c^e."""
    s = toy.settings_from(case)
    d1, d2 = toy.simple_thresholds(**case)
    assert s.M * d1 / (1 - s.delta_g0 - d1) == pytest.approx(s.p_ce, rel=1e-12)
    # at delta_2: B = Delta_g0/phi0, phi_u from sigma^u = -p_c^e, A from (4.13b), sum = 1
    B = s.delta_g0 / s.phi0
    phi_u = s.phi0 - (1 - s.phi0) * s.p_ce / s.M
    A = ((1 - s.phi0) * (1 - s.delta_g0) - (1 - s.phi0) * B) / (1 - phi_u)
    assert d2 == pytest.approx(1 - A - B, rel=1e-12)
    assert toy.calculate(case) == pytest.approx({"delta_1": d1, "delta_2": d2, "sigma_plat": s.p_ce})


@pytest.mark.parametrize("case", CASES)
def test_simple_model_conserves_gas_and_solid(case):
    s = toy.settings_from(case)
    delta = np.linspace(0, 0.6, 601)
    sol = toy.simple_response(delta, **case)
    ok = sol["branch"] >= 0
    assert set(np.unique(sol["branch"][ok])) == {0, 1, 2}
    gas, solid, geometry, sig_u, sig_i = _balance(s, delta, sol)
    for r in (gas, solid, geometry):
        assert np.max(np.abs(r[ok])) < 1e-12
    # force balance (4.14): sigma^i - sigma^u = p_c, sigma_bar = -sigma^u
    np.testing.assert_allclose((sig_i - sig_u)[sol["branch"] >= 1], s.p_ce, atol=1e-12)
    np.testing.assert_allclose(sol["sigma_bar"][ok], -sig_u[ok], atol=1e-12)
    # pre-invasion stress (4.16)
    pre = sol["branch"] == 0
    np.testing.assert_allclose(sol["sigma_bar"][pre],
                               s.M * delta[pre] / (1 - s.delta_g0 - delta[pre]), rtol=1e-12)
    # the post-collapse branch ends where all liquid has been expelled: A -> 0 at
    # delta_max = 1 - Delta_g0 - (1 - phi0)(1 - Delta_g0) = phi0 (1 - Delta_g0)
    # (gas and solid are incompressible)
    d_max = s.phi0 * (1 - s.delta_g0)
    assert delta[ok].max() == pytest.approx(d_max, abs=1.1e-3)


@pytest.mark.parametrize("case", CASES)
def test_stress_continuous_at_delta1_and_delta2(case):
    d1, d2 = toy.simple_thresholds(**case)
    for d in (d1, d2):
        eps = 1e-7
        sig = toy.simple_response([d - eps, d + eps], **case)["sigma_bar"]
        assert abs(sig[1] - sig[0]) < 1e-5 * max(1.0, case["M"])
        assert sig == pytest.approx(case["p_ce"], abs=1e-5 * case["M"])


def test_printed_4_20_is_discontinuous_at_delta2():
    """Erratum: (4.20) as printed jumps at delta_2 (the re-derived branch does not)."""
    d1, d2 = toy.simple_thresholds(**FIG4_9)
    printed = toy.post_collapse_printed(d2 + 1e-9, **FIG4_9)
    assert abs(printed - FIG4_9["p_ce"]) > 0.5


def test_post_collapse_slope_matches_finite_difference_of_conservation():
    """d sigma_bar/d delta at delta_2+ from linearising (4.13)-(4.15) by hand."""
    s = toy.settings_from(FIG4_9)
    d1, d2 = toy.simple_thresholds(**FIG4_9)
    h = 1e-6
    sig = toy.simple_response([d2 + h, d2 + 2 * h], **FIG4_9)["sigma_bar"]
    slope = (sig[1] - sig[0]) / h
    # linearise f(i, delta) = (i + q)(1 - delta) - q Delta_g0/(1 - k i) - A0 about i = 1
    q, k = s.p_ce / s.M, 1 - s.phi0
    di_ddelta = (1 + q) / ((1 - d2) - q * s.delta_g0 * k / s.phi0**2)
    assert slope == pytest.approx(s.M * di_ddelta, rel=1e-4)


@pytest.mark.parametrize("kw", [dict(C=0.4), dict(tau=1.0), dict(J=1.0),
                                dict(C=0.005, tau=1.0, J=1.0, phi0=0.37),
                                dict(C=0.3, tau=1.6, p_ce=0.5)])
def test_extended_model_conserves_and_balances(kw):
    s = toy.settings_from(kw)
    delta = np.linspace(0, 0.5, 251)
    sol = toy.extended_response(delta, s)
    ok = sol["branch"] >= 0
    gas, solid, geometry, sig_u, _ = _balance(s, delta, sol)
    for r in (gas, solid, geometry):
        assert np.max(np.abs(r[ok])) < 1e-10
    pre_inv = ok & (sol["branch"] <= 1)
    # (F.5): mean stress; the piston stress p_c exp(J A) (F.15 at x = 0)
    F = np.where(s.J * sol["A"] > 0, np.expm1(s.J * sol["A"]) / (s.J * sol["A"] + 1e-300), 1.0)
    np.testing.assert_allclose(sig_u[pre_inv], -sol["p_c"][pre_inv] * F[pre_inv], atol=1e-10)
    np.testing.assert_allclose(sol["sigma_bar"][pre_inv],
                               sol["p_c"][pre_inv] * np.exp(s.J * sol["A"][pre_inv]), rtol=1e-12)
    # before invasion p_c < p_c^e (F.7); on the plateau p_c = p_c^e
    pre = sol["branch"] == 0
    assert np.all(sol["p_c"][pre] <= sol["p_ce"][pre] * (1 + 1e-9))
    np.testing.assert_allclose(sol["p_c"][sol["branch"] == 1], sol["p_ce"][sol["branch"] == 1])


@pytest.mark.parametrize("name", ["C", "tau", "J"])
def test_extended_limits_return_simple_model(name):
    """Each of C, tau, J -> 0 recovers §4.3.1, with an O(parameter) difference."""
    delta = np.linspace(0, 0.25, 501)  # up to collapse for all cases
    ref = toy.simple_response(delta, **FIG4_9)
    errors = []
    for eps in (1e-3, 1e-4):
        sol = toy.extended_response(delta, toy.settings_from(dict(FIG4_9, **{name: eps})))
        errors.append(max(np.max(np.abs(sol[k] - ref[k])) for k in ("sigma_bar", "Delta_g", "A", "B")))
        th = toy.extended_thresholds(toy.settings_from(dict(FIG4_9, **{name: eps})))
        np.testing.assert_allclose(th, toy.simple_thresholds(**FIG4_9) + (FIG4_9["p_ce"],),
                                   atol=20 * eps)
    assert errors[1] < 2e-3
    assert errors[0] / errors[1] == pytest.approx(10, rel=0.2)   # first order in the parameter
    exact = toy.extended_response(delta, toy.settings_from(dict(FIG4_9, **{name: 0.0})))
    for k in ("sigma_bar", "Delta_g", "A", "B", "phi_u", "phi_i"):
        np.testing.assert_allclose(exact[k], ref[k], atol=1e-12)


def test_clogging_exactly_when_5_3_has_no_real_root():
    """omega_c > 1 <=> (5.3) has complex roots <=> the extended model never invades."""
    delta = np.linspace(0, 0.75, 301)
    for tau in np.linspace(0.05, 3.0, 60):
        s = toy.settings_from(dict(M=3.0, p_ce=0.5, tau=tau, C=0.05, J=0.5))
        roots = np.roots([1.0, -s.M / tau, s.M * s.p_ce / tau])
        complex_roots = bool(np.any(np.abs(roots.imag) > 1e-12))
        clogged = s.omega_c > 1
        assert clogged == complex_roots
        result = toy.calculate(s.as_dict())
        assert result.get("clogged", False) == clogged
        assert result["omega_c"] == pytest.approx(4 * 0.5 * tau / 3.0)
        sol = toy.extended_response(delta, s)
        if clogged:
            assert set(result) == {"clogged", "omega_c"}
            assert np.all(sol["branch"][np.isfinite(sol["p_c"])] == toy.PRE_INVASION)
            assert np.all(sol["Delta_g"] < s.delta_g0 + 1e-15)
        else:
            assert set(result) == {"delta_1", "delta_2", "sigma_plat", "omega_c"}
            assert result["sigma_plat"] == pytest.approx(min(roots.real), rel=1e-10)
            assert np.any(sol["branch"] == toy.INVASION)


def test_normalised_entry_pressure_limits():
    assert toy.normalised_entry_pressure(0.0) == pytest.approx(1.0)
    assert toy.normalised_entry_pressure(1.0) == pytest.approx(2.0)
    w = 1e-6
    assert toy.normalised_entry_pressure(w) == pytest.approx(1 + w / 4, rel=1e-9)
    with pytest.raises(ParameterError, match="omega_c"):
        toy.normalised_entry_pressure(1.37)


def test_chi_gs_mapping_inverts_4_11():
    """(4.21) is (4.11) solved for chi_gs with sigma_plat = p_c^e/E_mix (4.17)."""
    gamma, r_p, E = 0.072, 2e-4, 500.0
    chi = toy.chi_gs_from_physical(gamma, r_p, E)
    assert toy.plateau_stress_fit(chi) == pytest.approx(2 * gamma / (E * r_p), rel=0.02)


def test_experimental_groups():
    g = toy.experimental_groups(0.48e-3)
    assert g["p_ce0"] == pytest.approx(600.0)              # 4 gamma/r_b
    assert g["C"] == pytest.approx(0.0059, abs=1e-4)       # text: C ~ 0.005
    assert g["omega_c"] == pytest.approx(4 * 600 / 7.7e3)  # 0.31, text quotes 0.96
    assert g["J"] == pytest.approx(0.96)                   # text: J ~ 1 ((F.11) corrected)


def test_friction_number_is_the_slab_force_balance_of_F10():
    """(F.10) integrated over the tube's cross-section: on a slab dx the axial force on the area,
    int 2 pi rho drho dsigma/dx, balances the wall shear on the perimeter, 2 pi r_t C_F K_J sigma
    ((F.12), (F.13)), so dsigma/dx = -(area/perimeter)^-1 C_F K_J sigma = -(2 C_F K_J/r_t) sigma.
    The printed (F.11) lacks the 1/2 of the area integral (rate C_F K_J/r_t, J = 0.48)."""
    from scipy.integrate import quad
    C_F, K_J, r_t, L = 0.01, 1.0, 2.5e-3, 0.12
    area = quad(lambda rho: 2 * np.pi * rho, 0, r_t)[0]
    rate = 2 * np.pi * r_t * C_F * K_J / area
    assert toy.experimental_groups(0.48e-3, C_F=C_F, K_J=K_J, r_t=r_t, L=L)["J"] == pytest.approx(rate * L)


@pytest.mark.parametrize("settings,name", [
    (dict(delta_g0=1.2), "delta_g0"), (dict(delta_g0=0.0), "delta_g0"),
    (dict(delta_g0=0.4), "delta_g0"),           # >= phi0/(1 + phi0): gas fills all pores
    (dict(M=-1.0), "M"), (dict(M=0.0), "M"), (dict(p_ce=-0.1), "p_ce"),
    (dict(phi0=1.0), "phi0"), (dict(C=-0.1), "C"), (dict(tau=-1.0), "tau"),
    (dict(J=float("nan")), "J"), (dict(M="3"), "M"), (dict(bogus=1.0), "bogus"),
    (dict(M=1.0, p_ce=1.5), "p_ce"),            # no stable invasion plateau
])
def test_invalid_settings_raise_naming_parameter(settings, name):
    with pytest.raises(ParameterError, match=name):
        toy.calculate(settings)


def test_settings_defaults_are_fig4_9():
    assert {k: v[0] for k, v in toy.SETTINGS.items()} == dict(FIG4_9, C=0.0, tau=0.0, J=0.0)
    assert set(toy.calculate({})) == {"delta_1", "delta_2", "sigma_plat"}


# -- figure regression ------------------------------------------------------------------
# The figure data are closed forms or brentq roots with xtol ~ 1e-14 on fixed grids that
# contain the sampled points, so the numbers are reproducible to ~1e-12; 1e-9 leaves
# room for libm/BLAS differences while being far below any visible change.
@pytest.mark.parametrize("fig_id", ["fig4_9", "fig5_6", "fig5_7", "fig5_8", "fig5_9"])
def test_quick_figure_matches_reference(fig_id, tmp_path):
    meta = quick_figure_against_reference(fig_id, tmp_path, rel=1e-9)
    assert meta["notes"]
"""The three-state coexistence of the stress plateau (cavities.analysis.coexistence).

Checks the construction itself (exact gradient, a supporting tangent plane touching f at three
states, independence of the continuation path); its agreement with the simulations is tested on
the published Chapter 4 runs in tests/test_collapse_figures.py."""
import numpy as np
import pytest

from cavities.analysis import coexistence as co
from cavities.parameters import preset

P, _ = preset("fig4_2")


def test_gradient_is_the_derivative_of_the_free_energy():
    """In compression (phi_s > 1 - phi0), tension with damage (phi_s < 1 - phi0) and in a cavity."""
    g = np.array([0.03, 0.44, 0.98, 0.2])
    s = np.array([0.57, 0.53, 0.0104, 0.45])
    fg, fs = co.free_energy_gradient(g, s, P)
    hg, hs = 1e-7, 1e-6 * s
    np.testing.assert_allclose(fg, (co.free_energy(g + hg, s, P) - co.free_energy(g - hg, s, P)) / (2 * hg), atol=1e-8)
    np.testing.assert_allclose(fs, (co.free_energy(g, s + hs, P) - co.free_energy(g, s - hs, P)) / (2 * hs), atol=1e-8)


@pytest.mark.parametrize("chi_gl", [3.0, 5.0])
def test_the_tangent_plane_supports_the_free_energy_and_touches_it_three_times(chi_gl):
    """f - (A phi_g + B phi_s + omega) >= 0 over the whole admissible triangle (a 1200^2 grid):
    the three states are the lower convex hull, a stable coexistence, not a saddle."""
    p = P.replace(chi_gl=chi_gl)
    c = co.plateau_coexistence(p)
    assert c.residual < 1e-10
    s, S = np.meshgrid(np.linspace(1e-4, 1 - 1e-4, 1200), np.linspace(1e-5, 1 - 1e-5, 1200))
    g = (1 - s) * S
    gap = co.free_energy(g, s, p) - c.A * g - c.B * s - c.omega
    assert gap.min() > -1e-9
    for st in (c.uninvaded, c.invaded, c.cavity):
        assert abs(co.free_energy(st.phi_g, st.phi_s, p) - c.A * st.phi_g - c.B * st.phi_s - c.omega) < 1e-10
    # the three states are what the plateau looks like: a compressed liquid-filled packing, a
    # gas-rich packing and an almost solid-free cavity
    u, i, k = c.uninvaded, c.invaded, c.cavity
    assert u.S_g < 0.2 and i.S_g > 0.85 and k.phi_s < 0.02 and u.phi_s > 0.5 and u.stress > 0


def test_continuation_and_a_direct_guess_give_the_same_states():
    p = P.replace(chi_gl=3.0, chi_gs=2.0)
    c = co.plateau_coexistence(p)
    direct = co.plateau_coexistence(p, guess=co.ANCHOR["guess"])
    assert direct.sigma_plat == pytest.approx(c.sigma_plat, abs=1e-10)
    assert direct.S_g_bar == pytest.approx(c.S_g_bar, abs=1e-10)
    curve = co.coexistence_curve(P.replace(chi_gl=3.0), "chi_gs", [1.5, 1.75, 2.0])
    assert curve[-1].sigma_plat == pytest.approx(c.sigma_plat, abs=1e-10)


def test_plateau_stress_is_nearly_independent_of_D_and_rises_with_chi_gs():
    """The thesis's §4.1.2 findings, from the free energy alone: over D = 0.2 ... 0.8 the
    plateau stress changes by < 2 % (0.0082; the simulations of Fig 4.3: 0.0081); it rises with chi_gs
    like (4.11), 0.3 chi_gs^1.44, within 5 % over chi_gs = 1 ... 2."""
    over_D = [co.plateau_coexistence(P.replace(D=D)).sigma_plat for D in (0.2, 0.35, 0.5, 0.65, 0.8)]
    assert np.ptp(over_D) < 0.02 * np.mean(over_D)
    curve = co.coexistence_curve(P, "chi_gs", [1.0, 1.25, 1.5, 1.75, 2.0])
    chi = np.array([1.0, 1.25, 1.5, 1.75, 2.0])
    np.testing.assert_allclose([c.sigma_plat for c in curve], 0.3 * chi**1.44, rtol=0.05)


def test_no_coexistence_without_a_cavity_is_an_error():
    """Below chi_gs ~ 0.65 (D = 0.5) no three states coexist: gas does not separate."""
    with pytest.raises(RuntimeError, match="no three-state coexistence"):
        co.plateau_coexistence(P.replace(chi_gs=0.3))


def test_the_invaded_and_uninvaded_pore_states_merge_at_a_critical_point():
    """At chi_gsl = 1 (D = 0.5) the saturation gap between the invaded and uninvaded pore states
    closes as chi_gs rises to 3 (measured 0.335 at 2.8, 0.240 at 2.9, 0.096 at 2.98), with gap^2
    linear in chi_gs as at a critical point (extrapolated zero: chi_gs = 2.995), and at chi_gs = 3
    no three states coexist.  The Fig 4.7 run there has no plateau: the gas spreads into the
    pores as the piston advances, as with chi_gsl = 0 (§4.1.3)."""
    gaps = []
    for chi_gs in (2.8, 2.9, 2.98):
        c = co.plateau_coexistence(P.replace(chi_gs=chi_gs, chi_gsl=1.0), steps=80)
        gaps.append(c.invaded.S_g - c.uninvaded.S_g)
    assert gaps[0] > gaps[1] > gaps[2] > 0 and gaps[2] < 0.12
    chi_c = 2.9 + 0.08 * gaps[1] ** 2 / (gaps[1] ** 2 - gaps[2] ** 2)
    assert 2.98 < chi_c < 3.0
    with pytest.raises(RuntimeError, match="no three-state coexistence"):
        co.plateau_coexistence(P.replace(chi_gs=3.0, chi_gsl=1.0), steps=80)

"""The free-energy pieces against finite differences and their defining identities."""
import numpy as np
import pytest

from cavities import physics
from cavities.parameters import Parameters

P = Parameters(chi_gs=1.3, chi_gl=2.7, chi_gsl=1.9, D=0.7, varsigma=0.3, phi0=0.45)
H = 1e-6


def _nominal_energy(ng, nl, p):
    """J psi_mix as a function of the nominal gas and liquid fractions (J = phi_s0 + ng + nl)."""
    J = (1 - p.phi0) + ng + nl
    return J * physics.mixing_energy(ng / J, (ng + nl) / J, p)


@pytest.mark.parametrize("phi_g, phi", [(0.2, 0.55), (0.05, 0.3), (0.6, 0.9), (0.45, 0.5)])
def test_interaction_potentials_are_nominal_derivatives_of_mixing_energy(phi_g, phi):
    """(2.40) = d(J psi_mix)/d(nominal fraction), (A.15)-(A.17); checks the chi_gsl typo fix."""
    J = (1 - P.phi0) / (1 - phi)
    ng, nl = phi_g * J, (phi - phi_g) * J
    dg = (_nominal_energy(ng + H, nl, P) - _nominal_energy(ng - H, nl, P)) / (2 * H)
    dl = (_nominal_energy(ng, nl + H, P) - _nominal_energy(ng, nl - H, P)) / (2 * H)
    Pi_g, Pi_l = physics.interaction_potentials(phi_g, phi, P)
    assert Pi_g == pytest.approx(dg, abs=1e-8)
    assert Pi_l == pytest.approx(dl, abs=1e-8)


@pytest.mark.parametrize("phi_g, phi", [(0.2, 0.55), (0.05, 0.3), (0.6, 0.9)])
def test_potential_derivatives_match_finite_differences(phi_g, phi):
    (gg, gf), (lg, lf) = physics.interaction_potential_derivatives(phi_g, phi, P)
    for i, (a, b) in enumerate([(gg, gf), (lg, lf)]):
        F = lambda x, y: physics.interaction_potentials(x, y, P)[i]
        assert a == pytest.approx((F(phi_g + H, phi) - F(phi_g - H, phi)) / (2 * H), rel=1e-7)
        assert b == pytest.approx((F(phi_g, phi + H) - F(phi_g, phi - H)) / (2 * H), rel=1e-7)


def test_stress_is_derivative_of_strain_energy_and_degrades_only_in_tension():
    J = np.array([0.7, 0.95, 1.0, 1.3, 2.5])
    dW = (physics.skeleton(P).energy_1d(J + H) - physics.skeleton(P).energy_1d(J - H)) / (2 * H)
    np.testing.assert_allclose(physics.skeleton(P).stress_1d(J), dW, atol=1e-8)
    assert physics.skeleton(P).stress_1d(1.0) == 0.0
    phi = physics.porosity_from_jacobian(J, P.phi0)
    d = np.full_like(J, 0.9)
    s = physics.effective_stress(phi, d, P)
    s0 = physics.skeleton(P).stress_1d(J)
    np.testing.assert_allclose(s[J <= 1], s0[J <= 1])
    np.testing.assert_allclose(s[J > 1], physics.degradation(0.9, P.Theta) * s0[J > 1])
    ds_dphi, ds_dd = physics.effective_stress_derivatives(phi, d, P)
    fd_phi = (physics.effective_stress(phi + H, d, P) - physics.effective_stress(phi - H, d, P)) / (2 * H)
    fd_d = (physics.effective_stress(phi, d + H, P) - physics.effective_stress(phi, d - H, P)) / (2 * H)
    np.testing.assert_allclose(ds_dphi[J != 1], fd_phi[J != 1], rtol=1e-6)
    np.testing.assert_allclose(ds_dd, fd_d, atol=1e-8)


def test_degradation_limits():
    assert physics.degradation(0.0, 1e-4) == 1.0
    assert physics.degradation(1.0, 1e-4) == pytest.approx(1e-4)


def test_local_damage_solves_damage_equation_without_gradient():
    """(2.38) with L_d = 0: 4(1-Theta)(1-d)W+ = kappa_c d."""
    phi = np.array([0.3, 0.55, 0.8])
    d = physics.damage_local(phi, P)
    W, _ = physics.tensile_energy_of_porosity(phi, P)
    np.testing.assert_allclose(4 * (1 - P.Theta) * (1 - d) * W, P.kappa_c * d, atol=1e-15)
    assert d[0] == 0.0  # compression: no damage


@pytest.mark.parametrize("chi", [2.2, 3.0, 3.5, 4.0, 10.0])   # 3, 4, 10 failed with a fixed Newton guess
def test_gas_liquid_binodal_is_a_common_tangent(chi):
    p = Parameters(chi_gl=chi)
    a, b = physics.gas_liquid_binodal(p)
    assert (a, b) == physics.rigid_binodal(chi) and 0 < a < 0.5 * (1 - (1 - 2 / chi) ** 0.5)
    f = lambda x: physics.mixing_energy(x, 1.0, p)
    h = lambda x: 1e-4 * min(x, 1 - x)   # a is 4.5e-5 at chi = 10
    df = lambda x: (f(x + h(x)) - f(x - h(x))) / (2 * h(x))
    assert df(a) == pytest.approx(df(b), abs=1e-6)
    assert f(b) - f(a) == pytest.approx(df(a) * (b - a), abs=1e-8)
    assert a == pytest.approx(1 - b, abs=1e-12)  # symmetric regular solution
    # Pi_g is equal in both phases: they coexist under (2.47)
    Pa, _ = physics.gas_liquid_potential(a, p)
    Pb, _ = physics.gas_liquid_potential(b, p)
    assert Pa == pytest.approx(Pb, abs=1e-9)



def test_two_phase_capillary_term_is_psi_plus_korteweg():
    """(2.49)'s -Gamma_2[(1-phi) phi'' + phi'^2/2] is Psi_l + K_xx of (2.39b), (2.45) with no gas."""
    p = Parameters(Gamma1=0.0, Gamma2=1e-3, Gamma3=0.0)
    x = np.linspace(0, 1, 50, endpoint=False)
    phi = 0.5 + 0.3 * np.sin(2 * np.pi * x)
    d1 = 0.3 * 2 * np.pi * np.cos(2 * np.pi * x)
    d2 = -0.3 * (2 * np.pi) ** 2 * np.sin(2 * np.pi * x)
    zero = np.zeros_like(x)
    _, psi_l = physics.capillary_potential_gradients(zero, d2, p)
    exact = psi_l + physics.korteweg_xx(zero, zero, zero, phi, d1, d2, p)
    np.testing.assert_allclose(exact, -p.Gamma2 * ((1 - phi) * d2 + 0.5 * d1**2), atol=1e-15)


def test_thesis_potentials_are_the_gradient_flow_potentials():
    """grad mu_g = (1 - phi_g) grad mu_x + (1 - phi) grad mu_p and grad mu_l = -phi_g grad mu_x
    + (1 - phi) grad mu_p, for (2.39)-(2.45) (Pi, Korteweg K_xx and the Gamma terms) and mu_x, mu_p
    the derivatives of the energy (2.20) + (2.25) (mixing_energy_derivatives, interface_matrix):
    the identity behind ThreePhaseModel (an independent sympy check agrees; with the elastic
    terms it holds where d solves the local damage equation)."""
    p = Parameters(chi_gs=3.0, chi_gl=3.5, chi_gsl=1.7, Gamma1=2e-3, Gamma2=1e-3, Gamma3=5e-4)
    x = np.linspace(0, 1, 512, endpoint=False)
    k = 2 * np.pi
    a, a1, a2, a3 = (0.25 + 0.12 * np.sin(2 * k * x), 0.12 * 2 * k * np.cos(2 * k * x),
                     -0.12 * (2 * k) ** 2 * np.sin(2 * k * x), -0.12 * (2 * k) ** 3 * np.cos(2 * k * x))
    b, b1, b2, b3 = (0.55 + 0.1 * np.sin(k * x + 1), 0.1 * k * np.cos(k * x + 1),
                     -0.1 * k**2 * np.sin(k * x + 1), -0.1 * k**3 * np.cos(k * x + 1))
    l, l1, l2, l3 = b - a, b1 - a1, b2 - a2, b3 - a3
    K = physics.interface_matrix(p)
    e = physics.mixing_energy_derivatives(a, b, p)
    # d/dx of mu_x = e_a - K_gg a'' - K_gp b'' and of mu_p = e_b - K_gp a'' - K_pp b''
    dmx = e["phi_g", "phi_g"] * a1 + e["phi_g", "phi"] * b1 - K["phi_g", "phi_g"] * a3 - K["phi_g", "phi"] * b3
    dmp = e["phi_g", "phi"] * a1 + e["phi", "phi"] * b1 - K["phi_g", "phi"] * a3 - K["phi", "phi"] * b3
    # d/dx of the thesis's mu_g, mu_l: Pi by its derivatives, K_xx (2.45) and Psi's Laplacians by hand
    (gg, gf), (lg, lf) = physics.interaction_potential_derivatives(a, b, p)
    G1, G2, G3 = p.Gamma1, p.Gamma2, p.Gamma3
    dK = G1 * a * a3 + G2 * l * l3 + 0.5 * G3 * (a * l3 + l * a3)
    dmg = gg * a1 + gf * b1 + dK - G1 * a3 - 0.5 * G3 * l3
    dml = lg * a1 + lf * b1 + dK - G2 * l3 - 0.5 * G3 * a3
    scale = np.abs(dmg).max()
    np.testing.assert_allclose(dmg, (1 - a) * dmx + (1 - b) * dmp, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(dml, -a * dmx + (1 - b) * dmp, rtol=0, atol=1e-12 * scale)


def test_energy_derivatives_and_mobility_match_finite_differences():
    p = Parameters(chi_gsl=1.3, varsigma=0.3, Theta=0.01)
    rng = np.random.default_rng(1)
    b = rng.uniform(0.3, 0.9, 500)
    a = b * rng.uniform(0.05, 0.95, 500)
    d = rng.uniform(0, 1, 500)
    keep = np.abs(physics.jacobian(b, p.phi0) - 1) > 1e-3  # away from the tension switch
    a, b, d = a[keep], b[keep], d[keep]
    h = 1e-6

    def cd(f, k):
        up = [v + h * (i == k) for i, v in enumerate((a, b, d))]
        down = [v - h * (i == k) for i, v in enumerate((a, b, d))]
        return (f(*up) - f(*down)) / (2 * h)

    D = lambda *u: physics.bulk_energy_derivatives(*u, p)
    E = lambda *u: physics.bulk_energy(*u, p)
    ref = D(a, b, d)
    checks = {"phi_g": cd(E, 0), "phi": cd(E, 1), ("phi_g", "phi_g"): cd(lambda *u: D(*u)["phi_g"], 0),
              ("phi_g", "phi"): cd(lambda *u: D(*u)["phi_g"], 1), ("phi", "phi"): cd(lambda *u: D(*u)["phi"], 1),
              ("phi", "d"): cd(lambda *u: D(*u)["phi"], 2)}
    for k, v in checks.items():
        np.testing.assert_allclose(v, ref[k], rtol=1e-6, atol=1e-6, err_msg=str(k))
    assert np.allclose(cd(lambda *u: D(*u)["phi_g"], 2), 0.0)
    M = physics.three_phase_mobility(a, b, 50.0)
    for k, (m, ma, mb) in M.items():
        f = lambda a_, b_, d_: physics.three_phase_mobility(a_, b_, 50.0)[k][0]
        np.testing.assert_allclose(cd(f, 0), ma, rtol=1e-6, atol=1e-8, err_msg=k)
        np.testing.assert_allclose(cd(f, 1), mb, rtol=1e-6, atol=1e-8, err_msg=k)
    # M = P^T diag(Mr phi_g, phi_l) P: symmetric positive semi-definite
    P = np.array([[1 - a, 1 - b], [-a, 1 - b]])
    full = np.einsum("kin,kn,kjn->ijn", P, np.array([50.0 * a, b - a]), P)
    for (i, j), key in {(0, 0): "11", (0, 1): "12", (1, 1): "22"}.items():
        np.testing.assert_allclose(full[i, j], M[key][0], atol=1e-13)
    # Pi_g, Pi_l of (2.40) are the nominal derivatives psi + (1-a) psi_a + (1-b) psi_b, psi - a psi_a + (1-b) psi_b
    m, dm = physics.mixing_energy(a, b, p), physics.mixing_energy_derivatives(a, b, p)
    Pg, Pl = physics.interaction_potentials(a, b, p)
    np.testing.assert_allclose(m + (1 - a) * dm["phi_g"] + (1 - b) * dm["phi"], Pg, atol=1e-12)
    np.testing.assert_allclose(m - a * dm["phi_g"] + (1 - b) * dm["phi"], Pl, atol=1e-12)

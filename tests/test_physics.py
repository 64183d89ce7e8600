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
    dW = (physics.strain_energy(J + H, P.D, P.varsigma) - physics.strain_energy(J - H, P.D, P.varsigma)) / (2 * H)
    np.testing.assert_allclose(physics.sigma0(J, P.D, P.varsigma), dW, atol=1e-8)
    assert physics.sigma0(1.0, P.D, P.varsigma) == 0.0
    phi = physics.porosity_from_jacobian(J, P.phi0)
    d = np.full_like(J, 0.9)
    s = physics.effective_stress(phi, d, P)
    s0 = physics.sigma0(J, P.D, P.varsigma)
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


def test_two_phase_capillary_term_is_psi_plus_korteweg_and_matches_the_fipy_operator():
    """(2.49)'s -Gamma_2[(1-phi) phi'' + phi'^2/2] is Psi_l + K_xx of (2.39b), (2.45) with no
    gas; the discrete operator of CapillaryPotential converges to it at second order."""
    import fipy as fp
    from cavities.terms import CapillaryPotential
    p = Parameters(Gamma1=0.0, Gamma2=1e-3, Gamma3=0.0)
    errors = []
    for n in (100, 200):
        mesh = fp.PeriodicGrid1D(nx=n, dx=1.0 / n)
        x = np.asarray(mesh.cellCenters[0])
        phi = 0.5 + 0.3 * np.sin(2 * np.pi * x)
        d1 = 0.3 * 2 * np.pi * np.cos(2 * np.pi * x)
        d2 = -0.3 * (2 * np.pi) ** 2 * np.sin(2 * np.pi * x)
        zero = np.zeros_like(x)
        _, psi_l = physics.capillary_potential_gradients(zero, d2, p)
        exact = psi_l + physics.korteweg_xx(zero, zero, zero, phi, d1, d2, p)
        np.testing.assert_allclose(exact, -p.Gamma2 * ((1 - phi) * d2 + 0.5 * d1**2), atol=1e-15)
        var = fp.CellVariable(mesh=mesh, value=phi)
        cap = CapillaryPotential(var, p.Gamma2)
        face, grad = np.asarray(var.arithmeticFaceValue), np.asarray(var.faceGrad)
        lap, div_phi_grad = cap.divergence(grad), cap.divergence(face * grad)
        np.testing.assert_allclose(lap, np.asarray(var.faceGrad.divergence), rtol=1e-12, atol=1e-9)
        # the discrete operator CapillaryPotential linearises (its docstring's T_h)
        T = (np.asarray(((1 - var).arithmeticFaceValue * var.faceGrad).divergence)
             + 1.5 * (div_phi_grad - phi * lap))
        errors.append(np.abs(-p.Gamma2 * T - exact).max())
    assert errors[1] < errors[0] / 3.5  # second order in dx

"""The skeleton's elastic law (physics.NeoHookean), checked on its own (no FiPy): the split
neo-Hookean energy (A.1)-(A.3) in plane strain, its stress and tangent against finite
differences, homogeneous deformations against closed forms, objectivity, and the reduction to
the uniaxial law (2.41)-(2.43), (A.13) that the 1D models use."""
import numpy as np
import pytest

from cavities import physics
from cavities.parameters import Parameters

LAW = physics.NeoHookean(D=0.5, varsigma=0.1)   # G = 2, Lambda = 0.2


def _rotation(a):
    return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


def _deformations(seed=0, n=40):
    """Random in-plane deformation gradients with det > 0 over the regimes of the split: both
    stretches above 1, both below, one on each side, and near-isotropic ones."""
    rng = np.random.default_rng(seed)
    F = []
    for k in range(n):
        l1, l2 = np.exp(rng.uniform(-0.6, 0.6, 2))
        if k % 5 == 0:
            l2 = l1 * (1 + 1e-10 * rng.standard_normal())  # nearly equal stretches
        F.append(_rotation(rng.uniform(0, np.pi)) @ np.diag([l1, l2]) @ _rotation(rng.uniform(0, np.pi)).T)
    return np.array(F)


def _full_energy(F):
    """(A.1) in plane strain from the singular values, without the split."""
    lam = np.linalg.svd(F, compute_uv=False)
    J = np.prod(lam, axis=-1)
    return 0.5 * LAW.G * np.sum(lam**2 - 1 - 2 * np.log(lam), axis=-1) + 0.5 * LAW.Lambda * np.log(J) ** 2


def test_the_split_parts_add_up_to_the_neo_hookean_energy():
    F = _deformations()
    W_plus, W_minus = LAW.energies(F)
    np.testing.assert_allclose(W_plus + W_minus, _full_energy(F), rtol=1e-12, atol=1e-14)
    assert np.all(W_plus >= 0) and np.all(W_minus >= 0)
    # pure tension (both stretches > 1, J > 1): all tensile; pure compression: all compressive
    up, down = np.diag([1.3, 1.1]), np.diag([0.8, 0.9])
    assert LAW.energies(up)[1] == 0.0 and LAW.energies(down)[0] == 0.0


def test_stress_and_tangent_are_the_derivatives_of_the_energy():
    """dW/dF against central differences of W, and d^2 W/dF dF against differences of dW/dF, in
    every regime (one stretch on each side of 1 included, and near-repeated stretches)."""
    for F in _deformations(seed=1):
        for part, (P, A, num_P, num_A) in enumerate(_derivatives_and_differences(LAW, F)):
            np.testing.assert_allclose(P, num_P, rtol=1e-6, atol=1e-8)
            np.testing.assert_allclose(A, num_A, rtol=1e-5, atol=1e-6)
            np.testing.assert_allclose(A, np.transpose(A, (2, 3, 0, 1)), atol=1e-12)  # symmetric


def _derivatives_and_differences(law, F, h=1e-6):
    """Per part (W^+, W^-): (dW/dF, d^2W/dF dF, their central differences from W and dW/dF)."""
    P, A = law.piola(F), law.tangent(F)
    out = []
    for part in (0, 1):
        num_P = np.zeros((2, 2))
        num_A = np.zeros((2, 2, 2, 2))
        for k in range(2):
            for L in range(2):
                E = np.zeros((2, 2))
                E[k, L] = h
                num_P[k, L] = (law.energies(F + E)[part] - law.energies(F - E)[part]) / (2 * h)
                num_A[:, :, k, L] = (law.piola(F + E)[part] - law.piola(F - E)[part]) / (2 * h)
        out.append((P[part], A[part], num_P, num_A))
    return out


def test_a_rigid_rotation_carries_no_stress_and_the_stress_is_objective():
    for a in (0.3, 1.2, 2.9):
        R = _rotation(a)
        np.testing.assert_allclose(LAW.cauchy(R, g=0.5), 0.0, atol=1e-14)
        assert max(LAW.energies(R)) < 1e-28
    for F in _deformations(seed=2, n=10):
        R = _rotation(0.7)
        np.testing.assert_allclose(LAW.energies(R @ F), LAW.energies(F), rtol=1e-12, atol=1e-14)
        for g in (1.0, 0.3):
            s, sR = LAW.cauchy(F, g), LAW.cauchy(R @ F, g)
            np.testing.assert_allclose(sR, R @ s @ R.T, rtol=1e-10, atol=1e-12)
            np.testing.assert_allclose(s, np.swapaxes(s, -1, -2), atol=1e-13)


def test_homogeneous_deformations_give_the_closed_form_neo_hookean_stress():
    """Undamaged (g = 1): sigma' = (G (B - I) + Lambda log J I)/J for uniaxial, biaxial and
    simple-shear deformations, B = F F^T (the neo-Hookean Cauchy stress of (A.1))."""
    for F in (np.diag([1.4, 1.0]), np.diag([0.7, 1.0]), np.diag([1.2, 0.8]), np.diag([1.1, 1.1]),
              np.array([[1.0, 0.35], [0.0, 1.0]]), np.array([[1.0, -0.6], [0.0, 1.0]])):
        J = np.linalg.det(F)
        expected = (LAW.G * (F @ F.T - np.eye(2)) + LAW.Lambda * np.log(J) * np.eye(2)) / J
        np.testing.assert_allclose(LAW.cauchy(F), expected, rtol=1e-12, atol=1e-14)


def test_uniaxial_deformation_gives_the_1d_law_and_its_split():
    """F = diag(J, 1) (A.9): W^+ = W_el^0 and sigma'_xx = g(d) sigma'_0 in tension, W^- = W_el^0
    and sigma'_xx = sigma'_0 in compression (A.11)-(A.14), the functions of J the 1D models use;
    the transverse stress is Lambda log J / J (the lateral confinement's)."""
    p = Parameters(D=0.5, varsigma=0.1, Theta=1e-4)
    law = physics.skeleton(p)
    assert law == LAW
    J = np.array([0.6, 0.9, 0.999, 1.001, 1.3, 2.5])
    F = np.zeros((len(J), 2, 2))
    F[:, 0, 0], F[:, 1, 1] = J, 1.0
    W_plus, W_minus = law.energies(F)
    np.testing.assert_allclose(W_plus, law.tensile_energy_1d(J), rtol=1e-12, atol=1e-16)
    np.testing.assert_allclose(W_minus, law.compressive_energy_1d(J), rtol=1e-12, atol=1e-16)
    d = 0.7
    g = physics.degradation(d, p.Theta)
    sigma = law.cauchy(F, np.where(J > 1, g, 1.0))
    phi = physics.porosity_from_jacobian(J, p.phi0)
    np.testing.assert_allclose(sigma[:, 0, 0], physics.effective_stress(phi, d, p), rtol=1e-12)
    np.testing.assert_allclose(sigma[:, 0, 1], 0.0, atol=1e-15)
    # the split by principal stretches: in tension lambda_1 = J > 1 is tensile, lambda_2 = 1 is
    # neither, so the transverse stress is the degraded volumetric part alone
    np.testing.assert_allclose(sigma[:, 1, 1], np.where(J > 1, g, 1.0) * law.Lambda * np.log(J) / J, rtol=1e-12)
    np.testing.assert_allclose(law.stress_1d(J), (law.G * (J**2 - 1) + law.Lambda * np.log(J)) / J, rtol=1e-12)


@pytest.mark.parametrize("F", [np.eye(2), np.diag([1.0 + 1e-9, 1.0 - 1e-9]), np.array([[1.0, 1e-7], [0.0, 1.0]])])
def test_the_tangent_is_finite_where_the_split_switches(F):
    """At (and next to) the undeformed state both stretches are 1, where the split switches and
    the eigenvalues coincide: the tangent is bounded (the divided difference of phi'), and there
    the sum of the parts is the linear-elastic stiffness G (delta_ik delta_JL + delta_iL delta_kJ)
    + Lambda delta_iJ delta_kL."""
    A_plus, A_minus = LAW.tangent(F)
    assert np.all(np.isfinite(A_plus)) and np.all(np.isfinite(A_minus))
    I = np.eye(2)
    linear = (LAW.G * (np.einsum("ik,JL->iJkL", I, I) + np.einsum("iL,kJ->iJkL", I, I))
              + LAW.Lambda * np.einsum("iJ,kL->iJkL", I, I))
    np.testing.assert_allclose(A_plus + A_minus, linear, atol=1e-6)


def test_the_tangent_does_not_flip_with_round_off_at_the_switch():
    """A uniaxial deformation has its transverse stretch at exactly 1, where the split's second
    derivative jumps: stretches within NeoHookean.SWITCH_BAND of 1 take the compressive
    (undegraded) tangent on both sides, so that round-off cannot swap the degraded and the
    undegraded stiffness between Newton sweeps; the stress keeps the exact switch."""
    eps = 1e-12
    A_above = LAW.tangent(np.diag([1.3, 1.0 + eps]))
    A_below = LAW.tangent(np.diag([1.3, 1.0 - eps]))
    for part_above, part_below in zip(A_above, A_below):
        np.testing.assert_allclose(part_above, part_below, atol=1e-9)
    # beyond the band the tensile side is the tensile one
    far_plus, far_minus = LAW.tangent(np.diag([1.3, 1.0 + 1e-6]))
    assert far_plus[1, 1, 1, 1] > A_above[0][1, 1, 1, 1] + 0.5 * LAW.G


@pytest.mark.parametrize("l1, l2", [(0.7, 1.3), (1.2, 1.0), (0.6, 0.9), (2.5, 1.4)])
def test_the_principal_stresses_are_the_cauchy_stress_of_a_diagonal_deformation(l1, l2):
    """principal_stress (the radial solution's law) is cauchy(diag(l1, l2)) undamaged, l2 = 1 is
    the 1D stress, and its derivatives are central differences of it."""
    s1, s2 = LAW.principal_stress(l1, l2)
    np.testing.assert_allclose([s1, s2], np.diag(LAW.cauchy(np.diag([l1, l2]))), rtol=1e-13, atol=1e-14)
    assert LAW.principal_stress(l1, 1.0)[0] == pytest.approx(LAW.stress_1d(l1), rel=1e-14)
    h = 1e-6
    fd = [(LAW.principal_stress(l1 + h, l2)[0] - LAW.principal_stress(l1 - h, l2)[0]) / (2 * h),
          (LAW.principal_stress(l1, l2 + h)[0] - LAW.principal_stress(l1, l2 - h)[0]) / (2 * h)]
    np.testing.assert_allclose(LAW.principal_stress_derivatives(l1, l2), fd, rtol=1e-8)


BLENDED = physics.NeoHookean(D=0.5, varsigma=0.1, split_band=0.05)


def _deformations_in_the_band(band, seed=2, n=30):
    """Deformations with both squared stretches (and so J) within 1.5 band of 1: inside, at the
    edges of and just beyond the blend."""
    rng = np.random.default_rng(seed)
    F = []
    for _ in range(n):
        x1, x2 = 1.0 + band * rng.uniform(-1.5, 1.5, 2)
        F.append(_rotation(rng.uniform(0, np.pi)) @ np.diag(np.sqrt([x1, x2])) @ _rotation(rng.uniform(0, np.pi)).T)
    return np.array(F)


def test_the_blended_split_is_a_smooth_split_of_the_same_energy():
    """With a split_band the parts still add up to (A.1); the stress and the tangent are the
    derivatives of the blended energy (central differences) inside the band; and the tangent is
    continuous across the switch, where the sharp split's jumps by (1 - g) G."""
    F = np.concatenate([_deformations_in_the_band(0.05), _deformations(seed=3, n=10)])
    W_plus, W_minus = BLENDED.energies(F)
    np.testing.assert_allclose(W_plus + W_minus, _full_energy(F), rtol=1e-12, atol=1e-14)
    assert np.all(W_plus >= 0) and np.all(W_minus >= 0)
    for Fk in F[::3]:
        for P, A, num_P, num_A in _derivatives_and_differences(BLENDED, Fk):
            np.testing.assert_allclose(P, num_P, rtol=1e-6, atol=1e-8)
            np.testing.assert_allclose(A, num_A, rtol=1e-5, atol=1e-6)
    # across the transverse switch of a uniaxial stretch: continuous blended, jumping sharp
    jump = lambda law: abs(law.tangent(np.diag([1.3, 1.0 + 1e-6]))[0][1, 1, 1, 1]
                           - law.tangent(np.diag([1.3, 1.0 - 1e-6]))[0][1, 1, 1, 1])
    assert jump(LAW) > LAW.G
    assert jump(BLENDED) < 1e-3 * LAW.G


@pytest.mark.parametrize("band", [0.04, 0.02, 0.01])
def test_the_blend_moves_the_stress_by_order_band_and_not_at_all_uniaxially(band):
    """The blended law's degraded stress sigma' = [g P^+ + P^-] F^T/J differs from the sharp
    law's only where a squared stretch or J is within the band of 1, by 0.051 G b (1 - g) at
    most (measured on a grid of diagonal deformations over 1 +- 2b: first order in b, with the
    same constant at every b); a uniaxial deformation diag(J, 1) keeps the 1D law exactly
    outside the band, since the blended terms vanish with their first derivative at a stretch
    of 1."""
    law = physics.NeoHookean(D=0.5, varsigma=0.1, split_band=band)
    g = 1e-3
    x = np.linspace(1 - 2 * band, 1 + 2 * band, 401)
    X1, X2 = np.meshgrid(x, x[::10])
    F = np.zeros(X1.shape + (2, 2))
    F[..., 0, 0], F[..., 1, 1] = np.sqrt(X1), np.sqrt(X2)
    ratio = np.abs(law.cauchy(F, g) - LAW.cauchy(F, g)).max() / (LAW.G * band * (1 - g))
    assert 0.045 < ratio < 0.06
    outside = (np.abs(X1 - 1) > band) & (np.abs(X2 - 1) > band) & (np.abs(np.sqrt(X1 * X2) - 1) > band)
    np.testing.assert_allclose(law.cauchy(F[outside], g), LAW.cauchy(F[outside], g), rtol=1e-13, atol=1e-15)
    J = np.array([0.6, 0.97, 1.0, 1.02, 1.3, 2.5])
    uni = np.zeros((len(J), 2, 2))
    uni[:, 0, 0], uni[:, 1, 1] = J, 1.0
    far = np.abs(J - 1) > band
    np.testing.assert_allclose(law.cauchy(uni[far], g), LAW.cauchy(uni[far], g), rtol=1e-13, atol=1e-15)

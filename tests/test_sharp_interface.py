"""Appendix B: the printed integrals, and the solution's own conservation laws."""
import numpy as np
import pytest

from cavities.analysis import sharp_interface as si
from cavities.parameters import preset

P, _ = preset("fig2_5")


def test_closed_forms_B4_B5_are_antiderivatives_of_B2_and_corrected_B3():
    phi = np.linspace(0.15, 0.49, 7)
    d1 = si.I1(phi, P) - si.I1_closed_form(phi, P)
    d2 = si.I2(phi, P) - si.I2_closed_form(phi, P)
    assert np.ptp(d1) < 1e-10  # differ by a constant of integration only
    assert np.ptp(d2) < 1e-10


def test_printed_B3_denominator_is_a_typo():
    """With (1 - phi) as printed, I2 would not be (B.5): the difference is not constant."""
    from scipy import integrate
    f = lambda s: P.D * (s - P.phi0) / (1 - s) * s * si._dsigma_dphi(s, P)
    phi = np.linspace(0.15, 0.49, 7)
    printed = np.array([integrate.quad(f, P.phi0, b)[0] for b in phi])
    assert np.ptp(printed - si.I2_closed_form(phi, P)) > 1e-3


def test_solution_conserves_solid_and_satisfies_boundary_conditions():
    s = si.solve(P)
    x = np.linspace(s.delta, 1, 2001)
    f = s.porosity(x)
    assert np.trapezoid(1 - f, x) == pytest.approx(1 - P.phi0, rel=1e-5)  # solid conserved
    assert f[0] == pytest.approx(P.phi0, abs=1e-10)  # stress-free edge
    # w_l = -phi dsigma/dx = Q0 at steady state, everywhere in the packing
    sig = s.stress(x)
    w = -f[1:-1] * np.gradient(sig, x)[1:-1]
    np.testing.assert_allclose(w, P.Q0, rtol=2e-3)
    assert s.porosity([0.5 * s.delta])[0] == 1.0

"""The axisymmetric large-deformation steady state of radial injection (analysis.radial) against
closed forms and the 1D solution of Appendix B."""
import numpy as np
import pytest

from cavities.analysis import radial, sharp_interface
from cavities.parameters import ParameterError, Parameters

FIG25 = Parameters().replace(phi0=0.5, D=2.0, varsigma=0.1)


def _linear_displacement(params, q, a, b, inner, r):
    """Linear plane-strain poroelasticity (Lame lambda = Lambda, mu = G, mobility phi0):
    (Lambda + 2G)(u'' + u'/r - u/r^2) = dp/dr = -q/(2 pi phi0 r), u(b) = 0 and sigma_r(a) = 0
    (free) or u(a) = 0 (fixed)."""
    G, L = 1.0 / params.D, params.varsigma / params.D
    c = q / (2 * np.pi * params.phi0 * (L + 2 * G))
    part = lambda s: -c * (s / 2 * np.log(s) - s / 4)
    dpart = lambda s: -c * (np.log(s) / 2 + 1 / 4)
    # u = part + C1 s/2 + C2/s
    rows = [[b / 2, 1 / b]]
    rhs = [-part(b)]
    if inner == "fixed":
        rows.append([a / 2, 1 / a])
        rhs.append(-part(a))
    else:  # (L + 2G) u'(a) + L u(a)/a = 0
        rows.append([(L + 2 * G) / 2 + L / 2, -(L + 2 * G) / a**2 + L / a**2])
        rhs.append(-((L + 2 * G) * dpart(a) + L * part(a) / a))
    C1, C2 = np.linalg.solve(rows, rhs)
    return part(r) + C1 * r / 2 + C2 / r


@pytest.mark.parametrize("inner", ["free", "fixed"])
def test_a_small_rate_is_linear_poroelasticity(inner):
    """u/q tends to the linear closed form, the error falling in proportion to q."""
    a, b = 0.2, 1.0
    errors = []
    for q in (1e-3, 1e-4):
        prof = radial.solve(FIG25, q, a, b, inner=inner).profiles(201)
        lin = _linear_displacement(FIG25, q, a, b, inner, prof["R"])
        errors.append(np.max(np.abs(prof["u"] - lin)) / np.max(np.abs(lin)))
    assert errors[1] < 2e-4
    assert errors[0] / errors[1] == pytest.approx(10, rel=0.1)


def test_a_thin_annulus_far_from_the_centre_is_the_1d_through_flow_solution():
    """At radius a -> inf with b - a = 1 and q = 2 pi a Q0 the hoop stretch and the flux's
    spreading vanish like 1/a: the edge's displacement and the porosity are Appendix B's
    delta and f(x) (Fig 2.5's parameters, Q0 = 0.2), the difference falling like 1/a."""
    sharp = sharp_interface.solve(FIG25.replace(Q0=0.2))
    x = np.linspace(sharp.delta, 1.0, 9)
    f = sharp.porosity(x)
    diffs = []
    for a in (1e2, 1e3):
        sol = radial.solve(FIG25, 2 * np.pi * a * 0.2, a, a + 1.0)
        phi = sol.at(a + x)["phi"]
        diffs.append(max(abs(sol.edge - a - sharp.delta), np.max(np.abs(phi - f))))
    assert diffs[1] < 5e-3
    assert diffs[0] / diffs[1] == pytest.approx(10, rel=0.15)


@pytest.mark.parametrize("inner, tension", [("free", 0.0), ("free", 0.005), ("fixed", 0.0)])
def test_the_profiles_satisfy_the_eulerian_equations_and_conserve_the_solid(inner, tension):
    """Central differences in r of the returned profiles: the force balance
    d sigma_r/dr + (sigma_r - sigma_t)/r = dp/dr and Darcy phi dp/dr = -q/(2 pi r) hold to
    O(h^2); the edge's traction is gamma/r_edge; the solid's area is (1 - phi0) pi (b^2 - a^2)."""
    q, a, b = 0.5, 0.2, 1.0
    sol = radial.solve(FIG25, q, a, b, inner=inner, edge_tension=tension)
    prof = sol.profiles(4001)
    r = prof["r"]
    dr = lambda f: np.gradient(f, r, edge_order=2)
    balance = dr(prof["sigma_r"]) + (prof["sigma_r"] - prof["sigma_t"]) / r - dr(prof["p"])
    darcy = prof["phi"] * dr(prof["p"]) + q / (2 * np.pi * r)
    assert np.max(np.abs(balance)) < 1e-5 * np.max(np.abs(dr(prof["p"])))
    assert np.max(np.abs(darcy)) < 1e-5 * q
    assert prof["u"][-1] == pytest.approx(0.0, abs=1e-10) and prof["p"][-1] == 0.0
    if inner == "free":
        assert sol.edge > a and prof["sigma_r"][0] == pytest.approx(tension / sol.edge, abs=1e-12)
        assert np.all(sol.at([a, 0.5 * (a + sol.edge)])["phi"] == 1.0)
    else:
        assert prof["u"][0] == pytest.approx(0.0, abs=1e-13)
    assert sol.solid_area() == pytest.approx((1 - FIG25.phi0) * np.pi * (b**2 - a**2), rel=1e-9)


def test_the_interface_tension_of_the_edge_holds_the_cavity_smaller():
    a, b, q = 0.2, 1.0, 0.5
    edges = [radial.solve(FIG25, q, a, b, edge_tension=g).edge for g in (0.0, 0.002, 0.005)]
    assert edges[0] > edges[1] > edges[2] > a


def test_beyond_the_largest_rate_the_outlet_clogs():
    """Just below the largest rate the outlet's porosity is nearly zero; above it no steady
    state exists (NoSteadyState names the clogging)."""
    a, b = 0.2, 1.0
    q_max = radial.largest_rate(FIG25, a, b, rel=1e-4)
    phi_b = radial.solve(FIG25, q_max * (1 - 1e-3), a, b).profiles(3)["phi"][-1]
    phi_half = radial.solve(FIG25, 0.5 * q_max, a, b).profiles(3)["phi"][-1]
    assert 0 < phi_b < 0.1 * phi_half
    with pytest.raises(radial.NoSteadyState, match="clogs the outlet"):
        radial.solve(FIG25, q_max * 1.01, a, b)


@pytest.mark.parametrize("kwargs, name", [
    (dict(rate=0.0), "rate"), (dict(inner_radius=0.0), "inner_radius"),
    (dict(outer_radius=0.1), "outer_radius"), (dict(inner="glued"), "inner"),
    (dict(edge_tension=-1.0), "edge_tension"), (dict(inner="fixed", edge_tension=0.1), "edge_tension")])
def test_bad_input_names_the_parameter(kwargs, name):
    args = dict(rate=0.2, inner_radius=0.2, outer_radius=1.0) | kwargs
    with pytest.raises(ParameterError, match=name):
        radial.solve(FIG25, **args)


def test_the_largest_rate_of_a_thin_far_annulus_is_the_1d_clogging_rate():
    """The 1D through-flow clogs when I2(0) - I1(0) = Q0 D ((B.6) with phi1 -> 0); the radial
    largest rate per unit length of the inner edge, q_max/(2 pi a), tends to it like 1/a
    (0.28825 at a = 100, 0.28528 at a = 1000 against 0.28496)."""
    q1d = float(sharp_interface.I2(0.0, FIG25) - sharp_interface.I1(0.0, FIG25)) / FIG25.D
    a = 1e3
    q = radial.largest_rate(FIG25, a, a + 1.0, rel=1e-5) / (2 * np.pi * a)
    assert 0 < q / q1d - 1 < 2e-3

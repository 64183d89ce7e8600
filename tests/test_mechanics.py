"""The 2D solid's building blocks without FiPy (cavities.mechanics): the staggered grid's
operators against FiPy's mesh and exact derivatives, the deformation of a cell from its porosity
and its reference map, and the cell energy's derivatives against finite differences and the 1D law."""
import numpy as np
import pytest

from cavities import physics
from cavities.mechanics.cell import CellEnergy, deformation, deformation_derivatives, shape_stretch
from cavities.mechanics.grid import StaggeredGrid
from cavities.parameters import Parameters

P = Parameters(phi0=0.5, D=2.0, varsigma=0.1, kappa_c=1e-3, Theta=1e-4, chi_gl=3.5, chi_gs=3.0)


@pytest.mark.parametrize("periodic_x, periodic_y", [(False, True), (False, False), (True, True)])
def test_grid_operators_are_exact_on_linear_fields_and_match_fipy(periodic_x, periodic_y):
    import fipy as fp
    nx, ny, dx, dy = 5, 4, 0.3, 0.2
    g = StaggeredGrid(nx, ny, dx, dy, periodic_x, periodic_y)
    mesh = {(False, True): fp.PeriodicGrid2DTopBottom, (False, False): fp.Grid2D,
            (True, True): fp.PeriodicGrid2D}[periodic_x, periodic_y](nx=nx, ny=ny, dx=dx, dy=dy)
    centres = np.asarray(mesh.cellCenters).T
    i, j = g.cell_ij
    np.testing.assert_allclose(centres, np.column_stack([(i + 0.5) * dx, (j + 0.5) * dy]))
    # FiPy's faces map onto ours by position and orientation
    ours = g.fipy_faces(mesh)
    fc = np.asarray(mesh.faceCenters).T
    I, jj = g.xface_Ij
    ii, J = g.yface_iJ
    pos = np.concatenate([np.column_stack([I * dx, (jj + 0.5) * dy]), np.column_stack([(ii + 0.5) * dx, J * dy])])
    wrap = np.array([nx * dx, ny * dy])
    np.testing.assert_allclose(np.mod(pos[ours] - fc + 1e-9, wrap) - 1e-9, 0.0, atol=1e-12)
    # divergence of a uniform flux is zero away from bounded sides, and G = -(V/(A d)) D^T inside
    D, Grad = g.divergence.toarray(), g.gradient.toarray()
    interior = ~g.boundary_faces
    adjoint = -(g.cell_volume / (g.face_areas * g.face_distances))[:, None] * D.T
    np.testing.assert_allclose(Grad[interior], adjoint[interior], atol=1e-12)
    assert np.abs(D @ np.where(g.face_normal_axis == 0, 1.0, 0.0))[(i > 0) & (i < nx - 1)].max() < 1e-12
    # the cell gradient of a bilinear vertex field is its centre gradient: exact for a linear one
    # (bounded directions only: a linear field is not periodic)
    X = g.vertex_positions
    a = (0.0 if periodic_x else 1.7) * X[:, 0] + (0.0 if periodic_y else -0.4) * X[:, 1] + 0.3
    gx, gy = (op @ a for op in g.cell_gradient_of_vertices)
    np.testing.assert_allclose(gx, 0.0 if periodic_x else 1.7, atol=1e-12)
    np.testing.assert_allclose(gy, 0.0 if periodic_y else -0.4, atol=1e-12)
    # vertex velocities of a uniform face velocity field are uniform
    vx, vy = g.vertex_velocity
    v = np.where(g.face_normal_axis == 0, 2.0, -1.0)
    np.testing.assert_allclose(vx @ v, 2.0)
    np.testing.assert_allclose(vy @ v, -1.0)


def test_the_deformation_has_the_porosity_s_volume_and_the_reference_map_s_shape():
    rng = np.random.default_rng(0)
    G = np.eye(2) + 0.3 * rng.standard_normal((20, 2, 2))
    J = np.exp(rng.uniform(-0.5, 0.5, 20))
    F = deformation(J, G)
    np.testing.assert_allclose(np.linalg.det(F), J, rtol=1e-12)
    # where the two volumes agree (det G = 1/J) it is the reference map's F = G^-1
    Jxi = 1.0 / np.linalg.det(G)
    np.testing.assert_allclose(deformation(Jxi, G), np.linalg.inv(G), rtol=1e-12, atol=1e-14)
    # derivatives against central differences
    F0, dF, d2F = deformation_derivatives(J, G)
    h = 1e-6
    y = np.concatenate([J[:, None], G.reshape(20, 4)], axis=1)
    unpack = lambda y: (y[:, 0], y[:, 1:].reshape(-1, 2, 2))
    for m in range(5):
        e = np.zeros(5)
        e[m] = h
        up, dn = deformation(*unpack(y + e)), deformation(*unpack(y - e))
        np.testing.assert_allclose(dF[:, m], (up - dn) / (2 * h), rtol=1e-6, atol=1e-8)
        dup, ddn = deformation_derivatives(*unpack(y + e))[1], deformation_derivatives(*unpack(y - e))[1]
        np.testing.assert_allclose(d2F[:, :, m], (dup - ddn) / (2 * h), rtol=1e-5, atol=1e-7)


def _cells(n=24, seed=1):
    rng = np.random.default_rng(seed)
    phi = rng.uniform(0.25, 0.8, n)
    G = np.eye(2) + 0.25 * rng.standard_normal((n, 2, 2))
    G[np.linalg.det(G) < 0.2] = np.eye(2)
    d = rng.uniform(0.0, 0.9, n)
    return phi, G, d


@pytest.mark.parametrize("mixing", [0.0, 1.0])
def test_cell_energy_gradient_and_hessian_are_its_derivatives(mixing):
    cell = CellEnergy(P, mixing)
    phi, G, d = _cells()
    z = np.concatenate([phi[:, None], G.reshape(-1, 4), d[:, None]], axis=1)
    of = lambda z: cell.evaluate(z[:, 0], z[:, 1:5].reshape(-1, 2, 2), z[:, 5])
    out = of(z)
    h = 1e-6
    for m in range(6):
        e = np.zeros(6)
        e[m] = h
        up, dn = of(z + e), of(z - e)
        np.testing.assert_allclose(out["grad"][:, m], (up["e"] - dn["e"]) / (2 * h), rtol=1e-6, atol=1e-7, err_msg=str(m))
        np.testing.assert_allclose(out["hess"][:, :, m], (up["grad"] - dn["grad"]) / (2 * h), rtol=1e-5, atol=1e-5,
                                   err_msg=str(m))
        np.testing.assert_allclose(out["dW_plus"][:, m], (up["W_plus"] - dn["W_plus"]) / (2 * h), rtol=1e-6,
                                   atol=1e-7, err_msg=str(m))
    np.testing.assert_allclose(out["hess"], np.swapaxes(out["hess"], -1, -2), atol=1e-8)


def test_a_uniaxial_cell_has_the_1d_energy_and_total_porosity_derivative():
    """G = diag(1/J(phi), 1): the volume of the porosity and the shape of a uniaxial deformation,
    F = diag(J, 1).  The energy is the 1D models' (physics.mechanical_energy + mixing), and its
    total derivative along this path, de/dphi + de/dG_00 dG_00/dphi, is their porosity potential
    (physics.mechanical_energy_derivatives), W^+ their damage driving energy."""
    phi = np.array([0.3, 0.45, 0.5 - 1e-6, 0.55, 0.7, 0.9])
    d = np.array([0.0, 0.1, 0.3, 0.5, 0.8, 0.99])
    J = physics.jacobian(phi, P.phi0)
    G = np.zeros((len(phi), 2, 2))
    G[:, 0, 0], G[:, 1, 1] = 1.0 / J, 1.0
    cell = CellEnergy(P, mixing=1.0)
    out = cell.evaluate(phi, G, d)
    mix = physics.mixing_energy(np.zeros_like(phi), phi, P)
    np.testing.assert_allclose(out["e"], physics.mechanical_energy(phi, d, P) + mix, rtol=1e-12)
    dG00 = -physics.djacobian_dphi(phi, P.phi0) / J**2
    total = out["grad"][:, 0] + out["grad"][:, 1] * dG00
    ref = physics.mechanical_energy_derivatives(phi, d, P)["phi"] + physics.mixing_energy_derivatives(
        np.zeros_like(phi), phi, P)["phi"]
    np.testing.assert_allclose(total, ref, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(out["W_plus"], physics.tensile_energy_of_porosity(phi, P)[0], rtol=1e-10, atol=1e-15)
    # B/J = F_bar F_bar^T = diag(J, 1/J): along x the damage-gradient factor J of 1D
    bxx, _ = shape_stretch(G, 0)
    byy, _ = shape_stretch(G, 1)
    np.testing.assert_allclose(bxx, J, rtol=1e-12)
    np.testing.assert_allclose(byy, 1.0 / J, rtol=1e-12)


def test_shape_stretch_gradient():
    rng = np.random.default_rng(3)
    G = np.eye(2) + 0.3 * rng.standard_normal((10, 2, 2))
    h = 1e-6
    for axis in (0, 1):
        _, grad = shape_stretch(G, axis)
        for k in range(2):
            for l in range(2):
                E = np.zeros((2, 2))
                E[k, l] = h
                num = (shape_stretch(G + E, axis)[0] - shape_stretch(G - E, axis)[0]) / (2 * h)
                np.testing.assert_allclose(grad[:, k, l], num, rtol=1e-6, atol=1e-8)


def test_the_velocity_defect_sees_only_what_the_vertices_cannot():
    """StaggeredGrid.velocity_defect: zero for linear face velocities away from the walls, the
    velocity itself for the sign-alternating tangential pattern (which moves no vertex)."""
    g = StaggeredGrid(8, 6, 0.125, 0.125, periodic_x=False, periodic_y=True)
    S = g.velocity_defect
    (I, j), (i, J) = g.xface_Ij, g.yface_iJ
    alternating = np.concatenate([np.zeros(g.nxfaces), (-1.0) ** i])
    assert np.max(np.abs(g.vertex_velocity[1] @ alternating)[(g.vertex_IJ[0] > 0) & (g.vertex_IJ[0] < 8)]) == 0.0
    interior_y = np.concatenate([np.zeros(g.nxfaces, bool), (i > 0) & (i < 7)])
    np.testing.assert_allclose((S @ alternating)[interior_y], alternating[interior_y], atol=1e-15)
    linear = np.concatenate([0.3 * I * g.dx + 0.1, 0.7 * (i + 0.5) * g.dx - 0.2])
    assert np.max(np.abs(S @ linear)[interior_y]) < 1e-14
    assert np.max(np.abs(S @ linear)[:g.nxfaces]) < 1e-14

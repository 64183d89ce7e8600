"""The cheaper FiPy assembly (cavities.terms, cavities.fipy_fast.LinearLUSolver) against
FiPy's own: the same matrices and solutions, on 1D and 2D meshes, with and without
constraints."""
import contextlib
import itertools
from unittest import mock

import numpy as np
import pytest

from cavities.fipy_env import import_fipy_cleanly

import_fipy_cleanly()
import fipy as fp  # noqa: E402
from fipy.terms.faceTerm import FaceTerm  # noqa: E402

from cavities import scenes  # noqa: E402
from cavities.solvers import default_solver  # noqa: E402
from cavities.terms import CentralDifferenceConvectionTerm, DiffusionTerm, FaceDivergence  # noqa: E402


@pytest.mark.parametrize("mesh", [fp.Grid1D(nx=7, dx=0.3), fp.PeriodicGrid1D(nx=6, dx=0.5),
                                  fp.Grid2D(nx=4, ny=3, dx=0.5, dy=0.25), fp.PeriodicGrid2D(nx=3, ny=5)],
                         ids=["Grid1D", "PeriodicGrid1D", "Grid2D", "PeriodicGrid2D"])
def test_face_divergence_is_fipys(mesh):
    rng = np.random.default_rng(1)
    var = fp.CellVariable(mesh=mesh, value=rng.random(mesh.numberOfCells))
    flux = var.arithmeticFaceValue * var.faceGrad
    np.testing.assert_allclose(FaceDivergence(mesh)(np.asarray(flux)), np.asarray(flux.divergence),
                               rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("scene", ["liquid-solid", "formation"])
def test_triplet_matrix_assembles_fipys_matrix(scene):
    """The coupled matrix and right-hand side of one sweep equal those FiPy's own SciPy
    matrix assembles, to round-off (the same entries summed in another order)."""
    out = []
    for solver in (default_solver(stock=True), default_solver()):
        sc, p, o, cells, _, _ = scenes.setup(scene, cells=30)
        model = sc.build(sc, sc.domain(cells, o), p, dict(o, sparse_assembly=False))
        model.update_old()
        model.equation.cacheMatrix()
        model.equation.cacheRHSvector()
        model.sweep(1e-6, solver)
        out.append((model.equation.matrix.matrix.toarray(), np.asarray(model.equation.RHSvector)))
    assert default_solver()._matrixClass.__name__.startswith("Triplet")  # not stock against stock
    scale = np.abs(out[0][0]).max()
    np.testing.assert_allclose(out[1][0], out[0][0], rtol=0, atol=1e-14 * scale)
    np.testing.assert_allclose(out[1][1], out[0][1], rtol=1e-12, atol=1e-12 * np.abs(out[0][1]).max())


def _steady_profile(mesh, term_class, constrain_first):
    """Steady div(grad u) [+ convection] = 0 with u = 0, 1 at the ends of a 1D mesh."""
    u = fp.CellVariable(mesh=mesh, value=0.5)
    if term_class is DiffusionTerm or term_class is fp.DiffusionTerm:
        eq = term_class(coeff=1.0, var=u)
    else:
        diffusion = DiffusionTerm if term_class is CentralDifferenceConvectionTerm else fp.DiffusionTerm
        eq = diffusion(coeff=1.0, var=u) - term_class(coeff=(0.5,), var=u)
    if not constrain_first:  # build once unconstrained, then constrain: the term must notice
        eq.solve(var=u, solver=fp.DummySolver())  # builds the matrix, solves nothing
    u.constrain(0.0, mesh.facesLeft)
    u.constrain(1.0, mesh.facesRight)
    for _ in range(2):
        eq.solve(var=u, solver=default_solver())
    return np.asarray(u.value)


@pytest.mark.parametrize("constrain_first", [True, False], ids=["constrained", "constrained-later"])
def test_constrained_variables_keep_fipys_constraint_terms(constrain_first):
    """The terms skip only the zero contributions of unconstrained variables: with value
    constraints (set before the first build, or after it), diffusion gives the linear
    profile and convection-diffusion the exact one to O(dx^2), and FiPy's own answer."""
    mesh = fp.Grid1D(nx=20, dx=0.05)
    x = np.asarray(mesh.cellCenters[0])
    np.testing.assert_allclose(_steady_profile(mesh, DiffusionTerm, constrain_first), x, atol=1e-12)
    ours = _steady_profile(mesh, CentralDifferenceConvectionTerm, constrain_first)
    if constrain_first:  # (FiPy 4.0.3's own term, built before the constraint existed, gave zeros)
        fipys = _steady_profile(mesh, fp.CentralDifferenceConvectionTerm, constrain_first)
        np.testing.assert_allclose(ours, fipys, atol=1e-12)
    exact = (np.exp(0.5 * x) - 1) / (np.exp(0.5) - 1)  # u'' - 0.5 u' = 0
    assert np.abs(ours - exact).max() < 1e-3


def test_triplet_matrix_arithmetic_is_fipys():
    """addAt, +=, -= (also of a matrix with itself, partly assembled) and putDiagonal give
    FiPy's own matrix."""
    mesh = fp.Grid1D(nx=4)
    results = []
    for cls in (default_solver(stock=True)._matrixClass, default_solver()._matrixClass):
        a, b = cls(mesh=mesh), cls(mesh=mesh)
        a.addAt([1.0, 2.0], [0, 1], [0, 2])
        a.matrix  # noqa: B018 -- assemble part of it, then add more
        a.addAt([3.0], [1], [1])
        b.addAt([5.0, 7.0], [3, 0], [3, 0])
        a += b
        a += a
        a -= b
        a.putDiagonal([1.0, 2.0, 3.0, 4.0])
        a.addAt([0.5], [2], [3])
        results.append(a.matrix.toarray())
    np.testing.assert_array_equal(results[1], results[0])


_MESHES = [fp.Grid1D(nx=7, dx=0.3), fp.Grid1D(dx=[0.1, 0.3, 0.2, 0.25, 0.15]), fp.PeriodicGrid1D(nx=6, dx=0.5),
           fp.Grid2D(nx=4, ny=3, dx=0.5, dy=0.25), fp.PeriodicGrid2D(nx=3, ny=5)]
_MESH_IDS = ["Grid1D", "nonuniform-Grid1D", "PeriodicGrid1D", "Grid2D", "PeriodicGrid2D"]


@pytest.mark.parametrize("mesh", _MESHES, ids=_MESH_IDS)
@pytest.mark.parametrize("kind", ["face-coefficient", "scalar-coefficient", "cell-coefficient"])
def test_numpy_face_term_builds_are_fipys(mesh, kind):
    """The numpy builds of DiffusionTerm and CentralDifferenceConvectionTerm give FiPy's
    own matrix and right-hand side, bit for bit, as the coefficients change between builds."""
    rng = np.random.default_rng(3)
    var = fp.CellVariable(mesh=mesh, value=rng.random(mesh.numberOfCells))
    D = {"face-coefficient": fp.FaceVariable(mesh=mesh, value=rng.random(mesh.numberOfFaces)),
         "scalar-coefficient": fp.Variable(value=0.7),
         "cell-coefficient": fp.CellVariable(mesh=mesh, value=rng.random(mesh.numberOfCells))}[kind]
    u = fp.FaceVariable(mesh=mesh, rank=1, value=rng.standard_normal((mesh.dim, mesh.numberOfFaces)))
    built, D0, u0 = {}, np.array(D.value), np.array(u.value)
    for (ours, cls) in itertools.product((False, True), (default_solver(stock=True)._matrixClass,
                                                          default_solver()._matrixClass)):
        D.setValue(D0)
        u.setValue(u0)
        diffusion = DiffusionTerm if ours else fp.DiffusionTerm
        convection = CentralDifferenceConvectionTerm if ours else fp.CentralDifferenceConvectionTerm
        terms = (diffusion(coeff=D, var=var), convection(coeff=u, var=var))
        for rebuild in range(2):
            if rebuild:  # a changed coefficient must reach the next build
                D.setValue(np.asarray(D.value) * 1.5 + 0.1)
                u.setValue(-np.asarray(u.value))
            for i, term in enumerate(terms):
                with contextlib.ExitStack() as fipy_builds_fail:  # ours must not fall back on FiPy's
                    if ours:
                        for base in (fp.DiffusionTerm, FaceTerm):
                            fipy_builds_fail.enter_context(
                                mock.patch.object(base, "_buildMatrix", side_effect=AssertionError("FiPy's build")))
                    _, L, b = term._buildMatrix(var, cls)
                built.setdefault((i, rebuild, cls), []).append((L.matrix.toarray(), np.asarray(b), L.matrix.nnz))
    assert isinstance(DiffusionTerm(coeff=D, var=var).nthCoeff, fp.FaceVariable) or kind == "scalar-coefficient"
    for (fipys, ours) in built.values():
        np.testing.assert_array_equal(ours[0], fipys[0])
        np.testing.assert_array_equal(ours[1], fipys[1])
        assert ours[2] == fipys[2]
        assert np.abs(fipys[0]).max() > 0


@pytest.mark.parametrize("scene", ["liquid-solid", "formation", "collapse"])
def test_numpy_face_term_builds_leave_the_sweeps_bit_for_bit(scene):
    """With the numpy face-term builds and the overhead fixes the coupled sweeps are bit for
    bit those of FiPy's own builds, so runs (and round-off-seeded patterns) are unchanged."""
    from cavities import fipy_fast
    states = []
    for numpy_builds in (False, True):
        with contextlib.ExitStack() as stack:
            if not numpy_builds:
                stack.enter_context(fipy_fast.fipys_own_builds())
            sc, p, o, cells, _, _ = scenes.setup(scene, cells=40)
            model = sc.build(sc, sc.domain(cells, o), p, o)
            model.update_old()
            for _ in range(3):
                model.sweep(1e-6, default_solver())
            states.append(model.get_state())
    for k in states[0]:
        np.testing.assert_array_equal(states[1][k], states[0][k])


def test_cell_term_coefficients_are_fipys_products():
    """fipy_fast._NumpyCellTerm evaluates each cell term's four coefficient vectors (geometric
    coefficient times weight) from the factors' values: FiPy's products, bit for bit, without
    evaluating FiPy's product variables (they stay stale through the sweeps)."""
    from cavities import fipy_fast
    sc, p, o, cells, _, _ = scenes.setup("formation", cells=40)
    model = sc.build(sc, sc.domain(cells, o), p, o)
    model.update_old()
    for _ in range(2):
        model.sweep(1e-6, default_solver())
    stack, seen, cell_terms = [model.equation], set(), []
    while stack:
        node = stack.pop()
        if id(node) in seen:
            continue
        seen.add(id(node))
        if isinstance(node, fipy_fast._NumpyCellTerm):
            cell_terms.append(node)
        stack.extend(getattr(node, "_uncoupledTerms", ()))
        stack.extend(t for t in (getattr(node, "term", None), getattr(node, "other", None))
                     if isinstance(t, fp.terms.term.Term))
    assert len(cell_terms) >= 10 and all(t.coeffVectors is not None for t in cell_terms)
    for t in cell_terms:
        assert all(v.stale for v in t.coeffVectors.values()), type(t).__name__
        ours = t._coeff_values(t.coeffVectors)
        for key, v in t.coeffVectors.items():
            fipys = np.asarray(v, dtype=float)
            assert ours[key].dtype == fipys.dtype
            np.testing.assert_array_equal(ours[key], fipys)


def test_offset_matrix_classes_are_made_once(monkeypatch):
    """The coupled build asks for one offset matrix class per block and sweep; FiPy defines
    a new class each time, fipy_fast._CoupledTerm keeps them (the sweeps are FiPy's bit for bit:
    test_numpy_face_term_builds_leave_the_sweeps_bit_for_bit)."""
    from fipy.matrices import offsetSparseMatrix
    from cavities import fipy_fast
    sc, p, o, cells, _, _ = scenes.setup("formation", cells=40)
    model = sc.build(sc, sc.domain(cells, o), p, o)
    assert type(model.equation) is fipy_fast._CoupledTerm
    model.update_old()
    model.sweep(1e-6, default_solver())
    made = []
    monkeypatch.setattr(offsetSparseMatrix, "OffsetSparseMatrix",
                        lambda *a, **k: made.append(a) or pytest.fail("a new offset matrix class"))
    asked = []
    kept = fipy_fast._CoupledTerm._offsetMatrix
    monkeypatch.setattr(fipy_fast._CoupledTerm, "_offsetMatrix", lambda *a, **k: asked.append(1) or kept(*a, **k))
    model.sweep(1e-6, default_solver())
    assert not made and len(asked) == 1 + 5 + 5 * 5  # the whole, per equation, per block


def test_fipy_overhead_fixes_give_fipys_values():
    """fipy_fast._make_value and fipy_fast._global_to_local_value (installed on FiPy 4.0's Variable
    and MeshVariable) return what FiPy's own functions return, type and bits."""
    from fipy.variables.meshVariable import MeshVariable
    from fipy.variables.variable import Variable
    from cavities import fipy_fast
    assert Variable._makeValue is fipy_fast._make_value
    assert MeshVariable._globalToLocalValue is fipy_fast._global_to_local_value
    mesh = fp.Grid1D(nx=5)
    rng = np.random.default_rng(0)
    holders = [fp.CellVariable(mesh=mesh, value=rng.random(5)), fp.FaceVariable(mesh=mesh, rank=1),
               fp.Variable(value=2.0), fp.Variable()]
    values = [rng.random(5), rng.random(6), rng.random((1, 6)), 3.0, 4, [1.0, 2.0], (1.0, 2.0), None,
              np.ma.array([1.0, 2.0], mask=[0, 1]), fp.Variable(value=1.5), holders[0], np.float64(2.5),
              np.arange(5)]
    for holder in holders:
        for value in values:
            ours, fipys = fipy_fast._make_value(holder, value), Variable._fipy_make_value(holder, value)
            assert type(ours) is type(fipys)
            np.testing.assert_array_equal(np.asarray(ours), np.asarray(fipys))
            if isinstance(holder, MeshVariable) and not isinstance(value, (list, tuple)):
                ours = fipy_fast._global_to_local_value(holder, value)
                fipys = MeshVariable._fipy_global_to_local_value(holder, value)
                assert type(ours) is type(fipys)
                np.testing.assert_array_equal(np.asarray(ours), np.asarray(fipys))


def test_a_coefficient_with_units_is_left_to_fipy():
    """FiPy puts a dimensional coefficient's number in its own unit into the matrix; the
    numpy build would take SI units, so such a coefficient takes FiPy's build."""
    mesh = fp.Grid1D(nx=4)
    var = fp.CellVariable(mesh=mesh, value=1.0)
    cls = default_solver()._matrixClass
    for coeff in (fp.Variable("2 cm**2/s"), fp.FaceVariable(mesh=mesh, value=2.0, unit="cm**2/s")):
        ours = DiffusionTerm(coeff=coeff, var=var)._buildMatrix(var, cls)[1].matrix.toarray()
        fipys = fp.DiffusionTerm(coeff=coeff, var=var)._buildMatrix(var, cls)[1].matrix.toarray()
        np.testing.assert_array_equal(ours, fipys)
        assert ours[0, 0] == -2.0


def test_fipys_own_builds_switches_everything_back():
    from fipy.variables.meshVariable import MeshVariable
    from fipy.variables.variable import Variable
    from cavities import fipy_fast
    mesh = fp.Grid1D(nx=3)
    with fipy_fast.fipys_own_builds():
        assert Variable._makeValue is Variable._fipy_make_value
        assert MeshVariable._globalToLocalValue is MeshVariable._fipy_global_to_local_value
        assert fipy_fast._face_values(fp.FaceVariable(mesh=mesh, value=1.0), mesh, rank=0) is None
    assert Variable._makeValue is fipy_fast._make_value
    assert fipy_fast._face_values(fp.FaceVariable(mesh=mesh, value=1.0), mesh, rank=0) is not None


@pytest.mark.parametrize("mesh", _MESHES, ids=_MESH_IDS)
@pytest.mark.parametrize("constrained", [False, True], ids=["free", "constrained"])
def test_face_gradients_are_fipys(mesh, constrained):
    """fipy_fast._face_grad_value (1D, unconstrained: in numpy; otherwise FiPy's own code) gives
    FiPy's face gradients, also after the variable changes."""
    from cavities import fipy_fast
    rng = np.random.default_rng(5)
    var = fp.CellVariable(mesh=mesh, value=rng.random(mesh.numberOfCells))
    if constrained:
        var.constrain(0.3, mesh.exteriorFaces & (mesh.faceCenters[0] < 1e-9))
        var.faceGrad.constrain([[0.7]] if mesh.dim == 1 else [[0.7], [0.0]], mesh.facesRight)
    for _ in range(2):
        ours = fipy_fast._face_grad_value(var.faceGrad)
        fipys = var.faceGrad._fipy_calc_value_no_inline()
        assert type(ours) is type(fipys)
        np.testing.assert_array_equal(ours, fipys)
        var.setValue(rng.random(mesh.numberOfCells))
    assert mesh._cavities_face_geometry.gradient_in_numpy == (mesh.dim == 1)

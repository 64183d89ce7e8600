"""FiPy's faster builds (cavities.fipy_fast) are switched on explicitly, pinned to the FiPy
versions they were tested on, and FiPy's own code (stock mode) gives the same runs."""
import contextlib
import subprocess
import sys
import warnings

import numpy as np
import pytest

from cavities import fipy_fast, runner, scenes
from cavities.parameters import ParameterError
from cavities.stepper import Stepper


def test_importing_the_package_patches_nothing():
    """Only enable() (the runner, the tests' conftest) touches FiPy: importing any science
    module, or drawing an analytic figure's module, leaves FiPy's classes alone."""
    code = ("import cavities.models, cavities.scenes, cavities.runner, cavities.stepper, cavities.figures\n"
            "from fipy.variables.variable import Variable\n"
            "from cavities import fipy_fast\n"
            "assert not hasattr(Variable, '_fipy_make_value') and not fipy_fast.active()\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr


def test_an_unsupported_fipy_runs_fipys_own_code_with_one_warning(monkeypatch):
    from fipy.terms.coupledBinaryTerm import _CoupledBinaryTerm
    from fipy.variables.variable import Variable
    monkeypatch.setattr(fipy_fast, "SUPPORTED_VERSIONS", ("0.0.1",))
    monkeypatch.setattr(fipy_fast, "_warned", False)
    with fipy_fast.stock():
        with pytest.warns(RuntimeWarning, match="not one of the versions"):
            assert fipy_fast.enable() is False
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            assert fipy_fast.enable() is False  # once only
        assert not fipy_fast.active() and Variable._makeValue is Variable._fipy_make_value
        sc, p, o, cells, _, _ = scenes.setup("formation", cells=40)
        model = sc.build(sc, sc.domain(cells, o), p, o)
        assert type(model.equation) is _CoupledBinaryTerm  # no sparse assembly
    monkeypatch.undo()
    assert fipy_fast.enable() and fipy_fast.active()


@pytest.mark.parametrize("scene, t_end", [("formation", 2e-3), ("collapse", 1.5e-3)])
def test_stock_fipy_gives_the_same_run(scene, t_end):
    """The same run with FiPy's own code throughout: the same steps, fields to 1e-9 (FiPy's
    assembly sums the same entries in another order).  The collapse run's first 11 steps (its
    start-up transient, 73 sweeps): FiPy's own assembly takes 0.33 s a sweep there."""
    out = []
    for stock in (False, True):
        with fipy_fast.stock() if stock else contextlib.nullcontext():
            sc, p, o, cells, _, _ = scenes.setup(scene, cells=60)
            model = sc.build(sc, sc.domain(cells, o), p, o)
            st = Stepper(model, sc.stepper_options(o))
            st.run(t_end)
            out.append((model.get_state(), st.stats.steps))
    (fast, n_fast), (stock, n_stock) = out
    assert n_fast == n_stock > 5
    for k in ("phi_g", "phi"):
        np.testing.assert_allclose(stock[k], fast[k], rtol=0, atol=1e-9)


def test_an_unknown_choice_of_fipy_code_is_named(monkeypatch):
    monkeypatch.setenv("CAVITIES_FIPY", "turbo")
    with pytest.raises(ParameterError, match="CAVITIES_FIPY = 'turbo' is not allowed; allowed: fast, stock"):
        runner.run("gas-liquid", cells=20, t_end=1e-6, progress=False)


def test_the_runner_honours_stock_mode(monkeypatch):
    monkeypatch.setenv("CAVITIES_FIPY", "stock")
    try:
        runner.run("gas-liquid", cells=20, t_end=1e-6, progress=False)
        assert not fipy_fast.active()
    finally:
        fipy_fast.enable()


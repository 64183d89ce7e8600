"""Time integrators: backward Euler (time_order=1) and variable-step BDF2 (time_order=2).

The growth rates of the linear stage of the formation scene against the linear stability
analysis of the same grid (the semi-discrete dispersion relation), at fixed steps: the error
falls 2x per halving of dt with backward Euler and 4x with BDF2.  And the step control built on
BDF2's local error estimate."""
import numpy as np
import pytest

from cavities import runner, scenes
from cavities.analysis.stability import measured_growth_rates
from cavities.stepper import Stepper, _bdf2_error_weight, _quadratic_extrapolation_weights
from cavities.trackers import Snapshots


def _rate_errors(order, dt, cells=100, t1=1e-3, t2=1.5e-3):
    sc, p, o, cells, _, _ = scenes.setup("formation", "fig3_1", {"amplitude": 1e-9, "modes": 30}, cells)
    m = sc.build(sc, sc.domain(cells, o), p, o)
    st = Stepper(m, sc.stepper.replace(dt0=dt, dt_max=dt, grow=1.0, time_rtol=None, time_order=order,
                                       tol=1e-10))
    snaps = Snapshots([t1, t2])
    st.run(t2, [snaps])
    assert st.stats.first_order_steps == (st.stats.steps if order == 1 else 2)
    return np.abs(measured_growth_rates(np.array(snaps.fields["phi_g"]), np.array(snaps.t), p)["error"])


def test_growth_rate_error_is_first_order_with_backward_euler_and_second_with_bdf2():
    """s dt = 0.087 and 0.044 for the fastest mode (s = 4355 on 100 cells)."""
    be = [_rate_errors(1, dt) for dt in (2e-5, 1e-5)]
    bdf = [_rate_errors(2, dt) for dt in (2e-5, 1e-5)]
    assert np.all((1.8 < be[0] / be[1]) & (be[0] / be[1] < 2.3))      # measured 2.05
    assert np.all((3.3 < bdf[0] / bdf[1]) & (bdf[0] / bdf[1] < 4.6))  # measured 3.7-3.9
    assert be[1].max() < 0.025 and bdf[1].max() < 1e-3                # 2.2 % against 0.06 %


def test_bdf2_helpers_are_exact_on_quadratics_and_cubics():
    rng = np.random.default_rng(0)
    for dt, dt1, dt2 in rng.uniform(0.2, 2.0, (20, 3)):
        w = _quadratic_extrapolation_weights(dt, dt1, dt2)
        t = np.array([0.0, -dt1, -dt1 - dt2])
        for q in (lambda s: 1 + 0 * s, lambda s: s, lambda s: s**2):
            assert np.dot(w, q(t)) == pytest.approx(q(dt), rel=1e-12, abs=1e-12)
        # Milne's device on y = t^3/6 (y''' = 1): K (y_bdf - y_pred) is the BDF2 error
        y = lambda s: s**3 / 6
        a, c = (1 + 2 * dt / dt1) / (1 + dt / dt1), (dt / dt1) ** 2 / (1 + dt / dt1)
        y_bdf = y(0) + (c * (y(0) - y(-dt1)) + dt * 0.5 * dt**2) / a  # exact slope at the new time
        y_pred = np.dot(w, y(t))
        K = _bdf2_error_weight(dt, dt1, dt2)
        assert K * (y_bdf - y_pred) == pytest.approx(y_bdf - y(dt), rel=1e-9)


def test_bdf2_formation_run_keeps_its_energy_law_and_takes_fewer_steps():
    """The quarter-domain formation run of tests/test_energy.py through the opening, BDF2
    against backward Euler at the same tolerance."""
    kw = dict(set_values={"length": 0.25, "amplitude": 1e-6, "time_rtol": 0.1}, cells=125, t_end=0.02,
              times=(0.0, 0.02), progress=False)
    runs = {o: runner.run("formation", **dict(kw, set_values=dict(kw["set_values"], time_order=o)))
            for o in (1, 2)}
    for o, r in runs.items():
        E = r.series["energy"]
        assert np.diff(E).max() <= 1e-12 * np.abs(E).max(), o
        first, last = r.meta["totals"][0], r.meta["totals"][-1]
        for k in ("gas", "solid"):  # the history term integrates to the last step's change: zero
            assert last[k] == pytest.approx(first[k], rel=0, abs=1e-12), (o, k)
    assert runs[2].meta["stats"]["steps"] < runs[1].meta["stats"]["steps"]


def test_restart_on_switch_takes_a_backward_euler_step_after_a_cell_crosses_j_1():
    sc, p, o, cells, _, _ = scenes.setup("formation", "fig3_1", {"length": 0.25, "amplitude": 1e-6}, 125)
    counts = {}
    for restart in (False, True):
        m = sc.build(sc, sc.domain(cells, o), p, o)
        st = Stepper(m, sc.stepper.replace(restart_on_switch=restart))
        st.run(0.008)
        counts[restart] = st.stats.first_order_steps
    assert counts[False] == 2       # the first two steps only
    assert counts[True] > 10        # every step after a crossing, through the opening

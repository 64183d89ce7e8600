"""The linear stability of a discrete state from the model's own Newton matrix
(cavities.analysis.discrete_stability) on the soft-injection annulus: the growth rates do not
depend on the shift that finds them, a perturbation along a mode is multiplied by the predicted
backward Euler factor 1/(1 - lambda dt) in a converged step of the model, and the undamaged
steady state is stable (docs/model-2d.md, "The damaged annulus's unstable modes")."""
import numpy as np
import pytest

from cavities import scenes
from cavities.analysis import discrete_stability as ds
from cavities.solvers import default_solver
from cavities.stepper import Stepper


def _model(theta, eta, cells=(8, 32)):
    scene, params, options, cells, _, _ = scenes.setup("soft-injection", None, {"Theta": theta, "stabilisation": eta},
                                                       cells, 20.0, None)
    domain = scene.domain(cells, options)
    return scene, options, domain, scene.build(scene, domain, params, options)


def _steady_state(theta, eta=1.0, t=10.0):
    """The state at t (steady to 1e-7 at 8 x 32).  eta = 1, not the model's 100: the tests check
    the tool, and the damaged grid's fastest-growing mode, rate 0.0025 at eta = 1, grows 100 times
    more slowly at 100 (its rate goes as 1/eta, docs/model-2d.md)."""
    scene, options, domain, model = _model(theta, eta)
    stepper = Stepper(model, scene.stepper_options(options), solver=default_solver(dim=2, cells=domain.ncells))
    while stepper.t < t:
        stepper.step(dt_limit=t - stepper.t)
    model.set_time(stepper.t)
    return model


def _converged_step(model, dt, sweeps=8):
    """One backward Euler step of the model from its state, swept to round-off."""
    t = model.time
    model.set_history(1.0)
    model.update_old()
    model.set_time(t + dt, dt)
    for _ in range(sweeps):
        model.sweep(dt, None)
    model.set_time(t + dt)
    return model.get_state()


@pytest.fixture(scope="module")
def damaged():
    return _steady_state(1e-4)   # steady to 1e-7: the step's Jacobian is the state's


def test_the_growth_rates_do_not_depend_on_the_shift_that_finds_them(damaged):
    K, B = ds.split_matrix(damaged)
    # the transient weights sit on the evolved unknowns only: phi (cells) and u (vertices)
    sl = damaged.unknown_slices()
    rows = np.unique(B.nonzero()[0])
    evolved = np.r_[np.arange(sl["phi"].start, sl["phi"].stop), np.arange(sl["u_x"].start, sl["u_y"].stop)]
    np.testing.assert_array_equal(rows, evolved)
    a, b = ds.modes_near(K, B, 1.0, k=4), ds.modes_near(K, B, 4.0, k=4)
    assert a.largest_rate() == pytest.approx(b.largest_rate(), rel=1e-6)   # ARPACK's tolerance 1e-8 on z ~ 1
    # the factors are backward Euler's for those rates
    np.testing.assert_allclose(a.factors, ds.backward_euler_factor(a.rates, 1.0), rtol=1e-12)


def test_a_mode_grows_in_a_step_of_the_model_by_its_predicted_factor(damaged):
    K, B = ds.split_matrix(damaged)
    dt = 2.0
    modes = ds.modes_near(K, B, 1.0 / dt, k=4)
    z = modes.factors[0]
    assert abs(z.imag) < 1e-10 and modes.rates[0].real > 0.0   # a slowly growing, non-oscillating mode
    vec = modes.vectors[:, 0].real
    sl = damaged.unknown_slices()
    base = damaged.get_state()
    eps = 1e-7 / np.max(np.abs(vec))
    kick = dict(base, phi=base["phi"] + eps * vec[sl["phi"]],
                u=base["u"] + eps * np.stack([vec[sl["u_x"]], vec[sl["u_y"]]]))
    damaged.set_state(kick)
    damaged.set_time(0.0)
    after_kick = _converged_step(damaged, dt)
    damaged.set_state(base)
    damaged.set_time(0.0)
    after_base = _converged_step(damaged, dt)
    damaged.set_state(base)
    got = np.concatenate([(after_kick["phi"] - after_base["phi"]), (after_kick["u"] - after_base["u"]).ravel()])
    mode = np.concatenate([vec[sl["phi"]], vec[sl["u_x"]], vec[sl["u_y"]]])
    ratio = got @ mode / (eps * mode @ mode)
    # the step multiplies the mode by z (z - 1 = 0.005 here: the test tells growth from none)
    assert abs(ratio - z.real) < 1e-3 * abs(z.real - 1.0)
    assert np.max(np.abs(got - ratio * eps * mode)) < 1e-5 * np.max(np.abs(got))   # and keeps its shape


def test_the_undamaged_injection_steady_state_is_stable():
    model = _steady_state(1.0)
    K, B = ds.split_matrix(model)
    modes = ds.modes_near(K, B, 1.0, k=6)
    # neutral modes (the displacement patterns no force resists; u moves only with v) at zero,
    # none growing
    assert modes.largest_rate() < 1e-9


def test_the_damaged_edge_mode_is_resisted_by_the_velocity_defect_friction_alone(damaged):
    """The same steady state (the solid at rest, so eta does not enter it) with eta = 1 and 10:
    the growing mode's rate falls tenfold (docs/model-2d.md, "The damaged annulus's unstable
    modes": 1.1/eta at 32 x 128)."""
    rate = {1.0: ds.modes_near(*ds.split_matrix(damaged), 1.0, k=4).largest_rate()}
    *_, stiffer = _model(1e-4, 10.0)
    stiffer.set_state(damaged.get_state())
    stiffer.set_time(damaged.time)
    rate[10.0] = ds.modes_near(*ds.split_matrix(stiffer), 1.0, k=4).largest_rate()
    assert rate[1.0] > 1e-3
    assert rate[1.0] / rate[10.0] == pytest.approx(10.0, rel=0.02)

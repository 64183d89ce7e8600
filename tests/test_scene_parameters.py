"""Each scene's list of the parameters it uses (``Scene.uses``), checked against runs: a listed
parameter changes the results, an unlisted one leaves them bit-identical (or is refused by the
scene's own checks), and ``--set`` refuses an unlisted one before any work."""
import math

import numpy as np
import pytest

from cavities import runner, scenes
from cavities.parameters import ParameterError, Parameters
from cavities.stepper import Stepper

#: small runs of each scene: cells and end time (a few steps past the start-up)
SMALL = {"gas-liquid": (24, 3e-6), "liquid-solid": (24, 2e-3), "rigid-imbibition": (24, 2e-3),
         "rigid-flow": (24, 2e-4), "injection": ((8, 8), 2e-5), "formation": (24, 1e-5), "collapse": (24, 0.05),
         "soft-injection": ((8, 16), 0.05)}
#: scenes checked again with other preset values: the damage on (Theta < 1 lists its cohesion)
OTHER = {"soft-injection, damage on": ("soft-injection", {"Theta": 1e-4})}


def _perturbed(p, name):
    """p with ``name`` moved by a sizeable amount inside its range."""
    v = getattr(p, name)
    allowed = Parameters.__dataclass_fields__[name].metadata["range"]
    for new in (v * 1.3, v * 0.7, v + 0.37, 0.05):
        if allowed.contains(new) and new != v:
            try:
                return p.replace(**{name: new})
            except ParameterError:
                continue
    raise AssertionError(f"no perturbation of {name}")


def _final_state(scene, p, o, cells, t_end):
    """The state after a short run, then after one Newton sweep from a waved state with every
    kind of cell (the solid in tension somewhere, so that damage is on: in the first steps of a
    formation run it is not), and the energy there."""
    p = scene.params_from_options(p, o) if scene.params_from_options else p
    domain = scene.domain(cells, o)
    model = scene.build(scene, domain, p, o)
    stepper = Stepper(model, scene.stepper_options(o))
    stepper.run(t_end)
    state = model.get_state()
    x = np.atleast_2d(np.asarray(domain.centres).T).T[:, 0]
    wave = lambda k: np.sin(2 * np.pi * (3 * x + 0.3 * k))
    for k, name in enumerate(model.fractions):
        state[name] = 0.5 + 0.2 * wave(k)
    if "phi_g" in state and "phi" in state:  # three phases: the gas inside the pores
        state["phi"] = p.phi0 + 0.1 * wave(0)
        state["phi_g"] = 0.4 * state["phi"] + 0.05 * wave(1)
    model.set_state(state)
    model.check_admissible()
    model.update_old()
    model.sweep(1e-6, stepper.solver)
    return {**model.get_state(), **{f"run_{k}": v for k, v in state.items()}}, model.energy()


@pytest.mark.parametrize("name", list(SMALL) + list(OTHER))
def test_a_scene_uses_exactly_the_parameters_it_lists(name):
    name, values = OTHER.get(name, (name, {}))
    cells, t_end = SMALL[name]
    scene, p, o, cells, _, _ = scenes.setup(name, cells=cells, set_values=values)
    used = set(scene.parameters_used(o, p))
    base, e0 = _final_state(scene, p, o, cells, t_end)
    for param in Parameters.__dataclass_fields__:
        q = _perturbed(p, param)
        try:
            state, e = _final_state(scene, q, o, cells, t_end)
        except ParameterError as err:  # refused by the scene's own checks (Q0 != 0 on a periodic domain)
            assert param not in used and param in str(err), (param, err)
            continue
        same = e == e0 and all(np.array_equal(np.asarray(state[k]), np.asarray(base[k])) for k in base)
        assert same != (param in used), f"{name}: {param} {'is listed but changes nothing' if same else 'changes the results but is not listed'}"


def test_set_refuses_a_parameter_the_scene_does_not_use(tmp_path):
    """gas-liquid with --set D=1 used to run, record D = 1 and give bit-identical fields."""
    for values in ({"D": 1.0}, {"kappa_c": 5.0, "Theta": 0.5}):
        with pytest.raises(ParameterError, match=r"not used by scene 'gas-liquid'.*its parameters: Mr, chi_gl"):
            runner.run("gas-liquid", set_values=values, cells=32, out=str(tmp_path / "x"), progress=False)
    assert not (tmp_path / "x").exists()  # before any work
    # L_d is set from Gamma2 by the Fig 2.5 option: say so, and how to set it
    with pytest.raises(ParameterError, match=r"L_d .*L_d_over_Gamma2 = 0.1.*L_d_over_Gamma2=None"):
        scenes.setup("liquid-solid", set_values={"L_d": 1e-6})
    scenes.setup("liquid-solid", set_values={"L_d": 1e-6, "L_d_over_Gamma2": None})
    # Gamma sets all three; allowed where any of them is used
    scenes.setup("liquid-solid", set_values={"Gamma": 3e-4})
    # chi_gl is used by rigid-imbibition only when chi' is derived from it
    with pytest.raises(ParameterError, match="chi_gl is not used"):
        scenes.setup("rigid-imbibition", set_values={"chi_gl": 4.0})
    assert scenes.setup("rigid-imbibition", set_values={"chi_gl": 4.0, "chi_prime": None})[1].chi_gl == 4.0


def test_an_unknown_name_lists_the_close_matches_and_every_parameter():
    with pytest.raises(ParameterError) as err:
        scenes.setup("formation", set_values={"chi_gss": 2})
    text = str(err.value)
    assert "did you mean chi_gs" in text and "its parameters: phi0, phi_star, S0" in text and "its options: length" in text
    assert all(n in text for n in scenes.SCENES["formation"].parameters_used(scenes.setup("formation")[2]))


def test_times_alone_end_the_run_at_the_last_requested_time():
    """rigid-imbibition with --times 0,0.1,0.2 ran to the scene's 0.95 (80 % of the work thrown away)."""
    assert scenes.setup("rigid-imbibition", times=(0.0, 0.1, 0.2))[4] == 0.2
    assert scenes.setup("rigid-imbibition", times=(0.0, 0.1), t_end=0.5)[4] == 0.5  # --t-end still rules
    assert scenes.setup("rigid-imbibition")[4] == 0.95
    r = runner.run("rigid-imbibition", cells=32, times=(0.0, 0.01, 0.02), progress=False)
    assert r.meta["t_reached"] == pytest.approx(0.02) and r.meta["t_end"] == 0.02

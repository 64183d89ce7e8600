"""Validation happens before any work and names the parameter and its range."""
import re
import pytest

from cavities import scenes
from cavities.parameters import PRESETS, ParameterError, Parameters, preset


@pytest.mark.parametrize("name, value, fragment", [
    ("phi0", 1.2, "phi0 = 1.2 is outside the allowed range (0, 1)"),
    ("phi0", 0.0, "phi0 = 0.0 is outside the allowed range (0, 1)"),
    ("S0", 1.0, "S0 = 1.0 is outside the allowed range (0, 1)"),
    ("Theta", 0.0, "Theta = 0.0 is outside the allowed range (0, 1]"),
    ("D", 0.0, "D = 0.0 is outside the allowed range (0, inf]"),
    ("Mr", -1.0, "Mr = -1.0 is outside the allowed range (0, inf]"),
    ("Gamma2", -1e-4, "Gamma2 = -0.0001 is outside the allowed range [0, inf]"),
    ("kappa_c", float("nan"), "kappa_c = nan"),
])
def test_invalid_parameter_is_named_with_its_range(name, value, fragment):
    with pytest.raises(ParameterError, match=fragment.replace("(", r"\(").replace(")", r"\)")
                       .replace("[", r"\[").replace("]", r"\]")):
        Parameters().replace(**{name: value})


def test_gamma_sets_all_three_and_is_the_gas_liquid_combination():
    p = Parameters().replace(Gamma=2e-4)
    assert (p.Gamma1, p.Gamma2, p.Gamma3) == (2e-4, 2e-4, 2e-4)
    assert p.Gamma == pytest.approx(2e-4)  # Gamma_1 + Gamma_2 - Gamma_3 (§2.2.1)


def test_unknown_parameter_and_preset():
    with pytest.raises(ParameterError, match="unknown parameter"):
        Parameters().replace(chi_gst=1.0)
    with pytest.raises(ParameterError, match="unknown preset 'fig9_9'"):
        preset("fig9_9")


def test_presets_are_valid_and_immutable():
    for name in PRESETS:
        p, _ = preset(name)
        with pytest.raises(Exception):
            p.phi0 = 0.3
    # guards a documented value: the thesis's Fig 3.1 caption (S0 = 0.55, D = 2, chi_gs = 3,
    # Gamma_i = 1e-4, kappa_c = 1e-4, L_d = 1e-8, phi0 = 0.5, phi* = 0.02, Theta = 1e-4, Mr = 50,
    # varsigma = 0.1, chi_gl = 3.5, chi_gsl = 0)
    p, opts = preset("fig3_1")
    assert (p.S0, p.D, p.chi_gs, p.Gamma1, p.kappa_c, p.L_d) == (0.55, 2.0, 3.0, 1e-4, 1e-4, 1e-8)
    assert (p.phi0, p.phi_star, p.Theta, p.Mr, p.varsigma, p.chi_gl, p.chi_gsl) == (0.5, 0.02, 1e-4, 50, 0.1, 3.5, 0)


@pytest.mark.parametrize("kwargs, fragment", [
    (dict(cells=4), "cells = 4 is outside the allowed range integer in [8,"),
    (dict(t_end=-1.0), "t_end = -1.0"),
    (dict(set_values={"amplitude": 0.9}), "amplitude = 0.9"),
    (dict(set_values={"noise": 0.1}), "unknown parameter or option 'noise'"),
    (dict(set_values={"tol": 0.5}), "tol = 0.5"),
    # noise that puts the initial gas fraction outside (0, 1) (it used to fail at t = 0, after
    # the logarithms had warned)
    (dict(set_values={"amplitude": 0.5}), "amplitude = 0.5 is outside the allowed range [0, 0.45) for phi_g0 = 0.55"),
    (dict(set_values={"Gamma": "abc"}), "Gamma = 'abc' is outside"),  # named as given, not Gamma1
    (dict(set_values={"D": 1.0}), "D is not used by scene 'gas-liquid'"),
])
def test_scene_setup_rejects_bad_input_before_work(kwargs, fragment):
    with pytest.raises(ParameterError, match=re.escape(fragment)):
        scenes.setup("gas-liquid", **kwargs)


def test_liquid_solid_needs_through_flow():
    with pytest.raises(ParameterError, match="Q0 = 0"):
        from cavities import runner
        runner.run("liquid-solid", set_values={"Q0": 0.0}, cells=16, progress=False)

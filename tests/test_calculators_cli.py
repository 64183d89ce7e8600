"""`cavities stability|reduced|toy|coexistence --json`: the stable JSON interface of issue 3."""
import json
import subprocess
import sys

import pytest

from cavities.analysis import stability, toy
from cavities.parameters import preset


def _cli(*args):
    out = subprocess.run([sys.executable, "-m", "cavities", *args], capture_output=True, text=True)
    return out.returncode, out.stdout, out.stderr


def test_stability_json_matches_the_library_and_the_critical_D():
    code, out, _ = _cli("stability", "--preset", "fig3_1", "--json")
    assert code == 0
    res = json.loads(out)
    assert set(res) == {"k_star", "s_star", "k_a", "k_c", "delta_g", "unstable"}
    assert res["unstable"] and res["delta_g"] == pytest.approx(3.141592653589793 / res["k_star"])
    p, _ = preset("fig3_1")
    assert res["k_star"] == pytest.approx(stability.most_unstable(p)[0], rel=1e-9)
    # below the critical D (1.003 for this set) the homogeneous state is stable
    code, out, _ = _cli("stability", "--preset", "fig3_1", "--set", "D=0.9", "--json")
    assert json.loads(out)["unstable"] is False


def test_reduced_json_has_a_global_minimum_among_its_local_minima():
    code, out, _ = _cli("reduced", "--preset", "fig3_2", "--set", "D=2", "chi_gs=3", "--json")
    assert code == 0
    res = json.loads(out)
    assert res["state"] == "cavity"
    keys = {"state", "R", "phi_g_b", "phi_l_b", "F_T"}
    assert keys <= set(res) and all(keys <= set(m) for m in res["local_minima"])
    assert res["F_T"] == pytest.approx(min(m["F_T"] for m in res["local_minima"]))


def test_toy_json_and_clogging():
    code, out, _ = _cli("toy", "--set", "M=3", "p_ce=0.55", "delta_g0=0.2", "phi0=0.5", "--json")
    res = json.loads(out)
    assert res == pytest.approx(toy.calculate(dict(M=3, p_ce=0.55, delta_g0=0.2, phi0=0.5)))
    assert res["delta_1"] < res["delta_2"]
    code, out, _ = _cli("toy", "--set", "tau=1.6", "--json")
    res = json.loads(out)
    assert res["clogged"] is True and res["omega_c"] > 1


def test_coexistence_json_is_the_plateau_of_the_fig4_2_run():
    """sigma_plat 0.5460 against the run's 0.5464 (docs/collapse.md); no plateau at chi_gs = 0.3."""
    code, out, _ = _cli("coexistence", "--json")
    res = json.loads(out)
    assert code == 0 and res["coexists"] and res["sigma_plat"] == pytest.approx(0.5464, rel=2e-3)
    assert res["uninvaded"]["stress"] == res["sigma_plat"] and res["S_g_bar"] == res["invaded"]["S_g"]
    code, out, _ = _cli("coexistence", "--set", "chi_gs=0.3", "--json")
    assert code == 0 and json.loads(out)["coexists"] is False


@pytest.mark.parametrize("args, name", [(("coexistence", "--set", "D=-1"), "D"),(("stability", "--set", "S0=1.5"), "S0"),
                                        (("reduced", "--set", "phi_g_bar=-1"), "phi_g_bar"),
                                        (("toy", "--set", "delta_g0=2"), "delta_g0"),
                                        (("stability", "--set", "bogus=1"), "bogus")])
def test_bad_input_names_the_parameter(args, name):
    code, out, err = _cli(*args)
    assert code == 2 and name in err and out == ""

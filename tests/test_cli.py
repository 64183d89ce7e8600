"""What a new user meets on the command line: the help, the messages of bad input, where
`figure` and `replot` look, the README's XDMF recipe, and the step statistics' reasons."""
import argparse
import os
import re

import numpy as np
import pytest

from cavities import cli, runner
from cavities.errors import RunFailed
from cavities.results import Result

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
COMMANDS = ("list", "run", "movie", "figure", "replot", "study", "stability", "reduced", "toy", "coexistence")


def _subparsers():
    ap = cli.build_parser()
    action = next(a for a in ap._actions if isinstance(a, argparse._SubParsersAction))
    return ap, action


def test_the_help_lists_every_command_without_markup():
    """`cavities --help` listed 7 of the 9 commands, with RST backticks."""
    ap, action = _subparsers()
    text = ap.format_help()
    assert sorted(action.choices) == sorted(COMMANDS)
    assert all(re.search(rf"^\s+{c}\b", text, re.M) for c in COMMANDS), text
    assert "``" not in text


def test_every_option_of_every_command_says_what_it_does():
    """`run --help` had no text for --preset, --set, --t-end, --times, --out."""
    _, action = _subparsers()
    silent = [f"{name} {a.option_strings or a.dest}" for name, p in action.choices.items()
              for a in p._actions if not isinstance(a, argparse._HelpAction) and not a.help]
    assert not silent, silent
    run = action.choices["run"].format_help()
    assert "comma-separated" in run and "default: ./run" in run and "--overwrite" in run


def _main(capsys, *args):
    code = cli.main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_bad_input_on_the_command_line_gets_a_named_error(capsys, tmp_path):
    code, _, err = _main(capsys, "run", "gas-liquid", "--set", "chi_gss=2", "--out", str(tmp_path / "a"))
    assert code == 2 and "did you mean chi_gs" in err and "its parameters: Mr, chi_gl" in err
    code, _, err = _main(capsys, "run", "gas-liquid", "--set", "Gamma=abc", "--out", str(tmp_path / "a"))
    assert code == 2 and "Gamma = 'abc' is outside the allowed range" in err and "Gamma1" not in err
    code, _, err = _main(capsys, "run", "gas-liquid", "--resume", "--out", str(tmp_path / "a"))
    assert code == 2 and "--resume needs --checkpoint" in err
    code, _, err = _main(capsys, "movie", str(tmp_path / "nonexistent"))
    assert code == 2 and "is not a run's folder" in err and "Traceback" not in err
    runner.run("rigid-imbibition", cells=16, t_end=1e-3, out=str(tmp_path / "1d"), progress=False)
    code, _, err = _main(capsys, "movie", str(tmp_path / "1d"))
    assert code == 2 and "cavities movie needs a 2D run" in err and "--movie" not in err
    assert not (tmp_path / "a").exists()
    # whole-number ranges in full
    code, out, _ = _main(capsys, "list")
    assert code == 0 and "integer in [0, 4294967295]" in out and "e+09" not in out
    assert "parameters it uses (with its preset's options): Mr, chi_gl, Gamma1, Gamma2, Gamma3" in out


def test_figure_and_replot_use_the_repository_figures_from_any_folder(tmp_path, monkeypatch):
    """From another folder `figure fig2_5` recomputed its runs into ./figures/, and `replot
    fig2_4` found no saved runs."""
    monkeypatch.chdir(tmp_path)
    ap, action = _subparsers()
    here = os.path.join(REPO, "figures")
    for command in ("figure", "replot"):
        args = ap.parse_args([command, "fig2_4"])
        assert os.path.samefile(args.out, here), args.out
        assert here in " ".join(action.choices[command].format_help().split())
    assert os.path.isfile(os.path.join(here, "data", "fig2_4", "gas-liquid", "result.json"))  # what replot reads


def test_the_readme_xdmf_recipe_reads_a_2d_run(tmp_path, monkeypatch):
    """`meshio.read` stops on the XDMF time series ("Only supports one grid"); the README's
    recipe (executed here as written, from the run's parent folder) reads every snapshot."""
    text = open(os.path.join(REPO, "README.md")).read()
    recipe = re.search(r"<!--xdmf-recipe-->\s*```python\n(.*?)```", text, re.S).group(1)
    monkeypatch.chdir(tmp_path)
    r = runner.run("gas-liquid", cells=(12, 10), t_end=2e-6, times=(0.0, 1e-6, 2e-6), out="run/gl2d",
                   fmt="xdmf", progress=False)
    scope = {}
    exec(recipe, scope)
    assert scope["k"] == 2 and scope["t"] == pytest.approx(2e-6)
    assert len(scope["points"]) == 13 * 11
    np.testing.assert_array_equal(scope["phi_g"], r["phi_g"][2])


def test_rejections_keep_their_numbers_in_the_message_and_count_by_category(tmp_path):
    """The step statistics count rejections by category, read from the exception class; the
    message keeps the numbers (it used to be masked, 'phi left (#, #)')."""
    with pytest.raises(RunFailed, match=r"phi left \(0, 1\): min -?[\d.e-]+, max 0\.\d+"):
        runner.run("liquid-solid", cells=32, t_end=5.0, set_values={"Q0": 30.0}, out=str(tmp_path), progress=False)
    reasons = Result.load(str(tmp_path)).meta["stats"]["rejection_reasons"]
    assert "phi left (0, 1)" in reasons and not any("#" in k for k in reasons), reasons


def test_a_result_gives_its_geometry_by_name(tmp_path):
    """`Result.load(...)["x_phys"]` raised KeyError (x_phys is geometry, not a field)."""
    runner.run("collapse", cells=24, t_end=20.0, times=(0.0, 20.0), out=str(tmp_path), progress=False)
    back = Result.load(str(tmp_path))
    np.testing.assert_array_equal(back["x_phys"], back.geometry["x_phys"])
    assert back["x_phys"].shape == (2, 24) and back["x_phys"][1, 0] > back.x[0]
    with pytest.raises(KeyError, match="neither a field .* nor geometry"):
        back["nothing"]

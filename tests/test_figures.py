"""Figure regression: each figure's data against stored reference numbers.

The quick (low-resolution) versions run in the default suite; the full versions
are marked ``slow``.  Tolerances: the runs are deterministic (seeded noise,
direct LU), but sweeps stop at a Newton update of 1e-6 and dt adapts to the
sweep count, so a different BLAS/SuperLU build can change the step sequence;
we allow 1e-3 absolute on volume fractions and front positions and 3 % on
RMS differences, well below the differences the figures show (RMS halves
between the Gamma_2 cases; fronts move 0.1 between snapshots)."""
import json
import os

import numpy as np
import pytest

from cavities import figures
from cavities.parameters import ParameterError

HERE = os.path.dirname(__file__)
REPO = os.path.join(HERE, "..")


def _check(summary, ref):
    if "binodal" in ref:
        np.testing.assert_allclose(summary["binodal"], ref["binodal"], atol=1e-12)
        assert summary["final_min"] == pytest.approx(ref["final_min"], abs=1e-3)
        assert summary["final_max"] == pytest.approx(ref["final_max"], abs=1e-3)
    if "rms" in ref:
        assert summary["Gamma2"] == ref["Gamma2"]
        np.testing.assert_allclose(summary["rms"], ref["rms"], rtol=0.03)
        assert all(np.diff(summary["rms"]) > 0)  # RMS falls as Gamma2 falls
    if "front" in ref:
        np.testing.assert_allclose(summary["front"], ref["front"], atol=1e-3)
    if "snapshots" in ref:  # Fig 3.1: same states; count, mean size and packing fraction close
        # The noise (max 1e-10 since 2026-12-18) outgrows a step's round-off by ~1e3, so the
        # pattern does not depend on the summation order (FiPy's own assembly gives the same
        # cavities, sizes to 1e-4; with the old 5e-14 it turned 10 cavities into 9): the same
        # count, the mean size to 2 % and the packing to 5e-4 (a changed step sequence moves
        # them by the time error only).
        for got, want in zip(summary["snapshots"], ref["snapshots"]):
            assert got["state"] == want["state"] and got["count"] == want["count"]
            if want["state"] == "cavities":
                assert np.mean(got["sizes"]) == pytest.approx(np.mean(want["sizes"]), rel=0.02)
                assert got["packing_phi_s"] == pytest.approx(want["packing_phi_s"], abs=5e-4)


@pytest.mark.parametrize("fig_id", ["fig2_4", "fig2_5", "fig2_6"])
def test_quick_figure_matches_reference(fig_id, tmp_path):
    png = figures.make(fig_id, str(tmp_path), quick=True, progress=False)
    assert os.path.getsize(png) > 10_000
    summary = json.load(open(os.path.join(tmp_path, "quick", f"{fig_id}.json")))
    ref = json.load(open(os.path.join(HERE, "reference", f"{fig_id}_quick.json")))
    _check(summary, ref)
    # re-plotting from the saved data alone gives the same numbers
    figures.replot(fig_id, os.path.join(tmp_path, "quick"), quick=True)
    again = json.load(open(os.path.join(tmp_path, "quick", f"{fig_id}.json")))
    assert again == summary


@pytest.mark.slow
@pytest.mark.parametrize("fig_id", ["fig2_4", "fig2_5", "fig2_6", "fig3_1"])
def test_full_figure_matches_published_data(fig_id, tmp_path):
    figures.make(fig_id, str(tmp_path), quick=False, progress=False)
    summary = json.load(open(os.path.join(tmp_path, f"{fig_id}.json")))
    _check(summary, json.load(open(os.path.join(REPO, "figures", f"{fig_id}.json"))))


def test_a_figure_is_also_written_as_vector_files(tmp_path):
    """``formats=("pdf", "svg")`` (``--format pdf svg``): the PNG and, beside it, a PDF and an
    SVG of the same figure; an unknown format stops before any work, naming the allowed ones."""
    png = figures.make("fig2_2", str(tmp_path), quick=True, progress=False, formats=("pdf", "svg"))
    base = os.path.splitext(png)[0]
    assert os.path.getsize(png) > 10_000
    with open(base + ".pdf", "rb") as fh:
        assert fh.read(5) == b"%PDF-"
    with open(base + ".svg") as fh:
        assert "<svg" in fh.read(2000)
    figures.replot("fig2_2", os.path.join(tmp_path, "quick"), quick=True)  # no formats: PNG only
    with pytest.raises(ParameterError, match="format = 'eps' is not allowed; allowed: png, pdf, svg"):
        figures.make("fig2_2", str(tmp_path / "other"), quick=True, progress=False, formats=("eps",))
    assert not os.path.exists(tmp_path / "other")


def test_every_committed_run_is_reused_by_the_cache_rule():
    """Each case of each figure whose run is committed under figures/data/ matches it
    (sweep.settings_match), so a clone re-plots every figure without recomputing (the rigid scene's
    Fig 2.6 run, saved before the discretisation tag was recorded, was recomputed on every clone
    by an earlier rule, rewriting tracked files)."""
    from cavities import sweep
    checked, stale = 0, []
    for fig_id, fig in figures.FIGURES.items():
        if isinstance(fig, figures.AnalyticFigure):
            continue
        for case in fig.cases(False):
            path = os.path.join(REPO, "figures", "data", fig_id, case.name, "result.json")
            if os.path.isfile(path):
                checked += 1
                with open(path) as fh:
                    if not sweep.settings_match(json.load(fh), case):
                        stale.append(f"{fig_id}/{case.name}")
    assert checked > 400 and not stale, stale


def test_an_analytic_figure_made_again_leaves_its_data_files_alone(tmp_path):
    """Fig 2.2's data recomputed (the same up to round-off) keep the files of the first make, so
    runs/chapter2.py on a clone leaves git status clean."""
    figures.make("fig2_2", str(tmp_path))
    data = tmp_path / "data" / "fig2_2"
    stamps = {f: (data / f).stat().st_mtime_ns for f in ("data.npz", "data.json")}
    figures.make("fig2_2", str(tmp_path))
    assert {f: (data / f).stat().st_mtime_ns for f in stamps} == stamps


def test_the_readme_main_job_on_committed_data_rewrites_no_file(tmp_path):
    """runs/chapter2.py (the README's main job) over a copy of the committed Chapter 2 figures
    and data finds every run cached and leaves every file's bytes as they were (so a clone's
    git status stays clean)."""
    import hashlib
    import shutil
    import subprocess
    import sys
    out = tmp_path / "figures"
    for fig_id in figures.CHAPTERS[2]:
        shutil.copytree(os.path.join(REPO, "figures", "data", fig_id), out / "data" / fig_id)
        for ext in ("png", "json"):
            shutil.copy(os.path.join(REPO, "figures", f"{fig_id}.{ext}"), out)
    digest = lambda: {str(p.relative_to(out)): hashlib.sha256(p.read_bytes()).hexdigest()  # noqa: E731
                      for p in sorted(out.rglob("*")) if p.is_file()}
    before = digest()
    proc = subprocess.run([sys.executable, os.path.join(REPO, "runs", "chapter2.py"), "--out", str(out), "--quiet"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    after = digest()
    assert after == before, sorted(k for k in after if after[k] != before.get(k))

"""Shared figure-regression helpers: numbers of a figure's summary against stored JSON."""
import json
import os

import pytest

from cavities import figures

HERE = os.path.dirname(__file__)


def compare_nested(summary, ref, rel, path=""):
    """Every number of ``ref`` (nested dicts/lists) equals ``summary``'s to ``rel``; the rest exactly."""
    if isinstance(ref, dict):
        for k, v in ref.items():
            if k not in ("figure", "caption"):
                compare_nested(summary[k], v, rel, f"{path}.{k}")
    elif isinstance(ref, list):
        assert len(summary) == len(ref), path
        for a, b in zip(summary, ref):
            compare_nested(a, b, rel, path)
    elif isinstance(ref, (int, float)) and not isinstance(ref, bool):
        assert summary == pytest.approx(ref, rel=rel, abs=1e-12), path
    else:
        assert summary == ref, path


def quick_figure_against_reference(fig_id, tmp_path, rel):
    """Make the quick figure, compare with tests/reference/<id>_quick.json, check that a
    re-plot from the saved data gives the same numbers; returns the saved meta."""
    png = figures.make(fig_id, str(tmp_path), quick=True, progress=False)
    assert os.path.getsize(png) > 10_000
    base = os.path.join(tmp_path, "quick")
    summary = json.load(open(os.path.join(base, f"{fig_id}.json")))
    compare_nested(summary, json.load(open(os.path.join(HERE, "reference", f"{fig_id}_quick.json"))), rel)
    meta = json.load(open(os.path.join(base, "data", fig_id, "data.json")))
    figures.replot(fig_id, base, quick=True)
    assert json.load(open(os.path.join(base, f"{fig_id}.json"))) == summary
    return meta


def missing(reason):
    """A reference file, figure data or optional package is missing: skip the test locally, fail
    it under CI (``CAVITIES_CI`` set by .ci/run), where everything the project ships or installs
    must be there, so that a deleted reference cannot turn into a silent skip."""
    if os.environ.get("CAVITIES_CI"):
        pytest.fail(f"under CI: {reason}")
    pytest.skip(reason)

"""docs/figure-numbers.md is the rendering of the committed figures' summaries: a figure re-made
without re-rendering the page (``python -m cavities.figures.numbers --write``) fails here."""
import os

from cavities.figures import numbers


def test_the_figure_numbers_page_is_the_rendering_of_the_committed_figures():
    with open(os.path.join(numbers.REPO, numbers.PAGE)) as fh:
        committed = fh.read()
    assert committed == numbers.render(), "run: python -m cavities.figures.numbers --write"


def test_the_page_changes_when_a_figure_does(tmp_path):
    """The rendering reads the summaries, not a copy of them: a changed number shows."""
    import json
    import shutil
    src = os.path.join(numbers.REPO, "figures")
    for name in os.listdir(src):
        if name.endswith(".json"):
            shutil.copy(os.path.join(src, name), tmp_path / name)
    s = json.load(open(tmp_path / "fig4_2.json"))
    s["delta_1"] = 0.123456
    json.dump(s, open(tmp_path / "fig4_2.json", "w"))
    page = numbers.render(str(tmp_path))
    assert "delta_1 = 0.12346" in page and page != numbers.render()

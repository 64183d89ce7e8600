"""The figures' shared look: colour ramps, state colours and how a figure is written (a PNG,
plus vector files while :func:`vector_formats` is on)."""
from __future__ import annotations

import contextlib
import os

#: vector formats a figure may also be written in (``--format``)
VECTOR_FORMATS = ("pdf", "svg")
_extra_formats = []

#: colours of the reduced model's equilibrium classes (Figs 3.6-3.8, 4.5, 4.6)
COLOURS = {"cavity": "tab:green", "pore-bubble": "goldenrod", "solid-rich": "tab:gray",
           "homogeneous": "tab:blue"}


def shades(n, cmap, lo=0.3):
    """``n`` colours of the matplotlib colour map ``cmap`` from its fraction ``lo`` to its end."""
    import matplotlib.pyplot as plt
    return [plt.get_cmap(cmap)(lo + (1 - lo) * i / max(1, n - 1)) for i in range(n)]


def save(fig, png, tight=True):
    """Write ``fig`` to ``png`` at 150 dpi (and beside it in the formats :func:`vector_formats`
    has switched on) and close it."""
    import matplotlib.pyplot as plt
    if tight:
        fig.tight_layout()
    fig.savefig(png, dpi=150)
    for ext in _extra_formats:
        fig.savefig(os.path.splitext(png)[0] + "." + ext)
    plt.close(fig)


@contextlib.contextmanager
def vector_formats(formats):
    """While on, :func:`save` also writes each figure in ``formats`` (of :data:`VECTOR_FORMATS`)."""
    _extra_formats[:] = list(formats)
    try:
        yield
    finally:
        _extra_formats[:] = []

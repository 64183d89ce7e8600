"""The figures' shared look: colour ramps, state colours and how a PNG is written."""
from __future__ import annotations

#: colours of the reduced model's equilibrium classes (Figs 3.6-3.8, 4.5, 4.6)
COLOURS = {"cavity": "tab:green", "pore-bubble": "goldenrod", "solid-rich": "tab:gray",
           "homogeneous": "tab:blue"}


def shades(n, cmap, lo=0.3):
    """``n`` colours of the matplotlib colour map ``cmap`` from its fraction ``lo`` to its end."""
    import matplotlib.pyplot as plt
    return [plt.get_cmap(cmap)(lo + (1 - lo) * i / max(1, n - 1)) for i in range(n)]


def save(fig, png, tight=True):
    """Write ``fig`` to ``png`` at 150 dpi and close it."""
    import matplotlib.pyplot as plt
    if tight:
        fig.tight_layout()
    fig.savefig(png, dpi=150)
    plt.close(fig)

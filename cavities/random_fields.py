"""Random media: a seeded Gaussian random field evaluated on any mesh (the heterogeneous chi'
of the rigid scenes)."""
from __future__ import annotations

import numpy as np


def random_field(centres, correlation, seed, modes=2000):
    """A seeded Gaussian random field of zero mean, unit variance and correlation
    exp(-r^2 / (2 correlation^2)), evaluated at ``centres`` ((N,) or (N, dim)) as a sum of
    ``modes`` random Fourier modes sqrt(2/modes) cos(k.x + theta), k ~ N(0, 1/correlation^2):
    the same seed gives the same field on every mesh (so a medium can be refined)."""
    x = np.asarray(centres, float)
    x = x[:, None] if x.ndim == 1 else x
    rng = np.random.default_rng(int(seed))
    k = rng.normal(0.0, 1.0 / correlation, size=(modes, x.shape[1]))
    theta = 2.0 * np.pi * rng.random(modes)
    out = np.zeros(len(x))
    for start in range(0, modes, 250):  # in blocks: N x 250 at a time
        sl = slice(start, start + 250)
        out += np.cos(x @ k[sl].T + theta[sl]).sum(axis=1)
    return np.sqrt(2.0 / modes) * out

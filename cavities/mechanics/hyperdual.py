"""Hyper-dual numbers a + b e1 + c e2 + h e1 e2 (e1^2 = e2^2 = 0) on numpy arrays: evaluating a
smooth function at x + e1 dx_m + e2 dx_k gives its value, its first derivatives along m and k and
its second derivative along (m, k), exact to round-off (no truncation error, unlike finite
differences).  The 2D cell's deformation gradient (:func:`cavities.mechanics.cell.deformation`)
is written once with these and differentiated by them.  No FiPy."""
from __future__ import annotations

import numpy as np


class HyperDual:
    __slots__ = ("a", "b", "c", "h")

    def __init__(self, a, b=0.0, c=0.0, h=0.0):
        self.a, self.b, self.c, self.h = a, b, c, h

    @staticmethod
    def lift(x):
        return x if isinstance(x, HyperDual) else HyperDual(x)

    def __add__(self, o):
        o = HyperDual.lift(o)
        return HyperDual(self.a + o.a, self.b + o.b, self.c + o.c, self.h + o.h)

    __radd__ = __add__

    def __neg__(self):
        return HyperDual(-self.a, -self.b, -self.c, -self.h)

    def __sub__(self, o):
        return self + (-HyperDual.lift(o))

    def __rsub__(self, o):
        return HyperDual.lift(o) - self

    def __mul__(self, o):
        o = HyperDual.lift(o)
        return HyperDual(self.a * o.a, self.a * o.b + self.b * o.a, self.a * o.c + self.c * o.a,
                         self.a * o.h + self.b * o.c + self.c * o.b + self.h * o.a)

    __rmul__ = __mul__

    def __truediv__(self, o):
        return self * reciprocal(HyperDual.lift(o))

    def __rtruediv__(self, o):
        return HyperDual.lift(o) * reciprocal(self)


def apply(x, f, df, ddf):
    """f(x) from f, f' and f'' at the real part."""
    return HyperDual(f, df * x.b, df * x.c, df * x.h + ddf * x.b * x.c)


def reciprocal(x):
    inv = 1.0 / x.a
    return apply(x, inv, -inv**2, 2.0 * inv**3)


def sqrt(x):
    r = np.sqrt(x.a)
    return apply(x, r, 0.5 / r, -0.25 / (r * x.a))


def log(x):
    return apply(x, np.log(x.a), 1.0 / x.a, -1.0 / x.a**2)


def tanh(x):
    t = np.tanh(x.a)
    s2 = 1.0 - t * t
    return apply(x, t, s2, -2.0 * t * s2)


def polynomial(x, coefficients):
    """sum_k coefficients[k] x^k (Horner)."""
    out = HyperDual.lift(coefficients[-1] + 0.0 * x.a)
    for c in coefficients[-2::-1]:
        out = out * x + c
    return out


def where(condition, x, y):
    """Elementwise choice by a condition on the real parts."""
    x, y = HyperDual.lift(x), HyperDual.lift(y)
    return HyperDual(*(np.where(condition, p, q) for p, q in ((x.a, y.a), (x.b, y.b), (x.c, y.c), (x.h, y.h))))


def cosh(x):
    return apply(x, np.cosh(x.a), np.sinh(x.a), np.cosh(x.a))


def sinh(x):
    return apply(x, np.sinh(x.a), np.cosh(x.a), np.sinh(x.a))


def even(x, series, far, threshold):
    """f(x) for a function of x >= 0 that is smooth in x but computed through sqrt(x) (cosh sqrt
    x, tanh(sqrt x)/sqrt x, ...): its Taylor ``series`` below ``threshold``, ``far`` above
    (evaluated only where it is finite)."""
    near = x.a < threshold
    safe = where(near, HyperDual(np.ones_like(x.a) * max(threshold, 1.0)), x)
    return where(near, polynomial(x, series), far(safe))


def derivatives(function, y):
    """The value, the gradient and the Hessian of ``function`` (arrays of HyperDuals in, a list of
    HyperDual outputs out) at y (n, ...): (values (outputs, ...), first (outputs, n, ...),
    second (outputs, n, n, ...)), by one evaluation per pair m <= k."""
    y = np.asarray(y, float)
    n = y.shape[0]
    pairs = [(m, k) for m in range(n) for k in range(m, n)]
    shape = (len(pairs),) + (1,) * (y.ndim - 1)
    seeded = []
    for j in range(n):
        b = np.array([float(m == j) for m, _ in pairs]).reshape(shape)
        c = np.array([float(k == j) for _, k in pairs]).reshape(shape)
        seeded.append(HyperDual(np.broadcast_to(y[j], (len(pairs),) + y.shape[1:]), b, c, 0.0))
    out = function(*seeded)
    values = np.stack([np.broadcast_to(o.a, (len(pairs),) + y.shape[1:])[0] for o in out])
    first = np.zeros((len(out), n) + y.shape[1:])
    second = np.zeros((len(out), n, n) + y.shape[1:])
    for p, (m, k) in enumerate(pairs):
        for i, o in enumerate(out):
            h = np.broadcast_to(o.h, (len(pairs),) + y.shape[1:])[p]
            second[i, m, k] = second[i, k, m] = h
            if m == k:
                first[i, m] = np.broadcast_to(o.b, (len(pairs),) + y.shape[1:])[p]
    return values, first, second

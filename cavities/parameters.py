"""The dimensionless groups of thesis §2.1.6 as one validated, immutable record.

Every model, analysis and figure takes a :class:`Parameters`.  Values are checked
when the record is made, so a bad value fails before any mesh or matrix exists,
with an error that names the parameter, the value and the allowed range.

Presets are taken from the figure captions of the thesis; each preset may also
carry *scene options* (noise amplitude, initial gas fraction, ...), which the
scenes validate in the same way (see :mod:`cavities.scenes`).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields
from typing import Any, Dict, Mapping, Tuple


class ParameterError(ValueError):
    """A parameter or option is outside its allowed range (the message says which)."""


@dataclass(frozen=True)
class Range:
    """An interval of allowed values; ``open_lo``/``open_hi`` exclude the ends."""

    lo: float = -math.inf
    hi: float = math.inf
    open_lo: bool = False
    open_hi: bool = False
    integer: bool = False

    def contains(self, value: float) -> bool:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return False
        if not math.isfinite(value):
            return False
        if self.integer and int(value) != value:
            return False
        lo_ok = value > self.lo if self.open_lo else value >= self.lo
        hi_ok = value < self.hi if self.open_hi else value <= self.hi
        return lo_ok and hi_ok

    def __str__(self) -> str:
        lo = "(" if self.open_lo else "["
        hi = ")" if self.open_hi else "]"
        if self.integer:  # whole numbers in full (a seed's 4294967295, not 4.29497e+09)
            end = lambda v: f"{int(v)}" if math.isfinite(v) else f"{v:g}"
            return f"integer in {lo}{end(self.lo)}, {end(self.hi)}{hi}"
        return f"{lo}{self.lo:g}, {self.hi:g}{hi}"


@dataclass(frozen=True)
class Choice:
    """One of a fixed set of values (a scene option such as ``stop``)."""

    values: Tuple[Any, ...]

    def contains(self, value: Any) -> bool:
        return value in self.values

    def __str__(self) -> str:
        return "{" + ", ".join(repr(v) for v in self.values) + "}"


def check(name: str, value: Any, allowed: Range) -> None:
    """Raise :class:`ParameterError` naming ``name`` if ``value`` is outside ``allowed``."""
    if not allowed.contains(value):
        raise ParameterError(f"{name} = {value!r} is outside the allowed range {allowed}")


OPEN_UNIT = Range(0.0, 1.0, open_lo=True, open_hi=True)
POSITIVE = Range(0.0, math.inf, open_lo=True)
NON_NEGATIVE = Range(0.0, math.inf)
REAL = Range()


def _p(default: float, allowed: Range, doc: str):
    return field(default=default, metadata={"range": allowed, "doc": doc})


@dataclass(frozen=True)
class Parameters:
    """Dimensionless groups of the thesis (§2.1.6, §3.1); names follow the thesis symbols."""

    phi0: float = _p(0.5, OPEN_UNIT, "relaxed porosity phi_0")
    phi_star: float = _p(0.02, Range(0.0, 1.0, open_hi=True), "pre-compression |phi*| (3.2)")
    S0: float = _p(0.55, OPEN_UNIT, "initial gas saturation S_0 (3.1)")
    Mr: float = _p(50.0, POSITIVE, "gas/liquid mobility ratio M_r")
    D: float = _p(2.0, POSITIVE, "deformability D = E_mix/G")
    varsigma: float = _p(0.1, NON_NEGATIVE, "Lame ratio varsigma = Lambda/G")
    chi_gs: float = _p(3.0, REAL, "gas-solid interaction chi_gs")
    chi_gl: float = _p(3.5, REAL, "gas-liquid interaction chi_gl")
    chi_gsl: float = _p(0.0, REAL, "ternary interaction chi_gsl")
    Gamma1: float = _p(1e-4, NON_NEGATIVE, "interfacial coefficient Gamma_1")
    Gamma2: float = _p(1e-4, NON_NEGATIVE, "interfacial coefficient Gamma_2")
    Gamma3: float = _p(1e-4, NON_NEGATIVE, "interfacial coefficient Gamma_3")
    kappa_c: float = _p(1e-4, POSITIVE, "cohesion kappa_c = G_c/(E_mix l_d)")
    L_d: float = _p(1e-8, NON_NEGATIVE, "damage length L_d = l_d^2/L^2")
    Theta: float = _p(1e-4, Range(0.0, 1.0, open_lo=True),
                      "residual stiffness Theta of g(d) (2.22b); 1: no tensile degradation")
    Q0: float = _p(0.0, REAL, "imposed through-flow Q_0")

    def __post_init__(self):
        for f in fields(self):
            check(f.name, getattr(self, f.name), f.metadata["range"])
        if self.phi_star >= self.phi0:
            raise ParameterError(
                f"phi_star = {self.phi_star!r} is outside the allowed range [0, phi0) "
                f"= [0, {self.phi0:g}): the pre-compressed porosity phi0 - phi_star must be positive")

    # -- derived groups -------------------------------------------------
    @property
    def Gamma(self) -> float:
        """Gas-liquid interfacial coefficient Gamma = Gamma_1 + Gamma_2 - Gamma_3 (§2.2.1)."""
        return self.Gamma1 + self.Gamma2 - self.Gamma3

    def replace(self, **changes) -> "Parameters":
        """A copy with ``changes``; ``Gamma`` sets Gamma_1 = Gamma_2 = Gamma_3."""
        changes = dict(changes)
        if "Gamma" in changes:
            g = changes.pop("Gamma")
            check("Gamma", g, NON_NEGATIVE)  # named as given, not as the Gamma1 it sets first
            for name in ("Gamma1", "Gamma2", "Gamma3"):
                changes.setdefault(name, g)
        unknown = set(changes) - set(names())
        if unknown:
            raise ParameterError(
                f"unknown parameter(s) {sorted(unknown)}; known: {', '.join(names())}, Gamma")
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> Dict[str, float]:
        return dataclasses.asdict(self)


def names() -> Tuple[str, ...]:
    return tuple(f.name for f in fields(Parameters))


def describe() -> Dict[str, Tuple[str, str, float]]:
    """``{name: (doc, allowed range, default)}`` for ``cavities list``."""
    return {f.name: (f.metadata["doc"], str(f.metadata["range"]), f.default)
            for f in fields(Parameters)}


# ---------------------------------------------------------------------------
# Presets from the figure captions.  Each is (parameter values, scene options).
# Values not in a caption keep the defaults above (those of Fig 3.1); a caption
# silent on a value is noted in docs/thesis-errata.md.
# ---------------------------------------------------------------------------
_FIG3_1 = dict(phi0=0.5, phi_star=0.02, S0=0.55, Theta=1e-4, Mr=50.0, D=2.0, varsigma=0.1,
               chi_gl=3.5, chi_gs=3.0, chi_gsl=0.0, Gamma=1e-4, kappa_c=1e-4, L_d=1e-8, Q0=0.0)

PRESETS: Dict[str, Tuple[Dict[str, float], Dict[str, Any]]] = {
    # Fig 2.4: gas-liquid spinodal decomposition, (2.46)-(2.47).  Gamma_i all equal
    # to Gamma makes Gamma_1 + Gamma_2 - Gamma_3 = Gamma = 2e-4.
    "fig2_4": (dict(Mr=50.0, chi_gl=3.5, Gamma=2e-4), dict(phi_g0=0.55, amplitude=0.01)),
    # Fig 2.5: liquid-solid through-flow; L_d = 0.1 Gamma_2 is applied by the scene
    # (option L_d_over_Gamma2) so that changing Gamma2 keeps the caption's ratio.
    "fig2_5": (dict(phi0=0.5, Q0=0.2, D=2.0, varsigma=0.1, kappa_c=1e-8, Gamma2=1e-4,
                    Theta=1e-4), dict(L_d_over_Gamma2=0.1)),
    # soft-injection (issue 25, not a thesis figure): Fig 2.5's packing in the plane, the tensile
    # degradation off (Theta = 1) for the comparison with the sharp radial solution
    # (analysis/radial.py); --set Theta=1e-4 switches the thesis's damage on
    "soft_injection": (dict(phi0=0.5, D=2.0, varsigma=0.1, kappa_c=1e-8, Gamma2=1e-4, Theta=1.0, Q0=0.0),
                       dict(L_d_over_Gamma2=0.1)),
    # Fig 2.6: rigid imbibition; the caption gives the rescaled groups directly.
    "fig2_6": (dict(phi0=0.5, Q0=0.5, Mr=2.0), dict(chi_prime=5.0, Gamma_prime=1e-4)),
    # 2D rigid scenes with the pressure solved (issue 17, not a thesis figure): Fig 2.6's medium
    # (phi 0.5, chi' 5) without a viscosity contrast, so that a homogeneous front stays round
    # (Gamma' 5e-4: the interface sqrt(Gamma') is 3 cells of the default 128^2 grid)
    "injection": (dict(phi0=0.5, Mr=1.0, Q0=0.0), dict(chi_prime=5.0, Gamma_prime=5e-4)),
    "fig3_1": (dict(_FIG3_1), {}),
    "fig3_2": (dict(_FIG3_1, S0=0.6, Mr=1.0, varsigma=0.0, chi_gl=3.5, chi_gsl=3.5), {}),
    "fig4_2": (dict(phi0=0.5, Theta=1e-4, Mr=1.0, D=0.5, varsigma=0.0, chi_gl=5.0, chi_gs=1.5,
                    chi_gsl=5.0, Gamma=1e-4, kappa_c=1e-4, L_d=1e-8, phi_star=0.0, Q0=0.0),
               dict(Delta_g0=0.18, piston_speed=1e-4)),
}

#: piston positions of the Fig 4.2 snapshots (t = 10, 445, 1045, 1640, 2240 at speed 1e-4):
#: the collapse scene always takes a snapshot there, and Fig 4.2 draws those
FIG4_2_DELTAS = (0.001, 0.0445, 0.1045, 0.164, 0.224)


def preset(name: str) -> Tuple[Parameters, Dict[str, Any]]:
    """The parameters and scene options of a named preset."""
    if name not in PRESETS:
        raise ParameterError(f"unknown preset {name!r}; known presets: {', '.join(PRESETS)}")
    values, options = PRESETS[name]
    return Parameters().replace(**values), dict(options)


def from_mapping(values: Mapping[str, float], base: Parameters | None = None) -> Parameters:
    """Parameters from a mapping (e.g. a saved result's JSON), validated."""
    return (base or Parameters()).replace(**dict(values))

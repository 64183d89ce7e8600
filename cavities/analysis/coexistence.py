"""Three-state coexistence of the stress plateau (thesis §4.1.2-4.1.3, Fig 4.7).

During the plateau of a quasi-static collapse run the domain holds three uniform states side by
side: the uninvaded packing U (liquid-filled, compressed), the invaded region I (gas-rich pore
fluid in a packing) and the cavity C (gas, almost no solid).  Gas and solid are conserved and
the total volume is fixed, so in equilibrium the three states lie on one tangent plane of the
homogeneous free energy per unit current volume f(phi_g, phi_s):

    f_g(U) = f_g(I) = f_g(C) = A,   f_s(U) = f_s(I) = f_s(C) = B,
    f(k) - A phi_g(k) - B phi_s(k) = omega   for k = U, I, C,

nine equations for the six fractions and (A, B, omega).  f is the energy of
:func:`cavities.physics.free_energy_densities` without gradients, with the damage at its local
minimum d(J) (:func:`cavities.physics.damage_local`, the limit L_d -> 0 of (2.38)).  The tangent
plane's slope f_g = Pi_g - Pi_l (2.40) is the gas-liquid exchange potential; f_s is the solid's.

This predicts, from the free energy alone, the plateau stress sigma_plat = -sigma'(U) and the
gas saturation S_g bar of the invaded region: the thermodynamic content of the fits (4.11) and
(4.12) (docs/collapse.md).  The simulations' bulk values agree with it to about 1e-4
(tests/test_collapse_figures.py); the diffuse edges of the invaded region are not part of it.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Optional, Tuple

import numpy as np
from scipy import optimize
from scipy.special import expit, logit

from .. import physics
from ..parameters import Parameters, preset

PHASES = ("uninvaded", "invaded", "cavity")


def free_energy_and_gradient(phi_g, phi_s, p: Parameters):
    """(f, df/dphi_g at fixed phi_s, df/dphi_s at fixed phi_g) of a uniform state: f is the
    mixing (2.20) + elastic (2.22a) + damage (2.23) energy per unit current volume with
    d = d(J) (L_d -> 0).

    It is :func:`cavities.physics.bulk_energy` at d = d(J); its gradient is that of
    :func:`cavities.physics.bulk_energy_derivatives` (the damage term is stationary in d
    there), with phi_s = 1 - phi."""
    phi_g, phi_s = np.asarray(phi_g, float), np.asarray(phi_s, float)
    phi = 1.0 - phi_s
    d = physics.damage_local(phi, p)
    e = physics.bulk_energy_derivatives(phi_g, phi, d, p)
    return physics.bulk_energy(phi_g, phi, d, p), e["phi_g"], -e["phi"]


def free_energy(phi_g, phi_s, p: Parameters):
    """f(phi_g, phi_s) of :func:`free_energy_and_gradient`."""
    return free_energy_and_gradient(phi_g, phi_s, p)[0]


def free_energy_gradient(phi_g, phi_s, p: Parameters):
    """(df/dphi_g, df/dphi_s) of :func:`free_energy_and_gradient`."""
    return free_energy_and_gradient(phi_g, phi_s, p)[1:]


@dataclass(frozen=True)
class State:
    """One uniform state: fractions, gas saturation S_g = phi_g/phi, damage and the effective
    stress as a confining stress (compression positive, like sigma bar)."""
    phi_g: float
    phi_s: float
    S_g: float
    d: float
    stress: float


@dataclass(frozen=True)
class Coexistence:
    """The three coexisting states and the tangent plane (A, B, omega); ``residual`` is the
    largest of the nine equations' residuals."""
    uninvaded: State
    invaded: State
    cavity: State
    A: float
    B: float
    omega: float
    residual: float

    @property
    def sigma_plat(self) -> float:
        """The plateau (confining) stress: -sigma' of the uninvaded packing at the piston."""
        return self.uninvaded.stress

    @property
    def S_g_bar(self) -> float:
        """The gas saturation of the invaded region."""
        return self.invaded.S_g


def _state(phi_g, phi_s, p):
    phi = 1.0 - phi_s
    d = float(physics.damage_local(phi, p))
    return State(float(phi_g), float(phi_s), float(phi_g / phi), d,
                 float(-physics.effective_stress(phi, d, p)))


def _unpack(z):
    """Six unconstrained numbers -> (phi_g, phi_s) of U, I, C, each with 0 < phi_s < 1 and
    0 < phi_g < 1 - phi_s: phi_s = expit(a), S_g = expit(b)."""
    s = expit(z[0::2])
    return (1.0 - s) * expit(z[1::2]), s


def _residual(z, p):
    g, s = _unpack(z)
    f, fg, fs = free_energy_and_gradient(g, s, p)
    A, B = fg[0], fs[0]
    omega = f - A * g - B * s
    return np.concatenate([fg[1:] - A, fs[1:] - B, omega[1:] - omega[0]])


#: where the continuation starts: the fig4_2 preset at chi_gl = 3 and a guess of its states
#: (phi_g, phi_s) of U, I, C, read off a plateau snapshot of that run
ANCHOR = dict(preset="fig4_2", chi_gl=3.0, guess=((0.03, 0.57), (0.44, 0.53), (0.98, 0.0104)))
#: the parameters the continuation moves from the anchor to the target
CONTINUED = ("chi_gl", "chi_gs", "chi_gsl", "D", "varsigma", "phi0", "Theta", "kappa_c")


def _solve(p, z0):
    sol = optimize.root(_residual, z0, args=(p,), method="hybr", tol=1e-13)
    g, s = _unpack(sol.x)
    distinct = min(abs(g[0] - g[1]) + abs(s[0] - s[1]), abs(g[1] - g[2]) + abs(s[1] - s[2])) > 1e-3
    res = float(np.max(np.abs(_residual(sol.x, p))))
    return sol.x, res, bool(distinct and res < 1e-9)


def plateau_coexistence(p: Parameters, steps: int = 40, guess: Optional[Tuple] = None) -> Coexistence:
    """The three-state coexistence (U, I, C) of the tangent-plane equations for ``p``.

    Without ``guess`` (three (phi_g, phi_s) pairs for U, I, C) the solution is continued from
    :data:`ANCHOR` to ``p`` in ``steps`` equal steps of the parameters :data:`CONTINUED`
    (halving a step that fails).  Raises ``RuntimeError`` if no three distinct states solve
    the equations (no plateau: e.g. chi_gl or chi_gs too small for a cavity)."""
    def to_z(pairs):
        pairs = np.array(pairs, float)
        return np.ravel(np.column_stack([logit(pairs[:, 1]), logit(pairs[:, 0] / (1.0 - pairs[:, 1]))]))

    if guess is not None:
        z, res, ok = _solve(p, to_z(guess))
    else:
        base = preset(ANCHOR["preset"])[0].replace(chi_gl=ANCHOR["chi_gl"])
        start = np.array([getattr(base, k) for k in CONTINUED])
        end = np.array([getattr(p, k) for k in CONTINUED])
        along = lambda t: p.replace(**dict(zip(CONTINUED, map(float, start + (end - start) * t))))
        z, res, ok = _solve(along(0.0), to_z(ANCHOR["guess"]))
        t_done, t_step = 0.0, 1.0 / steps
        while ok and t_done < 1.0:
            t = min(1.0, t_done + t_step)
            z_new, res, ok_new = _solve(along(t), z)
            if ok_new:
                z, t_done, t_step = z_new, t, min(2.0 * t_step, 1.0 / steps)
            elif t_step > 1e-4:
                t_step *= 0.5
            else:
                ok = False
    if not ok:
        raise RuntimeError(f"no three-state coexistence found for {p.as_dict()} (residual {res:.1e})")
    g, s = _unpack(z)
    f, fg, fs = free_energy_and_gradient(g, s, p)
    A, B = float(fg[0]), float(fs[0])
    omega = float(f[0] - A * g[0] - B * s[0])
    states = [_state(g[k], s[k], p) for k in range(3)]
    return Coexistence(*states, A=A, B=B, omega=omega, residual=res)


def coexistence_curve(p: Parameters, name: str, values) -> list:
    """:func:`plateau_coexistence` along ``values`` of the parameter ``name`` (others as in
    ``p``), each point continued from the previous one; None where there is none."""
    out, guess = [], None
    for v in values:
        q = p.replace(**{name: float(v)})
        co = None
        for g in ((guess, None) if guess is not None else (None,)):
            try:
                co = plateau_coexistence(q, guess=g)
                break
            except (RuntimeError, ValueError):
                continue
        out.append(co)
        guess = None if co is None else tuple((s.phi_g, s.phi_s) for s in (co.uninvaded, co.invaded, co.cavity))
    return out


def calculate(p: Parameters) -> Dict:
    """``cavities coexistence``: the plateau's numbers as a JSON-able dict (``coexists`` False,
    with the reason, where there is no three-state coexistence)."""
    from dataclasses import asdict
    try:
        c = plateau_coexistence(p)
    except RuntimeError as err:
        return {"coexists": False, "reason": str(err)}
    return {"coexists": True, "sigma_plat": c.sigma_plat, "S_g_bar": c.S_g_bar,
            **{name: asdict(getattr(c, name)) for name in PHASES},
            "A": c.A, "B": c.B, "omega": c.omega, "residual": c.residual}

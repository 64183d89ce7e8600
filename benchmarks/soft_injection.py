"""The soft-injection scene (the 2D solid on an annulus) against the axisymmetric radial solution
(cavities.analysis.radial), by resolution: what each grid costs and what it gains
(docs/model-2d.md, "Radial injection in the plane").

    python benchmarks/soft_injection.py [--cells 8x32 16x64 32x128] [--rate 0.2] [--theta 1 1e-4] [--split-band 0]

For each Theta (1: the damage off, compared with the held inner wall's undamaged solution; < 1:
the damage on, compared with the fully damaged packing's solution with a free edge beyond r = 0.3,
away from the cavity's diffuse edge at 0.23) and each grid: the scene's own step control to its
steady state, Gamma2 = 1e-6 with the damage off (the preset's 1e-4 with it on), and the largest
differences of the radial displacement u, the liquid potential's drop p and the porosity from the
radial solution, with the azimuthal displacement (axisymmetry).  Wall times on one core of this
machine, one run at a time."""
import argparse
import time

import numpy as np

from cavities import runner
from cavities.analysis import radial
from cavities.figures.chapter6 import DAMAGED_BEYOND
from cavities.parameters import Parameters


def _cells(text):
    nr, nt = text.lower().split("x")
    return int(nr), int(nt)


def row(cells, rate, theta, split_band=0.0):
    damaged = theta < 1.0
    set_values = {"rate": rate, "Theta": theta, "split_band": split_band}
    if not damaged:
        set_values["Gamma2"] = 1e-6
    t0 = time.perf_counter()
    r = runner.run("soft-injection", cells=cells, set_values=set_values, progress=False)
    wall = time.perf_counter() - t0
    p, o = Parameters(**r.meta["parameters"]), r.meta["options"]
    ref = radial.solve(p, rate, o["inner_radius"], o["outer_radius"], inner="free" if damaged else "fixed",
                       damaged=damaged)
    x = r.x
    rad = np.hypot(x[:, 0], x[:, 1])
    c, s = x[:, 0] / rad, x[:, 1] / rad
    ux, uy, mu, phi = (r.fields[k][-1] for k in ("u_x", "u_y", "mu_l", "phi"))
    ur, ut = ux * c + uy * s, uy * c - ux * s
    far = rad > (DAMAGED_BEYOND if damaged else 0.0)
    at = ref.at(rad[far])
    outer = np.argmax(rad)
    p_ref = at["p"] - ref.at(np.array([rad[outer]]))["p"][0]
    full = ref.profiles()
    st = r.meta["stats"]
    return dict(cells=f"{cells[0]}x{cells[1]}", theta=theta, split_band=split_band, status=r.meta["status"], t=float(r.t[-1]),
                steps=st["steps"], rejected=st["rejected"], sweeps=st["sweeps"], wall=wall,
                per_sweep=wall / max(st["sweeps"], 1),
                u=float(np.max(np.abs(ur[far] - at["u"]))) / float(np.max(np.abs(full["u"]))),
                p=float(np.max(np.abs((mu - mu[outer])[far] - p_ref))) / float(np.ptp(full["p"])),
                phi=float(np.max(np.abs(phi[far] - at["phi"]))), u_theta=float(np.max(np.abs(ut))))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cells", nargs="+", type=_cells, default=[(8, 32), (16, 64), (32, 128)])
    ap.add_argument("--rate", type=float, default=0.2)
    ap.add_argument("--theta", nargs="+", type=float, default=[1.0, 1e-4])
    ap.add_argument("--split-band", type=float, default=0.0,
                    help="the split's C2 blend (docs/model-2d.md, 'Newton at the split's switch'); 0: sharp")
    args = ap.parse_args(argv)
    print(f"soft-injection at q = {args.rate:g} (preset soft_injection: phi0 0.5, D 2, varsigma 0.1), "
          f"split_band {args.split_band:g}")
    print("| Theta | cells | status | t | steps | rejected | sweeps | wall s | s/sweep | max|du|/max u | "
          "max|dp|/range p | max|dphi| | max|u_theta| |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for theta in args.theta:
        for cells in args.cells:
            w = row(cells, args.rate, theta, args.split_band)
            print(f"| {w['theta']:g} | {w['cells']} | {w['status']} | {w['t']:.3g} | {w['steps']} | {w['rejected']} | "
                  f"{w['sweeps']} | {w['wall']:.1f} | {w['per_sweep']:.3f} | {w['u']:.2e} | {w['p']:.2e} | "
                  f"{w['phi']:.2e} | {w['u_theta']:.1e} |", flush=True)


if __name__ == "__main__":
    main()

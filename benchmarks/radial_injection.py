"""Reference values of steady radial injection into a soft annulus (cavities.analysis.radial, the
axisymmetric sharp-interface large-deformation solution; docs/model-2d.md, "Radial injection"),
for the comparison with the 2D phase-field model (issue 25, part 2.3): the rates 0.02 to 0.5 at
D = 2 and 0.5, varsigma = 0.1 and 0, phi0 = 0.5, the annulus 0.2 <= R <= 1, the inner wall free
(a cavity opens) or holding the solid, and the largest rate with a steady state.

    python benchmarks/radial_injection.py [--rates 0.02 0.05 0.1 0.2 0.5] [--inner 0.2] [--outer 1]

Columns: r_edge (the packing's inner edge: the cavity's radius when free), phi at the edge and
at the outlet, the largest displacement, the pressure at the edge (p = 0 at the outlet), the
hoop stress at the edge, the radius inside which J > 1 (the volumetric part is tensile there;
the hoop stretch r/R exceeds 1 everywhere but at the outlet), and the solve time."""
import argparse
import time

import numpy as np

from cavities.analysis import radial
from cavities.parameters import Parameters


def table(rates, a, b):
    print(f"annulus {a:g} <= R <= {b:g}, phi0 = 0.5, undamaged (Theta = 1), no edge tension")
    print("| D | varsigma | inner | rate | r_edge | phi edge | phi outlet | max u | p edge | sigma_t edge "
          "| J > 1 for r < | s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for D in (2.0, 0.5):
        for vs in (0.1, 0.0):
            params = Parameters().replace(phi0=0.5, D=D, varsigma=vs)
            for inner in ("free", "fixed"):
                for q in rates:
                    t0 = time.perf_counter()
                    sol = radial.solve(params, q, a, b, inner=inner)
                    wall = time.perf_counter() - t0
                    prof = sol.profiles(4001)
                    tensile = prof["r"][prof["J"] > 1.0]
                    j_edge = f"{tensile.max():.4f}" if tensile.size else "-"
                    print(f"| {D:g} | {vs:g} | {inner} | {q:g} | {sol.edge:.5f} | {prof['phi'][0]:.5f} | "
                          f"{prof['phi'][-1]:.5f} | {np.max(np.abs(prof['u'])):.5f} | {prof['p'][0]:.5f} | "
                          f"{prof['sigma_t'][0]:.5f} | {j_edge} | {wall:.2f} |")
    print("\nlargest rate with a steady state (the outlet clogs, phi -> 0 at r = b; to 1e-5)")
    print("| D | varsigma | inner | q_max | s |")
    print("|---|---|---|---|---|")
    for D in (2.0, 0.5):
        for vs in (0.1, 0.0):
            params = Parameters().replace(phi0=0.5, D=D, varsigma=vs)
            for inner in ("free", "fixed"):
                t0 = time.perf_counter()
                q = radial.largest_rate(params, a, b, inner=inner, rel=1e-5)
                print(f"| {D:g} | {vs:g} | {inner} | {q:.5f} | {time.perf_counter() - t0:.1f} |")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rates", type=float, nargs="+", default=[0.02, 0.05, 0.1, 0.2, 0.5])
    ap.add_argument("--inner", type=float, default=0.2)
    ap.add_argument("--outer", type=float, default=1.0)
    args = ap.parse_args()
    table(args.rates, args.inner, args.outer)

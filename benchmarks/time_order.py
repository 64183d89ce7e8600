"""Convergence in time of backward Euler and BDF2 at fixed steps, by self-convergence:
the difference between the runs at dt and dt/2, and its ratio to the next halving (the order
is log2 of that ratio).

    python benchmarks/time_order.py [--cells 200] [--halvings 4]

Scenes: rigid imbibition (the Fig 2.6 saturation profile at t = 0.1), the through-flow
compression (the Fig 2.5 porosity at t = 0.2, in its transient) and gas-liquid separation
(phi_g at t = 2e-4, through the spinodal stage).  The piston-mapped collapse scene (Fig 4.2)
has backward Euler only.
"""
import argparse

import numpy as np

from cavities import scenes
from cavities.stepper import Snapshots, Stepper

CASES = [("rigid-imbibition", "S_g", 0.1, 2e-3), ("liquid-solid", "phi", 0.2, 4e-3),
         ("gas-liquid", "phi_g", 2e-4, 4e-6)]


def final(scene, field, t_end, dt, order, cells):
    sc, p, o, cells, _, _ = scenes.setup(scene, None, None, cells)
    m = sc.build(sc, sc.domain(cells, o), p, o)
    st = Stepper(m, sc.stepper.replace(dt0=dt, dt_max=dt, grow=1.0, time_order=order, tol=1e-10,
                                       max_sweeps=20, time_rtol=None))
    snaps = Snapshots([t_end])
    st.run(t_end, [snaps])
    return np.array(snaps.fields[field][-1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", type=int, default=200)
    ap.add_argument("--halvings", type=int, default=4)
    a = ap.parse_args(argv)
    print("| scene (field, t) | time_order | dt | max difference to dt/2 | ratio | order |")
    print("|---|---|---|---|---|---|")
    for scene, field, t_end, dt0 in CASES:
        for order in (1, 2):
            runs = [final(scene, field, t_end, dt0 / 2**i, order, a.cells) for i in range(a.halvings + 1)]
            diffs = [float(np.max(np.abs(runs[i] - runs[i + 1]))) for i in range(a.halvings)]
            for i, d in enumerate(diffs):
                ratio = diffs[i - 1] / d if i else float("nan")
                print(f"| {scene} ({field}, {t_end:g}) | {order} | {dt0 / 2**i:.3g} | {d:.3e} | {ratio:.2f} | "
                      f"{np.log2(ratio):.2f} |", flush=True)


if __name__ == "__main__":
    main()

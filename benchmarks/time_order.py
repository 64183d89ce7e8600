"""Convergence in time of backward Euler and BDF2 at fixed steps, by self-convergence: the
difference between the runs at dt and dt/2, and its ratio to the next halving (the order is
log2 of that ratio).

    python benchmarks/time_order.py [--cells 200] [--halvings 4] [--scenes NAME ...]

Cases (at the scene's default parameters):

* rigid imbibition: the Fig 2.6 saturation profile S_g at t = 0.1 (max over cells);
* liquid-solid: the Fig 2.5 porosity at t = 0.2, in its transient (max over cells);
* gas-liquid: phi_g at t = 2e-4, through the spinodal stage (max over cells);
* collapse: the Fig 4.2 run on its plateau, phi_g at t = 1500 (delta = 0.15; max over
  cells), fixed steps from t = 1000 (delta = 0.1), 500 cells (the default; coarser meshes
  take more sweeps); collapse-plateau: the same runs' piston stress sigma bar = -sigma(x* = 0),
  whose time error is below the run-to-run scatter of 2e-6-2e-5 (quasi-static: the
  coexistence sets it).

Fixed steps: no time-error control, dt_max = dt, no cut after hard sweeps (easy/hard sweep
limits above max_sweeps), Newton to 1e-10, so a run takes t_end/dt steps; a step that does
not converge is retried at dt/2 and the next grows back to dt (the steps and rejections are
printed).  BDF2 starts with one backward Euler step.
"""
import argparse

import numpy as np

from cavities import fipy_fast, scenes
from cavities.stepper import Stepper
from cavities.trackers import Snapshots

CASES = {
    "rigid-imbibition": ("rigid-imbibition", "S_g", 0.0, 0.1, 1e-3, None, None),
    "liquid-solid": ("liquid-solid", "phi", 0.0, 0.2, 4e-3, None, None),
    "gas-liquid": ("gas-liquid", "phi_g", 0.0, 2e-4, 4e-6, None, None),
    "collapse": ("collapse", "phi_g", 1000.0, 1500.0, 50.0, 500, None),
    "collapse-plateau": ("collapse", "sigma", 1000.0, 1500.0, 50.0, 500, lambda f: -f[0]),
}


def final(scene, field, t_start, t_end, dt, order, cells, reduce=None):
    """The field at t_end after fixed steps dt from t_start (reached with the scene's own
    adaptive steps, the same in every run: the collapse's start-up relaxation takes steps of
    1e-5)."""
    sc, p, o, cells, _, _ = scenes.setup(scene, None, None, cells)
    m = sc.build(sc, sc.domain(cells, o), p, o)
    t0 = 0.0
    if t_start > 0:
        start = Stepper(m, sc.stepper_options(o))
        start.run(t_start)
        t0 = start.t
    opts = sc.stepper.replace(dt0=dt, dt_max=dt, grow=2.0, time_order=order, tol=1e-10, max_sweeps=20,
                              easy_sweeps=21, hard_sweeps=21, time_rtol=None)
    st = Stepper(m, opts)
    st.t = t0
    m.set_time(t0)
    snaps = Snapshots([t_end])
    st.run(t_end, [snaps])
    value = np.array(snaps.fields[field][-1])
    return (value if reduce is None else np.atleast_1d(reduce(value))), f"{st.stats.steps} ({st.stats.rejected})"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", type=int, default=200)
    ap.add_argument("--halvings", type=int, default=4)
    ap.add_argument("--scenes", nargs="*", default=list(CASES), choices=list(CASES))
    a = ap.parse_args(argv)
    fipy_fast.from_environment()
    print("| scene (quantity, t) | time_order | dt | steps (rejected) | difference to dt/2 | ratio | order |")
    print("|---|---|---|---|---|---|---|")
    for name in a.scenes:
        scene, field, t_start, t_end, dt0, cells, reduce = CASES[name]
        span = f"{t_start:g} -> {t_end:g}" if t_start else f"{t_end:g}"
        label = f"{scene} ({'piston ' if reduce else ''}{field}, {span})"
        for order in (1, 2):
            runs = [final(scene, field, t_start, t_end, dt0 / 2**i, order, cells or a.cells, reduce)
                    for i in range(a.halvings + 1)]
            diffs = [float(np.max(np.abs(runs[i][0] - runs[i + 1][0]))) for i in range(a.halvings)]
            for i, d in enumerate(diffs):
                ratio = diffs[i - 1] / d if i else float("nan")
                print(f"| {label} | {order} | {dt0 / 2**i:.3g} | {runs[i][1]} | {d:.3e} | {ratio:.2f} | "
                      f"{np.log2(ratio):.2f} |", flush=True)


if __name__ == "__main__":
    main()

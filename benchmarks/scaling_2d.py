"""Cost of a 2D sweep against the grid size, for each linear solver: the gas-liquid scene
(2.46)-(2.47) on n x n periodic grids, the same number of fixed steps from the scene's noise,
printing wall time per step and per sweep, sweeps per step, the peak memory of the process
that ran it, and the growth exponent of the cost per sweep in N = n^2.

    python benchmarks/scaling_2d.py [--sizes 32 64 128] [--steps 6] [--solvers lu lu-symmetric]
    python benchmarks/scaling_2d.py --scene liquid-solid [--sizes 32 64 128]

``--scene liquid-solid``: the 2D solid (docs/model-2d.md, "The solid in 2D") on an n x n strip,
periodic in y, Fig 2.5's through-flow from the uniform packing at dt = 1e-4 with sqrt(Gamma2) two
cells wide, solved by the model's own LU of the extended Newton system (--solvers ignored).

Each (size, solver) runs in a fresh process (so its peak RSS is its own) at dt = 2e-7 (the
spinodal stage: the Newton sweeps of a step are those of the coarsening runs), Gamma such that
sqrt(Gamma) spans 2 cells at every size."""
import argparse
import json
import subprocess
import sys

import numpy as np

CHILD = r"""
import json, resource, sys, time
import numpy as np
from cavities.fipy_env import import_fipy_cleanly
import_fipy_cleanly()
from cavities import fipy_fast, scenes
from cavities.solvers import default_solver
from cavities.stepper import Stepper
n, steps, name, scene_name = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3], sys.argv[4]
fipy_fast.from_environment()
dx = 1.0 / n
if scene_name == "gas-liquid":
    scene, p, o, cells, _, _ = scenes.setup("gas-liquid", cells=(n, n), set_values={"Gamma": (2 * dx) ** 2})
    dt = 2e-7
else:  # the 2D solid on an n x n strip (periodic in y), its own LU of the extended Newton system
    scene, p, o, cells, _, _ = scenes.setup("liquid-solid", cells=(n, n), set_values={"Gamma2": (2 * dx) ** 2})
    dt = 1e-4
domain = scene.domain(cells, o)
model = scene.build(scene, domain, p, o)
st = Stepper(model, scene.stepper_options(o).replace(dt0=dt, dt_max=dt, time_rtol=None, grow=1.0,
                                                     max_change=1.0),
             solver=default_solver(dim=2, name=name) if scene_name == "gas-liquid" else None)
st.step()  # the first step (assembly caches) is not timed
sweeps0, t0 = st.stats.sweeps, time.perf_counter()
for _ in range(steps):
    st.step()
wall = time.perf_counter() - t0
print(json.dumps(dict(n=n, solver=name if scene_name == "gas-liquid" else "own LU", wall_per_step=wall / steps, sweeps=(st.stats.sweeps - sweeps0) / steps,
                      wall_per_sweep=wall / (st.stats.sweeps - sweeps0),
                      peak_rss_mib=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0)))
"""


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[32, 64, 128])
    ap.add_argument("--steps", type=int, default=6)
    ap.add_argument("--solvers", nargs="+", default=["lu", "lu-symmetric", "schur-amg"])
    ap.add_argument("--scene", choices=("gas-liquid", "liquid-solid"), default="gas-liquid",
                    help="liquid-solid: the 2D solid on an n x n strip with its own LU (--solvers ignored)")
    args = ap.parse_args(argv)
    if args.scene == "liquid-solid":
        args.solvers = ["own LU"]
    rows = []
    for name in args.solvers:
        for n in args.sizes:
            out = subprocess.run([sys.executable, "-c", CHILD, str(n), str(args.steps), name, args.scene],
                                 capture_output=True, text=True, check=True).stdout
            rows.append(json.loads(out.strip().splitlines()[-1]))
            r = rows[-1]
            print(f"{name:13s} {n:4d}^2  {r['wall_per_step']:8.3f} s/step  {r['sweeps']:4.1f} sweeps/step  "
                  f"{r['wall_per_sweep']:8.3f} s/sweep  {r['peak_rss_mib']:7.0f} MiB", flush=True)
    print("\ngrowth of the cost per sweep, wall ~ N^e (N = n^2), between successive sizes:")
    for name in args.solvers:
        rs = [r for r in rows if r["solver"] == name]
        e = [np.log(b["wall_per_sweep"] / a["wall_per_sweep"]) / np.log((b["n"] / a["n"]) ** 2)
             for a, b in zip(rs, rs[1:])]
        print(f"{name:13s} " + "  ".join(f"{a['n']}->{b['n']}: {x:.2f}" for a, b, x in zip(rs, rs[1:], e)))


if __name__ == "__main__":
    main()

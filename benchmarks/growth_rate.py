"""Growth-rate accuracy of the formation scene's linear stage against the linear stability
analysis, per time integrator and tolerance, with its cost.

    python benchmarks/growth_rate.py [--cells 500] [--orders 1 2] [--time-rtol 0.1 0.05 ...]

Fig 3.1's parameters with noise amplitude 1e-7 (linear to t = 2e-3); rates of the modes
within 10 % of the fastest (of the noise's 100) between t = 1.6e-3 and 2e-3, against the
semi-discrete dispersion relation (stability.measured_growth_rates).  Prints one row per
setting: mean and largest relative error, accepted steps, sweeps, wall time.
"""
import argparse
import time

import numpy as np

from cavities import runner
from cavities.analysis.stability import measured_growth_rates
from cavities.parameters import from_mapping

TIMES = (0.0, 1.6e-3, 1.8e-3, 2e-3)


def measure(order, rtol, cells):
    t0 = time.perf_counter()
    r = runner.run("formation", set_values={"amplitude": 1e-7, "time_order": order, "time_rtol": rtol},
                   cells=cells, t_end=TIMES[-1], times=TIMES, progress=False)
    wall = time.perf_counter() - t0
    g = measured_growth_rates(r["phi_g"][1:], r.t[1:], from_mapping(r.meta["parameters"]), max_mode=100)
    err = np.abs(g["error"])
    s = r.meta["stats"]
    return err.mean(), err.max(), s["steps"], s["sweeps"], wall


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", type=int, default=500)
    ap.add_argument("--orders", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--time-rtol", type=float, nargs="+", default=[0.1, 0.05, 0.025, 0.0125, 0.008])
    a = ap.parse_args(argv)
    print("| time_order | time_rtol | mean error | max error | steps | sweeps | wall (s) |")
    print("|---|---|---|---|---|---|---|")
    for order in a.orders:
        for rtol in a.time_rtol:
            mean, worst, steps, sweeps, wall = measure(order, rtol, a.cells)
            print(f"| {order} | {rtol:g} | {100 * mean:.2f} % | {100 * worst:.2f} % | {steps} | {sweeps} | {wall:.1f} |",
                  flush=True)


if __name__ == "__main__":
    main()

"""A reference for the cost of benchmarks/pfhub_bm1.py: PFHub 1a with a pseudo-spectral,
linearly stabilised semi-implicit scheme in plain numpy (not our method; docs/performance.md,
"PFHub 1a", uses it to say how much slower the FiPy split-equation Newton solve is, and why):

    c^_{n+1} = [c^_n - dt M k^2 (f'(c_n) - A c_n)^] / [1 + dt M k^2 (A + kappa k^2)],

one FFT pair per step, no Newton and no linear solve; A = 1 >= max|f''|/2 on [0.3, 0.7] keeps the
energy from rising at any step size.  First order in time, so its steps are set by accuracy:
dt = min(dt_max, 0.02 t) after t = 0.5 (0.01 before).

    python benchmarks/pfhub_spectral.py [--dt-max 1] [--t-end 10000]

Prints F at t = 1, 10, 100, 1000, 10000 (F with spectral derivatives: not our discrete energy),
the steps and the wall time."""
import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__))))

from pfhub_bm1 import KAPPA, MOBILITY, REPORT_TIMES, SIDE, free_energy, initial_condition  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", type=int, default=200)
    ap.add_argument("--t-end", type=float, default=10000.0)
    ap.add_argument("--dt-max", type=float, default=1.0)
    ap.add_argument("--stabiliser", type=float, default=1.0, help="A of the scheme")
    args = ap.parse_args(argv)
    n, h = args.cells, SIDE / args.cells
    x = (np.arange(n) + 0.5) * h
    X, Y = np.meshgrid(x, x, indexing="xy")
    c = initial_condition(X, Y)
    k = 2 * np.pi * np.fft.fftfreq(n, d=h)
    kx, ky = np.meshgrid(k, k, indexing="xy")
    k2 = kx ** 2 + ky ** 2

    def energy(c):
        ch = np.fft.fft2(c)
        gx, gy = np.real(np.fft.ifft2(1j * kx * ch)), np.real(np.fft.ifft2(1j * ky * ch))
        return float(np.sum(free_energy(c)[0] + 0.5 * KAPPA * (gx ** 2 + gy ** 2)) * h * h)

    t, steps, A = 0.0, 0, args.stabiliser
    report, F0, rose = {}, energy(c), False
    pending = [s for s in REPORT_TIMES if s <= args.t_end]
    wall = time.perf_counter()
    F_prev = F0
    while t < args.t_end * (1 - 1e-12):
        dt = 0.01 if t < 0.5 else min(args.dt_max, 0.02 * t)
        if pending and t + dt > pending[0]:
            dt = pending[0] - t
        ch = np.fft.fft2(c)
        rhs = ch - dt * MOBILITY * k2 * np.fft.fft2(free_energy(c)[1] - A * c)
        c = np.real(np.fft.ifft2(rhs / (1 + dt * MOBILITY * k2 * (A + KAPPA * k2))))
        t += dt
        steps += 1
        if pending and abs(t - pending[0]) < 1e-9 * pending[0]:
            F = energy(c)
            rose |= F > F_prev * (1 + 1e-12)
            F_prev = F
            report[pending.pop(0)] = F
    wall = time.perf_counter() - wall
    print(f"pseudo-spectral semi-implicit PFHub 1a, {n}^2, dt_max {args.dt_max:g}: {steps} steps, {wall:.1f} s")
    print(f"F(0) = {F0:.3f}; " + "; ".join(f"F({s:g}) = {v:.3f}" for s, v in report.items()))
    print(f"mean c {np.mean(c):.14f} (start {np.mean(initial_condition(X, Y)):.14f}); "
          f"F rose between reported times: {rose}")


if __name__ == "__main__":
    main()

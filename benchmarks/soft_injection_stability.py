"""The linear stability of the damaged soft-injection steady state, by grid and by the
velocity-defect friction eta (the model's ``stabilisation``), from the model's own Newton matrix
(cavities.analysis.discrete_stability; docs/model-2d.md, "The damaged annulus's unstable modes").

    python benchmarks/soft_injection_stability.py [--cells 16x64 24x96 32x128] [--eta 100] [--eta-cells 32x128 --etas 0.1 10 100] [--gamma2 1e-4]

For each grid: the run to t = 4.4 with dt_max = 0.1 (axisymmetric and steady to the scene's
rate 1e-5 there: the growing modes start from round-off), then the modes nearest the shifts 1
and 2 (backward Euler's factors at dt = 1 and 0.5).  Per grid and eta: the largest growth rate
lambda, backward Euler's factor 1/(1 - lambda dt) at the scene's dt_max = 1, the azimuthal number m
of the mode's u_theta on the ring where it peaks (against the ring's cell count), that ring's
radius, and lambda * eta.  The steady state does not depend on eta (the solid is at rest), so
the other eta reuse it."""
import argparse
import time

import numpy as np

from cavities import fipy_fast, scenes
from cavities.analysis import discrete_stability as ds
from cavities.models import LiquidSolid2DModel
from cavities.solvers import default_solver
from cavities.stepper import Stepper


def _cells(text):
    nr, nt = text.lower().split("x")
    return int(nr), int(nt)


def build(cells, eta, theta, gamma2=None):
    over = {"Theta": theta, "stabilisation": eta, **({"Gamma2": gamma2} if gamma2 is not None else {})}
    scene, params, options, cells, _, _ = scenes.setup("soft-injection", None, over, cells, 20.0, None)
    domain = scene.domain(cells, options)
    return scene, options, domain, scene.build(scene, domain, params, options)


def steady(cells, theta, t_end, dt_max, gamma2=None):
    scene, options, domain, model = build(cells, 1.0, theta, gamma2)
    stepper = Stepper(model, scene.stepper_options(options).replace(dt_max=dt_max),
                      solver=default_solver(dim=2, cells=domain.ncells))
    while stepper.t < t_end * (1 - 1e-12):
        stepper.step(dt_limit=t_end - stepper.t)
    return model.get_state(), stepper.stats


def azimuthal_mode(model, vec):
    """(m, ring cells, ring radius) of the mode's u_theta on the vertex ring where it peaks."""
    g, sl = model.grid, model.unknown_slices()
    x, y = np.asarray(g.vertex_positions).T
    r, th = np.hypot(x, y), np.arctan2(y, x)
    ut = (vec[sl["u_y"]] * x - vec[sl["u_x"]] * y) / r
    rings = np.unique(np.round(r, 9))
    peak = rings[int(np.argmax([np.max(np.abs(ut[np.isclose(r, R)])) for R in rings]))]
    on = np.isclose(r, peak)
    spectrum = np.abs(np.fft.rfft(ut[on][np.argsort(th[on])]))
    return int(np.argmax(spectrum)), int(on.sum()), float(peak)


def row(cells, eta, state, theta, k, gamma2=None):
    _, _, _, model = build(cells, eta, theta, gamma2)
    model.set_state(state)
    model.set_time(0.0)
    model._update_cells()
    t0 = time.perf_counter()
    K, B = ds.split_matrix(model)
    found = [ds.modes_near(K, B, shift, k=k) for shift in (1.0, 2.0)]
    rates = np.concatenate([f.rates for f in found])
    vectors = np.hstack([f.vectors for f in found])
    i = int(np.argmax(rates.real))
    lam = float(rates[i].real)
    v = vectors[:, i].real if np.abs(vectors[:, i].real).max() >= np.abs(vectors[:, i].imag).max() else vectors[:, i].imag
    m, n_ring, radius = azimuthal_mode(model, v)
    return dict(cells=f"{cells[0]}x{cells[1]}", eta=eta, rate=lam, imag=float(abs(rates[i].imag)),
                factor=float(abs(ds.backward_euler_factor(lam, 1.0))), m=m, ring=n_ring, radius=radius,
                wall=time.perf_counter() - t0)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cells", nargs="+", type=_cells, default=[(16, 64), (24, 96), (32, 128)])
    ap.add_argument("--eta", type=float, default=LiquidSolid2DModel.STABILISATION,
                    help="the friction of the grids of --cells (default: the model's, 100)")
    ap.add_argument("--eta-cells", type=_cells, default=(32, 128), help="the grid of the --etas rows")
    ap.add_argument("--etas", nargs="*", type=float, default=[0.1, 10.0, 100.0])
    ap.add_argument("--theta", type=float, default=1e-4)
    ap.add_argument("--gamma2", type=float, default=None,
                    help="the interface's Gamma2 (default the preset's 1e-4, with L_d = 0.1 Gamma2)")
    ap.add_argument("--t-end", type=float, default=4.4)
    ap.add_argument("--dt-max", type=float, default=0.1)
    ap.add_argument("-k", type=int, default=6, help="modes per shift")
    args = ap.parse_args(argv)
    fipy_fast.from_environment()
    gamma = "the preset's" if args.gamma2 is None else f"{args.gamma2:g}"
    print(f"soft-injection, Theta {args.theta:g}, Gamma2 {gamma}, steady state at t = {args.t_end:g} (dt_max {args.dt_max:g})")
    print("| cells | eta | largest lambda | |Im| | BE factor at dt 1 | m (of ring cells) | cells per wavelength "
          "| ring r | lambda * eta | eig s |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    jobs = [(c, args.eta) for c in args.cells] + [(args.eta_cells, e) for e in args.etas]
    states = {}
    for cells, eta in jobs:
        if cells not in states:
            states[cells] = steady(cells, args.theta, args.t_end, args.dt_max, args.gamma2)[0]
        w = row(cells, eta, states[cells], args.theta, args.k, args.gamma2)
        print(f"| {w['cells']} | {w['eta']:g} | {w['rate']:.4g} | {w['imag']:.1e} | {w['factor']:.3g} | "
              f"{w['m']} (of {w['ring']}) | {w['ring'] / max(w['m'], 1):.2f} | {w['radius']:.3f} | "
              f"{w['rate'] * w['eta']:.3g} | {w['wall']:.0f} |", flush=True)


if __name__ == "__main__":
    main()

"""The 2D liquid-solid model against the 1D one it reduces to (docs/model-2d.md, "The solid in 2D"):
Fig 2.5's through-flow compression on N cells (1D) and on an N x 3 strip periodic in y (2D).

    python benchmarks/solid_2d.py [--sizes 40 200 500] [--t-same 0.01] [--t-scene 2] [--scene-sizes 100 500]
    python benchmarks/solid_2d.py --sizes --scene-sizes --split-bands 0 1e-3 1e-2 [--band-size 500] [--factorisations every-sweep reuse]

Table 1, "same steps": both models on one schedule (dt0 = 1e-5 growing by 1.5 to 2e-4 whatever the
sweeps, tol 1e-11) to --t-same, Gamma2 = 1e-4: wall times side by side, the largest difference in
phi, and the largest |u_y|.  Table 2, "scene settings": `cavities run liquid-solid` with its own
step control (adaptive, tol 1e-6) to --t-scene, 1D against the strip: wall time, steps, rejected
steps.  Table 3, "split band" (with --split-bands): the strip of --band-size cells at the scene's
settings to --t-scene for each `split_band` (the C2 blend of the tension/compression split,
docs/model-2d.md, "Newton at the split's switch") and each `factorisation` (new LU factors every
sweep, or reused while the sweeps contract: docs/performance.md, "Reusing the solid's factors")
against the 1D run: cost, and the largest difference in phi from the 1D run at the end.  Wall times on one core of this machine; the runs
of a row take turns."""
import argparse
import time

import numpy as np

from cavities import domains, fipy_fast, scenes
from cavities.models import LiquidSolid2DModel, LiquidSolidModel
from cavities.errors import RunFailed
from cavities.stepper import Stepper, StepperOptions


def _pair(n, t_end, options_for, kinds=("1D", "2D"), **set_values):
    sc, params, options, *_ = scenes.setup("liquid-solid", cells=n, set_values=set_values)
    out = {}
    for name, domain, model_class in (("1D", domains.Bounded1D(n), LiquidSolidModel),
                                      ("2D", domains.Strip2D((n, 3)), LiquidSolid2DModel)):
        if name not in kinds:
            continue
        model = model_class(domain, params, options, np.full(domain.ncells, params.phi0))
        stepper = Stepper(model, options_for(sc, options))
        t0 = time.perf_counter()
        failed = None
        try:
            stepper.run(t_end)
        except RunFailed as err:
            failed = f"failed at t = {stepper.t:.4g}: {str(err).split(': ', 1)[-1]}"
        out[name] = dict(model=model, stats=stepper.stats, wall=time.perf_counter() - t0, failed=failed)
    return out


def same_steps(sizes, t_end):
    schedule = lambda sc, o: StepperOptions(dt0=1e-5, dt_max=2e-4, grow=1.5, easy_sweeps=1000, hard_sweeps=1000,
                                            tol=1e-11, max_sweeps=60)
    print(f"same steps to t = {t_end:g} (Gamma2 = 1e-4, tol 1e-11)")
    print("| N | 1D s | N x 3 s | ratio | steps (1D, 2D) | rejected (1D, 2D) | max abs phi diff | max abs u_y |")
    print("|---|---|---|---|---|---|---|---|")
    for n in sizes:
        r = _pair(n, t_end, schedule)
        one, two = r["1D"]["model"], r["2D"]["model"]
        diff = np.max(np.abs(np.asarray(two.phi.value).reshape(3, n) - np.asarray(one.phi.value)))
        print(f"| {n} | {r['1D']['wall']:.2f} | {r['2D']['wall']:.2f} | {r['2D']['wall'] / r['1D']['wall']:.1f} | "
              f"{r['1D']['stats'].steps}, {r['2D']['stats'].steps} | {r['1D']['stats'].rejected}, "
              f"{r['2D']['stats'].rejected} | {diff:.1e} | {np.max(np.abs(two.u[1])):.1e} |")


def scene_settings(sizes, t_end):
    print(f"\nscene settings to t = {t_end:g} (liquid-solid's adaptive steps, tol 1e-6)")
    print("| cells | wall s | steps | rejected | sweeps | volume mismatch | status |")
    print("|---|---|---|---|---|---|---|")
    for n in sizes:
        r = _pair(n, t_end, lambda sc, o: sc.stepper_options(o))
        for name, cells in (("1D", f"{n}"), ("2D", f"{n}x3")):
            s, model = r[name]["stats"], r[name]["model"]
            mismatch = f"{model.volume_mismatch():.1e}" if name == "2D" else "-"
            print(f"| {cells} | {r[name]['wall']:.1f} | {s.steps} | {s.rejected} | {s.sweeps} | {mismatch} | "
                  f"{r[name]['failed'] or 'complete'} |")


def split_bands(n, t_end, bands, factorisations=("every-sweep",)):
    print(f"\nsplit band: the {n} x 3 strip at the scene's settings to t = {t_end:g} against the 1D run")
    print("| split_band | factorisation | wall s | steps | rejected (why) | sweeps | factorisations | max abs phi - phi_1D "
          "| volume mismatch | status |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    why = lambda stats: ", ".join(f"{k} {v}" for k, v in sorted(stats.reasons.items())) or "-"
    settings = lambda sc, o: sc.stepper_options(o)
    ref = _pair(n, t_end, settings, kinds=("1D",))["1D"]
    phi_1d = np.asarray(ref["model"].phi.value)
    s = ref["stats"]
    print(f"| (1D, {n} cells) | every sweep | {ref['wall']:.1f} | {s.steps} | {s.rejected} ({why(s)}) | {s.sweeps} | "
          f"{s.sweeps} | - | - | {ref['failed'] or 'complete'} |")
    for band in bands:
        for f in factorisations:
            r = _pair(n, t_end, settings, kinds=("2D",), split_band=band, factorisation=f)["2D"]
            s, model = r["stats"], r["model"]
            diff = np.abs(np.asarray(model.phi.value).reshape(3, n) - phi_1d).max()
            print(f"| {band:g} | {f} | {r['wall']:.1f} | {s.steps} | {s.rejected} ({why(s)}) | {s.sweeps} | "
                  f"{model.factor_counts['factorisations']} | {diff:.1e} | {model.volume_mismatch():.1e} | "
                  f"{r['failed'] or 'complete'} |", flush=True)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=[40, 200, 500])
    ap.add_argument("--t-same", type=float, default=0.01)
    ap.add_argument("--t-scene", type=float, default=2.0)
    ap.add_argument("--scene-sizes", type=int, nargs="*", default=[100])
    ap.add_argument("--split-bands", type=float, nargs="*", default=[])
    ap.add_argument("--band-size", type=int, default=500)
    ap.add_argument("--factorisations", nargs="+", default=["every-sweep"], choices=("every-sweep", "reuse"))
    args = ap.parse_args()
    fipy_fast.from_environment()  # as the runner does: FiPy's faster builds (CAVITIES_FIPY=stock for FiPy's own)
    if args.sizes:
        same_steps(args.sizes, args.t_same)
    if args.scene_sizes:
        scene_settings(args.scene_sizes, args.t_scene)
    if args.split_bands:
        split_bands(args.band_size, args.t_scene, args.split_bands, args.factorisations)

"""Cost of one Newton sweep (matrix assembly + LU solve) per scene and resolution.

    python benchmarks/sweep_cost.py [--cells 100,500,1000,2000] [--repeat 10] [--stock]

``--stock`` adds a row per scene with FiPy's own code for comparison: the faster builds
off (:func:`cavities.fipy_fast.stock`: every term built once per coupled variable, cell
terms through operator variables, FiPy's face-term builds, constraint expressions and value
handling) and FiPy's own SciPy matrix (a CSR sum per ``addAt`` and per term) instead of
:class:`cavities.fipy_fast.LinearLUSolver`'s triplet matrix.  Each entry is the median of
``--repeat`` sweeps.
"""
import argparse
import contextlib
import os
import statistics
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
os.environ.setdefault("OMP_NUM_THREADS", "1")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cells", default="100,500,1000,2000")
    ap.add_argument("--repeat", type=int, default=10)
    ap.add_argument("--stock", action="store_true", help="also time FiPy's stock coupled assembly")
    args = ap.parse_args()
    from cavities.fipy_env import import_fipy_cleanly
    import_fipy_cleanly()
    from cavities import fipy_fast, scenes
    from cavities.solvers import default_solver
    fipy_fast.from_environment()

    print("| scene | unknowns | " + " | ".join(f"N={n} [ms/sweep]" for n in args.cells.split(",")) + " |")
    print("|---|---|" + "---|" * len(args.cells.split(",")))
    for name, sparse in ((s, sp) for s in scenes.SCENES for sp in ((True, False) if args.stock else (True,))):
        row = []
        for n in (int(c) for c in args.cells.split(",")):
            sc, p, o, cells, _, _ = scenes.setup(name, cells=n)
            with contextlib.nullcontext() if sparse else fipy_fast.stock():
                m = sc.build(sc, sc.domain(cells, o), p, dict(o, sparse_assembly=sparse))
                solver = default_solver(stock=not sparse)
                m.update_old()
                m.sweep(1e-7, solver)
                times = []
                for _ in range(args.repeat):
                    t0 = time.perf_counter()
                    m.sweep(1e-7, solver)
                    times.append(time.perf_counter() - t0)
            row.append(f"{1e3 * statistics.median(times):.1f}")  # the median: robust to a busy machine
        label = name if sparse else f"{name} (stock assembly)"
        print(f"| {label} | {', '.join(m.variables)} | " + " | ".join(row) + " |", flush=True)


if __name__ == "__main__":
    main()

"""Linear solvers for the 2D solid's Newton system (docs/model-2d.md, "Cost and solvers" of the
solid): the extended system of `LiquidSolid2DModel` (FiPy's phi, mu_p, d block and the model's mu,
face-velocity and displacement blocks) captured after a few steps of Fig 2.5's through-flow on an
n x n strip, then solved by each candidate.

    python benchmarks/solid_preconditioners.py [--sizes 32 64] [--steps 3]

Candidates: sparse LU (COLAMD with partial pivoting; the minimum degree on A^T + A with diagonal
pivots the model uses from 8 cells across), and GMRES (restart 100, to 1e-10 of the right-hand
side) preconditioned by an incomplete LU (scipy's spilu over drop tolerances and fill factors), of the whole system.  For each: setup and solve seconds, entries of the factors, Krylov iterations, and the residual
reached.  One process, one core; prints a markdown table."""
import argparse
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from cavities import fipy_fast, linalg, scenes
from cavities.stepper import Stepper


def capture(n, steps):
    """(M, rhs) of the last sweep after ``steps`` steps at dt = 1e-4 from the uniform packing."""
    sc, p, o, cells, _, _ = scenes.setup("liquid-solid", cells=(n, n), set_values={"Gamma2": (2.0 / n) ** 2})
    model = sc.build(sc, sc.domain(cells, o), p, o)
    st = Stepper(model, sc.stepper_options(o).replace(dt0=1e-4, dt_max=1e-4, time_rtol=None, grow=1.0, max_change=1.0))
    for _ in range(steps):
        st.step()
    M, rhs, _ = model._last_system
    return M.tocsc(), rhs


def _row(name, setup, solve, nnz, its, res):
    return f"| {name} | {setup:.2f} | {solve:.2f} | {nnz / 1e6:.2f} | {its} | {res:.1e} |"


def direct(M, rhs, name, factor):
    t0 = time.perf_counter()
    lu = factor(M)
    t1 = time.perf_counter()
    x = lu.solve(rhs)
    t2 = time.perf_counter()
    nnz = lu.L.nnz + lu.U.nnz if hasattr(lu, "L") else float("nan")
    return _row(name, t1 - t0, t2 - t1, nnz, "-", np.linalg.norm(rhs - M @ x) / np.linalg.norm(rhs))


def ilu_gmres(M, rhs, drop_tol, fill, maxiter=600):
    name = f"ILU(drop {drop_tol:g}, fill {fill:g}) + GMRES"
    t0 = time.perf_counter()
    try:
        ilu = spla.spilu(M, drop_tol=drop_tol, fill_factor=fill)
    except RuntimeError as err:
        return f"| {name} | factor failed: {err} | | | | |"
    t1 = time.perf_counter()
    P = spla.LinearOperator(M.shape, ilu.solve)
    its = [0]
    x, info = spla.gmres(M, rhs, M=P, rtol=1e-10, atol=0.0, restart=100, maxiter=maxiter // 100 + 1,
                         callback=lambda _: its.__setitem__(0, its[0] + 1), callback_type="pr_norm")
    t2 = time.perf_counter()
    res = np.linalg.norm(rhs - M @ x) / np.linalg.norm(rhs)
    return _row(name + ("" if info == 0 else " (not converged)"), t1 - t0, t2 - t1,
                ilu.L.nnz + ilu.U.nnz, its[0], res)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[32, 64])
    ap.add_argument("--steps", type=int, default=3)
    ap.add_argument("--drop-tols", type=float, nargs="+", default=[1e-3, 1e-4, 1e-5])
    ap.add_argument("--fills", type=float, nargs="+", default=[5, 10, 20])
    args = ap.parse_args(argv)
    fipy_fast.from_environment()
    for n in args.sizes:
        M, rhs = capture(n, args.steps)
        print(f"\n{n}^2 strip: {M.shape[0]} unknowns, {M.nnz} non-zeros")
        print("| solver | setup s | solve s | factor entries (1e6) | iterations | relative residual |")
        print("|---|---|---|---|---|---|")
        print(direct(M, rhs, "LU, COLAMD", spla.splu), flush=True)
        print(direct(M, rhs, "LU, minimum degree on A^T + A", linalg.symmetric_order_lu), flush=True)
        for fill in args.fills:
            for tol in args.drop_tols:
                print(ilu_gmres(M, rhs, tol, fill), flush=True)


if __name__ == "__main__":
    main()

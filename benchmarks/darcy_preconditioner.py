"""Does an AMG-preconditioned Krylov solver pay on the three-field Darcy system (S_g, mu, p) of
the injection scene?  Runs the scene with LU, keeps the linear systems of a few of its sweeps
(before the front forms, in the middle, at the end), and for each prints:

- the pressure block alone, -div(lambda grad p): CG preconditioned by pyamg's smoothed
  aggregation, iterations to 1e-10;
- the whole system, mu eliminated exactly (its block is diagonal), GMRES (rtol 1e-10) with a
  block upper-triangular preconditioner: one SA V-cycle for the pressure block, the factored
  Cahn-Hilliard preconditioner of ``--solver schur-amg`` for the saturation block; iterations
  and wall time against SuperLU's on the same reduced system.

    python benchmarks/darcy_preconditioner.py [--cells 64] [--t-end 0.1]

(docs/model-2d.md, "Rigid flow with the pressure solved": why the Darcy scenes stay on LU.)"""
import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", type=int, default=64)
    ap.add_argument("--t-end", type=float, default=0.1)
    args = ap.parse_args(argv)
    from cavities.fipy_env import import_fipy_cleanly
    import_fipy_cleanly()
    import pyamg
    import scipy.sparse as sp
    from scipy.sparse.linalg import LinearOperator, gmres, splu
    from cavities import runner
    from cavities.fipy_fast import SymmetricOrderLUSolver
    from cavities.linalg import factored_cahn_hilliard_preconditioner

    systems = []

    class Capture(SymmetricOrderLUSolver):
        def _solve_(self, L, x, b):
            systems.append((sp.csr_matrix(L.matrix.tocsr() if hasattr(L, "matrix") else L), b.copy(), x.copy()))
            return super()._solve_(L, x, b)

    r = runner.run("injection", cells=(args.cells, args.cells), t_end=args.t_end, solver=Capture(), progress=False)
    n_all = len(systems)
    picks = sorted({5, 6, n_all // 2, n_all // 2 + 1, n_all - 2, n_all - 1})
    print(f"injection {args.cells}^2 to t = {r.t[-1]:g}: {n_all} linear solves; systems {picks}\n")
    print(f"{'system':>6} {'p alone: SA-CG its':>19} {'GMRES its':>10} {'GMRES s':>8} {'LU s':>6} {'max |x - x_LU|':>15}")
    for k in picks:
        A, b, x0 = systems[k]
        n = A.shape[0] // 3
        blk = lambda i, j: A[i * n:(i + 1) * n, j * n:(j + 1) * n]
        Ass, Asm, Asp, Ams, W = blk(0, 0), blk(0, 1), blk(0, 2), blk(1, 0), blk(1, 1).diagonal()
        Aps, Apm, App = blk(2, 0), blk(2, 1), blk(2, 2).tocsr()
        Wi = sp.diags(1.0 / W)
        K = sp.bmat([[Ass - Asm @ Wi @ Ams, Asp], [Aps - Apm @ Wi @ Ams, App]]).tocsr()
        rhs = np.concatenate([b[:n] - Asm @ (b[n:2 * n] / W), b[2 * n:] - Apm @ (b[n:2 * n] / W)])
        residuals = []
        sign = 1.0 if App.diagonal().mean() > 0 else -1.0  # FiPy's diffusion rows are negative definite
        pyamg.smoothed_aggregation_solver(sign * App, symmetry="symmetric", max_coarse=500).solve(
            np.random.default_rng(0).random(n), tol=1e-10, accel="cg", residuals=residuals)
        t0 = time.perf_counter()
        hp = pyamg.smoothed_aggregation_solver(App, symmetry="symmetric", max_coarse=500)
        E1, E2 = factored_cahn_hilliard_preconditioner(Ass, Asm, Ams, W)
        h1, h2 = (pyamg.smoothed_aggregation_solver(E, symmetry="symmetric", max_coarse=500) for E in (E1, E2))

        def apply(res):
            p = hp.solve(res[n:], maxiter=1, tol=1e-30)
            s = h2.solve(W * h1.solve(res[:n] - Asp @ p, maxiter=1, tol=1e-30), maxiter=1, tol=1e-30)
            return np.concatenate([s, p])

        its = [0]
        sol, info = gmres(K, rhs, x0=np.concatenate([x0[:n], x0[2 * n:]]), M=LinearOperator(K.shape, matvec=apply),
                          rtol=1e-10, atol=0.0, restart=100, maxiter=4, callback_type="pr_norm",
                          callback=lambda _: its.__setitem__(0, its[0] + 1))
        t_gmres = time.perf_counter() - t0
        t0 = time.perf_counter()
        ref = splu(K.tocsc()).solve(rhs)
        t_lu = time.perf_counter() - t0
        flag = "" if info == 0 else " (not converged)"
        print(f"{k:6d} {len(residuals) - 1:19d} {its[0]:10d} {t_gmres:8.2f} {t_lu:6.2f} "
              f"{np.abs(sol - ref).max() / np.abs(ref).max():15.1e}{flag}", flush=True)


if __name__ == "__main__":
    main()

"""Benchmark: static solve of the default femto design against grid size, and the cost of one
Newton iteration relative to one sparse LU factorization of the same grid's Jacobian (from a
cold start P = 1, and warm-started as inside the static load balance).

    python benchmarks/bench_reynolds_static.py [--repeats 3] [--grids 81x67 161x133 ...] [--blas-threads N]

Prints a table and writes bench_reynolds_static.json beside this script. Times are medians over
the repeats, all measured in this one run. ``--blas-threads`` sets OPENBLAS_NUM_THREADS before
numpy loads (SuperLU's dense kernels run in BLAS; on a shared, busy machine one thread is faster).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

if "--blas-threads" in sys.argv[:-1]:  # must happen before numpy is imported
    os.environ["OPENBLAS_NUM_THREADS"] = sys.argv[sys.argv.index("--blas-threads") + 1]

import numpy as np  # noqa: E402

from fmus.airbearing.reynolds import (AirBearing, Attitude, OperatingConditions, StaticSolver,  # noqa: E402
                                      load_design, static_targets)

GRAM_LOAD = 24.5e-3


def median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def bench_grid(design, cond, grid, repeats):
    targets = static_targets(design, GRAM_LOAD)

    def static():
        return StaticSolver(AirBearing(design, cond, grid=grid)).solve(targets)

    t_static, st = median_time(static, repeats)
    bearing = AirBearing(design, cond, grid=grid)
    att = st.attitude
    H_face, H_cell, _ = bearing.spacing_fields(att)
    P = st.pressure.P.ravel()
    t_asm, (R, J) = median_time(lambda: bearing.residual_jacobian(P, H_face, H_cell), 5 * repeats)
    t_fac, lu = median_time(lambda: bearing.factorize(J), 5 * repeats)
    t_sol, _ = median_time(lambda: lu.solve(R), 5 * repeats)

    def cold():
        return bearing.solve(att, P0=np.ones(bearing.shape))

    t_cold, sol = median_time(cold, repeats)
    per_iter = t_cold / sol.newton_iterations
    nudged = Attitude(att.flying_height + 0.2e-9, att.pitch + 2e-6, att.roll + 1e-6)

    def warm():  # a Broyden-like step: warm start from the static solution
        return bearing.solve(nudged, P0=st.pressure.P)

    t_warm, wsol = median_time(warm, repeats)
    return {
        "grid": list(grid), "unknowns": bearing.n_unknowns, "jacobian_nnz": int(J.nnz),
        "lu_fill_nnz": lu.nnz,
        "static_solve_s": t_static, "broyden_iterations": st.iterations, "pressure_solves": st.pressure_solves,
        "flying_height_nm": att.flying_height * 1e9, "pitch_urad": att.pitch * 1e6, "roll_urad": att.roll * 1e6,
        "assembly_s": t_asm, "factorization_s": t_fac, "back_substitution_s": t_sol,
        "cold_pressure_solve_s": t_cold, "cold_newton_iterations": sol.newton_iterations,
        "newton_iteration_s": per_iter, "newton_iteration_over_factorization": per_iter / t_fac,
        "warm_pressure_solve_s": t_warm, "warm_newton_iterations": wsol.newton_iterations,
        "warm_newton_iteration_over_factorization": t_warm / wsol.newton_iterations / t_fac,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--grids", nargs="+", default=["81x67", "121x101", "161x133", "241x201", "321x265"])
    ap.add_argument("--blas-threads", default=None, help="OPENBLAS_NUM_THREADS for this run")
    args = ap.parse_args()
    grids = [tuple(int(v) for v in g.lower().split("x")) for g in args.grids]
    design, cond = load_design(), OperatingConditions()
    rows = [bench_grid(design, cond, g, args.repeats) for g in grids]
    print(f"{'grid':>9} {'unknowns':>8} {'static s':>9} {'solves':>6} {'FH nm':>8} {'asm ms':>7} {'LU ms':>7} "
          f"{'solve ms':>8} {'Newton it ms':>12} {'it/LU':>6} {'warm it/LU':>10}")
    for r in rows:
        print(f"{r['grid'][0]:>4}x{r['grid'][1]:<4} {r['unknowns']:>8} {r['static_solve_s']:>9.3f} "
              f"{r['pressure_solves']:>6} {r['flying_height_nm']:>8.3f} {r['assembly_s'] * 1e3:>7.2f} "
              f"{r['factorization_s'] * 1e3:>7.2f} {r['back_substitution_s'] * 1e3:>8.2f} "
              f"{r['newton_iteration_s'] * 1e3:>12.2f} {r['newton_iteration_over_factorization']:>6.2f} "
              f"{r['warm_newton_iteration_over_factorization']:>10.2f}")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    result = {"benchmark": "reynolds_static", "design": design.name, "repeats": args.repeats,
              "python": platform.python_version(), "machine": platform.machine(), "cpus": os.cpu_count(),
              "openblas_threads": os.environ.get("OPENBLAS_NUM_THREADS", "default"),
              "load_average_1min_at_end": load, "results": rows}
    suffix = f"_blas{args.blas_threads}" if args.blas_threads else ""
    out = Path(__file__).with_name(Path(__file__).stem + suffix + ".json")
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()

"""Benchmark: the sparse LU of the time-discrete bearing Jacobian under other fill-reducing orders and in
single precision, against the shipped one (SuperLU, minimum degree on J^T + J, double precision).

    python benchmarks/bench_sparse_lu.py [--grid 101 81] [--repeats 30] [--out FILE]

The Jacobian is that of one 1-us BDF2 sub-step at the static attitude of the default femto design (the
FMU's default grid unless ``--grid``; the static equilibrium with the HDI forces, as in
bench_reynolds_dynamic.py). For each variant: the fill of L + U, the median time of one
factorization (5 repeats) and of one triangular-solve pair (``--repeats``), and the relative residual of
a solve, |J x - b| / |b|, which shows what single precision costs in accuracy. Orders: minimum degree on
J^T + J (the shipped order, taken from reynolds._FillOrder), COLAMD, minimum degree on J^T J, and a
geometric nested dissection of the interior grid (separators by bisection of the longer side, leaf blocks of about
``leaf`` nodes). Every variant is factorized as the shipped one is: J permuted symmetrically into the
order, SuperLU's NATURAL order with diagonal pivoting and panels of reynolds.PANEL_SIZE. Run with
OPENBLAS_NUM_THREADS=1 (SuperLU's dense kernels call BLAS). Writes results/sparse_lu.json by default.
"""
from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from pathlib import Path

import numpy as np
import scipy.sparse.linalg as spla

from bench_bearing_landing import flying_equilibrium
from fmus.airbearing.reynolds import OperatingConditions, load_design
from fmus.airbearing.reynolds.dynamic import FilmBearing, TransientBearing
from fmus.airbearing.reynolds.hdi import HdiModel
from fmus.airbearing.reynolds.reynolds import PANEL_SIZE, TimeTerm, _FillOrder


def jacobian(grid: tuple[int, int]):
    """(bearing, J, R) of one 1-us BDF2 sub-step at the static attitude, the steady pressure as the iterate."""
    design = load_design()
    bearing = FilmBearing(design, OperatingConditions(), grid=grid)
    eq = flying_equilibrium(TransientBearing(bearing, HdiModel(design, bearing.cells)))
    P = eq.P.ravel()
    Hf, Hc, _ = bearing.spacing_fields(eq.attitude)
    term = TimeTerm(bearing.sigma, 1.5 / (bearing.conditions.omega * 1e-6), (P * Hc.ravel()).reshape(bearing.shape))
    R, J = bearing.residual_jacobian(P, Hf, Hc, term)
    return bearing, J, R


def nested_dissection(bearing, leaf: int) -> np.ndarray:
    """A geometric nested-dissection order of the unknowns: halve the longer side of a block of interior
    nodes, order the two halves (recursively) before the separating grid line, down to ``leaf`` nodes."""
    nx, ny = bearing.shape
    index = -np.ones(bearing.shape, dtype=np.int64)
    index[bearing.unknown] = np.arange(int(bearing.unknown.sum()))
    order: list[np.ndarray] = []

    def split(i0, i1, j0, j1):
        if (i1 - i0) * (j1 - j0) <= leaf:
            order.append(index[i0:i1, j0:j1].ravel())
        elif i1 - i0 >= j1 - j0:
            m = (i0 + i1) // 2
            split(i0, m, j0, j1)
            split(m + 1, i1, j0, j1)
            order.append(index[m, j0:j1])
        else:
            m = (j0 + j1) // 2
            split(i0, i1, j0, m)
            split(i0, i1, m + 1, j1)
            order.append(index[i0:i1, m])

    split(1, nx - 1, 1, ny - 1)
    perm = np.concatenate(order)
    perm = perm[perm >= 0]
    if not np.array_equal(np.sort(perm), np.arange(index.max() + 1)):
        raise RuntimeError("nested_dissection: the order is not a permutation of the unknowns")
    return perm


def superlu_order(J, spec: str) -> np.ndarray:
    return np.argsort(spla.splu(J, permc_spec=spec, options={"SymmetricMode": True}).perm_c)


def measure(J, R, perm: np.ndarray, dtype, repeats: int) -> dict:
    J_ordered, R_ordered = J[perm][:, perm].tocsc(), R[perm]
    Jp = J_ordered.astype(dtype)
    b = np.ascontiguousarray(R_ordered).astype(dtype)

    def factorize():
        return spla.splu(Jp, permc_spec="NATURAL", options={"SymmetricMode": True}, panel_size=PANEL_SIZE)

    factor_times, solve_times = [], []
    for _ in range(5):
        t0 = time.perf_counter()
        lu = factorize()
        factor_times.append(time.perf_counter() - t0)
    for _ in range(repeats):
        t0 = time.perf_counter()
        x = lu.solve(b)
        solve_times.append(time.perf_counter() - t0)
    residual = float(np.linalg.norm(J_ordered @ x.astype(float) - R_ordered) / np.linalg.norm(R_ordered))
    return {"fill": int(lu.L.nnz + lu.U.nnz), "factorization_s": statistics.median(factor_times),
            "solve_pair_s": statistics.median(solve_times), "relative_residual": residual}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, nargs=2, default=(101, 81), metavar=("NX", "NY"))
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "sparse_lu.json")
    args = ap.parse_args()
    bearing, J, R = jacobian(tuple(args.grid))
    mmd = _FillOrder(J).order
    variants = [("minimum degree on J^T + J (shipped)", mmd, np.float64),
                ("minimum degree on J^T + J, single precision", mmd, np.float32),
                ("COLAMD", superlu_order(J, "COLAMD"), np.float64),
                ("minimum degree on J^T J", superlu_order(J, "MMD_ATA"), np.float64)]
    variants += [(f"nested dissection, leaves of {leaf}", nested_dissection(bearing, leaf), np.float64)
                 for leaf in (4, 16, 64)]
    rows = {}
    for name, perm, dtype in variants:
        rows[name] = measure(J, R, perm, dtype, args.repeats)
        r = rows[name]
        print(f"{name:46s} fill {r['fill']:8d}  factorization {1e3 * r['factorization_s']:6.2f} ms  "
              f"solve pair {1e6 * r['solve_pair_s']:6.0f} us  |Jx - b|/|b| {r['relative_residual']:.1e}", flush=True)
    shipped = rows[variants[0][0]]
    for r in rows.values():
        r["fill_over_shipped"] = r["fill"] / shipped["fill"]
        r["solve_pair_over_shipped"] = r["solve_pair_s"] / shipped["solve_pair_s"]
    result = {"grid": list(args.grid), "unknowns": int(J.shape[0]), "jacobian_nonzeros": int(J.nnz),
              "repeats": args.repeats, "machine": platform.processor() or platform.machine(), "variants": rows}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"-> {args.out}")


if __name__ == "__main__":
    main()

"""Benchmark of the structure model: assembly and reduction time against DOF; reduced against
full time integration (Newmark, same step) with the output difference.

    python benchmarks/bench_structure.py [--model drive|grillage] [--sizes 1 1.5 2 3] [--repeats 3]
                                         [--full-max-dof 100000] [--steps 4000] [--dt 1e-6] [--merge]

For each size (the drive's refine, or the grillage's cells per side / 8) a fresh Python process
assembles the FE model and reduces it with the library defaults (200 kHz target; medians over
--repeats) and reports its peak resident memory (getrusage ru_maxrss: build and reduction
together, the process starts empty; ``peak_rss_reduction_bytes`` before the time integration,
``peak_rss_bytes`` after it), the entries of K's sparse LU and the resident memory after the
factorization (what :mod:`fmus.structure.mor.memory` estimates), and the size rule's history. Then a 2 ms half-sine base shock of 400 g is integrated for
--steps steps at --dt with the reduced model and, up to --full-max-dof DOFs, with the full sparse
model (both by fmus/structure/newmark.py at the same step); the port outputs are compared
(largest difference relative to each output's peak) and the wall times give the speed ratio.
Results go to benchmarks/bench_structure.json beside being printed.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np


def build(kind: str, size: float):
    if kind == "drive":
        from fmus.structure.fe import build_drive
        return build_drive("aluminum", refine=size)
    from fmus.structure.mor.grillage import grillage_model
    return grillage_model(int(8 * size * 4 / 3), int(6 * size * 4 / 3))


def symmetric_newmark(M, C, K):
    """fmus.structure.newmark's integrator; for a sparse model its effective stiffness
    K + C gamma/(beta h) + M/(beta h^2) (symmetric positive definite) is factored like K in the
    reduction (SuperLU symmetric mode, MMD(A^T + A), diagonal pivots) instead of scipy's default
    COLAMD with threshold pivoting, whose fill is several times larger: the full model gets the
    faster solver, so the speed ratio is not flattered."""
    from fmus.structure.mor.checks import factor_symmetric
    from fmus.structure.newmark import NewmarkIntegrator

    class Integrator(NewmarkIntegrator):
        def _factor(self, K_eff):
            if not self.sparse:
                return super()._factor(K_eff)
            return factor_symmetric(K_eff, "K_eff", "full model").solve

    return Integrator(M, C, K)


def integrate(M, C, K, B, Cq, pulse, dt, steps):
    """Newmark response of the ports to the base shock, y (steps + 1, outputs); and the wall time
    (the factorization of the effective stiffness included)."""
    from fmus.structure.newmark import NewmarkState
    j = -1  # base.acceleration is the last input column
    integ = symmetric_newmark(M, C, K)
    state = NewmarkState.at_rest(K.shape[0])
    y = np.zeros((steps + 1, Cq.shape[0]))
    t0 = time.perf_counter()
    for k in range(1, steps + 1):
        f = B[:, j] * pulse.acceleration(k * dt)
        state = integ.step(state, f, dt)
        y[k] = Cq @ state.x
    return y, time.perf_counter() - t0


def peak_rss_bytes() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # Linux reports KiB


def one_size(args) -> dict:
    """Build, reduce and integrate one size in this process (which the parent started fresh)."""
    from fmus.structure.library import reduce_with_modes
    from fmus.structure.reduced_model import OUTPUT_UNITS, OUTPUTS
    from fmus.structure.shock import ShockPulse

    size = args.one
    t_build, t_red = [], []
    for _ in range(args.repeats):
        full = red = None
        t0 = time.perf_counter()
        full = build(args.model, size)
        t_build.append(time.perf_counter() - t0)
        rss_build = peak_rss_bytes()
        t0 = time.perf_counter()
        red = reduce_with_modes(full, f_target_hz=args.f_target, progress=args.progress)
        t_red.append(time.perf_counter() - t0)
    info = red.info
    row = dict(model=args.model, size=size, full_dof=int(full.n), reduced_dof=int(red.n),
               build_s=statistics.median(t_build), reduce_s=statistics.median(t_red),
               krylov_s=info["reduction_time_s"], modes_s=info["modes_time_s"], repeats=args.repeats,
               peak_rss_after_build_bytes=rss_build, peak_rss_reduction_bytes=peak_rss_bytes(),
               peak_rss_bytes=peak_rss_bytes(), nnz_K=int(full.K.nnz),
               factor_entries=info.get("factor_entries"), resident_after_factor_bytes=info.get("resident_after_factor_bytes"),
               resident_end_of_reduction_bytes=info.get("resident_end_bytes"),
               basis_bytes=8 * int(full.n) * int(red.n), basis_capacity=info.get("basis_capacity"),
               memory_limit_bytes=info.get("memory_limit_bytes"), stopped_by=info.get("stopped_by"),
               size_history=[(h["size"], h["change"], h["pointwise"]) for h in info.get("size_history", [])],
               converged=bool(info["converged"]), steps=args.steps, dt_s=args.dt)
    pulse = ShockPulse("half-sine", 400.0, 2e-3, 0.0)
    y_red, t_rom = integrate(red.M, red.C, red.K, red.B, red.Cq, pulse, args.dt, args.steps)
    row["reduced_integration_s"] = t_rom
    if full.n <= args.full_max_dof:
        y_full, t_full = integrate(full.M, full.C, full.K, full.B, full.Cq, pulse, args.dt, args.steps)
        # outputs compared to their peak; an output below 1e-8 of the largest of its unit (m or
        # rad) is not excited by the z shock (e.g. roll of a symmetric model) and is left out
        peak = np.abs(y_full).max(axis=0)
        units = np.array(OUTPUT_UNITS)
        scale = np.array([peak[units == u].max() for u in units])
        use = peak > 1e-8 * scale
        per_output = np.abs(y_red - y_full).max(axis=0) / np.where(use, peak, 1.0)
        row.update(full_integration_s=t_full, integration_speedup=t_full / t_rom,
                   max_output_difference_rel=float(per_output[use].max()),
                   output_difference_rel={n: (float(d) if u else None) for n, d, u in zip(OUTPUTS, per_output, use)},
                   peak_disk_displacement_m=float(peak[OUTPUTS.index("disk.displacement")]),
                   peak_rss_bytes=peak_rss_bytes())
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", choices=("drive", "grillage"), default="drive")
    ap.add_argument("--sizes", type=float, nargs="+", default=[1.0, 1.5, 2.0, 3.0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--f-target", type=float, default=200e3)
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--dt", type=float, default=1e-6)
    ap.add_argument("--full-max-dof", type=int, default=100_000,
                    help="integrate the full model only up to this many DOFs (its sparse LU grows fast)")
    ap.add_argument("--progress", action="store_true")
    ap.add_argument("--merge", action="store_true",
                    help="keep the other sizes already in --out (rows of the same model and size are replaced)")
    ap.add_argument("--out", type=Path, default=Path(__file__).with_name("bench_structure.json"))
    ap.add_argument("--one", type=float, help=argparse.SUPPRESS)  # worker: one size, JSON on stdout
    args = ap.parse_args()
    if args.one is not None:
        print("RESULT " + json.dumps(one_size(args)), flush=True)
        return
    kept = []
    if args.merge and args.out.is_file():
        kept = [r for r in json.loads(args.out.read_text())
                if not (r.get("model") == args.model and r.get("size") in args.sizes)]
    results = []
    for size in args.sizes:
        cmd = [sys.executable, __file__, "--one", str(size)] + [
            a for k, v in (("--model", args.model), ("--repeats", args.repeats), ("--f-target", args.f_target),
                           ("--steps", args.steps), ("--dt", args.dt), ("--full-max-dof", args.full_max_dof))
            for a in (k, str(v))] + (["--progress"] if args.progress else [])
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, stdout=subprocess.PIPE, text=True)
        lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
        if proc.returncode or not lines:
            row = dict(model=args.model, size=size, failed=True, returncode=proc.returncode,
                       wall_s=time.perf_counter() - t0)
        else:
            row = json.loads(lines[-1][len("RESULT "):])
        row["load_average"] = os.getloadavg()[0]
        results.append(row)
        print(json.dumps(row), flush=True)
        rows = sorted(kept + results, key=lambda r: (r.get("model", ""), r.get("size", 0)))
        args.out.write_text(json.dumps(rows, indent=1))  # after every size: a long run keeps what it has
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

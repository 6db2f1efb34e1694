"""Cost of one Structure FMU step: the reduced model's dense matrices against its modal form.

    python benchmarks/bench_structure_step.py [--repeats 5] [--steps 200]

For each default reduced drive (fe-rigid, fe-aluminum) times the generalized-alpha step in the
model's Krylov coordinates (dense M, C, K: five products and a dense LU solve) and in its modal
coordinates (fmus/structure/modal_form.py: diagonal M, K, Rayleigh-diagonal C plus the bearings'
low-rank damping, a Woodbury solve), in one run; reports medians over the repeats, their ratio,
the one-off cost of the modal transformation, and the largest port difference between the two
(relative to each port's peak). Writes benchmarks/results/structure_step.json.
"""
from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import numpy as np

from fmus.structure.library import reduced_model
from fmus.structure.modal_form import modal_system
from fmus.structure.newmark import NewmarkIntegrator, NewmarkState


def _run(M, C, K, B, Cq, Cv, steps):
    integrator = NewmarkIntegrator(M, C, K, rho_inf=0.8)
    state = NewmarkState.at_rest(B.shape[0])
    u = np.zeros(B.shape[1])
    out = np.empty((steps, Cq.shape[0]))
    integrator.step(state, B @ u, 1e-6)  # factorize outside the timing
    t0 = time.perf_counter()
    for k in range(steps):
        u[5] = 3924.0 * np.sin(np.pi * k / steps)
        u[0] = 1e-3 * np.sin(k / 9.0)
        state = integrator.step(state, B @ u, 1e-6)
        out[k] = Cq @ state.x + Cv @ state.v
    return (time.perf_counter() - t0) / steps, out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--steps", type=int, default=200)
    args = parser.parse_args()
    results = {}
    for variant in ("rigid", "aluminum"):
        rom = reduced_model(variant)
        t0 = time.perf_counter()
        system = modal_system(rom)
        setup = time.perf_counter() - t0
        dense_t, modal_t, error = [], [], 0.0
        for _ in range(args.repeats):
            td, yd = _run(rom.M, rom.C, rom.K, rom.B, rom.Cq, rom.Cv, args.steps)
            tm, ym = _run(system.M, system.C, system.K, system.B, system.Cq, system.Cv, args.steps)
            dense_t.append(td)
            modal_t.append(tm)
            peak = np.abs(yd).max(axis=0)
            seen = peak > 0.0
            error = max(error, float((np.abs(ym - yd).max(axis=0)[seen] / peak[seen]).max()))
        dense, modal = statistics.median(dense_t), statistics.median(modal_t)
        results[variant] = {"reduced_dof": rom.n, "damping_rank": system.rank, "dense_step_s": dense,
                            "modal_step_s": modal, "speedup": dense / modal, "modal_setup_s": setup,
                            "max_port_difference_rel": error}
        print(f"{variant}: {rom.n} DOF, damping rank {system.rank}: dense {dense * 1e3:.3f} ms/step, modal "
              f"{modal * 1e3:.3f} ms/step ({dense / modal:.1f}x), setup {setup:.2f} s, port difference {error:.1e}")
    out = Path(__file__).parent / "results" / "structure_step.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps({"repeats": args.repeats, "steps": args.steps, "results": results}, indent=2) + "\n")


if __name__ == "__main__":
    main()

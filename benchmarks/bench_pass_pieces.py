"""Hot cost of the pieces of one Reynolds bearing pass besides its kernels, as ratios to one solve pair.

A pass of the ReynoldsBearing FMU (one fmi2DoStep) does, besides its residual evaluations and triangular-solve
pairs: the film spacings of the end attitude (spacing_fields) and their half-face factors (face_film), the
start attitude's nodal spacing (refresh rule 1), the sub-step rule's relative motion, and the loads the FMU
writes (air film plus contact and intermolecular). cProfile's per-call overhead inflates such short calls
(session 27's profile showed 25 us per nodal spacing; alone it takes about 7 us), so this script times them
without a profiler, on the default grid at the flying state, each as a ratio to the solve pair timed in the
same repeat. Medians over ``--number`` calls per repeat, then over ``--repeats``.

``replayed_fmu_step``: the ReynoldsBearing FMU (built into a temporary folder, loaded through fmpy) restored to
its state before a step and stepped again with the same inputs, which its solver replays without a kernel: what
an fmi2DoStep costs besides the solve (the FMI call chain, the state bookkeeping, the outputs).

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_pass_pieces.py [--grid NX NY] [--repeats 5] [--out FILE]

Writes benchmarks/bench_pass_pieces.json (or --out).
"""
from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from bench_bearing_landing import flying_equilibrium, time_discrete_jacobian
from bench_reynolds_dynamic import default_grid
from orchestrator.build import build_fmu
from orchestrator.fmu import Fmu
from fmus.airbearing.reynolds import Attitude, OperatingConditions, load_design
from fmus.airbearing.reynolds.dynamic import FilmBearing, TransientBearing
from fmus.airbearing.reynolds.hdi import HdiModel


def _median_call(fn, number: int) -> float:
    """Median wall time (s) of one call of fn over ``number`` calls."""
    times = []
    for _ in range(number):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def pieces(tb: TransientBearing, state, dt: float) -> dict:
    """Callables (name -> fn) of one pass's pieces at ``state``, and of its two kernels."""
    b = tb.bearing
    att = Attitude.from_array(state.attitude)
    a = state.attitude
    Hf, Hc, term, _, J = time_discrete_jacobian(b, state, dt)
    film = b.face_film(Hf)
    lu = b.factorize(J)
    R = np.ones(b.n_unknowns)
    return {
        "solve_pair": lambda: lu.solve(R),
        "residual_evaluation": lambda: b.residual_jacobian(state.P, film, Hc, term, jacobian=False),
        "spacing_fields": lambda: b.spacing_fields(att),
        "face_film": lambda: b.face_film(Hf),
        "nodal_spacing": lambda: b.cells.nodes.spacing(att),
        "relative_motion": lambda: tb._relative_motion(1e-3 * a, a),
        "loads": lambda: tb.loads(state),
        "hdi_loads": lambda: tb.hdi.loads(att),
        "attitude_from_array": lambda: Attitude.from_array(a),
    }


def replayed_fmu_step(fmu: Fmu, dt: float):
    """A callable: restore the FMU to its state before a step of dt and repeat that step (the solver replays it)."""
    fmu.do_step(0.0, dt)          # a first step, so the next one has a history
    before = fmu.get_state()
    fmu.do_step(dt, dt)

    def repeat():
        fmu.set_state(before)
        t0 = time.perf_counter()
        fmu.do_step(dt, dt)
        return time.perf_counter() - t0
    return repeat


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, nargs=2, default=default_grid())
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--number", type=int, default=500)
    ap.add_argument("--out", type=Path, default=Path(__file__).with_name("bench_pass_pieces.json"))
    args = ap.parse_args()
    design = load_design()
    bearing = FilmBearing(design, OperatingConditions(), grid=tuple(args.grid))
    tb = TransientBearing(bearing, HdiModel(design, bearing.cells))
    eq = flying_equilibrium(tb)
    dt = 1e-6
    state = tb.start(eq.attitude, eq.P)
    for _ in range(3):
        state = tb.advance(state, eq.attitude, dt)
    fns = pieces(tb, state, dt)
    with tempfile.TemporaryDirectory(prefix="hddshock-bench-") as tmp, \
            Fmu(build_fmu("reynolds", tmp), "bearing") as fmu:
        fmu.set({"grid.nx": args.grid[0], "grid.ny": args.grid[1]})
        fmu.setup(0.0)
        fmu.enter_initialization()
        fmu.exit_initialization()
        repeat = replayed_fmu_step(fmu, dt)
        reps = []
        for rep in range(args.repeats):
            t = {name: _median_call(fn, args.number) for name, fn in fns.items()}
            t["replayed_fmu_step"] = statistics.median(repeat() for _ in range(args.number))
            reps.append({**{f"{k}_s": v for k, v in t.items()},
                         **{f"{k}_over_solve_pair": v / t["solve_pair"] for k, v in t.items() if k != "solve_pair"}})
            print(f"repeat {rep + 1}/{args.repeats}: solve pair {1e6 * t['solve_pair']:.0f} us", flush=True)
    out = {k: statistics.median(r[k] for r in reps) for k in reps[0]}
    out.update(grid=list(args.grid), unknowns=bearing.n_unknowns, repeats=args.repeats, number=args.number)
    for k in [*fns, "replayed_fmu_step"]:
        print(f"{k:22s} {1e6 * out[k + '_s']:8.1f} us" +
              ("" if k == "solve_pair" else f"  {out[k + '_over_solve_pair']:.3f} solve pairs"))
    args.out.write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

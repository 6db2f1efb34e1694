"""Benchmark: cost of the dynamic Reynolds bearing when a strong-coupling master drives it, flying and at a landing.

The coupling master (orchestrator/coupling.py) saves the bearing's state at the start of every communication
step, then makes several passes, each restoring that state and stepping with the latest attitude input, until
the interface converges; a step that stalls is redone as two half steps (down to h/256). This script replays
that pattern on dynamic.TransientBearing directly (no FMU, no structure): per communication step of length h,
``passes`` passes from the saved state with the end-of-step attitude

    a_k = a(t + h) + f0 rho^k (a(t + h) - a(t)),   k = 0 .. passes - 2,   then a(t + h) itself (accepted),

the perturbation shrinking as the quasi-Newton iterations converge (f0 = 0.2, rho = 0.1 by default).

Scenarios (both on the FMU's default grid and HDI models):

- ``flying``: 1 us steps of the shock-like motion of bench_reynolds_dynamic.py about the static attitude
  (24.5 mN), 3 passes per step: the regime of most coupled steps.
- ``landing``: the head-slap landing of the coupled case II run (tests/test_reynolds_dynamic.py,
  test_a_head_slap_corner_landing_at_metres_per_second_never_fails): pitch -32 mrad, roll 3 mrad, the lowest
  corner falling at 4.5 m/s from 1.5 um above the disk, decelerated uniformly from 20 nm above to rest 1 nm
  into it, then held there; with the halved steps a master takes at such an impact: h/16 (62.5 ns) above
  0.3 um, h/64 (15.6 ns) above 60 nm, h/256 (3.9 ns) through the impact and 6 steps at rest, then h/64, h/16
  and h at rest (the following nominal steps), 5 passes per step.

Per accepted step (all passes together): wall time, factorizations (FilmBearing.factorize calls), residual evaluations,
Jacobian assemblies, triangular-solve pairs (chord and GMRES iterations + 3 per factorization for the step
sensitivity), Euler fallbacks, and the step time over one triangular-solve pair of that grid's Jacobian
(medians over the steps of a scenario, and totals, then medians over the repeats; the JSON keeps these
summaries, not the per-step records). The settings variants
(VARIANTS: the session-2 solver, then each session-3 change added in turn: anchored refresh point, 5 nm
clearance floor, step-ratio cap, Newton-Krylov = the default) run on the same bearing in the same run,
interleaved per repeat.

    python benchmarks/bench_bearing_landing.py [--grid NX NY] [--repeats 3] [--variants NAME ...]

Writes benchmarks/bench_bearing_landing.json (or --out).
"""
from __future__ import annotations

import argparse
import json
import math
import statistics
import time
from pathlib import Path

import numpy as np

from fmus.airbearing.reynolds import Attitude, OperatingConditions, load_design
from fmus.airbearing.reynolds.dynamic import (FilmBearing, TransientBearing, TransientConvergenceError,
                                              TransientSettings, static_equilibrium)
from fmus.airbearing.reynolds.hdi import GreenwoodWilliamson, HdiModel, Intermolecular
from fmus.airbearing.reynolds.reynolds import TimeTerm
from fmus.airbearing.reynolds.static import static_targets

H_NOMINAL = 1e-6
#: solver counters summed over the passes of a step (dynamic.TransientBearing counters)
REASONS = ("refresh_motion", "refresh_alpha", "refresh_anchored", "refresh_iteration", "euler_steps",
           "ratio_euler_steps", "chord_iterations",
           "newton_krylov_steps", "krylov_iterations", "krylov_failures")
#: settings variants compared in one run: name -> TransientSettings keyword arguments
VARIANTS = {
    "session2": {"refresh_point": "iterate", "refresh_clearance": 0.0, "max_step_ratio": math.inf,
                 "krylov_iterations": 0},
    "anchored": {"refresh_point": "anchored", "refresh_clearance": 0.0, "max_step_ratio": math.inf,
                 "krylov_iterations": 0},
    "anchored_floor": {"refresh_point": "anchored", "refresh_clearance": 5e-9, "max_step_ratio": math.inf,
                       "krylov_iterations": 0},
    "no_krylov": {"krylov_iterations": 0},
    "default": {},
}


class _Counts:
    """Counts factorizations, triangular-solve pairs and residual evaluations of one TransientBearing."""

    def __init__(self):
        self.factorizations = self.solves = self.residuals = self.jacobians = 0

    def snapshot(self) -> dict:
        return {"factorizations": self.factorizations, "solve_pairs": self.solves, "residuals": self.residuals,
                "jacobians": self.jacobians}


class _CountedLU:
    def __init__(self, lu, counts):
        self._lu, self._counts = lu, counts

    def solve(self, rhs):
        self._counts.solves += 1
        return self._lu.solve(rhs)


def instrument(tb: TransientBearing) -> _Counts:
    """Count the expensive calls of ``tb`` (its bearing's factorize and residual_jacobian); undo with
    :func:`uninstrument`."""
    counts = _Counts()
    bearing = tb.bearing
    residual_jacobian, factorize = type(bearing).residual_jacobian, type(bearing).factorize

    def counted_factorize(J):
        counts.factorizations += 1
        return _CountedLU(factorize(bearing, J), counts)

    def counted_residual_jacobian(P, H_face, H_cell, time_term=None, jacobian=True, spacing_derivative=False):
        if jacobian:
            counts.jacobians += 1
        else:
            counts.residuals += 1
        return residual_jacobian(bearing, P, H_face, H_cell, time_term, jacobian, spacing_derivative)

    bearing.factorize, bearing.residual_jacobian = counted_factorize, counted_residual_jacobian
    return counts


def uninstrument(tb: TransientBearing) -> None:
    del tb.bearing.factorize, tb.bearing.residual_jacobian


# ---------------------------------------------------------------------- scenarios
def flying_schedule(eq, steps: int = 150) -> list[tuple[float, np.ndarray]]:
    """(h, end-of-step attitude) of the shock-like motion of bench_reynolds_dynamic.py, 1 us steps."""
    a0 = eq.attitude.as_array()
    out = []
    for k in range(1, steps + 1):
        t = k * H_NOMINAL
        s = math.sin(2 * math.pi * t / 200e-6) if t < 200e-6 else 0.0
        out.append((H_NOMINAL, a0 + np.array([-5e-9 * s, 10e-6 * s * abs(s), 2e-6 * s])))
    return out


def landing_schedule(bearing: FilmBearing) -> tuple[np.ndarray, list[tuple[float, np.ndarray]]]:
    """Start attitude and (h, end-of-step attitude) of the head-slap landing (module docstring)."""
    tilt = np.array([0.0, -32e-3, 3e-3])
    lowest = float(bearing.cells.nodes.spacing(Attitude.from_array(tilt)).min())   # at h_ref = 0
    v, c0, c_brake, c_rest = 4.5, 1.5e-6, 20e-9, -1e-9
    t_brake = (c0 - c_brake) / v
    t_stop = t_brake + 2 * (c_brake - c_rest) / v

    def clearance(t):
        if t <= t_brake:
            return c0 - v * t
        if t <= t_stop:
            tau = t - t_brake
            return c_brake - v * tau + 0.5 * v / (t_stop - t_brake) * tau * tau
        return c_rest

    def attitude(t):
        return np.array([clearance(t) - lowest, tilt[1], tilt[2]])

    steps, t = [], 0.0
    while clearance(t) > 0.3e-6:
        steps.append(H_NOMINAL / 16)
        t += steps[-1]
    while clearance(t) > 60e-9:
        steps.append(H_NOMINAL / 64)
        t += steps[-1]
    while t < t_stop:
        steps.append(H_NOMINAL / 256)
        t += steps[-1]
    steps += [H_NOMINAL / 256] * 6 + [H_NOMINAL / 64, H_NOMINAL / 16, H_NOMINAL, H_NOMINAL]
    out, t = [], 0.0
    for h in steps:
        t += h
        out.append((h, attitude(t)))
    return attitude(0.0), out


# ---------------------------------------------------------------------- replay
def replay(tb: TransientBearing, counts: _Counts, state, schedule, passes: int, f0: float, rho: float) -> list[dict]:
    """Master-like replay (module docstring); one record per accepted step."""
    records = []
    for h, a_end in schedule:
        da = a_end - state.attitude
        before = counts.snapshot()
        reasons = dict.fromkeys(REASONS, 0)
        wall = 0.0
        for k in range(passes):
            delta = f0 * rho ** k * da if k < passes - 1 else 0.0 * da
            t0 = time.perf_counter()
            try:
                result = tb.advance(state, Attitude.from_array(a_end + delta), h)
            except TransientConvergenceError:   # a master would halve; the replay counts it and goes on
                result = None
            wall += time.perf_counter() - t0
            if result is not None:
                for key in REASONS:
                    reasons[key] += result.counters.get(key, 0) - state.counters.get(key, 0)
        if result is None:
            raise TransientConvergenceError(f"the accepted pass failed at t = {state.time + h:.9g} s")
        after = counts.snapshot()
        rec = {k: after[k] - before[k] for k in after}
        rec.update(wall_s=wall, h_s=h, substeps=result.counters["last_substeps"],
                   euler_steps=reasons.pop("euler_steps"), **reasons,
                   min_clearance_m=result.min_clearance)
        records.append(rec)
        state = result
    return records


def flying_equilibrium(tb: TransientBearing):
    """The benchmarks' flying state: the static equilibrium of tb's bearing under the paper's 24.5 mN gram load."""
    return static_equilibrium(tb, static_targets(tb.bearing.design, 24.5e-3), initial=Attitude(11.2e-9, 105e-6, -3.5e-6))


def time_discrete_jacobian(bearing: FilmBearing, state, dt: float):
    """(Hf, Hc, term, R, J) of a BDF2 sub-step of dt from ``state`` with a zero history term: the film spacings, the
    time term, the residual and the Jacobian, through the class (an instrumented bearing does not count them)."""
    Hf, Hc, _ = bearing.spacing_fields(Attitude.from_array(state.attitude))
    term = TimeTerm(bearing.sigma, 1.5 / (bearing.conditions.omega * dt), np.zeros(bearing.shape))
    R, J = type(bearing).residual_jacobian(bearing, state.P, Hf, Hc, term)
    return Hf, Hc, term, R, J


def solve_pair_time(tb: TransientBearing, state, dt: float) -> float:
    """Median time of one triangular-solve pair of the time-discrete Jacobian at ``state`` (sub-step dt)."""
    b = tb.bearing
    _, _, _, R, J = time_discrete_jacobian(b, state, dt)
    lu = type(b).factorize(b, J)
    times = []
    for _ in range(50):
        t1 = time.perf_counter()
        lu.solve(R)
        times.append(time.perf_counter() - t1)
    return statistics.median(times)


def _summary(records: list[dict], pair: float) -> dict:
    med = lambda key: statistics.median(r[key] for r in records)
    total = lambda key: sum(r[key] for r in records)
    return {"steps": len(records), "wall_per_step_s": med("wall_s"), "step_over_solve_pair": med("wall_s") / pair,
            "mean_wall_per_step_s": total("wall_s") / len(records),
            "mean_step_over_solve_pair": total("wall_s") / len(records) / pair,
            "factorizations_per_step": med("factorizations"), "residuals_per_step": med("residuals"),
            "jacobians_per_step": med("jacobians"), "solve_pairs_per_step": med("solve_pairs"),
            "total_wall_s": total("wall_s"), "total_factorizations": total("factorizations"),
            "total_residuals": total("residuals"), "total_solve_pairs": total("solve_pairs"),
            "total_euler_steps": total("euler_steps"), "substeps_per_step": med("substeps"),
            **{f"total_{key}": total(key) for key in REASONS if key != "euler_steps"}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--grid", nargs=2, type=int, default=[101, 81], help="grid (default: the FMU's, 101 81)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--variants", nargs="*", default=list(VARIANTS), choices=list(VARIANTS))
    parser.add_argument("--scenarios", nargs="*", default=["flying", "landing"], choices=["flying", "landing"])
    parser.add_argument("--f0", type=float, default=0.2, help="first pass perturbation / step motion")
    parser.add_argument("--rho", type=float, default=0.1, help="perturbation ratio between passes")
    parser.add_argument("--out", type=Path, default=Path(__file__).with_suffix(".json"))
    args = parser.parse_args()
    design = load_design()
    bearing = FilmBearing(design, OperatingConditions(), grid=tuple(args.grid))
    hdi = HdiModel(design, bearing.cells, GreenwoodWilliamson(), Intermolecular())
    probe = TransientBearing(bearing, hdi)
    eq = flying_equilibrium(probe)
    a_land, landing = landing_schedule(bearing)
    P_land = bearing.solve(Attitude.from_array(a_land)).P
    scenarios = {"flying": (eq.attitude.as_array(), eq.P, flying_schedule(eq), 3),
                 "landing": (a_land, P_land, landing, 5)}
    raw = {v: {s: [] for s in args.scenarios} for v in args.variants}
    pairs = {s: [] for s in args.scenarios}
    for rep in range(args.repeats):
        for name in args.scenarios:
            a0, P0, schedule, passes = scenarios[name]
            for variant in args.variants:
                tb = TransientBearing(bearing, hdi, TransientSettings(**VARIANTS[variant]))
                counts = instrument(tb)
                records = replay(tb, counts, tb.start(Attitude.from_array(a0), P0), schedule, passes,
                                 args.f0, args.rho)
                raw[variant][name].append(records)
                uninstrument(tb)
            pairs[name].append(solve_pair_time(probe, probe.start(Attitude.from_array(a0), P0), schedule[0][0]))
            print(f"repeat {rep + 1}/{args.repeats} {name} done", flush=True)
    result = {"grid": list(args.grid), "unknowns": bearing.n_unknowns, "repeats": args.repeats,
              "f0": args.f0, "rho": args.rho, "variants": {v: VARIANTS[v] for v in args.variants}, "results": {}}
    for name in args.scenarios:
        pair = statistics.median(pairs[name])
        result["results"][name] = {"triangular_solve_pair_s": pair, "passes_per_step": scenarios[name][3]}
        for variant in args.variants:
            reps = [_summary(r, pair) for r in raw[variant][name]]
            summary = {k: statistics.median(r[k] for r in reps) for k in reps[0]}
            result["results"][name][variant] = summary
            short = {k: (round(v, 4) if isinstance(v, float) else v) for k, v in summary.items()}
            print(f"{name:8s} {variant:10s} {json.dumps(short)}")
    args.out.write_text(json.dumps(result, indent=1))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

"""Benchmark of the time-dependent Reynolds bearing (ReynoldsBearing FMU).

1. Cost of one communication step (dt = 1 us) of TransientBearing at a grid, through the shock-like prescribed
   motion of bench_bearing_landing.py's ``flying`` scenario, as a ratio to one pair of sparse triangular solves
   (L and U) of that grid's time-discrete Jacobian (and to one factorization, one residual evaluation), all
   measured in the same repeat on a fresh TransientBearing (cold factorization cache):

   - ``coupled``: the step as a strong-coupling master drives it, ``--passes`` passes (default 3) each restoring
     the saved state and stepping with an end-of-step attitude off by 0.2, 0.02, ... of the step's motion, the
     last one exact (bench_bearing_landing.replay), with the loads after every pass (the FMU computes them in
     every fmi2DoStep); per step: wall time, residual evaluations, Jacobian assemblies, triangular-solve pairs,
     factorizations (counted in a separate, instrumented repeat);
   - ``single pass``: one pass per step (the session-2 measurement), with and without the loads.

   Medians over the steps of a repeat, ratios formed within the repeat, then medians over ``--repeats``.
2. A coupled run: Structure FMU + ReynoldsBearing FMU through the orchestrator (orchestrator.run.run_case, strong
   coupling, IQN-ILS) of 5 ms at the default communication step: wall time, coupling passes per step, bearing
   chord iterations and factorizations per step, and the time spent in each FMU's fmi2DoStep (timed around
   orchestrator.fmu.Fmu.do_step): the bearing's per coupled step and per pass, also as a ratio to the solve pair
   of part 1 (measured in the same process: the coupled run's own answer to "a coupled step costs a few
   triangular solves"); and that time split into the bearing's kernels, its residual evaluations and
   triangular-solve pairs (counted and timed inside the run, _KernelTimer), and the rest.

    python benchmarks/bench_reynolds_dynamic.py [--grid NX NY] [--repeats 3] [--passes 3] [--cases I II III]
                                                [--t-end 5e-3] [--scheme exponential|power-law] [--skip-coupled]

Writes benchmarks/bench_reynolds_dynamic.json (or --out).
"""
from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from bench_bearing_landing import (flying_equilibrium, flying_schedule, instrument, replay, time_discrete_jacobian,
                                   uninstrument)
from fmus.airbearing.reynolds import Attitude, OperatingConditions, load_design
from fmus.airbearing.reynolds.dynamic import FilmBearing, TransientBearing
from fmus.airbearing.reynolds.hdi import HdiModel
from fmus.airbearing.reynolds_slave import ReynoldsBearingSlave


def default_grid() -> tuple[int, int]:
    starts = {v.name: v.start for v in ReynoldsBearingSlave.VARIABLES}
    return int(starts["grid.nx"]), int(starts["grid.ny"])


def _timings(bearing, state, dt: float) -> dict:
    """Median times of one factorization, one triangular-solve pair and one residual of the time-discrete Jacobian."""
    Hf, Hc, term, R, J = time_discrete_jacobian(bearing, state, dt)
    P = state.P
    factor_times, solve_times, residual_times = [], [], []
    for _ in range(5):
        t1 = time.perf_counter()
        lu = type(bearing).factorize(bearing, J)
        factor_times.append(time.perf_counter() - t1)
    for _ in range(50):
        t1 = time.perf_counter()
        lu.solve(R)
        solve_times.append(time.perf_counter() - t1)
        t1 = time.perf_counter()
        type(bearing).residual_jacobian(bearing, P, Hf, Hc, term, jacobian=False)
        residual_times.append(time.perf_counter() - t1)
    return {"triangular_solve_pair_s": statistics.median(solve_times), "factorization_s": statistics.median(factor_times),
            "residual_evaluation_s": statistics.median(residual_times), "lu_nonzeros": lu.nnz}


def _coupled_steps(tb, state, schedule, passes: int) -> list[float]:
    """Wall time per communication step of the master-like replay, with the loads after every pass."""
    walls = []
    for h, a_end in schedule:
        da = a_end - state.attitude
        t0 = time.perf_counter()
        for k in range(passes):
            delta = 0.2 * 0.1 ** k * da if k < passes - 1 else 0.0 * da
            result = tb.advance(state, Attitude.from_array(a_end + delta), h)
            tb.loads(result)
        walls.append(time.perf_counter() - t0)
        state = result
    return walls


def step_cost(grid: tuple[int, int], repeats: int = 3, passes: int = 3, steps: int = 150, dt: float = 1e-6,
              scheme: str = "exponential") -> dict:
    design = load_design()
    bearing = FilmBearing(design, OperatingConditions(), grid=grid, scheme=scheme)
    hdi = HdiModel(design, bearing.cells)
    t0 = time.perf_counter()
    eq = flying_equilibrium(TransientBearing(bearing, hdi))
    static_time = time.perf_counter() - t0
    schedule = flying_schedule(eq, steps)
    reps = []
    for rep in range(repeats):
        tb = TransientBearing(bearing, hdi)
        coupled = _coupled_steps(tb, tb.start(eq.attitude, eq.P), schedule, passes)
        tb = TransientBearing(bearing, hdi)
        state = tb.start(eq.attitude, eq.P)
        single, single_loads = [], []
        for h, a_end in schedule:
            t1 = time.perf_counter()
            state = tb.advance(state, Attitude.from_array(a_end), h)
            t2 = time.perf_counter()
            tb.loads(state)
            single.append(t2 - t1)
            single_loads.append(time.perf_counter() - t1)
        timing = _timings(bearing, state, dt)
        pair = timing["triangular_solve_pair_s"]
        med = statistics.median(coupled)
        reps.append({**timing, "coupled_step_median_s": med, "coupled_step_mean_s": statistics.fmean(coupled),
                     "coupled_step_over_solve_pair": med / pair,
                     "coupled_step_mean_over_solve_pair": statistics.fmean(coupled) / pair,
                     "coupled_step_over_residual": med / timing["residual_evaluation_s"],
                     "coupled_step_over_factorization": med / timing["factorization_s"],
                     "single_pass_step_median_s": statistics.median(single),
                     "single_pass_step_with_loads_median_s": statistics.median(single_loads),
                     "single_pass_step_over_solve_pair": statistics.median(single) / pair,
                     "single_pass_step_with_loads_over_solve_pair": statistics.median(single_loads) / pair,
                     "residual_over_solve_pair": timing["residual_evaluation_s"] / pair,
                     "chord_iterations_per_single_pass_step": state.counters["chord_iterations"] / state.counters["steps"],
                     "factorizations_per_single_pass_step": state.counters["factorizations"] / state.counters["steps"]})
        print(f"repeat {rep + 1}/{repeats}: coupled step {1e3 * med:.2f} ms = "
              f"{reps[-1]['coupled_step_over_solve_pair']:.1f} solve pairs", flush=True)
    out = {k: statistics.median(r[k] for r in reps) for k in reps[0]}
    # what a coupled step does, counted (deterministic) in one more, instrumented repeat
    tb = TransientBearing(bearing, hdi)
    counts = instrument(tb)
    records = replay(tb, counts, tb.start(eq.attitude, eq.P), schedule, passes, 0.2, 0.1)
    uninstrument(tb)
    for key in ("residuals", "jacobians", "solve_pairs", "factorizations"):
        out[f"coupled_{key}_per_step_mean"] = sum(r[key] for r in records) / len(records)
        out[f"coupled_{key}_per_step_median"] = statistics.median(r[key] for r in records)
    out.update(grid=list(grid), scheme=scheme, unknowns=bearing.n_unknowns, static_solve_s=static_time, steps=steps, dt_s=dt,
               passes=passes, repeats=repeats)
    return out


class _DoStepTimer:
    """Seconds spent in fmi2DoStep per FMU instance name ("structure", "bearing"), while installed."""

    def __init__(self):
        from orchestrator.fmu import Fmu

        self.seconds: dict[str, float] = {}
        self._fmu, self._original = Fmu, Fmu.do_step

    def __enter__(self) -> "_DoStepTimer":
        original, seconds = self._original, self.seconds

        def timed(fmu, t, h):
            t0 = time.perf_counter()
            try:
                return original(fmu, t, h)
            finally:
                seconds[fmu.name] = seconds.get(fmu.name, 0.0) + time.perf_counter() - t0

        self._fmu.do_step = timed
        return self

    def __exit__(self, *exc) -> None:
        self._fmu.do_step = self._original


class _KernelTimer:
    """Seconds and calls of the bearing's two kernels inside the coupled run: residual evaluations (without the
    Jacobian) and triangular-solve pairs, timed around ``AirBearing.residual_jacobian`` and ``OrderedLU.solve`` of
    the ReynoldsBearing FMU's own modules. pythonfmu runs the slave in this process, so the wrappers are set on
    the classes the FMU imported (its modules are named after its resources folder) once it is instantiated;
    the rest of the bearing's fmi2DoStep time is the spacing and film factors, the loads, the predictor, the
    Jacobian refreshes and the FMU's plumbing."""

    KERNELS = (("reynolds.reynolds", "AirBearing", "residual_jacobian", "residual"),
               ("reynolds.reynolds", "OrderedLU", "solve", "solve_pair"))

    def __init__(self):
        from orchestrator.fmu import Fmu

        self.seconds = {name: 0.0 for *_, name in self.KERNELS}
        self.calls = {name: 0 for *_, name in self.KERNELS}
        self._fmu, self._init = Fmu, Fmu.__init__
        self._patched: list[tuple[type, str, object]] = []

    def __enter__(self) -> "_KernelTimer":
        timer, init = self, self._init

        def instantiated(fmu, *args, **kwargs):
            init(fmu, *args, **kwargs)
            timer._patch()

        self._fmu.__init__ = instantiated
        return self

    def _patch(self) -> None:
        import sys

        for module_name, class_name, method, name in self.KERNELS:
            for loaded, module in list(sys.modules.items()):
                cls = getattr(module, class_name, None) if loaded.endswith("airbearing." + module_name) else None
                if cls is None or any(c is cls and m == method for c, m, _ in self._patched):
                    continue
                original = getattr(cls, method)
                self._patched.append((cls, method, original))
                setattr(cls, method, self._timed(original, name))

    def _timed(self, original, name: str):
        seconds, calls = self.seconds, self.calls
        residual_only = name == "residual"

        def timed(*args, **kwargs):
            if residual_only and kwargs.get("jacobian", True):
                return original(*args, **kwargs)    # a Jacobian assembly: part of a refresh, not a residual
            t0 = time.perf_counter()
            try:
                return original(*args, **kwargs)
            finally:
                seconds[name] += time.perf_counter() - t0
                calls[name] += 1
        return timed

    def __exit__(self, *exc) -> None:
        self._fmu.__init__ = self._init
        for cls, method, original in reversed(self._patched):
            setattr(cls, method, original)


def coupled_run(cases: list[str], grid: tuple[int, int], t_end: float, out: Path, solve_pair_s: float,
                scheme: str = "exponential") -> dict:
    from orchestrator.build import build_fmu, default_fmu
    from orchestrator.cases import CASES
    from orchestrator.run import RunSettings, run_case

    structure = default_fmu("structure")
    results = {}
    with tempfile.TemporaryDirectory(prefix="bench_reynolds_") as tmp:
        bearing = build_fmu("reynolds", tmp)
        for name in cases:
            case = CASES[name]
            settings = RunSettings(t_end=t_end, progress=False)
            t0 = time.perf_counter()
            with _DoStepTimer() as timer, _KernelTimer() as kernels:
                try:
                    summary = run_case(case, structure, bearing, settings, out,
                                       bearing_parameters={"grid.nx": grid[0], "grid.ny": grid[1],
                                                           "grid.scheme": scheme})
                except Exception as exc:  # report and go on with the next case
                    summary = json.loads((out / name / "summary.json").read_text())
                    summary["exception"] = str(exc)
            wall = time.perf_counter() - t0
            series = _series(out / name / "timeseries.csv")
            steps = max(summary["steps"], 1)
            chord = np.diff(series.get("bearing.chord_iterations", np.zeros(2)))
            results[name] = {
                "status": summary["status"], "error": summary.get("error"), "t_reached_s": summary["t_reached_s"],
                "wall_time_s": wall, "steps": summary["steps"], "wall_time_per_step_s": wall / steps,
                "coupling_passes_per_step": summary["coupling"]["mean_iterations"],
                "coupling_passes_max": summary["coupling"]["max_iterations"],
                "bearing_do_step_total_s": timer.seconds.get("bearing", 0.0),
                "structure_do_step_total_s": timer.seconds.get("structure", 0.0),
                "bearing_per_coupled_step_s": timer.seconds.get("bearing", 0.0) / steps,
                "bearing_per_coupled_step_over_solve_pair": timer.seconds.get("bearing", 0.0) / steps / solve_pair_s,
                "bearing_per_pass_over_solve_pair": timer.seconds.get("bearing", 0.0)
                / max(summary["coupling"].get("passes", 0), 1) / solve_pair_s,
                "bearing_chord_iterations_per_accepted_pass": float(chord.mean()) if chord.size else None,
                **_kernel_share(kernels, timer.seconds.get("bearing", 0.0), steps, solve_pair_s),
                "bearing_factorizations_total": float(series["bearing.factorizations"][-1])
                if "bearing.factorizations" in series else None,
                "min_clearance_m": summary["min_clearance_m"], "max_clearance_m": summary["max_clearance_m"],
                "max_contact_force_N": summary["max_contact_force_N"],
                "max_disk_displacement_m": summary["max_disk_displacement_m"],
                "static_attitude": summary["static_attitude"],
            }
            print(f"case {name}: {json.dumps(results[name])}")
    return results


def _kernel_share(kernels: _KernelTimer, bearing_s: float, steps: int, solve_pair_s: float) -> dict:
    """The bearing's fmi2DoStep time per coupled step split into its kernels and the rest, in solve pairs of
    part 1 (``solve_pair_s``), with the kernels' own in-run unit times; and that time over the in-run solve pair
    (numerator and denominator measured in the same seconds: on a noisy machine the steadier ratio, where
    part 1's solve pair, measured a minute earlier alone, has come out at 0.43 and 0.89 ms on one day)."""
    out = {}
    for name in ("residual", "solve_pair"):
        n = max(kernels.calls[name], 1)
        out[f"in_run_{name}s_per_coupled_step"] = kernels.calls[name] / steps
        out[f"in_run_{name}_s"] = kernels.seconds[name] / n
        out[f"in_run_{name}s_per_coupled_step_over_solve_pair"] = kernels.seconds[name] / steps / solve_pair_s
    rest = bearing_s - kernels.seconds["residual"] - kernels.seconds["solve_pair"]
    out["in_run_rest_per_coupled_step_over_solve_pair"] = rest / steps / solve_pair_s
    if kernels.calls["solve_pair"]:
        out["bearing_per_coupled_step_over_in_run_solve_pair"] = bearing_s / steps / out["in_run_solve_pair_s"]
    return out


def _series(path: Path) -> dict:
    if not path.is_file():
        return {}
    rows = path.read_text().splitlines()
    names = [h.split(" [")[0] for h in rows[0].split(",")]
    data = np.array([[float(x) for x in r.split(",")] for r in rows[1:] if r], float).reshape(-1, len(names))
    return {n: data[:, i] for i, n in enumerate(names)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--grid", nargs=2, type=int, default=None, help="grid (default: the FMU's default)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--passes", type=int, default=3, help="coupling passes per communication step")
    parser.add_argument("--cases", nargs="*", default=["I"], help="paper cases for the coupled run (I II III)")
    parser.add_argument("--t-end", type=float, default=5e-3)
    parser.add_argument("--scheme", default="exponential", help="the bearing's grid.scheme (exponential, power-law)")
    parser.add_argument("--skip-coupled", action="store_true")
    parser.add_argument("--out", type=Path, default=Path(__file__).with_suffix(".json"))
    args = parser.parse_args()
    grid = tuple(args.grid) if args.grid else default_grid()
    result = {"step_cost": step_cost(grid, args.repeats, args.passes, scheme=args.scheme)}
    print(json.dumps(result["step_cost"], indent=1))
    if not args.skip_coupled:
        runs = Path(tempfile.mkdtemp(prefix="bench_reynolds_runs_"))
        result["coupled"] = coupled_run(args.cases, grid, args.t_end, runs,
                                        result["step_cost"]["triangular_solve_pair_s"], args.scheme)
        result["coupled_settings"] = {"t_end_s": args.t_end, "grid": list(grid), "scheme": args.scheme,
                                      "results_folder": str(runs)}
    args.out.write_text(json.dumps(result, indent=1))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

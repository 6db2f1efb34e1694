"""Wall time of the shock study: per case, per coupled step, and coupling passes per step.

    python benchmarks/bench_shock_study.py [--bearing reynolds|quasistatic|linear|PATH.fmu] [--repeats 3]
                                           [--t-end 5e-3] [--accelerations iqn-ils aitken loose] [--out FILE]

Runs each case one after the other (one process, so the cases do not share the cores) with the
accelerations asked for (default: IQN-ILS, the run's default; loose coupling only with the linear
bearing, the one it is stable with at a tenth of the step) and reports medians over the repeats.
The default is the main job as ``hddshock run`` makes it (the Reynolds bearing, the default
settings): one repeat of the three cases takes about 6.5 minutes on the 2-core machine. Writes
benchmarks/results/shock_study.json (or --out).
"""
from __future__ import annotations

import argparse
import json
import statistics
import tempfile
from pathlib import Path

from orchestrator.build import default_fmu
from orchestrator.cases import CASES
from orchestrator.coupling import CouplingSettings
from orchestrator.run import RunSettings, run_case


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--bearing", default="reynolds")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--t-end", type=float, default=5e-3)
    parser.add_argument("--dt", type=float, default=1e-6)
    parser.add_argument("--accelerations", nargs="+", default=["iqn-ils"], choices=["iqn-ils", "aitken", "loose"])
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "shock_study.json")
    args = parser.parse_args()
    if "loose" in args.accelerations and args.bearing != "linear":
        parser.error("--accelerations loose: loose coupling is stable only with --bearing linear (at dt / 10)")
    bearing = Path(args.bearing) if args.bearing.endswith(".fmu") else default_fmu(args.bearing)
    structure = default_fmu("structure")
    variants = {}
    for a in args.accelerations:
        if a == "loose":
            variants["loose"] = CouplingSettings(mode="loose")
        else:
            variants[f"strong/{a}"] = CouplingSettings(acceleration=a)
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for case in CASES.values():
            for label, coupling in variants.items():
                settings = RunSettings(args.t_end, args.dt if label != "loose" else args.dt / 10, coupling,
                                       progress=False)
                times, summary = [], None
                for _ in range(args.repeats):
                    try:
                        summary = run_case(case, structure, bearing, settings, Path(tmp))
                    except Exception as exc:  # a diverging variant is a result too
                        summary = {"error": str(exc), "wall_time_s": float("nan"), "steps": 1,
                                   "coupling": {"mean_iterations": float("nan")}}
                        break
                    times.append(summary["wall_time_s"])
                wall = statistics.median(times) if times else float("nan")
                row = {"wall_time_s": wall, "steps": summary["steps"],
                       "time_per_step_us": wall / summary["steps"] * 1e6,
                       "passes_per_step": summary["coupling"]["mean_iterations"], "error": summary.get("error")}
                results[f"{case.name} {label}"] = row
                print(f"case {case.name:3s} {label:15s} {wall:7.2f} s  {row['time_per_step_us']:8.1f} us/step  "
                      f"{row['passes_per_step']:.2f} passes/step", flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"bearing": str(bearing), "dt_s": args.dt, "t_end_s": args.t_end,
                                    "repeats": args.repeats, "results": results}, indent=2) + "\n")


if __name__ == "__main__":
    main()

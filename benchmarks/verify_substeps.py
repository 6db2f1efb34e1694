"""Verification of the Reynolds bearing's sub-step rule along a recorded trajectory: cost against accuracy.

The dynamic bearing splits a communication step into sub-steps by its motion rule
(fmus/airbearing/reynolds/dynamic.py, "Sub-stepping"); near the disk that is up to ``max_substeps``
(8) per step and most of a coupled run's cost. This script takes the slider attitude a coupled run
recorded (``slider.flying_height``, ``slider.pitch``, ``slider.roll`` of a timeseries.csv: the
bearing's inputs), replays a window of it through dynamic.TransientBearing alone (no structure, no
coupling; the attitude linear between the recorded steps, as the FMU takes it), once per settings
variant, and compares the load histories with a reference of 4x finer sub-steps (at most 0.25 us
each, motion fraction 1/16, up to 64 per step, the clearance floor of the rule 2.5 nm):

- per variant: wall time, sub-steps, factorizations;
- the RMS and largest difference of the total load (air + contact + intermolecular), of the air
  bearing force, and of the pitch and roll moments against the reference, in N (N m), and the
  relative change of the impulse of the total force over the window. The head-disk forces are
  functions of the prescribed attitude alone, so the differences are all the air film's.

Bearing: the FMU's default grid, design, operating point and head-disk models. Example (the
measurements in docs/airbearing_dynamic.md, "Sub-stepping"):

    python benchmarks/verify_substeps.py results/III/timeseries.csv --window 3.70e-3 3.90e-3 \
        --out benchmarks/verify_substeps_III

Writes benchmarks/verify_substeps.json and .png (or --out STEM).
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from fmus.airbearing.reynolds import Attitude, OperatingConditions, load_design  # noqa: E402
from fmus.airbearing.reynolds.dynamic import FilmBearing, TransientBearing, TransientSettings  # noqa: E402
from fmus.airbearing.reynolds.hdi import GreenwoodWilliamson, HdiModel, Intermolecular  # noqa: E402
from bench_reynolds_dynamic import default_grid  # noqa: E402

#: variant name -> TransientSettings keywords; the first is the reference
VARIANTS = {
    "reference": {"max_substep": 0.25e-6, "motion_fraction": 0.0625, "max_substeps": 64, "substep_clearance": 2.5e-9},
    "default": {},
    "substep_clearance=5nm": {"substep_clearance": 5e-9},
    "motion_fraction=0.125": {"motion_fraction": 0.125},
    "max_substeps=8": {"max_substeps": 8},
    "max_substeps=4": {"max_substeps": 4},
    "max_substeps=1": {"max_substeps": 1},
}
ATTITUDE_COLUMNS = ("slider.flying_height", "slider.pitch", "slider.roll")


def recorded_attitude(path: Path, t0: float, t1: float) -> tuple[np.ndarray, np.ndarray]:
    """Times (s) and attitudes (m, rad, rad) of the recorded steps from t0 to t1."""
    with open(path) as f:
        header = [name.split(" [")[0] for name in f.readline().strip().split(",")]
    missing = [c for c in ATTITUDE_COLUMNS if c not in header]
    if missing:
        raise SystemExit(f"{path}: no column {', '.join(missing)}; give the timeseries.csv of an hddshock run")
    data = np.loadtxt(path, delimiter=",", skiprows=1, usecols=[0] + [header.index(c) for c in ATTITUDE_COLUMNS])
    keep = (data[:, 0] >= t0 - 1e-12) & (data[:, 0] <= t1 + 1e-12)
    if keep.sum() < 2:
        raise SystemExit(f"{path}: fewer than two recorded steps in the window {t0:g}..{t1:g} s")
    return data[keep, 0], data[keep, 1:]


def replay(bearing: FilmBearing, hdi: HdiModel, settings: TransientSettings, t: np.ndarray, a: np.ndarray,
           P0: np.ndarray) -> dict:
    tb = TransientBearing(bearing, hdi, settings)
    state = tb.start(Attitude.from_array(a[0]), P0, t[0])
    loads, substeps = [], 0
    started = time.perf_counter()
    for k in range(1, len(t)):
        state = tb.advance(state, Attitude.from_array(a[k]), t[k] - t[k - 1])
        out = tb.loads(state)
        loads.append([out.total[0], out.air[0], out.total[1], out.total[2]])
        substeps += state.counters["last_substeps"]
    return {"wall_s": time.perf_counter() - started, "substeps": substeps,
            "factorizations": state.counters["factorizations"], "loads": np.array(loads)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("timeseries", type=Path, help="timeseries.csv of an hddshock run")
    parser.add_argument("--window", nargs=2, type=float, required=True, metavar=("T0", "T1"), help="s")
    parser.add_argument("--out", type=Path, default=Path(__file__).with_suffix(""))
    args = parser.parse_args()
    t, a = recorded_attitude(args.timeseries, *args.window)
    design = load_design()
    bearing = FilmBearing(design, OperatingConditions(), grid=default_grid())
    hdi = HdiModel(design, bearing.cells, GreenwoodWilliamson(), Intermolecular())
    P0 = bearing.solve(Attitude.from_array(a[0])).P   # steady start: the window should begin in a calm moment
    runs = {}
    for name, kwargs in VARIANTS.items():
        runs[name] = replay(bearing, hdi, TransientSettings(**kwargs), t, a, P0)
        print(f"{name:16s} {runs[name]['wall_s']:7.1f} s, {runs[name]['substeps']} sub-steps, "
              f"{runs[name]['factorizations']} factorizations", flush=True)
    ref = runs["reference"]["loads"]
    steps = np.diff(t)
    result = {"timeseries": str(args.timeseries), "window_s": list(args.window), "steps": len(steps),
              "reference_peak_air_force_N": float(np.max(np.abs(ref[:, 1]))), "variants": VARIANTS, "results": {}}
    for name, run in runs.items():
        d = run["loads"] - ref
        impulse, impulse_ref = float(run["loads"][:, 0] @ steps), float(ref[:, 0] @ steps)
        row = {"wall_s": run["wall_s"], "substeps": run["substeps"], "factorizations": run["factorizations"],
               "impulse_change": impulse / impulse_ref - 1.0 if impulse_ref else None}
        for j, what in enumerate(("total_force_N", "air_force_N", "pitch_moment_Nm", "roll_moment_Nm")):
            row[f"rms_{what}"] = float(np.sqrt(np.mean(d[:, j] ** 2)))
            row[f"max_{what}"] = float(np.max(np.abs(d[:, j])))
        result["results"][name] = row
        print(f"{name:16s} total force: rms {row['rms_total_force_N'] * 1e3:.3f} mN, max "
              f"{row['max_total_force_N'] * 1e3:.3f} mN; air force max {row['max_air_force_N'] * 1e3:.3f} mN; "
              f"impulse {row['impulse_change']:+.2e}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.with_suffix(".json").write_text(json.dumps(result, indent=1))
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i, (name, run) in enumerate(runs.items()):   # one colour per variant in both panels
        top.plot(t[1:] * 1e3, run["loads"][:, 1] * 1e3, lw=1.0, color=f"C{i}", label=name)
        if name != "reference":
            bottom.plot(t[1:] * 1e3, (run["loads"][:, 1] - ref[:, 1]) * 1e3, lw=1.0, color=f"C{i}")
    top.set_ylabel("air bearing force (mN)")
    bottom.set_ylabel("difference to reference (mN)")
    bottom.set_xlabel("time (ms)")
    top.legend(fontsize=8)
    top.set_title(f"sub-step rule along {args.timeseries.parent.name or args.timeseries.name}, "
                  f"{args.window[0] * 1e3:g}-{args.window[1] * 1e3:g} ms")
    fig.tight_layout()
    fig.savefig(args.out.with_suffix(".png"), dpi=120)
    print(f"reference peak air bearing force {result['reference_peak_air_force_N'] * 1e3:.1f} mN; "
          f"wrote {args.out.with_suffix('.json')} and .png")


if __name__ == "__main__":
    main()

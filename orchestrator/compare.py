"""Run one shock case with several bearing models and show where the decoupled ones stop being valid.

Each bearing (a built-in name or the path of a bearing FMU meeting docs/interface.md) runs the same
case, structure, step and coupling through :func:`orchestrator.run.run_case`, into
``out/<bearing>/<case>/``. The built-in ``linear`` bearing is given the static attitude and the
stiffness of the steady Reynolds bearing linearized at the case's static load and the diagonal
of its squeeze damping (:func:`linearized_reynolds`; fmus.airbearing.quasistatic.
reynolds_reference: same design, grid and head-disk forces as the ReynoldsBearing FMU), so it is
the linearization of the same bearing, the paper's decoupled model; ``linear_parameters=False``
keeps the LinearBearing's own defaults. ``bearing_parameters`` ({label: {name: value}}) are set on each
bearing (over the linearization's); the film parameters among them (design, operating point, grid,
scheme, slip, contact, intermolecular, film floor) also shape the Reynolds bearing the linear one is
linearized from.

Written beside the runs:

- ``comparison.json`` and ``comparison.csv``: per bearing its status, wall time and summary values
  (clearance range, disk displacement, bearing force range, pitch and roll ranges, contact); and,
  when a ``reynolds`` run is present (the reference: the dynamic Reynolds bearing), the largest
  deviation of each other bearing's flying height, minimum clearance and force from it, and the
  intervals where the flying height differs from the reference's by more than ``threshold`` (10 %);
- ``flying_height.png``, ``clearance.png``, ``bearing_force.png``, ``pitch.png``, ``roll.png``: the
  time series overlaid;
- ``comparison.md``: the table and, per decoupled model, where it deviates from the reference.
"""
from __future__ import annotations

import csv
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .build import RECIPES, resolve_fmu
from .cases import Case
from .errors import RunError, UsageError
from .results import intervals, read_csv, write_json
from .run import RunSettings, check_fmu, run_case

#: the bearing the others are measured against, when present
REFERENCE = "reynolds"
#: relative clearance deviation from the reference beyond which a model counts as deviating
THRESHOLD = 0.10
#: overlay figures: file stem, column, axis label, scale to the plotted unit
FIGURES = (
    ("flying_height", "slider.flying_height", "flying height (nm)", 1e9),
    ("clearance", "bearing.min_clearance", "min clearance (nm)", 1e9),
    ("bearing_force", "bearing.force", "bearing force (mN)", 1e3),
    ("pitch", "slider.pitch", "pitch (µrad)", 1e6),
    ("roll", "slider.roll", "roll (µrad)", 1e6),
)


@dataclass(frozen=True)
class BearingChoice:
    label: str        # folder name and legend entry
    fmu: Path
    builtin: str      # the RECIPES name, or "" for a user's FMU


def parse_bearings(value: str) -> list[BearingChoice]:
    """``--bearings a,b,...``: built-in names or .fmu paths, at least two, no repeats."""
    items = [v.strip() for v in value.split(",") if v.strip()]
    if len(items) < 2:
        raise UsageError(f"--bearings {value!r}: give at least two bearings to compare, separated by commas "
                         f"(built-in: {', '.join(_bearing_names())}, or paths ending in .fmu)")
    choices, seen = [], set()
    for item in items:
        if not item.endswith(".fmu") and item not in _bearing_names():
            raise UsageError(f"--bearings: {item!r} is not a bearing; choose from {', '.join(_bearing_names())} "
                             "or give the path of a bearing FMU ending in .fmu")
        label = Path(item).stem if item.endswith(".fmu") else item
        if label in seen:
            raise UsageError(f"--bearings: {item!r} is given twice; name each bearing once")
        seen.add(label)
        choices.append(BearingChoice(label, resolve_fmu(item, "--bearings"), "" if item.endswith(".fmu") else item))
    return choices


def _bearing_names() -> list[str]:
    return [name for name in RECIPES if name != "structure"]


def linearized_reynolds(case: Case, given: dict | None = None) -> dict:
    """LinearBearing parameters: the static attitude and K of the steady Reynolds bearing at the case's
    load, and the diagonal of its low-frequency squeeze damping C; that bearing has the film parameters
    (fmus/airbearing/film_parameters.py names) among the values ``given``, the shipped defaults otherwise.

    Only C's diagonal: the full low-frequency C of the default ABS is not positive definite (its
    h-pitch coupling C12 C21 exceeds C11 C22; eigenvalue -7e-9 N m s/rad), so a linear bearing with
    the full matrix has a negatively damped mode and diverges (case I: at 1.13 ms). The squeeze
    damping is frequency dependent; its zero-frequency off-diagonal terms do not hold at the
    shock's frequencies."""
    from fmus.airbearing.film_parameters import film_parameter_vars, film_setup
    from fmus.airbearing.quasistatic import TABLE_GRID, BearingSetup, reynolds_reference

    starts = {v.name: v.start for v in film_parameter_vars(TABLE_GRID)}
    film = {name: value for name, value in (given or {}).items() if name in starts}
    if film:
        try:
            setup = film_setup({**starts, **film}, BearingSetup().design)
        except ValueError as exc:
            raise UsageError(f"--bearing-parameter: {exc}") from None
    else:
        setup = BearingSetup()
    load = case.static_load()
    ref = reynolds_reference(setup, [load["static.preload"], load["static.pitch_moment"], load["static.roll_moment"]])
    params = dict(zip(("static.flying_height", "static.pitch", "static.roll"), map(float, ref.attitude)))
    for symbol, matrix in (("K", ref.stiffness), ("C", np.diag(np.diag(ref.damping)))):
        params.update({f"{symbol}_{i + 1}{j + 1}": float(matrix[i, j]) for i in range(3) for j in range(3)})
    return params


def compare(case: Case, bearings: list[BearingChoice], structure_fmu: Path, settings: RunSettings, out_dir: Path,
            linear_parameters: bool = True, threshold: float = THRESHOLD,
            bearing_parameters: dict[str, dict] | None = None) -> dict:
    """Run ``case`` with every bearing, write the comparison (module docstring), return its JSON content."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    for choice in bearings:
        check_fmu(choice.fmu, "bearing")
    check_fmu(structure_fmu, "structure")
    runs, series = {}, {}
    given = bearing_parameters or {}
    offered = {name: value for values in given.values() for name, value in values.items()}
    for choice in bearings:
        linearized = choice.builtin == "linear" and linear_parameters
        params = {**(linearized_reynolds(case, offered) if linearized else {}), **given.get(choice.label, {})}
        started = time.perf_counter()
        try:
            summary = run_case(case, structure_fmu, choice.fmu, settings, out_dir / choice.label,
                               bearing_parameters=params)
            error = None
        except RunError as exc:   # its results so far are written: compare what there is
            summary, error = None, str(exc)
        folder = out_dir / choice.label / case.name
        if not (folder / "timeseries.csv").is_file():
            runs[choice.label] = {"status": "failed", "error": error, "fmu": str(choice.fmu)}
            continue
        series[choice.label] = read_csv(folder / "timeseries.csv")
        runs[choice.label] = _bearing_summary(series[choice.label], summary, error, choice,
                                              time.perf_counter() - started, linearized, given.get(choice.label, {}))
    reference = REFERENCE if REFERENCE in series else None
    if reference is not None:
        for label, s in series.items():
            if label != reference:
                runs[label]["deviation_from_" + reference] = deviation(s, series[reference], threshold)
    result = {"case": case.name, "description": case.description, "structure_fmu": str(structure_fmu),
              "t_end_s": settings.t_end, "dt_s": settings.dt, "reference": reference, "threshold": threshold,
              "bearings": runs}
    result["figures"] = {stem: str(_overlay(series, column, label, scale, out_dir / f"{stem}.png", case))
                         for stem, column, label, scale in FIGURES if series}
    write_json(out_dir / "comparison.json", result)
    _write_csv(out_dir / "comparison.csv", runs, reference)
    (out_dir / "comparison.md").write_text(report(result))
    return result


def _bearing_summary(s: dict, summary: dict | None, error: str | None, choice: BearingChoice, wall: float,
                     linearized: bool, given: dict) -> dict:
    t = s["time"]
    out = {
        "fmu": str(choice.fmu),
        "status": "completed" if summary is not None else "failed",
        "error": error,
        "t_reached_s": float(t[-1]),
        "wall_time_s": wall,
        "min_clearance_m": float(np.min(s["bearing.min_clearance"])),
        "max_clearance_m": float(np.max(s["bearing.min_clearance"])),
        "max_disk_displacement_m": float(np.max(np.abs(s["disk.displacement"]))),
        "min_bearing_force_N": float(np.min(s["bearing.force"])),
        "max_bearing_force_N": float(np.max(s["bearing.force"])),
        "min_pitch_rad": float(np.min(s["slider.pitch"])),
        "max_pitch_rad": float(np.max(s["slider.pitch"])),
        "min_roll_rad": float(np.min(s["slider.roll"])),
        "max_roll_rad": float(np.max(s["slider.roll"])),
        "max_contact_force_N": float(np.max(s["bearing.contact_force"])),
        "mean_coupling_iterations": float(np.mean(s["coupling.iterations"][1:])) if len(t) > 1 else 0.0,
    }
    if linearized:
        out["parameters"] = ("static attitude and K of the steady Reynolds bearing at the case's static load, "
                             "the diagonal of its low-frequency squeeze damping C")
    if given:
        out["fmu_parameters"] = dict(given)
    return out


def deviation(s: dict, ref: dict, threshold: float = THRESHOLD) -> dict:
    """Largest deviation of ``s`` from ``ref`` over their common times, and where the flying height
    differs by more than ``threshold`` of the reference's (intervals [t0, t1], s).

    The verdict uses the flying height at the reference point (the structure's output, one
    definition for every bearing); the minimum clearance is each bearing's own output (LinearBearing
    takes the lowest corner of a flat ABS, the Reynolds bearings the lowest point of the real
    surface, ~1.4 nm apart at rest for the default slider), so its deviation is reported beside."""
    n = min(len(s["time"]), len(ref["time"]))
    t = ref["time"][:n]
    if n and not np.allclose(s["time"][:n], t, rtol=0, atol=1e-12):
        raise ValueError("the runs have different time points; compare runs made with the same --dt")
    out = {"compared_until_s": float(t[-1]) if n else 0.0}
    for key, column in (("flying_height", "slider.flying_height"), ("clearance", "bearing.min_clearance"),
                        ("force", "bearing.force")):
        d = s[column][:n] - ref[column][:n]
        k = int(np.argmax(np.abs(d)))
        unit = "N" if key == "force" else "m"
        out[f"max_{key}_deviation_{unit}"] = float(d[k])
        out[f"max_{key}_deviation_time_s"] = float(t[k])
        if key != "force":
            out[f"max_relative_{key}_deviation"] = float(np.max(np.abs(d) / np.maximum(np.abs(ref[column][:n]), 1e-12)))
    f_ref = ref["bearing.force"][:n]
    out["max_force_deviation_of_preload"] = float(abs(out["max_force_deviation_N"]) / max(abs(f_ref[0]), 1e-12))
    h, h_ref = s["slider.flying_height"][:n], ref["slider.flying_height"][:n]
    off = np.abs(h - h_ref) > threshold * np.maximum(np.abs(h_ref), 1e-12)
    out["deviating_intervals_s"] = intervals(t, off)
    out["deviating_time_s"] = float(np.sum(np.diff(t)[off[1:]])) if n > 1 else 0.0
    return out


_CSV_FIELDS = ("status", "t_reached_s", "wall_time_s", "min_clearance_m", "max_clearance_m",
               "max_disk_displacement_m", "min_bearing_force_N", "max_bearing_force_N", "min_pitch_rad",
               "max_pitch_rad", "min_roll_rad", "max_roll_rad", "max_contact_force_N", "mean_coupling_iterations")
_DEVIATION_FIELDS = ("max_flying_height_deviation_m", "max_relative_flying_height_deviation",
                     "max_clearance_deviation_m", "max_relative_clearance_deviation", "max_force_deviation_N",
                     "max_force_deviation_of_preload", "deviating_time_s")


def _write_csv(path: Path, runs: dict, reference: str | None) -> Path:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(("bearing",) + _CSV_FIELDS + _DEVIATION_FIELDS)
        for label, r in runs.items():
            dev = r.get(f"deviation_from_{reference}", {}) if reference else {}
            w.writerow((label,) + tuple(r.get(k, "") for k in _CSV_FIELDS) + tuple(dev.get(k, "") for k in
                                                                                    _DEVIATION_FIELDS))
    return path


def _overlay(series: dict, column: str, label: str, scale: float, path: Path, case: Case) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.0, 3.6))
    for name, s in series.items():
        style = {"color": "k", "lw": 1.6} if name == REFERENCE else {"lw": 1.1}
        ax.plot(s["time"] * 1e3, s[column] * scale, label=name, **style)
    ax.set(xlabel="time (ms)", ylabel=label, title=f"Case {case.name} ({case.description}): {label.split(' (')[0]}")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def report(result: dict) -> str:
    """comparison.md: the table, then where each decoupled model leaves the reference."""
    ref = result["reference"]
    lines = [f"# Bearing comparison, case {result['case']} ({result['description']})", "",
             f"{result['t_end_s'] * 1e3:g} ms at dt = {result['dt_s'] * 1e6:g} us, structure {result['structure_fmu']}.",
             "", "| bearing | status | wall time (s) | clearance min..max (nm) | max disk displacement (um) | "
             "bearing force min..max (mN) | pitch min..max (urad) | roll min..max (urad) |",
             "|---|---|---|---|---|---|---|---|"]
    for name, r in result["bearings"].items():
        if "min_clearance_m" not in r:
            lines.append(f"| {name} | {r['status']} | | | | | | |")
            continue
        lines.append(f"| {name} | {r['status']} | {r['wall_time_s']:.1f} | {r['min_clearance_m'] * 1e9:.2f}.."
                     f"{r['max_clearance_m'] * 1e9:.2f} | {r['max_disk_displacement_m'] * 1e6:.1f} | "
                     f"{r['min_bearing_force_N'] * 1e3:.2f}..{r['max_bearing_force_N'] * 1e3:.2f} | "
                     f"{r['min_pitch_rad'] * 1e6:.1f}..{r['max_pitch_rad'] * 1e6:.1f} | "
                     f"{r['min_roll_rad'] * 1e6:.1f}..{r['max_roll_rad'] * 1e6:.1f} |")
    lines.append("")
    if ref is None:
        lines.append(f"No `{REFERENCE}` run to measure the others against: add it to --bearings.")
        return "\n".join(lines) + "\n"
    threshold = result["threshold"]
    lines += [f"## Deviation from the dynamic Reynolds bearing (`{ref}`)", ""]
    for name, r in result["bearings"].items():
        d = r.get(f"deviation_from_{ref}")
        if d is None:
            continue
        where = d["deviating_intervals_s"]
        if where:
            spans = ", ".join(f"{a * 1e3:.3f}-{b * 1e3:.3f} ms" for a, b in where[:8])
            more = f" and {len(where) - 8} more" if len(where) > 8 else ""
            verdict = (f"the flying height differs by more than {threshold:.0%} from the reference during "
                       f"{d['deviating_time_s'] * 1e3:.3f} ms in all: {spans}{more}")
        else:
            verdict = f"the flying height stays within {threshold:.0%} of the reference throughout"
        stopped = d["compared_until_s"] < result["t_end_s"] - 0.5 * result["dt_s"]
        lines.append(f"- **{name}**: {verdict}. Largest flying height deviation "
                     f"{d['max_flying_height_deviation_m'] * 1e9:+.2f} nm "
                     f"({d['max_relative_flying_height_deviation']:.1%}) at "
                     f"{d['max_flying_height_deviation_time_s'] * 1e3:.3f} ms; minimum clearance "
                     f"{d['max_clearance_deviation_m'] * 1e9:+.2f} nm ({d['max_relative_clearance_deviation']:.1%}) at "
                     f"{d['max_clearance_deviation_time_s'] * 1e3:.3f} ms; force "
                     f"{d['max_force_deviation_N'] * 1e3:+.3f} mN ({d['max_force_deviation_of_preload']:.1%} of the "
                     f"static load) at {d['max_force_deviation_time_s'] * 1e3:.3f} ms"
                     + (f" (compared until {d['compared_until_s'] * 1e3:.3f} ms, where a run stopped)" if stopped else "")
                     + ".")
    lines += ["", "The linear bearing is the Reynolds bearing linearized at the static attitude; the quasi-static "
              "bearing keeps the steady nonlinearity but no squeeze film. Where they leave the reference, the "
              "bearing's own dynamics (squeeze damping, nonlinearity far from equilibrium) matter: the paper's "
              "argument for coupling the dynamic air bearing to the structure.", ""]
    for stem, path in result.get("figures", {}).items():
        lines.append(f"![{stem}]({Path(path).name})")
    return "\n".join(lines) + "\n"


"""Convergence of a shock case in the communication step, the coupling tolerance and the contact tolerance.

Runs a case at (dt, tol, ctol), (dt/2, tol, ctol), (dt, tol/10, ctol) and (dt, tol, ctol/4), the
*variants*, into ``out/<case>/<variant>/<case>/`` (ctol the head-disk contact tolerance of the master,
orchestrator/coupling.py: a quarter of it halves a resolved contact's sub-steps, as the error it
bounds grows with h^2, so the last run halves the contacts' steps as the second halves the others),
and reports for each peak value of summary.json the relative
change from the base run:

    change = |value(refined) - value(base)| / max(|value(base)|, floor)

with floors that keep quantities crossing zero meaningful (1 um for displacements, 1 nm for
clearances, 1 mN for forces, 10 nN s for contact impulses, 1 us for the first ramp contact's time);
the events (ramp contact, lift-off, head-disk contact) are 0 or 1, so a change of them is 100 %. The
peaks are taken from the time series over the span both runs reached, so an interrupted variant is
still compared up to where it got (``compared_until_s``).
The defaults of ``hddshock run`` are the coarsest (dt, tol, ctol) whose changes stay below 2 %.

With ``bearing_grid`` (NX, NY) a fifth variant, ``fine_grid``, runs the base settings with the bearing's
``grid.nx``, ``grid.ny`` set to it: the spatial discretization of the air bearing in the coupled response
(for a static attitude alone, docs/airbearing.md has the grid study).

Where the slider lands and bounces, two runs follow each other only so far (a landing is chaotic
at the tolerance's scale, docs/study.md). ``agree_until_s`` is the time up to which the refined
run's minimum clearance stays within AGREEMENT of the base run's (on the base run's times, the
refined run interpolated linearly): peaks reached after it come from a different trajectory;
``apart_s`` lists the stretches where they disagree (a corner contact's depth can differ by a
nanometre and the runs agree again in the lift-off that follows).

A peak is one event's, but a sum over the run (the head-disk contact impulse, SUMS) adds up every
contact of a chaotic stretch too: after case III's five bounces the runs settle through 3 to 27
small contacts of 5-15 nN s each, a different sequence in each run (docs/study.md, "Session 21").
A sum is therefore judged up to ``parted_s``, the start of the last stretch where the runs
disagree (the common end when they never do): over the span where they follow one trajectory but
for short excursions. Its change over the whole span is reported beside it (``whole_span_changes``).

Variants side by side: the runs are independent, so ``workers`` of them run at a time
(orchestrator/workers.py). A variant whose folder already holds a completed run of the same
case, ramp settings, FMU files (SHA-256), step, tolerance and end time is read instead of run again
with ``reuse``: a study of hours can be assembled from runs made separately (``hddshock run
--out ...``, ``--resume``).
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from .cases import Case
from .fmu import file_sha256
from .results import intervals, read_csv
from .run import RunSettings, contact_events, contact_tolerance, peak_values
from .workers import Job, run_jobs

QUANTITIES = {
    "max_disk_displacement_m": 1e-6,
    "min_clearance_m": 1e-9,
    "max_clearance_m": 1e-9,
    "max_contact_force_N": 1e-3,
    "max_ramp_contact_force_N": 1e-3,
    "base_displacement_spindle_max_m": 1e-6,
    "base_displacement_pivot_max_m": 1e-6,
    "head_disk_contact_impulse_Ns": 1e-8,      # runs that record coupling.contact_impulse
    "max_contact_event_impulse_Ns": 1e-8,
    "ramp_contact_first_time_s": 1e-6,
    "ramp_contact": 1.0,                       # events: 0 or 1
    "liftoff": 1.0,
    "head_disk_contact": 1.0,
}
#: the values that add up over a run: judged up to where the runs last part (module docstring)
SUMS = ("head_disk_contact_impulse_Ns",)
#: the refined runs, as convergence.md and the command name them
LABELS = {"half_dt": "half dt", "tight_tolerance": "tolerance/10", "tight_contact": "contact tolerance/4"}
VARIANTS = ("base", *LABELS)
#: the optional variant on a finer bearing grid (``bearing_grid``)
GRID_VARIANT = "fine_grid"
#: the refined run's minimum clearance agrees with the base run's within this fraction of it, or 1 nm
AGREEMENT = 0.02
#: stretches of disagreement closer than this (s) are reported as one
MERGE_GAP = 10e-6
#: the 2 % criterion of the run defaults
CRITERION = 0.02


def relative_changes(base: dict, refined: dict) -> dict[str, float]:
    """The change of each of QUANTITIES both have (module docstring); a time that is None in one run (no ramp
    contact) and not in the other is a change of 100 %."""
    def change(q: str, floor: float) -> float:
        if base[q] is None or refined[q] is None:
            return 0.0 if base[q] is refined[q] else 1.0
        return abs(refined[q] - base[q]) / max(abs(base[q]), floor)
    return {q: change(q, floor) for q, floor in QUANTITIES.items() if q in base and q in refined}


def variant_settings(settings: RunSettings) -> dict[str, RunSettings]:
    """The four runs of the study."""
    coupling = settings.coupling
    return {
        "base": settings,
        "half_dt": replace(settings, dt=settings.dt / 2),
        "tight_tolerance": replace(settings, coupling=replace(coupling, tolerance=coupling.tolerance / 10)),
        "tight_contact": replace(settings, coupling=replace(coupling,
                                                            contact_tolerance=coupling.contact_tolerance / 4)),
    }


def variant_runs(settings: RunSettings, bearing_grid: tuple[int, int] | None = None) -> dict[str, tuple]:
    """The study's runs: variant -> (its settings, its bearing FMU parameters); ``fine_grid`` with ``bearing_grid``."""
    runs = {name: (s, {}) for name, s in variant_settings(settings).items()}
    if bearing_grid is not None:
        runs[GRID_VARIANT] = (settings, {"grid.nx": int(bearing_grid[0]), "grid.ny": int(bearing_grid[1])})
    return runs


def variant_labels(variants, bearing_grid: tuple[int, int] | None = None) -> dict[str, str]:
    """The refined variants' names as convergence.md and the command print them."""
    labels = {name: LABELS[name] for name in variants if name in LABELS}
    if GRID_VARIANT in variants:
        labels[GRID_VARIANT] = f"bearing grid {bearing_grid[0]} x {bearing_grid[1]}"
    return labels


def reusable(folder: Path, case: Case, settings: RunSettings, fmu_sha256: dict,
             bearing_parameters: dict | None = None) -> bool:
    """Whether ``folder`` holds the completed run ``settings`` asks for, made with the FMU files whose
    digests ``fmu_sha256`` gives ({"structure": ..., "bearing": ...}, summary.json's field) and with the
    bearing FMU parameters ``bearing_parameters`` set (none by default; summary.json's ``fmu_parameters``)."""
    path = folder / "summary.json"
    if not path.is_file():
        return False
    try:
        summary = json.loads(path.read_text())
    except json.JSONDecodeError:
        return False
    coupling = summary.get("coupling", {})
    return (summary.get("status") == "completed" and summary.get("case") == case.name
            and summary.get("ramp_enabled") == case.ramp and summary.get("ramp_clearance_m") == settings.ramp_clearance
            and summary.get("ramp_stiffness_N_per_m") == settings.ramp_stiffness
            and summary.get("dt_s") == settings.dt and summary.get("t_end_s") == settings.t_end
            and coupling.get("tolerance") == settings.coupling.tolerance and coupling.get("mode") == settings.coupling.mode
            and coupling.get("contact_tolerance") == contact_tolerance(settings.coupling)
            and coupling.get("contact_floor_preloads") == settings.coupling.contact_floor
            and summary.get("fmu_sha256") == fmu_sha256
            and summary.get("fmu_parameters", {}).get("bearing", {}) == (bearing_parameters or {}))


def study(cases: list[Case], structure_fmu: Path, bearing_fmu: Path, settings: RunSettings, out_dir: Path,
          workers: int = 1, reuse: bool = False, checkpoint_every: int = 0, say=print,
          bearing_grid: tuple[int, int] | None = None, bearing_parameters: dict | None = None) -> dict[str, dict]:
    """Base, half-step, tenth-tolerance and quarter-contact-tolerance runs of ``cases`` (and the finer bearing
    grid's with ``bearing_grid``), every run with ``bearing_parameters`` set; per case its comparison (module
    docstring), also written to ``out_dir/convergence.json`` and ``convergence.md``.

    A variant that fails or is interrupted is compared up to where it got. On an interrupt the
    comparison of what was computed is written before KeyboardInterrupt goes on."""
    out_dir = Path(out_dir)
    started = time.time()
    jobs, reused = [], set()
    digests = {"structure": file_sha256(structure_fmu), "bearing": file_sha256(bearing_fmu)} if reuse else None
    runs_of = variant_runs(settings, bearing_grid)
    for case in cases:
        for name, (s, own) in runs_of.items():
            folder = out_dir / case.name / name
            parameters = {**(bearing_parameters or {}), **own}
            if reuse and reusable(folder / case.name, case, s, digests, parameters):
                say(f"case {case.name} {name}: reusing the completed run in {folder / case.name}")
                reused.add((case.name, name))
            else:
                jobs.append(Job(case, replace(s, progress_label=f"{case.name} {name}"), folder, parameters))
    try:
        run_jobs(jobs, structure_fmu, bearing_fmu, workers, checkpoint_every=checkpoint_every)
    finally:
        results = {}
        for case in cases:
            runs = {}
            for name in runs_of:   # the runs reused or written now; a folder's older run is not this study's
                folder = out_dir / case.name / name / case.name
                summary = folder / "summary.json"
                if (case.name, name) in reused or (summary.is_file() and summary.stat().st_mtime >= started):
                    runs[name] = folder
            results[case.name] = compare(case, runs, settings, tuple(runs_of), bearing_grid)
        _write(out_dir, results)
    return results


def compare(case: Case, runs: dict[str, Path], settings: RunSettings, variants: tuple[str, ...] = VARIANTS,
            bearing_grid: tuple[int, int] | None = None) -> dict:
    """The comparison of one case's ``variants`` from the time series in the folders ``runs`` (variant -> run
    folder; a variant missing there was not run); ``bearing_grid`` that of the fine_grid variant."""
    summaries = {name: json.loads((folder / "summary.json").read_text()) for name, folder in runs.items()}
    result = {"case": case.name, "dt_s": settings.dt, "tolerance": settings.coupling.tolerance,
              "contact_tolerance": contact_tolerance(settings.coupling),
              "bearing_grid": None if bearing_grid is None else [int(n) for n in bearing_grid],
              "labels": variant_labels(variants, bearing_grid),
              "status": {name: summaries[name]["status"] if name in runs else "not run" for name in variants},
              "summaries": {}, "changes": {}, "compared_until_s": {}, "agree_until_s": {}, "apart_s": {},
              "parted_s": {}, "whole_span_changes": {}}
    if "base" not in runs:
        return result
    series = {name: read_csv(folder / "timeseries.csv") for name, folder in runs.items()}
    base = series["base"]
    for name in variants:
        if name not in series:
            continue
        refined = series[name]
        until = min(base["time"][-1], refined["time"][-1])
        values = _peaks(refined, until)
        result["summaries"][name] = values | {"t_reached_s": float(refined["time"][-1]),
                                              "mean_iterations": summaries[name]["coupling"]["mean_iterations"],
                                              "wall_time_s": summaries[name]["wall_time_s"]}
        if name != "base":
            changes = relative_changes(_peaks(base, until), values)
            stretches = apart(base, refined)
            parted = stretches[-1][0] if stretches else float(until)
            sums = relative_changes(_sums(base, parted), _sums(refined, parted))
            result["whole_span_changes"][name] = {q: changes[q] for q in sums}
            result["changes"][name] = changes | sums
            result["compared_until_s"][name] = float(until)
            result["agree_until_s"][name] = agree_until(base, refined)
            result["apart_s"][name] = stretches
            result["parted_s"][name] = float(parted)
    return result


def _off(base: dict, refined: dict) -> tuple[np.ndarray, np.ndarray]:
    """The base run's times within the common span and where the minimum clearances disagree there."""
    t = base["time"]
    t = t[t <= refined["time"][-1]]
    c_base = base["bearing.min_clearance"][: t.size]
    c_refined = np.interp(t, refined["time"], refined["bearing.min_clearance"])
    return t, np.abs(c_refined - c_base) > np.maximum(AGREEMENT * np.abs(c_base), 1e-9)


def agree_until(base: dict, refined: dict) -> float:
    """The last time (s) up to which the refined run's minimum clearance agrees with the base run's
    (module docstring); the common end time if they agree throughout."""
    t, off = _off(base, refined)
    first = np.flatnonzero(off)
    return float(t[max(first[0] - 1, 0)] if first.size else t[-1])


def apart(base: dict, refined: dict) -> list[list[float]]:
    """The [start, end] times (s) where the minimum clearances disagree, those MERGE_GAP apart joined."""
    t, off = _off(base, refined)
    return intervals(t, off, MERGE_GAP)


def worst_change(result: dict) -> float:
    changes = [v for c in result["changes"].values() for v in c.values()]
    return max(changes) if changes else math.nan


def _samples_until(series: dict, until: float) -> int:
    """How many samples of a run lie at or before ``until`` (s; a time of the other run, to its rounding)."""
    return int(np.searchsorted(series["time"], until * (1 + 1e-12), side="right"))


def _peaks(series: dict, until: float) -> dict:
    """The peak values, and the contact impulses where the run records them, up to ``until``."""
    n = _samples_until(series, until)
    values = peak_values(lambda name: series[name], slice(0, n))
    if "coupling.contact_impulse" in series:
        events = contact_events(lambda name: series[name][:n])
        values |= _sums(series, until)
        values["max_contact_event_impulse_Ns"] = max((e["impulse_Ns"] for e in events), default=0.0)
    return values


def _sums(series: dict, until: float) -> dict:
    """The SUMS a run records, up to ``until`` (s; the last sample not after it)."""
    if "coupling.contact_impulse" not in series:
        return {}
    n = _samples_until(series, until)
    return {"head_disk_contact_impulse_Ns": float(series["coupling.contact_impulse"][n - 1])}


def _write(out_dir: Path, results: dict) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "convergence.json").write_text(json.dumps(results, indent=2) + "\n")
    (out_dir / "convergence.md").write_text(markdown(results))


def markdown(results: dict) -> str:
    """convergence.md: per case, each peak value in the study's runs and its change, against the 2 % criterion."""
    grid = any(r.get("bearing_grid") for r in results.values())
    lines = ["# Convergence in the communication step, the coupling tolerance" + (", the contact tolerance and the "
             "bearing grid" if grid else " and the contact tolerance"), "",
             f"Change = |refined - base| / max(|base|, floor); criterion {CRITERION:.0%}. Peaks over the span "
             "both runs reached; 'agree until': the refined run's minimum clearance within "
             f"{AGREEMENT:.0%} (or 1 nm) of the base run's up to then; 'apart': where it is not (stretches less "
             f"than {MERGE_GAP * 1e6:g} us apart joined); 'parted': the start of the last such stretch. Sums over "
             f"the run ({', '.join(SUMS)}) are judged up to 'parted' (the values shown are the whole span's). "
             "Events: yes or no.", ""]
    for name, r in results.items():
        ctol = r.get("contact_tolerance")
        lines += [f"## Case {name} (dt = {r['dt_s']:g} s, tolerance {r['tolerance']:g}"
                  f"{'' if ctol is None else f', contact tolerance {ctol:g}'})", ""]
        lines += ["| run | status | reached | compared to | agree until | apart | parted | passes/step | wall |",
                  "|---|---|---|---|---|---|---|---|---|"]
        ms = lambda t: "" if t is None else f"{t * 1e3:.4g} ms"
        labels = r.get("labels", LABELS)
        for v in r["status"]:
            s = r["summaries"].get(v)
            if s is None:
                lines.append(f"| {v} | {r['status'][v]} | | | | | | | |")
                continue
            lines.append(f"| {v} | {r['status'][v]} | {ms(s['t_reached_s'])} | {ms(r['compared_until_s'].get(v))} | "
                         f"{ms(r['agree_until_s'].get(v))} | {_stretches(r['apart_s'].get(v))} | "
                         f"{ms(r.get('parted_s', {}).get(v))} | "
                         f"{_fmt(s.get('mean_iterations'), '.2f')} | {_fmt(s.get('wall_time_s'), '.0f', ' s')} |")
        lines += ["", "| value | base | " + " | ".join(f"{label} | change" for label in labels.values()) + " |",
                  "|---|---|" + "---|---|" * len(labels)]
        for q in QUANTITIES:
            if q not in r["summaries"].get("base", {}):
                continue
            row = [q, _value(r["summaries"]["base"][q])]
            for v in labels:
                change = r["changes"].get(v, {}).get(q)
                whole = r.get("whole_span_changes", {}).get(v, {}).get(q)
                row += [_value(r["summaries"].get(v, {}).get(q, "")),
                        "" if change is None else f"{change:.2%} {'ok' if change < CRITERION else 'over'}"
                        + ("" if whole is None else f" to {r['parted_s'][v] * 1e3:.4g} ms (whole span {whole:.2%})")]
            lines.append("| " + " | ".join(row) + " |")
        lines.append("")
    return "\n".join(lines)


def _stretches(spans: list | None, shown: int = 6) -> str:
    if not spans:
        return "" if spans is None else "none"
    text = ", ".join(f"{a * 1e3:.4g}-{b * 1e3:.4g}" for a, b in spans[:shown])
    return text + (f", ... ({len(spans)} in all)" if len(spans) > shown else "") + " ms"


def _fmt(value, spec: str, unit: str = "") -> str:
    return "" if value is None else f"{value:{spec}}{unit}"


def _value(value) -> str:
    """A summary value in the table: an event yes or no, a time that did not occur 'none'."""
    if isinstance(value, bool):
        return "yes" if value else "no"
    return "none" if value is None else value if isinstance(value, str) else f"{value:.5g}"

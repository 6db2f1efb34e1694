"""Where a window of a coupled run spends its time: every accepted master sub-step, with the passes of its
given-up attempts.

    python benchmarks/trace_window.py RESULTS/II --t-end 2.96e-3 --out DIR [--coupling lost_passes=4]
        [--bearing solver.refresh_clearance=2e-8] [--dynamic-py FILE] [--min-depth D --from T]

RESULTS/II is a case folder with a checkpoint (``hddshock run --checkpoint-every N``). The checkpoint is
copied to DIR (its FMUs with it; ``--dynamic-py`` replaces the bearing FMU's
airbearing/reynolds/dynamic.py, to set two solver versions side by side on one machine), its settings
changed as asked, and the run resumed to ``--t-end``. ``--min-depth D --from T`` splits every
communication step from T on into at least 2^D sub-steps (a reference with finer master steps).

``--bearing`` sets parameters before the checkpoint's states are restored, and an FMU state holds every
variable value (fmus/fmi/slave.py). A parameter the bearing turns into its solver settings at
initialization (``solver.*``) takes the new value; one it reads from its values at every step
(``linearization.interval``) is put back to the checkpoint's: change those in a run from t = 0.

Writes DIR/trace.csv, one row per accepted (sub-)step: its start t and length h (s), the wall time since the
previous accepted one (s, the attempts given up before it included), all passes made for it, the passes of the
accepted attempt, whether it ended in head-disk contact and its contact force (N); DIR/passes.csv, one row per
coupling pass: its attempt (a number), t and h (s), wall time (s), the bearing's minimum clearance (m) and
contact force (N) at the pass's end, the bearing's sub-steps, factorizations and chord iterations in it, and
how its attempt ended (converged, also when the step is then iterated again as an impact step; "converged,
contact" when it converged and was halved for a contact force it did not resolve; otherwise the coupling's
reason for giving it up: contact (a first pass from flight far into a contact), lost, stalled, not converged,
rejected; a pass an FMU refuses is not recorded); and DIR/trace.json: totals, the wall time in sub-steps that
needed a halving, per sub-step length, per attempt outcome and per band of the passes' clearance, and the
contact impulse of the window. Run two variants at a time on the two cores and compare them with each other
only.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import shutil
import time
import zipfile
from dataclasses import fields
from pathlib import Path

import numpy as np

from orchestrator import coupling
from orchestrator.checkpoint import resume_run
from orchestrator.fmu import file_sha256
from orchestrator.results import read_csv


def _value(text: str):
    """A NAME=VALUE value: JSON (numbers, true/false, Infinity), a float Python reads (inf, 1e5), else the text."""
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def _pairs(items: list[str], flag: str, known: set[str] | None = None) -> dict:
    """NAME=VALUE items as a dict; with ``known``, a name outside it is refused (a resume drops such fields)."""
    out = {}
    for item in items:
        if "=" not in item:
            raise SystemExit(f"{flag} {item!r}: write NAME=VALUE")
        name, value = item.split("=", 1)
        if known is not None and name not in known:
            raise SystemExit(f"{flag} {name!r}: not a field of CouplingSettings ({', '.join(sorted(known))})")
        out[name] = _value(value)
    return out


def _replace_in_zip(fmu: Path, suffix: str, data: bytes) -> None:
    tmp = fmu.with_suffix(".tmp")
    replaced = 0
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            body = zin.read(item.filename)
            if item.filename.endswith(suffix):
                body, replaced = data, replaced + 1
            zout.writestr(item, body)
    if replaced != 1:
        tmp.unlink()
        raise SystemExit(f"--dynamic-py: {fmu} holds {replaced} files ending in {suffix}, not one")
    tmp.replace(fmu)


def prepare(case_dir: Path, out: Path, t_end: float, coupling_settings: dict, bearing: dict,
            dynamic_py: Path | None) -> tuple[Path, float]:
    """Copy the checkpoint of ``case_dir`` into ``out``/<case> with the changes asked for; returns that folder
    and the time (s) the checkpoint resumes from."""
    source = case_dir / "checkpoint"
    if not (source / "run.json").is_file():
        raise SystemExit(f"{case_dir}: no checkpoint (run it with --checkpoint-every N)")
    run = json.loads((source / "run.json").read_text())
    target = out / run["case"]["name"]
    shutil.rmtree(target, ignore_errors=True)
    shutil.copytree(source, target / "checkpoint")
    ck = target / "checkpoint"
    fmus = {role: ck / "fmus" / f"{role}.fmu" for role in ("structure", "bearing")}
    if dynamic_py is not None:
        _replace_in_zip(fmus["bearing"], "airbearing/reynolds/dynamic.py", dynamic_py.read_bytes())
    run["fmus"] = {role: str(path.resolve()) for role, path in fmus.items()}
    run["sha256"] = {role: file_sha256(path) for role, path in fmus.items()}
    run["settings"]["t_end"] = t_end
    run["settings"]["coupling"].update(coupling_settings)
    run["bearing_parameters"].update(bearing)
    (ck / "run.json").write_text(json.dumps(run))
    return target, run["step"] * run["settings"]["dt"]


#: bearing outputs read after every pass (passes.csv): bearing.substeps is the pass's own count, the two
#: counters after it count over the run (passes.csv has their increase over the attempt's start state)
PASS_OUTPUTS = ("bearing.min_clearance", "bearing.contact_force", "bearing.substeps", "bearing.factorizations",
                "bearing.chord_iterations")


def trace(folder: Path, rows: list, passes: list, min_depth: int = 0, t_from: float = np.inf) -> tuple[dict, int]:
    """Resume ``folder`` with every accepted (sub-)step recorded into ``rows`` and every pass into ``passes``
    (the passes.csv columns); returns the run's summary and the master's pass count at the start of the
    window."""
    converge, step = coupling.CoupledSystem._converge, coupling.CoupledSystem.step
    one_pass, iterate = coupling.CoupledSystem._pass, coupling.CoupledSystem._iterate
    clock, start = [time.perf_counter()], []
    attempt = {"number": 0, "counters": None}

    def outputs(system) -> np.ndarray:
        if not hasattr(system, "_trace_refs"):
            system._trace_refs = system.bearing.refs(PASS_OUTPUTS)
        return system.bearing.get_reals(system._trace_refs)

    def traced_iterate(system, t, h, s_state, b_state, impact=False, can_halve=False, onset=math.inf):
        attempt["number"] += 1
        attempt["counters"] = outputs(system)[3:]      # the step's start state: each pass restores it
        first, outcome = len(passes), "error"
        try:
            result = iterate(system, t, h, s_state, b_state, impact, can_halve, onset)
            outcome = "converged"
            return result
        except coupling.CouplingError as exc:
            outcome = exc.reason
            raise
        finally:
            for row in passes[first:]:
                row[-1] = outcome

    def traced_pass(system, t, h, x, impact=False):
        began = time.perf_counter()
        result = one_pass(system, t, h, x, impact)
        wall = time.perf_counter() - began
        out = outputs(system)
        passes.append([attempt["number"], t, h, wall, out[0], out[1], out[2], *(out[3:] - attempt["counters"]), ""])
        return result

    def traced_converge(system, t, h, s_state, b_state, can_halve):
        try:
            report = converge(system, t, h, s_state, b_state, can_halve)
        except coupling.CouplingError as exc:
            if exc.reason == "contact":     # an attempt that converged, given up for its contact error
                for row in reversed(passes):
                    if row[0] != attempt["number"]:
                        break
                    row[-1] = "contact" if row[-1] == "contact" else "converged, contact"
            raise
        now = time.perf_counter()
        rows.append([t, h, now - clock[0], system.passes, report.iterations, int(system.contact),
                     system.contact_force])
        clock[0] = now
        return report

    def forced_step(system, t, h):
        if not start:
            start.append(system.passes)
            clock[0] = time.perf_counter()
        if t >= t_from:
            system.start_depth = max(system.start_depth, min_depth)
        return step(system, t, h)

    coupling.CoupledSystem._converge = traced_converge
    coupling.CoupledSystem.step = forced_step
    coupling.CoupledSystem._pass, coupling.CoupledSystem._iterate = traced_pass, traced_iterate
    try:
        return resume_run(folder, progress=True, checkpoint_every=0), (start or [0])[0]
    finally:
        coupling.CoupledSystem._converge, coupling.CoupledSystem.step = converge, step
        coupling.CoupledSystem._pass, coupling.CoupledSystem._iterate = one_pass, iterate


#: bands of the passes' end clearance (m) in trace.json
CLEARANCE_BANDS = (-np.inf, -1e-6, -1e-7, -1e-8, 0.0, 1e-8, 1e-7, np.inf)


def pass_totals(passes: list) -> dict:
    """trace.json's per-outcome and per-clearance-band totals of the passes.csv rows."""
    outcome = np.array([row[-1] for row in passes])
    wall, clearance, substeps, factorizations = (np.array([row[i] for row in passes], float) for i in (3, 4, 6, 7))

    def totals(m: np.ndarray) -> dict:
        n = int(m.sum())
        return {"passes": n, "wall_s": float(wall[m].sum()),
                "mean_wall_ms": 1e3 * float(wall[m].mean()) if n else None,
                "mean_bearing_substeps": float(substeps[m].mean()) if n else None,
                "mean_factorizations": float(factorizations[m].mean()) if n else None}

    by_band = {}
    for lo, hi in zip(CLEARANCE_BANDS[:-1], CLEARANCE_BANDS[1:]):
        in_band = (clearance >= lo) & (clearance < hi)
        by_band[f"{lo:g}..{hi:g} m"] = {o: totals(in_band & (outcome == o)) for o in sorted(set(outcome))}
    return {"per_outcome": {o: totals(outcome == o) for o in sorted(set(outcome))}, "per_clearance": by_band}


def report(rows: list, start_passes: int, series: dict, t0: float) -> tuple[np.ndarray, dict]:
    """The trace.csv table and the trace.json totals of a window that started at t0 with ``start_passes``."""
    t, h, wall, passes_total, accepted, contact, force = (np.array(c, float) for c in zip(*rows))
    passes = np.diff(np.r_[start_passes, passes_total])
    lost = passes - accepted
    given_up = lost > 0
    impulse = series["coupling.contact_impulse"]
    k0 = int(np.argmin(np.abs(series["time"] - t0)))
    per_h = {f"{value:.4g}": {"substeps": int(np.sum(h == value)), "wall_s": float(wall[h == value].sum()),
                              "passes": int(passes[h == value].sum())} for value in np.unique(h)[::-1]}
    table = np.column_stack([t, h, wall, passes, accepted, contact, force])
    return table, {
        "window_s": [float(t[0]), float(t[-1] + h[-1])],
        "wall_s": float(wall.sum()),
        "substeps": int(t.size),
        "passes": int(passes.sum()),
        "lost_passes": int(lost.sum()),
        "substeps_with_lost_attempts": int(given_up.sum()),
        "wall_in_substeps_with_lost_attempts_s": float(wall[given_up].sum()),
        "contact_impulse_Ns": float(impulse[-1] - impulse[k0]),
        "min_clearance_m": float(np.min(series["bearing.min_clearance"][k0:])),
        "per_substep_length_s": per_h,
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("case_dir", type=Path)
    p.add_argument("--t-end", type=float, required=True)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--coupling", nargs="*", default=[], metavar="NAME=VALUE", help="CouplingSettings fields")
    p.add_argument("--bearing", nargs="*", default=[], metavar="NAME=VALUE", help="bearing FMU parameters")
    p.add_argument("--dynamic-py", type=Path, default=None)
    p.add_argument("--min-depth", type=int, default=0)
    p.add_argument("--from", dest="t_from", type=float, default=0.0)
    args = p.parse_args()
    changes = {"coupling": _pairs(args.coupling, "--coupling", {f.name for f in fields(coupling.CouplingSettings)}),
               "bearing": _pairs(args.bearing, "--bearing")}
    folder, t0 = prepare(args.case_dir, args.out, args.t_end, changes["coupling"], changes["bearing"],
                         args.dynamic_py)
    rows: list = []
    passes: list = []
    summary, start_passes = trace(folder, rows, passes, args.min_depth, args.t_from if args.min_depth else np.inf)
    series = read_csv(folder / "timeseries.csv")
    table, result = report(rows, start_passes, series, t0)
    result["passes_by"] = pass_totals(passes)
    result.update({"case": folder.name, **changes,
                   "dynamic_py": str(args.dynamic_py) if args.dynamic_py else None,
                   "min_depth": args.min_depth, "from_s": args.t_from, "status": summary["status"]})
    with open(args.out / "trace.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["t [s]", "h [s]", "wall [s]", "passes [1]", "accepted passes [1]", "contact [1]",
                         "contact force [N]"])
        writer.writerows(table.tolist())
    with open(args.out / "passes.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["attempt [1]", "t [s]", "h [s]", "wall [s]", "min clearance [m]", "contact force [N]",
                         "bearing sub-steps [1]", "factorizations [1]", "chord iterations [1]", "outcome"])
        writer.writerows(passes)
    (args.out / "trace.json").write_text(json.dumps(result, indent=1))
    print(json.dumps({k: v for k, v in result.items() if k not in ("per_substep_length_s", "passes_by")}, indent=1))
    print(json.dumps(result["passes_by"]["per_outcome"], indent=1))


if __name__ == "__main__":
    main()

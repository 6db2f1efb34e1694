"""Run one case: load the FMUs, start in equilibrium, step the coupled system, write results.

A run that fails midway (coupling not converged, an FMU error, Ctrl-C) still writes the time
series computed so far and a summary.json whose ``status`` says what happened; then the error
is raised again for the command line to report. Ctrl-C stops between two steps (and writes a
checkpoint when the run keeps them; orchestrator/interrupt.py); without a terminal, a line every
minute reports the run's progress (orchestrator/progress.py).

BLAS runs on one thread during a run (threadpoolctl, whatever OPENBLAS_NUM_THREADS the caller's
process started with): the FMUs' dense and sparse solves are far too small to gain from threads, and
two runs side by side on a 2-core machine, each with a BLAS pool of 2 spinning threads, took 3.7x
as long as with one (docs/interoperability.md). One thread also makes a run's rounding, and so its
trajectory, the same from the command line and from a script.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from .cases import Case
from .contract import require
from .coupling import RAMP_FORCES, CoupledSystem, CouplingSettings
from .errors import RunError, UsageError
from .fmu import Fmu, FmuError, file_sha256, read_description
from .interrupt import StopRequest
from .progress import RunProgress
from .ramp import RampContact
from .results import Recorder, runs_of, write_json

#: the minimum clearance above which the slider counts as lifted off the disk: two orders of
#: magnitude above the ~11 nm flying height, where the air bearing no longer carries the slider
LIFTOFF_CLEARANCE = 1e-6  # m
#: slider tilt against the disk beyond which a run leaves what the models describe. A lifted slider
#: over a disk bent by 500-700 um tilts by up to ~0.12 rad against it in our runs (disk slope and
#: load-beam bending; the linear gimbal has no limiters); the travel a real gimbal's limiters and
#: dimple allow is tens of um over the slider's half-length (0.4 mm), ~0.1 rad. Twice that is
#: beyond any suspension: the models no longer describe the motion
MAX_MODELLED_TILT = 0.2  # rad
#: the largest head-disk contact force at the ends of a step's accepted sub-steps (N): the peaks of the contacts
#: the master resolves in sub-steps (orchestrator/coupling.py), which fall between the recorded steps
PEAK_FORCE = "coupling.peak_contact_force"
#: the lowest minimum clearance at the ends of a step's accepted sub-steps (m): the deepest point of a resolved contact
LOWEST_CLEARANCE = "coupling.lowest_clearance"


def _sub_step_extreme(col, name: str, fallback: str) -> np.ndarray:
    try:
        return col(name)
    except (KeyError, ValueError):   # a time series written before the master recorded it
        return col(fallback)


def contact_force_peaks(col) -> np.ndarray:
    """The recorded steps' largest contact force (N): PEAK_FORCE, or ``bearing.contact_force`` at the steps'
    ends in a time series written before the master recorded it."""
    return _sub_step_extreme(col, PEAK_FORCE, "bearing.contact_force")


def lowest_clearances(col) -> np.ndarray:
    """The recorded steps' lowest minimum clearance (m): LOWEST_CLEARANCE, or ``bearing.min_clearance``."""
    return _sub_step_extreme(col, LOWEST_CLEARANCE, "bearing.min_clearance")


@dataclass(frozen=True)
class RunSettings:
    t_end: float = 5e-3
    dt: float = 1e-6
    coupling: CouplingSettings = CouplingSettings()
    ramp_stiffness: float = 1e5
    ramp_clearance: float = 180e-6
    progress: bool = True
    progress_position: int = 0   # the terminal line of the progress bar (cases side by side, orchestrator/workers.py)
    progress_label: str = ""     # names the run in its progress bar and log lines (default: the case's name)

    def __post_init__(self):
        if not (math.isfinite(self.dt) and self.dt > 0.0):
            raise UsageError(f"--dt {self.dt!r}: the communication step must be a positive number of seconds (e.g. 1e-6)")
        if not (math.isfinite(self.t_end) and self.t_end > 0.0):
            raise UsageError(f"--t-end {self.t_end!r}: the end time must be a positive number of seconds (e.g. 5e-3)")
        if self.dt > self.t_end:
            raise UsageError(f"--dt {self.dt!r} is longer than --t-end {self.t_end!r}")


def check_fmu(path: Path, role: str) -> None:
    """Reject, before any run, an FMU that is unreadable or breaks the contract."""
    require(read_description(path), role, path)


def run_case(case: Case, structure_fmu: Path, bearing_fmu: Path, settings: RunSettings, out_dir: Path,
             bearing_parameters: dict | None = None, structure_parameters: dict | None = None,
             checkpoint_every: int = 0, resume=None) -> dict:
    """Simulate ``case``; writes out_dir/<case>/timeseries.csv and summary.json, returns the summary.

    ``structure_parameters`` are set on the structure after the case's own (an SSP package's values);
    ``checkpoint_every`` > 0 writes a checkpoint every so many steps and at the end, and ``resume``
    (an :class:`orchestrator.checkpoint.Checkpoint`) continues from one (orchestrator/checkpoint.py).
    """
    from .checkpoint import Checkpoints, describe

    folder = Path(out_dir) / case.name
    folder.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    n_steps = int(round(settings.t_end / settings.dt))
    with Fmu(structure_fmu, "structure") as structure, Fmu(bearing_fmu, "bearing") as bearing, \
            threadpool_limits(limits=1, user_api="blas"):   # after the FMUs loaded every BLAS they use
        ramp = RampContact(case.ramp, settings.ramp_stiffness, settings.ramp_clearance)
        system = CoupledSystem(structure, bearing, ramp, settings.coupling)
        try:
            static = system.start(
                0.0, settings.t_end, case.static_load(),
                {"structure.model": case.structure_model, "ramp.clearance": settings.ramp_clearance,
                 **case.shock.parameters(), **(structure_parameters or {})},
                bearing_parameters or {},
            )
        except FmuError as exc:
            raise RunError(f"case {case.name}: initialization at t = 0 s failed (no results): {exc}") from None
        s_names = _real_outputs(structure)
        b_names = _real_outputs(bearing)
        s_refs, b_refs = structure.refs(s_names), bearing.refs(b_names)
        units = [_unit(structure, n) for n in s_names] + [_unit(bearing, n) for n in b_names]
        recorder = Recorder(s_names + b_names + list(RAMP_FORCES) + ["coupling.iterations", "coupling.residual",
                                                                     "coupling.contact_impulse", PEAK_FORCE,
                                                                     LOWEST_CLEARANCE],
                            units + ["N", "N", "1", "1", "N.s", "N", "m"], capacity=n_steps + 1)

        def record(t: float, iterations: int, residual: float) -> None:
            values = np.concatenate([structure.get_reals(s_refs, s_names), bearing.get_reals(b_refs, b_names),
                                     system.history[-1][3:], [iterations, residual, system.contact_impulse,
                                                              system.step_peak_force, system.step_lowest_clearance]])
            recorder.add(t, values)

        checkpoints = None
        if checkpoint_every or resume is not None:
            checkpoints = Checkpoints(folder, checkpoint_every, describe(
                case, structure_fmu, bearing_fmu, settings, bearing_parameters or {}, structure_parameters or {}))
        first = resume.restore(system, recorder) if resume is not None else 0
        if resume is None:
            record(0.0, 0, 0.0)
        status, error = "completed", None
        t = first * settings.dt
        clearance = recorder.names.index("bearing.min_clearance")
        stop = StopRequest(f"case {case.name}")
        try:
            with stop, RunProgress(settings.progress_label or case.name, n_steps, first, settings.progress,
                                   position=settings.progress_position) as progress:
                for k in range(first, n_steps):
                    t = k * settings.dt
                    report = system.step(t, settings.dt)
                    record(t + settings.dt, report.iterations, report.residual)
                    progress.update(k + 1, t + settings.dt, report.iterations, report.substeps,
                                    recorder.data[-1, clearance])
                    if checkpoints is not None:
                        checkpoints.after_step(k + 1, n_steps, system, recorder)
                    if stop.requested:  # between two steps: a consistent state to resume from
                        if checkpoints is not None:
                            checkpoints.save(k + 1, system, recorder)
                        raise KeyboardInterrupt
        except KeyboardInterrupt:
            status, error = "interrupted", "interrupted by the user"
        except (FmuError, RuntimeError) as exc:
            if stop.requested:  # a second Ctrl-C inside an FMU's doStep: the FMU reports it as an error
                status, error = "interrupted", f"interrupted by the user inside a step ({exc})"
            else:
                status, error = "failed", str(exc) if "t = " in str(exc) else f"in the step from t = {t:.9g} s: {exc}"
    summary = summarize(case, recorder, settings, static, status, error, time.perf_counter() - started)
    summary["coupling"]["halved_steps"] = system.halved_steps
    summary["coupling"]["impact_steps"] = system.impact_steps
    summary["coupling"]["unresolved_contact_steps"] = system.unresolved_steps
    summary["coupling"]["chord_steps"] = system.chord_steps
    summary["coupling"]["passes"] = system.passes
    summary["bearing_fmu"] = str(bearing_fmu)
    summary["structure_fmu"] = str(structure_fmu)
    summary["fmu_parameters"] = {"bearing": dict(bearing_parameters or {}), "structure": dict(structure_parameters or {})}
    summary["fmu_sha256"] = {"structure": file_sha256(structure_fmu), "bearing": file_sha256(bearing_fmu)}
    summary["files"] = {"timeseries": str(recorder.write_csv(folder / "timeseries.csv")),
                        "contacts": str(write_contacts(folder / "contacts.csv", contact_events(recorder.column)))}
    write_json(folder / "summary.json", summary)
    if status == "interrupted":
        raise KeyboardInterrupt
    if status == "failed":
        raise RunError(f"case {case.name}: {error} (results up to t = {summary['t_reached_s']:.6g} s kept in {folder})")
    return summary


def peak_values(col, upto: slice) -> dict:
    """The peak values summary.json reports, and its events (ramp contact and its first time, lift-off,
    head-disk contact), over the samples ``upto`` (``col(name)``: a recorded column)."""
    clearance = col("bearing.min_clearance")[upto]
    ramp_force = np.maximum(col("ramp.top_force"), col("ramp.bottom_force"))[upto]
    touching = np.flatnonzero(ramp_force > 0.0)
    peaks = {
        "max_disk_displacement_m": float(np.max(np.abs(col("disk.displacement")[upto]))),
        "min_clearance_m": float(np.min(lowest_clearances(col)[upto])),
        "max_clearance_m": float(np.max(clearance)),
        "max_contact_force_N": float(np.max(contact_force_peaks(col)[upto])),
        "max_ramp_contact_force_N": float(np.max(ramp_force)),
        "base_displacement_spindle_max_m": float(np.max(np.abs(col("base.displacement_spindle")[upto]))),
        "base_displacement_pivot_max_m": float(np.max(np.abs(col("base.displacement_pivot")[upto]))),
    }
    return peaks | {
        "ramp_contact": bool(touching.size),
        "ramp_contact_first_time_s": float(col("time")[upto][touching[0]]) if touching.size else None,
        "liftoff": bool(peaks["max_clearance_m"] > LIFTOFF_CLEARANCE),
        "head_disk_contact": bool(peaks["max_contact_force_N"] > 0.0 or peaks["min_clearance_m"] <= 0.0),
    }


def contact_events(col) -> list[dict]:
    """The head-disk contacts of a recording, one per run of consecutive steps that added contact impulse
    (``coupling.contact_impulse``, so a contact within one step's sub-steps counts): its start (the start
    of its first step) and end (s), impulse (N s) and the largest contact force sampled at the ends of
    accepted sub-steps (N, contact_force_peaks)."""
    t, impulse, force = col("time"), col("coupling.contact_impulse"), contact_force_peaks(col)
    added = np.r_[False, np.diff(impulse) > 0.0]   # rows whose step added impulse
    return [{"start_s": float(t[first - 1]), "end_s": float(t[last]),
             "impulse_Ns": float(impulse[last] - impulse[first - 1]),
             "max_sampled_force_N": float(np.max(force[first:last + 1]))} for first, last in runs_of(added)]


def write_contacts(path: Path, events: list[dict]) -> Path:
    """contacts.csv: one row per head-disk contact (contact_events), SI units in the header."""
    header = "start [s],end [s],impulse [N.s],max sampled force [N]"
    rows = np.array([[e["start_s"], e["end_s"], e["impulse_Ns"], e["max_sampled_force_N"]] for e in events])
    np.savetxt(path, rows.reshape(-1, 4), delimiter=",", header=header, comments="", fmt="%.10g")
    return path


def summarize(case: Case, rec: Recorder, settings: RunSettings, static: dict, status: str, error: str | None,
              wall_time: float) -> dict:
    """The summary.json fields (SI units; names end in their unit).

    The peak values cover the whole run. When the slider's tilt leaves what the models describe
    (MAX_MODELLED_TILT), ``modelled_until_s`` is the time it first does and ``modelled_span`` holds
    the same peak values up to that time: those are the ones to set beside measurements or the
    paper (the report does).
    """
    col = rec.column
    t = col("time")
    iterations = col("coupling.iterations")[1:]
    tilt_history = np.maximum(np.abs(col("slider.pitch")), np.abs(col("slider.roll")))
    tilt = float(np.max(tilt_history))
    warnings = []
    first = None
    modelled_span = None
    if tilt > MAX_MODELLED_TILT:
        k = int(np.argmax(tilt_history > MAX_MODELLED_TILT))
        first = float(t[k])
        modelled_span = peak_values(col, slice(0, k + 1))
        warnings.append(f"from t = {first * 1e3:.3f} ms the slider tilts up to {tilt * 1e3:.0f} mrad against the disk, "
                        f"beyond the {MAX_MODELLED_TILT * 1e3:.0f} mrad the linear structure (no gimbal limiters, no "
                        "dimple separation) and the small-angle spacing describe: later values are not physical "
                        "(summary.json modelled_span has the peaks up to then)")
    peaks = peak_values(col, slice(None))
    events = contact_events(col)
    return {
        "case": case.name,
        "description": case.description,
        "structure_model": case.structure_model,
        "ramp_enabled": case.ramp,
        "ramp_clearance_m": settings.ramp_clearance,
        "ramp_stiffness_N_per_m": settings.ramp_stiffness,
        "status": status,
        "error": error,
        "t_end_s": settings.t_end,
        "t_reached_s": float(t[-1]),
        "dt_s": settings.dt,
        "steps": int(len(t) - 1),
        "shock": {"pulse": case.shock.pulse, "amplitude_g": case.shock.amplitude_g, "width_s": case.shock.width,
                  "start_s": case.shock.start},
        "static_attitude": {"flying_height_m": static["static.flying_height"], "pitch_rad": static["static.pitch"],
                            "roll_rad": static["static.roll"]},
        "max_disk_displacement_m": peaks["max_disk_displacement_m"],
        "min_clearance_m": peaks["min_clearance_m"],
        "max_clearance_m": peaks["max_clearance_m"],
        "max_contact_force_N": peaks["max_contact_force_N"],
        "ramp_contact": peaks["ramp_contact"],
        "ramp_contact_first_time_s": peaks["ramp_contact_first_time_s"],
        "max_ramp_contact_force_N": peaks["max_ramp_contact_force_N"],
        "base_displacement_spindle_max_m": peaks["base_displacement_spindle_max_m"],
        "base_displacement_pivot_max_m": peaks["base_displacement_pivot_max_m"],
        "liftoff": peaks["liftoff"],
        "max_slider_tilt_rad": tilt,
        "max_slider_speed_m_s": float(np.max(np.abs(col("slider.flying_height_rate")))),
        "warnings": warnings,
        "modelled_until_s": first,
        "modelled_span": modelled_span,
        "head_disk_contact": peaks["head_disk_contact"],
        "head_disk_contact_impulse_Ns": float(col("coupling.contact_impulse")[-1]),
        "head_disk_contact_events": len(events),
        "max_contact_event_impulse_Ns": max((e["impulse_Ns"] for e in events), default=0.0),
        "coupling": {
            "mode": settings.coupling.mode,
            "acceleration": settings.coupling.acceleration if settings.coupling.mode == "strong" else None,
            "tolerance": settings.coupling.tolerance,
            "model_chord": settings.coupling.mode == "strong" and math.isfinite(settings.coupling.chord_above),
            "contact_tolerance": contact_tolerance(settings.coupling),
            "contact_floor_preloads": settings.coupling.contact_floor,
            "mean_iterations": float(np.mean(iterations)) if iterations.size else 0.0,
            "max_iterations": int(np.max(iterations)) if iterations.size else 0,
            "converged": status == "completed",
        },
        "wall_time_s": wall_time,
    }


def contact_tolerance(coupling: CouplingSettings) -> float | None:
    """summary.json's ``coupling.contact_tolerance``: None where contacts are not resolved (inf, loose coupling)."""
    return coupling.contact_tolerance if coupling.resolves_contacts else None


def _real_outputs(fmu: Fmu) -> list[str]:
    return [v.name for v in fmu.description.modelVariables if v.causality == "output" and v.type == "Real"]


def _unit(fmu: Fmu, name: str) -> str:
    return fmu.variables[name].unit or "1"

"""Checkpoints of a run and resuming an interrupted run to identical results.

Every N steps (``hddshock run --checkpoint-every N``) and at the end, ``<out>/<case>/checkpoint/``
receives, atomically (written aside, then renamed):

    run.json      what was run: the case, the settings, the FMU files, the parameters, the step
    state.pkl     both FMU states serialized by the FMUs (fmi2SerializeFMUstate: their complete
                  internal state, numpy arrays included), the master's state (the coupling history
                  used by the predictor, the acceleration strategy with the columns and relaxation
                  it carries over steps) and the time series recorded so far, at full precision
    fmus/         copies of the two FMUs, so a resume does not depend on the build cache

``hddshock run --resume DIR`` starts the FMUs as a fresh run does (same parameters, so the same
equilibrium), restores the serialized states and the master's state, and continues from the
checkpoint's step: the same arithmetic on the same numbers, hence bit-identical results.
state.pkl is a Python pickle: resume only checkpoints you wrote yourself.
"""
from __future__ import annotations

import json
import os
import pickle
from dataclasses import asdict, fields
from pathlib import Path

import numpy as np

from .cases import Case, Shock
from .coupling import CouplingSettings
from .errors import UsageError
from .fmu import file_sha256

FOLDER = "checkpoint"
VERSION = 1


class Checkpoints:
    """Writes the checkpoints of one run into ``<case folder>/checkpoint``."""

    def __init__(self, case_folder: Path, every: int, description: dict):
        if every < 0:
            raise UsageError(f"--checkpoint-every {every}: give a positive number of steps (or 0 for none)")
        self.folder = Path(case_folder) / FOLDER
        self.every = int(every)
        self.description = dict(description)
        self._fmus_copied = False

    def after_step(self, step: int, n_steps: int, system, recorder) -> None:
        """Save at every ``every``-th step and at the last one."""
        if step == n_steps or (self.every and step % self.every == 0):
            self.save(step, system, recorder)

    def save(self, step: int, system, recorder) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)
        self._copy_fmus()
        state = {
            "version": VERSION,
            "step": step,
            "structure": _serialized(system.structure),
            "bearing": _serialized(system.bearing),
            "history": [np.array(x) for x in system.history],
            "acceleration": system.acceleration,
            "master": {"contact": system.contact, "impact_steps": system.impact_steps,
                       "halved_steps": system.halved_steps,
                       "chord_steps": system.chord_steps, "chord_rest": system.chord_rest,
                       "passes": system.passes, "start_depth": system.start_depth,
                       "contact_force": system.contact_force, "contact_impulse": system.contact_impulse,
                       "previous_step": system.previous_step, "unfollowed": system.unfollowed,
                       "contact_curvature": system.contact_curvature,
                       "unresolved_steps": system.unresolved_steps},
            "recorder": {"names": recorder.names, "units": recorder.units, "data": recorder.data.copy()},
        }
        _write_atomically(self.folder / "state.pkl", pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL))
        meta = {**self.description, "version": VERSION, "step": step, "checkpoint_every": self.every}
        _write_atomically(self.folder / "run.json", (json.dumps(meta, indent=2) + "\n").encode())

    def _copy_fmus(self) -> None:
        if self._fmus_copied:
            return
        fmus = self.folder / "fmus"
        fmus.mkdir(exist_ok=True)
        for role in ("structure", "bearing"):
            source = Path(self.description["fmus"][role])
            target = fmus / f"{role}.fmu"
            if source.resolve() != target.resolve():
                _write_atomically(target, source.read_bytes())
            self.description["fmus"][role] = str(target)
            self.description["sha256"][role] = file_sha256(target)
        self._fmus_copied = True


class Checkpoint:
    """A saved checkpoint, read back for resuming."""

    def __init__(self, folder: Path):
        folder = Path(folder)
        if (folder / FOLDER / "run.json").is_file():
            folder = folder / FOLDER
        if not (folder / "run.json").is_file() or not (folder / "state.pkl").is_file():
            raise UsageError(f"--resume {folder}: no checkpoint there; give the case folder of a run made with "
                             "--checkpoint-every N (it holds checkpoint/run.json and checkpoint/state.pkl)")
        self.folder = folder
        self.meta = json.loads((folder / "run.json").read_text())
        with open(folder / "state.pkl", "rb") as f:
            self.state = pickle.load(f)
        if self.meta.get("version") != VERSION or self.state.get("version") != VERSION:
            raise UsageError(f"--resume {folder}: checkpoint format {self.meta.get('version')} is not {VERSION}")
        if self.meta["step"] != self.state["step"]:
            raise UsageError(f"--resume {folder}: run.json and state.pkl are from different steps")
        for role in ("structure", "bearing"):
            path = Path(self.meta["fmus"][role])
            if not path.is_file() or file_sha256(path) != self.meta["sha256"][role]:
                raise UsageError(f"--resume {folder}: the checkpoint's {role} FMU {path} is missing or changed")

    @property
    def case_folder(self) -> Path:
        return self.folder.parent

    def case(self) -> Case:
        data = dict(self.meta["case"])
        return Case(**{**data, "shock": Shock(**data["shock"])})

    def run_settings(self, progress: bool = True):
        from .run import RunSettings

        s = self.meta["settings"]
        # a checkpoint of another version may name coupling settings this one no longer has (they took
        # their defaults there too); settings added since take their defaults here
        known = {f.name for f in fields(CouplingSettings)}
        coupling = CouplingSettings(**{k: v for k, v in s["coupling"].items() if k in known})
        return RunSettings(s["t_end"], s["dt"], coupling, s["ramp_stiffness"], s["ramp_clearance"], progress)

    def restore(self, system, recorder) -> int:
        """Put the FMUs, the master and the recorder back to the checkpoint; returns the step."""
        for fmu, data in ((system.structure, self.state["structure"]), (system.bearing, self.state["bearing"])):
            state = fmu.deserialize_state(data)
            try:
                fmu.set_state(state)
            finally:
                fmu.free_state(state)
        system.history = [np.array(x) for x in self.state["history"]]
        system.acceleration = self.state["acceleration"]
        for name, value in self.state.get("master", {}).items():  # absent in checkpoints of older versions
            setattr(system, name, value)
        saved = self.state["recorder"]
        if saved["names"] != recorder.names:
            missing = sorted(set(saved["names"]) ^ set(recorder.names))
            raise UsageError(f"--resume {self.folder}: this run records other variables than the checkpoint "
                             f"({', '.join(missing[:5])}{', ...' if len(missing) > 5 else ''} differ: its FMUs or "
                             "this version of hddshock record other columns); start the run again")
        for row in saved["data"]:
            recorder.add(row[0], row[1:])
        return int(self.state["step"])


def describe(case: Case, structure_fmu: Path, bearing_fmu: Path, settings, bearing_parameters: dict,
             structure_parameters: dict) -> dict:
    """The run.json description of a run (everything a resume needs besides the states).

    Raises UsageError if an FMU cannot serialize its state (a checkpoint needs it)."""
    from .fmu import read_description

    for role, path in (("structure", structure_fmu), ("bearing", bearing_fmu)):
        if not read_description(path).coSimulation.canSerializeFMUstate:
            raise UsageError(f"--checkpoint-every: the {role} FMU {path} cannot serialize its state "
                             "(canSerializeFMUstate is false); run it without checkpoints")
    return {
        "case": asdict(case),
        "settings": {"t_end": settings.t_end, "dt": settings.dt, "coupling": asdict(settings.coupling),
                     "ramp_stiffness": settings.ramp_stiffness, "ramp_clearance": settings.ramp_clearance},
        "fmus": {"structure": str(structure_fmu), "bearing": str(bearing_fmu)},
        "sha256": {"structure": file_sha256(Path(structure_fmu)), "bearing": file_sha256(Path(bearing_fmu))},
        "bearing_parameters": dict(bearing_parameters),
        "structure_parameters": dict(structure_parameters),
    }


def resume_run(folder: str | Path, progress: bool = True, checkpoint_every: int | None = None) -> dict:
    """Continue the run checkpointed in ``folder`` (a case folder or its checkpoint folder)."""
    from .run import run_case

    checkpoint = Checkpoint(Path(folder))
    meta = checkpoint.meta
    every = meta["checkpoint_every"] if checkpoint_every is None else checkpoint_every
    return run_case(checkpoint.case(), Path(meta["fmus"]["structure"]), Path(meta["fmus"]["bearing"]),
                    checkpoint.run_settings(progress), checkpoint.case_folder.parent,
                    bearing_parameters=meta["bearing_parameters"], structure_parameters=meta["structure_parameters"],
                    checkpoint_every=every, resume=checkpoint)


def _serialized(fmu) -> bytes:
    state = fmu.get_state()
    try:
        return fmu.serialize_state(state)
    finally:
        fmu.free_state(state)


def _write_atomically(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


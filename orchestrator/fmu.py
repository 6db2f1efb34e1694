"""A small wrapper over fmpy's FMU2Slave: variables by name, statuses as exceptions, logs kept.

Every fmi2 call that does not return fmi2OK raises :class:`FmuError` carrying the FMU's own log
messages, so the user sees what the FMU said and at which time.
"""
from __future__ import annotations

import hashlib
import math
import shutil
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, calloc, free

from .errors import UsageError

_STATUS = {0: "ok", 1: "warning", 2: "discard", 3: "error", 4: "fatal", 5: "pending"}


class FmuError(RuntimeError):
    """An FMU call failed or returned a non-finite value."""


class FmuStepDiscarded(FmuError):
    """fmi2DoStep returned fmi2Discard: the FMU could not take the step; its state may be restored."""


def file_sha256(path: str | Path) -> str:
    """The SHA-256 of an FMU file (hex): what identifies a model build in checkpoints and summaries."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def read_description(path: str | Path):
    """fmpy's model description, or a UsageError naming the path if it is no FMU."""
    path = Path(path)
    if not path.is_file():
        raise UsageError(f"{path} does not exist; pass the path of an FMI 2.0 co-simulation .fmu file")
    try:
        md = read_model_description(str(path), validate=False)
    except Exception as exc:  # fmpy raises zip, XML and schema errors of several kinds
        raise UsageError(f"{path} is not a readable FMU ({exc})") from None
    if md.fmiVersion != "2.0" or md.coSimulation is None:
        raise UsageError(f"{path} is not an FMI 2.0 co-simulation FMU")
    return md


class Fmu:
    """One instance of a co-simulation FMU."""

    def __init__(self, path: str | Path, instance_name: str):
        self.path = Path(path)
        self.name = instance_name
        self.description = read_description(self.path)
        self.variables = {v.name: v for v in self.description.modelVariables}
        self._unzipped = extract(str(self.path))
        self.log: list[str] = []
        self._logger = fmi2CallbackLoggerTYPE(self._on_log)
        self._slave = FMU2Slave(
            guid=self.description.guid,
            unzipDirectory=self._unzipped,
            modelIdentifier=self.description.coSimulation.modelIdentifier,
            instanceName=instance_name,
        )
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = self._logger
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._callbacks = callbacks
        self._call("instantiate", lambda: self._slave.instantiate(callbacks=callbacks, loggingOn=True))
        self._alive = True

    # -- logging and errors ----------------------------------------------------------------
    def _on_log(self, env, instance, status, category, message):
        text = message.decode(errors="replace") if isinstance(message, bytes) else str(message)
        self.log.append(f"[{_STATUS.get(status, status)}] {text}")

    def _call(self, what: str, action):
        try:
            return action()
        except Exception as exc:  # fmpy raises FMICallException, OSError and others
            said = "; ".join(self.log[-5:]) or "no log message"
            kind = FmuStepDiscarded if getattr(exc, "status", None) == 2 else FmuError
            raise kind(f"{self.name} ({self.path.name}): {what} failed: {exc}. The FMU said: {said}") from None

    # -- variables -------------------------------------------------------------------------
    def refs(self, names: Iterable[str]) -> list[int]:
        out = []
        for name in names:
            if name not in self.variables:
                raise FmuError(f"{self.name} ({self.path.name}) has no variable {name!r}")
            out.append(self.variables[name].valueReference)
        return out

    def set_reals(self, refs: Sequence[int], values: Sequence[float]) -> None:
        self._call("fmi2SetReal", lambda: self._slave.setReal(refs, list(values)))

    def get_reals(self, refs: Sequence[int], names: Sequence[str] | None = None) -> np.ndarray:
        values = np.asarray(self._call("fmi2GetReal", lambda: self._slave.getReal(refs)), dtype=float)
        if not np.all(np.isfinite(values)):
            bad = [names[i] if names else str(refs[i]) for i in np.flatnonzero(~np.isfinite(values))]
            raise FmuError(f"{self.name} ({self.path.name}) returned non-finite values for {', '.join(bad)}")
        return values

    def set(self, values: dict) -> None:
        """Set parameters or inputs of any type by name."""
        for name, value in values.items():
            ref = self.refs([name])
            kind = self.variables[name].type
            if kind == "Real":
                if not math.isfinite(float(value)):
                    raise FmuError(f"{self.name}: refusing to set {name} to {value!r}")
                self._call(f"fmi2SetReal({name})", lambda: self._slave.setReal(ref, [float(value)]))
            elif kind == "String":
                self._call(f"fmi2SetString({name})", lambda: self._slave.setString(ref, [str(value)]))
            elif kind == "Integer" or kind == "Enumeration":
                self._call(f"fmi2SetInteger({name})", lambda: self._slave.setInteger(ref, [int(value)]))
            elif kind == "Boolean":
                self._call(f"fmi2SetBoolean({name})", lambda: self._slave.setBoolean(ref, [bool(value)]))

    def get(self, name: str) -> float:
        return float(self.get_reals(self.refs([name]), [name])[0])

    # -- life cycle ------------------------------------------------------------------------
    def setup(self, start_time: float, stop_time: float | None = None) -> None:
        self._call("fmi2SetupExperiment", lambda: self._slave.setupExperiment(startTime=start_time, stopTime=stop_time))

    def enter_initialization(self) -> None:
        self._call("fmi2EnterInitializationMode", self._slave.enterInitializationMode)

    def exit_initialization(self) -> None:
        self._call("fmi2ExitInitializationMode", self._slave.exitInitializationMode)

    def do_step(self, t: float, h: float) -> None:
        self._call(f"fmi2DoStep at t = {t:.9g} s", lambda: self._slave.doStep(currentCommunicationPoint=t,
                                                                               communicationStepSize=h))

    def get_state(self):
        return self._call("fmi2GetFMUstate", self._slave.getFMUstate)

    def set_state(self, state) -> None:
        self._call("fmi2SetFMUstate", lambda: self._slave.setFMUstate(state))

    def free_state(self, state) -> None:
        self._call("fmi2FreeFMUstate", lambda: self._slave.freeFMUstate(state))

    def serialize_state(self, state) -> bytes:
        return bytes(self._call("fmi2SerializeFMUstate", lambda: self._slave.serializeFMUstate(state)))

    def deserialize_state(self, data: bytes):
        return self._call("fmi2DeSerializeFMUstate", lambda: self._slave.deSerializeFMUstate(data))

    def close(self) -> None:
        """Terminate and free the instance; safe to call twice."""
        if not self._alive:
            return
        self._alive = False
        try:
            self._slave.terminate()
        except Exception:
            pass  # a failed FMU may refuse to terminate; it is freed anyway
        try:
            self._slave.freeInstance()
        finally:
            shutil.rmtree(self._unzipped, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

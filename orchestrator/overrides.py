"""FMU parameters set from the command line: ``--bearing-parameter NAME=VALUE``, ``--structure-parameter NAME=VALUE``.

Each assignment is checked against the FMU's model description before any run: the name must be a
parameter of that FMU, and the text is read as the parameter's declared type (Real: a finite number
in SI units, Integer: a whole number, Boolean: true/false, String: as written). The parameters a case
sets itself are refused with the option that changes them, so a run never reports a case it did not
simulate.
"""
from __future__ import annotations

import difflib
import math
from pathlib import Path

from fmus.contract import STATIC_ATTITUDE_NAMES, STATIC_LOAD_NAMES

from .errors import UsageError
from .fmu import read_description

_STATIC_LOAD = "the case's static load about the trailing-edge centre (docs/interface.md; a sweep's preload_N)"
_SHOCK = "the case's shock (a sweep's amplitude_g, width_s, start_s, or an edited SSP package)"

#: parameters the run sets from the case and its options, and what changes them instead
CASE_SET = {
    "bearing": dict.fromkeys(STATIC_LOAD_NAMES, _STATIC_LOAD),
    "structure": {
        **dict.fromkeys(STATIC_LOAD_NAMES, _STATIC_LOAD),
        **dict.fromkeys(STATIC_ATTITUDE_NAMES, "the bearing's static attitude, which the master passes on"),
        "structure.model": "the case's drive (--structure PATH.fmu, or a sweep's structure_model)",
        "ramp.clearance": "--ramp-clearance",
        **{f"shock.{name}": _SHOCK for name in ("pulse", "amplitude_g", "width", "start", "table_file")},
    },
}

_BOOLEANS = {"true": True, "1": True, "false": False, "0": False}


def fmu_parameters(assignments: list[str] | None, fmu: Path, role: str, option: str) -> dict:
    """{name: typed value} of ``NAME=VALUE`` texts for the ``role`` ("bearing" or "structure") FMU ``fmu``;
    a UsageError naming ``option``, the assignment and the fix for anything the FMU would not take."""
    if not assignments:
        return {}
    variables = {v.name: v for v in read_description(fmu).modelVariables}
    parameters = sorted(name for name, v in variables.items()
                        if v.causality == "parameter" and name not in CASE_SET[role])
    values = {}
    for text in assignments:
        name, value = _split(text, option, f"{parameters[0] if parameters else 'NAME'}=VALUE")
        if name in CASE_SET[role]:
            raise UsageError(f"{option} {text!r}: {name} is set from the case; change {CASE_SET[role][name]}")
        var = variables.get(name)
        if var is None or var.causality != "parameter":
            problem = f"has no parameter {name!r}" if var is None else \
                f"declares {name!r} as {var.causality}, not as a parameter"
            close = difflib.get_close_matches(name, parameters, n=3)
            hint = f"did you mean {' or '.join(close)}? The" if close else "the"
            raise UsageError(f"{option} {text!r}: {fmu.name} {problem}; {hint} parameters it takes are "
                             f"{', '.join(parameters)}")
        if name in values:
            raise UsageError(f"{option}: {name} is given twice; give it once")
        values[name] = _typed(var, value, f"{option} {text!r}", fmu.name)
    return values


def _split(text: str, option: str, example: str) -> tuple[str, str]:
    """(NAME, VALUE) of a ``NAME=VALUE`` text, stripped; a UsageError showing ``example`` if it is not one."""
    name, sep, value = (part.strip() for part in text.partition("="))
    if not sep or not name:
        raise UsageError(f"{option} {text!r}: write NAME=VALUE, e.g. {option} {example}")
    return name, value


def _typed(var, text: str, where: str, fmu_name: str):
    """``text`` as a value of ``var``'s FMI type, or a UsageError saying what the parameter takes."""
    unit = f" in {var.unit}" if getattr(var, "unit", None) else ""
    if var.type == "String":
        return text
    if var.type == "Boolean":
        if text.lower() in _BOOLEANS:
            return _BOOLEANS[text.lower()]
        raise UsageError(f"{where}: {var.name} of {fmu_name} is a Boolean parameter; give true or false")
    try:
        number = float(text)
    except ValueError:
        number = math.nan
    if var.type == "Integer":
        if math.isfinite(number) and number.is_integer():
            return int(number)
        raise UsageError(f"{where}: {var.name} of {fmu_name} is an Integer parameter; give a whole number")
    if not math.isfinite(number):
        raise UsageError(f"{where}: {var.name} of {fmu_name} is a Real parameter; give a finite number{unit}")
    return number


def shared_parameters(assignments: list[str] | None, fmus: dict[str, Path], option: str) -> dict[str, dict]:
    """{label: {name: typed value}} of ``NAME=VALUE`` texts for several bearing FMUs ({label: path}): each
    assignment goes to every FMU that declares NAME as a parameter, typed by it (fmu_parameters); a name that
    none of them declares is a UsageError naming the FMUs."""
    declared = {label: {v.name for v in read_description(path).modelVariables if v.causality == "parameter"}
                for label, path in fmus.items()}
    routed: dict[str, list[str]] = {label: [] for label in fmus}
    for text in assignments or []:
        name, _ = _split(text, option, "grid.nx=161")
        takers = [label for label, names in declared.items() if name in names]
        if not takers:
            raise UsageError(f"{option} {text!r}: none of the bearings ({', '.join(p.name for p in fmus.values())}) "
                             f"has a parameter {name!r}")
        for label in takers:
            routed[label].append(text)
    return {label: fmu_parameters(texts, fmus[label], "bearing", option) for label, texts in routed.items()}

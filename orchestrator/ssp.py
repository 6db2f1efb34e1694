"""The coupled system as an SSP 1.0 package (System Structure and Parameterization).

``system.ssp`` is a zip file:

    SystemStructure.ssd          two components (structure, bearing), their connectors with SI
                                 units, the contract's connections (attitude: structure -> bearing,
                                 load: bearing -> structure), the default experiment
    resources/<Identifier>.fmu   the two FMUs
    resources/<component>.ssv    every parameter of each FMU with its value for the case

The structure's static attitude parameters are the bearing's equilibrium attitude, computed at
export by initializing the bearing with the structure's static load (docs/interface.md, "How a
master starts a run in equilibrium"), so any SSP master starts in equilibrium. The default
experiment carries two annotations: ``com.opensimulationplatform`` (the fixed step, read by
libcosim) and ``org.hddshock.run`` (case name, step, ramp contact settings, read by
``hddshock run --ssp``). Ramp contact is a law of our master (orchestrator/ramp.py): the ramp
force inputs are not connected in the package.

:func:`read_ssp` reads a package (ours, or one a user edited) with ``fmpy.ssp`` and checks that
it is a structure and a bearing meeting the contract, connected as the contract says. Parameters
the package does not bind keep their start values from the FMUs' model descriptions.
"""
from __future__ import annotations

import hashlib
import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree as ET

from fmus.contract import ATTITUDE_NAMES, LOAD_NAMES, STATIC_ATTITUDE_NAMES, STATIC_LOAD_NAMES
from fmus.fmi.variables import UNITS

from .build import cache_dir
from .cases import Case, Shock
from .contract import ROLES, problems
from .errors import RunError, UsageError
from .fmu import Fmu, FmuError, read_description

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
OSP = "http://opensimulationplatform.com/SSP/OSPAnnotations"
HDD = "https://hddshock.org/ssp/run"
for _prefix, _uri in (("ssd", SSD), ("ssc", SSC), ("ssv", SSV), ("osp", OSP), ("hddshock", HDD)):
    ET.register_namespace(_prefix, _uri)

RUN_ANNOTATION = "org.hddshock.run"
OSP_ANNOTATION = "com.opensimulationplatform"
COMPONENTS = ("structure", "bearing")


def contract_connections() -> set[tuple[str, str, str, str]]:
    """(start element, start connector, end element, end connector) of the coupled system."""
    return ({("structure", n, "bearing", n) for n in ATTITUDE_NAMES}
            | {("bearing", n, "structure", n) for n in LOAD_NAMES})


@dataclass
class SspSystem:
    """A coupled system read from an SSP package; FMU paths point to extracted copies."""

    name: str
    fmus: dict[str, Path]                       # role (structure | bearing) -> FMU
    parameters: dict[str, dict]                 # role -> {variable: value}
    start_time: float = 0.0
    stop_time: float | None = None
    step_size: float | None = None
    run: dict = field(default_factory=dict)     # the org.hddshock.run annotation's attributes

    def case(self) -> Case:
        """The case the package describes: structure model, shock, static load, ramp flag."""
        s = self.parameters["structure"]
        shock = Shock(pulse=str(s.get("shock.pulse", "half-sine")), amplitude_g=float(s.get("shock.amplitude_g", 400.0)),
                      width=float(s.get("shock.width", 2e-3)), start=float(s.get("shock.start", 0.5e-3)),
                      table_file=str(s.get("shock.table_file", "")))
        return Case(self.run.get("case", "ssp"), f"SSP package {self.name}", str(s.get("structure.model", "fe-aluminum")),
                    ramp=self.run.get("rampContact", "false") == "true", shock=shock,
                    preload=float(s["static.preload"]),
                    carried_moments=(float(s["static.pitch_moment"]), float(s["static.roll_moment"])))

    def master_parameters(self, role: str) -> dict:
        """Parameters our master passes on: all but the static load and, for the structure, the
        static attitude (both set by the master at the start, docs/interface.md)."""
        skip = set(STATIC_LOAD_NAMES) | ({*STATIC_ATTITUDE_NAMES} if role == "structure" else set())
        case_keys = {"structure.model", "shock.pulse", "shock.amplitude_g", "shock.width", "shock.start",
                     "shock.table_file"} if role == "structure" else set()
        return {k: v for k, v in self.parameters[role].items() if k not in skip | case_keys}


# -- export --------------------------------------------------------------------------------------
def export_ssp(out: Path, structure_fmu: Path, bearing_fmu: Path, case: Case, t_end: float, dt: float,
               ramp_stiffness: float = 1e5, ramp_clearance: float = 180e-6, bearing_parameters: dict | None = None,
               structure_parameters: dict | None = None) -> Path:
    """Write the SSP package of ``case`` with these FMUs to ``out``, the FMU parameters given bound over their
    start values; returns ``out``."""
    out = Path(out)
    fmus = {"structure": Path(structure_fmu), "bearing": Path(bearing_fmu)}
    descriptions = {role: read_description(path) for role, path in fmus.items()}
    static_load = case.static_load()
    attitude = equilibrium_attitude(fmus["bearing"], static_load, bearing_parameters)
    values = {
        "structure": {**(structure_parameters or {}), "structure.model": case.structure_model,
                      "ramp.clearance": ramp_clearance, **case.shock.parameters(), **static_load, **attitude},
        "bearing": {**(bearing_parameters or {}), **static_load},
    }
    parameters = {role: _parameter_rows(descriptions[role], values[role]) for role in fmus}
    sources = {role: f"resources/{descriptions[role].coSimulation.modelIdentifier}.fmu" for role in fmus}
    if sources["structure"] == sources["bearing"]:
        sources["bearing"] = "resources/bearing_" + sources["bearing"].split("/", 1)[1]
    ssd = _system_structure(case, descriptions, sources, t_end, dt, ramp_stiffness)
    out.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", _xml(ssd))
        for role in fmus:
            z.write(fmus[role], sources[role])
            z.writestr(f"resources/{role}.ssv", _xml(_parameter_set(role, parameters[role])))
    return out


def equilibrium_attitude(bearing_fmu: Path, static_load: dict, parameters: dict | None = None) -> dict:
    """The bearing's static attitude for the static load (its initialization, as our master does it), with
    ``parameters`` set."""
    with Fmu(bearing_fmu, "equilibrium") as b:
        try:
            b.setup(0.0)
            b.set({**(parameters or {}), **static_load})
            b.enter_initialization()
            return {name: b.get(name) for name in STATIC_ATTITUDE_NAMES}
        except FmuError as exc:
            raise RunError(f"the bearing finds no equilibrium for the case's static load: {exc}") from None


def _parameter_rows(md, values: dict) -> list[tuple[str, str, object, str | None]]:
    """(name, type, value, unit) of every parameter of the FMU: the case's value, else its start."""
    rows = []
    for v in md.modelVariables:
        if v.causality != "parameter" or v.variability not in ("fixed", "tunable"):
            continue
        value = values.get(v.name, v.start)
        if value is None:
            continue
        rows.append((v.name, v.type, value, v.unit if v.type == "Real" else None))
    return rows


def _system_structure(case: Case, descriptions: dict, sources: dict, t_end: float, dt: float,
                      ramp_stiffness: float) -> ET.Element:
    root = ET.Element(f"{{{SSD}}}SystemStructureDescription", version="1.0", name=f"hddshock-{case.name}",
                      generationTool="hddshock export-ssp")
    system = ET.SubElement(root, f"{{{SSD}}}System", name="hdd",
                           description=f"HDD operational shock, case {case.name}: {case.description}")
    elements = ET.SubElement(system, f"{{{SSD}}}Elements")
    used_units = set()
    for role, md in descriptions.items():
        component = ET.SubElement(elements, f"{{{SSD}}}Component", name=role, source=sources[role],
                                  type="application/x-fmu-sharedlibrary")
        connectors = ET.SubElement(component, f"{{{SSD}}}Connectors")
        for v in md.modelVariables:
            if v.causality not in ("input", "output") or v.type != "Real":
                continue
            connector = ET.SubElement(connectors, f"{{{SSD}}}Connector", name=v.name, kind=v.causality)
            real = ET.SubElement(connector, f"{{{SSC}}}Real")
            if v.unit:
                real.set("unit", v.unit)
                used_units.add(v.unit)
        bindings = ET.SubElement(component, f"{{{SSD}}}ParameterBindings")
        ET.SubElement(bindings, f"{{{SSD}}}ParameterBinding", source=f"resources/{role}.ssv")
    connections = ET.SubElement(system, f"{{{SSD}}}Connections")
    for start, start_c, end, end_c in sorted(contract_connections()):
        ET.SubElement(connections, f"{{{SSD}}}Connection", startElement=start, startConnector=start_c,
                      endElement=end, endConnector=end_c)
    units = ET.SubElement(root, f"{{{SSD}}}Units")
    for name in sorted(used_units):
        if name in UNITS:
            unit = ET.SubElement(units, f"{{{SSC}}}Unit", name=name)
            ET.SubElement(unit, f"{{{SSC}}}BaseUnit", {k: str(e) for k, e in UNITS[name].items()})
    experiment = ET.SubElement(root, f"{{{SSD}}}DefaultExperiment", startTime="0", stopTime=repr(t_end))
    annotations = ET.SubElement(experiment, f"{{{SSD}}}Annotations")
    osp = ET.SubElement(annotations, f"{{{SSC}}}Annotation", type=OSP_ANNOTATION)
    algorithm = ET.SubElement(osp, f"{{{OSP}}}Algorithm")
    ET.SubElement(algorithm, f"{{{OSP}}}FixedStepAlgorithm", baseStepSize=repr(dt))
    ours = ET.SubElement(annotations, f"{{{SSC}}}Annotation", type=RUN_ANNOTATION)
    ET.SubElement(ours, f"{{{HDD}}}Run", case=case.name, stepSize=repr(dt),
                  rampContact="true" if case.ramp else "false", rampStiffness=repr(ramp_stiffness))
    return root


def _parameter_set(role: str, rows) -> ET.Element:
    root = ET.Element(f"{{{SSV}}}ParameterSet", version="1.0", name=role)
    parameters = ET.SubElement(root, f"{{{SSV}}}Parameters")
    for name, kind, value, unit in rows:
        p = ET.SubElement(parameters, f"{{{SSV}}}Parameter", name=name)
        attrs = {"value": _text(kind, value)}
        if unit:
            attrs["unit"] = unit
        ET.SubElement(p, f"{{{SSV}}}{kind}", attrs)
    return root


def _text(kind: str, value) -> str:
    if kind == "Real":
        return repr(float(value))
    if kind == "Boolean":
        return "true" if value in (True, "true", 1, "1") else "false"
    return str(value)


def _xml(root: ET.Element) -> bytes:
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


# -- import --------------------------------------------------------------------------------------
def read_ssp(path: str | Path) -> SspSystem:
    """Read and check an SSP package; raises UsageError listing everything that is wrong."""
    from fmpy.ssp.ssd import find_components, read_ssd

    path = Path(path)
    if not path.is_file():
        raise UsageError(f"--ssp {path}: no such file; give an .ssp package (hddshock export-ssp writes one)")
    try:
        ssd = read_ssd(str(path), validate=True)
    except Exception as exc:  # zip, XML and schema errors of several kinds
        raise UsageError(f"--ssp {path}: not a valid SSP 1.0 package ({exc})") from None
    components = find_components(ssd.system)
    folder = cache_dir() / "ssp" / hashlib.sha256(path.read_bytes()).hexdigest()[:16]
    folder.mkdir(parents=True, exist_ok=True)
    fmus, found, wrong = {}, {}, []
    with zipfile.ZipFile(path) as z:
        names = set(z.namelist())
        for c in components:
            if c.source not in names:
                wrong.append(f"component {c.name}: source {c.source} is not in the package")
                continue
            target = folder / c.name / Path(c.source).name
            if not target.is_file():
                target.parent.mkdir(parents=True, exist_ok=True)
                target.write_bytes(z.read(c.source))
            md = read_description(target)
            roles = [role for role in COMPONENTS if not problems(md, ROLES[role])]
            if len(roles) != 1:
                listing = "; ".join(f"as {role}: " + ", ".join(problems(md, ROLES[role])) for role in COMPONENTS)
                wrong.append(f"component {c.name} ({c.source}) meets neither contract ({listing})")
                continue
            if roles[0] in found:
                wrong.append(f"components {found[roles[0]].name} and {c.name} are both a {roles[0]}")
                continue
            found[roles[0]] = c
            fmus[roles[0]] = target
    for role in COMPONENTS:
        if role not in found and not wrong:
            wrong.append(f"no component meets the {role} contract of docs/interface.md")
    if wrong:
        raise UsageError(f"--ssp {path}: " + "; ".join(wrong))
    names = {role: c.name for role, c in found.items()}
    wrong += _connection_problems(ssd.system.connections, names)
    parameters = {role: {**_start_values(read_description(fmus[role])), **_bound_values(found[role])}
                  for role in COMPONENTS}
    s, b = parameters["structure"], parameters["bearing"]
    for name in STATIC_LOAD_NAMES:
        if name not in s:
            wrong.append(f"the structure has no value for {name}")
        elif name in b and not math.isclose(float(s[name]), float(b[name]), rel_tol=1e-12, abs_tol=0.0):
            wrong.append(f"{name} is {s[name]} for the structure but {b[name]} for the bearing: "
                         f"the coupled system has one static load")
    if wrong:
        raise UsageError(f"--ssp {path}: " + "; ".join(wrong))
    experiment = _default_experiment(path)
    return SspSystem(ssd.name or path.stem, fmus, parameters, **experiment)


def _connection_problems(connections, names: dict[str, str]) -> list[str]:
    role_of = {name: role for role, name in names.items()}
    given = set()
    out = []
    for c in connections:
        key = (role_of.get(c.startElement), c.startConnector, role_of.get(c.endElement), c.endConnector)
        if getattr(c, "linearTransformation", None) is not None:
            out.append(f"connection {c.startElement}.{c.startConnector} -> {c.endElement}.{c.endConnector} has a "
                       "transformation; the contract's ports connect one to one in SI units")
        given.add(key)
    expected = contract_connections()
    for start, sc, end, ec in sorted(expected - given):
        out.append(f"missing connection {names[start]}.{sc} -> {names[end]}.{ec}")
    for start, sc, end, ec in sorted(given - expected, key=str):
        out.append(f"connection {start}.{sc} -> {end}.{ec} is not one of the contract's (our master couples "
                   "exactly the attitude and load ports)")
    return out


def _start_values(md) -> dict:
    """{parameter: start value} from the model description (what an unbound parameter keeps)."""
    return {v.name: _value(v.type, v.start) for v in md.modelVariables
            if v.causality == "parameter" and v.start is not None}


def _bound_values(component) -> dict:
    """{variable: value} of a component's parameter bindings (later bindings win)."""
    values = {}
    for binding in component.parameterBindings:
        prefix = binding.prefix or ""
        for parameter_set in binding.parameterValues:
            for p in parameter_set.parameters:
                name = p.name[len(prefix):] if prefix and p.name.startswith(prefix) else p.name
                values[name] = _value(p.type, p.value)
    return values


def _value(kind: str, text: str):
    if kind == "Real":
        return float(text)
    if kind == "Integer":
        return int(text)
    if kind == "Boolean":
        return text in ("true", "1")
    return text


def _default_experiment(path: Path) -> dict:
    with zipfile.ZipFile(path) as z:
        root = ET.fromstring(z.read("SystemStructure.ssd"))
    out: dict = {"run": {}}
    experiment = root.find(f"{{{SSD}}}DefaultExperiment")
    if experiment is None:
        return out
    out["start_time"] = float(experiment.get("startTime", 0.0))
    if experiment.get("stopTime") is not None:
        out["stop_time"] = float(experiment.get("stopTime"))
    for annotation in experiment.iter(f"{{{SSC}}}Annotation"):
        if annotation.get("type") == RUN_ANNOTATION:
            run = annotation.find(f"{{{HDD}}}Run")
            if run is not None:
                out["run"] = dict(run.attrib)
                if "stepSize" in run.attrib:
                    out["step_size"] = float(run.get("stepSize"))
        elif annotation.get("type") == OSP_ANNOTATION and "step_size" not in out:
            fixed = annotation.find(f".//{{{OSP}}}FixedStepAlgorithm")
            if fixed is not None and fixed.get("baseStepSize"):
                out["step_size"] = float(fixed.get("baseStepSize"))
    return out

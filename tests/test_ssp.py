"""SSP 1.0 export, read back by fmpy.ssp, and run by `hddshock run --ssp`.

References: the contract's connection list (docs/interface.md), the FMI 2.0 model descriptions
of the packaged FMUs, a direct run of the same case (identical results), and the linearity of
the structure + linear bearing system (halving the shock halves the response) for an edited
package.
"""
from __future__ import annotations

import dataclasses

import json
import re
import zipfile
from pathlib import Path

import numpy as np
import pytest
from xml.etree import ElementTree as ET

from fmpy import read_model_description
from fmpy.ssp.ssd import find_components, read_ssd, read_ssv

from orchestrator.cases import CASES, Shock
from orchestrator.cli import main
from orchestrator.coupling import CouplingSettings
from orchestrator.errors import UsageError
from orchestrator.results import read_csv
from orchestrator.run import RunSettings, run_case
from orchestrator.ssp import SSC, SSD, contract_connections, read_ssp

SHORT = Shock(amplitude_g=100.0, width=2e-4, start=0.0)


@pytest.fixture()
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("HDDSHOCK_CACHE", str(tmp_path / "cache"))


def export(built_fmus, out: Path, *extra) -> Path:
    code = main(["export-ssp", "--out", str(out), "--structure", str(built_fmus["structure"]),
                 "--bearing", str(built_fmus["linear"]), "--t-end", "2e-4", "--dt", "1e-6", *extra])
    assert code == 0
    return out


def connector_units(package: Path, component: str) -> dict[str, str | None]:
    """{connector: unit} of a component in SystemStructure.ssd."""
    with zipfile.ZipFile(package) as z:
        root = ET.fromstring(z.read("SystemStructure.ssd"))
    ns = {"ssd": SSD, "ssc": SSC}
    element = root.find(f".//ssd:Component[@name='{component}']", ns)
    return {c.get("name"): c.find("ssc:Real", ns).get("unit") for c in element.findall("ssd:Connectors/ssd:Connector", ns)}


def edit(package: Path, out: Path, member: str, change) -> Path:
    """Copy the package with one member's text changed."""
    with zipfile.ZipFile(package) as src, zipfile.ZipFile(out, "w") as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == member:
                data = change(data.decode()).encode()
            dst.writestr(info, data)
    return out


def test_export_is_a_valid_ssp_that_fmpy_reads_back(built_fmus, tmp_path, cache):
    package = export(built_fmus, tmp_path / "system.ssp", "--case", "II")
    ssd = read_ssd(str(package), validate=True)  # schema-validated against SSP 1.0
    components = {c.name: c for c in find_components(ssd.system)}
    assert set(components) == {"structure", "bearing"}
    with zipfile.ZipFile(package) as z:
        names = set(z.namelist())
    for c in components.values():
        assert c.source in names and c.source.startswith("resources/") and c.source.endswith(".fmu")
    got = {(c.startElement, c.startConnector, c.endElement, c.endConnector) for c in ssd.system.connections}
    assert got == contract_connections()
    for role, fmu in (("structure", built_fmus["structure"]), ("bearing", built_fmus["linear"])):
        declared = {v.name: v.unit for v in read_model_description(str(fmu)).modelVariables
                    if v.causality in ("input", "output") and v.type == "Real"}
        assert connector_units(package, role) == declared
    values = {p.name: p.value for p in read_ssv(str(package), "resources/structure.ssv").parameters}
    bearing = {p.name: p.value for p in read_ssv(str(package), "resources/bearing.ssv").parameters}
    assert float(values["static.preload"]) == float(bearing["static.preload"]) == 24.5e-3
    for name in ("static.flying_height", "static.pitch", "static.roll"):  # the bearing's equilibrium
        assert float(values[name]) == float(bearing[name])
    assert values["structure.model"] == CASES["II"].structure_model and float(values["shock.amplitude_g"]) == 400.0
    assert float(bearing["K_11"]) == 1.2e6


def test_export_binds_the_parameters_given_and_the_equilibrium_they_make(built_fmus, tmp_path, cache):
    """--bearing-parameter, --structure-parameter: the values are bound in the package, and the static attitude
    bound for the structure is the bearing's with them (the linear bearing's static.flying_height is a parameter)."""
    package = export(built_fmus, tmp_path / "system.ssp", "--bearing-parameter", "K_11=2.4e6", "--bearing-parameter",
                     "static.flying_height=12e-9", "--structure-parameter", "integrator.rho_infinity=0.9")
    structure = {p.name: p.value for p in read_ssv(str(package), "resources/structure.ssv").parameters}
    bearing = {p.name: p.value for p in read_ssv(str(package), "resources/bearing.ssv").parameters}
    assert float(bearing["K_11"]) == 2.4e6 and float(bearing["static.flying_height"]) == 12e-9
    assert float(structure["static.flying_height"]) == 12e-9
    assert float(structure["integrator.rho_infinity"]) == 0.9


def test_run_ssp_reproduces_the_direct_run(built_fmus, tmp_path, cache, capsys):
    case = dataclasses.replace(CASES["II"], shock=SHORT)  # the package's case: same structure model
    settings = RunSettings(t_end=2e-4, dt=1e-6, coupling=CouplingSettings(tolerance=1e-10), progress=False)
    run_case(case, built_fmus["structure"], built_fmus["linear"], settings, tmp_path / "direct")
    package = export(built_fmus, tmp_path / "system.ssp", "--case", "II")
    shocked = edit(package, tmp_path / "short.ssp", "resources/structure.ssv", lambda text: text.replace(
        'name="shock.amplitude_g">\n      <ssv:Real value="400.0"', 'name="shock.amplitude_g">\n      <ssv:Real value="100.0"'
    ).replace('name="shock.width">\n      <ssv:Real value="0.002"', 'name="shock.width">\n      <ssv:Real value="0.0002"'
              ).replace('name="shock.start">\n      <ssv:Real value="0.0005"', 'name="shock.start">\n      <ssv:Real value="0.0"'))
    assert main(["run", "--ssp", str(shocked), "--tolerance", "1e-10", "--out", str(tmp_path / "ssp")]) == 0
    direct = read_csv(tmp_path / "direct" / "II" / "timeseries.csv")
    via_ssp = read_csv(tmp_path / "ssp" / "II" / "timeseries.csv")
    assert set(direct) == set(via_ssp)
    for name in direct:
        assert np.array_equal(direct[name], via_ssp[name]), name
    summary = json.loads((tmp_path / "ssp" / "II" / "summary.json").read_text())
    assert summary["t_end_s"] == 2e-4 and summary["dt_s"] == 1e-6 and summary["status"] == "completed"


def test_an_edited_package_runs_with_its_values(built_fmus, tmp_path, cache):
    """Halving the pulse amplitude in structure.ssv halves the disk displacement (linear system)."""
    package = export(built_fmus, tmp_path / "system.ssp", "--case", "II", "--t-end", "8e-4", "--dt", "2e-6")
    half = edit(package, tmp_path / "half.ssp", "resources/structure.ssv", lambda text: text.replace(
        'name="shock.amplitude_g">\n      <ssv:Real value="400.0"', 'name="shock.amplitude_g">\n      <ssv:Real value="200.0"'))
    results = {}
    for name, p in (("full", package), ("half", half)):
        assert main(["run", "--ssp", str(p), "--tolerance", "1e-10", "--out", str(tmp_path / name)]) == 0
        results[name] = read_csv(tmp_path / name / "II" / "timeseries.csv")
    full, halved = results["full"]["disk.displacement"], results["half"]["disk.displacement"]
    assert np.max(np.abs(full)) > 1e-5
    assert np.max(np.abs(halved - 0.5 * full)) < 1e-6 * np.max(np.abs(full))


def test_a_package_that_breaks_the_contract_is_rejected_with_the_list(built_fmus, tmp_path, cache):
    package = export(built_fmus, tmp_path / "system.ssp")
    cut = edit(package, tmp_path / "cut.ssp", "SystemStructure.ssd", lambda text: re.sub(
        r'\s*<ssd:Connection startElement="bearing" startConnector="bearing.force"[^>]*/>', "", text))
    with pytest.raises(UsageError, match=r"missing connection bearing.bearing.force -> structure.bearing.force"):
        read_ssp(cut)
    preload = edit(package, tmp_path / "preload.ssp", "resources/bearing.ssv", lambda text: text.replace(
        'name="static.preload">\n      <ssv:Real value="0.0245"', 'name="static.preload">\n      <ssv:Real value="0.03"'))
    with pytest.raises(UsageError, match=r"static.preload is 0.0245 for the structure but 0.03 for the bearing"):
        read_ssp(preload)
    with pytest.raises(UsageError, match="not a valid SSP 1.0 package"):
        read_ssp(built_fmus["linear"])  # an FMU is a zip, but no SSP


def test_export_ssp_bad_input_is_a_one_line_error(built_fmus, tmp_path, capsys):
    assert main(["export-ssp", "--out", str(tmp_path / "x.zip"), "--structure", str(built_fmus["structure"])]) == 2
    assert "--out" in capsys.readouterr().err
    assert main(["export-ssp", "--out", str(tmp_path / "x.ssp"), "--case", "all"]) == 2
    assert main(["run", "--ssp", str(tmp_path / "none.ssp")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_a_package_without_parameter_bindings_runs_on_the_fmus_start_values(built_fmus, tmp_path, cache):
    """A hand-trimmed package (no ParameterBindings, no .ssv): unbound parameters keep the start
    values of the FMUs' model descriptions (FMI/SSP semantics)."""
    package = export(built_fmus, tmp_path / "system.ssp")
    bare = edit(package, tmp_path / "bare.ssp", "SystemStructure.ssd", lambda text: re.sub(
        r"\s*<ssd:ParameterBindings>.*?</ssd:ParameterBindings>", "", text, flags=re.S))
    system = read_ssp(bare)
    assert system.parameters["structure"]["shock.amplitude_g"] == 400.0
    assert system.case().preload == 24.5e-3 and system.parameters["bearing"]["K_11"] == 1.2e6
    assert main(["run", "--ssp", str(bare), "--t-end", "2e-5", "--out", str(tmp_path / "bare")]) == 0

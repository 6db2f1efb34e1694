"""The contract check and the command line's handling of bad input."""
from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import pytest
from fmpy import read_model_description

from orchestrator.cli import main
from orchestrator.contract import problems, require
from orchestrator.errors import UsageError
from fmus.contract import BEARING


@pytest.fixture(scope="module")
def broken_bearing(tmp_path_factory):
    """A pythonfmu bearing without bearing.min_clearance and with bearing.force in mN."""
    from pythonfmu.builder import FmuBuilder

    folder = tmp_path_factory.mktemp("broken")
    script = folder / "BrokenBearing.py"
    names = ["slider.flying_height", "slider.pitch", "slider.roll", "slider.flying_height_rate",
             "slider.pitch_rate", "slider.roll_rate"]
    script.write_text(textwrap.dedent(f'''
        from pythonfmu import Fmi2Slave, Fmi2Causality, Fmi2Variability, Real

        class BrokenBearing(Fmi2Slave):
            def __init__(self, **kwargs):
                super().__init__(**kwargs)
                self.v = {{}}
                for name in {names!r}:
                    self.v[name] = 0.0
                    self.register_variable(Real(name, causality=Fmi2Causality.input,
                        getter=lambda n=name: self.v[n], setter=lambda x, n=name: self.v.__setitem__(n, x)), nested=False)
                for name in ("bearing.force", "bearing.pitch_moment", "bearing.roll_moment", "bearing.contact_force"):
                    self.v[name] = 0.0
                    self.register_variable(Real(name, causality=Fmi2Causality.output,
                        getter=lambda n=name: self.v[n]), nested=False)

            def do_step(self, t, h):
                return True
    '''))
    return FmuBuilder.build_FMU(script, dest=folder)


def test_contract_check_names_each_missing_or_wrong_variable(broken_bearing):
    found = problems(read_model_description(str(broken_bearing)), BEARING)
    text = "\n".join(found)
    assert "missing variable bearing.min_clearance" in text
    assert "bearing.force has unit none, expected N" in text
    assert "missing variable static.preload" in text


def test_structure_fmu_is_rejected_as_a_bearing(built_fmus):
    with pytest.raises(UsageError) as err:
        require(read_model_description(str(built_fmus["structure"])), "bearing", built_fmus["structure"])
    assert "slider.flying_height has causality output, expected input" in str(err.value)


def _cli(args, capsys):
    code = main(args)
    captured = capsys.readouterr()
    return code, captured.err


@pytest.mark.parametrize("args, needle", [
    (["--case", "IV"], "--case 'IV' is not a case"),
    (["--dt", "0"], "--dt 0.0"),
    (["--dt=-1e-6"], "--dt -1e-06"),
    (["--t-end", "-1"], "--t-end -1.0"),
    (["--ramp-clearance", "0"], "ramp clearance"),
    (["--ramp-stiffness", "-5"], "ramp contact stiffness"),
    (["--contact-tolerance", "0"], "--contact-tolerance 0.0"),
    (["--contact-tolerance", "nan"], "--contact-tolerance nan"),
    (["--bearing", "nothere.fmu"], "--bearing nothere.fmu: no such file"),
    (["--bearing", "quadratic"], "--bearing 'quadratic'"),
    (["--bearing-parameter", "grid.scheme"], "--bearing-parameter 'grid.scheme': write NAME=VALUE"),
    (["--bearing-parameter", "grid.shceme=power-law"], "has no parameter 'grid.shceme'; did you mean grid.scheme"),
    (["--bearing-parameter", "bearing.force=1"], "declares 'bearing.force' as output, not as a parameter"),
    (["--bearing-parameter", "grid.nx=10.5"], "grid.nx of ReynoldsBearing.fmu is an Integer parameter"),
    (["--bearing-parameter", "operating.rpm=fast"], "operating.rpm of ReynoldsBearing.fmu is a Real parameter"),
    (["--bearing-parameter", "static.use_cache=maybe"], "is a Boolean parameter; give true or false"),
    (["--bearing-parameter", "grid.nx=61", "--bearing-parameter", "grid.nx=81"], "grid.nx is given twice"),
    (["--bearing-parameter", "static.preload=0.03"], "static.preload is set from the case"),
    (["--structure-parameter", "shock.amplitude_g=200"], "shock.amplitude_g is set from the case"),
    (["--structure-parameter", "ramp.clearance=1e-4"], "change --ramp-clearance"),
])
def test_bad_input_gets_a_one_line_error_and_status_2(args, needle, capsys, tmp_path):
    code, err = _cli(["run", "--out", str(tmp_path), *args], capsys)
    assert code == 2
    assert needle in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_a_file_that_is_no_fmu_is_rejected(tmp_path, capsys):
    fake = tmp_path / "fake.fmu"
    fake.write_text("not a zip")
    code, err = _cli(["run", "--bearing", str(fake), "--out", str(tmp_path)], capsys)
    assert code == 2 and "is not a readable FMU" in err


def test_a_contract_breaking_bearing_is_rejected_before_the_run(broken_bearing, tmp_path, capsys):
    code, err = _cli(["run", "--bearing", str(broken_bearing), "--out", str(tmp_path)], capsys)
    assert code == 2 and "bearing.min_clearance" in err
    assert not (tmp_path / "I").exists()


def test_run_command_writes_csv_and_summary(tmp_path):
    """End to end through the console script, in a fresh process."""
    out = tmp_path / "res"
    proc = subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", "--case", "III", "--bearing", "linear", "--t-end", "2e-3",
                           "--out", str(out)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "III" / "summary.json").read_text())
    for key in ("max_disk_displacement_m", "min_clearance_m", "max_clearance_m", "max_contact_force_N",
                "ramp_contact", "coupling", "wall_time_s"):
        assert key in summary
    assert set(summary["coupling"]) >= {"mode", "mean_iterations", "max_iterations", "converged", "contact_tolerance",
                                        "unresolved_contact_steps"}
    header = (out / "III" / "timeseries.csv").read_text().splitlines()[0]
    assert header.startswith("time [s],") and "disk.displacement [m]" in header and "bearing.force [N]" in header
    assert "coupling.peak_contact_force [N]" in header


def test_fmu_parameters_from_the_command_line_reach_the_fmus_and_the_summary(tmp_path, capsys):
    """--bearing-parameter and --structure-parameter, typed by the FMUs' model descriptions: the Reynolds bearing
    starts at the static attitude of the grid and scheme given (the in-process solve of the same bearing), and
    summary.json records what was set."""
    from fmus.airbearing.reynolds import Attitude, OperatingConditions, load_design
    from fmus.airbearing.reynolds.dynamic import FilmBearing, TransientBearing, static_equilibrium
    from fmus.airbearing.reynolds.hdi import HdiModel
    from orchestrator.cases import CASES

    code, err = _cli(["run", "--case", "I", "--t-end", "3e-6", "--workers", "1", "--out", str(tmp_path),
                      "--bearing-parameter", "grid.scheme=power-law", "--bearing-parameter", "grid.nx=41",
                      "--bearing-parameter", "grid.ny = 33", "--bearing-parameter", "static.use_cache=false",
                      "--structure-parameter", "integrator.rho_infinity=0.9"], capsys)
    assert code == 0, err
    summary = json.loads((tmp_path / "I" / "summary.json").read_text())
    assert summary["fmu_parameters"] == {
        "bearing": {"grid.scheme": "power-law", "grid.nx": 41, "grid.ny": 33, "static.use_cache": False},
        "structure": {"integrator.rho_infinity": 0.9}}
    design = load_design()
    bearing = FilmBearing(design, OperatingConditions(), grid=(41, 33), scheme="power-law")
    eq = static_equilibrium(TransientBearing(bearing, HdiModel(design, bearing.cells)),
                            list(CASES["I"].static_load().values()), initial=Attitude(11.2e-9, 105e-6, -3.5e-6))
    assert summary["static_attitude"]["flying_height_m"] == pytest.approx(eq.attitude.flying_height, rel=1e-8)

"""Our FMUs as a host sees them: valid model descriptions, standalone runs, state rollback."""
from __future__ import annotations

import importlib

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from fmus.contract import BEARING, STRUCTURE
from orchestrator.build import RECIPES
from orchestrator.contract import problems
from orchestrator.fmu import Fmu


@pytest.mark.parametrize("kind", ["structure", "linear"])
def test_fmpy_validation_reports_no_problem(built_fmus, kind):
    assert validate_fmu(str(built_fmus[kind])) == []


@pytest.mark.parametrize("kind, ports", [("structure", STRUCTURE), ("linear", BEARING)])
def test_model_description_meets_the_contract_with_units(built_fmus, kind, ports):
    md = read_model_description(str(built_fmus[kind]))
    assert problems(md, ports) == []
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    reals = [v for v in md.modelVariables if v.type == "Real" and v.causality != "local"]
    recipe = RECIPES[kind]
    declared = getattr(importlib.import_module(f"fmus.{recipe.module}"), recipe.slave_class).VARIABLES
    dimensionless = {v.name for v in declared if v.unit == "1"}     # FMI: no unit attribute for a pure number
    assert all(v.unit for v in reals if v.name not in dimensionless)
    assert not any(v.unit for v in reals if v.name in dimensionless)


def test_structure_runs_standalone_through_simulate_fmu(built_fmus):
    """Free structure (bearing force held at the preload) under the default 400 G pulse."""
    result = simulate_fmu(str(built_fmus["structure"]), stop_time=3e-3, step_size=1e-6, output_interval=1e-6,
                          output=["disk.displacement", "base.total_acceleration", "slider.flying_height"])
    accel = result["base.total_acceleration"]
    assert accel.min() == pytest.approx(-400 * 9.80665, rel=1e-4)  # paper's positive shock: a_base along -z
    assert np.abs(result["disk.displacement"]).max() > 1e-5
    assert result["slider.flying_height"][0] == pytest.approx(11.2e-9)


def test_linear_bearing_runs_standalone_and_restores_preload(built_fmus):
    """At the static attitude the linear bearing carries exactly the preload; 1 nm higher it carries K_11 nm less."""
    result = simulate_fmu(str(built_fmus["linear"]), stop_time=1e-5, step_size=1e-6,
                          start_values={"slider.flying_height": 12.2e-9})
    assert result["bearing.force"][-1] == pytest.approx(24.5e-3 - 1.2e6 * 1e-9, rel=1e-12)


def test_two_of_our_fmus_and_repeated_instances_share_one_process(built_fmus):
    """Distinct bundled module names; a second and third instance load after the first is freed."""
    import sys

    for _ in range(3):
        with Fmu(built_fmus["structure"], "s") as s, Fmu(built_fmus["linear"], "b") as b:
            for f in (s, b):
                f.setup(0.0)
                f.enter_initialization()
                f.exit_initialization()
                f.do_step(0.0, 1e-6)
    bundles = {m.split(".")[0] for m in sys.modules if m.startswith("hddshock_")}
    assert any(name.startswith("hddshock_hddstructure_") for name in bundles)
    assert any(name.startswith("hddshock_linearbearing_") for name in bundles)


@pytest.mark.parametrize("kind", ["structure", "linear"])
def test_rollback_repeats_a_step_bit_identically(built_fmus, kind):
    """Save the state, take three steps with changing input, restore, take them again: outputs bit-identical."""
    with Fmu(built_fmus[kind], "x") as fmu:
        fmu.setup(0.0)
        fmu.enter_initialization()
        fmu.exit_initialization()
        outputs = [v.name for v in fmu.description.modelVariables if v.causality == "output"]
        refs = fmu.refs(outputs)
        inputs = [v.name for v in fmu.description.modelVariables if v.causality == "input"]
        t = 0.0
        for _ in range(600):  # into the pulse
            fmu.do_step(t, 1e-6)
            t += 1e-6
        first = fmu.refs(inputs[:1])
        value = fmu.get(inputs[0])
        state = fmu.get_state()
        runs = []
        for _ in range(2):
            fmu.set_state(state)
            series = []
            for k in range(3):
                fmu.set_reals(first, [value * (1.0 + 0.01 * (k + 1))])
                fmu.do_step(t + k * 1e-6, 1e-6)
                series.append(fmu.get_reals(refs))
            runs.append(np.array(series))
        fmu.free_state(state)
        assert np.array_equal(runs[0], runs[1])
        assert not np.array_equal(runs[0][0], runs[0][2])  # the steps did move the model


def test_serialized_state_round_trips(built_fmus):
    with Fmu(built_fmus["structure"], "x") as fmu:
        fmu.setup(0.0)
        fmu.enter_initialization()
        fmu.exit_initialization()
        for k in range(700):
            fmu.do_step(k * 1e-6, 1e-6)
        state = fmu.get_state()
        data = fmu.serialize_state(state)
        fmu.free_state(state)
        ref = fmu.refs(["disk.displacement"])
        fmu.do_step(7e-4, 1e-6)
        expected = fmu.get_reals(ref)
        restored = fmu.deserialize_state(data)
        fmu.set_state(restored)
        fmu.free_state(restored)
        fmu.do_step(7e-4, 1e-6)
        assert np.array_equal(fmu.get_reals(ref), expected)


def test_nan_input_is_an_fmi_error_naming_the_variable(built_fmus):
    from orchestrator.fmu import FmuError

    with Fmu(built_fmus["linear"], "x") as fmu:
        fmu.setup(0.0)
        fmu.enter_initialization()
        fmu.exit_initialization()
        fmu.set_reals(fmu.refs(["slider.pitch"]), [float("nan")])
        with pytest.raises(FmuError, match="slider.pitch"):
            fmu.do_step(0.0, 1e-6)


@pytest.mark.parametrize("kind", ["structure", "linear"])
def test_model_description_is_complete_beyond_fmpy_validation(built_fmus, kind):
    """Descriptions, declared units, start values of inputs and parameters, the ModelStructure,
    and exactly the capabilities the slaves have (orchestrator.build.description_problems)."""
    from orchestrator.build import description_problems

    assert description_problems(read_model_description(str(built_fmus[kind]))) == []


def test_the_completeness_check_finds_what_is_missing(tmp_path):
    """A bare pythonfmu FMU (no units, descriptions or start values) fails the check, by name."""
    import textwrap

    from pythonfmu.builder import FmuBuilder

    from orchestrator.build import description_problems

    script = tmp_path / "Bare.py"
    script.write_text(textwrap.dedent('''
        from pythonfmu import Fmi2Slave, Fmi2Causality, Real

        class Bare(Fmi2Slave):
            def __init__(self, **kwargs):
                super().__init__(**kwargs)
                self.y = 0.0
                self.register_variable(Real("y", causality=Fmi2Causality.output))

            def do_step(self, t, h):
                return True
    '''))
    found = "\n".join(description_problems(read_model_description(str(FmuBuilder.build_FMU(script, dest=tmp_path)))))
    assert "y has no description" in found
    assert "canGetAndSetFMUstate=False, expected True" in found


@pytest.mark.parametrize("kind", ["structure", "linear"])
def test_outputs_have_no_direct_feedthrough_as_declared(built_fmus, kind):
    """ModelStructure declares dependencies="" for outputs: setting any input at a communication
    point leaves every output unchanged until the next fmi2DoStep, which does change them."""
    with Fmu(built_fmus[kind], "x") as fmu:
        fmu.setup(0.0)
        fmu.enter_initialization()
        fmu.exit_initialization()
        outputs = fmu.refs([v.name for v in fmu.description.modelVariables
                            if v.causality == "output" and v.type == "Real"])
        inputs = [v for v in fmu.description.modelVariables if v.causality == "input"]
        before = fmu.get_reals(outputs)
        for v in inputs:
            fmu.set({v.name: True if v.type == "Boolean" else fmu.get(v.name) * 1.5 + 1e-3})
        assert np.array_equal(fmu.get_reals(outputs), before)
        fmu.do_step(0.0, 1e-6)
        assert not np.array_equal(fmu.get_reals(outputs), before)


def test_structure_handles_variable_communication_steps(built_fmus):
    """canHandleVariableCommunicationStepSize: steps of 2 us and of 1 us over one grid reach the
    same response to Newmark's second order (the step halves, the difference quarters); on the
    lumped drive, whose response is smooth enough for the asymptotic ordering to hold."""
    def run(steps):
        with Fmu(built_fmus["structure"], "x") as fmu:
            fmu.setup(0.0)
            fmu.set({"structure.model": "lumped-aluminum"})
            fmu.enter_initialization()
            fmu.exit_initialization()
            t = 0.0
            for h in steps:
                fmu.do_step(t, h)
                t += h
            return fmu.get("disk.displacement")

    base = 800 * [1e-6]  # to 0.8 ms, inside the 400 G pulse
    fine = run([h / 4 for h in base for _ in range(4)])
    mixed = run([2e-6] * 200 + [1e-6] * 400)   # variable steps, then the coarse and medium runs
    coarse, medium = run([2e-6] * 400), run(base)
    assert abs(medium - fine) < abs(coarse - fine) / 3.0
    # the mixed run's error lies between those of its step sizes; it ends on 1 us steps, and its error comes
    # within rounding (1e-8 of itself) of the all-1-us run's, so the lower bound allows 1e-6 of it
    assert min(abs(coarse - fine), abs(medium - fine)) * (1 - 1e-6) <= abs(mixed - fine) <= abs(coarse - fine) * 1.01

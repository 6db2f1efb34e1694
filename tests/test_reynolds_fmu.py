"""The ReynoldsBearing FMU as a host sees it: valid, contract-conforming, starts in equilibrium, rolls back exactly,
and names the variable when an input or parameter is bad."""
from __future__ import annotations

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from fmus.airbearing.reynolds import Attitude, OperatingConditions, load_design
from fmus.airbearing.reynolds.dynamic import FilmBearing, TransientBearing, static_equilibrium
from fmus.airbearing.reynolds.hdi import HdiModel
from fmus.airbearing.reynolds.static import static_targets
from fmus.contract import ATTITUDE_NAMES, BEARING, LOAD_NAMES
from orchestrator.contract import problems
from orchestrator.fmu import Fmu, FmuError

SMALL = {"grid.nx": 61, "grid.ny": 49}


@pytest.fixture(scope="module")
def reynolds_fmu(tmp_path_factory):
    from orchestrator.build import build_fmu

    return build_fmu("reynolds", tmp_path_factory.mktemp("reynolds_fmu"))


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    """Each test its own static-solution cache (the FMU runs in this process and reads HDDSHOCK_CACHE)."""
    monkeypatch.setenv("HDDSHOCK_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


def _start(fmu: Fmu, parameters: dict) -> dict:
    """Initialize like the orchestrator (docs/interface.md): parameters, read the static attitude, set it as input."""
    fmu.setup(0.0)
    fmu.set(parameters)
    fmu.enter_initialization()
    static = {n: fmu.get(n) for n in ("static.flying_height", "static.pitch", "static.roll")}
    fmu.set(dict(zip(ATTITUDE_NAMES, (*static.values(), 0.0, 0.0, 0.0))))
    fmu.exit_initialization()
    return static


def test_fmpy_validation_and_contract(reynolds_fmu):
    assert validate_fmu(str(reynolds_fmu)) == []
    md = read_model_description(str(reynolds_fmu))
    assert problems(md, BEARING) == []
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    names = {v.name: v for v in md.modelVariables}
    for extra in ("bearing.air_force", "bearing.intermolecular_force", "bearing.trailing_edge_flying_height",
                  "bearing.K_11", "bearing.C_33", "bearing.shear_force_x"):
        assert names[extra].causality == "output" and names[extra].unit
    assert all(names[n].causality == "calculatedParameter" for n in ("static.flying_height", "static.pitch", "static.roll"))


def test_initialization_solves_the_static_attitude_and_starts_in_equilibrium(reynolds_fmu, private_cache):
    """The calculated parameters equal the in-process static_equilibrium (same code, same grid) and the bearing
    carries exactly the parameters' load, step after step, at the static attitude."""
    design = load_design()
    bearing = FilmBearing(design, OperatingConditions(), grid=(61, 49))
    tb = TransientBearing(bearing, HdiModel(design, bearing.cells))
    targets = static_targets(design, 24.5e-3)
    eq = static_equilibrium(tb, targets, initial=Attitude(11.2e-9, 105e-6, -3.5e-6))
    with Fmu(reynolds_fmu, "b") as fmu:
        static = _start(fmu, SMALL)
        assert [static[n] for n in static] == pytest.approx(eq.attitude.as_array(), rel=1e-9, abs=1e-14)
        loads = fmu.get_reals(fmu.refs(LOAD_NAMES))
        assert loads == pytest.approx(targets, rel=1e-8, abs=1e-14)
        assert fmu.get("bearing.K_11") == pytest.approx(eq.stiffness[0, 0], rel=1e-9)
        assert fmu.get("bearing.intermolecular_force") < 0 and fmu.get("bearing.contact_force") == 0.0
        assert fmu.get("bearing.trailing_edge_flying_height") == pytest.approx(static["static.flying_height"], rel=1e-12)
        for k in range(10):
            fmu.do_step(k * 1e-6, 1e-6)
        assert fmu.get_reals(fmu.refs(LOAD_NAMES)) == pytest.approx(targets, rel=1e-8, abs=1e-14)
    assert list(private_cache.glob("bearing_static/*.npz"))
    with Fmu(reynolds_fmu, "again") as fmu:  # from the cache now: the same attitude to the last bit
        again = _start(fmu, SMALL)
    assert again == static


def test_convection_scheme_parameter_reaches_the_solver_and_the_cache_key(reynolds_fmu, private_cache):
    """grid.scheme = power-law: the static attitude is the in-process static_equilibrium of the power-law bearing
    (same code, same grid), not the exponential one's read from the same cache; both within 0.5 % of each other."""
    design = load_design()
    targets = static_targets(design, 24.5e-3)
    expected = {}
    for scheme in ("exponential", "power-law"):
        bearing = FilmBearing(design, OperatingConditions(), grid=(61, 49), scheme=scheme)
        expected[scheme] = static_equilibrium(TransientBearing(bearing, HdiModel(design, bearing.cells)), targets,
                                              initial=Attitude(11.2e-9, 105e-6, -3.5e-6)).attitude.as_array()
    for scheme in ("exponential", "power-law"):   # the first fills the cache; the second must not read its entry
        with Fmu(reynolds_fmu, scheme) as fmu:
            static = np.array(list(_start(fmu, {**SMALL, "grid.scheme": scheme}).values()))
            fmu.do_step(0.0, 1e-6)
            assert fmu.get_reals(fmu.refs(LOAD_NAMES)) == pytest.approx(targets, rel=1e-8, abs=1e-14)
        assert static == pytest.approx(expected[scheme], rel=1e-9, abs=1e-14)
    assert len(list(private_cache.glob("bearing_static/*.npz"))) == 2
    assert not np.array_equal(expected["exponential"], expected["power-law"])
    assert expected["power-law"][0] == pytest.approx(expected["exponential"][0], rel=5e-3)


def test_rollback_repeats_steps_bit_identically(reynolds_fmu):
    """Save the state after a disturbed run, take three steps with changing input twice: every output identical."""
    with Fmu(reynolds_fmu, "b") as fmu:
        static = _start(fmu, {**SMALL, "linearization.interval": 2e-6})
        outputs = [v.name for v in fmu.description.modelVariables if v.causality == "output" and v.type == "Real"]
        refs = fmu.refs(outputs)
        h_ref = fmu.refs(["slider.flying_height"])
        t = 0.0
        for k in range(5):
            fmu.set_reals(h_ref, [static["static.flying_height"] + 0.5e-9 * k])
            fmu.do_step(t, 1e-6)
            t += 1e-6
        state = fmu.get_state()
        runs = []
        for _ in range(2):
            fmu.set_state(state)
            values = []
            for k in range(3):
                fmu.set_reals(h_ref, [static["static.flying_height"] + 2e-9 - 1e-9 * k])
                fmu.do_step(t + k * 1e-6, 1e-6)
                values.append(fmu.get_reals(refs, outputs))
            runs.append(np.array(values))
        fmu.free_state(state)
        assert np.array_equal(runs[0], runs[1])
        assert not np.array_equal(runs[0][0], runs[0][2])


def test_coupling_passes_with_other_inputs_do_not_change_a_repeated_pass(reynolds_fmu):
    """As a strong-coupling master does: save the state, make passes with different inputs (each restoring it), then
    repeat the first input: every Real output is bit-identical to the first pass's (the step is a function of the
    state and the input, whatever the factorization cache holds)."""
    with Fmu(reynolds_fmu, "b") as fmu:
        static = _start(fmu, SMALL)
        outputs = [v.name for v in fmu.description.modelVariables if v.causality == "output" and v.type == "Real"]
        refs = fmu.refs(outputs)
        h_ref = fmu.refs(["slider.flying_height"])
        for k in range(3):   # falling 3 nm per step: the kept Jacobian is refreshed in every step
            fmu.set_reals(h_ref, [static["static.flying_height"] - 3e-9 * (k + 1)])
            fmu.do_step(k * 1e-6, 1e-6)
        state = fmu.get_state()
        passes = []
        for dh in (0.0, 0.3e-9, -0.05e-9, 0.01e-9, 0.0):
            fmu.set_state(state)
            fmu.set_reals(h_ref, [static["static.flying_height"] - 12e-9 + dh])
            fmu.do_step(3e-6, 1e-6)
            passes.append(fmu.get_reals(refs, outputs))
        fmu.free_state(state)
        assert np.array_equal(passes[0], passes[-1])
        assert not np.array_equal(passes[0], passes[1])


def _hdi_force(fmu: Fmu) -> float:
    return fmu.get("bearing.contact_force") + fmu.get("bearing.intermolecular_force")


def _hdi_stiffness_by_differences(fmu: Fmu, t: float, h: float, delta: float = 1e-11) -> float:
    """-d(contact + intermolecular force)/d(flying height) (N/m) at flying height h, by central differences of
    the FMU's outputs after one step to h +- delta from the current state (both are functions of the attitude
    alone); the FMU is left at its state before."""
    state = fmu.get_state()
    h_ref = fmu.refs(["slider.flying_height"])
    forces = []
    for sign in (1.0, -1.0):
        fmu.set_state(state)
        fmu.set_reals(h_ref, [h + sign * delta])
        fmu.do_step(t, 1e-6)
        forces.append(_hdi_force(fmu))
    fmu.set_state(state)
    fmu.free_state(state)
    return -(forces[0] - forces[1]) / (2 * delta)


def test_stiffness_output_holds_a_contact_that_closed_since_the_air_film_was_linearized(reynolds_fmu):
    """``linearization.interval`` spaces out the air film's (costly) K, not the contact and intermolecular parts:
    lowered into asperity contact within the interval, K_11 has moved from its static value by the change in
    -d(contact + intermolecular)/dh, compared with central differences of the FMU's own force outputs (1 %).
    The slider stays above the zero-force spacing of the intermolecular law (0.22 nm), below which a sub-cell's
    attraction is cut to zero: a kink that central differences across it would not resolve."""
    with Fmu(reynolds_fmu, "b") as fmu:
        static = _start(fmu, {**SMALL, "linearization.interval": 1.0})
        h_ref = fmu.refs(["slider.flying_height"])
        h, t = static["static.flying_height"], 0.0
        k_static = _hdi_stiffness_by_differences(fmu, t, h)
        K_static = fmu.get("bearing.K_11")
        while fmu.get("bearing.contact_force") < 1e-5:   # 0.25 nm per microsecond towards the disk
            h -= 0.25e-9
            fmu.set_reals(h_ref, [h])
            fmu.do_step(t, 1e-6)
            t += 1e-6
            assert t < 60e-6, "the slider did not reach asperity contact"
        assert fmu.get("bearing.min_clearance") > 0.3e-9
        k_contact = _hdi_stiffness_by_differences(fmu, t, h)
        assert abs(k_contact - k_static) > 10 * abs(k_static)
        assert fmu.get("bearing.K_11") - K_static == pytest.approx(k_contact - k_static, rel=1e-2)


def test_serialized_state_restores_in_a_second_instance(reynolds_fmu):
    """fmi2SerializeFMUstate / DeSerialize into another instance: the next step is bit-identical."""
    with Fmu(reynolds_fmu, "a") as a, Fmu(reynolds_fmu, "b") as b:
        static = _start(a, SMALL)
        _start(b, SMALL)
        h_ref = a.refs(["slider.flying_height"])
        a.set_reals(h_ref, [static["static.flying_height"] + 1e-9])
        a.do_step(0.0, 1e-6)
        data = a.serialize_state(a.get_state())
        b.set_state(b.deserialize_state(data))
        for fmu in (a, b):
            fmu.set_reals(h_ref, [static["static.flying_height"] + 2e-9])
            fmu.do_step(1e-6, 1e-6)
        assert a.get_reals(a.refs(LOAD_NAMES)).tolist() == b.get_reals(b.refs(LOAD_NAMES)).tolist()


def test_nan_input_is_an_fmi_error_naming_the_variable(reynolds_fmu):
    with Fmu(reynolds_fmu, "b") as fmu:
        _start(fmu, SMALL)
        fmu.set_reals(fmu.refs(["slider.pitch"]), [float("nan")])
        with pytest.raises(FmuError, match=r"slider\.pitch"):
            fmu.do_step(0.0, 1e-6)


@pytest.mark.parametrize("parameters, named", [
    ({"bearing.design": "/nonexistent/design.json"}, r"bearing\.design"),
    ({"contact.sigma": -1e-9}, r"contact\.sigma"),
    ({"contact.modulus": 0.0}, r"contact\.modulus"),
    ({"bearing.slip": "quantum"}, r"bearing\.slip"),
    ({"grid.scheme": "upwind"}, r"grid\.scheme"),
    ({"operating.rpm": -5.0}, r"operating\.rpm"),
    ({"grid.nx": 5}, r"grid\.nx"),
    ({"static.preload": 0.0}, r"static\.preload"),
    ({"solver.max_substep": 0.0}, r"solver\.max_substep"),
    ({"solver.refresh_point": "fast"}, r"solver\.refresh_point"),
    ({"solver.refresh_clearance": -1e-9}, r"solver\.refresh_clearance"),
    ({"solver.max_step_ratio": 0.5}, r"solver\.max_step_ratio"),
    ({"solver.krylov_iterations": -1}, r"solver\.krylov_iterations"),
])
def test_bad_parameters_give_an_fmi_error_naming_them(reynolds_fmu, parameters, named):
    with Fmu(reynolds_fmu, "b") as fmu:
        fmu.setup(0.0)
        fmu.set({**SMALL, **parameters})
        fmu.enter_initialization()
        with pytest.raises(FmuError, match=named):
            fmu.get("static.flying_height")


def test_invalid_design_file_names_the_polygon(reynolds_fmu, tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(load_design().source and open(load_design().source).read().replace('"depth": 0.3', '"depth": -0.3', 1))
    with Fmu(reynolds_fmu, "b") as fmu:
        fmu.setup(0.0)
        fmu.set({**SMALL, "bearing.design": str(bad)})
        fmu.enter_initialization()
        with pytest.raises(FmuError, match=r"bearing\.design.*leading step"):
            fmu.exit_initialization()


def test_coupled_run_with_the_structure_starts_in_equilibrium(reynolds_fmu, tmp_path):
    """Structure FMU + ReynoldsBearing through the orchestrator, before the shock: one pass per step, no motion."""
    from orchestrator.build import build_fmu
    from orchestrator.cases import CASES
    from orchestrator.run import RunSettings, run_case

    case = CASES["I"]
    assert case.static_load()["static.pitch_moment"] == pytest.approx(static_targets(load_design(), 24.5e-3)[1])
    structure = build_fmu("structure", tmp_path / "fmus")
    summary = run_case(case, structure, reynolds_fmu, RunSettings(t_end=2e-5, progress=False), tmp_path / "out",
                       bearing_parameters=SMALL)
    assert summary["status"] == "completed"
    assert summary["coupling"]["max_iterations"] == 1
    assert summary["max_clearance_m"] - summary["min_clearance_m"] < 1e-15

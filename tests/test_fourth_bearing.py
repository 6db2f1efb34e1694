"""A fourth bearing FMU, written here from scratch on the contract, runs a shock case unchanged.

The bearing is a stiffening (cubic) spring about its static attitude, built on the bare
ContractSlave (not on one of our bearings): other internals, the contract of docs/interface.md.

    load = load0 - K1 (a - a0) - K3 (a - a0)^3      (component-wise cubic term, no damping)

It is built with orchestrator.build's machinery, validated by fmpy, accepted by the contract
check, and run through case II on the lumped aluminum drive by run_case. References: the law
itself (the recorded loads must equal it at the recorded attitudes), the static start of the
contract (force = gram load at t = 0) and the contract's shock sign (a positive shock raises the
clearance and lowers the bearing force).
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from orchestrator.build import FmuRecipe, build_fmu
from orchestrator.cases import Case, Shock
from orchestrator.contract import ROLES, problems
from orchestrator.errors import UsageError
from orchestrator.fmu import read_description
from orchestrator.results import read_csv
from orchestrator.run import RunSettings, check_fmu, run_case

K1 = (1.0e6, 0.08, 0.02)          # N/m, N m/rad, N m/rad
K3 = (2.0e22, 5.0e5, 2.0e5)       # N/m^3, N m/rad^3, N m/rad^3
A0 = (11.0e-9, 105e-6, -3.5e-6)   # static attitude, m, rad, rad
L, W = 0.85e-3, 0.70e-3

CUBIC_BODY = f'''
    import importlib as _importlib
    _bundle = ContractSlave.__module__.rsplit(".", 2)[0]
    _contract = _importlib.import_module(_bundle + ".contract")
    _Var = _importlib.import_module(_bundle + ".fmi.variables").Var
    DESCRIPTION = "Cubic-spring bearing (test): load = load0 - K1 (a - a0) - K3 (a - a0)^3, no damping."
    VARIABLES = (lambda Var, contract, a0: tuple(
        Var(p.name, "parameter" if p.causality == "parameter" else p.causality, p.unit, p.description,
            None if p.causality == "output" else a0.get(p.name.replace("slider.", "static."), 0.0))
        for p in contract.BEARING))(_Var, _contract, dict(zip(_contract.STATIC_ATTITUDE_NAMES, {A0!r})))

    def initialize(self):
        self.step(0.0, 0.0)

    def step(self, t, h):
        c = self._contract
        v = self.values
        a = [v[n] for n in c.ATTITUDE_NAMES[:3]]
        a0 = [v[n] for n in c.STATIC_ATTITUDE_NAMES]
        load0 = [v[n] for n in c.STATIC_LOAD_NAMES]
        for name, l0, x, x0, k1, k3 in zip(c.LOAD_NAMES, load0, a, a0, {K1!r}, {K3!r}):
            v[name] = l0 - k1 * (x - x0) - k3 * (x - x0) ** 3
        v["bearing.contact_force"] = 0.0
        v["bearing.min_clearance"] = min(a[0] + a[1] * ({L!r} - x) + a[2] * (y - {W!r} / 2)
                                         for x in (0.0, {L!r}) for y in (0.0, {W!r}))
'''

#: case II (aluminum base, no ramp) on the lumped drive, the paper's 400 G over 1 ms from t = 0 to keep it short
CASE = Case("II", "aluminum base, no ramp", "lumped-aluminum", ramp=False,
            shock=Shock(amplitude_g=400.0, width=1e-3, start=0.0))


@pytest.fixture(scope="module")
def cubic_fmu(tmp_path_factory):
    return build_fmu(FmuRecipe("CubicSpringBearing", "fmi.slave", "ContractSlave", class_body=CUBIC_BODY),
                     tmp_path_factory.mktemp("cubic"))


def cubic_law(attitude: np.ndarray, load0: np.ndarray) -> np.ndarray:
    d = attitude - np.array(A0)
    return load0 - np.array(K1) * d - np.array(K3) * d**3


def test_the_fourth_bearing_is_valid_and_meets_the_contract(cubic_fmu):
    """fmpy's validator and our contract check (docs/interface.md) find nothing wrong."""
    assert validate_fmu(str(cubic_fmu)) == []
    assert problems(read_description(cubic_fmu), ROLES["bearing"]) == []
    check_fmu(cubic_fmu, "bearing")


def test_the_fourth_bearing_runs_a_shock_case_with_sane_physics(built_fmus, cubic_fmu, tmp_path):
    """Static start, the contract's shock sign, and loads that follow the bearing's own law."""
    settings = RunSettings(t_end=1e-3, dt=1e-6, progress=False)
    summary = run_case(CASE, built_fmus["structure"], cubic_fmu, settings, tmp_path)
    assert summary["status"] == "completed" and summary["steps"] == 1000
    s = read_csv(tmp_path / "II" / "timeseries.csv")
    load = CASE.static_load()
    load0 = np.array([load["static.preload"], load["static.pitch_moment"], load["static.roll_moment"]])
    # static start: the bearing carries the gram load at the static attitude, the clearance is the static one
    assert s["bearing.force"][0] == pytest.approx(load0[0], rel=1e-12)
    assert s["slider.flying_height"][0] == pytest.approx(A0[0], rel=1e-12)
    assert summary["static_attitude"]["flying_height_m"] == pytest.approx(A0[0], rel=1e-12)
    # positive shock (docs/interface.md): the slider is pulled away from the disk, the force drops
    c0 = s["bearing.min_clearance"][0]
    during = s["time"] <= CASE.shock.width
    assert np.max(s["bearing.min_clearance"][during]) > c0 * 1.3
    assert np.min(s["bearing.force"][during]) < load0[0] * 0.7
    k = int(np.argmax(s["slider.flying_height"]))
    assert s["bearing.force"][k] < load0[0]
    # the recorded loads are the cubic law at the recorded attitudes (the coupling used this FMU's physics)
    attitude = np.stack([s["slider.flying_height"], s["slider.pitch"], s["slider.roll"]], axis=1)
    recorded = np.stack([s["bearing.force"], s["bearing.pitch_moment"], s["bearing.roll_moment"]], axis=1)
    expected = cubic_law(attitude, load0)
    scale = np.array([load0[0], load0[0] * L, load0[0] * W])
    # timeseries.csv keeps 10 significant digits: the attitude's rounding times dF/dh (~6e6 N/m) is ~1e-9 of W
    assert np.max(np.abs(recorded - expected) / scale) < 1e-7
    # the cubic term matters in this run: at the largest excursion it differs from the linear spring
    d = attitude[k, 0] - A0[0]
    assert abs(K3[0] * d**3) > 0.05 * abs(K1[0] * d)


def test_a_fourth_bearing_that_breaks_the_contract_is_rejected_with_the_list(tmp_path):
    """Dropping an output and giving a moment the unit of a force: the check before the run names both."""
    body = CUBIC_BODY.replace('''for p in contract.BEARING))''',
                              '''for p in contract.BEARING if p.name != "bearing.min_clearance"))''')
    body = body.replace('''Var(p.name, "parameter" if p.causality == "parameter" else p.causality, p.unit,''',
                        '''Var(p.name, "parameter" if p.causality == "parameter" else p.causality,
            "N" if p.name == "bearing.roll_moment" else p.unit,''')
    body = body.replace('''v["bearing.min_clearance"] = min(''', '''_unused = min(''')
    assert body != CUBIC_BODY
    broken = build_fmu(dataclasses.replace(FmuRecipe("BrokenSpringBearing", "fmi.slave", "ContractSlave"),
                                           class_body=body), tmp_path)
    with pytest.raises(UsageError) as err:
        check_fmu(broken, "bearing")
    message = str(err.value)
    assert "missing variable bearing.min_clearance" in message
    assert "bearing.roll_moment has unit N, expected N.m" in message

"""The shock resistance study: the bisection itself, and the command end to end on Dask.

End to end the reference is linearity: case II with the linear bearing and no ramp is a linear
system, so the minimum clearance is affine in the shock amplitude A (for a fixed minimizing
time and corner of the ABS): c(A) = c(A1) + (A - A1) (c(A2) - c(A1)) / (A2 - A1). Two direct
runs below the threshold give the critical amplitude of head-disk contact, c(A*) = 0, without
any bisection; the bracket the command finds must contain it.
"""
from __future__ import annotations

import csv
import json
import math
from dataclasses import replace

import pytest

from orchestrator.cases import CASES, Shock
from orchestrator.errors import UsageError
from orchestrator.run import RunSettings, run_case
from orchestrator.sweep.resistance import bisection, check_range, expected_runs


def _drive(chain, outcome):
    """Run a chain against outcome(amplitude) -> row (no Dask); returns (result, amplitudes asked)."""
    asked = []
    try:
        batch = next(chain)
        while True:
            asked += [p for p in batch]
            batch = chain.send([outcome(a) for a in batch])
    except StopIteration as end:
        return end.value, asked


def _threshold(critical):
    return lambda a: {"status": "completed", "error": None,
                      "summary": {"head_disk_contact": a >= critical, "liftoff": False}}


@pytest.mark.parametrize("critical", [20.0, 123.4, 1999.0])
def test_bisection_brackets_a_known_threshold(critical):
    """On an exact step at A* the bracket holds A*, is at most rtol wide, and costs the predicted runs."""
    result, asked = _drive(bisection(1e-3, "contact", lambda a: a, 10.0, 2000.0, 0.02), _threshold(critical))
    assert result.status == "found"
    assert result.lower_g < critical <= result.upper_g
    assert result.upper_g / result.lower_g <= 1.02
    assert result.evaluations == len(asked) == expected_runs(10.0, 2000.0, 0.02)
    assert abs(math.log(result.critical_g / critical)) <= 0.5 * math.log(1.02) + 1e-12


def test_bisection_outside_the_range_and_failed_runs():
    above, asked = _drive(bisection(1e-3, "contact", lambda a: a, 10.0, 2000.0, 0.02), _threshold(5000.0))
    assert above.status == "above_range" and above.lower_g == 2000.0 and len(asked) == 2
    below, _ = _drive(bisection(1e-3, "contact", lambda a: a, 10.0, 2000.0, 0.02), _threshold(1.0))
    assert below.status == "below_range" and below.upper_g == 10.0
    never, _ = _drive(bisection(1e-3, "liftoff", lambda a: a, 10.0, 2000.0, 0.02), _threshold(100.0))
    assert never.status == "above_range"

    def fails_above_500(a):
        if a > 500:
            return {"status": "failed", "error": "strong coupling did not converge", "summary": {}}
        return _threshold(300.0)(a)

    stuck, _ = _drive(bisection(1e-3, "contact", lambda a: a, 10.0, 2000.0, 0.02), fails_above_500)
    assert stuck.status == "undetermined" and "did not converge" in stuck.note and stuck.critical_g is None


@pytest.mark.parametrize("g_min, g_max, rtol", [(0.0, 100.0, 0.02), (100.0, 50.0, 0.02), (10.0, 100.0, 0.0)])
def test_bad_ranges(g_min, g_max, rtol):
    with pytest.raises(UsageError):
        check_range(g_min, g_max, rtol)


def test_resistance_command_end_to_end(tmp_path, capsys, monkeypatch):
    """Two widths bisected in parallel on a 2-worker LocalCluster, plus the base stiffness study:
    the contact bracket holds the critical amplitude from linearity, no lift-off is found (the
    linear bearing cannot let the slider go), a stiffer base lowers the disk-ramp contact force,
    and the figures come with CSV and JSON."""
    from orchestrator.build import default_fmu
    from orchestrator.cli import main
    from orchestrator.sweep import keys

    code = keys.code_version()  # the rerun below must see the same code even if the sources are edited meanwhile
    monkeypatch.setattr(keys, "code_version", lambda: code)

    out = tmp_path / "res"
    args = ["resistance", "--widths", "3e-4,5e-4", "--case", "II", "--structure-model", "lumped-aluminum",
            "--sign", "negative", "--start", "0",
            "--t-after", "5e-4", "--g-min", "50", "--g-max", "1600", "--rtol", "0.05",
            "--stiffness-factors", "1,4", "--stiffness-t-end", "2e-3", "--workers", "2", "--out", str(out),
            "--bearing-parameter", "K_11=1.2e6"]   # the linear bearing's default: the same physics, in every run
    assert main(args) == 0
    rows = list(csv.DictReader(open(out / "evaluations.csv")))
    assert rows and all(float(r["fmu_parameters.bearing.K_11"]) == 1.2e6 for r in rows)
    curve = json.loads((out / "resistance_curve.json").read_text())["rows"]
    for name in ("resistance_curve.png", "resistance_curve.csv", "ramp_force_vs_base_stiffness.png",
                 "ramp_force_vs_base_stiffness.csv", "ramp_force_vs_base_stiffness.json", "evaluations.csv"):
        assert (out / name).is_file(), name
    structure, bearing = default_fmu("structure"), default_fmu("linear")
    for width in (3e-4, 5e-4):
        contact = next(b for b in curve if b["width_s"] == width and b["event"] == "contact")
        assert contact["status"] == "found"

        def min_clearance(amplitude):
            case = replace(CASES["II"], structure_model="lumped-aluminum",
                           shock=Shock(amplitude_g=-amplitude, width=width, start=0.0))
            return run_case(case, structure, bearing, RunSettings(width + 5e-4, 1e-6, progress=False),
                            tmp_path / "direct")["min_clearance_m"]

        a1, a2 = 0.6 * contact["lower_g"], 0.9 * contact["lower_g"]
        c1, c2 = min_clearance(a1), min_clearance(a2)
        critical = a1 - c1 * (a2 - a1) / (c2 - c1)
        assert contact["lower_g"] < critical <= contact["upper_g"]
        liftoff = next(b for b in curve if b["width_s"] == width and b["event"] == "liftoff")
        assert liftoff["status"] == "above_range"
    ramp = json.loads((out / "ramp_force_vs_base_stiffness.json").read_text())["rows"]
    force = {r["base_stiffness_factor"]: r["max_ramp_contact_force_N"] for r in ramp}
    assert force[4.0] < force[1.0]
    # rerun: every point comes from the journal
    capsys.readouterr()
    assert main(args) == 0
    assert "resistance: 0 runs" in capsys.readouterr().err
    assert json.loads((out / "resistance_curve.json").read_text())["rows"] == curve

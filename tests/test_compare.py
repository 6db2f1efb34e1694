"""``hddshock compare``: one case, several bearings, overlays and where the decoupled models deviate.

References: a hand-made pair of series with known deviations; the runs' own time series (the
deviations in comparison.json must be those of the CSVs), the contract's static start (every bearing carries the gram load at t = 0, the linear one
at exactly the Reynolds bearing's static attitude it is given), and the bad-input rules of the
command line (unknown names are named with the valid ones, fewer than two bearings is an error).
"""
from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from orchestrator.cases import Case, Shock
from orchestrator.cli import main
from orchestrator.compare import compare, deviation, parse_bearings
from orchestrator.errors import UsageError
from orchestrator.results import read_csv
from orchestrator.run import RunSettings

#: case I (rigid base) on the lumped drive with an early, short 400 G pulse: 300 steps per bearing
CASE = Case("I", "rigid base, no ramp", "lumped-rigid", ramp=False, shock=Shock(amplitude_g=400.0, width=3e-4,
                                                                              start=0.0))


def test_unknown_bearings_and_too_few_are_clear_errors(capsys):
    with pytest.raises(UsageError) as err:
        parse_bearings("linear,cubic")
    assert "'cubic'" in str(err.value) and "linear, quasistatic, reynolds" in str(err.value)
    with pytest.raises(UsageError, match="at least two"):
        parse_bearings("reynolds")
    with pytest.raises(UsageError, match="twice"):
        parse_bearings("linear,linear")
    with pytest.raises(UsageError, match="no such file"):
        parse_bearings("linear,/nowhere/Bearing.fmu")
    assert main(["compare", "--bearings", "linear"]) == 2
    message = capsys.readouterr().err
    assert "at least two" in message and "Traceback" not in message
    assert main(["compare", "--bearings", "linear,structure"]) == 2
    assert "'structure' is not a bearing" in capsys.readouterr().err


def test_intervals_of_deviation_are_where_the_flying_height_differs():
    """A hand-made pair of series: the flying height 20 % off from 2 to 4 us, 5 % elsewhere."""
    t = np.arange(8) * 1e-6
    h_ref = np.full(8, 11e-9)
    ref = {"time": t, "slider.flying_height": h_ref, "bearing.min_clearance": h_ref - 1e-9,
           "bearing.force": np.full(8, 0.0245)}
    h = h_ref * 1.05
    h[2:5] = h_ref[2:5] * 1.2
    s = {"time": t, "slider.flying_height": h, "bearing.min_clearance": h - 2e-9,
         "bearing.force": np.full(8, 0.0245) + 1e-3 * (h > 12e-9)}
    d = deviation(s, ref, 0.1)
    assert d["deviating_intervals_s"] == [[2e-6, 4e-6]]
    assert d["deviating_time_s"] == pytest.approx(3e-6)
    assert d["max_flying_height_deviation_m"] == pytest.approx(2.2e-9)
    assert d["max_relative_flying_height_deviation"] == pytest.approx(0.2)
    assert d["max_clearance_deviation_m"] == pytest.approx(1.2e-9)
    assert d["max_relative_clearance_deviation"] == pytest.approx(1.2 / 10)
    assert d["max_force_deviation_N"] == pytest.approx(1e-3)
    assert d["max_force_deviation_of_preload"] == pytest.approx(1e-3 / 0.0245)


def test_compare_runs_three_bearings_and_reports_their_deviation(built_fmus, tmp_path):
    settings = RunSettings(t_end=3e-4, dt=1e-6, progress=False)
    bearings = parse_bearings("linear,quasistatic,reynolds")
    result = compare(CASE, bearings, built_fmus["structure"], settings, tmp_path)
    assert result["reference"] == "reynolds"
    runs = result["bearings"]
    assert set(runs) == {"linear", "quasistatic", "reynolds"}
    series = {}
    for name in runs:
        assert runs[name]["status"] == "completed", runs[name]
        series[name] = read_csv(tmp_path / name / "I" / "timeseries.csv")
        assert series[name]["bearing.force"][0] == pytest.approx(24.5e-3, rel=1e-6)   # static start
    ref = series["reynolds"]
    # the linear bearing is the Reynolds bearing linearized at its own static attitude
    assert series["linear"]["slider.flying_height"][0] == pytest.approx(ref["slider.flying_height"][0], rel=1e-9)
    # the quasi-static bearing's static attitude is that of the same steady bearing, to the table's accuracy
    assert series["quasistatic"]["slider.flying_height"][0] == pytest.approx(ref["slider.flying_height"][0],
                                                                              rel=0.01)
    assert "deviation_from_reynolds" not in runs["reynolds"]
    for name in ("linear", "quasistatic"):
        d = runs[name]["deviation_from_reynolds"]
        dh = series[name]["slider.flying_height"] - ref["slider.flying_height"]
        assert d["max_flying_height_deviation_m"] == pytest.approx(dh[np.argmax(np.abs(dh))], rel=1e-9)
        assert d["max_relative_flying_height_deviation"] == pytest.approx(
            np.max(np.abs(dh) / ref["slider.flying_height"]), rel=1e-9)
        dc = series[name]["bearing.min_clearance"] - ref["bearing.min_clearance"]
        assert d["max_clearance_deviation_m"] == pytest.approx(dc[np.argmax(np.abs(dc))], rel=1e-9)
    # the shock moves the slider: every model sees the clearance rise and the force drop
    for name, s in series.items():
        assert np.max(s["bearing.min_clearance"]) > 1.1 * s["bearing.min_clearance"][0], name
        assert np.min(s["bearing.force"]) < 0.9 * 24.5e-3, name
    for stem in ("flying_height", "clearance", "bearing_force", "pitch", "roll"):
        assert (tmp_path / f"{stem}.png").stat().st_size > 10_000
    saved = json.loads((tmp_path / "comparison.json").read_text())
    assert saved["bearings"]["linear"]["max_clearance_m"] == pytest.approx(runs["linear"]["max_clearance_m"])
    rows = list(csv.DictReader(open(tmp_path / "comparison.csv")))
    assert [r["bearing"] for r in rows] == ["linear", "quasistatic", "reynolds"]
    assert float(rows[0]["max_flying_height_deviation_m"]) == pytest.approx(
        runs["linear"]["deviation_from_reynolds"]["max_flying_height_deviation_m"])
    md = (tmp_path / "comparison.md").read_text()
    assert "Deviation from the dynamic Reynolds bearing" in md and "**quasistatic**" in md and "**linear**" in md


def test_a_bearing_that_fails_midway_is_compared_up_to_where_it_stopped(built_fmus, tmp_path):
    """A bearing FMU that returns fmi2Error from 50 us on (a user's FMU, given by path): the
    comparison still completes, records the failure with the FMU's message and compares the runs
    up to the failure."""
    from orchestrator.build import FmuRecipe, build_fmu

    body = '''
    def step(self, t, h):
        if t >= 5e-5 - 1e-12:
            raise RuntimeError("film solver diverged (deliberate test failure)")
        super().step(t, h)
'''
    failing = build_fmu(FmuRecipe("StoppingBearing", "airbearing.linear_slave", "LinearBearingSlave",
                                  class_body=body), tmp_path / "fmu")
    bearings = parse_bearings(f"linear,{failing}")
    assert [b.label for b in bearings] == ["linear", "StoppingBearing"]
    settings = RunSettings(t_end=1e-4, dt=1e-6, progress=False)
    result = compare(CASE, bearings, built_fmus["structure"], settings, tmp_path / "out", linear_parameters=False)
    stopped = result["bearings"]["StoppingBearing"]
    assert stopped["status"] == "failed" and "deliberate test failure" in stopped["error"]
    assert stopped["t_reached_s"] == pytest.approx(5e-5, abs=1e-12)
    assert result["bearings"]["linear"]["status"] == "completed"
    assert result["reference"] is None
    assert "No `reynolds` run" in (tmp_path / "out" / "comparison.md").read_text()


def test_bearing_parameters_reach_every_bearing_that_has_them_and_the_linearization(tmp_path, capsys):
    """--bearing-parameter grid.nx, grid.ny, grid.scheme: the Reynolds run is on that grid and scheme, and the
    linear bearing is linearized from the same Reynolds bearing (it starts at exactly the Reynolds run's static
    attitude, which the default grid would miss by 0.1 nm); K_11 goes to the linear bearing alone; a name no
    bearing has is refused naming the bearings."""
    args = ["compare", "--bearings", "linear,reynolds", "--case", "I", "--t-end", "5e-6", "--out", str(tmp_path),
            "--bearing-parameter", "grid.nx=41", "--bearing-parameter", "grid.ny=33",
            "--bearing-parameter", "grid.scheme=power-law"]
    assert main(args) == 0, capsys.readouterr().err
    result = json.loads((tmp_path / "comparison.json").read_text())["bearings"]
    film = {"grid.nx": 41, "grid.ny": 33, "grid.scheme": "power-law"}
    assert result["reynolds"]["fmu_parameters"] == film and "fmu_parameters" not in result["linear"]
    summaries = {b: json.loads((tmp_path / b / "I" / "summary.json").read_text()) for b in ("linear", "reynolds")}
    assert summaries["reynolds"]["fmu_parameters"]["bearing"] == film
    static = {b: read_csv(tmp_path / b / "I" / "timeseries.csv")["slider.flying_height"][0] for b in summaries}
    assert static["linear"] == pytest.approx(static["reynolds"], rel=1e-9)
    assert abs(static["reynolds"] - 10.988e-9) > 0.1e-9     # not the default grid's
    assert main([*args, "--bearing-parameter", "K_11=2e6", "--t-end", "2e-6"]) == 0
    assert json.loads((tmp_path / "linear" / "I" / "summary.json").read_text())["fmu_parameters"]["bearing"][
        "K_11"] == 2e6
    capsys.readouterr()
    assert main([*args, "--bearing-parameter", "grid.shceme=power-law"]) == 2
    assert "none of the bearings (LinearBearing.fmu, ReynoldsBearing.fmu) has a parameter 'grid.shceme'" in \
        capsys.readouterr().err

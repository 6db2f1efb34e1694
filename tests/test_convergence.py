"""``hddshock convergence``: the step and tolerance study behind the run defaults (orchestrator/convergence.py).

References: the three runs' own summary.json (each peak value and its change recomputed here), a
re-run of the study that reuses the completed runs (same numbers, no run made), a variant cut short
(compared up to where it got), and synthetic clearance histories with a known parting time.
"""
from __future__ import annotations

import json
import os

import numpy as np
import pytest

from orchestrator.cli import main
from orchestrator.convergence import QUANTITIES, VARIANTS, agree_until, apart, relative_changes

T_END = 1e-4


def _study(built_fmus, out, *args) -> int:
    return main(["convergence", "--case", "I", "--bearing", "linear", "--structure", str(built_fmus["structure"]),
                 "--t-end", str(T_END), "--out", str(out), *args])


@pytest.fixture(scope="module")
def study(built_fmus, tmp_path_factory):
    out = tmp_path_factory.mktemp("convergence")
    assert _study(built_fmus, out, "--workers", "2") == 0
    return out


def _summaries(out):
    return {name: json.loads((out / "I" / name / "I" / "summary.json").read_text()) for name in VARIANTS}


def test_the_study_reports_the_change_of_each_summary_value(study):
    summaries = _summaries(study)
    result = json.loads((study / "convergence.json").read_text())["I"]
    assert summaries["half_dt"]["steps"] == 2 * summaries["base"]["steps"] == 200
    assert summaries["tight_tolerance"]["coupling"]["tolerance"] == summaries["base"]["coupling"]["tolerance"] / 10
    assert (summaries["tight_contact"]["coupling"]["contact_tolerance"]
            == summaries["base"]["coupling"]["contact_tolerance"] / 4)
    assert result["status"] == dict.fromkeys(VARIANTS, "completed")
    for name in VARIANTS[1:]:
        # peaks from the time series (written to 10 digits) against the summaries' full-precision ones
        assert result["changes"][name] == pytest.approx(relative_changes(summaries["base"], summaries[name]),
                                                        rel=1e-6, abs=1e-8)
        assert result["compared_until_s"][name] == pytest.approx(T_END)
        assert result["agree_until_s"][name] == pytest.approx(T_END)   # a linear bearing, 100 us of flight
        assert result["apart_s"][name] == []
    table = (study / "convergence.md").read_text()
    assert all(q in table for q in QUANTITIES) and "| half_dt | completed |" in table


def test_reuse_reads_the_completed_runs_instead_of_running_them(study, built_fmus, capsys):
    before = {name: os.stat(study / "I" / name / "I" / "summary.json").st_mtime_ns for name in VARIANTS}
    first = json.loads((study / "convergence.json").read_text())
    assert _study(built_fmus, study, "--reuse") == 0
    out = capsys.readouterr().out
    assert all(f"case I {name}: reusing the completed run" in out for name in VARIANTS)
    assert {name: os.stat(study / "I" / name / "I" / "summary.json").st_mtime_ns for name in VARIANTS} == before
    assert json.loads((study / "convergence.json").read_text()) == first


def test_a_variant_cut_short_is_compared_up_to_where_it_got(study, built_fmus, tmp_path):
    """The half-step run 'interrupted' at 60 us (its time series cut there, its status so): its peaks
    are compared with the base run's up to 60 us, and a run that did not complete is not reused."""
    import shutil

    from orchestrator.cases import CASES
    from orchestrator.convergence import compare, reusable
    from orchestrator.fmu import file_sha256
    from orchestrator.results import read_csv
    from orchestrator.run import RunSettings, peak_values

    out = tmp_path / "cut"
    shutil.copytree(study / "I", out / "I")
    half = out / "I" / "half_dt" / "I"
    lines = (half / "timeseries.csv").read_text().splitlines(keepends=True)
    (half / "timeseries.csv").write_text("".join(lines[:1 + 121]))   # 0 ... 60 us at 0.5 us
    summary = json.loads((half / "summary.json").read_text())
    (half / "summary.json").write_text(json.dumps(summary | {"status": "interrupted"}))
    settings = RunSettings(T_END, 1e-6)
    digests = {"structure": file_sha256(built_fmus["structure"]), "bearing": file_sha256(built_fmus["linear"])}
    assert not reusable(half, CASES["I"], RunSettings(T_END, 0.5e-6), digests)
    runs = {name: out / "I" / name / "I" for name in VARIANTS}
    result = compare(CASES["I"], runs, settings)
    assert result["status"]["half_dt"] == "interrupted"
    assert result["compared_until_s"]["half_dt"] == pytest.approx(60e-6)
    base = read_csv(runs["base"] / "timeseries.csv")
    cut = read_csv(half / "timeseries.csv")
    upto = lambda s: slice(0, int(np.searchsorted(s["time"], 60e-6 * (1 + 1e-9))))
    expected = relative_changes(peak_values(lambda n: base[n], upto(base)), peak_values(lambda n: cut[n], upto(cut)))
    changes = result["changes"]["half_dt"]
    assert {q: changes[q] for q in expected} == pytest.approx(expected)
    assert set(changes) == set(QUANTITIES)   # the contact impulses too: both runs record them
    assert result["compared_until_s"]["tight_tolerance"] == pytest.approx(T_END)


def test_agree_until_is_where_the_clearances_part():
    t = np.linspace(0.0, 1e-3, 1001)
    base = {"time": t, "bearing.min_clearance": 10e-9 + 0 * t}
    fine_t = np.linspace(0.0, 1e-3, 2001)
    # the band is max(2 % of 10 nm, 1 nm) = 1 nm: 0.1 nm and 0.5 nm off agree, 3 nm off (from 0.7005 ms) parts
    refined = {"time": fine_t, "bearing.min_clearance": 10e-9 + np.where(fine_t < 0.4e-3, 0.1e-9,
                                                                        np.where(fine_t < 0.7005e-3, 0.5e-9, 3e-9))}
    assert agree_until(base, refined) == pytest.approx(0.700e-3)
    assert apart(base, refined) == [pytest.approx([0.701e-3, 1e-3])]
    # two blips 3 nm off, 5 us apart (joined: within 10 us), then agreement again
    blips = ((fine_t > 0.2e-3) & (fine_t < 0.25e-3)) | ((fine_t > 0.255e-3) & (fine_t < 0.26e-3))
    bumpy = {"time": fine_t, "bearing.min_clearance": 10e-9 + 3e-9 * blips}
    assert agree_until(base, bumpy) == pytest.approx(0.2e-3)
    assert apart(base, bumpy) == [pytest.approx([0.201e-3, 0.259e-3])]
    assert agree_until(base, base) == pytest.approx(1e-3)
    shorter = {"time": fine_t[:1001], "bearing.min_clearance": refined["bearing.min_clearance"][:1001]}
    assert agree_until(base, shorter) == pytest.approx(0.5e-3)   # agrees throughout the common span


def test_bad_options_get_clear_errors(built_fmus, tmp_path, capsys):
    for args, message in ((["--workers", "0"], "--workers 0"), (["--checkpoint-every", "-1"], "--checkpoint-every -1"),
                          (["--tolerance", "0"], "--tolerance")):
        assert _study(built_fmus, tmp_path, *args) == 2
        assert message in capsys.readouterr().err


def test_values_over_the_criterion_are_named(study, built_fmus, tmp_path, capsys):
    """The half-step run's disk displacement made 10 % larger in its time series (a reused run): the
    command names the value over 2 % and the table marks it."""
    import shutil

    out = tmp_path / "edited"
    shutil.copytree(study, out)
    path = out / "I" / "half_dt" / "I" / "timeseries.csv"
    header, *rows = path.read_text().splitlines()
    k = header.split(",").index("disk.displacement [m]")
    data = np.array([[float(x) for x in r.split(",")] for r in rows])
    data[:, k] = 1.1 * data[:, k] + 1e-5   # the base run's disk has not moved yet in 100 us
    np.savetxt(path, data, delimiter=",", header=header, comments="", fmt="%.10g")
    assert _study(built_fmus, out, "--reuse") == 0
    printed = capsys.readouterr().out
    assert "over 2%: max_disk_displacement_m" in printed
    row = next(line for line in (out / "convergence.md").read_text().splitlines()
               if line.startswith("| max_disk_displacement_m |"))
    assert row.split("|")[4].strip().endswith("over") and row.split("|")[6].strip().endswith("ok")
    result = json.loads((out / "convergence.json").read_text())["I"]
    assert result["changes"]["half_dt"]["max_disk_displacement_m"] > 0.02


def test_a_sum_is_judged_up_to_where_the_runs_last_part(study, built_fmus, tmp_path, capsys):
    """Reference: hand-made histories in the study's runs (reused). The half-step run's minimum clearance
    is made 3 nm off the base run's from 60 us on (so they part there for good) and both get a contact
    impulse: 100 nN s between 20 and 40 us in both, and in the half-step run 50 nN s more after 70 us (a
    tail the base run does not have). The impulse is judged up to 60 us (no change), its whole-span change
    (50 %) is reported beside it and named by the command; the same extra impulse before the parting
    (at 50 us) is judged and over."""
    import shutil

    def edit(path, change):
        header, *rows = path.read_text().splitlines()
        names = header.split(",")
        data = np.array([[float(x) for x in r.split(",")] for r in rows])
        change(data, {n.split(" [")[0]: k for k, n in enumerate(names)})
        np.savetxt(path, data, delimiter=",", header=header, comments="", fmt="%.10g")

    def impulse(extra_from):
        def change(data, k):
            t = data[:, k["time"]]
            data[:, k["coupling.contact_impulse"]] = 1e-7 * np.clip((t - 20e-6) / 20e-6, 0, 1)
            if extra_from is not None:
                data[:, k["coupling.contact_impulse"]] += 5e-8 * (t > extra_from)
                data[:, k["bearing.min_clearance"]] += 3e-9 * (t >= 60e-6)
        return change

    for extra_from, judged in ((70e-6, "ok"), (50e-6, "over")):
        out = tmp_path / f"tail_{extra_from}"
        shutil.copytree(study, out)
        for name in VARIANTS:
            edit(out / "I" / name / "I" / "timeseries.csv", impulse(extra_from if name == "half_dt" else None))
        assert _study(built_fmus, out, "--reuse") == 0
        printed = capsys.readouterr().out
        result = json.loads((out / "convergence.json").read_text())["I"]
        assert result["parted_s"]["half_dt"] == pytest.approx(60e-6, abs=1e-6)
        assert result["parted_s"]["tight_tolerance"] == pytest.approx(T_END)    # never part
        assert result["whole_span_changes"]["half_dt"]["head_disk_contact_impulse_Ns"] == pytest.approx(0.5)
        judged_change = result["changes"]["half_dt"]["head_disk_contact_impulse_Ns"]
        assert judged_change == (0.0 if judged == "ok" else pytest.approx(0.5))
        assert "head_disk_contact_impulse_Ns: judged up to where the runs last part" in printed
        assert ("over 2%: head_disk_contact_impulse_Ns" in printed) == (judged == "over")
        row = next(line for line in (out / "convergence.md").read_text().splitlines()
                   if line.startswith("| head_disk_contact_impulse_Ns |"))
        assert f"{judged} to 0.06 ms (whole span 50.00%)" in row.split("|")[4]


def test_a_finer_bearing_grid_is_a_fifth_run(built_fmus, tmp_path, capsys):
    """--bearing-grid: the fine_grid run has the Reynolds bearing on that grid (its summary's fmu_parameters; the
    other runs on the grid --bearing-parameter gives every run), it is compared like the others (its changes
    recomputed from the summaries), named in convergence.md, reused by --reuse only for the same grid."""
    from orchestrator.build import default_fmu

    bearing = str(default_fmu("reynolds"))
    args = ["convergence", "--case", "I", "--bearing", bearing, "--structure", str(built_fmus["structure"]),
            "--t-end", "1e-5", "--out", str(tmp_path), "--bearing-parameter", "grid.nx=41",
            "--bearing-parameter", "grid.ny=33", "--workers", "2"]
    assert main([*args, "--bearing-grid", "61", "49"]) == 0
    summaries = {name: json.loads((tmp_path / "I" / name / "I" / "summary.json").read_text())
                 for name in (*VARIANTS, "fine_grid")}
    assert summaries["fine_grid"]["fmu_parameters"]["bearing"] == {"grid.nx": 61, "grid.ny": 49}
    assert all(summaries[n]["fmu_parameters"]["bearing"] == {"grid.nx": 41, "grid.ny": 33} for n in VARIANTS)
    assert (summaries["fine_grid"]["static_attitude"]["flying_height_m"]
            != summaries["base"]["static_attitude"]["flying_height_m"])
    result = json.loads((tmp_path / "convergence.json").read_text())["I"]
    assert result["status"] == dict.fromkeys((*VARIANTS, "fine_grid"), "completed")
    assert result["labels"]["fine_grid"] == "bearing grid 61 x 49"
    assert result["changes"]["fine_grid"] == pytest.approx(relative_changes(summaries["base"], summaries["fine_grid"]),
                                                           rel=1e-6, abs=1e-8)
    assert result["changes"]["fine_grid"]["min_clearance_m"] > 0
    assert "| fine_grid | completed |" in (tmp_path / "convergence.md").read_text()
    assert "bearing grid 61 x 49: " in capsys.readouterr().out
    assert main([*args, "--bearing-grid", "61", "49", "--reuse"]) == 0
    assert capsys.readouterr().out.count("reusing the completed run") == 5
    assert main([*args, "--bearing-grid", "51", "41", "--reuse"]) == 0    # another grid: the fine_grid run again
    out = capsys.readouterr().out
    assert out.count("reusing the completed run") == 4 and "case I fine_grid: reusing" not in out
    assert json.loads((tmp_path / "I" / "fine_grid" / "I" / "summary.json").read_text())[
        "fmu_parameters"]["bearing"] == {"grid.nx": 51, "grid.ny": 41}


def test_bearing_grid_options_are_checked_against_the_bearing(built_fmus, tmp_path, capsys):
    assert _study(built_fmus, tmp_path, "--bearing-grid", "161", "133") == 2
    assert "--bearing-grid 'grid.nx=161': LinearBearing.fmu has no parameter 'grid.nx'" in capsys.readouterr().err
    assert _study(built_fmus, tmp_path, "--bearing-parameter", "K_11=nan") == 2
    assert "K_11 of LinearBearing.fmu is a Real parameter" in capsys.readouterr().err

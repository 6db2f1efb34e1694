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

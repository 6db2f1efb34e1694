"""summary.json of a run: the slider-tilt validity warning (orchestrator/run.py, MAX_MODELLED_TILT) and
the head-disk contact events.

Reference: hand-made time series whose tilt crosses the limit at a known time, and whose contact
impulse grows in known steps.
"""
from __future__ import annotations

import numpy as np
import pytest

from orchestrator.cases import select
from orchestrator.results import Recorder
from orchestrator.run import MAX_MODELLED_TILT, RunSettings, contact_events, summarize, write_contacts

NAMES = ["disk.displacement", "bearing.min_clearance", "bearing.contact_force", "ramp.top_force",
         "ramp.bottom_force", "coupling.iterations", "base.displacement_spindle", "base.displacement_pivot",
         "slider.pitch", "slider.roll", "slider.flying_height_rate", "coupling.contact_impulse"]


def _summary(pitch: np.ndarray, impulse: np.ndarray | None = None, force: np.ndarray | None = None) -> dict:
    rec = Recorder(NAMES, ["1"] * len(NAMES))
    for k, p in enumerate(pitch):
        values = dict.fromkeys(NAMES, 0.0) | {"bearing.min_clearance": 1e-8, "slider.pitch": p,
                                              "slider.flying_height_rate": 0.1 * k,
                                              "disk.displacement": 1e-4 * k * k,
                                              "bearing.contact_force": 0.01 * k if force is None else force[k],
                                              "coupling.contact_impulse": 0.0 if impulse is None else impulse[k]}
        rec.add(k * 1e-6, np.array([values[n] for n in NAMES]))
    static = {"static.flying_height": 1e-8, "static.pitch": 1e-4, "static.roll": 0.0}
    return summarize(select("II")[0], rec, RunSettings(t_end=5e-6, dt=1e-6), static, "completed", None, 1.0)


def test_a_tilt_beyond_what_the_models_describe_is_flagged_with_its_time():
    s = _summary(np.array([1e-4, 0.01, 0.12, 0.3, 0.02, 0.0]))
    assert s["max_slider_tilt_rad"] == 0.3 and s["max_slider_speed_m_s"] == 0.5
    assert len(s["warnings"]) == 1 and "from t = 0.003 ms" in s["warnings"][0] and "300 mrad" in s["warnings"][0]
    assert s["modelled_until_s"] == 3e-6
    # the peaks up to that time (samples 0..3) beside those of the whole run (0..5)
    assert s["modelled_span"]["max_disk_displacement_m"] == pytest.approx(9e-4)
    assert s["max_disk_displacement_m"] == pytest.approx(25e-4)
    assert s["modelled_span"]["max_contact_force_N"] == pytest.approx(0.03)
    assert s["max_contact_force_N"] == pytest.approx(0.05)


def test_a_run_within_the_modelled_tilt_has_no_warning():
    s = _summary(np.full(6, 0.5 * MAX_MODELLED_TILT))
    assert s["warnings"] == [] and s["modelled_until_s"] is None and s["modelled_span"] is None


def test_the_report_compares_the_peaks_up_to_the_warning_with_the_paper():
    """The paper comparison of a run that left the modelled tilt uses the modelled span's peaks
    (900 um up to 3 us here, not the 2500 um the non-physical remainder reaches)."""
    from orchestrator.report import comparison_rows

    s = _summary(np.array([1e-4, 0.01, 0.12, 0.3, 0.02, 0.0]))
    rows = {(case, quantity): (ours, verdict) for case, quantity, ours, _, verdict in comparison_rows({"I": s})}
    assert rows[("I", "values below taken up to")][0] == "0.00 ms"
    assert rows[("I", "max disk displacement")][0] == "900 µm"
    s_ok = _summary(np.zeros(6))
    rows_ok = {(c, q): o for c, q, o, _, _ in comparison_rows({"I": s_ok})}
    assert ("I", "values below taken up to") not in rows_ok and rows_ok[("I", "max disk displacement")] == "2500 µm"


def test_the_base_share_is_the_papers_difference_of_cases_i_and_ii():
    """The paper's "base > 70 %" is (453 - 127) / 453 um, its cases II and I (section 3.1): the report
    forms it from our I and II (2500 against 600 um here: 76 %, a pass), and lists the base under the
    spindle over the disk displacement (1000 of 2500 um, 40 %) without a verdict: the paper quotes no value."""
    from orchestrator.report import comparison_rows

    flexible = _summary(np.zeros(6)) | {"base_displacement_spindle_max_m": 1e-3}
    rigid = _summary(np.zeros(6)) | {"max_disk_displacement_m": 6e-4}
    rows = {(c, q): (o, p, v) for c, q, o, p, v in comparison_rows({"I": rigid, "II": flexible})}
    assert rows[("II", "base share of the disk displacement, (II - I) / II")] == ("76 %", "> 70 %", "✓")
    assert rows[("II", "base at the spindle / disk displacement (peaks)")] == ("40 %", "– (Figs. 6, 7)", "")
    stiff = rigid | {"max_disk_displacement_m": 1e-3}   # the base adds 60 % to the rigid drive's 1000 um
    rows = {(c, q): v for c, q, _, _, v in comparison_rows({"I": stiff, "II": flexible})}
    assert rows[("II", "base share of the disk displacement, (II - I) / II")] == "✗"
    alone = {q for c, q, *_ in comparison_rows({"II": flexible})}   # without case I the share is not formed
    assert "base share of the disk displacement, (II - I) / II" not in alone


def test_contact_events_are_the_runs_of_steps_that_add_impulse(tmp_path):
    """Steps 2-3 add 1 and 2 uN s, step 6 (a contact inside its sub-steps: zero force at both ends) 0.5,
    steps 8-9 0.25 each: three events with their starts, ends, impulses and sampled peaks."""
    impulse = 1e-6 * np.array([0, 0, 1, 3, 3, 3, 3.5, 3.5, 3.75, 4.0])
    force = np.array([0, 0, 0.4, 0, 0, 0, 0, 0, 0.2, 0.1])
    s = _summary(np.zeros(10), impulse, force)
    assert s["head_disk_contact_events"] == 3
    assert s["head_disk_contact_impulse_Ns"] == pytest.approx(4e-6)
    assert s["max_contact_event_impulse_Ns"] == pytest.approx(3e-6)
    rec = Recorder(["coupling.contact_impulse", "bearing.contact_force"], ["N.s", "N"])
    for k in range(10):
        rec.add(k * 1e-6, np.array([impulse[k], force[k]]))
    events = contact_events(rec.column)
    assert [e["start_s"] for e in events] == pytest.approx([1e-6, 5e-6, 7e-6])
    assert [e["end_s"] for e in events] == pytest.approx([3e-6, 6e-6, 9e-6])
    assert [e["impulse_Ns"] for e in events] == pytest.approx([3e-6, 0.5e-6, 0.5e-6])
    assert [e["max_sampled_force_N"] for e in events] == pytest.approx([0.4, 0.0, 0.2])
    table = np.loadtxt(write_contacts(tmp_path / "contacts.csv", events), delimiter=",", skiprows=1, ndmin=2)
    assert table.shape == (3, 4) and table[0, 2] == pytest.approx(3e-6)
    assert write_contacts(tmp_path / "none.csv", []).read_text().splitlines() == [
        "start [s],end [s],impulse [N.s],max sampled force [N]"]

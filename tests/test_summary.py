"""summary.json of a run: the slider-tilt validity warning (orchestrator/run.py, MAX_MODELLED_TILT).

Reference: a hand-made time series whose tilt crosses the limit at a known time.
"""
from __future__ import annotations

import numpy as np
import pytest

from orchestrator.cases import select
from orchestrator.results import Recorder
from orchestrator.run import MAX_MODELLED_TILT, RunSettings, summarize

NAMES = ["disk.displacement", "bearing.min_clearance", "bearing.contact_force", "ramp.top_force",
         "ramp.bottom_force", "coupling.iterations", "base.displacement_spindle", "base.displacement_pivot",
         "slider.pitch", "slider.roll", "slider.flying_height_rate"]


def _summary(pitch: np.ndarray) -> dict:
    rec = Recorder(NAMES, ["1"] * len(NAMES))
    for k, p in enumerate(pitch):
        values = dict.fromkeys(NAMES, 0.0) | {"bearing.min_clearance": 1e-8, "slider.pitch": p,
                                              "slider.flying_height_rate": 0.1 * k,
                                              "disk.displacement": 1e-4 * k * k, "bearing.contact_force": 0.01 * k}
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

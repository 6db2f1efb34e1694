"""summary.json of a run: the slider-tilt validity warning (orchestrator/run.py, MAX_MODELLED_TILT).

Reference: a hand-made time series whose tilt crosses the limit at a known time.
"""
from __future__ import annotations

import numpy as np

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
                                              "slider.flying_height_rate": 0.1 * k}
        rec.add(k * 1e-6, np.array([values[n] for n in NAMES]))
    static = {"static.flying_height": 1e-8, "static.pitch": 1e-4, "static.roll": 0.0}
    return summarize(select("II")[0], rec, RunSettings(t_end=5e-6, dt=1e-6), static, "completed", None, 1.0)


def test_a_tilt_beyond_what_the_models_describe_is_flagged_with_its_time():
    s = _summary(np.array([1e-4, 0.01, 0.12, 0.3, 0.02, 0.0]))
    assert s["max_slider_tilt_rad"] == 0.3 and s["max_slider_speed_m_s"] == 0.5
    assert len(s["warnings"]) == 1 and "from t = 0.003 ms" in s["warnings"][0] and "300 mrad" in s["warnings"][0]
    assert s["modelled_until_s"] == 3e-6


def test_a_run_within_the_modelled_tilt_has_no_warning():
    s = _summary(np.full(6, 0.5 * MAX_MODELLED_TILT))
    assert s["warnings"] == [] and s["modelled_until_s"] is None

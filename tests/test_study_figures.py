"""The study's figures (orchestrator/figures.py): the coupling-passes figure is drawn from the master's
``coupling.iterations`` column and left out for time series without it (a run recorded by another master)."""
from __future__ import annotations

import numpy as np

from orchestrator.figures import all_figures, coupling_passes


def _series(iterations: bool) -> dict:
    t = np.linspace(0.0, 5e-3, 51)
    s = {"time": t, "disk.displacement": 1e-5 * np.sin(1e3 * t), "base.displacement_spindle": 0 * t,
         "base.displacement_pivot": 0 * t, "ramp.displacement": 0 * t, "disk.ramp_displacement": 0 * t,
         "bearing.min_clearance": 1e-8 + 0 * t, "bearing.air_force": 0.0245 + 0 * t,
         "bearing.force": 0.0245 + 0 * t, "bearing.contact_force": 0 * t}
    if iterations:
        s["coupling.iterations"] = np.where(t < 5e-4, 1.0, 2.0)
    return s


def test_coupling_passes_figure_only_where_the_master_recorded_its_passes(tmp_path):
    assert coupling_passes({"I": _series(True)}, tmp_path / "p.png").stat().st_size > 0
    with_passes = all_figures({"I": _series(True), "II": _series(True)}, tmp_path / "a")
    assert with_passes["coupling_passes"].exists()
    without = all_figures({"I": _series(True), "II": _series(False)}, tmp_path / "b")
    assert "coupling_passes" not in without and "fig13_contact_force" in without

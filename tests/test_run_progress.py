"""The progress of a run without a terminal: one log line per interval, none on a terminal's bar.

Reference: the numbers fed in (passes per step averaged since the last line, halved steps counted).
"""
from __future__ import annotations

import io

from orchestrator.progress import RunProgress


def test_without_a_terminal_a_line_reports_time_passes_and_halved_steps():
    stream = io.StringIO()
    with RunProgress("II", total=4, initial=0, every_s=0.0, stream=stream) as progress:
        progress.update(1, 1e-6, passes=3, substeps=1, min_clearance=8.1e-9)
        progress.update(2, 2e-6, passes=5, substeps=2, min_clearance=7.0e-9)
    lines = stream.getvalue().splitlines()
    assert len(lines) == 2
    assert lines[0].startswith("case II: t = 0.0010 ms (1/4 steps, 25 %), 3.0 passes/step and 0 halved")
    assert "5.0 passes/step and 1 halved steps" in lines[1] and "min clearance 7 nm" in lines[1]


def test_lines_come_once_per_interval_and_at_the_last_step():
    stream = io.StringIO()
    with RunProgress("I", total=3, initial=0, every_s=3600.0, stream=stream) as progress:
        for step in (1, 2, 3):
            progress.update(step, step * 1e-6, passes=2, substeps=1, min_clearance=1e-8)
    lines = stream.getvalue().splitlines()
    assert len(lines) == 1 and "(3/3 steps, 100 %), 2.0 passes/step" in lines[0]


def test_progress_off_prints_nothing():
    stream = io.StringIO()
    with RunProgress("I", total=2, initial=0, enabled=False, every_s=0.0, stream=stream) as progress:
        progress.update(1, 1e-6, passes=2, substeps=1, min_clearance=1e-8)
    assert stream.getvalue() == ""

"""Cases side by side in worker processes (orchestrator/workers.py, ``hddshock run --workers``).

References: the same cases run one after the other in this process (the time series must be
bit-identical: each worker runs the same deterministic master), and the stop contract of
orchestrator/interrupt.py (a stopped run keeps what it computed and says so in summary.json).
"""
from __future__ import annotations

import json
import multiprocessing
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import pytest

from orchestrator.cases import CASES
from orchestrator.cli import main
from orchestrator.run import RunSettings
from orchestrator.workers import TYPICAL_WALL_S, Job, default_workers, run_cases, start_order


def _run(built_fmus, out: Path, *args) -> int:
    return main(["run", "--structure", str(built_fmus["structure"]), "--bearing", str(built_fmus["linear"]),
                 "--out", str(out), *args])


def test_side_by_side_cases_give_the_time_series_of_one_after_the_other(built_fmus, tmp_path, capsys):
    # 60 us: case II's shock has not started, so the study's report must also cope with zero displacements
    assert _run(built_fmus, tmp_path / "seq", "--t-end", "6e-5", "--workers", "1") == 0
    assert _run(built_fmus, tmp_path / "par", "--t-end", "6e-5", "--workers", "2") == 0
    out = capsys.readouterr().out
    for case in ("I", "II", "III"):
        seq, par = tmp_path / "seq" / case, tmp_path / "par" / case
        assert (seq / "timeseries.csv").read_bytes() == (par / "timeseries.csv").read_bytes()
        a, b = (json.loads((d / "summary.json").read_text()) for d in (seq, par))
        for s in (a, b):
            s.pop("wall_time_s")
            s.pop("files")
        assert a == b and a["status"] == "completed"
        assert out.count(f"case {case} (") == 2   # each case reported once per run
    report = (tmp_path / "par" / "report.md").read_text()
    assert "](figures/coupling_passes.png)" in report and (tmp_path / "par" / "figures" / "coupling_passes.png").stat().st_size


def test_default_workers_one_per_core_at_most_one_per_case():
    assert default_workers(1) == 1
    assert 1 <= default_workers(3) <= 3
    with pytest.raises(ValueError, match="workers = 0"):
        run_cases([], Path("s.fmu"), Path("b.fmu"), None, Path("."), workers=0)


def test_runs_start_longest_first_and_equal_ones_in_the_given_order():
    """Longest-processing-time-first: the cases by their typical wall time, a half step counting twice
    (the convergence study's variants); ties keep the order given."""
    base = RunSettings()
    half, tight = replace(base, dt=base.dt / 2), replace(base, coupling=replace(base.coupling, tolerance=1e-7))
    jobs = [Job(CASES[name], s, Path(".")) for name in ("I", "II", "III") for s in (base, half, tight)]
    order = [(jobs[i].case.name, jobs[i].settings.dt, jobs[i].settings.coupling.tolerance) for i in start_order(jobs)]
    assert order == [("III", 5e-7, 1e-6), ("III", 1e-6, 1e-6), ("III", 1e-6, 1e-7), ("II", 5e-7, 1e-6),
                     ("I", 5e-7, 1e-6), ("II", 1e-6, 1e-6), ("II", 1e-6, 1e-7), ("I", 1e-6, 1e-6),
                     ("I", 1e-6, 1e-7)]
    assert jobs[0].expected_wall_s == TYPICAL_WALL_S["I"]


def test_bad_workers_gets_a_clear_error(capsys, tmp_path):
    assert main(["run", "--workers", "0", "--out", str(tmp_path)]) == 2
    assert "--workers 0: give a positive number" in capsys.readouterr().err


@pytest.mark.skipif(not hasattr(signal, "SIGTERM") or os.name != "posix", reason="POSIX signals")
def test_sigterm_to_the_parent_stops_the_running_cases_and_starts_no_other(built_fmus, tmp_path):
    """``kill PID`` of the command: the two running cases (III and II, the longest start first) stop after
    a step and keep their results (status "interrupted"); the third, not started, leaves nothing; exit
    status 130."""
    out = tmp_path / "stop"
    cmd = [sys.executable, "-m", "orchestrator.cli", "run", "--structure", str(built_fmus["structure"]),
           "--bearing", str(built_fmus["linear"]), "--t-end", "0.5", "--workers", "2", "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not ((out / "III").is_dir() and (out / "II").is_dir()) and time.monotonic() < deadline:
            time.sleep(0.2)
        time.sleep(3.0)   # both well inside their 500 000 steps
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    for case in ("III", "II"):
        summary = json.loads((out / case / "summary.json").read_text())
        assert summary["status"] == "interrupted" and 0 < summary["t_reached_s"] < 0.5
        rows = (out / case / "timeseries.csv").read_text().splitlines()
        assert len(rows) == summary["steps"] + 2   # header, t = 0 and every step taken
    assert not (out / "I").exists()
    assert "case I: not started" in err


def _report_signals(queue, run_initializer: bool) -> None:
    """In a spawned child: the blocked stop signals and the SIGINT handler, before or after _start_worker."""
    from orchestrator import workers

    if run_initializer:
        workers._start_worker(multiprocessing.get_context("spawn").RLock())
    blocked = signal.pthread_sigmask(signal.SIG_BLOCK, [])
    queue.put((sorted(int(s) for s in blocked if s in (signal.SIGINT, signal.SIGTERM)),
               signal.getsignal(signal.SIGINT) == signal.SIG_IGN))


@pytest.mark.skipif(not hasattr(signal, "pthread_sigmask"), reason="POSIX signal masks")
def test_a_worker_is_spawned_with_the_stop_signals_blocked_until_it_ignores_them():
    """The race of a Ctrl-C in a worker's first second: spawned while the parent blocks SIGINT and SIGTERM
    (as the pool's submit does), the child starts with them blocked, so a signal then waits; the
    initializer ignores them first and only then unblocks them (a pending one is discarded)."""
    from orchestrator.workers import _stop_signals_blocked

    context = multiprocessing.get_context("spawn")
    for run_initializer, expected in ((False, [int(signal.SIGINT), int(signal.SIGTERM)]), (True, [])):
        queue = context.Queue()
        with _stop_signals_blocked():
            child = context.Process(target=_report_signals, args=(queue, run_initializer))
            child.start()
        assert signal.pthread_sigmask(signal.SIG_BLOCK, []).isdisjoint({signal.SIGINT, signal.SIGTERM})
        blocked, ignored = queue.get(timeout=60)
        child.join(60)
        assert blocked == sorted(expected)
        # (before the initializer the handler is whatever the parent had: a background job ignores SIGINT)
        assert ignored or not run_initializer

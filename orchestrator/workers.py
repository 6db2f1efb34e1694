"""Several cases of ``hddshock run`` side by side, one worker process per case (and the variant runs of
``hddshock convergence``, as :class:`Job` s that differ in their settings too).

The cases share nothing but their FMU files and the output folder (each writes its own
``<out>/<case>/``), so on a machine with two cores case III of the study (about 4.5 minutes) runs
beside cases II and I (about 1 and 0.75 minutes, one after the other). Runs start longest first
(:func:`start_order`, by TYPICAL_WALL_S and the step), so the study takes about as long as its
longest case, not the longest plus the shortest. The pool is
:class:`concurrent.futures.ProcessPoolExecutor` with *spawned* workers (no state of the parent's
FMUs leaks into them); each worker runs :func:`orchestrator.run.run_case` exactly as the
sequential loop does, so a case gives the same bit-identical time series either way.

Stopping. A worker ignores Ctrl-C and SIGTERM while it waits for a case (a signal must not kill an
idle worker: the pool would take that for a crash and terminate the others mid-step; it is spawned
with both blocked, so one that comes before it ignores them waits and is dropped), and takes
them with the run's own handling (orchestrator/interrupt.py) while it runs one. Ctrl-C in a
terminal reaches every process of the group: the running cases finish their step, write their
results and report "interrupted"; the parent cancels the cases not started and waits for the
others. A SIGTERM sent to the parent alone (``kill PID``, a batch system) is passed on to the
workers. Either way nothing computed is lost, and the command exits as an interrupted run. A
second Ctrl-C (or SIGTERM) stops the running cases at once, inside their step, as it does for one
run.
"""
from __future__ import annotations

import multiprocessing
import os
import signal
import sys
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field, replace
from pathlib import Path

from tqdm import tqdm

from .cases import Case
from .errors import RunError
from .interrupt import StopRequest
from .run import RunSettings, run_case

#: s, about what 5 ms of each of the paper's cases take at the default settings and models on two cores
#: (the session-20 runs, docs/history/study_speed.md); only to start the longest runs first. Other case names: 60 s
TYPICAL_WALL_S = {"I": 42.0, "II": 66.0, "III": 271.0}
#: the Reynolds bearing's default grid.nx, grid.ny (fmus/airbearing/reynolds_slave.py), for the ordering's cost estimate
TYPICAL_GRID = (101, 81)
_STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
_MASKS = hasattr(signal, "pthread_sigmask")


def available_cores() -> int:
    """Cores this process may run on (the affinity mask where the system has one)."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except AttributeError:   # not on Linux
        return os.cpu_count() or 1


def default_workers(n_cases: int) -> int:
    """One worker per core, never more than there are cases."""
    return max(1, min(n_cases, available_cores()))


@dataclass(frozen=True)
class Job:
    """One run of ``run_case``: its case, settings and output folder (it writes ``out_dir/<case>/``), and
    bearing FMU parameters of its own (set over the options' ``bearing_parameters``)."""

    case: Case
    settings: RunSettings
    out_dir: Path
    bearing_parameters: dict = field(default_factory=dict)

    @property
    def name(self) -> str:
        return f"case {self.settings.progress_label or self.case.name}"

    @property
    def expected_wall_s(self) -> float:
        """The case's typical wall time (TYPICAL_WALL_S) scaled by the number of steps (a half step: twice)
        and by the bearing's grid nodes, s; for ordering only."""
        nx, ny = (self.bearing_parameters.get(f"grid.{n}", d) for n, d in zip(("nx", "ny"), TYPICAL_GRID))
        return (TYPICAL_WALL_S.get(self.case.name, 60.0) * RunSettings.dt / self.settings.dt
                * nx * ny / (TYPICAL_GRID[0] * TYPICAL_GRID[1]))


def start_order(jobs: list[Job]) -> list[int]:
    """The indices of ``jobs`` in the order to start them: the longest expected first, equal ones as given
    (longest-processing-time-first: with fewer workers than jobs the short ones fill in at the end
    instead of holding back a long one)."""
    return sorted(range(len(jobs)), key=lambda i: -jobs[i].expected_wall_s)


def run_cases(cases: list[Case], structure_fmu: Path, bearing_fmu: Path, settings: RunSettings, out_dir: Path,
              workers: int = 1, on_finish=None, **options) -> list[dict | Exception]:
    """Run ``cases`` (``run_case`` with ``options``), ``workers`` at a time; per case, in order, its
    summary or the RunError it failed with, each also handed to ``on_finish(case, outcome)`` as it
    comes. KeyboardInterrupt once every case started has stopped and written its results, if a run
    was interrupted."""
    on_finish = on_finish or (lambda case, outcome: None)
    return run_jobs([Job(case, settings, Path(out_dir)) for case in cases], structure_fmu, bearing_fmu, workers,
                    lambda job, outcome: on_finish(job.case, outcome), **options)


def run_jobs(jobs: list[Job], structure_fmu: Path, bearing_fmu: Path, workers: int = 1, on_finish=None,
             **options) -> list[dict | Exception]:
    """run_cases for runs that differ in more than their case (a convergence study's variants): per job,
    in order, its summary or its RunError, each handed to ``on_finish(job, outcome)`` as it comes."""
    on_finish = on_finish or (lambda job, outcome: None)
    if workers < 1:
        raise ValueError(f"workers = {workers!r}: give at least 1")
    if workers == 1 or len(jobs) <= 1:
        outcomes: list[dict | Exception] = []
        for job in jobs:
            try:
                outcomes.append(_run_job(job, structure_fmu, bearing_fmu, options))
            except RunError as exc:   # its results so far are written; go on with the other jobs
                outcomes.append(exc)
            on_finish(job, outcomes[-1])
        return outcomes
    return _side_by_side(jobs, structure_fmu, bearing_fmu, min(workers, len(jobs)), on_finish, options)


def _run_job(job: Job, structure_fmu, bearing_fmu, options) -> dict:
    if job.bearing_parameters:
        options = {**options, "bearing_parameters": {**options.get("bearing_parameters", {}), **job.bearing_parameters}}
    return run_case(job.case, structure_fmu, bearing_fmu, job.settings, job.out_dir, **options)


def _side_by_side(jobs, structure_fmu, bearing_fmu, workers, on_finish, options):
    """The pool's loop: a job is submitted only when a worker is free (a submitted job cannot be
    withdrawn once the pool has queued it), none after a stop request."""
    context = multiprocessing.get_context("spawn")
    lock = context.RLock()   # one terminal line per progress bar (tqdm's lock across processes)
    outcomes: list = [None] * len(jobs)
    waiting = start_order(jobs)
    running: dict = {}
    interrupted = False
    with _ParentStop() as stop, ProcessPoolExecutor(workers, mp_context=context, initializer=_start_worker,
                                                    initargs=(lock,)) as pool:
        while waiting or running:
            while waiting and len(running) < workers and not stop.requested:
                i = waiting.pop(0)
                job = replace(jobs[i], settings=replace(jobs[i].settings, progress_position=i))
                with _stop_signals_blocked():   # a worker spawned now starts with them blocked (_start_worker)
                    running[pool.submit(_run_one, job, structure_fmu, bearing_fmu, options)] = i
            if stop.requested:
                interrupted = True
                stop.forward()
                for i in waiting:
                    outcomes[i] = RunError(f"{jobs[i].name}: not started (the run was interrupted)")
                    print(outcomes[i], file=sys.stderr, flush=True)
                    on_finish(jobs[i], outcomes[i])
                waiting = []
            if not running:
                break
            done, _ = wait(running, timeout=0.5, return_when=FIRST_COMPLETED)
            for future in done:
                i = running.pop(future)
                try:
                    outcomes[i] = future.result()
                except KeyboardInterrupt:
                    interrupted = True
                    outcomes[i] = RunError(f"{jobs[i].name}: interrupted (results so far kept in "
                                           f"{jobs[i].out_dir / jobs[i].case.name})")
                except RunError as exc:
                    outcomes[i] = exc
                on_finish(jobs[i], outcomes[i])
    if interrupted:
        raise KeyboardInterrupt
    return outcomes


class _stop_signals_blocked:
    """Block SIGINT and SIGTERM in this thread while the pool may spawn a worker (in ``submit``): the
    child inherits the mask, so a Ctrl-C in its first second, before _start_worker ignores the
    signals, waits instead of killing it (which would break the pool). A signal the parent
    receives meanwhile is delivered when the block ends. No-op where there are no signal masks."""

    def __enter__(self):
        self._mask = signal.pthread_sigmask(signal.SIG_BLOCK, _STOP_SIGNALS) if _MASKS else None

    def __exit__(self, *exc):
        if self._mask is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, self._mask)


def _start_worker(lock) -> None:
    """Pool initializer: share tqdm's lock; ignore stop signals until a case runs (module docstring),
    then take them off the mask the worker was spawned with (_stop_signals_blocked): one that came
    meanwhile is discarded."""
    tqdm.set_lock(lock)
    for sig in _STOP_SIGNALS:
        signal.signal(sig, signal.SIG_IGN)
    if _MASKS:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, _STOP_SIGNALS)


def _run_one(job, structure_fmu, bearing_fmu, options) -> dict:
    """One job in a worker, with the default signal handlers the run's stop request takes over."""
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        return _run_job(job, structure_fmu, bearing_fmu, options)
    finally:
        for sig in _STOP_SIGNALS:
            signal.signal(sig, signal.SIG_IGN)


class _ParentStop(StopRequest):
    """The parent's Ctrl-C / SIGTERM while the workers run (installed like the run's own stop request):
    noted, never raised, and passed on (SIGTERM only: a terminal's Ctrl-C reaches the workers itself;
    passed on it would count as their second)."""

    def __init__(self):
        super().__init__("the cases")
        self._terms = self._forwarded = 0

    def _on_signal(self, signum, frame) -> None:
        if not self.requested:
            print("\nstopping: the running cases finish their step and keep their results; the cases not "
                  "started are cancelled", file=sys.stderr, flush=True)
        self.requested = True
        self._terms += signum == signal.SIGTERM

    def forward(self) -> None:
        """Pass the SIGTERMs received so far on to the worker processes."""
        while self._forwarded < self._terms:
            self._forwarded += 1
            for child in multiprocessing.active_children():
                try:
                    os.kill(child.pid, signal.SIGTERM)
                except ProcessLookupError:
                    pass

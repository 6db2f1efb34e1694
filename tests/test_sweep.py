"""Parametric sweeps on a small Dask LocalCluster (2 worker processes): completion, agreement with
direct runs, resume, failed points, a killed worker, Ctrl-C, and the spec's bad-input errors.

Points are short (t_end 2e-4 s, dt 1e-6 s, a 0.2 ms pulse from t = 0) so each takes well under a
second; the killed-worker test uses longer points so the kill lands mid-run.
"""
from __future__ import annotations

import _thread
import os
import signal
import threading
import time
from dataclasses import replace
from pathlib import Path

import pytest

from orchestrator.cases import CASES, Shock
from orchestrator.errors import UsageError
from orchestrator.run import RunSettings, run_case
from orchestrator.sweep import spec as specs
from orchestrator.sweep.cluster import connect
from orchestrator.sweep.execute import Study, grid_chain, prepare
from orchestrator.sweep.keys import code_version
from orchestrator.sweep.table import read_table

SHORT = {"case": "II", "structure_model": "lumped-aluminum", "t_end": 2e-4, "dt": 1e-6, "start_s": 0.0,
         "width_s": 2e-4}
#: the code version, taken once: the resume tests rerun the same code even if the sources are
#: edited while they run (other work in the same tree)
CODE = code_version()


@pytest.fixture
def same_code(monkeypatch):
    """The command line computes its keys with CODE."""
    from orchestrator.sweep import keys

    monkeypatch.setattr(keys, "code_version", lambda: CODE)


@pytest.fixture(scope="module")
def client():
    with connect(None, 2) as c:
        yield c


def _spec(grid: dict, **base) -> specs.SweepSpec:
    return specs.parse({"sweep": {**SHORT, **base, "grid": grid}}, "test")


def _run(client, spec, out: Path, **kwargs) -> Study:
    points = spec.points(CODE)
    study = Study(client, out, prepare(points, spec.outputs), spec.varied, table_name=spec.name,
                  retries=spec.retries, keep_timeseries=spec.keep_timeseries, progress=False, **kwargs)
    study.run([grid_chain(points)])
    return study


def test_sweep_completes_and_matches_direct_runs(client, tmp_path):
    """Every point lands in the table, and its summary equals a direct run_case of the same inputs
    in this process (reference: the foundation's single-run path, no Dask)."""
    spec = _spec({"amplitude_g": [100, 400], "sign": [1, -1]}, outputs=["max_disk_displacement_m"])
    study = _run(client, spec, tmp_path / "sweep")
    rows = read_table(study.table_path)
    assert len(rows) == 4 and {r["status"] for r in rows} == {"completed"}
    assert [(float(r["amplitude_g"]), int(r["sign"])) for r in rows] == [(100, 1), (100, -1), (400, 1), (400, -1)]
    fmus = prepare(spec.points(code_version()))
    for row in rows:
        shock = Shock(amplitude_g=float(row["amplitude_g"]) * int(row["sign"]), width=2e-4, start=0.0)
        direct = run_case(replace(CASES["II"], structure_model="lumped-aluminum", shock=shock), fmus.structure,
                          fmus.bearings["linear"],
                          RunSettings(2e-4, 1e-6, progress=False), tmp_path / "direct")
        assert float(row["shock.amplitude_g"]) == shock.amplitude_g
        for name in ("max_disk_displacement_m", "min_clearance_m", "max_clearance_m"):
            assert float(row[name]) == direct[name], name
        assert Path(row["files.timeseries"]).is_file()
    # a stronger shock moves the disk more, in either direction
    by = {(float(r["amplitude_g"]), int(r["sign"])): float(r["max_disk_displacement_m"]) for r in rows}
    assert by[(400, 1)] > by[(100, 1)] and by[(400, -1)] > by[(100, -1)]


def test_resumed_sweep_skips_finished_points(client, tmp_path):
    """A rerun with one more value runs only the new point; the table holds all three."""
    out = tmp_path / "resume"
    first = _run(client, _spec({"amplitude_g": [100, 200]}), out)
    assert (first.counts.submitted, first.counts.from_journal) == (2, 0)
    second = _run(client, _spec({"amplitude_g": [100, 200, 300]}), out)
    assert (second.counts.submitted, second.counts.from_journal, second.counts.completed) == (1, 2, 1)
    rows = read_table(second.table_path)
    assert [float(r["amplitude_g"]) for r in rows] == [100, 200, 300]
    assert len((out / "points.jsonl").read_text().splitlines()) == 3


def test_failed_point_is_recorded_and_the_sweep_goes_on(client, tmp_path):
    """One coupling iteration per step cannot meet the tolerance once the shock acts: that point is
    recorded as failed with the coupling's message, the others complete; a rerun does not redo it."""
    spec = _spec({"max_iterations": [1, 50]})
    study = _run(client, spec, tmp_path / "failed")
    rows = {int(r["max_iterations"]): r for r in read_table(study.table_path)}
    assert rows[1]["status"] == "failed" and "did not converge" in rows[1]["error"]
    assert float(rows[1]["t_reached_s"]) < 2e-4
    assert rows[50]["status"] == "completed"
    again = _run(client, spec, tmp_path / "failed")
    assert again.counts.submitted == 0
    retried = _run(client, spec, tmp_path / "failed", retry_failed=True)
    assert retried.counts.submitted == 1


def test_killed_worker_does_not_lose_the_sweep(client, tmp_path):
    """SIGKILL the process of a worker while it runs a point: Dask reschedules the point on the
    restarted worker and every point completes."""
    spec = _spec({"amplitude_g": [100, 200, 300, 400]}, t_end=1.5e-3)
    killed = []

    def kill_a_busy_worker():
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not killed:
            busy = [w for w, keys in client.processing().items() if keys]
            if busy:
                time.sleep(0.3)  # into the run, past the FMU loading
                pid = client.run(os.getpid, workers=[busy[0]])[busy[0]]
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
            time.sleep(0.05)

    thread = threading.Thread(target=kill_a_busy_worker, daemon=True)
    thread.start()
    study = _run(client, spec, tmp_path / "killed")
    thread.join()
    assert killed
    rows = read_table(study.table_path)
    assert len(rows) == 4 and {r["status"] for r in rows} == {"completed"}
    client.wait_for_workers(2, timeout=60)


def test_ctrl_c_keeps_finished_points(client, tmp_path):
    """Ctrl-C (KeyboardInterrupt in the client) after the first points finished: the journal and
    the table keep them, and the rerun runs only the rest."""
    spec = _spec({"amplitude_g": [100, 150, 200, 250, 300, 350]})
    out = tmp_path / "interrupted"
    journal = out / "points.jsonl"

    def interrupt_after_two():
        deadline = time.monotonic() + 900      # only a guard against hanging: a loaded CI machine may be slow
        while time.monotonic() < deadline:
            if journal.is_file() and len(journal.read_text().splitlines()) >= 2:
                _thread.interrupt_main()
                return
            time.sleep(0.02)

    # _thread.interrupt_main does nothing while SIGINT is not handled by Python, and a library loaded by an earlier
    # test of the session may have set it to SIG_IGN or SIG_DFL: install Python's handler for this test
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        threading.Thread(target=interrupt_after_two, daemon=True).start()
        with pytest.raises(KeyboardInterrupt):
            _run(client, spec, out)
    finally:
        signal.signal(signal.SIGINT, previous)
    kept = len(journal.read_text().splitlines())
    assert 2 <= kept < 6
    assert len(read_table(out / "test.csv")) == kept
    resumed = _run(client, spec, out)
    assert resumed.counts.from_journal == kept and resumed.counts.submitted == 6 - kept


def test_lumped_base_stiffness_through_a_per_point_model(client, tmp_path):
    """base_stiffness_factor = 1 rebuilds the embedded lumped model as a .npz: same result as the
    embedded model (reference: the FMU's built-in lumped-aluminum); a stiffer base moves less."""
    study = _run(client, _spec({"base_stiffness_factor": [1.0, 4.0]}, amplitude_g=400.0, t_end=6e-4),
                 tmp_path / "stiffness")
    builtin = _run(client, _spec({"amplitude_g": [400.0]}, t_end=6e-4), tmp_path / "builtin")
    rows = {float(r["base_stiffness_factor"]): r for r in read_table(study.table_path)}
    reference = read_table(builtin.table_path)[0]
    assert float(rows[1.0]["max_disk_displacement_m"]) == pytest.approx(float(reference["max_disk_displacement_m"]),
                                                                        rel=1e-12)
    assert (float(rows[4.0]["base_displacement_spindle_max_m"])
            < float(rows[1.0]["base_displacement_spindle_max_m"]))


# -- bad input: clear errors before any work ---------------------------------------------------

def _parse(sweep: dict):
    return specs.parse({"sweep": sweep}, "bad")


def test_issue_example_spec_parses_as_written(tmp_path):
    path = tmp_path / "example.toml"
    path.write_text('[sweep]\ncase = "II"\nbearing = "linear"\nt_end = 0.004\n'
                    '[sweep.grid]\namplitude_g = [100, 200]\nwidth_s = [0.002]\n')
    spec = specs.load(path)
    points = spec.points(code_version())
    assert [p.inputs.case.shock.amplitude_g for p in points] == [100.0, 200.0]
    assert {p.inputs.settings.t_end for p in points} == {0.004}
    assert len({p.key for p in points}) == 2


@pytest.mark.parametrize("sweep, message", [
    ({"case": "II", "grid": {"amplitude": [1, 2]}}, "unknown parameter 'amplitude'"),
    ({"case": "II"}, "the grid is empty"),
    ({"case": "II", "grid": {}}, "the grid is empty"),
    ({"case": "II", "grid": {"amplitude_g": []}}, "is empty"),
    ({"case": "II", "grid": {"amplitude_g": {"start": 1, "num": 3}}}, "no stop"),
    ({"case": "II", "grid": {"amplitude_g": {"start": 1, "stop": 3, "num": 3, "step": 1}}}, "exactly one of num"),
    ({"case": "II", "grid": {"amplitude_g": {"start": 1, "stop": 3, "step": -1}}}, "does not lead"),
    ({"case": "II", "grid": {"amplitude_g": {"start": 1, "stop": 3, "count": 3}}}, "unknown range key"),
    ({"case": "II", "grid": {"amplitude_g": 100}}, "must be a list of values or a range"),
    ({"case": "II", "grid": {"amplitude_g": [100, "x"]}}, "must be a number"),
    ({"case": "II", "grid": {"base_thickness_m": [1e-3]}}, "not available until the finite element drive"),
    ({"case": "IV", "grid": {"amplitude_g": [1]}}, "is not one of I, II, III"),
    ({"case": "II", "amplitude_g": 1, "grid": {"amplitude_g": [1]}}, "already set"),
    ({"case": "II", "grid": {"width_s": [0.0]}}, "must be positive"),
])
def test_bad_specs_are_rejected(sweep, message):
    with pytest.raises(UsageError, match=message):
        _parse(sweep).points("code")


def test_bad_points_are_rejected_before_work():
    with pytest.raises(UsageError, match="has no effect on lumped-rigid"):
        _parse({"case": "I", "structure_model": "lumped-rigid", "grid": {"base_stiffness_factor": [2.0]}}).points("code")
    with pytest.raises(UsageError, match="'fe-rigid' is a fixed model"):
        _parse({"case": "I", "grid": {"base_stiffness_factor": [2.0]}}).points("code")
    with pytest.raises(UsageError, match="longer than"):
        _parse({"case": "II", "t_end": 1e-6, "grid": {"dt_s": [2e-6]}}).points("code")
    with pytest.raises(UsageError, match=r"bearing.K_99 .*: the bearing LinearBearing.fmu has no variable 'K_99'"):
        prepare(_parse({**SHORT, "grid": {"bearing.K_99": [1.0]}}).points(code_version()))
    with pytest.raises(UsageError, match=r"rpm .*bearing = \"reynolds\".*: the bearing LinearBearing.fmu "
                                         r"has no variable 'operating.rpm'"):
        prepare(_parse({**SHORT, "grid": {"rpm": [5400.0, 7200.0]}}).points(code_version()))
    with pytest.raises(UsageError, match="outputs: nonsense are not summary fields"):
        spec = _parse({**SHORT, "outputs": ["nonsense"], "grid": {"amplitude_g": [1.0]}})
        prepare(spec.points(code_version()), spec.outputs)


def test_scheduler_that_does_not_answer(monkeypatch, tmp_path, capsys):
    """The command line reports a scheduler that does not answer in one line, exit status 2."""
    from orchestrator.cli import main
    from orchestrator.sweep import cluster

    monkeypatch.setattr(cluster, "CONNECT_TIMEOUT", 2.0)
    path = tmp_path / "s.toml"
    path.write_text('[sweep]\ncase = "II"\n[sweep.grid]\namplitude_g = [100]\n')
    assert main(["sweep", str(path), "--scheduler", "tcp://127.0.0.1:9", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "no Dask scheduler answered" in err and "Traceback" not in err
    assert main(["sweep", str(path), "--scheduler", "not an address"]) == 2
    assert not (tmp_path / "o").exists()


def test_every_parameter_is_documented():
    """docs/sweeps.md names every parameter of the registry."""
    from orchestrator.sweep.registry import PARAMETERS

    text = (Path(__file__).parents[1] / "docs" / "sweeps.md").read_text()
    assert [p.name for p in PARAMETERS if f"`{p.name}`" not in text] == []


def test_unknown_structure_model_and_a_busy_folder(tmp_path):
    with pytest.raises(UsageError, match="structure_model 'lumped-steel' is not a model"):
        prepare(_parse({**{k: v for k, v in SHORT.items() if k != "structure_model"},
                        "grid": {"structure_model": ["lumped-aluminum", "lumped-steel"]}})
                .points(code_version()))
    from orchestrator.sweep.execute import _lock

    held = _lock(tmp_path)
    with pytest.raises(UsageError, match="another study is writing to this folder"):
        _lock(tmp_path)
    held.close()
    _lock(tmp_path).close()


def test_sweep_command_line(tmp_path, capsys, same_code):
    """`hddshock sweep` end to end on its own 2-worker LocalCluster: the table, the outputs printed,
    the dashboard address, the spec copied; a second run takes every point from the journal."""
    from orchestrator.cli import main

    path = tmp_path / "study.toml"
    path.write_text('[sweep]\ncase = "III"\nbearing = "linear"\nt_end = 2e-4\nstart_s = 0.0\nwidth_s = 2e-4\n'
                    'outputs = ["max_disk_displacement_m", "coupling.mean_iterations"]\n'
                    '[sweep.grid]\namplitude_g = { start = 100, stop = 300, num = 3 }\n')
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--workers", "2", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert "Dask dashboard: " in captured.err
    assert "3 completed, 0 failed, 0 crashed" in captured.out
    lines = captured.out.splitlines()
    header = next(i for i, line in enumerate(lines) if line.startswith("amplitude_g"))
    assert "coupling.mean_iterations" in lines[header] and len(lines) >= header + 4
    assert len(read_table(out / "study.csv")) == 3 and (out / "spec.toml").read_text() == path.read_text()
    assert main(["sweep", str(path), "--workers", "2", "--out", str(out)]) == 0
    again = capsys.readouterr().out
    assert "all 3 points are in" in again and "coupling.mean_iterations" in again


@pytest.mark.parametrize("spec, values", [
    ({"start": 100, "stop": 400, "num": 4}, [100.0, 200.0, 300.0, 400.0]),
    ({"start": 10, "stop": 1000, "num": 3, "spacing": "log"}, [10.0, 100.0, 1000.0]),
    ({"start": 0.5e-3, "stop": 2e-3, "step": 0.5e-3}, [0.5e-3, 1e-3, 1.5e-3, 2e-3]),
    ({"start": 3, "stop": 1, "step": -1}, [3.0, 2.0, 1.0]),
    ([0.1, 0.2], [0.1, 0.2]),
])
def test_ranges_expand_to_their_values(spec, values):
    assert specs.expand(spec, "x", "test") == values


def test_zip_and_grid_combine():
    """zip lists vary together; each combination meets every grid value (grid slowest)."""
    spec = _parse({"case": "II", "grid": {"sign": [1, -1]},
                   "zip": {"amplitude_g": [100, 200], "width_s": [1e-3, 2e-3]}})
    assert [(v["sign"], v["amplitude_g"], v["width_s"]) for v in spec.values()] == [
        (1, 100.0, 1e-3), (1, 200.0, 2e-3), (-1, 100.0, 1e-3), (-1, 200.0, 2e-3)]
    with pytest.raises(UsageError, match="must have one length"):
        _parse({"case": "II", "zip": {"amplitude_g": [100, 200], "width_s": [1e-3]}})


def test_dry_run_lists_the_points(tmp_path, capsys):
    from orchestrator.cli import main

    path = tmp_path / "s.toml"
    path.write_text('[sweep]\ncase = "II"\n[sweep.grid]\namplitude_g = [100, 200]\nsign = [1, -1]\n')
    assert main(["sweep", str(path), "--dry-run", "--out", str(tmp_path / "o")]) == 0
    assert "4 points: 0 in" in capsys.readouterr().out


def test_sweep_on_an_existing_scheduler(client, tmp_path, capsys):
    """`--scheduler ADDRESS` runs on a cluster the command did not start (here the fixture's): the
    workers get the FMU files through the worker plugin, and the client checks their code version."""
    from orchestrator.cli import main

    path = tmp_path / "s.toml"
    path.write_text('[sweep]\ncase = "II"\nt_end = 1e-4\n[sweep.grid]\namplitude_g = [100, 200]\n')
    address = client.scheduler.address
    assert main(["sweep", str(path), "--scheduler", address, "--workers", "2", "--out", str(tmp_path / "o")]) == 0
    assert "2 completed" in capsys.readouterr().out
    assert {r["status"] for r in read_table(tmp_path / "o" / "s.csv")} == {"completed"}


def test_a_point_that_raises_is_retried_then_recorded_as_crashed(client, tmp_path, monkeypatch):
    """A point whose run raises (not a diagnosed failure) is retried by Dask, then recorded as
    crashed with the exception; the other points complete, and a rerun runs the crashed one again."""
    from orchestrator.sweep import execute
    from orchestrator.sweep.worker import run_point

    def raises_at_200(task):  # a local function: sent to the workers by value
        if task.inputs.case.shock.amplitude_g == 200.0:
            raise RuntimeError("boom")
        return run_point(task)

    monkeypatch.setattr(execute, "run_point", raises_at_200)
    spec = _spec({"amplitude_g": [100, 200]}, retries=1)
    out = tmp_path / "crashed"
    study = _run(client, spec, out)
    rows = {float(r["amplitude_g"]): r for r in read_table(study.table_path)}
    assert rows[100.0]["status"] == "completed"
    assert rows[200.0]["status"] == "crashed" and rows[200.0]["error"] == "RuntimeError: boom (after 1 retries)"
    monkeypatch.undo()
    again = _run(client, spec, out)
    assert (again.counts.submitted, again.counts.completed) == (1, 1)

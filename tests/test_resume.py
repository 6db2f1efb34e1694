"""Checkpoints and `hddshock run --resume`: an interrupted run continues to identical results.

Reference: the same run made without interruption. Compared bit for bit: the full-precision
time series of the final checkpoint, both FMUs' serialized final states (their complete
internal state, numpy arrays included), and timeseries.csv byte for byte.
"""
from __future__ import annotations

import json
import pickle
import signal

import numpy as np
import pytest

from orchestrator import coupling
from orchestrator.cases import Case, Shock
from orchestrator.checkpoint import Checkpoint, resume_run
from orchestrator.cli import main
from orchestrator.coupling import CouplingSettings
from orchestrator.errors import UsageError
from orchestrator.run import RunSettings, run_case

CASE = Case("III", "aluminum base with ramp", "lumped-aluminum", ramp=True,
            shock=Shock(amplitude_g=400.0, width=2e-4, start=0.0))
EVERY = 40


def settings(accel: str) -> RunSettings:
    return RunSettings(t_end=3e-4, dt=1e-6, coupling=CouplingSettings(acceleration=accel, tolerance=1e-9), progress=False)


def interrupt_after(monkeypatch, calls: int) -> None:
    """Ctrl-C during the given step (a simulated KeyboardInterrupt inside the coupling)."""
    original = coupling.CoupledSystem.step
    count = {"n": 0}

    def step(self, t, h):
        count["n"] += 1
        if count["n"] == calls:
            raise KeyboardInterrupt
        return original(self, t, h)

    monkeypatch.setattr(coupling.CoupledSystem, "step", step)


def same(x, y) -> bool:
    """Bit-for-bit equality of nested FMU state (dicts, sequences, numpy arrays, objects)."""
    if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
        return isinstance(x, np.ndarray) and isinstance(y, np.ndarray) and x.dtype == y.dtype and np.array_equal(x, y)
    if isinstance(x, dict):
        return isinstance(y, dict) and x.keys() == y.keys() and all(same(x[k], y[k]) for k in x)
    if isinstance(x, (list, tuple)):
        return type(x) is type(y) and len(x) == len(y) and all(same(p, q) for p, q in zip(x, y))
    if hasattr(x, "__dict__") or hasattr(x, "__slots__"):
        return type(x) is type(y) and same(_fields(x), _fields(y))
    return type(x) is type(y) and (x == y or (x != x and y != y))


def _fields(obj) -> dict:
    if hasattr(obj, "__dict__"):
        return vars(obj)
    return {name: getattr(obj, name) for name in obj.__slots__}


def final_state(folder):
    with open(folder / "checkpoint" / "state.pkl", "rb") as f:
        return pickle.load(f)


@pytest.mark.parametrize("accel", ["iqn-ils", "aitken"])
def test_an_interrupted_run_resumes_to_bit_identical_results(built_fmus, tmp_path, monkeypatch, accel):
    run_case(CASE, built_fmus["structure"], built_fmus["linear"], settings(accel), tmp_path / "whole",
             checkpoint_every=EVERY)
    with monkeypatch.context() as patch:
        interrupt_after(patch, 137)  # between the checkpoints at steps 120 and 160
        with pytest.raises(KeyboardInterrupt):
            run_case(CASE, built_fmus["structure"], built_fmus["linear"], settings(accel), tmp_path / "cut",
                     checkpoint_every=EVERY)
    cut = tmp_path / "cut" / "III"
    summary = json.loads((cut / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["steps"] == 136
    assert Checkpoint(cut).meta["step"] == 120
    resumed = resume_run(cut, progress=False)
    assert resumed["status"] == "completed" and resumed["steps"] == 300
    whole = tmp_path / "whole" / "III"
    a, b = final_state(whole), final_state(cut)
    assert a["step"] == b["step"] == 300
    assert np.array_equal(a["recorder"]["data"], b["recorder"]["data"])
    for role in ("structure", "bearing"):  # pickles are not canonical bytes: compare what they hold
        assert same(pickle.loads(a[role]), pickle.loads(b[role])), role
    assert (whole / "timeseries.csv").read_bytes() == (cut / "timeseries.csv").read_bytes()
    assert np.max(np.abs(a["recorder"]["data"][:, a["recorder"]["names"].index("disk.displacement")])) > 1e-6


def signals_in_passes(monkeypatch, signals: dict[int, int]) -> None:
    """A real signal (``signals[pass]``) in the middle of coupling passes (after the structure's doStep)."""
    original = coupling.CoupledSystem._pass
    count = {"n": 0}

    def _pass(self, t, h, x, *args):
        count["n"] += 1
        if count["n"] in signals:
            signal.raise_signal(signals[count["n"]])
        return original(self, t, h, x, *args)

    monkeypatch.setattr(coupling.CoupledSystem, "_pass", _pass)
    # the default handlers of an interactive run (an earlier test may have left others), so the run
    # installs its own: a SIGTERM it did not catch would end the test session
    defaults = {signal.SIGINT: signal.default_int_handler, signal.SIGTERM: signal.SIG_DFL}
    monkeypatch.setattr(signal, "getsignal", lambda sig: defaults[sig])


@pytest.mark.parametrize("signals", [{200: signal.SIGINT}, {200: signal.SIGTERM}, {200: signal.SIGINT, 201: signal.SIGINT}],
                         ids=["ctrl-c", "sigterm", "ctrl-c-twice"])
def test_a_signal_inside_a_step_stops_after_it_with_the_results_so_far(built_fmus, tmp_path, monkeypatch, signals):
    """Reference: the same run without interruption. A first Ctrl-C (or SIGTERM) in the middle of a
    coupling pass lets that step converge as usual (its row is bit-identical to the uninterrupted
    run's, so it was neither discarded nor halved) and stops the run after it with a checkpoint
    there, which resumes to the uninterrupted result; a second Ctrl-C stops at once, keeping the
    steps before."""
    run_case(CASE, built_fmus["structure"], built_fmus["linear"], settings("iqn-ils"), tmp_path / "whole")
    whole = json.loads((tmp_path / "whole" / "III" / "summary.json").read_text())
    previous = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        with monkeypatch.context() as patch:
            signals_in_passes(patch, signals)
            with pytest.raises(KeyboardInterrupt):
                run_case(CASE, built_fmus["structure"], built_fmus["linear"], settings("iqn-ils"), tmp_path / "cut",
                         checkpoint_every=1000)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    cut = tmp_path / "cut" / "III"
    summary = json.loads((cut / "summary.json").read_text())
    assert summary["status"] == "interrupted" and 0 < summary["steps"] < whole["steps"]
    rows = summary["steps"] + 1
    a = np.loadtxt(tmp_path / "whole" / "III" / "timeseries.csv", delimiter=",", skiprows=1)[:rows]
    b = np.loadtxt(cut / "timeseries.csv", delimiter=",", skiprows=1)
    assert np.array_equal(a, b)
    if len(signals) == 1:
        assert Checkpoint(cut).meta["step"] == summary["steps"]
        assert resume_run(cut, progress=False)["steps"] == whole["steps"]
        assert ((tmp_path / "whole" / "III" / "timeseries.csv").read_bytes() == (cut / "timeseries.csv").read_bytes())


def test_checkpoint_and_resume_from_the_command_line(built_fmus, tmp_path, monkeypatch, capsys):
    args = ["run", "--case", "II", "--t-end", "1e-4", "--dt", "1e-6", "--structure", str(built_fmus["structure"]),
            "--bearing", str(built_fmus["linear"]), "--checkpoint-every", "25"]
    assert main([*args, "--out", str(tmp_path / "whole")]) == 0
    with monkeypatch.context() as patch:
        interrupt_after(patch, 60)
        assert main([*args, "--out", str(tmp_path / "cut")]) == 130
    assert Checkpoint(tmp_path / "cut" / "II").meta["step"] == 50
    assert main(["run", "--resume", str(tmp_path / "cut" / "II")]) == 0
    assert ((tmp_path / "whole" / "II" / "timeseries.csv").read_bytes()
            == (tmp_path / "cut" / "II" / "timeseries.csv").read_bytes())
    assert main(["run", "--checkpoint-every", "0"]) == 2
    assert main(["run", "--resume", str(tmp_path)]) == 2
    assert "no checkpoint there" in capsys.readouterr().err


def test_a_checkpoint_whose_fmu_changed_is_refused(built_fmus, tmp_path):
    run_case(CASE, built_fmus["structure"], built_fmus["linear"], settings("iqn-ils"), tmp_path, checkpoint_every=100)
    fmu = tmp_path / "III" / "checkpoint" / "fmus" / "bearing.fmu"
    fmu.write_bytes(fmu.read_bytes() + b"\0")
    with pytest.raises(UsageError, match="bearing FMU .* is missing or changed"):
        Checkpoint(tmp_path / "III")


def test_a_checkpoint_naming_a_coupling_setting_this_version_lacks_is_still_read(built_fmus, tmp_path):
    """run.json of a version with another set of coupling settings (here one that no longer exists):
    the known settings are taken from it and the others take their defaults."""
    run_case(CASE, built_fmus["structure"], built_fmus["linear"], settings("iqn-ils"), tmp_path, checkpoint_every=100)
    meta_path = tmp_path / "III" / "checkpoint" / "run.json"
    meta = json.loads(meta_path.read_text())
    meta["settings"]["coupling"]["chord_passes"] = 10     # a setting of an earlier version
    meta_path.write_text(json.dumps(meta))
    restored = Checkpoint(tmp_path / "III").run_settings(progress=False)
    assert restored.coupling == settings("iqn-ils").coupling


def test_a_checkpoint_recording_other_columns_is_refused_naming_them(built_fmus, tmp_path):
    """A checkpoint from a version that did not record coupling.contact_impulse yet: resuming it would
    mix columns, so it is refused with the columns named."""
    run_case(CASE, built_fmus["structure"], built_fmus["linear"], settings("iqn-ils"), tmp_path, checkpoint_every=100)
    path = tmp_path / "III" / "checkpoint" / "state.pkl"
    state = pickle.loads(path.read_bytes())
    k = state["recorder"]["names"].index("coupling.contact_impulse")
    for key in ("names", "units"):
        del state["recorder"][key][k]
    state["recorder"]["data"] = np.delete(state["recorder"]["data"], k, axis=1)
    path.write_bytes(pickle.dumps(state))
    with pytest.raises(UsageError, match="records other variables than the checkpoint "
                                         r"\(coupling.contact_impulse differ"):
        resume_run(tmp_path / "III", progress=False)

"""The master algorithm against a monolithic solution of the same linear coupled system.

Structure (lumped drive, aluminum base) + LinearBearing, assembled directly:

    M x'' + (C + B_b C_ab Cq_a) x' + (K + B_b K_ab Cq_a) x = B_base a_base(t)

integrated by the same Newmark scheme and step. Strong coupling must reproduce it to the coupling
tolerance; loose coupling (one lagged pass per step) must differ at first order in dt.
"""
from __future__ import annotations

import json
import pickle
from pathlib import Path

import numpy as np
import pytest

from fmus.airbearing.linear import DEFAULT_DAMPING, DEFAULT_STIFFNESS
from fmus.structure.lumped import lumped_drive
from fmus.structure.newmark import NewmarkIntegrator, NewmarkState
from fmus.structure.slave import StructureSlave
from fmus.structure.shock import ShockPulse
from orchestrator.cases import Case, Shock
from orchestrator.coupling import CouplingError, CouplingSettings
from orchestrator.errors import RunError
from orchestrator.results import read_csv
from orchestrator.run import RunSettings, run_case

SHORT = Shock(amplitude_g=100.0, width=2e-4, start=0.0)
CASE = Case("II", "aluminum base, no ramp", "lumped-aluminum", ramp=False, shock=SHORT)


def monolithic(t_end: float, dt: float, shock: Shock) -> dict[str, np.ndarray]:
    """Structure + linear bearing as one linear system, the Structure FMU's integrator (generalized-alpha at its
    default integrator.rho_infinity): the bearing load enters the alpha_f-weighted equilibrium like any load."""
    m = lumped_drive("aluminum")
    Ba, Ca = m.B[:, :3], m.Cq[:3]
    K = m.K + Ba @ DEFAULT_STIFFNESS @ Ca
    C = m.C + Ba @ DEFAULT_DAMPING @ Ca
    pulse = ShockPulse(shock.pulse, shock.amplitude_g, shock.width, shock.start)
    rho_inf = next(v.start for v in StructureSlave.VARIABLES if v.name == "integrator.rho_infinity")
    integ = NewmarkIntegrator(m.M, C, K, rho_inf=rho_inf)
    state = NewmarkState(np.zeros(m.n), np.zeros(m.n), np.zeros(m.n), np.zeros(m.n))
    n = int(round(t_end / dt))
    out = {"slider.flying_height": [11.2e-9], "disk.displacement": [0.0], "bearing.force": [24.5e-3]}
    for k in range(n):
        state = integ.step(state, m.B[:, 5] * pulse.acceleration((k + 1) * dt), dt)
        gap = m.Cq[0] @ state.x
        out["slider.flying_height"].append(11.2e-9 + gap)
        out["disk.displacement"].append(m.Cq[m.output_index("disk.displacement")] @ state.x)
        load = -DEFAULT_STIFFNESS @ (Ca @ state.x) - DEFAULT_DAMPING @ (Ca @ state.v)
        out["bearing.force"].append(24.5e-3 + load[0])
    return {k: np.array(v) for k, v in out.items()}


def cosim(built_fmus, tmp_path: Path, dt: float, t_end: float, **coupling) -> dict[str, np.ndarray]:
    settings = RunSettings(t_end=t_end, dt=dt, coupling=CouplingSettings(**coupling), progress=False)
    run_case(CASE, built_fmus["structure"], built_fmus["linear"], settings, tmp_path)
    return read_csv(tmp_path / CASE.name / "timeseries.csv")


def rel_error(a: np.ndarray, b: np.ndarray, reference: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(reference - reference[0])))


@pytest.mark.parametrize("accel", ["iqn-ils", "aitken"])
def test_strong_coupling_reproduces_the_monolithic_solution(built_fmus, tmp_path, accel):
    dt, t_end = 1e-6, 6e-4
    ref = monolithic(t_end, dt, SHORT)
    got = cosim(built_fmus, tmp_path, dt, t_end, mode="strong", acceleration=accel, tolerance=1e-11)
    for name in ("slider.flying_height", "disk.displacement", "bearing.force"):
        assert rel_error(got[name], ref[name], ref[name]) < 2e-8, name   # timeseries.csv keeps 10 digits


def test_the_update_test_stops_a_pass_earlier_at_the_same_accuracy(built_fmus, tmp_path):
    """IQN-ILS stops when the residual and its own next update (its estimate of the error left) are below the
    tolerance, instead of making the pass that only shows the attitude no longer changes. Against the
    monolithic solution at tolerance 1e-8: the error stays within twice that of the attitude-change test
    (measured: 2.3e-7 against 1.6e-7 of the response) and at the tolerance's order, with a fifth fewer
    passes or better (measured: 1167 against 1734)."""
    dt, t_end = 1e-6, 6e-4
    ref = monolithic(t_end, dt, SHORT)
    errors, passes = {}, {}
    for update_test in (False, True):
        settings = RunSettings(t_end=t_end, dt=dt, progress=False,
                               coupling=CouplingSettings(tolerance=1e-8, update_test=update_test))
        summary = run_case(CASE, built_fmus["structure"], built_fmus["linear"], settings, tmp_path / str(update_test))
        got = read_csv(tmp_path / str(update_test) / CASE.name / "timeseries.csv")
        errors[update_test] = max(rel_error(got[n], ref[n], ref[n]) for n in ("slider.flying_height", "bearing.force"))
        passes[update_test] = summary["coupling"]["passes"]
    assert errors[True] < 2.0 * errors[False] and errors[True] < 1e-6
    assert passes[True] < 0.8 * passes[False]


def test_loose_coupling_error_shrinks_at_first_order(built_fmus, tmp_path):
    """Loose (explicit, lagged) coupling against the monolithic solution at dt, dt/2, dt/4."""
    t_end = 1e-4
    errors = []
    for dt in (1e-7, 5e-8, 2.5e-8):
        ref = monolithic(t_end, dt, SHORT)
        got = cosim(built_fmus, tmp_path / f"{dt:g}", dt, t_end, mode="loose")
        errors.append(rel_error(got["bearing.force"], ref["bearing.force"], ref["bearing.force"]))
    assert errors[0] > 1e-4  # it does differ
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((orders > 0.8) & (orders < 1.3)), (errors, orders)


def test_iterations_are_recorded_and_states_freed(built_fmus, tmp_path):
    got = cosim(built_fmus, tmp_path, 1e-6, 2e-4, mode="strong", acceleration="iqn-ils", tolerance=1e-8)
    summary = json.loads((tmp_path / "II" / "summary.json").read_text())
    assert summary["coupling"]["converged"] and summary["coupling"]["max_iterations"] >= 2
    assert summary["coupling"]["mean_iterations"] == pytest.approx(np.mean(got["coupling.iterations"][1:]))


def test_a_run_steps_on_one_blas_thread_and_gives_the_callers_back(built_fmus, tmp_path, monkeypatch):
    """Two runs side by side, each with a pool of two spinning BLAS threads, took 3.7x as long as with one
    (orchestrator/run.py): a run limits every loaded BLAS to one thread while it steps, whatever the caller
    set, and restores the caller's setting after it."""
    from threadpoolctl import threadpool_info, threadpool_limits

    from orchestrator import coupling

    seen = []
    step = coupling.CoupledSystem.step
    monkeypatch.setattr(coupling.CoupledSystem, "step", lambda self, t, h: (
        seen.append({lib["filepath"]: lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"}),
        step(self, t, h))[1])
    with threadpool_limits(limits=2, user_api="blas"):
        cosim(built_fmus, tmp_path, 1e-6, 2e-5, mode="strong", tolerance=1e-8)
        after = {lib["filepath"]: lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"}
    assert len(seen) == 20 and seen[0], "every step records the BLAS libraries it runs with"
    assert all(n == 1 for during in seen for n in during.values())
    assert set(after.values()) == {2}, "the caller's two threads are back after the run"


def test_non_convergence_stops_with_a_clear_error_and_keeps_results(built_fmus, tmp_path):
    settings = RunSettings(t_end=2e-4, dt=1e-6, progress=False,
                           coupling=CouplingSettings(mode="strong", tolerance=1e-14, max_iterations=2,
                                                     max_halvings=1))
    with pytest.raises(RunError, match=r"did not converge at t = .* after 2 iterations .*relative interface residual"):
        run_case(CASE, built_fmus["structure"], built_fmus["linear"], settings, tmp_path)
    summary = json.loads((tmp_path / "II" / "summary.json").read_text())
    assert summary["status"] == "failed" and "did not converge" in summary["error"]
    assert not summary["coupling"]["converged"]
    series = read_csv(tmp_path / "II" / "timeseries.csv")
    assert series["time"][-1] == pytest.approx(summary["t_reached_s"])


def test_a_coupling_error_keeps_its_reason_across_processes():
    """An error sent back from another process is pickled: the reason a step was given up survives."""
    error = pickle.loads(pickle.dumps(CouplingError("strong coupling lost at t = 1 s", "lost")))
    assert isinstance(error, CouplingError) and error.reason == "lost" and "lost at t = 1 s" in str(error)


def test_static_equilibrium_at_start(built_fmus, tmp_path):
    """No pulse: the coupled system stays at the static attitude (no start-up transient)."""
    case = Case("II", "at rest", "lumped-aluminum", ramp=True, shock=Shock(pulse="none"))
    settings = RunSettings(t_end=1e-4, dt=1e-6, progress=False)
    run_case(case, built_fmus["structure"], built_fmus["linear"], settings, tmp_path)
    got = read_csv(tmp_path / "II" / "timeseries.csv")
    assert np.max(np.abs(got["slider.flying_height"] - 11.2e-9)) < 1e-18
    assert np.max(np.abs(got["bearing.force"] - 24.5e-3)) < 1e-15


def test_a_step_that_does_not_converge_is_halved_and_the_run_goes_on(built_fmus, tmp_path):
    """Aitken at dt = 2 us needs more passes than allowed; half steps contract twice as fast per pass.

    The halved run must still agree with the monolithic solution at the nominal step to the order of
    the Newmark error (the sub-steps are more accurate, not less)."""
    dt, t_end = 2e-6, 4e-4
    settings = RunSettings(t_end=t_end, dt=dt, progress=False,
                           coupling=CouplingSettings(mode="strong", acceleration="aitken", tolerance=1e-9,
                                                     max_iterations=6))
    summary = run_case(CASE, built_fmus["structure"], built_fmus["linear"], settings, tmp_path)
    assert summary["status"] == "completed" and summary["coupling"]["halved_steps"] > 0
    got = read_csv(tmp_path / "II" / "timeseries.csv")
    ref = monolithic(t_end, dt / 4, SHORT)
    fine = {k: v[::4] for k, v in ref.items()}
    assert rel_error(got["disk.displacement"], fine["disk.displacement"], fine["disk.displacement"]) < 1e-3


def _rejecting_bearing(folder: Path, identifier: str, longest: float) -> Path:
    """The linear bearing FMU, built as ``identifier``, discarding (fmi2Discard) any step longer than ``longest`` s."""
    import dataclasses

    from orchestrator.build import RECIPES, build_fmu

    body = ('    def step(self, t, h):\n'
            f'        if h > {longest!r}:\n'
            f'            raise self.STEP_REJECTIONS[0](f"step {{h}} longer than {longest!r} s")\n'
            '        super().step(t, h)\n')
    return build_fmu(dataclasses.replace(RECIPES["linear"], identifier=identifier, class_body=body), folder)


def test_a_step_an_fmu_discards_is_halved(built_fmus, tmp_path):
    """A bearing that rejects (fmi2Discard) any step longer than 1.5 us: at dt = 2 us every step
    is redone as two halves, and the run completes as a run at dt = 1 us would."""
    fussy = _rejecting_bearing(tmp_path / "fmu", "FussyBearing", 1.5e-6)
    structure = built_fmus["structure"]
    settings = RunSettings(t_end=2e-4, dt=2e-6, progress=False, coupling=CouplingSettings(tolerance=1e-10))
    summary = run_case(CASE, structure, fussy, settings, tmp_path / "halved")
    assert summary["status"] == "completed" and summary["coupling"]["halved_steps"] == 100
    got = read_csv(tmp_path / "halved" / "II" / "timeseries.csv")
    ref = monolithic(2e-4, 1e-6, SHORT)
    assert rel_error(got["disk.displacement"], ref["disk.displacement"][::2], ref["disk.displacement"]) < 1e-6


def test_step_memory_starts_a_step_at_the_halving_its_predecessor_needed(built_fmus, tmp_path):
    """A bearing that rejects (fmi2Discard) any step longer than 0.6 us, at dt = 2 us: every step is
    taken as four quarters. Without step memory each step first fails at h and at both halves (three
    lost passes); with it, every step after the first starts at the halves (two lost passes). The
    accepted sub-steps are the same, and failed attempts change no master state, so the time series
    must be bit-identical (reference: the run without step memory) with exactly 99 passes fewer."""
    fussy = _rejecting_bearing(tmp_path / "fmu", "QuarterBearing", 0.6e-6)
    summaries, series = {}, {}
    for memory in (False, True):
        settings = RunSettings(t_end=2e-4, dt=2e-6, progress=False,
                               coupling=CouplingSettings(tolerance=1e-10, step_memory=memory))
        summaries[memory] = run_case(CASE, built_fmus["structure"], fussy, settings, tmp_path / str(memory))
        series[memory] = (tmp_path / str(memory) / "II" / "timeseries.csv").read_bytes()
    assert series[True] == series[False]
    off, on = summaries[False]["coupling"], summaries[True]["coupling"]
    assert off["halved_steps"] == on["halved_steps"] == 100
    assert off["passes"] - on["passes"] == 99

"""The Structure FMU's modal form of a reduced model (fmus/structure/modal_form.py).

References: dense linear algebra on the same matrices (the Woodbury solve and the products), and
the same generalized-alpha integration in the model's own coordinates (the transformation is
exact, so the port responses agree to rounding); the static response K^-1 B exactly.
"""
from __future__ import annotations

import numpy as np
import pytest

from fmus.structure.lumped import lumped_drive
from fmus.structure.modal_form import DiagonalPlusLowRank, modal_system
from fmus.structure.newmark import NewmarkIntegrator, NewmarkState
from fmus.structure.reduced_model import ReducedModel


def test_woodbury_solve_and_products_match_dense_linear_algebra():
    rng = np.random.default_rng(3)
    n, r = 60, 4
    U = np.linalg.qr(rng.standard_normal((n, r)))[0]
    A = DiagonalPlusLowRank(rng.uniform(1.0, 1e6, n), U, rng.uniform(0.0, 1e3, r))
    B = DiagonalPlusLowRank(rng.uniform(1.0, 10.0, n), np.zeros((n, 0)), np.zeros(0))
    E = 2.5 * A + B
    x = rng.standard_normal(n)
    assert np.allclose(E @ x, E.toarray() @ x, rtol=1e-13, atol=0)
    assert np.allclose(E.factorize()(x), np.linalg.solve(E.toarray(), x), rtol=1e-11, atol=0)


def _shock_response(M, C, K, B, Cq, Cv, steps=400, h=1e-6):
    """Ports under a half-sine base acceleration and a slider load (generalized-alpha, rho_inf 0.8)."""
    integrator = NewmarkIntegrator(M, C, K, rho_inf=0.8)
    state = NewmarkState.at_rest(B.shape[0])
    u = np.zeros(B.shape[1])
    out = []
    for k in range(steps):
        u[5] = 3924.0 * np.sin(np.pi * k / steps)
        u[0] = 1e-3 * np.sin(k / 9.0)
        state = integrator.step(state, B @ u, h)
        out.append(Cq @ state.x + Cv @ state.v)
    return np.array(out)


@pytest.mark.parametrize("model", ["fe-rigid", "lumped-aluminum"])
def test_the_modal_form_integrates_the_same_port_response(model):
    if model == "fe-rigid":
        from fmus.structure.library import reduced_model

        rom = reduced_model("rigid")
    else:
        rom = lumped_drive("aluminum")
    system = modal_system(rom)
    assert system is not None and system.rank <= rom.n // 4
    dense = _shock_response(rom.M, rom.C, rom.K, rom.B, rom.Cq, rom.Cv)
    modal = _shock_response(system.M, system.C, system.K, system.B, system.Cq, system.Cv)
    observed = np.abs(dense).max(axis=0) > 0.0
    error = np.abs(modal - dense).max(axis=0)[observed] / np.abs(dense).max(axis=0)[observed]
    assert error.max() < 1e-8, error
    f = rom.B[:, 0]
    static = rom.Cq @ np.linalg.solve(rom.K, f)
    static_modal = system.Cq @ ((system.B[:, 0]) / system.K.d)
    assert np.allclose(static_modal, static, rtol=1e-10, atol=1e-12 * np.abs(static).max())


def test_models_without_rayleigh_coefficients_or_low_rank_damping_keep_the_dense_form():
    rom = lumped_drive("aluminum")
    bare = ReducedModel(rom.M, rom.C, rom.K, rom.B, rom.Cq, rom.Cv, info={})
    assert modal_system(bare) is None
    rng = np.random.default_rng(0)
    G = rng.standard_normal((rom.n, rom.n))
    full_rank = ReducedModel(rom.M, rom.C + 1e-3 * (G @ G.T), rom.K, rom.B, rom.Cq, rom.Cv, info=rom.info)
    assert modal_system(full_rank) is None


def test_the_structure_fmu_with_the_modal_form_runs_the_same_case(built_fmus, tmp_path):
    """Reference: the same coupled run (lumped drive, linear bearing, case II: no ramp, whose contact
    switching would turn rounding differences into different contact onsets) with the
    Structure FMU's default dense integration, both coupled to a 1e-12 tolerance (at the default 1e-6 the
    two converge to different iterates within the tolerance). integrator.modal_form = true gives the
    same time series to 1e-7 of the structure's displacement scale for lengths (the gap is a small
    difference of micrometre displacements) and of each column's peak otherwise: the rounding of the
    two coordinate systems (2e-8 seen here on the pitch, 1.6e-8 on the 828-DOF drive in
    benchmarks/bench_structure_step.py), far below the coupling tolerance. At 1e-12 the dense run
    stalls on rounding in some steps and halves them (48 here, the modal run 1); the master's step
    memory would carry those finer sub-steps into the following steps of that run only (2.8e-7 of the
    scale apart then, the sub-steps' own discretization difference), so it is off here: the halvings
    stay in the steps that stalled, and the comparison is of the two integrator forms. The coupling's
    update test is off too: it accepts some of the stalling steps (34 halved instead of 48, the modal
    run none), and those different halvings put the runs 1.4e-7 of the scale apart."""
    from orchestrator.cases import Case, Shock
    from orchestrator.coupling import CouplingSettings
    from orchestrator.results import read_csv
    from orchestrator.run import RunSettings, run_case

    case = Case("II", "aluminum base", "lumped-aluminum", ramp=False,
                shock=Shock(amplitude_g=400.0, width=2e-4, start=0.0))
    settings = RunSettings(t_end=3e-4, dt=1e-6, coupling=CouplingSettings(tolerance=1e-12, step_memory=False,
                                                                           update_test=False),
                           progress=False)
    runs = {}
    for modal in (False, True):
        run_case(case, built_fmus["structure"], built_fmus["linear"], settings, tmp_path / str(modal),
                 structure_parameters={"integrator.modal_form": modal})
        runs[modal] = read_csv(tmp_path / str(modal) / "II" / "timeseries.csv")
    length = max(np.max(np.abs(runs[False][n])) for n in ("disk.displacement", "slider.displacement"))
    scales = {"slider.flying_height": length, "disk.displacement": length}
    for name in ("slider.flying_height", "slider.pitch", "disk.displacement", "bearing.force"):
        dense, modal = runs[False][name], runs[True][name]
        assert np.max(np.abs(modal - dense)) <= 1e-7 * scales.get(name, np.max(np.abs(dense))), name
    assert np.max(np.abs(runs[False]["disk.displacement"])) > 1e-6

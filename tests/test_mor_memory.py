"""The reduction's size rule response and its memory checks.

References: the size rule's response of a reduced model (``mor.modal_response``, modal
coordinates with a Sherman-Morrison-Woodbury update for non-proportional damping) against the
direct dense solve of (K - w^2 M + i w C) X = B, which it must equal to round-off (it neglects
nothing). The memory checks against their own arithmetic (a basis column is 8 n bytes) and
the one-line errors a user gets before anything long starts.
"""
from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

import fmus.structure.mor.memory as memory
from fmus.structure.mor import reduce_model
from fmus.structure.mor.grillage import grillage_model
from fmus.structure.mor.memory import ReductionMemoryError, basis_capacity, check_fits
from fmus.structure.mor.modal_response import modal_response
from orchestrator.cli import main


def random_model(k=50, rank=3, seed=1):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((k, k))
    K = A @ A.T + k * np.eye(k)
    G = rng.standard_normal((k, k))
    M = G @ G.T / k + np.eye(k)
    U = rng.standard_normal((k, rank))
    alpha, beta = 0.3, 1e-3
    C = alpha * M + beta * K + U @ U.T
    B, Cq, Cv = rng.standard_normal((k, 4)), rng.standard_normal((5, k)), rng.standard_normal((5, k))
    return K, C, M, B, Cq, Cv, (alpha, beta)


def direct(K, C, M, B, Cq, Cv, w):
    return np.stack([(Cq + 1j * x * Cv) @ np.linalg.solve(K - x * x * M + 1j * x * C, B) for x in w])


@pytest.mark.parametrize("rayleigh", [True, False])
def test_modal_response_equals_the_direct_solve(rayleigh):
    """Low-rank (Rayleigh known: Woodbury) and general (dense) paths, w = 0 and resonance included."""
    K, C, M, B, Cq, Cv, ab = random_model()
    lam = np.linalg.eigvals(np.linalg.solve(M, K)).real
    w = np.r_[0.0, np.geomspace(0.1, 60.0, 50), np.sqrt(lam.min())]
    ref = direct(K, C, M, B, Cq, Cv, w)
    H = modal_response(K, C, M, B, Cq, Cv, w, rayleigh=ab if rayleigh else None)
    assert np.abs(H - ref).max() < 1e-11 * np.abs(ref).max()


def test_modal_damping_alone_would_not_be_exact():
    """The diagonal of the modal damping matrix (the estimate the size rule used before) misses the
    non-proportional coupling: a check that the test model above is a real test."""
    K, C, M, B, Cq, Cv, ab = random_model(rank=8)
    w = np.geomspace(0.1, 60.0, 50)
    ref = direct(K, C, M, B, Cq, Cv, w)
    lam, psi = sla.eigh(K, M)
    cm = np.einsum("ij,ij->j", psi, C @ psi)
    H = np.einsum("ok,fk,ki->foi", Cq @ psi, 1.0 / (lam[None] - w[:, None] ** 2 + 1j * w[:, None] * cm[None]), psi.T @ B)
    assert np.abs(H - ref).max() > 1e-3 * np.abs(ref).max()


def test_basis_capacity_and_fit_arithmetic(monkeypatch):
    monkeypatch.setattr(memory, "resident_bytes", lambda: 1_000_000)
    n = 10_000
    assert basis_capacity(n, 3000, 1_000_000 + 8 * n * 123 + 5, 0.0) == 123
    assert basis_capacity(n, 100, 1e12) == 100
    assert basis_capacity(n, 100, 1.0) == 0
    need = check_fits(n, 50, 1e12, "model")["need"]
    with pytest.raises(ReductionMemoryError, match=r"10,000 DOFs needs about .* GiB"):
        check_fits(n, 50, need - 1.0, "model")


def test_reduction_that_cannot_fit_fails_before_the_factorization():
    full = grillage_model(8, 6)
    with pytest.raises(ReductionMemoryError, match="DOFs needs about"):
        reduce_model(full, f_target_hz=10e3, memory_limit_bytes=1.0)


def test_reduction_records_its_memory_and_stop_reason():
    red = reduce_model(grillage_model(8, 6), f_target_hz=10e3)
    info = red.info
    assert info["stopped_by"] == "size rule" and info["converged"]
    assert info["factor_entries"] > 0 and info["basis_capacity"] == 3000
    assert info["size_history"] and info["size_history"][-1]["size"] == red.n


def test_drive_refinement_that_would_not_fit_is_a_usage_error(monkeypatch, tmp_path, capsys):
    """With 4 GiB available, refine 3 (637k DOFs: ~10 GiB) is refused before the build, naming
    the refinement and the memory; refine 1 passes the same check."""
    from fmus.structure.library import check_drive_fits

    monkeypatch.setenv("HDDSHOCK_CACHE", str(tmp_path))
    monkeypatch.setattr(memory, "available_bytes", lambda: 4.0 * 2**30)
    monkeypatch.setattr(memory, "resident_bytes", lambda: 0)
    check_drive_fits("aluminum", 1)
    assert main(["structure", "build", "--refine", "3", "--json"]) == 2
    err = capsys.readouterr().err
    assert "refine = 3" in err and "GiB" in err and "Traceback" not in err

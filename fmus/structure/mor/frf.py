"""Port frequency responses of full and reduced second-order models, and their relative difference.

    H(w) = (Cq + i w Cv) (K - w^2 M + i w C)^-1 B,      w = 2 pi f,

an (outputs x inputs) complex matrix per frequency f in Hz, in the ports' SI units (m/N, rad/(N.m),
m/(m/s^2), ...).

The full model is solved directly, no modal truncation: one sparse complex LU per frequency of the
complex symmetric dynamic stiffness Z(w) = K - w^2 M + i w C, all input columns of B solved
together. The LU is SuperLU's symmetric mode (the MMD ordering of Z + Z^T, applied symmetrically,
with the diagonal as pivots, i.e. P Z P^T = L D L^T): the ordering keeps the fill of the real
factorization of K (29 M entries for the 73k-DOF drive). Threshold (off-diagonal) pivoting
destroys that ordering and multiplies the fill by ~40 (a factorization of minutes instead of
seconds), so it is not used; instead each solution is checked by its componentwise backward error

    eta = max_ij |B - Z X|_ij / (|Z| |X| + |B|)_ij,

improved by iterative refinement while eta > REFINE_ETA, and rejected (FrfAccuracyError) if
eta stays above MAX_ETA. The reduced model needs one dense complex solve per frequency.
"""
from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from tqdm import tqdm

#: iterative refinement of a full-model solve while its backward error exceeds this
REFINE_ETA = 1e-13
#: a full-model solve whose backward error stays above this after refinement is an error
MAX_ETA = 1e-8
MAX_REFINEMENTS = 3


class FrfAccuracyError(ArithmeticError):
    """A full-model frequency response whose solve is not accurate (diagonal pivoting broke down)."""


def _dense(A) -> np.ndarray:
    return A.toarray() if sp.issparse(A) else np.asarray(A)


def _backward_error(Z, absZ, X, B) -> float:
    den = absZ @ np.abs(X) + np.abs(B)
    res = np.abs(B - Z @ X)
    return float(np.max(np.where(den > 0, res / np.where(den > 0, den, 1.0), 0.0)))


def frf_full(model, freqs_hz, progress: bool = False, diagnostics: dict | None = None) -> np.ndarray:
    """H of a FullModel (sparse) at each frequency: array (len(freqs), outputs, inputs).

    One complex symmetric-mode sparse LU of K - w^2 M + i w C per frequency (see the module
    docstring), all inputs solved together, backward error checked. If ``diagnostics`` is a dict
    it receives ``factor_s``, ``solve_s`` (per frequency), ``backward_error`` (per frequency,
    after refinement), ``refinements`` (total) and ``lu_nnz`` (of the last factorization).
    """
    freqs_hz = np.asarray(freqs_hz, float)
    if freqs_hz.ndim != 1 or np.any(freqs_hz < 0) or not np.all(np.isfinite(freqs_hz)):
        raise ValueError("freqs_hz must be a 1-D array of finite frequencies >= 0 (Hz)")
    K, M, C = (sp.csc_matrix(A) for A in (model.K, model.M, model.C))
    B = np.asarray(model.B, float).astype(complex)
    Cq, Cv = np.asarray(model.Cq, float), np.asarray(model.Cv, float)
    out = np.empty((len(freqs_hz), Cq.shape[0], B.shape[1]), complex)
    t_fac, t_sol, etas, refinements, nnz = [], [], [], 0, 0
    for k, f in enumerate(tqdm(freqs_hz, desc="full FRF", unit="freq", disable=not progress)):
        w = 2 * np.pi * f
        Z = (K - (w * w) * M + (1j * w) * C).tocsc()
        t0 = time.perf_counter()
        lu = spla.splu(Z, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options=dict(SymmetricMode=True))
        t1 = time.perf_counter()
        X = lu.solve(B)
        absZ = abs(Z)
        eta = _backward_error(Z, absZ, X, B)
        for _ in range(MAX_REFINEMENTS):
            if eta <= REFINE_ETA:
                break
            X = X + lu.solve(B - Z @ X)
            eta = _backward_error(Z, absZ, X, B)
            refinements += 1
        if eta > MAX_ETA:
            raise FrfAccuracyError(
                f"full FRF at {f:g} Hz: backward error {eta:.2g} after {MAX_REFINEMENTS} refinements; "
                f"the diagonal pivots of K - w^2 M + i w C are unstable at this frequency")
        t_fac.append(t1 - t0)
        t_sol.append(time.perf_counter() - t1)
        etas.append(eta)
        nnz = lu.L.nnz + lu.U.nnz
        out[k] = (Cq + 1j * w * Cv) @ X
    if diagnostics is not None:
        diagnostics.update(factor_s=t_fac, solve_s=t_sol, backward_error=etas, refinements=refinements,
                           lu_nnz=int(nnz))
    return out


def frf_reduced(model, freqs_hz) -> np.ndarray:
    """H of a (dense) ReducedModel at each frequency: array (len(freqs), outputs, inputs)."""
    K, M, C = (_dense(A) for A in (model.K, model.M, model.C))
    B, Cq, Cv = (_dense(A) for A in (model.B, model.Cq, model.Cv))
    out = np.empty((len(freqs_hz), Cq.shape[0], B.shape[1]), complex)
    for k, f in enumerate(freqs_hz):
        w = 2 * np.pi * f
        X = np.linalg.solve(K - w * w * M + 1j * w * C, B.astype(complex))
        out[k] = (Cq + 1j * w * Cv) @ X
    return out


def coupled_pairs(H: np.ndarray, rtol: float = 1e-8) -> np.ndarray:
    """Mask (outputs x inputs) of the port pairs the model couples, from H on a frequency grid.

    A pair is taken as uncoupled (its H is round-off, e.g. a ramp tip on its own spring seen
    from the slider force) when its peak magnitude is below rtol times the largest peak of its
    row (same output) or of its column (same input); comparing within a row or a column keeps the
    test independent of the ports' units.
    """
    peak = np.abs(H).max(axis=0)
    row = peak.max(axis=1, keepdims=True)
    col = peak.max(axis=0, keepdims=True)
    return (peak > rtol * row) & (peak > rtol * col)


def frf_pair_errors(H_ref: np.ndarray, H: np.ndarray, floor: float = 1e-3) -> np.ndarray:
    """Relative error of each port pair at each frequency: array (len(freqs), outputs, inputs).

    Pair (o, i) at frequency f: |H - H_ref| / max(|H_ref|, floor * max_f |H_ref(o, i)|), the
    maximum taken over the given grid. Pointwise relative where the response is at least
    ``floor`` of the pair's peak (60 dB below it for the default); deeper in an anti-resonance
    notch, where |H_ref| -> 0 and the notch frequency of any approximation shifts, the error is
    measured against that floor instead of dividing by zero. Uncoupled pairs
    (:func:`coupled_pairs`) are 0.
    """
    mag = np.abs(H_ref)
    peak = mag.max(axis=0)
    use = coupled_pairs(H_ref) & (peak > 0.0)
    denom = np.maximum(mag, floor * peak[None])
    err = np.abs(H - H_ref) / np.where(denom > 0, denom, 1.0)
    return np.where(use[None], err, 0.0)


def frf_relative_error(H_ref: np.ndarray, H: np.ndarray, floor: float = 1e-3) -> np.ndarray:
    """Largest relative error over the coupled port pairs at each frequency: array (len(freqs),).

    The per-pair error is :func:`frf_pair_errors` (pointwise relative, floored at ``floor`` of
    the pair's peak on the grid).
    """
    err = frf_pair_errors(H_ref, H, floor)
    return err.reshape(err.shape[0], -1).max(axis=1)

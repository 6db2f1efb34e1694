"""The acceptance checks of a reduced model against the full model it came from (issue 5, item 4).

The reference is the full sparse model solved directly, no modal truncation:

* port frequency responses H(f) = Cq (K - w^2 M + i w C)^-1 B (:func:`.frf.frf_full`) on a grid,
  compared per port pair by :func:`.frf.frf_pair_errors` in each band f <= f_band: pointwise
  relative error, floored at 1e-3 of the pair's peak in the band (anti-resonance notches), and,
  for information, the error relative to the pair's peak in the band (an H-infinity norm ratio);
* the lowest eigenfrequencies (ARPACK shift-invert, :func:`.modes.full_modes`) against the
  reduced model's lowest ones, and the MAC of the paired shapes;
* the static response Cq K^-1 B (sparse LU, mixed-precision iterative refinement) against
  Cq_r K_r^-1 B_r, entrywise relative (:func:`static_error`);
* the reduced M, C, K symmetric, M_r and K_r positive definite (smallest eigenvalue relative to
  the largest).

Issue 5's tolerances: FRF 1 % up to 20 kHz and 5 % up to 100 kHz, frequencies 0.5 %, static 1e-8.
"""
from __future__ import annotations

import time

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from .checks import factor_symmetric, solve_columns
from .frf import coupled_pairs, frf_full, frf_pair_errors, frf_reduced
from .modes import full_modes, match_modes, reduced_modes

#: issue 5's tolerances: {band upper frequency (Hz): FRF error}, eigenfrequencies, static response
FRF_TOLERANCES = {20e3: 0.01, 100e3: 0.05}
EIGEN_TOLERANCE = 0.005
STATIC_TOLERANCE = 1e-8


def _dense(A) -> np.ndarray:
    return A.toarray() if sp.issparse(A) else np.asarray(A)


def band_errors(freqs_hz, H_ref, H, inputs, outputs, band_hz: float, floor: float = 1e-3) -> dict:
    """FRF errors of the coupled port pairs for f <= band_hz (see the module docstring)."""
    sel = np.asarray(freqs_hz) <= band_hz
    f, R, X = np.asarray(freqs_hz)[sel], H_ref[sel], H[sel]
    err = frf_pair_errors(R, X, floor)
    use = coupled_pairs(R)
    peak = np.abs(R).max(axis=0)
    peak_rel = np.where(use, np.abs(X - R).max(axis=0) / np.where(peak > 0, peak, 1.0), 0.0)
    pairs = []
    for o, i in zip(*np.nonzero(use)):
        k = int(np.argmax(err[:, o, i]))
        pairs.append(dict(output=outputs[o], input=inputs[i], error=float(err[k, o, i]),
                          frequency_hz=float(f[k]), peak_relative_error=float(peak_rel[o, i])))
    pairs.sort(key=lambda p: -p["error"])
    return dict(band_hz=float(band_hz), points=int(sel.sum()), floor=floor,
                max_error=pairs[0]["error"] if pairs else 0.0,
                max_peak_relative_error=float(peak_rel.max()),
                worst_pairs=pairs[:5], pairs=pairs)


def static_error(full, red, solve_K=None, floor: float = 1e-3) -> dict:
    """Entrywise relative difference of the static port responses Cq K^-1 B (full) and Cq_r K_r^-1 B_r.

    ``error``: over the entries at least ``floor`` of the smaller of their row's and column's
    largest entry (the FRF's 60 dB floor); ``error_all``: over every coupled entry (above 1e-12 of
    that scale), which includes cross-couplings that vanish by symmetry up to a few 1e-7 and are
    then limited by round-off. The reference is the full sparse solution after two steps of
    iterative refinement with extended-precision (np.longdouble) residuals; ``reference_accuracy``
    is the plain LU solution's difference from it, in the ``error`` metric (K's condition number
    is ~1e13 on the drive: the plain solution is good to ~1e-8, the refined one to ~1e-12).
    """
    if solve_K is None:
        lu = factor_symmetric(full.K, "K", "full model", full, positive_definite=True)
        solve_K = lambda X: solve_columns(lu, X)  # noqa: E731
    B = np.asarray(full.B, float)
    X0 = solve_K(B)
    X = X0
    A_ld = sp.csr_matrix(full.K).astype(np.longdouble)
    for _ in range(2):  # iterative refinement with extended-precision residuals
        X = X + solve_K((B.astype(np.longdouble) - A_ld @ X.astype(np.longdouble)).astype(float))
    Cq = np.asarray(full.Cq)
    ys, ys0 = Cq @ X, Cq @ X0
    yr = _dense(red.Cq) @ np.linalg.solve(_dense(red.K), _dense(red.B))
    mag = np.abs(ys)
    scale = np.minimum(mag.max(axis=0, keepdims=True), mag.max(axis=1, keepdims=True))
    main, coupled = (mag >= floor * scale) & (mag > 0), mag > 1e-12 * scale

    def rel(y, m):
        return float((np.abs(y - ys)[m] / mag[m]).max())

    return dict(error=rel(yr, main), error_all=rel(yr, coupled), reference_accuracy=rel(ys0, main), floor=floor)


def matrix_checks(red) -> dict:
    """Symmetry (largest |A - A^T| / max|A|) of M, C, K and the definiteness of M and K."""
    out = {}
    for name in ("M", "C", "K"):
        A = _dense(getattr(red, name))
        out[f"{name}_asymmetry"] = float(np.abs(A - A.T).max() / max(np.abs(A).max(), 1e-300))
    for name in ("M", "K"):
        A = _dense(getattr(red, name))
        lam = sla.eigvalsh(0.5 * (A + A.T))
        out[f"{name}_min_eig_ratio"] = float(lam[0] / lam[-1])
        out[f"{name}_positive_definite"] = bool(lam[0] > 0.0)
    return out


def verify_reduction(full, red, freqs_hz, bands_hz=(20e3, 100e3), n_modes: int = 20, floor: float = 1e-3,
                     progress: bool = False):
    """All checks of ``red`` (ReducedModel) against ``full`` (FullModel) on the grid ``freqs_hz``.

    Returns (report dict, H_full, H_reduced); the report is JSON-serialisable. ``red.basis``
    (kept by the reduction, not saved in a cached model) is used for the MAC when present.
    """
    freqs_hz = np.asarray(freqs_hz, float)
    report = dict(full_dof=int(full.n), reduced_dof=int(red.n), frequencies=len(freqs_hz),
                  f_min_hz=float(freqs_hz.min()), f_max_hz=float(freqs_hz.max()))
    diag = {}
    t0 = time.perf_counter()
    H_full = frf_full(full, freqs_hz, progress=progress, diagnostics=diag)
    t1 = time.perf_counter()
    H_red = frf_reduced(red, freqs_hz)
    t2 = time.perf_counter()
    report["timing"] = dict(
        full_frf_s=t1 - t0, full_per_frequency_s=(t1 - t0) / len(freqs_hz),
        full_factor_median_s=float(np.median(diag["factor_s"])), full_solve_median_s=float(np.median(diag["solve_s"])),
        reduced_frf_s=t2 - t1, reduced_per_frequency_s=(t2 - t1) / len(freqs_hz))
    report["full_frf"] = dict(max_backward_error=float(max(diag["backward_error"])),
                              refinements=int(diag["refinements"]), lu_nnz=diag["lu_nnz"])
    report["frf"] = [band_errors(freqs_hz, H_full, H_red, red.inputs, red.outputs, b, floor) for b in bands_hz]

    t0 = time.perf_counter()
    lu = factor_symmetric(full.K, "K", "full model", full, positive_definite=True)
    f_full, phi = full_modes(full, n_modes, solve=lu.solve)
    f_red, psi = reduced_modes(red)
    rel = f_red[:len(f_full)] / f_full - 1.0
    eig = dict(full_hz=f_full.tolist(), reduced_hz=f_red[:len(f_full)].tolist(), rel_error=rel.tolist(),
               max_abs_rel_error=float(np.abs(rel).max()))
    basis = getattr(red, "basis", None)
    if basis is not None:
        _, mac = match_modes(phi, full.M, basis, psi, Mr=red.M)
        eig["mac"] = mac.tolist()
    report["eigen"] = eig
    report["static_error"] = static_error(full, red, solve_K=lambda X: solve_columns(lu, X))
    report["modes_static_s"] = time.perf_counter() - t0
    report["matrices"] = matrix_checks(red)
    tol = dict(FRF_TOLERANCES)
    report["passed"] = dict(
        frf={f"{b['band_hz']:g}": bool(b["max_error"] < tol.get(b["band_hz"], np.inf)) for b in report["frf"]},
        eigen=bool(eig["max_abs_rel_error"] < EIGEN_TOLERANCE),
        static=bool(report["static_error"]["error"] < STATIC_TOLERANCE),
        matrices=bool(report["matrices"]["M_positive_definite"] and report["matrices"]["K_positive_definite"]
                      and max(report["matrices"][f"{n}_asymmetry"] for n in "MCK") < 1e-12))
    return report, H_full, H_red

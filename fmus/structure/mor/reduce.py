"""Structure-preserving reduction of a FullModel to a ReducedModel by second-order Krylov projection.

With the M-orthonormal basis V of :mod:`.krylov` (x = V q), the reduced model is

    M_r = V^T M V (= I),  C_r = V^T C V,  K_r = V^T K V,  B_r = V^T B,  Cq_r = Cq V,  Cv_r = Cv V,

symmetric, with M_r and K_r positive definite (congruence of positive definite matrices with a
full-rank V). Because K^-1 B lies in the span of V, the reduced static response Cq K_r^-1 B_r
equals the full one to round-off.

Reduced size from a frequency target. The basis grows one block at a time; each time it has grown
by CHECK_GROWTH (8 %, at least one block) the port response of the current reduced model is
computed on a grid up to ``f_target_hz`` (exactly, with its full damping matrix:
:mod:`.modal_response`; the modal-damping approximation used before was wrong by more than the
reduction's error and kept the basis growing long after it had converged), and growth stops when two
successive estimates differ by less than ``tol`` relative to each port pair's peak on the grid
and by less than ``rtol`` pointwise (relative to |H|, floored at 1e-3 of the pair's peak, the
metric the acceptance checks of :mod:`.verify` use), twice in a row: the classical stopping rule of Krylov reduction (the difference of successive
reduced models estimates the error of the previous one).
"""
from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
from tqdm import tqdm

from ..reduced_model import ReducedModel
from .checks import StructureModelError, check_full_model
from .frf import coupled_pairs, frf_pair_errors
from .krylov import BlockKrylov
from .memory import default_limit_bytes, resident_bytes
from .modal_response import modal_response

#: the response estimate is compared each time the basis has grown by this fraction (at least a block)
CHECK_GROWTH = 0.08
#: pointwise stopping rule: successive estimates differ by less than rtol relative to |H|, where
#: |H| is at least this fraction of the pair's peak (60 dB), relative to that floor below it
POINTWISE_FLOOR = 1e-3
#: the pointwise rule applies up to this fraction of the frequency target (the target's upper
#: half only needs the peak-relative rule: it is the margin that keeps the band below accurate)
POINTWISE_BAND = 0.5
#: what the docs and the model's info say about the damping
DAMPING_NOTE = ("basis from M and K (expansion in s^2) started from K^-1 [B, Cq^T, Cv^T, C_np]; "
                "C = Rayleigh + bearing damping projected exactly as V^T C V")
#: an entry of C - alpha M - beta K below this fraction of |alpha M| + |beta K| + |C| is round-off
NONPROPORTIONAL_RTOL = 1e-9
#: more DOFs with non-proportional damping than this (a distributed damping matrix, not local
#: dampers) are not added to the start block: the basis would grow by that many per block
MAX_DAMPING_PATTERNS = 300

#: columns of V per extended-precision product in stiffness_projection (n x 64 long doubles at a time)
KV_BLOCK = 64


def stiffness_projection(K, V: np.ndarray) -> np.ndarray:
    """K_r = V^T K V with the product K V in extended precision (np.longdouble), 64 columns at a time.

    The drive's K spans ~13 decades (rigid links and steel against the suspension's hinge), and the
    double-precision K V loses the soft modes' share to cancellation: the reduced static response
    Cq K_r^-1 B_r of the aluminium drive with the 30 um load beam was 3.5e-8 off the full one (issue
    5 asks 1e-8; the full model's own plain LU solution is 1.9e-8 off), 2e-11 with this product
    (rigid drive: 8.4e-9 and 6e-12). The growth loop keeps the double-precision K V for its size
    rule's estimates, so the basis and the model sizes are those of the plain product. It holds a
    long-double copy of K while it runs (16 bytes per nonzero and its index: about 0.4 GB at refine = 3).
    """
    K_ld = sp.csr_matrix(K).astype(np.longdouble)
    Kr = np.empty((V.shape[1], V.shape[1]))
    for j in range(0, V.shape[1], KV_BLOCK):
        KV = (K_ld @ V[:, j:j + KV_BLOCK].astype(np.longdouble)).astype(float)
        Kr[:, j:j + KV_BLOCK] = V.T @ KV
    return Kr


def rayleigh_coefficients_of(full) -> tuple[float, float] | None:
    """(alpha, beta) recorded in the model's info (top level or info["summary"]), or None."""
    for where in (full.info, full.info.get("summary") if isinstance(full.info.get("summary"), dict) else None):
        if where and "rayleigh_alpha" in where and "rayleigh_beta" in where:
            return float(where["rayleigh_alpha"]), float(where["rayleigh_beta"])
    return None


def nonproportional_damping_patterns(full) -> np.ndarray:
    """The columns of C_np = C - alpha M - beta K that are not zero: an (n x r) load block.

    With C = alpha M + beta K + C_np, the non-proportional damping force -C_np x' acts like an
    extra input with the load patterns of C_np's columns: the response of the damped system
    lies in the span of the responses of the proportionally damped one to B and to those
    patterns (Sherman-Morrison-Woodbury). Starting the (M, K) Krylov subspace also from K^-1 C_np
    therefore captures the bearings' damping, which the proportional subspace alone does not
    (on the drive its FRF errors near the spindle and pivot modes reached 5 %). C_np is local
    (the bearing elements): r is a few tens. Returns an (n x 0) block when the model records no
    Rayleigh coefficients (then C is taken as proportional) or when C_np is not local (more than
    MAX_DAMPING_PATTERNS columns; then it only enters through V^T C V).
    """
    n = full.n
    coeffs = rayleigh_coefficients_of(full)
    if coeffs is None:
        return np.zeros((n, 0))
    a, b = coeffs
    M, K, C = sp.csr_matrix(full.M), sp.csr_matrix(full.K), sp.csr_matrix(full.C)
    D = (C - a * M - b * K).tocoo()
    scale = (abs(a) * abs(M) + abs(b) * abs(K) + abs(C)).tocsr()
    keep = np.abs(D.data) > NONPROPORTIONAL_RTOL * np.asarray(scale[D.row, D.col]).ravel()
    cols = np.unique(D.col[keep])
    if cols.size > MAX_DAMPING_PATTERNS:
        return np.zeros((n, 0))
    Dk = sp.csc_matrix((D.data[keep], (D.row[keep], D.col[keep])), shape=(n, n))
    return Dk[:, cols].toarray()


def _change(H, H_prev, low) -> dict:
    """Largest change of the coupled port pairs on the grid: ``change`` relative to each pair's
    peak (over the whole grid) and ``pointwise`` relative, floored at POINTWISE_FLOOR of the
    pair's peak, as mor.verify measures (on the grid points ``low``); each with where it is
    (grid index, output index, input index)."""
    use = coupled_pairs(H)
    if not np.any(use):
        return dict(change=0.0, pointwise=0.0, change_at=None, pointwise_at=None)
    peak = np.abs(H).max(axis=0)
    rel = np.where(use[None], np.abs(H - H_prev) / np.where(peak > 0, peak, 1.0)[None], 0.0)
    point = frf_pair_errors(H[low], H_prev[low], POINTWISE_FLOOR)
    at = lambda A: tuple(int(i) for i in np.unravel_index(int(np.argmax(A)), A.shape))  # noqa: E731
    return dict(change=float(rel.max()), pointwise=float(point.max()), change_at=at(rel), pointwise_at=at(point))


def _where(at, w, full):
    """'output / input at f Hz' of a (grid index, output, input) triple."""
    if at is None:
        return None
    k, o, i = at
    return f"{full.outputs[o]} / {full.inputs[i]} at {w[k] / (2 * np.pi):.4g} Hz"


def reduce_model(full, f_target_hz: float = 200e3, expansion_hz=(0.0,), tol: float = 1e-3, rtol: float = 5e-2,
                 include_outputs: bool = True, include_damping: bool = True, extra_vectors: np.ndarray | None = None,
                 max_size: int = 3000, progress: bool = False, source: str = "full model",
                 memory_limit_bytes: float | None = None) -> ReducedModel:
    """Reduce ``full`` (a FullModel) by one-sided block second-order Krylov projection.

    f_target_hz  the port response is kept up to this frequency (Hz), which fixes the size
    expansion_hz expansion frequencies in Hz; 0 (first) gives the exact static response
    tol          change of the estimated port response, relative to each pair's peak, that stops
                 the growth (together with rtol)
    rtol         pointwise relative change of the estimated response (floored at 1e-3 of the
                 pair's peak, in anti-resonance notches) that stops the growth (together with tol)
    include_outputs  also start from K^-1 Cq^T (for this symmetric system the output patterns
                 make the one-sided projection match the moments a two-sided one would)
    include_damping  also start from K^-1 C_np, the non-proportional damping's load patterns
                 (:func:`nonproportional_damping_patterns`)
    extra_vectors    further n x p directions to keep in the basis (e.g. full mode shapes)
    max_size     the largest basis; it is cut further to what fits in memory_limit_bytes
    memory_limit_bytes  what this process may hold in all (default: its resident memory plus 90 %
                 of the memory available); ReductionMemoryError (a StructureModelError) before
                 the factorization when not even K's factor and a basis of a few blocks fit
                 (:mod:`.memory`). A basis cut by memory that does not converge is reported in
                 ``info`` (``stopped_by`` = "memory"), as one that reaches max_size ("max_size").
    """
    t0 = time.perf_counter()
    if not f_target_hz > 0 or not np.isfinite(f_target_hz):
        raise StructureModelError(f"f_target_hz = {f_target_hz!r}: the frequency target must be positive (Hz)")
    if not tol > 0 or not rtol > 0:
        raise StructureModelError(f"tol = {tol!r}, rtol = {rtol!r}: the convergence tolerances must be positive")
    expansion_hz = tuple(float(f) for f in expansion_hz)
    if not expansion_hz or expansion_hz[0] != 0.0:
        raise StructureModelError("expansion_hz must start with 0 (the exact static response)")
    check_full_model(full, source)
    B = np.asarray(full.B, float)
    start = [B]
    if include_outputs:
        start += [np.asarray(full.Cq, float).T, np.asarray(full.Cv, float).T]
    damping_patterns = nonproportional_damping_patterns(full) if include_damping else np.zeros((full.n, 0))
    start.append(damping_patterns)
    if extra_vectors is not None:
        start.append(np.asarray(extra_vectors, float).reshape(full.n, -1))
    start = np.hstack(start)
    start = start[:, np.any(start != 0.0, axis=0)]

    K, M, C = sp.csr_matrix(full.K), sp.csr_matrix(full.M), sp.csr_matrix(full.C)
    rayleigh = rayleigh_coefficients_of(full)
    limit = default_limit_bytes() if memory_limit_bytes is None else float(memory_limit_bytes)
    krylov = BlockKrylov(K, M, start, expansion_hz, source=source, model=full, capacity=max_size, memory_limit=limit)
    # the static response must be in the basis: the first block of s = 0 (K^-1 [B ...]) always
    w = 2 * np.pi * np.concatenate([np.geomspace(f_target_hz * 1e-3, f_target_hz, 200)])
    low = w <= 2 * np.pi * POINTWISE_BAND * f_target_hz  # where the pointwise rule applies
    Kr = Cr = Mr = np.zeros((0, 0))
    Br = np.zeros((0, B.shape[1]))
    Cqr = np.zeros((full.Cq.shape[0], 0))
    Cvr = np.zeros((full.Cv.shape[0], 0))
    history, H_prev, calm, converged, next_check = [], None, 0, False, 0
    bar = tqdm(desc="Krylov reduction", unit="DOF", disable=not progress, total=None)
    while krylov.size < krylov.capacity:
        Q = krylov.extend()
        if Q.shape[1] == 0:
            break
        V = krylov.V
        KQ, CQ, MQ = K @ Q, C @ Q, M @ Q
        m = Q.shape[1]

        def grow(A, AQ):
            G = V.T @ AQ                       # (k, m): new columns, the old rows included
            out = np.zeros((V.shape[1], V.shape[1]))
            out[:-m, :-m] = A
            out[:, -m:] = G
            out[-m:, :] = G.T
            return out

        Kr, Cr, Mr = grow(Kr, KQ), grow(Cr, CQ), grow(Mr, MQ)
        Br = np.vstack([Br, Q.T @ B])
        Cqr = np.hstack([Cqr, full.Cq @ Q])
        Cvr = np.hstack([Cvr, full.Cv @ Q])
        bar.update(m)
        if krylov.size < next_check:
            continue
        next_check = int(np.ceil(krylov.size * (1.0 + CHECK_GROWTH)))
        H = modal_response(Kr, Cr, Mr, Br, Cqr, Cvr, w, rayleigh=rayleigh)
        if H_prev is not None:
            ch = _change(H, H_prev, low)
            change, pointwise = ch["change"], ch["pointwise"]
            history.append(dict(size=int(krylov.size), change=change, pointwise=pointwise,
                                **{f"{k}_where": _where(ch[f"{k}_at"], w, full) for k in ("change", "pointwise")}))
            bar.set_postfix(change=f"{change:.1e}", pointwise=f"{pointwise:.1e}")
            calm = calm + 1 if (change < tol and pointwise < rtol) else 0
            if calm >= 2:
                converged = True
                break
        H_prev = H
    bar.close()

    Kr = stiffness_projection(K, krylov.V)
    sym = lambda A: 0.5 * (A + A.T)
    Kr, Cr, Mr = sym(Kr), sym(Cr), sym(Mr)
    for name, A in (("M", Mr), ("K", Kr)):
        try:
            np.linalg.cholesky(A)
        except np.linalg.LinAlgError:
            raise StructureModelError(
                f"{source}: the reduced {name} is not positive definite; the full {name} is not "
                f"positive definite on the Krylov basis (massless or unconstrained DOFs?)") from None
    elapsed = time.perf_counter() - t0
    info = dict(
        full_dof=int(full.n), reduced_dof=int(krylov.size), f_target_hz=float(f_target_hz),
        expansion_hz=list(expansion_hz), tol=float(tol), converged=bool(converged),
        rtol=float(rtol), last_change=history[-1]["change"] if history else None,
        last_pointwise_change=history[-1]["pointwise"] if history else None, size_history=history,
        deflated=int(krylov.deflated), damping_patterns=int(damping_patterns.shape[1]),
        stopped_by="size rule" if converged else ("memory" if krylov.size >= krylov.capacity < max_size else
                                                  "max_size" if krylov.size >= max_size else "subspace exhausted"),
        max_size=int(max_size), basis_capacity=int(krylov.capacity), memory_limit_bytes=limit,
        factor_entries=int(krylov.factor_entries), resident_after_factor_bytes=int(krylov.resident_after_factor),
        resident_end_bytes=int(resident_bytes()),
        reduction_time_s=elapsed, damping=DAMPING_NOTE,
        method="one-sided block second-order Krylov (Salimbahrami & Lohmann 2006), M-orthonormal CGS2",
    )
    info.update({k: v for k, v in full.info.items() if isinstance(v, (str, int, float, bool)) and k not in info})
    reduced = ReducedModel(M=Mr, C=Cr, K=Kr, B=Br, Cq=Cqr, Cv=Cvr, inputs=tuple(full.inputs),
                           outputs=tuple(full.outputs), info=info)
    reduced.basis = krylov.V  # for mode pairing and expansion (not saved)
    reduced.solve_K = krylov.factor_K
    return reduced

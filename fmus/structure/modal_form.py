"""The reduced model in its own modal coordinates, where a time step costs O(n r) instead of O(n^2).

A reduced model's M, C, K are dense (n = 1518 for the aluminium drive): a Newmark step with
dense matrices is five matrix-vector products and a dense LU solve, bound by reading ~18 MB of
matrix per product, about 15 ms per step, more than the air bearing's step. In the model's
undamped modes,

    K Phi = M Phi Lambda,   Phi^T M Phi = I,   q = Phi z        (scipy.linalg.eigh of M, K),

M and K are diagonal (I and Lambda). The damping is Rayleigh damping, diagonal there too, plus
the bearings' non-proportional damping C_np (docs/mor.md), whose rank is that of the spindle's
and pivot's 6x6 damping matrices (15 on the drive):

    Phi^T C Phi = diag(alpha + beta lambda) + U diag(s) U^T,      U n x r,

U diag(s) U^T from the eigen-decomposition of the non-Rayleigh remainder scaled by the modes' own
Rayleigh damping, R_ij / sqrt(D_i D_j) with D = alpha + beta lambda, keeping the eigenvalues above
``RANK_TOLERANCE`` of the largest (or of 1: the Rayleigh damping itself); what is dropped is
rounding noise of the transformation, ~1e-16 of each entry's own scale. Every matrix of a step is then a :class:`DiagonalPlusLowRank`, and the
effective stiffness K + g C + m M is solved by the Sherman-Morrison-Woodbury identity

    (D + U S U^T)^-1 b = D^-1 b - D^-1 U S (I + U^T D^-1 U S)^-1 U^T D^-1 b,

one r x r factorization per step size and O(n r) per solve. The ports map along: B_z = Phi^T B,
Cq_z = Cq Phi, Cv_z = Cv Phi. The transformation is exact up to rounding (same integrator, same
equations, other coordinates); models without recorded Rayleigh coefficients, or whose remainder
is not of low rank, keep the dense form.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .mor.reduce import rayleigh_coefficients_of
from .reduced_model import ReducedModel

#: eigenvalues of the scaled non-Rayleigh damping below this fraction of the largest (or of 1) are dropped
RANK_TOLERANCE = 1e-12
#: the modal form is used when the damping's non-Rayleigh rank is at most this fraction of n
MAX_RANK_FRACTION = 0.25


class DiagonalPlusLowRank:
    """The symmetric matrix diag(d) + U diag(s) U^T; sums and multiples keep the same U."""

    def __init__(self, d: np.ndarray, U: np.ndarray, s: np.ndarray):
        self.d, self.U, self.s = np.asarray(d, float), U, np.asarray(s, float)
        self.shape = (self.d.size, self.d.size)

    def __matmul__(self, x: np.ndarray) -> np.ndarray:
        if not self.s.size:
            return self.d * x
        return self.d * x + self.U @ (self.s * (self.U.T @ x))

    def __add__(self, other: "DiagonalPlusLowRank") -> "DiagonalPlusLowRank":
        if other.s.size and self.s.size and other.U is not self.U:
            raise ValueError("DiagonalPlusLowRank terms must share their U to be added")
        U = self.U if self.s.size else other.U
        if self.s.size and other.s.size:
            s = self.s + other.s
        else:
            s = self.s if self.s.size else other.s
        return DiagonalPlusLowRank(self.d + other.d, U, s)

    def __rmul__(self, c: float) -> "DiagonalPlusLowRank":
        return DiagonalPlusLowRank(c * self.d, self.U, c * self.s)

    def toarray(self) -> np.ndarray:
        return np.diag(self.d) + (self.U * self.s) @ self.U.T

    def factorize(self):
        """A solve function for this matrix (Woodbury; the diagonal must have no zero)."""
        if np.any(self.d == 0.0):
            raise ValueError("DiagonalPlusLowRank.factorize: the diagonal has zero entries")
        d_inv = 1.0 / self.d
        if not self.s.size:
            return lambda b: d_inv * b
        U, s = self.U, self.s
        capacitance = sla.lu_factor(np.eye(s.size) + ((U.T * d_inv) @ U) * s)

        def solve(b: np.ndarray) -> np.ndarray:
            y = d_inv * b
            w = sla.lu_solve(capacitance, U.T @ y)
            return y - d_inv * (U @ (s * w))

        return solve


@dataclass(frozen=True)
class ModalSystem:
    """M, C, K, B, Cq, Cv of a reduced model in its modal coordinates z (q = Phi z)."""

    M: DiagonalPlusLowRank
    C: DiagonalPlusLowRank
    K: DiagonalPlusLowRank
    B: np.ndarray
    Cq: np.ndarray
    Cv: np.ndarray
    Phi: np.ndarray

    @property
    def rank(self) -> int:
        """Rank of the non-proportional damping kept."""
        return int(self.C.s.size)


def modal_system(model: ReducedModel) -> ModalSystem | None:
    """The modal form of a dense reduced model, or None where it would not pay (see the module docstring)."""
    rayleigh = rayleigh_coefficients_of(model)
    if rayleigh is None or any(hasattr(getattr(model, name), "toarray") for name in ("M", "C", "K")):
        return None
    M, C, K = (np.asarray(getattr(model, name), float) for name in ("M", "C", "K"))
    n = model.n
    # the inverse pencil M psi = mu K psi: its large mu (the low modes, which carry the response)
    # come out to relative accuracy; eigh(K, M) resolves them only to eps ||K||, 1e-6 relative
    # for the lowest mode of the drive, whose reduced K reaches 25 MHz modes
    mu, Psi = sla.eigh((M + M.T) / 2, (K + K.T) / 2)
    if not np.all(mu > 0.0):
        return None
    lam, Phi = 1.0 / mu[::-1], Psi[:, ::-1] / np.sqrt(mu[::-1])
    alpha, beta = rayleigh
    diagonal = alpha + beta * lam
    if not np.all(diagonal > 0.0):
        return None
    Cz = Phi.T @ C @ Phi
    # the remainder scaled by each mode's own Rayleigh damping, sqrt(D_i D_j): its rounding noise is
    # then ~eps everywhere, where unscaled the 25 MHz modes' damping (1e10) would swamp the 100 Hz
    # modes' (1e2) and a truncation relative to the largest entry would change the low modes' damping
    root = np.sqrt(diagonal)
    scaled = (Cz - np.diag(diagonal)) / np.outer(root, root)
    w, V = np.linalg.eigh((scaled + scaled.T) / 2)
    keep = np.abs(w) > RANK_TOLERANCE * max(float(np.abs(w).max()), 1.0)
    if keep.sum() > MAX_RANK_FRACTION * n:
        return None
    U, s = np.ascontiguousarray(root[:, None] * V[:, keep]), w[keep]
    empty = np.zeros((n, 0))
    return ModalSystem(
        M=DiagonalPlusLowRank(np.ones(n), empty, np.zeros(0)),
        C=DiagonalPlusLowRank(diagonal, U, s),
        K=DiagonalPlusLowRank(lam, empty, np.zeros(0)),
        B=Phi.T @ np.asarray(model.B, float),
        Cq=np.asarray(model.Cq, float) @ Phi,
        Cv=np.asarray(model.Cv, float) @ Phi,
        Phi=Phi,
    )

"""Block second-order Krylov subspaces with M-orthonormal bases, reorthogonalization and deflation.

For the second-order system M x'' + C x' + K x = B u, Salimbahrami and Lohmann (2006) project on
the second-order Krylov subspace expanded at s0,

    K_q(A1, A2, G1) = span{P_0, P_1, ...},  P_0 = G1, P_1 = A1 P_0, P_i = A1 P_{i-1} + A2 P_{i-2},
    A1 = -K(s0)^-1 (C + 2 s0 M),   A2 = -K(s0)^-1 M,   G1 = K(s0)^-1 B,   K(s0) = K + s0 C + s0^2 M,

which makes the one-sided projection x = V q match the first q moments of the transfer function
about s0 while keeping the second-order structure (V^T M V, V^T C V, V^T K V). We build it from
M and K only (C = 0): then A1 = 0 for s0 = 0 and the subspace is the block Krylov subspace

    K_q((K - sigma M)^-1 M, (K - sigma M)^-1 B),   sigma = w0^2,   s0 = i w0,

in the variable s^2; for Rayleigh damping C = a M + b K the damped subspace is the same one
(A1 is then a polynomial in K^-1 M), and the projected C = V^T C V keeps the bearings' damping
exactly in the reduced equations. Each expansion frequency w0 / 2 pi (default 0 Hz only, the
exact static response) gets one sparse LU of K - w0^2 M, reused for every block; the start
block K(s0)^-1 [B ...] gets two steps of iterative refinement with extended-precision residuals
(K is ill-conditioned, ~1e13 for the drive: the plain LU solution of the static response is off
by ~1e-8 relative, after refinement by ~1e-12).

Orthogonalization is block classical Gram-Schmidt in the M inner product applied twice (CGS2, the
"twice is enough" reorthogonalization), so that V^T M V = I to round-off; a new direction whose
M-norm drops below ``deflation_tol`` times its norm before orthogonalization is linearly
dependent on the basis and is deflated (dropped), as in block Arnoldi with deflation.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from .checks import StructureModelError, factor_symmetric, solve_columns, solve_refined
from .memory import ReductionMemoryError, basis_capacity, check_fits, gib, resident_bytes

#: the least basis a reduction must be able to hold: the start block and three more moments
MIN_BLOCKS = 4


@dataclass
class BlockKrylov:
    """Grows an M-orthonormal basis V of the block Krylov subspaces of several expansion points.

    ``start`` (n x p) is the block of load patterns (B and, optionally, output patterns Cq^T).
    Call :meth:`extend` repeatedly; each call adds (at most) one block per expansion point,
    the points in turn (a rational Krylov subspace when there are several).
    """

    K: sp.spmatrix
    M: sp.spmatrix
    start: np.ndarray
    expansion_hz: tuple[float, ...] = (0.0,)
    deflation_tol: float = 1e-8
    #: the largest basis (columns) that may be built
    capacity: int = 3000
    source: str = "full model"
    model: object = None
    #: bytes this process may hold in all (None: no limit); the basis is cut to what fits after
    #: the factorizations, and ReductionMemoryError is raised before them when not even the
    #: factor and a basis of a few blocks would fit (:mod:`.memory`)
    memory_limit: float | None = None
    deflated: int = field(init=False, default=0)

    def __post_init__(self):
        n = self.K.shape[0]
        self.M = sp.csr_matrix(self.M)
        p = self.start.shape[1]
        self.min_columns = min(self.capacity, MIN_BLOCKS * max(p, 1))
        if self.memory_limit is not None:
            self.memory_estimate = check_fits(n, self.min_columns, self.memory_limit, self.source)
        self._solvers = []
        self._next = []
        self.factor_entries = 0
        for f in self.expansion_hz:
            if f < 0 or not np.isfinite(f):
                raise StructureModelError(f"expansion frequency {f!r} Hz must be finite and >= 0")
            sigma = (2 * np.pi * f) ** 2
            A = self.K if sigma == 0.0 else (sp.csc_matrix(self.K) - sigma * self.M)
            lu = factor_symmetric(A, "K" if sigma == 0.0 else f"K - (2 pi {f:g} Hz)^2 M", self.source,
                                  self.model, positive_definite=(sigma == 0.0))
            self.factor_entries += int(lu.nnz)
            self._solvers.append(lambda X, lu=lu: solve_columns(lu, X))
            # the start block with mixed-precision iterative refinement: at s = 0 it is K^-1 B,
            # the static response, which the basis then holds to ~1e-12 (plain LU: ~1e-8)
            self._next.append(solve_refined(lu, A, np.asarray(self.start, float)))
        self.resident_after_factor = resident_bytes()
        #: the basis capacity asked for, before the memory limit
        self.requested_capacity = self.capacity
        if self.memory_limit is not None:
            # room for the transients of a block: the next blocks, M Q, K Q, C Q (n x p each)
            reserve = 8.0 * n * p * (2 * len(self.expansion_hz) + 4)
            self.capacity = basis_capacity(n, self.capacity, self.memory_limit, reserve)
            if self.capacity < self.min_columns:
                raise ReductionMemoryError(
                    f"{self.source}: after the factorization of K ({self.factor_entries:,} entries) only "
                    f"{self.capacity} basis columns of {n:,} DOFs fit in the {gib(self.memory_limit)} this "
                    f"process may use (it holds {gib(self.resident_after_factor)}); at least "
                    f"{self.min_columns} are needed: use a coarser model or a machine with more memory")
        # column-major and zero-filled by the allocator (calloc): only the columns written
        # become resident memory, so the basis never needs to be copied to grow (a copy would
        # hold the old and the new buffer at once: 2 x 5 GB for 637k DOF x 1000 columns)
        self._buf = np.zeros((n, self.capacity), order="F")
        self._size = 0
        #: K^-1 (the s = 0 factorization), for eigenvalues and static solutions
        self.factor_K = self._solvers[0] if self.expansion_hz[0] == 0.0 else None
        self._point = 0

    @property
    def size(self) -> int:
        return self._size

    @property
    def V(self) -> np.ndarray:
        """The basis so far, n x size, V^T M V = I (a view of the growing buffer)."""
        return self._buf[:, :self._size]

    def _append(self, Q: np.ndarray) -> np.ndarray:
        """Write Q after the basis (cut at the capacity); returns what was written."""
        need = self._size + Q.shape[1]
        if need > self.capacity:
            Q = Q[:, :self.capacity - self._size]
            need = self.capacity
        self._buf[:, self._size:need] = Q
        self._size = need
        return Q

    @property
    def exhausted(self) -> bool:
        return all(b is None or b.shape[1] == 0 for b in self._next)

    def _m_orthonormalize(self, W: np.ndarray) -> np.ndarray:
        """Orthonormalize W against V and itself in the M inner product (CGS2 with deflation)."""
        W = np.array(W, float, copy=True)
        norms0 = np.sqrt(np.maximum(np.einsum("ij,ij->j", W, self.M @ W), 0.0))
        keep = norms0 > 0
        W, norms0 = W[:, keep], norms0[keep]
        self.deflated += int((~keep).sum())
        W /= norms0  # unit M-norm before orthogonalization; deflation is relative to it
        for _ in range(2):
            if self.V.shape[1]:
                W -= self.V @ (self.V.T @ (self.M @ W))
        Q = np.empty_like(W)
        m = 0
        for j in range(W.shape[1]):
            w = W[:, j]
            for _ in range(2):
                if m:
                    w = w - Q[:, :m] @ (Q[:, :m].T @ (self.M @ w))
            nrm = np.sqrt(max(w @ (self.M @ w), 0.0))
            if nrm <= self.deflation_tol:
                self.deflated += 1
                continue
            Q[:, m] = w / nrm
            m += 1
        return Q[:, :m]

    def extend(self) -> np.ndarray:
        """Add the next block of the next expansion point with directions left; return it (n x m, m may be 0)."""
        for _ in range(len(self._next)):
            k = self._point
            self._point = (self._point + 1) % len(self._next)
            W = self._next[k]
            if W is None or W.shape[1] == 0:
                continue
            Q = self._append(self._m_orthonormalize(W))
            self._next[k] = self._solvers[k](self.M @ Q) if Q.shape[1] else None
            return Q
        return np.zeros((self.K.shape[0], 0))

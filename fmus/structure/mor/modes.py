"""Undamped natural frequencies and mode shapes, K phi = w^2 M phi, of full and reduced models.

The full model's lowest modes come from ARPACK (scipy eigsh) in shift-invert mode about sigma = 0,
reusing the one sparse LU of K (the operator is K^-1 M); the reduced model's from a dense
symmetric-definite eigensolver. Modes are M-normalized, phi^T M phi = 1. Reduced modes are
paired with full modes by the modal assurance criterion in the M inner product,

    MAC(phi, V psi) = (phi^T M V psi)^2 / ((phi^T M phi) (psi^T V^T M V psi)),

with V the projection basis (x = V q), so that "the same mode" is compared, not merely the k-th.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .checks import factor_symmetric


def full_modes(model, n_modes: int = 20, solve=None, source: str = "full model"):
    """Lowest n_modes of a FullModel: (frequencies in Hz ascending, shapes n x n_modes).

    ``solve`` is an existing K^-1 (e.g. the reduction's factorization); otherwise K is factored.
    """
    K, M = sp.csc_matrix(model.K), sp.csr_matrix(model.M)
    n = K.shape[0]
    k = min(n_modes, n - 2)
    if solve is None:
        solve = factor_symmetric(K, "K", source, model, positive_definite=True).solve
    OPinv = spla.LinearOperator((n, n), matvec=solve, dtype=float)
    lam, phi = spla.eigsh(K, k=k, M=M, sigma=0.0, which="LM", OPinv=OPinv,
                          v0=np.ones(n) / np.sqrt(n), tol=1e-12)
    order = np.argsort(lam)
    lam, phi = lam[order], phi[:, order]
    phi /= np.sqrt(np.einsum("ij,ij->j", phi, M @ phi))
    return np.sqrt(np.maximum(lam, 0.0)) / (2 * np.pi), phi


def reduced_modes(model):
    """All modes of a ReducedModel: (frequencies in Hz ascending, shapes in q, M-normalized)."""
    K = model.K.toarray() if sp.issparse(model.K) else np.asarray(model.K)
    M = model.M.toarray() if sp.issparse(model.M) else np.asarray(model.M)
    lam, psi = sla.eigh(K, M)
    return np.sqrt(np.maximum(lam, 0.0)) / (2 * np.pi), psi


def match_modes(phi_full: np.ndarray, M, V: np.ndarray, psi: np.ndarray, Mr=None) -> tuple[np.ndarray, np.ndarray]:
    """For each full mode (column of phi_full) the index of the best reduced mode and its MAC.

    ``Mr`` is the projected mass V^T M V when known (the reduced model's M): computing it again
    would cost n q^2 flops and a second n x q array (7.6 GB for the 637k-DOF drive).
    """
    MP = sp.csr_matrix(M) @ phi_full
    P = (MP.T @ V) @ psi                              # phi^T M V psi, modes x q
    nf = np.einsum("ij,ij->j", phi_full, MP)
    if Mr is None:
        Mr = V.T @ (sp.csr_matrix(M) @ V)
    Mr = Mr.toarray() if sp.issparse(Mr) else np.asarray(Mr)
    nr = np.einsum("ij,ij->j", psi, Mr @ psi)
    mac = P**2 / (nf[:, None] * nr[None, :])
    best = np.argmax(mac, axis=1)
    return best, mac[np.arange(len(best)), best]

"""Port response of a (dense) reduced model on a frequency grid, exact, in modal coordinates.

    H(w) = (Cq + i w Cv) Z(w)^-1 B,   Z(w) = K - w^2 M + i w C     (w = 2 pi f in rad/s)

With the undamped modes K psi = M psi Lambda, psi^T M psi = I, and the modal damping matrix
Cm = psi^T C psi, split Cm = P + E with P diagonal:

* P = alpha I + beta Lambda when C = alpha M + beta K + C_np (Rayleigh coefficients known): then
  E = psi^T C_np psi has the rank of the non-proportional (bearing) damping, a few tens;
* P = diag(Cm) otherwise (E is then whatever couples the modes).

E = U diag(mu) U^T (its eigenvalues above ``rank_rtol`` of max |Cm|; the rest is round-off) and,
with the diagonal D(w) = Lambda - w^2 + i w P, the Sherman-Morrison-Woodbury identity

    Z_m^-1 = D^-1 - D^-1 U (diag(1 / (i w mu)) + U^T D^-1 U)^-1 U^T D^-1

gives the response at O(k r^2) per frequency (k modes, r = rank of E) instead of a dense
O(k^3) complex solve, and exactly: nothing is neglected. Keeping only the diagonal of Cm (the
"modal damping" estimate) is not exact, and on the drive it was wrong by far more than the
reduction's error: the bearings' damping couples the modes near the spindle and pivot
resonances (the estimate was off by a factor ~80 on weak cross-couplings, while the reduced
model itself agreed with the full one to 1e-3). When E has no low rank (r > k / 3) the
response is solved densely per frequency.

Mode acceleration: the static part Cq K^-1 B comes from a direct solve and the modal sum only
carries the dynamic rest, Cq psi (X(w) - Lambda^-1 psi^T B): for a weak cross-coupling the modal
sum of the static response cancels to a small value and loses digits (K of the drive has a
condition number of ~1e13), the direct solve does not.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg as sla

#: eigenvalues of E below this fraction of max |Cm| are round-off (E is then taken without them)
RANK_RTOL = 1e-11


def modal_response(K, C, M, B, Cq, Cv, w, rayleigh: tuple[float, float] | None = None,
                   rank_rtol: float = RANK_RTOL) -> np.ndarray:
    """H at the angular frequencies w (rad/s): complex array (len(w), outputs, inputs).

    K, C, M (k x k, symmetric, M and K positive definite), B (k x inputs), Cq, Cv (outputs x k);
    ``rayleigh`` = (alpha, beta) of the proportional part of C, if known (module docstring).
    """
    K, C, M = (np.asarray(A, float) for A in (K, C, M))
    B, Cq, Cv = (np.asarray(A, float) for A in (B, Cq, Cv))
    w = np.asarray(w, float)
    k = K.shape[0]
    if k == 0:
        return np.zeros((len(w), Cq.shape[0], B.shape[1]), complex)
    lam, psi = sla.eigh(K, M)
    Cm = psi.T @ C @ psi
    Cm = 0.5 * (Cm + Cm.T)
    P = rayleigh[0] + rayleigh[1] * lam if rayleigh is not None else np.diag(Cm).copy()
    E = Cm - np.diag(P)
    mu, U = sla.eigh(E)
    keep = np.abs(mu) > rank_rtol * max(np.abs(Cm).max(), 1e-300)
    mu, U = mu[keep], U[:, keep]
    R = psi.T @ B                                                  # (k, inputs)
    Lq, Lv = Cq @ psi, Cv @ psi                                    # (outputs, k)
    iw = 1j * w
    if 3 * mu.size > k:                                            # no low rank: dense solves
        X = np.stack([np.linalg.solve(np.diag(lam - wj * wj) + 1j * wj * Cm, R.astype(complex)) for wj in w])
    else:
        Dinv = 1.0 / (lam[None, :] - w[:, None] ** 2 + iw[:, None] * P[None, :])   # (f, k)
        X = Dinv[:, :, None] * R[None]                             # D^-1 R, (f, k, inputs)
        f = np.flatnonzero(w != 0.0)                               # at w = 0 there is no damping term
        if mu.size and f.size:
            Df = Dinv[f]
            UtDU = np.einsum("kr,fk,ks->frs", U, Df, U)            # U^T D^-1 U, (f, r, r)
            S = UtDU + np.einsum("f,rs->frs", 1.0 / iw[f], np.diag(1.0 / mu))
            Y = np.linalg.solve(S, np.einsum("kr,fki->fri", U, X[f]))  # S^-1 U^T D^-1 R
            X[f] -= Df[:, :, None] * np.einsum("kr,fri->fki", U, Y)
    # mode acceleration: the static part by a direct solve (accurate for weak cross-couplings,
    # where the modal sum cancels to a small value), the modal sum only for the dynamic rest
    Hs = Cq @ np.linalg.solve(K, B)
    X0 = R / lam[:, None]
    return (Hs[None] + np.einsum("ok,fki->foi", Lq, X - X0[None])
            + iw[:, None, None] * np.einsum("ok,fki->foi", Lv, X))

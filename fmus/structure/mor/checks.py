"""Checks of a full model before any long computation, and the one factorization of K it needs.

A structural model to reduce must have symmetric M, C, K; K positive definite (the structure is
held at its base, no rigid-body motion left) and M positive semi-definite with a positive
diagonal somewhere on every translational DOF (checked on the reduced basis, where M must be
positive definite). Definiteness of K is read off the pivots of a symmetric-mode LU
(P K P^T = L D L^T with diagonal pivoting): by Sylvester's law of inertia K is positive definite
exactly when every pivot d_i > 0, and the DOF of a non-positive pivot points at the problem
(an unconstrained or disconnected part of the structure).
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..full_model import FullModel
from ..reduced_model import INPUTS, OUTPUTS


class StructureModelError(ValueError):
    """A full structural model that cannot be reduced; the message names the matrix or port and the fix."""


def _dof_name(model: FullModel, dof: int) -> str:
    """'DOF i (node 12 UZ)' where the model's info knows the node and direction of DOF i."""
    info = model.info if model is not None else {}
    labels = info.get("dof_labels")
    if labels is not None and dof < len(labels):
        return f"DOF {dof} ({labels[dof]})"
    node, direction = info.get("dof_node"), info.get("dof_direction")
    if node is not None and direction is not None and dof < len(node):
        return f"DOF {dof} (node {node[dof]} {direction[dof]})"
    return f"DOF {dof}"


def check_symmetric(A, name: str, source: str, rtol: float = 1e-10) -> None:
    """Raise StructureModelError unless the sparse or dense A equals A^T to rtol of its largest entry."""
    A = sp.csr_matrix(A)
    if A.shape[0] != A.shape[1]:
        raise StructureModelError(f"{source}: {name} is not square, shape {A.shape}")
    if A.nnz and not np.all(np.isfinite(A.data)):
        raise StructureModelError(f"{source}: {name} contains NaN or infinite entries")
    scale = abs(A).max() if A.nnz else 0.0
    D = (A - A.T).tocoo()
    if D.nnz:
        k = int(np.argmax(np.abs(D.data)))
        if abs(D.data[k]) > rtol * scale:
            i, j = int(D.row[k]), int(D.col[k])
            raise StructureModelError(
                f"{source}: {name} is not symmetric ({name}[{i},{j}] = {A[i, j]:.6g} but "
                f"{name}[{j},{i}] = {A[j, i]:.6g}); export the full symmetric matrix, or both triangles")


def check_full_model(model: FullModel, source: str = "full model") -> None:
    """Shapes, finiteness, port names, symmetry of M, C, K and the sign of the diagonals."""
    n = model.n
    for name in ("M", "C", "K"):
        A = getattr(model, name)
        if A.shape != (n, n):
            raise StructureModelError(f"{source}: {name} has shape {A.shape}, expected ({n}, {n})")
        check_symmetric(A, name, source)
    for name in ("M", "K"):
        d = sp.csr_matrix(getattr(model, name)).diagonal()
        bad = np.flatnonzero(d < 0.0) if name == "M" else np.flatnonzero(d <= 0.0)
        if bad.size:
            i = int(bad[0])
            need = "non-negative" if name == "M" else "positive"
            raise StructureModelError(
                f"{source}: {name} has a diagonal entry {d[i]:.6g} at {_dof_name(model, i)}; a {need} "
                f"diagonal is needed ({bad.size} such DOFs)")
    if model.B.shape != (n, len(model.inputs)):
        raise StructureModelError(f"{source}: B has shape {model.B.shape}, expected ({n}, {len(model.inputs)})")
    for name in ("Cq", "Cv"):
        A = getattr(model, name)
        if A.shape != (len(model.outputs), n):
            raise StructureModelError(f"{source}: {name} has shape {A.shape}, expected ({len(model.outputs)}, {n})")
    for name in ("B", "Cq", "Cv"):
        if not np.all(np.isfinite(getattr(model, name))):
            raise StructureModelError(f"{source}: {name} contains NaN or infinite entries")
    missing = [p for p in INPUTS if p not in model.inputs] + [p for p in OUTPUTS if p not in model.outputs]
    if missing:
        raise StructureModelError(f"{source}: missing ports {missing}")
    if not np.any(model.B):
        raise StructureModelError(f"{source}: B is zero, no port loads the structure")


def solve_columns(lu, X: np.ndarray) -> np.ndarray:
    """lu.solve column by column: SuperLU's multiple right-hand-side path is many times slower."""
    X = np.asarray(X)
    if X.ndim == 1:
        return lu.solve(X)
    out = np.empty(X.shape, dtype=np.result_type(X.dtype, float))
    for j in range(X.shape[1]):
        out[:, j] = lu.solve(np.ascontiguousarray(X[:, j]))
    return out


def solve_refined(lu, A, X_rhs: np.ndarray, steps: int = 2) -> np.ndarray:
    """lu.solve with mixed-precision iterative refinement: residuals B - A X in extended
    precision (np.longdouble), corrections by the double-precision LU. For an ill-conditioned A
    (K of the drive: ~1e13) the plain solution is only good to ~1e-8 and refinement with
    double-precision residuals wanders at that level; extended residuals make it converge."""
    B = np.asarray(X_rhs, float)
    X = solve_columns(lu, B)
    A_ld = sp.csr_matrix(A).astype(np.longdouble)
    B_ld = B.astype(np.longdouble)
    for _ in range(steps):
        R = (B_ld - A_ld @ X.astype(np.longdouble)).astype(float)
        X = X + solve_columns(lu, R)
    return X


def factor_symmetric(A, name: str, source: str, model: FullModel | None = None,
                     positive_definite: bool = False):
    """Sparse LU of a symmetric A with diagonal pivoting (SuperLU symmetric mode), factored once.

    With positive_definite the pivots are checked (inertia); a non-positive one raises
    StructureModelError naming its DOF. Returns the scipy SuperLU object (use .solve).
    """
    A = sp.csc_matrix(A)
    try:
        lu = spla.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options=dict(SymmetricMode=True))
    except RuntimeError as exc:  # "Factor is exactly singular"
        raise StructureModelError(
            f"{source}: {name} is singular ({exc}); is the structure held at its base "
            f"(fixed screw DOFs) and is every part connected?") from None
    if positive_definite:
        d = lu.U.diagonal()
        # a pivot is compared with its own diagonal entry (pivots of different DOFs carry
        # different units): d_i <= 0, or d_i lost all but 1e-14 of K_ii to cancellation (singular).
        # Pivot j belongs to DOF order[j]: SuperLU factors Pr A Pc with Pc[i, perm_c[i]] = 1, so
        # column j of A Pc is column argsort(perm_c)[j] of A (not perm_c[j]: that mix-up compared
        # small rotational pivots with translational diagonals and refused the refine-2 drive)
        order = np.argsort(lu.perm_c)
        diag = A.diagonal()[order]
        bad = np.flatnonzero(d <= 1e-14 * np.abs(diag))
        if not np.array_equal(lu.perm_r, lu.perm_c) or bad.size:
            if bad.size:
                dof = int(order[bad[0]])
                where = f" (first non-positive pivot {d[bad[0]]:.3g} at {_dof_name(model, dof)})"
            else:
                where = " (needed off-diagonal pivoting)"
            raise StructureModelError(
                f"{source}: {name} is not positive definite{where}: {bad.size} non-positive pivots; "
                f"hold the structure at its base and check springs and materials for negative or zero stiffness")
    return lu

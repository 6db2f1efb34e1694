"""The definiteness check of K by the pivots of its symmetric-mode LU (mor.checks.factor_symmetric).

Reference: Sylvester's law of inertia on matrices whose definiteness is known by construction
(diagonally dominant with positive diagonal: positive definite; one negative diagonal entry in an
otherwise decoupled DOF: indefinite, at that DOF). The pivots must be compared with their own
DOF's diagonal: DOFs of very different stiffness (translations ~1e9 N/m, shell drilling
rotations ~1e-6 N m/rad) must not be mixed up by the fill-reducing permutation.
"""
from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from fmus.structure.mor.checks import StructureModelError, factor_symmetric


def stiff_and_soft(n=60, seed=0):
    """Positive definite: a ring of coupled DOFs with diagonals alternating 1e9 and 1e-6 (scaled
    couplings keep it diagonally dominant)."""
    rng = np.random.default_rng(seed)
    d = np.where(np.arange(n) % 2 == 0, 1e9, 1e-6) * rng.uniform(1.0, 2.0, n)
    i = np.arange(n)
    j = (i + 2) % n                               # couples DOFs of the same kind
    off = -0.2 * np.sqrt(d[i] * d[j])
    A = sp.coo_matrix((np.r_[d, off, off], (np.r_[i, i, j], np.r_[i, j, i])), shape=(n, n))
    return sp.csc_matrix(A)


def test_positive_definite_matrix_with_stiff_and_soft_dofs_passes():
    lu = factor_symmetric(stiff_and_soft(), "K", "test", positive_definite=True)
    assert np.all(lu.U.diagonal() > 0)


def test_indefinite_matrix_names_the_dof_of_the_bad_pivot():
    A = stiff_and_soft().tolil()
    k = 17                                         # a soft DOF; decouple it and make it negative
    A[k, :] = 0
    A[:, k] = 0
    A[k, k] = -1e-6
    with pytest.raises(StructureModelError, match=rf"not positive definite .*at DOF {k}\b"):
        factor_symmetric(sp.csc_matrix(A), "K", "test", positive_definite=True)

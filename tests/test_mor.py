"""Model order reduction: reduced against full model.

References (independent of the reduction): the full sparse model itself, solved directly:
port frequency responses by one sparse LU per frequency, eigenfrequencies by ARPACK shift-invert,
the static response by a sparse solve. Tolerances are the issue's: port FRFs within 1 % up to
20 kHz and 5 % up to 100 kHz, the lowest 20 eigenfrequencies within 0.5 %, the static response
exact to round-off, reduced matrices symmetric with M and K positive definite.
Here on the generated grillage (fast); the same checks on the FE drive are in test_mor_drive.py.
"""
from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from fmus.structure.full_model import FullModel
from fmus.structure.mor import (StructureModelError, frf_full, frf_reduced, frf_relative_error, full_modes,
                                match_modes, reduce_model, reduced_modes)
from fmus.structure.mor.grillage import grillage_model

FREQS = np.r_[0.0, np.linspace(500.0, 20e3, 14), np.linspace(25e3, 100e3, 12)]


def static_response(model):
    return model.Cq @ spla.spsolve(sp.csc_matrix(model.K), model.B)


def check_reduced_against_full(full, red, H_full, freqs, f_modes, phi, f_high=100e3):
    """The issue's acceptance checks (the 5 % band up to f_high); returns the measured errors."""
    H_red = frf_reduced(red, freqs)
    err = frf_relative_error(H_full, H_red)
    low, high = err[freqs <= 20e3].max(), err[freqs <= f_high].max()
    assert low < 0.01, f"FRF error {low:.3g} above 1 % up to 20 kHz"
    assert high < 0.05, f"FRF error {high:.3g} above 5 % up to {f_high:g} Hz"
    # static response exact: s = 0 expansion puts K^-1 B in the basis
    ys_full = static_response(full)
    ys_red = red.Cq @ np.linalg.solve(red.K, red.B)
    coupled = np.abs(ys_full) > 1e-12 * np.maximum(np.abs(ys_full).max(axis=0, keepdims=True),
                                                    np.abs(ys_full).max(axis=1, keepdims=True))
    rel = np.abs(ys_red - ys_full)[coupled] / np.abs(ys_full)[coupled]
    assert rel.max() < 1e-8, f"static response error {rel.max():.3g}"
    # symmetric, M and K positive definite
    for name in ("M", "C", "K"):
        A = getattr(red, name)
        assert np.abs(A - A.T).max() <= 1e-13 * np.abs(A).max(), name
    np.linalg.cholesky(red.M)
    np.linalg.cholesky(red.K)
    G = red.basis.T @ (full.M @ red.basis)
    assert np.abs(G - np.eye(red.n)).max() < 1e-10, "basis is not M-orthonormal"
    # the lowest modes: the reduced spectrum's lowest ones (Ritz values bound them from above),
    # and the same shapes (MAC) for modes 1 % apart from their neighbours (within a cluster of
    # close frequencies the shapes mix under any small perturbation, of either eigensolver)
    f_red, psi = reduced_modes(red)
    ferr = np.abs(f_red[:len(f_modes)] / f_modes - 1)
    assert ferr.max() < 0.005, f"eigenfrequency error {ferr.max():.3g}"
    best, mac = match_modes(phi, full.M, red.basis, psi)
    gaps = np.diff(f_modes) / f_modes[1:]
    isolated = np.r_[True, gaps > 1e-2] & np.r_[gaps > 1e-2, True]
    assert mac[isolated].min() > 0.99
    return dict(frf_20k=low, frf_100k=high, static=rel.max(), freq=ferr.max())


@pytest.fixture(scope="module")
def grillage():
    full = grillage_model(24, 18)
    H = frf_full(full, FREQS)
    f, phi = full_modes(full, 20)
    return full, H, f, phi


def test_grillage_reduction_meets_the_tolerances(grillage):
    """Reduction (s = 0) of the grillage against its direct solution.

    The target is 100 kHz here: the 1418-DOF grillage has ~400 modes below 200 kHz, so the
    default target would keep most of it; the drive test below uses the default.
    """
    full, H, f, phi = grillage
    red = reduce_model(full, f_target_hz=100e3)
    assert red.info["converged"]
    assert red.n < full.n / 2
    check_reduced_against_full(full, red, H, FREQS, f, phi)
    red.validate()


def test_multipoint_expansion_keeps_static_response_and_accuracy(grillage):
    """A second expansion point (20 kHz) still matches the static response and the tolerances."""
    full, H, f, phi = grillage
    red = reduce_model(full, f_target_hz=40e3, expansion_hz=(0.0, 20e3))
    assert red.info["converged"]
    check_reduced_against_full(full, red, H, FREQS, f, phi, f_high=40e3)


def test_size_follows_the_frequency_target(grillage):
    """A lower frequency target needs fewer DOFs; the low-frequency response stays within 1 %."""
    full, H, f, phi = grillage
    reds = [reduce_model(full, f_target_hz=ft) for ft in (10e3, 20e3, 40e3)]
    assert reds[0].n < reds[1].n < reds[2].n
    err = frf_relative_error(H, frf_reduced(reds[0], FREQS))
    assert err[FREQS <= 10e3].max() < 0.01


def test_dependent_inputs_are_deflated():
    """Duplicated and combined load patterns are deflated; the basis stays M-orthonormal."""
    full = grillage_model(16, 12)
    B = full.B.copy()
    B[:, 4] = 2.0 * B[:, 3] - B[:, 0]              # a dependent column
    dup = FullModel(M=full.M, C=full.C, K=full.K, B=B, Cq=full.Cq, Cv=full.Cv)
    red = reduce_model(dup, f_target_hz=20e3)
    assert red.n < dup.n / 2
    assert red.info["deflated"] > 0
    G = red.basis.T @ (full.M @ red.basis)
    assert np.abs(G - np.eye(red.n)).max() < 1e-10


# ---------------------------------------------------------------- bad input


def _with(full, **kw):
    d = dict(M=full.M, C=full.C, K=full.K, B=full.B, Cq=full.Cq, Cv=full.Cv, info=full.info)
    d.update(kw)
    return FullModel(**d)


def test_unsymmetric_stiffness_is_rejected():
    full = grillage_model(6, 5)
    K = full.K.tolil()
    K[0, 5] += 1e3
    with pytest.raises(StructureModelError, match=r"K is not symmetric \(K\[0,5\]"):
        reduce_model(_with(full, K=K.tocsr()))


def test_indefinite_stiffness_is_rejected_naming_the_dof():
    """A negative spring makes K indefinite: the error names the first non-positive pivot's DOF."""
    full = grillage_model(6, 5)
    n = full.n
    K = full.K + sp.csr_matrix(([-1e9], ([n - 1], [n - 1])), shape=(n, n))
    with pytest.raises(StructureModelError, match=r"K (is not positive definite|has a diagonal entry).*node 10003 UZ"):
        reduce_model(_with(full, K=K))
    # indefinite with a positive diagonal: a pair of DOFs coupled too strongly
    K = full.K.tolil()
    a, b = n - 2, n - 1
    K[a, b] = K[b, a] = 2.0 * np.sqrt(K[a, a] * K[b, b])
    with pytest.raises(StructureModelError, match=r"K is not positive definite .*pivot"):
        reduce_model(_with(full, K=K.tocsr()))


def test_negative_mass_and_bad_shapes_are_rejected():
    full = grillage_model(6, 5)
    M = full.M.tolil()
    M[2, 2] = -1.0
    with pytest.raises(StructureModelError, match="M has a diagonal entry -1"):
        reduce_model(_with(full, M=M.tocsr()))
    with pytest.raises(StructureModelError, match=r"B has shape"):
        reduce_model(_with(full, B=full.B[:, :4]))
    with pytest.raises(StructureModelError, match="frequency target must be positive"):
        reduce_model(full, f_target_hz=-1.0)
    with pytest.raises(StructureModelError, match="must start with 0"):
        reduce_model(full, expansion_hz=(1e3,))

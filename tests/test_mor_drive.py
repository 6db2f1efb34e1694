"""The reduced FE drive against the full FE drive (issue 5, item 4), on the real model.

Reference, independent of the reduction: the full sparse drive model (fmus.structure.fe) solved
directly, no modal truncation: port frequency responses by one complex sparse LU of
K - w^2 M + i w C per frequency (backward error checked), eigenfrequencies by ARPACK
shift-invert, the static response by a sparse LU with one step of iterative refinement
(fmus.structure.mor.verify). Tolerances are the issue's: port FRFs within 1 % up to 20 kHz and
5 % up to 100 kHz (pointwise relative error per port pair, floored at 1e-3 of the pair's peak in
the band, i.e. in anti-resonance notches deeper than 60 dB), the lowest 20 eigenfrequencies
within 0.5 %, the static response to 1e-8 (entries above 1e-3 of their row's and column's
scale), reduced M, C, K symmetric with M and K positive definite.

The default suite checks the rigid-base drive (~15k DOF) at a handful of frequencies, including
those where the reduction without the bearings' damping patterns was 5 % off (3.3 kHz, 11.4 kHz);
the full band (120 log-spaced frequencies, 10 Hz ... 100 kHz) on both variants is `slow`.
"""
from __future__ import annotations

import numpy as np
import pytest

from fmus.structure.mor.verify import EIGEN_TOLERANCE, FRF_TOLERANCES, STATIC_TOLERANCE, verify_reduction

fe = pytest.importorskip("fmus.structure.fe")

FEW_FREQS = np.array([0.0, 100.0, 1350.0, 3260.0, 5670.0, 11357.0, 19792.0, 50e3, 100e3])
FULL_BAND = np.r_[0.0, np.geomspace(10.0, 100e3, 120)]


def assert_meets_issue(report):
    for band in report["frf"]:
        tol = FRF_TOLERANCES[band["band_hz"]]
        worst = band["worst_pairs"][0]
        assert band["max_error"] < tol, (
            f"FRF error {band['max_error']:.3g} up to {band['band_hz']:g} Hz ({worst['output']} / {worst['input']} "
            f"at {worst['frequency_hz']:.0f} Hz)")
    assert report["full_frf"]["max_backward_error"] < 1e-10
    assert report["eigen"]["max_abs_rel_error"] < EIGEN_TOLERANCE
    assert report["static_error"]["error"] < STATIC_TOLERANCE
    m = report["matrices"]
    assert m["M_positive_definite"] and m["K_positive_definite"]
    assert max(m["M_asymmetry"], m["C_asymmetry"], m["K_asymmetry"]) <= 1e-13


@pytest.fixture(scope="module")
def rigid_pair(tmp_path_factory):
    """The rigid drive and its reduced model from the library (a fresh cache: reduced here)."""
    from fmus.structure.library import reduced_model
    mp = pytest.MonkeyPatch()
    mp.setenv("HDDSHOCK_CACHE", str(tmp_path_factory.mktemp("cache")))
    try:
        red = reduced_model("rigid")
    finally:
        mp.undo()
    return fe.build_drive("rigid"), red


def test_the_reduced_static_response_is_the_full_one_to_round_off(rigid_pair):
    """The reduced K_r = V^T K V takes K V in extended precision (reduce.stiffness_projection): the
    reduced static response is within 1e-10 of the full one refined in extended precision (6e-12
    measured). With the double-precision product it was 8.4e-9 on this drive and 3.5e-8 on the
    aluminium one with the 30 um load beam, beyond issue 5's 1e-8."""
    from fmus.structure.mor.verify import static_error

    full, red = rigid_pair
    assert static_error(full, red)["error"] < 1e-10


def test_rigid_drive_reduction_at_a_few_frequencies(rigid_pair):
    """Rigid-base drive, default reduction (200 kHz target): the issue's checks at 9 frequencies."""
    full, red = rigid_pair
    report, _, _ = verify_reduction(full, red, FEW_FREQS)
    assert_meets_issue(report)
    assert red.n < 1000 and red.info["converged"]
    assert red.info["damping_patterns"] > 0


def test_reduced_model_keeps_the_bearing_damping(rigid_pair):
    """The FDB journal bearings' damping is not proportional; without its load patterns in the
    Krylov start block the same reduction misses the spindle modes by percents (the reference
    is again the full model's FRF), with them it is within 1e-4."""
    from fmus.structure.mor import frf_full, frf_pair_errors, frf_reduced, reduce_model
    full, red = rigid_pair
    f = np.array([3260.0, 11357.0])
    H = frf_full(full, f)
    plain = reduce_model(full, include_damping=False)
    err_plain = frf_pair_errors(H, frf_reduced(plain, f), floor=1e-2).max()
    err = frf_pair_errors(H, frf_reduced(red, f), floor=1e-2).max()
    assert err_plain > 0.01 > 1e-4 > err


@pytest.mark.slow
@pytest.mark.parametrize("variant", ["rigid", "aluminum"])
def test_drive_reduction_full_band(variant, tmp_path, monkeypatch):
    """Both variants, default reduction from the library, on 120 log-spaced frequencies from 10 Hz
    to 100 kHz plus f = 0 (the grid of benchmarks/verify_drive_reduction.py); aluminum: 73k DOF,
    ~3.5 s per frequency for the full model, ~5 min for the reduction, ~13 min in all."""
    from fmus.structure.library import reduced_model
    monkeypatch.setenv("HDDSHOCK_CACHE", str(tmp_path))
    red = reduced_model(variant)
    full = fe.build_drive(variant)
    report, _, _ = verify_reduction(full, red, FULL_BAND)
    print(variant, red.n, "DOF", [(b["band_hz"], b["max_error"]) for b in report["frf"]],
          report["eigen"]["max_abs_rel_error"], report["static_error"], report["timing"])
    assert_meets_issue(report)

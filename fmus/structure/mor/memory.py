"""Memory of a Krylov reduction: estimated before it starts, measured after the factorization.

A reduction of an n-DOF model holds, besides the model itself,

* the sparse LU of K (SuperLU, symmetric mode, MMD ordering of K + K^T): its entries grow like
  n^FACTOR_EXPONENT on the drive's shell meshes (a power law through the measured factors of
  refine 1 to 3, docs/mor.md: 31.4 M entries at 73k DOFs, 521 M at 637k), FACTOR_BYTES_PER_ENTRY
  resident bytes each (values, indices and SuperLU's supernode bookkeeping: the resident memory
  after the factorization less that before, per entry), and while it is being computed a little
  more (FACTOR_PEAK_RATIO: SuperLU's work arrays and the copy of U the pivot check reads);
* the basis V, 8 n bytes per column (float64), written column by column into a buffer that the
  allocator maps lazily (only written columns become resident);
* transients of the start block (its mixed-precision refinement: K in long double, the
  n x p block three times).

:func:`basis_capacity` turns the memory left after the factorization into the largest basis that
fits; :func:`check_fits` raises :class:`ReductionMemoryError` before any long computation when
not even the factor and a minimal basis would fit.
"""
from __future__ import annotations

import os

from ..fe.parameters import available_memory_bytes as available_bytes  # MemAvailable, 8 GiB where unknown
from .checks import StructureModelError

#: the sparse LU of K: FACTOR_REF_ENTRIES at FACTOR_REF_DOF DOFs, growing like n^FACTOR_EXPONENT
#: (measured on the drive: 31.35 M, 79.6 M, 171.9 M and 521.1 M entries at 73,365, 162,207,
#: 283,665 and 636,651 DOFs; the power law through the first and the last is within +6 % of the
#: others)
FACTOR_REF_DOF = 73_365
FACTOR_REF_ENTRIES = 31.35e6
FACTOR_EXPONENT = 1.30
#: resident bytes per LU entry after the factorization (measured: 21.3 at refine 1, 20.6 at 1.5,
#: 17.6 at 3; the largest is used)
FACTOR_BYTES_PER_ENTRY = 21.5
#: resident peak during the factorization relative to the final factor (measured: 1.02 at refine 1.5)
FACTOR_PEAK_RATIO = 1.1
#: the memory the reduction may use is this fraction of what the system has available
AVAILABLE_FRACTION = 0.9


class ReductionMemoryError(StructureModelError):
    """A reduction that would not fit in the memory available; the message says how much it needs."""


def resident_bytes() -> int:
    """Resident set size of this process now (bytes), from /proc/self/statm; 0 where unknown."""
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return 0


def default_limit_bytes() -> float:
    """The total this process may hold: its resident memory plus AVAILABLE_FRACTION of what is available."""
    return resident_bytes() + AVAILABLE_FRACTION * available_bytes()


def factor_bytes_estimate(n: int) -> float:
    """Resident bytes of the sparse LU of K for an n-DOF shell model (module docstring)."""
    return FACTOR_BYTES_PER_ENTRY * FACTOR_REF_ENTRIES * (max(n, 1) / FACTOR_REF_DOF) ** FACTOR_EXPONENT


def basis_bytes(n: int, columns: int) -> float:
    return 8.0 * n * columns


def gib(x: float) -> str:
    return f"{x / 2**30:.1f} GiB"


def check_fits(n: int, min_columns: int, limit_bytes: float, source: str, what: str = "the reduction",
               extra_bytes: float = 0.0) -> dict:
    """Raise ReductionMemoryError unless the LU of K (while it is computed and after) and a basis
    of ``min_columns`` fit in ``limit_bytes`` on top of what this process holds now (plus
    ``extra_bytes``, e.g. a model still to be built); returns the estimate (bytes) for the record."""
    now = resident_bytes() + extra_bytes
    factor = factor_bytes_estimate(n)
    basis = basis_bytes(n, min_columns)
    need = now + max(FACTOR_PEAK_RATIO * factor, factor + basis)
    if need > limit_bytes:
        raise ReductionMemoryError(
            f"{source}: {what} of {n:,} DOFs needs about {gib(need)} (the LU of K ~{gib(factor)}, "
            f"{gib(FACTOR_PEAK_RATIO * factor)} while it is computed; a basis of {min_columns} columns "
            f"{gib(basis)}; the model and this process {gib(now)}), more than the {gib(limit_bytes)} it may use; "
            f"use a coarser model (smaller refine) or a machine with more memory")
    return dict(resident=now, factor=factor, basis=basis, need=need, limit=limit_bytes)


def basis_capacity(n: int, max_columns: int, limit_bytes: float, reserve_bytes: float = 0.0) -> int:
    """The largest basis (columns, at most max_columns) that fits in limit_bytes after what this
    process holds now and ``reserve_bytes`` for transients."""
    room = limit_bytes - resident_bytes() - reserve_bytes
    return int(max(0, min(max_columns, room // (8.0 * n))))

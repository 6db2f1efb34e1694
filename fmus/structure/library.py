"""The library of reduced structure models: build, reduce, compare modes, and cache on disk.

``reduced_model(variant, refine, ...)`` builds the finite element drive (:mod:`.fe`), reduces it
(:mod:`.mor`) and returns the ReducedModel the Structure FMU loads. The result is cached as a
``.npz`` in ``$HDDSHOCK_CACHE`` (default ``~/.cache/hddshock``) under a key that hashes every
input (variant, refinement, parameters, reduction options) and the code version (the package
version and the source text of ``fmus/structure``), so a change of either rebuilds it.

``info`` of the returned model carries: variant, refine, full_dof, reduced_dof, frequencies_hz
(the lowest n_modes of the full model), reduced_frequencies_hz (the same modes in the reduced
model, paired by MAC; null for a mode the ports neither excite nor observe), mode_mac,
build_time_s, reduction_time_s, modes_time_s, cache_key.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import time
from pathlib import Path

import numpy as np

from .reduced_model import ReducedModel

#: a reduced mode pairs with a full one when their MAC reaches this value
MAC_PAIRED = 0.9
#: the basis (columns) planned for when checking that a drive fits in memory before building it:
#: the aluminum drive's reduced size at the default 200 kHz target is 828 (refine 1), 897 (1.5)
#: and 897 (3) DOF (docs/mor.md); a higher target is planned for proportionally more
PLANNED_BASIS_COLUMNS = 1000
_CODE_VERSION = None


def cache_dir() -> Path:
    """$HDDSHOCK_CACHE, or ~/.cache/hddshock."""
    return Path(os.environ.get("HDDSHOCK_CACHE") or Path.home() / ".cache" / "hddshock")


#: folders and files of fmus/structure whose source is part of the cache key
MODEL_SOURCES = ("fe", "mor", "importers", "library.py", "reduced_model.py")


def code_version() -> str:
    """Hash of the package version and of the sources that shape a reduced model: the FE drive,
    the MOR, the importers, this module and the model format (not the FMU's integrator or slave,
    so a change there does not re-reduce the drive)."""
    global _CODE_VERSION
    if _CODE_VERSION is None:
        from importlib.metadata import PackageNotFoundError, version
        try:
            v = version("hddshock")
        except PackageNotFoundError:
            v = "unknown"
        h = hashlib.sha256(v.encode())
        root = Path(__file__).resolve().parent
        for path in sorted(p for p in root.rglob("*.py") if p.parent.name in MODEL_SOURCES or p.name in MODEL_SOURCES):
            h.update(str(path.relative_to(root)).encode())
            h.update(path.read_bytes())
        _CODE_VERSION = h.hexdigest()[:16]
    return _CODE_VERSION


def cache_key(payload: dict) -> str:
    """sha256 of the JSON of the inputs and the code version."""
    text = json.dumps(dict(payload, code=code_version()), sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def file_digest(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _params_payload(params):
    if params is None:
        return None
    if dataclasses.is_dataclass(params):
        return dataclasses.asdict(params)
    return dict(params)


def reduce_with_modes(full, f_target_hz: float = 200e3, expansion_hz=(0.0,), tol: float = 1e-3,
                      n_modes: int = 20, progress: bool = False, source: str = "full model",
                      rtol: float = 5e-2) -> ReducedModel:
    """Reduce a FullModel and record its lowest n_modes beside the reduced model's paired modes."""
    from .mor import full_modes, match_modes, reduce_model, reduced_modes

    red = reduce_model(full, f_target_hz=f_target_hz, expansion_hz=expansion_hz, tol=tol, rtol=rtol,
                       progress=progress, source=source)
    t0 = time.perf_counter()
    f_full, phi = full_modes(full, n_modes, solve=red.solve_K, source=source)
    f_red, psi = reduced_modes(red)
    best, mac = match_modes(phi, full.M, red.basis, psi, Mr=red.M)
    red.info.update(
        frequencies_hz=f_full.tolist(),
        reduced_frequencies_hz=[float(f_red[b]) if m >= MAC_PAIRED else None for b, m in zip(best, mac)],
        mode_mac=mac.tolist(),
        modes_time_s=time.perf_counter() - t0,
    )
    return red


def _cached(key: str, label: str, make, use_cache: bool) -> ReducedModel:
    path = cache_dir() / f"structure-{label}-{key}.npz"
    if use_cache and path.is_file():
        model = ReducedModel.load(path)
        model.info["cache_file"] = str(path)
        model.info["cached"] = True
        return model
    model = make()
    model.info.update(cache_key=key, cache_file=str(path), cached=False)
    if use_cache:
        tmp = path.with_suffix(f".{os.getpid()}.tmp.npz")
        model.save(tmp)
        os.replace(tmp, path)  # atomic: a concurrent reader sees the old file or the new one
    return model


def check_drive_fits(variant: str, refine: float, params=None, f_target_hz: float = 200e3) -> dict:
    """Raise ModelSizeError (a ValueError) before anything is built when building and reducing the
    drive would not fit in memory: the model (build peak), the LU of K and a basis of
    PLANNED_BASIS_COLUMNS (scaled with the frequency target), by :mod:`.mor.memory`'s estimates."""
    from .fe import plan_drive
    from .fe.drive import ModelSizeError
    from .mor.memory import ReductionMemoryError, check_fits, default_limit_bytes

    plan = plan_drive(variant, refine, params)
    columns = int(np.ceil(PLANNED_BASIS_COLUMNS * max(1.0, f_target_hz / 200e3)))
    try:
        return check_fits(int(plan["full_dof"]), columns, default_limit_bytes(),
                          f"drive ({variant}, refine = {refine:g})", "building and reducing the model",
                          extra_bytes=float(plan["memory_bytes"]))
    except ReductionMemoryError as exc:
        raise ModelSizeError(str(exc)) from None


def reduced_model(variant: str = "aluminum", refine: float = 1, params=None, f_target_hz: float = 200e3,
                  expansion_hz=(0.0,), tol: float = 1e-3, n_modes: int = 20, use_cache: bool = True,
                  progress: bool = False, rtol: float = 5e-2) -> ReducedModel:
    """The reduced FE drive model (built, reduced and cached; see the module docstring)."""
    from .fe import build_drive

    payload = dict(kind="drive", variant=variant, refine=refine, params=_params_payload(params),
                   f_target_hz=f_target_hz, expansion_hz=list(expansion_hz), tol=tol, rtol=rtol, n_modes=n_modes)
    key = cache_key(payload)

    def make():
        check_drive_fits(variant, refine, params, f_target_hz)
        t0 = time.perf_counter()
        full = build_drive(variant=variant, refine=refine, params=params, progress=progress)
        build_time = time.perf_counter() - t0
        red = reduce_with_modes(full, f_target_hz, expansion_hz, tol, n_modes, progress, f"drive ({variant})", rtol)
        summary = full.info.get("summary", {}) if isinstance(full.info.get("summary"), dict) else {}
        red.info.update({k: v for k, v in summary.items() if k not in red.info})
        red.info.update(variant=variant, refine=refine, build_time_s=build_time)
        return red

    return _cached(key, f"{variant}-r{refine:g}", make, use_cache)


def imported_reduced_model(stiffness, mass, ports, damping=None, mapping=None, f_target_hz: float = 200e3,
                           expansion_hz=(0.0,), tol: float = 1e-3, n_modes: int = 20, use_cache: bool = True,
                           progress: bool = False, rtol: float = 5e-2) -> ReducedModel:
    """A reduced model from exported matrices (see :mod:`.importers`), cached by the files' contents."""
    from .importers import ImportFormatError, import_model, read_ports

    files = dict(stiffness=stiffness, mass=mass, damping=damping, ports=ports)
    spec = read_ports(ports)
    files["mapping"] = mapping or spec.mapping
    digests = {}
    for name, path in files.items():
        if path is None:
            continue
        if not Path(path).is_file():
            raise ImportFormatError(path, f"{name} file not found")
        digests[name] = file_digest(path)
    payload = dict(kind="import", files=digests, f_target_hz=f_target_hz, expansion_hz=list(expansion_hz),
                   tol=tol, rtol=rtol, n_modes=n_modes)
    key = cache_key(payload)

    def make():
        t0 = time.perf_counter()
        full = import_model(stiffness, mass, spec, damping=damping, mapping=mapping)
        build_time = time.perf_counter() - t0
        red = reduce_with_modes(full, f_target_hz, expansion_hz, tol, n_modes, progress, f"import of {stiffness}", rtol)
        red.info.update(variant="imported", build_time_s=build_time,
                        **{k: str(v) for k, v in files.items() if v is not None})
        return red

    return _cached(key, "imported", make, use_cache)

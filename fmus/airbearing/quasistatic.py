"""Quasi-static nonlinear air bearing: steady Reynolds loads tabulated over attitudes and splined.

The bearing load is a memoryless function of the attitude a = (h, pitch, roll) (docs/interface.md:
h at the trailing-edge centre, loads about it):

    (F, Mp, Mr)(a) = L_air(a) + L_hdi(a),

- ``L_air`` is the air bearing load of the **steady** generalized Reynolds equation (reynolds.
  dynamic.FilmBearing: the film spacing floored at ``min_film`` so the solve never fails in
  contact) at that attitude. Each solve costs ~50 ms, so it is tabulated once on a tensor grid
  of attitudes (:func:`build_table`, cached on disk) and interpolated;
- ``L_hdi`` is the asperity contact plus intermolecular load (reynolds.hdi.HdiModel on the
  sub-cells of the same grid). It is a closed-form sum over the ABS samples (0.15 ms per call
  when flying, a few ms in contact), so it is evaluated exactly at every call instead of being
  tabulated: the contact pressure rises by orders of magnitude within a nanometre, which no
  spline on a practical grid follows, while the air load is smooth.

The squeeze film (the load's dependence on the attitude rates) is neglected: the model is right
for shocks much slower than the bearing's own dynamics (the air bearing resonances, ~100 kHz,
and the squeeze time constant C/K ~ 1e-6 s for the default slider), which is the paper's
"decoupled" model class.

Table axes. The flying height enters through

    u = h_s / (h + h_s)        (h_s = ``h_scale``, 20 nm by default),

which maps h in [h_min, inf) onto u in (0, u_max]: nodes uniform in u are dense near contact
(0.9 nm apart at h = 0 for the defaults) and sparse at lift-off heights (1.9 um apart at 1 um),
where the load varies slowly, and the node u = 0 (h = inf) carries L_air = 0 exactly, so the
load goes to zero smoothly as the slider lifts off. The pitch enters through

    v = asinh(pitch / p_s)     (p_s = ``pitch_scale``, 30 urad by default),

nodes uniform in v: 6 urad apart at zero pitch, where the leading edge nears the disk and the
load changes fastest (its scale is h / L ~ 12 urad), 20 urad at the static ~100 urad and 80 urad at
400 urad. Roll nodes are uniform.

Interpolation: tensor-product cubic B-spline interpolation (not-a-knot ends; scipy.interpolate.
make_interp_spline along each axis, evaluated with scipy.interpolate.NdBSpline). Chosen over
RegularGridInterpolator's linear mode because the load must be C^2 smooth for the coupling
iteration and the stiffness outputs (a piecewise-linear table has a stiffness that jumps at every
node, and its error is second order in the node spacing against the cubic's fourth), and over its
"cubic" mode because NdBSpline evaluates precomputed coefficients (a local 4 x 4 x 4 stencil,
~10 us per call) where RegularGridInterpolator refits splines at every call. Its
derivatives give the stiffness

    K = -d(F, Mp, Mr)/d(h, pitch, roll) = -(dL_air/du du/dh, dL_air/dv dv/dpitch, dL_air/droll) + K_hdi,
    du/dh = -u^2 / h_s,   dv/dpitch = 1 / (p_s cosh v).

Outside the table's pitch and roll range, and below h_min, the air part is held at the value on
the table's boundary (the attitude is clipped to the box; ``outside`` reports it); the HDI part
is always exact, so contact still pushes back.

Static attitude: Newton's method on (F, Mp, Mr)(a) = targets with the spline's analytic
Jacobian (:meth:`QuasiStaticBearing.static_attitude`); it carries the gram load exactly in this
model and lies within the interpolation error of the Reynolds static attitude.

Cache: tables are stored as .npz under ``$HDDSHOCK_CACHE/bearing_tables`` (default
~/.cache/hddshock) under a key hashing every input (design, operating conditions, grid, flow
factor, contact and intermolecular parameters, film floor, axes), the source code of the Reynolds
solver and ``TABLE_FORMAT``.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
from scipy.interpolate import NdBSpline, make_interp_spline

from .reynolds import DEFAULT_DESIGN, DEFAULT_FLOW_FACTOR, Attitude, OperatingConditions, load_design
from .reynolds.design import SliderDesign
from .reynolds.dynamic import MIN_FILM, FilmBearing
from .reynolds.reynolds import SCHEMES, ConvergenceError
from .reynolds.hdi import GreenwoodWilliamson, HdiLoads, HdiModel, Intermolecular

#: Reynolds grid of the table: the ReynoldsBearing FMU's default (reynolds_slave.FMU_GRID), so the
#: two bearings share their static attitude to the interpolation error
TABLE_GRID = (101, 81)
#: bump when the meaning of a stored table changes (build_table or the table layout); the solver's own
#: source code is part of the key already
TABLE_FORMAT = 1
_SCALE = np.array([1e-9, 1e-6, 1e-6])     # Newton unknowns in nm, urad, urad


class TableError(ValueError):
    """A table or table parameter that cannot be used (the message names it and the fix)."""


def cache_dir() -> Path:
    """Where tables are cached: $HDDSHOCK_CACHE/bearing_tables (default ~/.cache/hddshock)."""
    return Path(os.environ.get("HDDSHOCK_CACHE") or Path.home() / ".cache" / "hddshock") / "bearing_tables"


def _source_digest() -> str:
    here = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted((here / "reynolds").glob("*.py")):
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


#: read at import (a host may delete the folder an FMU was unpacked to while the module stays loaded)
SOURCE_DIGEST = _source_digest()


@dataclass(frozen=True)
class TableAxes:
    """The attitude grid of the table (SI: m, rad).

    h nodes are uniform in u = h_scale / (h + h_scale) from u = 0 (h = inf) to u(h_min), ``n_h``
    nodes in all; pitch nodes are uniform in v = asinh(pitch / pitch_scale) over the pitch range,
    roll nodes uniform over theirs.
    """

    h_min: float = -1e-9
    h_scale: float = 20e-9
    n_h: int = 24
    pitch_min: float = -50e-6
    pitch_max: float = 450e-6
    n_pitch: int = 25
    roll_min: float = -90e-6
    roll_max: float = 90e-6
    n_roll: int = 7
    pitch_scale: float = 30e-6

    def __post_init__(self):
        def bad(name, value, fix):
            raise TableError(f"table.{name} = {value!r}: {fix}")

        for name in ("h_min", "h_scale", "pitch_min", "pitch_max", "roll_min", "roll_max", "pitch_scale"):
            if not math.isfinite(getattr(self, name)):
                bad(name, getattr(self, name), "must be a finite number (m or rad)")
        if not self.h_scale > 0:
            bad("h_scale", self.h_scale, "give a positive spacing scale in m (~2x the flying height)")
        if not self.pitch_scale > 0:
            bad("pitch_scale", self.pitch_scale, "give a positive pitch scale in rad (~3x flying height / length)")
        if not -self.h_scale < self.h_min < 5 * self.h_scale:
            bad("h_min", self.h_min, f"give the lowest tabulated flying height in m, between -h_scale and 5 h_scale "
                f"({-self.h_scale:.3g} .. {5 * self.h_scale:.3g})")
        for name, lo, hi in (("pitch", self.pitch_min, self.pitch_max), ("roll", self.roll_min, self.roll_max)):
            if not lo < hi:
                bad(f"{name}_max", hi, f"must exceed table.{name}_min = {lo!r} rad")
        for name, least in (("n_h", 4), ("n_pitch", 2), ("n_roll", 2)):
            n = getattr(self, name)
            if not (isinstance(n, (int, np.integer)) and n >= least):
                bad(name, n, f"give at least {least} nodes")

    @property
    def u_max(self) -> float:
        return self.h_scale / (self.h_min + self.h_scale)

    def u_nodes(self) -> np.ndarray:
        return np.linspace(0.0, self.u_max, self.n_h)

    def h_of_u(self, u: np.ndarray) -> np.ndarray:
        """h = h_s (1/u - 1) (inf at u = 0)."""
        u = np.asarray(u, float)
        with np.errstate(divide="ignore"):
            return np.where(u > 0, self.h_scale * (1.0 / np.where(u > 0, u, 1.0) - 1.0), np.inf)

    def u_of_h(self, h: float) -> float:
        return self.h_scale / (h + self.h_scale)

    def v_of_pitch(self, pitch):
        """v = asinh(pitch / pitch_scale)."""
        return np.arcsinh(np.asarray(pitch, float) / self.pitch_scale)

    def v_nodes(self) -> np.ndarray:
        return np.linspace(self.v_of_pitch(self.pitch_min), self.v_of_pitch(self.pitch_max), self.n_pitch)

    def pitch_nodes(self) -> np.ndarray:
        return self.pitch_scale * np.sinh(self.v_nodes())

    def roll_nodes(self) -> np.ndarray:
        return np.linspace(self.roll_min, self.roll_max, self.n_roll)


@dataclass(frozen=True)
class BearingSetup:
    """Everything that defines the steady bearing being tabulated (SI)."""

    design: SliderDesign = field(default_factory=lambda: load_design(DEFAULT_DESIGN))
    conditions: OperatingConditions = OperatingConditions()
    grid: tuple[int, int] = TABLE_GRID
    slip: str = DEFAULT_FLOW_FACTOR
    contact: GreenwoodWilliamson = GreenwoodWilliamson()
    intermolecular: Intermolecular = Intermolecular()
    min_film: float = MIN_FILM
    scheme: str = SCHEMES[0]

    def record(self) -> dict:
        """JSON-able description of every input (the cache key's content)."""
        design = {k: v for k, v in dataclasses.asdict(self.design).items() if k != "source"}   # not the file's path
        return {"design": design, "conditions": dataclasses.asdict(self.conditions),
                "grid": list(self.grid), "slip": self.slip, "contact": dataclasses.asdict(self.contact),
                "intermolecular": dataclasses.asdict(self.intermolecular), "min_film": self.min_film,
                "scheme": self.scheme}

    def film_bearing(self) -> FilmBearing:
        return FilmBearing(self.design, self.conditions, grid=tuple(self.grid), slip=self.slip,
                           min_film=self.min_film, scheme=self.scheme)


def table_key(setup: BearingSetup, axes: TableAxes) -> str:
    """sha256 of the setup, the axes, the table format and the solver's source code."""
    data = {"format": TABLE_FORMAT, "code": SOURCE_DIGEST, "setup": setup.record(), "axes": dataclasses.asdict(axes)}
    text = json.dumps(data, sort_keys=True, default=lambda o: np.asarray(o).tolist())
    return hashlib.sha256(text.encode()).hexdigest()[:32]


@dataclass
class LoadTable:
    """Steady air bearing loads L_air on the nodes: ``air[i, j, k]`` = (F, Mp, Mr) at
    (u_i, pitch_j, roll_k) in N, N m, N m."""

    axes: TableAxes
    air: np.ndarray               # (n_h, n_pitch, n_roll, 3)
    key: str
    build_time: float = 0.0
    solves: int = 0

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.npz")
        np.savez(tmp, air=self.air, key=np.array(self.key), axes=np.array(json.dumps(dataclasses.asdict(self.axes))),
                 build_time=self.build_time, solves=self.solves, format=TABLE_FORMAT)
        os.replace(tmp, path)   # atomic: a concurrent reader sees the old file or the new one
        return path

    @classmethod
    def load(cls, path: str | Path) -> "LoadTable":
        try:
            with np.load(path) as data:
                if int(data["format"]) != TABLE_FORMAT:
                    raise TableError(f"{path}: table format {int(data['format'])}, expected {TABLE_FORMAT}; rebuild it")
                axes = TableAxes(**json.loads(str(data["axes"])))
                table = cls(axes, np.array(data["air"]), str(data["key"]), float(data["build_time"]),
                            int(data["solves"]))
        except (OSError, KeyError, ValueError) as exc:
            if isinstance(exc, TableError):
                raise
            raise TableError(f"{path}: not a readable bearing table ({exc}); delete it to rebuild") from None
        expected = (axes.n_h, axes.n_pitch, axes.n_roll, 3)
        if table.air.shape != expected:
            raise TableError(f"{path}: table shape {table.air.shape}, expected {expected}; delete it to rebuild")
        return table


def build_table(setup: BearingSetup, axes: TableAxes, progress: bool = False,
                log: Callable[[str], None] | None = None) -> LoadTable:
    """Solve the steady Reynolds equation at every node (u > 0) of ``axes`` (module docstring).

    For each (pitch, roll) the flying height is swept from the highest node down, each solve
    warm-started from the previous one (the pressure changes little from node to node; a solve
    that does not converge from there is repeated from ambient pressure).
    """
    t0 = time.perf_counter()
    bearing = setup.film_bearing()
    u, pitch, roll = axes.u_nodes(), axes.pitch_nodes(), axes.roll_nodes()
    h = axes.h_of_u(u)
    air = np.zeros((len(u), len(pitch), len(roll), 3))
    total = (len(u) - 1) * len(pitch) * len(roll)
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=total, desc="quasi-static bearing table", unit="solve", mininterval=0.5)
    if log is not None:
        log(f"building the quasi-static bearing table: {total} steady Reynolds solves on a {setup.grid[0]} x "
            f"{setup.grid[1]} grid (~{0.05 * total * np.prod(setup.grid) / 8181:.0f} s)")
    done = 0
    for j, p in enumerate(pitch):
        for k, r in enumerate(roll):
            P = np.ones(bearing.shape)        # ambient: the start at the highest node
            for i in range(1, len(u)):        # u_0 = 0 is h = inf: no load
                attitude = Attitude(float(h[i]), float(p), float(r))
                try:
                    sol = bearing.solve(attitude, P0=P)
                except ConvergenceError:      # warm start too far off: from ambient
                    sol = bearing.solve(attitude, P0=np.ones(bearing.shape))
                P = sol.P
                air[i, j, k] = sol.loads.as_array()
                done += 1
                if bar is not None:
                    bar.update()
    if bar is not None:
        bar.close()
    return LoadTable(axes, air, table_key(setup, axes), time.perf_counter() - t0, done)


def table_path(setup: BearingSetup, axes: TableAxes) -> Path:
    """The cache file of the table for (setup, axes)."""
    return cache_dir() / f"table-{table_key(setup, axes)}.npz"


def cached_table(setup: BearingSetup, axes: TableAxes, use_cache: bool = True, progress: bool = False,
                 log: Callable[[str], None] | None = None) -> LoadTable:
    """The table for (setup, axes): read from the cache, or built and written there."""
    path = table_path(setup, axes)
    key = table_key(setup, axes)
    if use_cache and path.is_file():
        try:
            table = LoadTable.load(path)
            if table.key == key:
                return table
        except TableError:
            pass    # unreadable entry: rebuild and overwrite it
    table = build_table(setup, axes, progress=progress, log=log)
    if use_cache:
        try:
            table.save(path)
        except OSError:
            pass    # a read-only cache only costs the build next time
    return table


class QuasiStaticBearing:
    """The memoryless bearing of one table and setup (module docstring); loads in SI."""

    def __init__(self, table: LoadTable, setup: BearingSetup, bearing: FilmBearing | None = None):
        if table.key != table_key(setup, table.axes):
            raise TableError("the table was built for other bearing parameters (design, operating conditions, grid, "
                             "contact, intermolecular or film floor) or other solver code; rebuild it for these")
        self.table, self.setup, self.axes = table, setup, table.axes
        bearing = bearing or setup.film_bearing()
        self.design = setup.design
        self.hdi = HdiModel(setup.design, bearing.cells, setup.contact, setup.intermolecular)
        self._nodes = (self.axes.u_nodes(), self.axes.v_nodes(), self.axes.roll_nodes())
        self._lo = np.array([n[0] for n in self._nodes])
        self._hi = np.array([n[-1] for n in self._nodes])
        self.spline = _tensor_spline(self._nodes, table.air)

    # ------------------------------------------------------------------ coordinates
    def coordinates(self, attitude) -> tuple[np.ndarray, np.ndarray]:
        """Table coordinates (u, v, roll) clipped to the table's box, and which axes were clipped."""
        h, p, r = (float(v) for v in attitude)
        below = h < self.axes.h_min
        x = np.array([self.axes.u_max if below else self.axes.u_of_h(h), float(self.axes.v_of_pitch(p)), r])
        clipped = (x < self._lo) | (x > self._hi)
        clipped[0] |= below
        return np.clip(x, self._lo, self._hi), clipped

    def outside(self, attitude) -> bool:
        """Whether the attitude lies outside the table (below h_min, or beyond the pitch or roll range)."""
        return bool(self.coordinates(attitude)[1].any())

    # ------------------------------------------------------------------ loads
    def air_loads(self, attitude) -> np.ndarray:
        x, _ = self.coordinates(attitude)
        return np.asarray(self.spline(x), float).reshape(3)

    def hdi_loads(self, attitude, stiffness: bool = False) -> HdiLoads:
        return self.hdi.loads(Attitude.from_array(attitude), stiffness=stiffness)

    def loads(self, attitude) -> np.ndarray:
        """(F, Mp, Mr) = L_air + L_hdi at attitude (h m, pitch rad, roll rad)."""
        return self.air_loads(attitude) + self.hdi_loads(attitude).total

    def air_stiffness(self, attitude) -> np.ndarray:
        """-dL_air/d(h, pitch, roll) (3x3; zero along an axis where the attitude is clipped)."""
        x, clipped = self.coordinates(attitude)
        K = np.empty((3, 3))
        for k, nu in enumerate(((1, 0, 0), (0, 1, 0), (0, 0, 1))):
            K[:, k] = -np.asarray(self.spline(x, nu=nu), float).reshape(3)
        K[:, 0] *= -x[0] ** 2 / self.axes.h_scale                     # du/dh
        K[:, 1] /= self.axes.pitch_scale * math.cosh(x[1])             # dv/dpitch
        K[:, clipped] = 0.0
        return K

    def stiffness(self, attitude) -> np.ndarray:
        """K = -d(F, Mp, Mr)/d(h, pitch, roll) of the whole model (3x3, SI)."""
        return self.air_stiffness(attitude) + self.hdi_loads(attitude, stiffness=True).stiffness

    def min_clearance(self, attitude) -> float:
        """Minimum nodal spacing over the ABS (m), as the ReynoldsBearing reports it."""
        return self.hdi.min_clearance(Attitude.from_array(attitude))

    # ------------------------------------------------------------------ static attitude
    def static_attitude(self, targets, initial=None, tol: float = 1e-10, max_iter: int = 50) -> np.ndarray:
        """Attitude a with loads(a) = targets (F*, Mp*, Mr*) (N, N m, N m), by damped Newton.

        Started from ``initial`` or from the table node whose air load is closest to the targets.
        The scaled residual r = (dF/F*, dMp/(F* L), dMr/(F* W)) must fall below ``tol``.
        """
        targets = np.asarray(targets, float)
        if targets.shape != (3,) or not np.all(np.isfinite(targets)) or not targets[0] > 0:
            raise TableError(f"static targets (F, Mp, Mr) = {targets!r} must be finite with F > 0 (N, N m)")
        scale = np.array([targets[0], targets[0] * self.design.length, targets[0] * self.design.width])
        a = np.asarray(initial, float) if initial is not None else self._closest_node(targets, scale)
        r = (self.loads(a) - targets) / scale
        for _ in range(max_iter):
            if np.max(np.abs(r)) < tol:
                return a
            J = -self.stiffness(a) / scale[:, None]
            try:
                da = -np.linalg.solve(J, r)
            except np.linalg.LinAlgError:
                da = -np.linalg.lstsq(J, r, rcond=None)[0]
            limit = np.array([0.5 * max(a[0], 1e-9), 100e-6, 50e-6])
            da *= min(1.0, float(np.min(limit / np.maximum(np.abs(da), 1e-300))))
            for _ in range(20):     # backtracking on the residual norm
                trial = a + da
                rt = (self.loads(trial) - targets) / scale
                if np.linalg.norm(rt) < np.linalg.norm(r):
                    break
                da *= 0.5
            a, r = trial, rt
        raise TableError(f"no static attitude carries (F, Mp, Mr) = {targets.tolist()} in the quasi-static table "
                         f"(scaled residual {np.max(np.abs(r)):.2e} at h = {a[0] * 1e9:.4g} nm, pitch = "
                         f"{a[1] * 1e6:.4g} urad, roll = {a[2] * 1e6:.4g} urad); check the load and the static "
                         "moments about the trailing-edge centre, or widen the table")

    def _closest_node(self, targets, scale) -> np.ndarray:
        diff = np.linalg.norm((self.table.air - targets) / scale, axis=-1)
        diff[0] = np.inf
        i, j, k = np.unravel_index(np.argmin(diff), diff.shape)
        return np.array([float(self.axes.h_of_u(self._nodes[0][i])), self.axes.pitch_nodes()[j], self._nodes[2][k]])


def _tensor_spline(nodes, values: np.ndarray) -> NdBSpline:
    """Tensor-product interpolating B-spline (cubic, or of degree n - 1 on an axis with n < 4 nodes)."""
    coef = values
    knots, degrees = [], []
    for axis, x in enumerate(nodes):
        k = min(3, len(x) - 1)
        spl = make_interp_spline(x, coef, k=k, axis=axis)
        coef = np.moveaxis(spl.c, 0, axis)   # BSpline keeps the interpolation axis first
        knots.append(spl.t)
        degrees.append(k)
    return NdBSpline(tuple(knots), coef, tuple(degrees), extrapolate=False)


@dataclass(frozen=True)
class ReynoldsReference:
    """The steady Reynolds bearing (air + HDI) at its static attitude: what the table approximates."""

    attitude: np.ndarray      # (h m, pitch rad, roll rad)
    loads: np.ndarray         # (F, Mp, Mr) carried, N, N m, N m
    stiffness: np.ndarray     # 3x3, K = -dload/dattitude (direct sensitivity + HDI)
    damping: np.ndarray       # 3x3, low-frequency squeeze damping C


def reynolds_reference(setup: BearingSetup, targets) -> ReynoldsReference:
    """Static attitude, stiffness and damping of the steady Reynolds bearing with HDI forces for
    ``targets`` = (F, Mp, Mr) about the trailing-edge centre (reynolds.dynamic.static_equilibrium,
    as the ReynoldsBearing FMU initializes). The linear bearing of a comparison takes these K, C."""
    from .reynolds.dynamic import TransientBearing, static_equilibrium

    bearing = setup.film_bearing()
    hdi = HdiModel(setup.design, bearing.cells, setup.contact, setup.intermolecular)
    eq = static_equilibrium(TransientBearing(bearing, hdi), np.asarray(targets, float))
    return ReynoldsReference(eq.attitude.as_array(), np.asarray(eq.loads.total, float), eq.stiffness, eq.damping)

"""The ReynoldsBearing FMU: the time-dependent Reynolds air bearing with head-disk forces behind the bearing contract.

Per communication step [t, t + h] the slave advances reynolds.dynamic.TransientBearing with the
attitude interpolated linearly from the previous communication point to the inputs (end-of-step
values, docs/interface.md), then outputs the load about the trailing-edge centre: air bearing +
asperity contact + intermolecular (reynolds.hdi). The rate inputs are accepted for the contract;
the squeeze term takes the rates from the attitude history (BDF2 differences of P H).

Initialization: the parameters static.preload, static.pitch_moment and static.roll_moment are the
load (F, Mp, Mr) about the trailing-edge centre to carry; the slave solves the static attitude
with air, contact and intermolecular forces (dynamic.static_equilibrium) as soon as a static.*
calculated parameter or an output is read in initialization mode, or at
fmi2ExitInitializationMode. The result (attitude, pressure field, K, C) is cached on disk in
$HDDSHOCK_CACHE/bearing_static (default ~/.cache/hddshock), keyed by a hash of every input it
depends on and of the solver's source code; ``static.use_cache = false`` bypasses the cache. The
transient starts from the steady pressure at the attitude inputs set during initialization (the
static attitude when the host follows docs/interface.md, so the run starts in equilibrium).

Cheap outputs: the loads, clearances and counters are computed in every fmi2DoStep. Outputs that
cost more are computed when a host reads them: the air shear force (about one residual
evaluation) at most once per state, and the stiffness and damping matrices ``bearing.K_ij`` and
``bearing.C_ij``: the air film's part (one factorization) only when at least
``linearization.interval`` of simulated time has passed since it was last computed (0: at every
read; that of the static solution until then), the contact and intermolecular stiffness (closed
form, no solve) at every read, so K holds a contact that closed since the air film's was computed.
Both are functions of the saved state, so a rollback repeats them exactly.

State (fmi2Get/SetFMUstate): the TransientState (pressure field, the BDF2 history, the attitude
history, the refresh point of the kept factorization), the air film's (K, C) and the times of the
lazy outputs.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
from dataclasses import asdict
from pathlib import Path

import numpy as np

from ..contract import ATTITUDE_NAMES, BEARING, LOAD_NAMES, STATIC_ATTITUDE_NAMES, STATIC_LOAD_NAMES
from ..fmi.slave import ContractSlave, StepRejected
from ..fmi.variables import Var
from .film_parameters import film_conditions, film_design, film_hdi, film_parameter_vars, film_scheme, film_slip
from .linear_slave import _ratio_unit
from .reynolds import DEFAULT_DESIGN, Attitude, GridError, load_design
from .reynolds.dynamic import (Equilibrium, FilmBearing, TransientBearing, TransientConvergenceError,
                               TransientSettings, static_equilibrium)
from .reynolds.hdi import HdiModel
from .reynolds.spacing import SurfaceSamples
from .reynolds.static import static_targets

_DEFAULT_DESIGN = load_design(DEFAULT_DESIGN)
_DEFAULT_TARGETS = static_targets(_DEFAULT_DESIGN, 24.5e-3)
_STARTS = {"static.preload": float(_DEFAULT_TARGETS[0]), "static.pitch_moment": float(_DEFAULT_TARGETS[1]),
           "static.roll_moment": float(_DEFAULT_TARGETS[2]), "static.flying_height": 11.2e-9,
           "static.pitch": 105e-6, "static.roll": -3.5e-6}
_TS = TransientSettings()
#: default grid of the FMU: coarser than the static solver's DEFAULT_GRID (161 x 133) so that the paper's
#: three 5 ms cases run in minutes; docs/airbearing_dynamic.md gives the grid sensitivity of the shock response
FMU_GRID = (101, 81)
_ATTITUDE_UNITS = ("m", "rad", "rad")
_LOAD_UNITS = ("N", "N.m", "N.m")


def _contract_vars() -> tuple[Var, ...]:
    out = []
    for port in BEARING:
        if port.name in STATIC_ATTITUDE_NAMES:
            out.append(Var(port.name, "calculatedParameter", port.unit, port.description + " (computed)"))
            continue
        start = None if port.causality == "output" else _STARTS.get(port.name, 0.0)
        if port.name in ATTITUDE_NAMES[:3]:
            start = _STARTS[port.name.replace("slider", "static")]
        out.append(Var(port.name, port.causality, port.unit, port.description, start))
    return tuple(out)


def _matrix_vars() -> tuple[Var, ...]:
    out = []
    for symbol, per_second, what in (("K", False, "stiffness"), ("C", True, "damping")):
        for i in range(3):
            for j in range(3):
                rate = "_rate" if per_second else ""
                out.append(Var(f"bearing.{symbol}_{i + 1}{j + 1}", "output",
                               _ratio_unit(_LOAD_UNITS[i], _ATTITUDE_UNITS[j], per_second),
                               f"Bearing {what} -d{LOAD_NAMES[i]}/d{ATTITUDE_NAMES[j]}{rate} at the current state "
                               "(the air film's recomputed when read, at most every linearization.interval)"))
    return tuple(out)


_PARAMETERS = film_parameter_vars(FMU_GRID) + (
    Var("solver.tolerance", "parameter", "1", "Chord iteration tolerance on the last pressure correction (relative)",
        _TS.tolerance),
    Var("solver.max_substep", "parameter", "s", "Longest internal time step", _TS.max_substep),
    Var("solver.motion_fraction", "parameter", "1",
        "Spacing change per sub-step at any grid node, as a fraction of that node's clearance",
        _TS.motion_fraction),
    Var("solver.max_substeps", "parameter", None, "Most sub-steps per communication step", _TS.max_substeps, "Integer"),
    Var("solver.refresh_point", "parameter", None,
        "Where a moved attitude or a new sub-step length refactorizes: anchored (at a point of the step's start "
        "state, shared by the coupling passes of a step) or iterate", _TS.refresh_point, "String"),
    Var("solver.substep_clearance", "parameter", "m",
        "Least clearance of the sub-step rule (each node's spacing change per sub-step <= motion_fraction times its "
        "clearance)",
        _TS.substep_clearance),
    Var("solver.refresh_clearance", "parameter", "m",
        "Least clearance of the refactorization test (a node's spacing changed by 0.2 times its clearance)",
        _TS.refresh_clearance),
    Var("solver.max_step_ratio", "parameter", "1",
        "Largest sub-step ratio taken with BDF2 (backward Euler above; variable-step BDF2 is zero-stable below "
        "1 + sqrt 2)", _TS.max_step_ratio),
    Var("solver.krylov_iterations", "parameter", None,
        "Most GMRES iterations of a Newton step preconditioned with the kept factorization (0: refactorize instead)",
        _TS.krylov_iterations, "Integer"),
    Var("solver.krylov_tolerance", "parameter", "1", "Relative residual of the GMRES solve of a Newton step",
        _TS.krylov_tolerance),
    Var("solver.warm_start", "parameter", None,
        "Start a later coupling pass of a step from the converged pressure of the earlier pass nearest to it, when "
        "nearer than the extrapolation (a pass that repeats an earlier one exactly returns its result)",
        _TS.warm_start, "Boolean"),
    Var("linearization.interval", "parameter", "s",
        "Simulated time between recomputations of the air film's K and C when read", 1e-4),
    Var("static.use_cache", "parameter", None, "Read and write the static solution cache ($HDDSHOCK_CACHE)", True,
        "Boolean"),
)

_OUTPUTS = (
    Var("bearing.air_force", "output", "N", "Air bearing part of bearing.force"),
    Var("bearing.air_pitch_moment", "output", "N.m", "Air bearing part of bearing.pitch_moment"),
    Var("bearing.air_roll_moment", "output", "N.m", "Air bearing part of bearing.roll_moment"),
    Var("bearing.intermolecular_force", "output", "N", "Intermolecular part of bearing.force (< 0: attraction)"),
    Var("bearing.contact_friction_force", "output", "N",
        "Asperity friction force (magnitude, along the disk velocity)"),
    Var("bearing.shear_force_x", "output", "N", "Air shear force on the slider along x (computed when read)"),
    Var("bearing.shear_force_y", "output", "N", "Air shear force on the slider along y (computed when read)"),
    Var("bearing.trailing_edge_flying_height", "output", "m", "Spacing at the trailing-edge centre of the ABS"),
    Var("bearing.peak_pressure", "output", "Pa", "Highest absolute air pressure on the ABS"),
    Var("bearing.substeps", "output", "1", "Internal time steps of the last communication step"),
    Var("bearing.chord_iterations", "output", "1",
        "Pressure iterations (chord and Newton) since the start along the accepted steps"),
    Var("bearing.factorizations", "output", "1",
        "Jacobian refresh points since the start along the accepted steps (a cached factorization reused by "
        "another coupling pass counts again)"),
)

_MATRIX_NAMES = tuple(f"bearing.{s}_{i}{j}" for s in "KC" for i in (1, 2, 3) for j in (1, 2, 3))
_SHEAR_NAMES = ("bearing.shear_force_x", "bearing.shear_force_y")
#: bump when the meaning of a cached static solution changes
_CACHE_FORMAT = 1


def cache_dir() -> Path:
    """Where static solutions are cached: $HDDSHOCK_CACHE/bearing_static (default ~/.cache/hddshock)."""
    return Path(os.environ.get("HDDSHOCK_CACHE", Path.home() / ".cache" / "hddshock")) / "bearing_static"


def _source_digest() -> str:
    digest = hashlib.sha256()
    for path in sorted((Path(__file__).parent / "reynolds").glob("*.py")):
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


#: read at import: a host may delete the folder an FMU was unpacked to while the module stays loaded
_SOURCE_DIGEST = _source_digest()


class ReynoldsBearingSlave(ContractSlave):
    DESCRIPTION = ("Time-dependent generalized Reynolds air bearing (finite volumes, BDF2, chord Newton with kept "
                   "factorizations) with Greenwood-Williamson contact, intermolecular and air shear forces; bearing "
                   "contract of docs/interface.md, SI units, loads about the trailing-edge centre.")
    VARIABLES = _contract_vars() + _PARAMETERS + _OUTPUTS + _matrix_vars()
    STATE_FIELDS = ("state", "linearized_time", "air_matrices", "shear_time")
    STEP_REJECTIONS = (StepRejected, TransientConvergenceError)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.state = None
        self.linearized_time = None
        self.air_matrices = None     # (K, C) of the air film alone at linearized_time (None: due)
        self.shear_time = None
        self._in_initialization = False
        self._prepared_for = None

    # -- FMI life cycle ----------------------------------------------------------------------
    def enter_initialization_mode(self):
        self._in_initialization = True

    def get_real(self, vrs):
        if self._in_initialization and not self.initialized:
            self._guard("initialization", self._prepare)
        elif self.initialized:
            names = {self.vars[vr].name for vr in vrs}
            self._guard("fmi2GetReal", lambda: self._lazy_outputs(names))
        return super().get_real(vrs)

    def initialize(self) -> None:
        self._in_initialization = False
        self._prepare()
        v = self.values
        start = Attitude(*(float(v[n]) for n in ATTITUDE_NAMES[:3]))
        eq = self.equilibrium
        if np.array_equal(start.as_array(), eq.attitude.as_array()):
            P = eq.P
        else:  # the host starts elsewhere: the steady pressure at its attitude
            P = self.bearing.solve(start, P0=eq.P).P
        self.state = self.transient.start(start, P, self.time)
        self.linearized_time = self.time
        self.air_matrices = (eq.stiffness - self.transient.hdi_stiffness(eq.attitude), eq.damping)
        self.shear_time = None
        self._write_matrices(eq.stiffness, eq.damping)
        self._write_outputs()

    def step(self, t: float, h: float) -> None:
        v = self.values
        attitude = Attitude(*(float(v[n]) for n in ATTITUDE_NAMES[:3]))
        self.state = self.transient.advance(self.state, attitude, h)
        self.shear_time = None
        self._write_outputs()

    # -- model set-up ------------------------------------------------------------------------
    def _parameter_values(self) -> tuple:
        return tuple((v.name, self.values[v.name]) for v in self.VARIABLES if v.causality == "parameter")

    def _prepare(self) -> None:
        """Build the bearing and solve (or read) the static equilibrium for the current parameters."""
        signature = self._parameter_values()
        if signature == self._prepared_for:
            return
        v = self.values
        design = film_design(v, _DEFAULT_DESIGN)   # the default is loaded at import (see _SOURCE_DIGEST)
        conditions = film_conditions(v)
        grid = (int(v["grid.nx"]), int(v["grid.ny"]))
        slip = film_slip(v)
        scheme = film_scheme(v)
        contact, intermolecular = film_hdi(v)
        settings = TransientSettings(tolerance=v["solver.tolerance"], max_substep=v["solver.max_substep"],
                                     motion_fraction=v["solver.motion_fraction"],
                                     max_substeps=int(v["solver.max_substeps"]),
                                     refresh_point=v["solver.refresh_point"],
                                     refresh_clearance=v["solver.refresh_clearance"],
                                     substep_clearance=v["solver.substep_clearance"],
                                     max_step_ratio=v["solver.max_step_ratio"],
                                     krylov_iterations=int(v["solver.krylov_iterations"]),
                                     krylov_tolerance=v["solver.krylov_tolerance"],
                                     warm_start=bool(v["solver.warm_start"]))
        if not (math.isfinite(v["linearization.interval"]) and v["linearization.interval"] >= 0):
            raise ValueError(f"linearization.interval = {v['linearization.interval']!r} s must be >= 0")
        try:
            bearing = FilmBearing(design, conditions, grid=grid, slip=slip, min_film=v["film.min_spacing"],
                                  scheme=scheme)
        except GridError as exc:
            raise ValueError(f"grid.nx, grid.ny = {grid}: {exc}") from None
        except ValueError as exc:
            if "min_film" in str(exc):
                raise ValueError(f"film.min_spacing = {v['film.min_spacing']!r} m must be positive") from None
            raise
        self.bearing = bearing
        self.transient = TransientBearing(bearing, HdiModel(design, bearing.cells, contact, intermolecular), settings)
        self._te_sample = SurfaceSamples(design, np.array([design.length * (1 - 1e-9)]), np.array([design.width / 2]))
        targets = np.array([v[n] for n in STATIC_LOAD_NAMES], float)
        if not targets[0] > 0:
            raise ValueError(f"static.preload = {targets[0]!r} N must be positive (the gram load to carry)")
        self.equilibrium = self._equilibrium(design, conditions, grid, slip.name, scheme, contact, intermolecular,
                                             targets)
        for name, value in zip(STATIC_ATTITUDE_NAMES, self.equilibrium.attitude.as_array()):
            v[name] = float(value)
        self.state = self.transient.start(self.equilibrium.attitude, self.equilibrium.P, self.time)
        self._write_matrices(self.equilibrium.stiffness, self.equilibrium.damping)
        self._write_outputs()
        self._prepared_for = signature

    def _equilibrium(self, design, conditions, grid, slip, scheme, contact, intermolecular, targets):
        v = self.values
        key_data = {"format": _CACHE_FORMAT, "code": _SOURCE_DIGEST,
                    "design": json.dumps(_design_record(design), sort_keys=True),
                    "conditions": asdict(conditions), "grid": grid, "slip": slip, "scheme": scheme,
                    "contact": asdict(contact),
                    "intermolecular": asdict(intermolecular), "min_film": v["film.min_spacing"],
                    "targets": [float(t) for t in targets]}
        key = hashlib.sha256(json.dumps(key_data, sort_keys=True, default=str).encode()).hexdigest()[:32]
        path = cache_dir() / f"{key}.npz"
        if v["static.use_cache"] and path.is_file():
            try:
                with np.load(path) as data:
                    P, att, K, C = data["P"], data["attitude"], data["K"], data["C"]
                if P.shape == self.bearing.shape:
                    attitude = Attitude.from_array(att)
                    state = self.transient.start(attitude, P)
                    return Equilibrium(attitude, P, self.transient.loads(state), K, C, 0, 0.0)
            except (OSError, KeyError, ValueError):
                pass  # unreadable cache entry: solve again and overwrite it
        initial = Attitude(v["static.flying_height"], v["static.pitch"], v["static.roll"]) \
            if v["static.flying_height"] > 0 else None
        try:
            eq = static_equilibrium(self.transient, targets, initial=initial)
        except ValueError as exc:
            usual = static_targets(design, float(targets[0]))
            raise ValueError(f"static.preload = {targets[0]:.6g} N, static.pitch_moment = {targets[1]:.6g} N.m, "
                             f"static.roll_moment = {targets[2]:.6g} N.m: {exc}. Note: the static moments are taken "
                             f"about the trailing-edge centre (docs/interface.md); this load at the design's load "
                             f"point without suspension torques is static.pitch_moment = {usual[1]:.6g} N.m, "
                             f"static.roll_moment = {usual[2]:.6g} N.m") from None
        if v["static.use_cache"]:
            try:
                path.parent.mkdir(parents=True, exist_ok=True)
                tmp = path.with_suffix(f".{os.getpid()}.tmp.npz")
                np.savez(tmp, P=eq.P, attitude=eq.attitude.as_array(), K=eq.stiffness, C=eq.damping)
                os.replace(tmp, path)
            except OSError:
                pass  # a read-only cache only costs the solve next time
        return eq

    # -- outputs -----------------------------------------------------------------------------
    def _write_outputs(self) -> None:
        v, s = self.values, self.state
        loads = self.transient.loads(s)
        for name, value in zip(LOAD_NAMES, loads.total):
            v[name] = float(value)
        v["bearing.air_force"], v["bearing.air_pitch_moment"], v["bearing.air_roll_moment"] = map(float, loads.air)
        v["bearing.contact_force"] = float(loads.hdi.contact[0])
        v["bearing.intermolecular_force"] = float(loads.hdi.intermolecular[0])
        v["bearing.contact_friction_force"] = float(loads.hdi.contact_friction)
        v["bearing.min_clearance"] = float(loads.min_clearance)
        v["bearing.peak_pressure"] = loads.peak_pressure
        att = Attitude.from_array(s.attitude)
        v["bearing.trailing_edge_flying_height"] = float(self._te_sample.spacing(att)[0])
        c = s.counters
        v["bearing.substeps"] = float(c["last_substeps"])
        v["bearing.chord_iterations"] = float(c["chord_iterations"])
        v["bearing.factorizations"] = float(c["factorizations"])

    def _write_matrices(self, K: np.ndarray, C: np.ndarray) -> None:
        for symbol, M in (("K", K), ("C", C)):
            for i in range(3):
                for j in range(3):
                    self.values[f"bearing.{symbol}_{i + 1}{j + 1}"] = float(M[i, j])

    def _lazy_outputs(self, names: set) -> None:
        v = self.values
        if names.intersection(_SHEAR_NAMES) and self.shear_time != self.time:
            att = Attitude.from_array(self.state.attitude)
            pressure = self.state.P.reshape(self.bearing.shape) * self.bearing.conditions.ambient_pressure
            fx, fy = self.transient.hdi.air_shear(att, pressure, self.bearing.conditions, self.bearing.min_film)
            v["bearing.shear_force_x"], v["bearing.shear_force_y"] = float(fx), float(fy)
            self.shear_time = self.time
        if names.intersection(_MATRIX_NAMES):
            if self.air_matrices is None or (self.time - self.linearized_time >= v["linearization.interval"]
                                             and self.time != self.linearized_time):
                self.air_matrices = self.transient.air_linearization(self.state)
                self.linearized_time = self.time
            K_air, C = self.air_matrices
            self._write_matrices(K_air + self.transient.hdi_stiffness(Attitude.from_array(self.state.attitude)), C)


def _design_record(design) -> dict:
    """Everything of a SliderDesign that changes its bearing, as JSON-able data (cache key)."""
    return {"length": design.length, "width": design.width, "base_depth": design.base_depth,
            "crown": design.crown, "camber": design.camber, "twist": design.twist,
            "load_point": list(design.load_point),
            "regions": [{"depth": r.depth, "polygon": np.asarray(r.polygon).tolist()} for r in design.regions]}

"""The QuasiStaticBearing FMU: tabulated steady Reynolds loads plus exact head-disk forces, memoryless.

Per communication step the outputs are a function of the attitude inputs at the end of the step
only (quasistatic.QuasiStaticBearing): the spline of the steady air bearing load plus the
Greenwood-Williamson contact and intermolecular loads, about the trailing-edge centre. The rate
inputs are accepted for the contract and not used (no squeeze film). There is no state beyond
the variable values.

The table. ``hddshock build-fmus`` ships the table of the default parameters as
resources/models/quasistatic_table.npz, so instantiating is fast. At initialization the slave
computes the table key of its current parameters (design, operating conditions, grid, flow
factor, contact, intermolecular, film floor and table.* axes). When the shipped table has that
key it is used; otherwise the slave **rebuilds** the table for the new parameters, logging a
message with the number of steady solves it takes (~50 ms each on the default grid, minutes in
all), and stores it in $HDDSHOCK_CACHE/bearing_tables (``static.use_cache = false`` bypasses the
cache), so the same parameters cost the rebuild only once.

Static attitude: static.flying_height, static.pitch and static.roll are calculated parameters,
the attitude at which this model carries (static.preload, static.pitch_moment,
static.roll_moment) exactly (Newton on the spline); they are available as soon as they are read
in initialization mode.

Outputs besides the contract: the air and intermolecular parts, the stiffness K_ij of the whole
model at the current attitude (spline derivatives plus the HDI stiffness; computed when read), and
``bearing.outside_table`` (1 when the attitude lies outside the table's box, where the air part is
held at its boundary value; a warning is logged the first time).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from pythonfmu.enums import Fmi2Status

from ..contract import ATTITUDE_NAMES, BEARING, LOAD_NAMES, STATIC_ATTITUDE_NAMES, STATIC_LOAD_NAMES
from ..fmi.slave import ContractSlave
from ..fmi.variables import Var
from .film_parameters import film_parameter_vars, film_setup
from .linear_slave import _ratio_unit
from .quasistatic import TABLE_GRID, BearingSetup, LoadTable, QuasiStaticBearing, TableAxes, TableError, \
    cached_table, table_key
from .reynolds import DEFAULT_DESIGN, load_design
from .reynolds.grid import GridError
from .reynolds.static import static_targets

#: file name of the shipped table under the FMU's resources/models
TABLE_RESOURCE = "quasistatic_table.npz"
_DEFAULT_DESIGN = load_design(DEFAULT_DESIGN)
_TARGETS = static_targets(_DEFAULT_DESIGN, 24.5e-3)
_STARTS = {"static.preload": float(_TARGETS[0]), "static.pitch_moment": float(_TARGETS[1]),
           "static.roll_moment": float(_TARGETS[2]), "slider.flying_height": 11.0e-9, "slider.pitch": 104e-6,
           "slider.roll": -4.5e-6}
_AX = TableAxes()
_ATTITUDE_UNITS = ("m", "rad", "rad")
_LOAD_UNITS = ("N", "N.m", "N.m")


def _contract_vars() -> tuple[Var, ...]:
    out = []
    for port in BEARING:
        if port.name in STATIC_ATTITUDE_NAMES:
            out.append(Var(port.name, "calculatedParameter", port.unit, port.description + " (computed)"))
        else:
            start = None if port.causality == "output" else _STARTS.get(port.name, 0.0)
            out.append(Var(port.name, port.causality, port.unit, port.description, start))
    return tuple(out)


_PARAMETERS = film_parameter_vars(TABLE_GRID, "Reynolds grid") + (
    Var("table.h_min", "parameter", "m", "Lowest tabulated flying height", _AX.h_min),
    Var("table.h_scale", "parameter", "m", "Scale h_s of the table coordinate u = h_s/(h + h_s)", _AX.h_scale),
    Var("table.n_h", "parameter", None, "Table nodes in u, from u = 0 (h = inf) to u(table.h_min)", _AX.n_h, "Integer"),
    Var("table.pitch_min", "parameter", "rad", "Lowest tabulated pitch", _AX.pitch_min),
    Var("table.pitch_max", "parameter", "rad", "Highest tabulated pitch", _AX.pitch_max),
    Var("table.pitch_scale", "parameter", "rad", "Scale p_s of the table coordinate v = asinh(pitch/p_s)",
        _AX.pitch_scale),
    Var("table.n_pitch", "parameter", None, "Table nodes in pitch, uniform in v", _AX.n_pitch, "Integer"),
    Var("table.roll_min", "parameter", "rad", "Lowest tabulated roll", _AX.roll_min),
    Var("table.roll_max", "parameter", "rad", "Highest tabulated roll", _AX.roll_max),
    Var("table.n_roll", "parameter", None, "Table nodes in roll", _AX.n_roll, "Integer"),
    Var("static.use_cache", "parameter", None, "Read and write tables in $HDDSHOCK_CACHE/bearing_tables", True,
        "Boolean"),
)

_OUTPUTS = (
    Var("bearing.air_force", "output", "N", "Air bearing part of bearing.force (tabulated steady Reynolds)"),
    Var("bearing.air_pitch_moment", "output", "N.m", "Air bearing part of bearing.pitch_moment"),
    Var("bearing.air_roll_moment", "output", "N.m", "Air bearing part of bearing.roll_moment"),
    Var("bearing.intermolecular_force", "output", "N", "Intermolecular part of bearing.force (< 0: attraction)"),
    Var("bearing.outside_table", "output", "1",
        "1 when the attitude lies outside the table (air part held at the boundary value), else 0"),
)


def _matrix_vars() -> tuple[Var, ...]:
    return tuple(Var(f"bearing.K_{i + 1}{j + 1}", "output", _ratio_unit(_LOAD_UNITS[i], _ATTITUDE_UNITS[j], False),
                     f"Stiffness -d{LOAD_NAMES[i]}/d{ATTITUDE_NAMES[j]} of the model at the current attitude "
                     "(computed when read)")
                 for i in range(3) for j in range(3))


_K_NAMES = tuple(f"bearing.K_{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3))
#: parameters that define the table (everything but the static targets and the cache switch)
_TABLE_PARAMETERS = tuple(v.name for v in _PARAMETERS if v.name != "static.use_cache")


class QuasiStaticBearingSlave(ContractSlave):
    DESCRIPTION = ("Quasi-static nonlinear air bearing: steady generalized Reynolds loads tabulated over (flying "
                   "height, pitch, roll) and interpolated by tensor-product cubic splines, plus exact "
                   "Greenwood-Williamson contact and intermolecular forces; memoryless (no squeeze film). Bearing "
                   "contract of docs/interface.md, SI units, loads about the trailing-edge centre.")
    VARIABLES = _contract_vars() + _PARAMETERS + _OUTPUTS + _matrix_vars()
    #: the time K_ij were last computed for: saved with the values so a restored state never shows stale K
    STATE_FIELDS = ("_k_time",)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.model: QuasiStaticBearing | None = None
        self._model_for = None
        self._static_for = None
        self._k_time = None
        self._warned_outside = False

    # -- FMI --------------------------------------------------------------------------------
    def get_real(self, vrs):
        if self.initialized and self._k_time != self.time:
            names = {self.vars[vr].name for vr in vrs}
            if names.intersection(_K_NAMES):
                self._guard("fmi2GetReal", self._write_stiffness)
        return super().get_real(vrs)

    def initialize(self) -> None:
        self._prepare()
        v = self.values
        targets = np.array([v[n] for n in STATIC_LOAD_NAMES], float)
        if not (math.isfinite(targets[0]) and targets[0] > 0):
            raise ValueError(f"static.preload = {targets[0]!r} N must be positive (the gram load to carry)")
        if self._static_for is None or not np.array_equal(self._static_for[0], targets):
            try:
                attitude = self.model.static_attitude(targets)
            except TableError as exc:
                usual = static_targets(self.model.design, float(targets[0]))
                raise ValueError(f"static.preload = {targets[0]:.6g} N, static.pitch_moment = {targets[1]:.6g} N.m, "
                                 f"static.roll_moment = {targets[2]:.6g} N.m: {exc}. The moments are about the "
                                 f"trailing-edge centre; this load at the design's load point needs "
                                 f"static.pitch_moment = {usual[1]:.6g} N.m, static.roll_moment = {usual[2]:.6g} N.m") \
                    from None
            self._static_for = (targets, attitude)
        for name, value in zip(STATIC_ATTITUDE_NAMES, self._static_for[1]):
            v[name] = float(value)
        self._update()
        self._write_stiffness()

    def step(self, t: float, h: float) -> None:
        self._update()

    # -- model set-up -----------------------------------------------------------------------
    def _prepare(self) -> None:
        signature = tuple(self.values[n] for n in _TABLE_PARAMETERS)
        if signature == self._model_for:
            return
        setup, axes = self._setup(), self._axes()
        try:
            bearing = setup.film_bearing()
        except GridError as exc:
            raise ValueError(f"grid.nx, grid.ny = {setup.grid}: {exc}") from None
        except ValueError as exc:
            if "min_film" in str(exc):
                raise ValueError(f"film.min_spacing = {setup.min_film!r} m must be positive") from None
            raise
        table = self._shipped_table(setup, axes)
        if table is None:
            self.log(f"{type(self).__name__}: the bearing parameters differ from those of the shipped table; "
                     "rebuilding the table for them (cached in $HDDSHOCK_CACHE/bearing_tables)", Fmi2Status.warning)
            table = cached_table(setup, axes, use_cache=bool(self.values["static.use_cache"]),
                                 log=lambda m: self.log(m, Fmi2Status.warning))
        self.model = QuasiStaticBearing(table, setup, bearing)
        self._model_for = signature
        self._static_for = None

    def _shipped_table(self, setup: BearingSetup, axes: TableAxes) -> LoadTable | None:
        if not self.resources:
            return None
        path = Path(self.resources) / "models" / TABLE_RESOURCE
        if not path.is_file():
            return None
        table = LoadTable.load(path)
        return table if table.key == table_key(setup, axes) else None

    def _setup(self) -> BearingSetup:
        return film_setup(self.values, _DEFAULT_DESIGN)

    def _axes(self) -> TableAxes:
        v = self.values
        try:
            return TableAxes(float(v["table.h_min"]), float(v["table.h_scale"]), int(v["table.n_h"]),
                             float(v["table.pitch_min"]), float(v["table.pitch_max"]), int(v["table.n_pitch"]),
                             float(v["table.roll_min"]), float(v["table.roll_max"]), int(v["table.n_roll"]),
                             float(v["table.pitch_scale"]))
        except TableError as exc:
            raise ValueError(str(exc)) from None

    # -- outputs ----------------------------------------------------------------------------
    def _attitude(self) -> np.ndarray:
        return np.array([self.values[n] for n in ATTITUDE_NAMES[:3]], float)

    def _update(self) -> None:
        v, m = self.values, self.model
        a = self._attitude()
        air = m.air_loads(a)
        hdi = m.hdi_loads(a)
        for name, value in zip(LOAD_NAMES, air + hdi.total):
            v[name] = float(value)
        v["bearing.air_force"], v["bearing.air_pitch_moment"], v["bearing.air_roll_moment"] = map(float, air)
        v["bearing.contact_force"] = float(hdi.contact[0])
        v["bearing.intermolecular_force"] = float(hdi.intermolecular[0])
        v["bearing.min_clearance"] = m.min_clearance(a)
        outside = m.outside(a)
        v["bearing.outside_table"] = float(outside)
        if outside and not self._warned_outside:
            ax = m.axes
            self.log(f"{type(self).__name__} from t = {self.time:.9g} s: attitude h = {a[0] * 1e9:.4g} nm, pitch = "
                     f"{a[1] * 1e6:.4g} urad, roll = {a[2] * 1e6:.4g} urad is outside the table (h >= "
                     f"{ax.h_min * 1e9:.3g} nm, pitch {ax.pitch_min * 1e6:.4g}..{ax.pitch_max * 1e6:.4g} urad, roll "
                     f"{ax.roll_min * 1e6:.4g}..{ax.roll_max * 1e6:.4g} urad): the air load is held at the table's "
                     "boundary (widen table.*; reported once, see bearing.outside_table)", Fmi2Status.warning)
            self._warned_outside = True
        self._k_time = None

    def _write_stiffness(self) -> None:
        K = self.model.stiffness(self._attitude())
        for i in range(3):
            for j in range(3):
                self.values[f"bearing.K_{i + 1}{j + 1}"] = float(K[i, j])
        self._k_time = self.time

"""The Structure FMU: a reduced second-order model integrated by the generalized-alpha method.

Per communication step [t, t + h] the slave solves

    M q'' + C q' + K q = B u(t + h),     u = (F - F0, Mp - Mp0, Mr - Mr0, F_top, F_bottom, a_base)

with the inputs taken as their end-of-step values (docs/interface.md, "Time convention"), and
outputs the absolute port kinematics y0 + Cq q + Cv q' (static attitude, design ramp clearance).
The integrator (newmark.py) is Newmark average acceleration for integrator.rho_infinity = 1 and
generalized-alpha below it (default 0.8: modes the step cannot resolve, such as a stiff contact
at a slider corner, are damped rather than left ringing); a step with the input
integrator.impact_step = true uses the memory-free member gamma = 1, beta = 1/2 (newmark.py:
a contact shorter than the step adds no energy). The factorizations of the last few step sizes
are kept. With integrator.modal_form = true (the default), and when the model's damping is Rayleigh
plus the bearings' low-rank damping, the slave integrates in the model's modal coordinates
(modal_form.py: the same equations, one step O(n r) instead of O(n^2), 0.2 against 2.0 ms for the
897-DOF aluminium drive). Its rounding is amplified more: results agree with the dense integration
(integrator.modal_form = false) to ~1e-8 of the port peaks, and two processes whose BLAS sums in
another order agree to ~1e-10 instead of 1e-12. State: (q, q', q'', load at the state's
time) in the coordinates used and the time.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..contract import STRUCTURE
from ..fmi.slave import ContractSlave
from ..fmi.variables import Var
from .lumped import lumped_drive
from .modal_form import modal_system
from .newmark import NewmarkIntegrator, NewmarkState
from .reduced_model import ReducedModel
from .shock import ShockPulse

#: embedded models that are built by code; FE models are shipped as resources/models/<name>.npz
BUILTIN_MODELS = {
    "lumped-aluminum": lambda: lumped_drive("aluminum"),
    "lumped-rigid": lambda: lumped_drive("rigid"),
}

_STARTS = {
    "static.flying_height": 11.2e-9,
    "static.pitch": 105e-6,
    "static.roll": -3.5e-6,
    "static.preload": 24.5e-3,
}

_EXTRA = (
    Var("slider.displacement", "output", "m", "z displacement of the top slider's reference point"),
    Var("ramp.displacement", "output", "m", "z displacement of the ramp tip"),
    Var("disk.ramp_displacement", "output", "m", "z displacement of the disk at the ramp"),
    Var("base.total_acceleration", "output", "m/s2", "Built-in pulse plus the base.acceleration input, along +z"),
    Var("ramp.clearance", "parameter", "m", "Design clearance between the disk and the ramp", 180e-6),
    Var("shock.pulse", "parameter", None, "Pulse shape: half-sine, square, none or table", "half-sine", "String"),
    Var("shock.amplitude_g", "parameter", "1", "Pulse amplitude in g0; > 0 is the paper's positive shock (a_base along -z)", 400.0),
    Var("shock.width", "parameter", "s", "Pulse width", 2e-3),
    Var("shock.start", "parameter", "s", "Pulse start time", 0.5e-3),
    Var("shock.table_file", "parameter", None, "CSV time_s,acceleration_g for shock.pulse = table", "", "String"),
    Var("structure.model", "parameter", None,
        "Embedded reduced model (fe-aluminum, fe-rigid: the reduced FE drive; lumped-aluminum, lumped-rigid) "
        "or a path to a .npz reduced model", "fe-aluminum", "String"),
    Var("integrator.rho_infinity", "parameter", "1",
        "High-frequency spectral radius of the generalized-alpha integrator: 1 is average acceleration "
        "(no numerical damping); < 1 damps modes the step cannot resolve (stiff contacts)", 0.8),
    Var("integrator.modal_form", "parameter", None,
        "Integrate in the reduced model's modal coordinates when its damping is Rayleigh plus low rank "
        "(modal_form.py): a step O(n r) instead of O(n^2), 10-30x faster for 800-1500 DOF; the results "
        "agree with the dense integration (false) to ~1e-8 of the port peaks but not to the last bits", True,
        "Boolean"),
    Var("integrator.impact_step", "input", None,
        "Take the next step as an impact step (Newmark gamma = 1, beta = 1/2): the end-of-step load acts as a "
        "constant over the step and is not carried into the next one, so a contact shorter than the step adds "
        "no energy. A master sets it for the steps of a head-disk contact it cannot resolve (docs/coupling.md)",
        False, "Boolean"),
    Var("structure.dof", "calculatedParameter", None, "Number of generalized coordinates of the loaded model", None, "Integer"),
)

#: contract output -> (reduced-model output row, static offset parameter or None)
_KINEMATICS = {
    "slider.flying_height": ("slider.gap", "static.flying_height"),
    "slider.pitch": ("slider.pitch", "static.pitch"),
    "slider.roll": ("slider.roll", "static.roll"),
    "slider.displacement": ("slider.displacement", None),
    "disk.displacement": ("disk.displacement", None),
    "ramp.top_gap": ("ramp.top_gap", "ramp.clearance"),
    "ramp.bottom_gap": ("ramp.bottom_gap", "ramp.clearance"),
    "ramp.displacement": ("ramp.displacement", None),
    "disk.ramp_displacement": ("disk.ramp_displacement", None),
    "base.displacement_spindle": ("base.displacement_spindle", None),
    "base.displacement_pivot": ("base.displacement_pivot", None),
}
_RATES = {"slider.flying_height_rate": "slider.gap", "slider.pitch_rate": "slider.pitch",
          "slider.roll_rate": "slider.roll"}
#: reduced-model input column <- (contract input, static value subtracted or None)
_LOADS = {
    "slider.force": ("bearing.force", "static.preload"),
    "slider.pitch_moment": ("bearing.pitch_moment", "static.pitch_moment"),
    "slider.roll_moment": ("bearing.roll_moment", "static.roll_moment"),
    "ramp.top_force": ("ramp.top_force", None),
    "ramp.bottom_force": ("ramp.bottom_force", None),
}


def _contract_vars() -> tuple[Var, ...]:
    out = []
    for port in STRUCTURE:
        start = _STARTS.get(port.name, 0.0)
        if port.name == "bearing.force":
            start = _STARTS["static.preload"]
        out.append(Var(port.name, port.causality, port.unit, port.description,
                       None if port.causality == "output" else start))
    return tuple(out)


def resolve_model(name: str, resources: str | None) -> ReducedModel:
    """The reduced model named by the ``structure.model`` parameter."""
    if name in BUILTIN_MODELS:
        return BUILTIN_MODELS[name]()
    if resources:
        shipped = Path(resources) / "models" / f"{name}.npz"
        if shipped.is_file():
            return ReducedModel.load(shipped)
    path = Path(name)
    if path.suffix == ".npz":
        return ReducedModel.load(path)
    known = sorted(BUILTIN_MODELS)
    if resources and (Path(resources) / "models").is_dir():
        known += sorted(p.stem for p in (Path(resources) / "models").glob("*.npz"))
    raise ValueError(f"structure.model = {name!r} is neither an embedded model ({', '.join(known)}) nor a .npz file")


class StructureSlave(ContractSlave):
    DESCRIPTION = ("Reduced HDD structure (M q'' + C q' + K q = B u) integrated by the generalized-alpha method "
                   "(integrator.rho_infinity; 1 = Newmark average acceleration); "
                   "ports per docs/interface.md, SI units, z from the disk toward the top slider.")
    VARIABLES = _contract_vars() + _EXTRA
    STATE_FIELDS = ("state",)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.model: ReducedModel | None = None
        self.state: NewmarkState | None = None
        self.values["structure.dof"] = 0

    def initialize(self) -> None:
        v = self.values
        self.model = resolve_model(v["structure.model"], self.resources)
        self.pulse = ShockPulse(v["shock.pulse"], v["shock.amplitude_g"], v["shock.width"],
                                v["shock.start"], v["shock.table_file"])
        if not v["ramp.clearance"] > 0.0:
            raise ValueError(f"ramp.clearance = {v['ramp.clearance']!r} m must be positive")
        m = self.model
        # on request, the model's modal coordinates when its damping is Rayleigh plus low rank
        # (modal_form.py): the same equations, a step O(n r) instead of O(n^2)
        system = (modal_system(m) if v["integrator.modal_form"] else None) or m
        self._B, self._Cq, self._Cv = system.B, system.Cq, system.Cv
        try:
            self.integrator = NewmarkIntegrator(system.M, system.C, system.K, rho_inf=v["integrator.rho_infinity"])
        except ValueError as exc:
            raise ValueError(f"integrator.rho_infinity: {exc}; 0.8-0.9 damps unresolved contact modes") from None
        self._in_cols = [(m.input_index(col), name, offset) for col, (name, offset) in _LOADS.items()]
        self._base_col = m.input_index("base.acceleration")
        self._out_rows = [(out, m.output_index(row), offset) for out, (row, offset) in _KINEMATICS.items()]
        self._rate_rows = [(out, m.output_index(row)) for out, row in _RATES.items()]
        self.values["structure.dof"] = m.n
        x = np.zeros(m.n)
        force = self._load(self.time)
        self.state = NewmarkState(x, np.zeros(m.n), self.integrator.initial_acceleration(x, x, force), force)
        self._write_outputs()

    def _load(self, t: float) -> np.ndarray:
        """B u at time t from the current inputs (end-of-step values)."""
        v = self.values
        u = np.zeros(len(self.model.inputs))
        for col, name, offset in self._in_cols:
            u[col] = v[name] - (v[offset] if offset else 0.0)
        total = self.pulse.acceleration(t) + v["base.acceleration"]
        u[self._base_col] = total
        v["base.total_acceleration"] = total
        return self._B @ u

    def step(self, t: float, h: float) -> None:
        self.state = self.integrator.step(self.state, self._load(t + h), h, impact=bool(self.values["integrator.impact_step"]))
        self._write_outputs()

    def _write_outputs(self) -> None:
        s, v = self.state, self.values
        y = self._Cq @ s.x + self._Cv @ s.v
        ydot = self._Cq @ s.v + self._Cv @ s.a
        for out, row, offset in self._out_rows:
            v[out] = float(y[row]) + (v[offset] if offset else 0.0)
        for out, row in self._rate_rows:
            v[out] = float(ydot[row])

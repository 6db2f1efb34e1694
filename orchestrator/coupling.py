"""The master algorithm: a structure FMU and a bearing FMU coupled per communication step.

The coupling unknown is the vector of structure inputs

    x = (F, Mp, Mr, F_top_ramp, F_bottom_ramp)

and one *pass* H(x) is: step the structure with x (end-of-step values), read the slider attitude
and the ramp gaps, step the bearing with that attitude, evaluate the ramp contact law:
H(x) = (bearing load, ramp forces).

- **strong** coupling saves both FMU states at the start of a step and iterates
  x_{k+1} = accelerate(x_k, H(x_k)), restoring the states before each pass, until the relative
  interface residual |H(x) - x| and the change of the slider attitude between iterations are
  both below the tolerance. The converged step is the monolithic solution of the same
  integrators, up to the tolerance.
- **loose** coupling makes one pass per step with the previous step's bearing load (explicit,
  first order in the step).

**Impact steps.** A head-disk contact lasts nanoseconds, far less than a step even after
halving; its end-of-step force would be carried by the structure's integrator into the next step
and add energy at every bounce (fmus/structure/newmark.py). A step that starts in head-disk
contact (the bearing's ``bearing.contact_force`` > 0 at its start) is therefore taken as an
impact step (the structure's ``integrator.impact_step`` input, when it has one), and a step that
converged without it but ends in contact is iterated again as one. The flag is fixed during a
step's iteration, so each pass is the same smooth map.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fmus.contract import ATTITUDE_NAMES, LOAD_NAMES

from . import acceleration
from .fmu import Fmu, FmuStepDiscarded
from .ramp import RampContact

RAMP_FORCES = ("ramp.top_force", "ramp.bottom_force")
RAMP_GAPS = ("ramp.top_gap", "ramp.bottom_gap")
UNKNOWNS = LOAD_NAMES + RAMP_FORCES
#: the structure's optional input that makes its next step an impact step
IMPACT_INPUT = "integrator.impact_step"
#: a relative residual this large means the pass's loads are mostly its own error (|H(x) - x| ~ |H(x)|)
LOST = 0.5


class CouplingError(RuntimeError):
    """A coupled step that did not converge."""


@dataclass(frozen=True)
class CouplingSettings:
    mode: str = "strong"              # strong | loose
    acceleration: str = "iqn-ils"     # aitken | iqn-ils | relaxation
    tolerance: float = 1e-6           # relative interface residual
    max_iterations: int = 50
    predictor: str = "linear"         # linear | constant extrapolation of x from past steps
    max_halvings: int = 8             # a step that does not converge is retried as two half steps, this deep
    stall_window: int = 8             # halve early when the best residual has not improved over this many passes
    lost_passes: int = 4              # halve at once when this many first passes all leave a residual above LOST

    def __post_init__(self):
        if self.mode not in ("strong", "loose"):
            raise ValueError(f"coupling mode {self.mode!r}: choose strong or loose")
        if self.acceleration not in acceleration.STRATEGIES:
            raise ValueError(f"acceleration {self.acceleration!r}: choose one of {', '.join(acceleration.STRATEGIES)}")
        if not self.tolerance > 0.0:
            raise ValueError(f"coupling tolerance {self.tolerance!r} must be positive")
        if self.max_iterations < 1:
            raise ValueError(f"max_iterations {self.max_iterations!r} must be at least 1")
        if self.max_halvings < 0:
            raise ValueError(f"max_halvings {self.max_halvings!r} must not be negative")
        if self.stall_window < 2:
            raise ValueError(f"stall_window {self.stall_window!r} must be at least 2 passes")
        if self.lost_passes < 2:
            raise ValueError(f"lost_passes {self.lost_passes!r} must be at least 2 passes")


@dataclass
class StepReport:
    iterations: int     # coupling passes, summed over sub-steps
    residual: float     # the largest converged residual
    substeps: int = 1   # > 1 when the step was halved to converge


class CoupledSystem:
    """Structure and bearing FMU instances (initialized by :meth:`start`) and the ramp contact law."""

    def __init__(self, structure: Fmu, bearing: Fmu, ramp: RampContact, settings: CouplingSettings,
                 slider_length: float = 0.85e-3):
        self.structure, self.bearing, self.ramp, self.settings = structure, bearing, ramp, settings
        self._s_in = structure.refs(UNKNOWNS)
        self._s_out_names = ATTITUDE_NAMES + RAMP_GAPS
        self._s_out = structure.refs(self._s_out_names)
        self._b_in = bearing.refs(ATTITUDE_NAMES)
        self._b_out = bearing.refs(LOAD_NAMES)
        self._b_contact = bearing.refs(["bearing.contact_force"])
        self._impact = IMPACT_INPUT in structure.variables
        #: head-disk contact at the end of the last accepted step (= the start of the next)
        self.contact = False
        #: steps (and sub-steps) taken as impact steps
        self.impact_steps = 0
        self.slider_length = slider_length
        self.acceleration = acceleration.make(settings.acceleration)
        self.history: list[np.ndarray] = []
        #: communication steps that had to be split to converge
        self.halved_steps = 0

    # -- start in equilibrium (docs/interface.md) ------------------------------------------
    def start(self, t0: float, t_end: float, static_load: dict, structure_parameters: dict,
              bearing_parameters: dict) -> dict:
        """Initialize both FMUs in static equilibrium; return the static attitude."""
        b, s = self.bearing, self.structure
        b.setup(t0, t_end)
        b.set({**bearing_parameters, **static_load})
        b.enter_initialization()
        static_attitude = {name: b.get(name) for name in ("static.flying_height", "static.pitch", "static.roll")}
        attitude0 = dict(zip(ATTITUDE_NAMES, (static_attitude["static.flying_height"],
                                              static_attitude["static.pitch"], static_attitude["static.roll"],
                                              0.0, 0.0, 0.0)))
        b.set(attitude0)
        b.exit_initialization()
        s.setup(t0, t_end)
        s.set({**structure_parameters, **static_load, **static_attitude})
        x0 = np.array([static_load["static.preload"], static_load["static.pitch_moment"],
                       static_load["static.roll_moment"], 0.0, 0.0])
        s.enter_initialization()
        s.set_reals(self._s_in, x0)
        s.exit_initialization()
        self.history = [x0]
        preload = max(abs(static_load["static.preload"]), 1e-6)
        self._x_scale = np.array([preload, preload * self.slider_length, preload * self.slider_length,
                                  preload, preload])
        h0 = max(static_attitude["static.flying_height"], 1e-9)
        self._a_scale = np.array([h0, h0 / self.slider_length, h0 / self.slider_length])
        return static_attitude

    # -- one pass H(x) ---------------------------------------------------------------------
    def _pass(self, t: float, h: float, x: np.ndarray, impact: bool = False) -> tuple[np.ndarray, np.ndarray]:
        self.structure.set_reals(self._s_in, x)
        if self._impact:
            self.structure.set({IMPACT_INPUT: impact})
        self.structure.do_step(t, h)
        ys = self.structure.get_reals(self._s_out, self._s_out_names)
        self.bearing.set_reals(self._b_in, ys[:6])
        self.bearing.do_step(t, h)
        load = self.bearing.get_reals(self._b_out, LOAD_NAMES)
        return np.concatenate([load, self.ramp.forces(ys[6], ys[7])]), ys

    def _residual(self, x: np.ndarray, hx: np.ndarray) -> float:
        return float(np.max(np.abs(hx - x) / np.maximum(self._x_scale, np.abs(hx))))

    def _predict(self) -> np.ndarray:
        if self.settings.predictor == "linear" and len(self.history) >= 2:
            return 2.0 * self.history[-1] - self.history[-2]
        return self.history[-1].copy()

    # -- steps -----------------------------------------------------------------------------
    def step(self, t: float, h: float) -> StepReport:
        if self.settings.mode == "loose":
            impact = self._impact and self.contact
            hx, _ = self._pass(t, h, self.history[-1], impact)
            self._accept(hx, impact)
            return StepReport(1, 0.0)
        return self._strong_step(t, h)

    def _in_contact(self) -> bool:
        return float(self.bearing.get_reals(self._b_contact)[0]) > 0.0

    def _strong_step(self, t: float, h: float, depth: int = 0) -> StepReport:
        """Iterate the step to convergence; if it does not converge, redo it as two half steps.

        Contact switching can leave the fixed point of a long step without a solution the iteration
        finds; halving the step (up to ``max_halvings`` times) restores a contraction. The FMUs
        declare canHandleVariableCommunicationStepSize.
        """
        s_state = self.structure.get_state()
        b_state = self.bearing.get_state()
        try:
            try:
                return self._converge(t, h, s_state, b_state, can_halve=depth < self.settings.max_halvings)
            except CouplingError:
                if depth >= self.settings.max_halvings:
                    raise
            self.structure.set_state(s_state)
            self.bearing.set_state(b_state)
            if depth == 0:
                self.halved_steps += 1
            first = self._strong_step(t, h / 2, depth + 1)
            second = self._strong_step(t + h / 2, h / 2, depth + 1)
            return StepReport(first.iterations + second.iterations, max(first.residual, second.residual),
                              first.substeps + second.substeps)
        finally:
            self.structure.free_state(s_state)
            self.bearing.free_state(b_state)

    def _converge(self, t: float, h: float, s_state, b_state, can_halve: bool) -> StepReport:
        """Iterate the step (an impact step if it starts in contact); accept it, after iterating it
        again as an impact step if it ends in contact without having been one."""
        impact = self._impact and self.contact
        report, x = self._iterate(t, h, s_state, b_state, impact, can_halve)
        if self._impact and not impact and self._in_contact():
            self.structure.set_state(s_state)
            self.bearing.set_state(b_state)
            impact = True
            again, x = self._iterate(t, h, s_state, b_state, impact, can_halve)
            report = StepReport(report.iterations + again.iterations, again.residual)
        self.acceleration.end_step()
        self._accept(x, impact)
        return report

    def _iterate(self, t: float, h: float, s_state, b_state, impact: bool = False,
                 can_halve: bool = False) -> tuple[StepReport, np.ndarray]:
        """Passes until converged: (report, the converged x); the step is not accepted yet."""
        acc = self.acceleration
        acc.start_step()
        x = self._predict()
        attitude_prev = None
        residual = np.inf
        residuals: list[float] = []
        window = self.settings.stall_window
        for k in range(1, self.settings.max_iterations + 1):
            if k > 1:
                self.structure.set_state(s_state)
                self.bearing.set_state(b_state)
            try:
                hx, ys = self._pass(t, h, x, impact)
            except FmuStepDiscarded as exc:  # an FMU refused this step: a shorter one may do
                raise CouplingError(f"step of {h:.3g} s at t = {t:.9g} s rejected: {exc}") from None
            residual = self._residual(x, hx)
            attitude = ys[:3]
            change = 0.0 if attitude_prev is None else float(np.max(np.abs(attitude - attitude_prev) / self._a_scale))
            if residual < self.settings.tolerance and change < self.settings.tolerance:
                return StepReport(k, residual), x
            attitude_prev = attitude
            residuals.append(residual)
            if can_halve and len(residuals) == self.settings.lost_passes and min(residuals) > LOST:
                # not one pass near the fixed point: a slider landing at metres per second goes microns into
                # the disk within the step under any load the iteration has tried (10^7 N of contact from the
                # predictor, 10^17 N after it in case III); half the step brings it into reach
                raise CouplingError(
                    f"strong coupling lost at t = {t + h:.9g} s (step {h:.3g} s): the first {k} passes all left "
                    f"relative interface residuals above {LOST:g}")
            if (can_halve and len(residuals) > 2 * window
                    and min(residuals[-window:]) >= min(residuals[:-window])):
                # no progress over the last `window` passes (an impact the step cannot resolve): a
                # shorter step, now, rather than the remaining passes
                raise CouplingError(
                    f"strong coupling stalls at t = {t + h:.9g} s (step {h:.3g} s): the relative interface "
                    f"residual has not fallen below {min(residuals):.3g} in the last {window} of {k} passes")
            x = acc.update(x / self._x_scale, hx / self._x_scale) * self._x_scale
        raise CouplingError(
            f"strong coupling did not converge at t = {t + h:.9g} s after {self.settings.max_iterations} "
            f"iterations (step {h:.3g} s, {self.settings.max_halvings} halvings allowed): relative interface "
            f"residual {residual:.3g} > tolerance {self.settings.tolerance:g}. "
            f"Try a smaller --dt or another --acceleration.")

    def _accept(self, x: np.ndarray, impact: bool) -> None:
        self.history = [self.history[-1], x]
        self.contact = self._in_contact()
        self.impact_steps += int(impact)

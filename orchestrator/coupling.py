"""The master algorithm: a structure FMU and a bearing FMU coupled per communication step.

The coupling unknown is the vector of structure inputs

    x = (F, Mp, Mr, F_top_ramp, F_bottom_ramp)

and one *pass* H(x) is: step the structure with x (end-of-step values), read the slider attitude
and the ramp gaps, step the bearing with that attitude, evaluate the ramp contact law:
H(x) = (bearing load, ramp forces).

- **strong** coupling saves both FMU states at the start of a step and iterates
  x_{k+1} = accelerate(x_k, H(x_k)), restoring the states before each pass, until the relative
  interface residual |H(x) - x| and the change of the slider attitude between iterations are
  both below the tolerance, or, with a quasi-Newton strategy (IQN-ILS, the model chord), the
  residual and the update x_{k+1} - x_k (the strategy's estimate of the error left in x_k) are
  (``update_test``). The converged step is the monolithic solution of the same integrators, up to
  the tolerance.
- **loose** coupling makes one pass per step with the previous step's bearing load (explicit,
  first order in the step).

**Resolved contacts.** A head-disk contact lasts from hundreds of microseconds (the slider's corner
held on the asperities at a few mN) and hundreds of nanoseconds (a slider returning from a lift-off
at centimetres per second: 0.3 N for 0.25 us in case III) down to picoseconds (a landing at metres
per second). Where the bearing's contact force ``bearing.contact_force`` is positive at either end
of a converged (sub-)step, the master estimates the error of that force's history as the step's
load path: the end-of-step force against its linear extrapolation from the two samples before,

    e = |f1 - max(0, f0 + (f0 - f_prev) h / h_prev)|  ~  h (h + h_prev) |f''| / 2

(where the extrapolation reaches zero inside the step, at tau, also the step's linear load path
there, f0 + (f1 - f0) tau / h: a long step after a contact's end would carry its last force on),
and accepts the step when e <= ``contact_tolerance`` * max(f0, f1, ``contact_floor`` * preload).
A step that fails is redone as two half steps (as one that does not converge, below). The ratio of
e to the error allowed, per h (h + h_prev), is kept (``contact_curvature``): a step that starts in
contact and whose error it predicts above the allowed (:meth:`CoupledSystem.predicted_contact_ratio`)
is split at once, without the converged attempt that would only be rejected. So the sub-steps of a
contact follow its curvature down and up without trying each longer one first. A step from flight
(f0 = 0) is allowed an error of its whole end-of-step force, so it is given up for a halving after
its first pass if that pass ends with more than ONSET_MARGIN times the error allowed: the iteration
from a flying predictor into a contact it would not be accepted with anyway is the costliest there
is (lost passes, the bearing sub-stepping a slider pressed into the disk). At a smooth
peak the sampled maximum is then within e / 8 of the true one, and the generalized-alpha steps,
second order, carry the contact like any other load: peak force, contact time and restitution
converge with the tolerance (tests/test_impact_steps.py, against Hertz's impact). Below the floor
the error is absolute: a corner held on the disk at a few mN is followed to a fiftieth of the
preload, not of its own force. ``step_peak_force`` and ``step_lowest_clearance`` are the largest
contact force and the lowest minimum clearance at the ends of a communication step's accepted
sub-steps: the resolved peaks fall between the recorded steps.

**Impact steps.** A step at the smallest sub-step (``max_halvings``) that still fails the test is
kept (``unresolved_steps``: a power law's onset has a kink at any step), unless its force is off
its extrapolation by more than UNFOLLOWED times itself: the step does not follow the contact at
all (a landing at metres per second). Its end-of-step force, taken by a generalized-alpha step as
varying linearly over the step, would be carried into the next step and add energy at every
bounce (fmus/structure/newmark.py). Such a step is iterated again as an impact step (the
structure's ``integrator.impact_step`` input, when it has one), whose impulse is h f1, and so is
every step after it that starts in that contact while it stays above the floor. The flag is fixed
during a step's iteration, so each pass is the same smooth map. ``contact_tolerance = inf`` takes
every step that starts or ends in contact as an impact step (the master until session 19).

**Model chord.** A step that starts in head-disk contact and whose first pass leaves a relative
residual above ``chord_above`` (the slider held at ~1 nm by contact and attraction) is far from
its solution, and there the coupling map is stiff: a micronewton of load moves the slider by a
picometre-order amount that changes the asperity force by millinewtons (gain ~300 per pass at
1.3 nm in case II).
IQN-ILS has no usable history for such a step and relaxes blindly. The master then iterates it
with the chord method (acceleration.ModelChord) on the model Jacobian

    dH/dx ≈ G = [ -K S_a ; -Kc [g < 0] S_g ]

and corrects the model's inverse by the secants of the step's own passes (the multi-secant Broyden
update of acceleration.ModelChord: IQN-ILS started from the model instead of a blind relaxation).
K is the bearing's stiffness output ``bearing.K_ij`` at the step's start, S_a and S_g the
structure's step compliance (the attitude's and the ramp gaps' response to the inputs, five
extra structure steps from the saved state, exact for a linear structure), Kc the ramp contact
stiffness where a gap is closed. The bearing's damping output is left out: it is the
low-frequency squeeze damping, which at 1 nm and microsecond steps overstates the film's response
by orders of magnitude (the chord then creeps at 0.65 per pass). Bearings without stiffness
outputs keep IQN-ILS throughout, and a step whose chord diverges (a pass leaves more than twice
the smallest scaled misfit |H(x) - x| / s of the step so far) or creeps (two passes in a row
contract the misfit by less than ``chord_rate`` = 1/2) continues with IQN-ILS from its
best pass, and the chord sits out the next ``chord_rest`` (20) accepted steps and sub-steps
(the halves of the step, if it is halved, among them). So it serves runs of steps like each
other (the slider held on the disk), not the bounces between contacts, where the stiffness of
the step before says little about the next.

**Step memory.** A step that does not converge is redone as two half steps, recursively (down to
h/256). The steps of a landing need such halvings one after the other, and each would first fail
again at h, h/2, ... (two lost passes per level, one when the first pass's load is beyond
``lost_load`` preloads: out of reach) and pay for bearing passes over the long steps.
So a communication step starts split into 2^d equal sub-steps, d one less than the most halvings an
accepted sub-step of the step before needed to converge: the sub-steps grow back by 2 per step after
an impact. Halvings a contact's error asked for do not count: the steps after a contact's end fly,
and a contact that goes on is split by its predicted error (above). Failed attempts leave one trace
in the master: a model chord that gave up in one sits out the next ``chord_rest`` sub-steps. So
where the steps need the same halvings and no chord gives up in a failed attempt, the accepted
sub-steps, and the results, are those without it (``step_memory = False``).
"""
from __future__ import annotations

import math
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
#: a contact force this far off its extrapolation, relative to the force, is not followed by the step at all
UNFOLLOWED = 0.5
#: a step from flight whose first pass ends with this many times the contact error allowed is halved at once
ONSET_MARGIN = 4.0
#: the bearing's stiffness outputs (docs/interface.md): K_ij = -d(load_i)/d(attitude_j)
STIFFNESS_NAMES = tuple(f"bearing.K_{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3))


class CouplingError(RuntimeError):
    """A coupled step that did not converge; ``reason`` says how: "rejected" (an FMU refused the step),
    "lost" (the first passes all far off), "stalled" (no progress) or "not converged" (out of passes)."""

    def __init__(self, message: str, reason: str = "not converged"):
        super().__init__(message)
        self.reason = reason

    def __reduce__(self):   # keep the reason when pickled (an error sent back from another process)
        return type(self), (str(self), self.reason)


@dataclass(frozen=True)
class CouplingSettings:
    mode: str = "strong"              # strong | loose
    acceleration: str = "iqn-ils"     # aitken | iqn-ils | relaxation
    tolerance: float = 1e-6           # relative interface residual
    max_iterations: int = 50
    predictor: str = "linear"         # linear | constant extrapolation of x from past steps
    max_halvings: int = 8             # a step that does not converge is retried as two half steps, this deep
    stall_window: int = 8             # halve early when the best residual has not improved over this many passes
    lost_passes: int = 2              # halve at once when this many first passes all leave a residual above LOST
    lost_load: float = 1e5            # halve after one pass whose bearing load exceeds this many preloads (inf: never)
    chord_above: float = 1e-2         # first residual above which a step iterates by the model chord (inf: never)
    chord_rate: float = 0.5           # a chord contracting the misfit slower than this twice in a row gives up
    chord_rest: int = 20              # accepted (sub-)steps the chord sits out after it gave up on one
    step_memory: bool = True          # a step starts with one halving less than the step before needed at most
    update_test: bool = True          # a quasi-Newton pass converges also when its update is below the tolerance
    contact_tolerance: float = 0.02   # the contact force's error over a step, relative (inf: impact steps, unresolved)
    contact_floor: float = 1.0        # preloads: the contact tolerance is taken against forces of at least this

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
        if not self.lost_load > 0.0:
            raise ValueError(f"lost_load {self.lost_load!r} must be positive (inf: never after one pass)")
        if not self.chord_above > 0.0:
            raise ValueError(f"chord_above {self.chord_above!r} must be positive (inf: no model chord)")
        if not 0.0 < self.chord_rate < 1.0:
            raise ValueError(f"chord_rate {self.chord_rate!r} must be between 0 and 1")
        if self.chord_rest < 0:
            raise ValueError(f"chord_rest {self.chord_rest!r} must not be negative")
        if not self.contact_tolerance > 0.0:
            raise ValueError(f"contact_tolerance {self.contact_tolerance!r} must be positive "
                             "(inf: contacts unresolved)")
        if not (math.isfinite(self.contact_floor) and self.contact_floor > 0.0):
            raise ValueError(f"contact_floor {self.contact_floor!r} must be a positive number of preloads")

    @property
    def resolves_contacts(self) -> bool:
        """Whether head-disk contacts are resolved in sub-steps (module docstring): strong coupling with a finite
        ``contact_tolerance``."""
        return self.mode == "strong" and math.isfinite(self.contact_tolerance)


@dataclass
class StepReport:
    iterations: int     # coupling passes, summed over sub-steps
    residual: float     # the largest converged residual
    substeps: int = 1   # > 1 when the step was halved to converge
    depth: int = 0      # the most halvings one of its accepted sub-steps needed to converge (not for its contact)

    @staticmethod
    def combined(parts: list["StepReport"]) -> "StepReport":
        """The report of a step taken as the sub-steps ``parts``."""
        return StepReport(sum(r.iterations for r in parts), max(r.residual for r in parts),
                          sum(r.substeps for r in parts), max(r.depth for r in parts))


class CoupledSystem:
    """Structure and bearing FMU instances (initialized by :meth:`start`) and the ramp contact law."""

    def __init__(self, structure: Fmu, bearing: Fmu, ramp: RampContact, settings: CouplingSettings,
                 slider_length: float = 0.85e-3):
        self.structure, self.bearing, self.ramp, self.settings = structure, bearing, ramp, settings
        self._s_in = structure.refs(UNKNOWNS)
        self._s_out_names = ATTITUDE_NAMES + RAMP_GAPS
        self._s_out = structure.refs(self._s_out_names)
        self._b_in = bearing.refs(ATTITUDE_NAMES)
        # a pass reads the load, the contact force and (the contract's, docs/interface.md; the tests' stand-in
        # bearings may leave it out) the minimum clearance in one fmi2GetReal
        self._b_read_names = list(LOAD_NAMES) + ["bearing.contact_force"] + (
            ["bearing.min_clearance"] if "bearing.min_clearance" in bearing.variables else [])
        self._b_read = bearing.refs(self._b_read_names)
        #: (contact force N, minimum clearance m) of the bearing after its last step (inf: no such output)
        self._bearing_after = (0.0, math.inf)
        self._impact = IMPACT_INPUT in structure.variables
        chord = settings.mode == "strong" and np.isfinite(settings.chord_above)
        self._b_stiffness = bearing.refs(STIFFNESS_NAMES) if chord and all(
            name in bearing.variables for name in STIFFNESS_NAMES) else None
        #: steps (and sub-steps) iterated by the model chord
        self.chord_steps = 0
        #: every pass made, those of attempts abandoned for a halving included
        self.passes = 0
        #: accepted (sub-)steps before the chord may serve a step again (after it gave up on one)
        self.chord_rest = 0
        #: head-disk contact at the end of the last accepted step (= the start of the next)
        self.contact = False
        #: the bearing's asperity contact force at the end of the last accepted step, N
        self.contact_force = 0.0
        #: (length, contact force at its start) of the last accepted step: s, N (the contact error's f_prev)
        self.previous_step = (0.0, 0.0)
        #: the last accepted step's contact error over the error allowed, per h (h + h_prev): 1/s^2, 0 if it ended
        #: out of contact (the error of a step h after it is predicted as this times h (h + h_last))
        self.contact_curvature = 0.0
        #: the last accepted step was an impact step in a heavy contact the smallest sub-step did not follow
        self.unfollowed = False
        #: the largest contact force at the ends of the accepted sub-steps of the current communication step, N
        self.step_peak_force = 0.0
        #: the lowest minimum clearance at the ends of the accepted sub-steps of the current communication step, m
        self.step_lowest_clearance = math.inf
        #: steps (and sub-steps) whose contact the smallest sub-step did not resolve
        self.unresolved_steps = 0
        #: the head-disk contact impulse the structure has received since the start, N s (_accept)
        self.contact_impulse = 0.0
        #: steps (and sub-steps) taken as impact steps
        self.impact_steps = 0
        self.slider_length = slider_length
        self.acceleration = acceleration.make(settings.acceleration)
        self.history: list[np.ndarray] = []
        #: communication steps taken in more than one sub-step
        self.halved_steps = 0
        #: halvings the next communication step starts with (step memory, module docstring)
        self.start_depth = 0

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
        self._read_bearing()
        self.contact_force = self.step_peak_force = self._contact_force()
        self.step_lowest_clearance = self._min_clearance()
        preload = max(abs(static_load["static.preload"]), 1e-6)
        self._x_scale = np.array([preload, preload * self.slider_length, preload * self.slider_length,
                                  preload, preload])
        self._contact_floor = self.settings.contact_floor * preload
        h0 = max(static_attitude["static.flying_height"], 1e-9)
        self._a_scale = np.array([h0, h0 / self.slider_length, h0 / self.slider_length])
        return static_attitude

    # -- one pass H(x) ---------------------------------------------------------------------
    def _structure_step(self, t: float, h: float, x: np.ndarray, impact: bool) -> np.ndarray:
        """Step the structure with inputs x; its attitude and ramp gap outputs."""
        self.structure.set_reals(self._s_in, x)
        if self._impact:
            self.structure.set({IMPACT_INPUT: impact})
        self.structure.do_step(t, h)
        return self.structure.get_reals(self._s_out, self._s_out_names)

    def _pass(self, t: float, h: float, x: np.ndarray, impact: bool = False) -> tuple[np.ndarray, np.ndarray]:
        self.passes += 1
        ys = self._structure_step(t, h, x, impact)
        self.bearing.set_reals(self._b_in, ys[:6])
        self.bearing.do_step(t, h)
        load = self._read_bearing()
        return np.concatenate([load, self.ramp.forces(ys[6], ys[7])]), ys

    def _read_bearing(self) -> np.ndarray:
        """The bearing's load (F, Mp, Mr) now; keeps its contact force and minimum clearance for
        :meth:`_contact_force` and :meth:`_min_clearance` (every restore of a state is followed by a pass)."""
        values = self.bearing.get_reals(self._b_read, self._b_read_names)
        n = len(LOAD_NAMES)
        self._bearing_after = (float(values[n]), float(values[n + 1]) if values.size > n + 1 else math.inf)
        return values[:n]

    def _residual(self, x: np.ndarray, hx: np.ndarray) -> float:
        return float(np.max(np.abs(hx - x) / np.maximum(self._x_scale, np.abs(hx))))

    def _predict(self) -> np.ndarray:
        if self.settings.predictor == "linear" and len(self.history) >= 2:
            return 2.0 * self.history[-1] - self.history[-2]
        return self.history[-1].copy()

    # -- steps -----------------------------------------------------------------------------
    def step(self, t: float, h: float) -> StepReport:
        self.step_peak_force, self.step_lowest_clearance = 0.0, math.inf
        if self.settings.mode == "loose":
            impact = self._impact and self.contact
            hx, _ = self._pass(t, h, self.history[-1], impact)
            self._accept(hx, impact, h)
            return StepReport(1, 0.0)
        n = 2 ** self.start_depth
        report = StepReport.combined([self._strong_step(t + i * h / n, h / n, self.start_depth, self.start_depth)
                                      for i in range(n)])
        self.halved_steps += report.substeps > 1
        if self.settings.step_memory:
            self.start_depth = max(report.depth - 1, 0)
        return report

    def _read_stiffness(self) -> np.ndarray | None:
        if self._b_stiffness is None:
            return None
        return self.bearing.get_reals(self._b_stiffness, STIFFNESS_NAMES).reshape(3, 3)

    def _model_chord(self, t: float, h: float, x: np.ndarray, ys: np.ndarray, s_state, impact: bool,
                     stiffness: np.ndarray) -> acceleration.ModelChord | None:
        """The chord strategy on the model Jacobian G of the step (module docstring), in scaled variables;
        ``stiffness`` is the bearing's K at the step's start.

        The structure's compliance S = d(outputs)/dx comes from one extra structure step per input from
        the saved state, ``ys`` being the outputs at ``x``; the structure is left at the last of them (each
        pass restores it). None when G - I is singular."""
        S = np.empty((ys.size, x.size))
        for j, dx in enumerate(self._x_scale):
            self.structure.set_state(s_state)
            S[:, j] = (self._structure_step(t, h, x + dx * np.eye(x.size)[j], impact) - ys) / dx
        closed = [self.ramp.stiffness if self.ramp.enabled and gap < 0.0 else 0.0 for gap in ys[6:8]]
        G = np.vstack([-stiffness @ S[:3], -np.diag(closed) @ S[6:8]])
        try:
            return acceleration.ModelChord(G * self._x_scale[None, :] / self._x_scale[:, None])
        except np.linalg.LinAlgError:
            return None

    def _contact_force(self) -> float:
        """The bearing's asperity contact force (N) after its last step."""
        return self._bearing_after[0]

    def _min_clearance(self) -> float:
        """The bearing's minimum clearance (m) after its last step (inf for a bearing without the output)."""
        return self._bearing_after[1]

    def _strong_step(self, t: float, h: float, depth: int = 0, needed: int = 0) -> StepReport:
        """Iterate the step to convergence; if it does not converge, redo it as two half steps.

        Contact switching can leave the fixed point of a long step without a solution the iteration
        finds; halving the step (up to ``max_halvings`` times) restores a contraction. A step in contact
        whose contact error the last accepted step predicts to be too large (:meth:`predicted_contact_ratio`)
        is split without an attempt. ``needed`` is the halvings the step is known to need to converge (its
        ancestors' failures other than a contact not resolved): the report's depth, the step memory's count.
        The FMUs declare canHandleVariableCommunicationStepSize.
        """
        can_halve = depth < self.settings.max_halvings
        if can_halve and self.predicted_contact_ratio(h) > 1.0:
            return self._halves(t, h, depth, needed)
        s_state = self.structure.get_state()
        b_state = self.bearing.get_state()
        try:
            try:
                report = self._converge(t, h, s_state, b_state, can_halve)
                report.depth = needed
                return report
            except CouplingError as error:
                if not can_halve:
                    raise
                if error.reason != "contact":
                    needed = depth + 1
            self.structure.set_state(s_state)
            self.bearing.set_state(b_state)
            return self._halves(t, h, depth, needed)
        finally:
            self.structure.free_state(s_state)
            self.bearing.free_state(b_state)

    def _halves(self, t: float, h: float, depth: int, needed: int) -> StepReport:
        return StepReport.combined([self._strong_step(t, h / 2, depth + 1, needed),
                                    self._strong_step(t + h / 2, h / 2, depth + 1, needed)])

    def predicted_contact_ratio(self, h: float) -> float:
        """The contact error of a step h from the end of the last accepted one, over the error allowed, as the
        last accepted step's (``contact_curvature``) scales: e ~ h (h + h_prev) |f''| / 2 (module docstring);
        0 where the last step ended out of contact or the contacts are not resolved."""
        return self.contact_curvature * h * (h + self.previous_step[0])

    def contact_deviation(self, h: float, force: float) -> float:
        """e (N): how far the contact force at the end of a step of length h, ``force``, and the step's linear load
        path are off the extrapolation of the two samples before (module docstring); 0 out of contact."""
        f0 = self.contact_force
        if f0 == 0.0 and force == 0.0:
            return 0.0
        h_prev, f_prev = self.previous_step
        slope = (f0 - f_prev) / h_prev if h_prev > 0.0 else 0.0
        deviation = abs(force - max(0.0, f0 + slope * h))
        if slope < 0.0 and f0 + slope * h < 0.0:
            # the extrapolation leaves the contact at tau = -f0 / slope inside the step, where the step's load
            # path (linear from f0 to the end-of-step force) still carries part of f0
            tau = -f0 / slope
            deviation = max(deviation, f0 + (force - f0) * tau / h)
        return deviation

    def _converge(self, t: float, h: float, s_state, b_state, can_halve: bool) -> StepReport:
        """Iterate the step and accept it; a step whose contact force is not resolved (module docstring) is
        given up for a halving or, at the smallest sub-step, kept, or iterated again as an impact step where it
        does not follow the contact at all."""
        resolving = self.settings.resolves_contacts
        f0 = self.contact_force
        impact = self._impact and self.contact and (not resolving or self.unfollowed)
        # a step from flight ends with a contact error of its whole end-of-step force (contact_deviation)
        onset = (ONSET_MARGIN * self.settings.contact_tolerance * self._contact_floor
                 if resolving and can_halve and f0 == 0.0 else math.inf)
        report, x = self._iterate(t, h, s_state, b_state, impact, can_halve, onset)
        force = self._contact_force()
        ratio = 0.0     # the contact error over the error allowed
        if not resolving:
            redo = not impact and force > 0.0
        elif impact:    # a contact not followed, taken by impact steps while it is heavier than the floor
            redo = False
        else:
            deviation = self.contact_deviation(h, force)
            ratio = deviation / (self.settings.contact_tolerance * max(f0, force, self._contact_floor))
            if ratio > 1.0:
                if can_halve:
                    raise CouplingError(f"contact force not resolved at t = {t + h:.9g} s (step {h:.3g} s)",
                                        "contact")
                self.unresolved_steps += 1
            redo = deviation > UNFOLLOWED * max(f0, force) and force > 0.0
        if redo and self._impact:
            self.structure.set_state(s_state)
            self.bearing.set_state(b_state)
            impact = True
            again, x = self._iterate(t, h, s_state, b_state, impact, can_halve)
            report = StepReport(report.iterations + again.iterations, again.residual)
            force = self._contact_force()
        self.acceleration.end_step()
        h_prev = self.previous_step[0]
        self._accept(x, impact, h)
        # resolving, a step is an impact step only in a contact it does not follow
        self.unfollowed = resolving and impact and force > self._contact_floor
        self.contact_curvature = ratio / (h * (h + h_prev)) if self.contact and not impact else 0.0
        return report

    def _iterate(self, t: float, h: float, s_state, b_state, impact: bool = False,
                 can_halve: bool = False, onset: float = math.inf) -> tuple[StepReport, np.ndarray]:
        """Passes until converged: (report, the converged x); the step is not accepted yet. A first pass that
        ends with a contact force above ``onset`` (N) gives the step up for a halving: a step from flight
        that far into a contact is far off its solution, and would not be accepted at it either."""
        acc = self.acceleration
        acc.start_step()
        x = self._predict()
        # the bearing's K at the step's start (the end of the last accepted step), where the chord may serve it
        stiffness = self._read_stiffness() if self.contact and self.chord_rest == 0 else None
        attitude_prev = None
        residual = np.inf
        residuals: list[float] = []
        best = (np.inf, x, x)        # (misfit, x, H(x)) of the pass closest to its image
        misfit_prev, slow = np.inf, 0  # slow: passes in a row that contracted the misfit by less than chord_rate
        window = self.settings.stall_window
        for k in range(1, self.settings.max_iterations + 1):
            if k > 1:
                self.structure.set_state(s_state)
                self.bearing.set_state(b_state)
            x_pass = x
            try:
                hx, ys = self._pass(t, h, x, impact)
            except FmuStepDiscarded as exc:  # an FMU refused this step: a shorter one may do
                raise CouplingError(f"step of {h:.3g} s at t = {t:.9g} s rejected: {exc}", "rejected") from None
            if k == 1 and self._contact_force() > onset:
                raise CouplingError(f"contact force not resolved at t = {t + h:.9g} s (step {h:.3g} s): the first "
                                    f"pass from flight ends {self._contact_force():.3g} N into a contact", "contact")
            residual = self._residual(x, hx)
            misfit = float(np.max(np.abs(hx - x) / self._x_scale))   # unlike the residual, not bounded by 1
            attitude = ys[:3]
            change = 0.0 if attitude_prev is None else float(np.max(np.abs(attitude - attitude_prev) / self._a_scale))
            if residual < self.settings.tolerance and change < self.settings.tolerance:
                return StepReport(k, residual), x
            attitude_prev = attitude
            residuals.append(residual)
            if can_halve and k == 1 and residual > LOST:
                # a first pass whose load is 1e5 preloads (2.45 kN) is out of reach, not merely far: the passes after
                # it go wilder (docs/coupling.md, "Step halving"), so the step is halved without them
                load = float(np.max(np.abs(hx[:3]) / self._x_scale[:3]))
                if load > self.settings.lost_load:
                    raise CouplingError(
                        f"strong coupling lost at t = {t + h:.9g} s (step {h:.3g} s): the first pass's bearing load "
                        f"is {load:.3g} times the preload (lost_load {self.settings.lost_load:g})", "lost")
            slow = slow + 1 if misfit > self.settings.chord_rate * misfit_prev else 0
            misfit_prev = misfit
            if misfit < best[0]:
                best = (misfit, x, hx)
            if k == 1 and residual > self.settings.chord_above and stiffness is not None:
                model = self._model_chord(t, h, x, ys, s_state, impact, stiffness)
                if model is not None:
                    acc = model
                    self.chord_steps += 1
            elif acc is not self.acceleration and (misfit > 2.0 * best[0] or slow >= 2):
                # the chord diverges or creeps: the model misleads (a stiffness from before a contact closed, a
                # squeeze film that built up within the step); IQN-ILS from the best pass so far
                acc = self.acceleration
                _, x, hx = best
                self.chord_rest = self.settings.chord_rest   # its halves, if it is halved, start without it
            if can_halve and len(residuals) == self.settings.lost_passes and min(residuals) > LOST:
                # not one pass near the fixed point: a slider landing at metres per second goes microns into
                # the disk within the step under any load the iteration has tried (10^7 N of contact from the
                # predictor, 10^17 N after it in case III); half the step brings it into reach
                raise CouplingError(
                    f"strong coupling lost at t = {t + h:.9g} s (step {h:.3g} s): the first {k} passes all left "
                    f"relative interface residuals above {LOST:g}", "lost")
            if (can_halve and len(residuals) > 2 * window
                    and min(residuals[-window:]) >= min(residuals[:-window])):
                # no progress over the last `window` passes (an impact the step cannot resolve): a
                # shorter step, now, rather than the remaining passes
                raise CouplingError(
                    f"strong coupling stalls at t = {t + h:.9g} s (step {h:.3g} s): the relative interface "
                    f"residual has not fallen below {min(residuals):.3g} in the last {window} of {k} passes",
                    "stalled")
            x_next = acc.update(x / self._x_scale, hx / self._x_scale) * self._x_scale
            if (self.settings.update_test and residual < self.settings.tolerance and acc.estimates_error
                    and x is x_pass and self._residual(x, x_next) < self.settings.tolerance):
                # the quasi-Newton update is the strategy's estimate of x's error: x is converged without
                # the pass that would only confirm that the attitude no longer changes
                return StepReport(k, residual), x
            x = x_next
        raise CouplingError(
            f"strong coupling did not converge at t = {t + h:.9g} s after {self.settings.max_iterations} "
            f"iterations (step {h:.3g} s, {self.settings.max_halvings} halvings allowed): relative interface "
            f"residual {residual:.3g} > tolerance {self.settings.tolerance:g}. "
            f"Try a smaller --dt or another --acceleration.")

    def _accept(self, x: np.ndarray, impact: bool, h: float) -> None:
        self.history = [self.history[-1], x]
        force = self._contact_force()
        # the impulse as the structure's integrator takes the load: h f1 in an impact step (its Newmark
        # member), the trapezoidal rule over the step otherwise
        self.contact_impulse += h * (force if impact else 0.5 * (self.contact_force + force))
        self.previous_step = (h, self.contact_force)
        self.contact_force = force
        self.contact = force > 0.0
        self.step_peak_force = max(self.step_peak_force, force)
        self.step_lowest_clearance = min(self.step_lowest_clearance, self._min_clearance())
        self.impact_steps += int(impact)
        self.chord_rest = max(self.chord_rest - 1, 0)

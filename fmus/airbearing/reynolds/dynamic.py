"""Time-dependent air bearing: the generalized Reynolds equation with its squeeze term, stepped implicitly.

Equation (operating.py for the scaling, reynolds.py for the finite volumes):

    sigma d(PH)/dtau + div(Lambda P H - Q P H^3 grad P) = 0,      tau = omega t,

with the slider attitude prescribed at every instant. The spacing H follows the attitude
interpolated **linearly** between the start-of-step and end-of-step inputs of a communication
step (docs/interface.md, "Time convention").

Time scheme: **BDF2** (second-order backward differentiation, A-stable and L-stable, so contact
impacts and lift-off do not ring as they would with Crank-Nicolson), with variable steps. For the
sub-step dtau_n = omega dt_n and r = dt_n / dt_(n-1),

    d(PH)/dtau ~ alpha (PH)^(n+1) - history,
    alpha   = (1 + 2r) / ((1 + r) dtau_n),
    history = ((1 + r) (PH)^n - r^2/(1 + r) (PH)^(n-1)) / dtau_n,

the TimeTerm of reynolds.AirBearing. The run starts from the steady solution, where
(PH)^(-1) = (PH)^0 is exact, so the first step is second order too.

Sub-stepping: a communication step h is split into n equal sub-steps with

    n = max(ceil(h / max_substep), ceil(m h / (h_prev motion_fraction))),  1 <= n <= max_substeps,
    m = max_i |dh_i| / c_i,

the largest relative spacing change over the grid nodes i during the previous communication step (of
length h_prev): dh_i the node's spacing change, c_i its clearance at the step's end, not below
``substep_clearance`` (10 nm). Each node's spacing so changes by about ``motion_fraction`` of itself
per sub-step at most. Until session 10, m was the largest change at the slider's corners over the
least clearance anywhere: a slider pitching or rolling about a corner in contact (its leading edge
moving tens of nanometres per microsecond at a hundred nanometres of clearance, the corner still)
took the cap's 16 sub-steps (the cap until session 13) where each node needs one or two (a case III
corner-contact window replayed through the bearing: 186 sub-steps instead of 1495, loads within
1.3e-3 of their peak against a 4x finer reference; docs/airbearing_dynamic.md). Where the clearance
is below ten nanometres it is so at a corner, whose film carries little of the load against the rest
of the air bearing and the asperity contact (and is floored at ``min_film``), so resolving its
relative change there buys no accuracy: with c_i floored at the film floor (0.3 nm) instead, a
corner rolled into contact takes up to 4 sub-steps per step instead of 1 (twice the work in all) for
loads within 1.5e-5 of their peak (air part within 1.1e-3), and a landing-like approach at 0.1 m/s
in 20 ns steps 2.5x the sub-steps for loads within 5e-6 of their peak
(tests/test_reynolds_dynamic.py). The count depends on the saved state only, never on the step's
input, so a coupling iteration sees a smooth bearing.

Nonlinear solve per sub-step: **modified (chord) Newton** with a kept sparse LU factorization of
the Jacobian of the time-discrete residual,

    P_(k+1) = P_k - J_0^-1 R(P_k),

each iteration costing one residual and one pair of triangular solves. The iteration starts from
the quadratic extrapolation of P through the last three sub-steps, corrected by S (a - a_x), with
a_x the same extrapolation of the attitude and S = dP/da the step sensitivity at the kept
factorization (three extra solves per factorization), and stops when the last correction, or
the error it leaves (observed contraction rate times the correction), is below
tol max(1, max P). Refresh rule:

1. before the first iteration, when the spacing at some grid node has changed since the
   factorization by more than ``refresh_motion`` times that node's clearance (the lesser of the
   sub-step's start and end, not below ``refresh_clearance``: the *refresh distance*; until
   session 10 the corners' largest change against the least clearance), or the time coefficient
   alpha changed by more than 30 %, the kept factorization becomes that of the sub-step's
   *anchored point* (below); if the attitude is
   more than the same distance from that point too, the iteration starts with Newton-Krylov steps
   (up to KRYLOV_REACH = 3 times that distance; farther, the Jacobian is factorized at the
   start-of-sub-step pressure and the end-of-sub-step attitude);
2. when an iteration contracts by less than ``refresh_rate`` (|dP_k| > refresh_rate |dP_(k-1)|),
   ``max_chord`` iterations have not converged, a node's correction had to be bounded to keep the
   pressure positive (node-wise, P never drops below a tenth of its value in one iteration), or a
   chord correction did not reduce |R| (it is then discarded), the iteration goes on with
   Newton-Krylov steps until it converges.

A **Newton-Krylov step** assembles the Jacobian J at the iterate and solves J dP = -R by GMRES,
right-preconditioned with the kept LU, to ``krylov_tolerance`` (inexact Newton); only when GMRES
needs more than ``krylov_iterations`` iterations (the kept LU too far off to precondition) is J
factorized at the iterate, and the sub-step goes on without Krylov. Newton steps are globalized
by backtracking on |R| (halving the correction until |R| decreases). ``krylov_iterations = 0``
refactorizes at the iterate instead, as ``refresh_point = "iterate"`` does in rule 1 (with
``refresh_clearance = 0`` and ``max_step_ratio = inf``: the session-2 solver).

Refresh point. A coupling master restores the start-of-step state s0 before every pass of a step
and changes the input between passes, so a Jacobian built at an iterate is never reused by the
next pass. The anchored point of the sub-step ending tau after s0 is a function of s0, tau and
alpha only: the pressure of s0 and its attitude extrapolated at its last rate,
a0 + tau (a0 - a_old) / dt_last. Its factorization is cached under a digest of the point, so all
passes of a step share it (the cache holds ``cached_factorizations`` plus 2 ``max_substeps``
entries: the anchored points and the pass points below). Near contact the clearance in rule 1 is floored at ``refresh_clearance`` (5 nm): the
kept Jacobian stays good while the corner moves 1 nm (measured: the chord iterations per step do
not grow), where the 0.3 nm film floor refactorized at every sub-step of every pass.

Pass points. Where a sub-step is beyond the anchored point's reach (a landing: the anchored point
extrapolates the start-of-step rate and knows nothing of the deceleration within the step) rule 1
factorizes at the iterate. Each such iterate point is kept under its sub-step's anchored point,
and a later coupling pass of the same step whose attitude lies within the refresh distance of it
takes it instead of factorizing again (``refresh_shared``): the converging passes of a step differ
by far less than that. In a case III landing window 41 % fewer factorizations, 15 % less wall time
(the passes before convergence differ by a median 13 refresh distances and find none;
docs/airbearing_dynamic.md). A GMRES failure (rule 2) factorizes at its iterate without keeping
it: such points served 3 of about 1066 failures in that window (kept until session 10).

Warm start (session 21). The passes of one step differ by the coupling's correction alone, yet each
started its chord iteration from the same extrapolation of the restored state. A sub-step of a
communication step is keyed by its step's start state s0, its end time tau after s0, its alpha
and its order; each pass through it is kept (the last ``KEPT_PASSES``), and a later pass whose end
attitude is nearer to a kept pass's than to the extrapolated attitude (the largest change at the
slider's corners) starts from that pass's converged pressure moved by the kept factorization's S,
P_e + S (a - a_e) (floored at P_e / 2 as the predictor is); otherwise from the extrapolation as the
first pass does. In case III's flight after the bounces (restored at 2.1 ms, run to 2.6 ms) the
later passes take 2.8 instead of 4.1 chord iterations per sub-step and the window 12 % less wall
time; in case I's shock 1.19 instead of 1.27 (docs/airbearing_dynamic.md). A later sub-step of a
pass starts from another state than the kept pass did; its start is a guess all the same (adding
that difference to it measured no better). ``warm_start = False`` starts every pass from the
extrapolation.

Step ratio. Variable-step BDF2 is zero-stable only for step ratios r < 1 + sqrt(2) (Grigorieff
1983, Numer. Math. 42, 359); a sub-step longer than ``max_step_ratio`` times the last one (the
first full step after a master halved its steps) is taken with backward Euler, counted in
``ratio_euler_steps``. BDF2 is not positivity preserving either: when its discrete solution
would need a non-positive pressure (a corner landing at metres per second, a film opening
fast), the bounded iteration stalls; the sub-step is then taken with backward Euler
(alpha = 1/dtau, history = (PH)^n / dtau; its upwinded matrix keeps P > 0), counted in
``euler_steps``. A sub-step that converges with neither scheme in ``max_iterations`` iterations
is split in two (at most ``max_bisections`` levels) before a TransientConvergenceError.

Determinism: the refresh point (P, attitude, alpha) is part of the state, the anchored point is
a function of the state, GMRES is deterministic, and factorizations are rebuilt from their point
when not cached (an iterate point's key is unique to the instance, so a state deserialized
elsewhere rebuilds its own). A step is therefore a deterministic function of (state, input) and
of what earlier passes from the same state left: the pass points (a pass takes the first one kept
within reach) and the kept passes of the warm start. A sub-step that repeats a kept pass exactly
(the same start state, end attitude and length) returns that pass's result, so restoring a saved
state and repeating a step with the same input is bit-identical; the first pass of a step finds
neither, hence a resumed run repeats the uninterrupted one; and a pass that took another pass's
point or start differs from one that did not by the chord tolerance.

Contact: the Reynolds film spacing is floored at ``min_film`` (a fraction of a nanometre, below
the roughness scale where the smooth-film equation ends); where the slider reaches or penetrates
the disk, hdi.GreenwoodWilliamson carries the load. Head-disk forces (hdi.py) are added to the
air bearing load. The Fukui-Kaneko flow factor is used in a continuous form
(continuous_flow_factor): the published fit's small jumps stall Newton's method.

Linearization (stiffness and squeeze damping at the current state): the steady equations
linearized about the current pressure field and attitude, K = -dload/da by the direct
sensitivity and C = -dload/d(da/dt) from the low-frequency squeeze source
(sigma/omega)(H dP/da + P dH/da) (static.py), plus the HDI stiffness. At a steady state they are
the static stiffness and damping exactly.
"""
from __future__ import annotations

import hashlib
import math
import time
import uuid
from collections import OrderedDict
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.sparse.linalg as spla

from .flow_factor import FUKUI_KANEKO_FIT, FlowFactor, get_flow_factor, poiseuille_flow_rate
from .hdi import HdiLoads, HdiModel, SubCells
from .reynolds import AirBearing, ConvergenceError, TimeTerm
from .spacing import Attitude, corner_arms
from .static import StaticSolver

#: film spacing floor of the Reynolds equation (m), default
MIN_FILM = 0.3e-9


class TransientConvergenceError(RuntimeError):
    """A time step of the bearing did not converge even with fresh Jacobians and bisection."""


#: relative width (in ln D) of the blend that makes the Fukui-Kaneko fit continuous at its piece ends
FK_BLEND = 0.05
_BLEND_LO, _BLEND_HI = math.exp(-FK_BLEND / 2), math.exp(FK_BLEND / 2)


def _fk_piece(coef, D, derivative=True):
    """(q, dq/dD or None) of one piece of the fit, q = a D + b + c/D + e/D^2."""
    a, b, c, e = coef
    q = a * D + b + c / D + e / D**2
    return q, (a - c / D**2 - 2.0 * e / D**3 if derivative else None)


def _continuous_fk_rate(D, derivative=True):
    """Fukui-Kaneko Poiseuille flow rate q(D) with the fit's jumps at D = 5 and 0.15 blended out, and dq/dD.

    Within |ln(D / D_b)| < FK_BLEND / 2 of a piece boundary D_b, q = (1 - w) q_lower + w q_upper
    with the smoothstep weight w = 3s^2 - 2s^3 of s = ln(D/D_b)/FK_BLEND + 1/2; elsewhere it is
    flow_factor.poiseuille_flow_rate. dq/dD is None unless ``derivative``.
    """
    q, dq = poiseuille_flow_rate(D, derivative)
    for (bound, upper), (_, lower) in zip(FUKUI_KANEKO_FIT[:-1], FUKUI_KANEKO_FIT[1:]):
        m = np.flatnonzero((D > bound * _BLEND_LO) & (D < bound * _BLEND_HI))
        if not m.size:
            continue
        d = D[m]
        q[m], dqm = _fk_blend(bound, upper, lower, d, derivative)
        if derivative:
            dq[m] = dqm
    return q, dq


def _fk_blend(bound, upper, lower, d, derivative=True):
    """(q, dq/dD or None) of the smoothstep blend of the pieces ``lower`` and ``upper`` at ``bound`` (_continuous_fk_rate)."""
    sm = np.log(d / bound) / FK_BLEND + 0.5
    w = sm * sm * (3.0 - 2.0 * sm)
    qu, dqu = _fk_piece(upper, d, derivative)
    ql, dql = _fk_piece(lower, d, derivative)
    if not derivative:
        return (1.0 - w) * ql + w * qu, None
    dw = 6.0 * sm * (1.0 - sm) / (FK_BLEND * d)
    return (1.0 - w) * ql + w * qu, (1.0 - w) * dql + w * dqu + dw * (qu - ql)


_FK_TOP, _FK_MID, _FK_LOW = FUKUI_KANEKO_FIT[0][1], FUKUI_KANEKO_FIT[1][1], FUKUI_KANEKO_FIT[2][1]
_FK_TOP_BOUND, _FK_MID_BOUND = FUKUI_KANEKO_FIT[0][0], FUKUI_KANEKO_FIT[1][0]


def _fk_top_rate(D: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(1/D, q) of the fit's top piece (D > 5) on every face: q = a D + b + r (c + e r), r = 1/D, evaluated in
    place in poiseuille_flow_rate's order (the same floating-point operations, so the same values)."""
    r = 1.0 / D
    a, b, c, e = _FK_TOP
    q = a * D
    q += b
    t = e * r
    t += c
    t *= r
    q += t
    return r, q


def _continuous_fk_rate_value(D):
    """q(D) of _continuous_fk_rate alone, piece by piece on the faces each piece needs (most faces of a
    flying film lie on the top piece, D > 5): the same floating-point operations per face, so the same values."""
    D = np.asarray(D, float)
    r, q = _fk_top_rate(D)
    below = np.flatnonzero(D < _FK_TOP_BOUND * _BLEND_HI)
    if below.size:
        d, rb = D[below], r[below]
        a, b, c, e = _FK_MID
        qb = a * d + b + rb * (c + e * rb)
        band = np.flatnonzero(d > _FK_TOP_BOUND * _BLEND_LO)
        if band.size:    # the blend at D = 5
            qb[band] = _fk_blend(_FK_TOP_BOUND, _FK_TOP, _FK_MID, d[band], False)[0]
        low = np.flatnonzero(d < _FK_MID_BOUND * _BLEND_HI)
        if low.size:     # the blend at D = 0.15 (all of them, usually) and the lowest pieces
            dl = d[low]
            if dl.min() > _FK_MID_BOUND * _BLEND_LO:
                qb[low] = _fk_blend(_FK_MID_BOUND, _FK_MID, _FK_LOW, dl, False)[0]
            else:
                qb[low] = _continuous_fk_rate(dl, False)[0]
        q[below] = qb
    return q


def _continuous_fk_rate_and_slope(D):
    """(q, dq/dD) of _continuous_fk_rate, the top piece (D > 5, most faces of a flying film) evaluated in
    place on every face and the faces below its blend by _continuous_fk_rate: the same floating-point
    operations per face, so the same values."""
    D = np.asarray(D, float)
    r, q = _fk_top_rate(D)
    a, _, c, e = _FK_TOP
    dq = 2.0 * e * r         # a - r r (c + 2 e r)
    dq += c
    t = r * r
    t *= dq
    dq = a - t
    below = np.flatnonzero(D < _FK_TOP_BOUND * _BLEND_HI)
    if below.size:
        q[below], dq[below] = _continuous_fk_rate(D[below], True)
    return q, dq


def _continuous_fukui_kaneko(D, derivative=True):
    """Fukui-Kaneko Q = 6 q / D with q of _continuous_fk_rate (the fit's jumps blended out), and dQ/dD.

    A discontinuous residual stalls Newton's method when a face's D sits on a piece boundary (seen in
    coupled shock runs), so the transient bearing uses this form. Returns (Q, dQ/dD), dQ/dD None
    unless ``derivative``.
    """
    q, dq = _continuous_fk_rate_and_slope(D) if derivative else _continuous_fk_rate(D, False)
    Q = 6.0 * q / D
    return Q, (6.0 * dq / D - Q / D if derivative else None)


def continuous_flow_factor(name: str | FlowFactor) -> FlowFactor:
    """The flow factor ``name``, with Fukui-Kaneko made continuous (_continuous_fukui_kaneko)."""
    ff = get_flow_factor(name)
    if ff.name != "fukui-kaneko":
        return ff
    return FlowFactor("fukui-kaneko", _continuous_fukui_kaneko,
                      ff.reference + "; piece ends blended over 5 % of ln D (hddshock dynamic.py)",
                      _continuous_fk_rate_value)


class FilmBearing(AirBearing):
    """AirBearing whose Reynolds film spacing is floored at ``min_film`` so contact never breaks it.

    The flow factor is continuous_flow_factor(slip): Fukui-Kaneko without the fit's jumps.

    ``spacing_fields`` returns the floored half-face and cell-average spacings (the film) and the
    true nodal clearance, which may be zero or negative in contact.
    """

    def __init__(self, design, conditions, *args, slip="fukui-kaneko", min_film: float = MIN_FILM, **kwargs):
        super().__init__(design, conditions, *args, slip=continuous_flow_factor(slip), **kwargs)
        if not (math.isfinite(min_film) and min_film > 0):
            raise ValueError(f"min_film = {min_film!r} m must be positive (the film spacing floor in contact)")
        self.min_film = min_film
        self.cells = cells = SubCells(self.design, self.grid.x, self.grid.y)
        self._cell_static = cells.cell_average(cells.samples.static) / self.h_m
        self._cell_sens = [cells.cell_average(v) / self.h_m for v in cells.samples.sensitivities()]
        self._lowest_static = float(min(cells.samples.static.min(), self.faces.surf.static.min()))
        self._corner_arms = corner_arms(self.design)
        self._face_sens = None

    def _lowest(self, a: np.ndarray) -> float:
        """A lower bound of the spacing (m) of every face and sub-cell sample at the attitude a."""
        return self._lowest_static + float(np.min((self._corner_arms * a).sum(axis=1)))

    def spacing_fields(self, attitude: Attitude):
        a = attitude.as_array()
        lowest = self._lowest(a)
        hf = self.faces.surf.spacing(attitude)
        if lowest > self.min_film:   # no sample can reach the floor: the cell average is linear in the attitude
            sens = self._cell_sens
            H_cell = self._cell_static + a[0] * sens[0] + a[1] * sens[1] + a[2] * sens[2]
        else:
            hf = np.maximum(hf, self.min_film)
            hq = np.maximum(self.cells.samples.spacing(attitude), self.min_film)
            H_cell = self.cells.cell_average(hq) / self.h_m
        hf /= self.h_m      # a new array either way (spacing, np.maximum)
        return hf, H_cell.reshape(self.shape), self.cells.nodes.spacing(attitude).reshape(self.shape)

    def film_sensitivities(self, attitude: Attitude):
        """d(H_face, H_cell)/d(h, pitch, roll): lists of 3 arrays (1/m, 1/rad), zero where floored."""
        if self._lowest(attitude.as_array()) > self.min_film:   # nothing floored: the constant sensitivities
            if self._face_sens is None:
                self._face_sens = [s / self.h_m for s in self.faces.surf.sensitivities()]
                for sens in self._face_sens + self._cell_sens:   # shared by every caller: read-only
                    sens.flags.writeable = False
            return list(self._face_sens), [c.reshape(self.shape) for c in self._cell_sens]
        f_on = self.faces.surf.spacing(attitude) > self.min_film
        q_on = self.cells.samples.spacing(attitude) > self.min_film
        face = [s * f_on / self.h_m for s in self.faces.surf.sensitivities()]
        cell = [self.cells.cell_average(s * q_on).reshape(self.shape) / self.h_m
                for s in self.cells.samples.sensitivities()]
        return face, cell


#: where refresh rule 1 builds the new Jacobian (module docstring, "Refresh point")
REFRESH_POINTS = ("anchored", "iterate")
#: passes kept per sub-step for the warm start and for repeats (a rollback repeats one of them bit-identically)
KEPT_PASSES = 8
#: rule 1 preconditions Newton-Krylov with the anchored LU up to this multiple of the refresh distance
KRYLOV_REACH = 3.0


@dataclass(frozen=True)
class TransientSettings:
    """Time stepping and nonlinear-solve controls (module docstring)."""

    tolerance: float = 1e-6          # chord iteration: last correction (or the error it leaves) <= tol max(1, max P)
    max_substep: float = 1e-6        # s
    motion_fraction: float = 0.25    # spacing change per sub-step / minimum clearance
    substep_clearance: float = 1e-8  # m: the sub-step rule's clearance is not taken below this
    max_substeps: int = 8
    max_chord: int = 8
    refresh_rate: float = 0.3
    refresh_motion: float = 0.2
    max_iterations: int = 40
    max_bisections: int = 4
    cached_factorizations: int = 4
    refresh_point: str = "anchored"  # rule 1 refactorizes at the "anchored" point (of the step's start) or "iterate"
    refresh_clearance: float = 5e-9  # m: rule 1's motion test uses max(clearance, refresh_clearance, min_film)
    max_step_ratio: float = 1 + math.sqrt(2)   # BDF2 up to this sub-step ratio (zero-stability); backward Euler above
    krylov_iterations: int = 10      # Newton steps by GMRES preconditioned with the kept LU, at most this many
    krylov_tolerance: float = 1e-3   # GMRES: relative residual of the Newton equation (inexact Newton)
    warm_start: bool = True          # a later coupling pass of a step may start from an earlier pass's pressure

    def __post_init__(self):
        checks = (("solver.tolerance", self.tolerance, 0.0, 1e-3),
                  ("solver.max_substep", self.max_substep, 0.0, math.inf),
                  ("solver.motion_fraction", self.motion_fraction, 0.0, math.inf))
        for name, value, lo, hi in checks:
            if not (math.isfinite(value) or value == math.inf) or not (lo < value <= hi):
                raise ValueError(f"{name} = {value!r} must be in ({lo:g}, {hi:g}]")
        if self.max_substeps < 1:
            raise ValueError(f"solver.max_substeps = {self.max_substeps!r} must be at least 1")
        if not (math.isfinite(self.substep_clearance) and self.substep_clearance >= 0):
            raise ValueError(f"solver.substep_clearance = {self.substep_clearance!r} m must be >= 0")
        if not (math.isfinite(self.refresh_clearance) and self.refresh_clearance >= 0):
            raise ValueError(f"solver.refresh_clearance = {self.refresh_clearance!r} m must be >= 0")
        if not self.max_step_ratio >= 1:   # also refuses NaN; inf: BDF2 at any ratio
            raise ValueError(f"solver.max_step_ratio = {self.max_step_ratio!r} must be at least 1")
        if self.krylov_iterations < 0:
            raise ValueError(f"solver.krylov_iterations = {self.krylov_iterations!r} must be >= 0 (0: no Krylov)")
        if not (0 < self.krylov_tolerance < 1):
            raise ValueError(f"solver.krylov_tolerance = {self.krylov_tolerance!r} must be in (0, 1)")
        if self.refresh_point not in REFRESH_POINTS:
            raise ValueError(f"solver.refresh_point = {self.refresh_point!r}: choose {' or '.join(REFRESH_POINTS)}")


def _extrapolation_weights(h: float, h1: float, h2: float) -> tuple[float, float, float]:
    """Weights of (y_n, y_(n-1), y_(n-2)) extrapolating to t_n + h through steps h1 = t_n - t_(n-1), h2 before.

    Quadratic (Lagrange) with both past steps, linear with one, constant with none.
    """
    if h1 <= 0:
        return 1.0, 0.0, 0.0
    if h2 <= 0:
        return 1.0 + h / h1, -h / h1, 0.0
    return ((h + h1) * (h + h1 + h2) / (h1 * (h1 + h2)), -h * (h + h1 + h2) / (h1 * h2),
            h * (h + h1) / (h2 * (h1 + h2)))


def _freeze_arrays(obj) -> None:
    """Make the arrays of a state read-only: a state is a value, never changed after it is made."""
    for name in obj.__dataclass_fields__:
        value = getattr(obj, name)
        if isinstance(value, np.ndarray):
            value.flags.writeable = False


def _share_arrays(obj, memo):
    """The deep copy of a frozen dataclass whose arrays are read-only (_freeze_arrays): arrays and nested
    states are shared, flat dicts copied. Saving an FMU state then copies no arrays, and a restored one
    cannot be changed through the running instance (every step makes new arrays)."""
    out = {}
    for name in obj.__dataclass_fields__:
        value = getattr(obj, name)
        if isinstance(value, dict):
            value = dict(value)
        elif isinstance(value, np.ndarray) and value.flags.writeable:   # unpickled: not frozen yet
            value = value.copy()
        out[name] = value
    return type(obj)(**out)


def preconditioned_gmres(matvec, precondition, b: np.ndarray, rtol: float, max_iter: int):
    """(x, iterations) with |b - A x| <= rtol |b| by right-preconditioned GMRES from x = 0, x None if not reached.

    scipy's GMRES (one cycle of at most ``max_iter`` Arnoldi iterations, no restart) on A M y = b, then
    x = M y: ``matvec`` applies A, ``precondition`` applies M ~ A^-1 (here the triangular solves of a
    kept LU of a nearby Jacobian). Preconditioning on the right keeps GMRES minimizing the true
    residual b - A x, so the tolerance does not depend on M (scipy's own ``M`` argument
    preconditions on the left, where it judges a preconditioned residual).
    """
    n = b.size
    AM = spla.LinearOperator((n, n), matvec=lambda v: matvec(precondition(v)), dtype=float)
    iterations = [0]

    def count(_):
        iterations[0] += 1

    y, info = spla.gmres(AM, b, rtol=rtol, atol=0.0, restart=max_iter, maxiter=1, callback=count,
                         callback_type="pr_norm")
    return (precondition(y) if info == 0 else None), iterations[0]


@dataclass(frozen=True)
class JacobianPoint:
    """Where the kept factorization was built: the iterate, the attitude and the time coefficient."""

    key: str                     # unique to the TransientBearing that built it and the factorization
    P: np.ndarray
    attitude: np.ndarray
    alpha: float

    __deepcopy__ = _share_arrays

    def __post_init__(self):
        _freeze_arrays(self)


@dataclass(frozen=True)
class TransientState:
    """Everything a step depends on; flat nodal arrays, read-only (a value: copies for rollback share them)."""

    time: float
    attitude: np.ndarray         # (h, pitch, roll) at ``time``
    P: np.ndarray                # p / p_a at ``time``
    PH: np.ndarray               # P * H_cell at ``time``
    P_old: np.ndarray            # at the previous sub-step
    PH_old: np.ndarray
    attitude_old: np.ndarray
    P_older: np.ndarray          # two sub-steps back (quadratic predictor)
    attitude_older: np.ndarray
    dt_last: float               # the last sub-step (s); 0 before the first step
    dt_before: float             # the sub-step before it (s); 0 if none
    motion: float                # largest relative spacing change over the slider in the last communication step (1)
    step_last: float             # length of the last communication step (s)
    min_clearance: float         # at ``time`` (m)
    jacobian: JacobianPoint | None = None
    counters: dict = field(default_factory=lambda: {"steps": 0, "substeps": 0, "chord_iterations": 0,
                                                     "factorizations": 0, "last_substeps": 0,
                                                     "bisections": 0})

    __deepcopy__ = _share_arrays

    def __post_init__(self):
        _freeze_arrays(self)


#: what a sub-step depends on besides its end attitude and length
_SUBSTEP_INPUTS = ("attitude", "P", "PH", "P_old", "PH_old", "attitude_old", "P_older", "attitude_older")


@dataclass(frozen=True)
class EarlierPass:
    """A coupling pass through a sub-step of a communication step: where it started, where it ended, and its
    result, kept for the later passes of the step (module docstring, "Warm start")."""

    start: TransientState
    a_end: np.ndarray
    dt: float
    result: TransientState

    def repeated_by(self, s: TransientState, a_end: np.ndarray, dt: float) -> bool:
        """Whether the sub-step from ``s`` to ``a_end`` in ``dt`` is this one exactly (a rollback's repeat)."""
        start = self.start
        if dt != self.dt or not np.array_equal(a_end, self.a_end):
            return False
        if (s.time, s.dt_last, s.dt_before) != (start.time, start.dt_last, start.dt_before):
            return False
        if (s.jacobian and s.jacobian.key) != (start.jacobian and start.jacobian.key):
            return False
        return all(getattr(s, f) is getattr(start, f) or np.array_equal(getattr(s, f), getattr(start, f))
                   for f in _SUBSTEP_INPUTS)

    def replayed_from(self, s: TransientState) -> TransientState:
        """The stored result, its counters those of ``s`` plus the work this pass counted."""
        before, after = self.start.counters, self.result.counters
        counters = dict(s.counters)
        for name, value in after.items():
            counters[name] = counters.get(name, 0) + value - before.get(name, 0)
        return replace(self.result, counters=counters)


@dataclass(frozen=True)
class TransientLoads:
    """Bearing load at a state (SI): totals and parts, each (F, Mp, Mr) about the trailing-edge centre."""

    total: np.ndarray
    air: np.ndarray
    hdi: HdiLoads
    min_clearance: float
    peak_pressure: float


class TransientBearing:
    """BDF2 time stepping of a FilmBearing with head-disk forces (module docstring).

    :meth:`advance` maps (state, end-of-step attitude, step) to a new state and never changes its input
    state; the factorization cache is keyed by the state's JacobianPoint, the passes kept for later passes
    of a step by the step's start state (module docstring, "Warm start" and "Determinism").
    """

    def __init__(self, bearing: FilmBearing, hdi: HdiModel, settings: TransientSettings = TransientSettings()):
        self.bearing, self.hdi, self.settings = bearing, hdi, settings
        self.omega = bearing.conditions.omega
        self._mask = bearing.unknown.ravel()
        self._lus: OrderedDict[str, tuple] = OrderedDict()
        self._token = uuid.uuid4().hex      # a state restored from another instance never hits this cache by mistake
        self._next_key = 1
        self._corner_arms = bearing._corner_arms
        self._pa_area = (bearing.area * bearing.conditions.ambient_pressure).ravel()
        self._arm_pitch, self._arm_roll = bearing.arm_pitch.ravel(), bearing.arm_roll.ravel()
        # an anchored point per sub-step of a communication step, shared by its coupling passes, plus the
        # iterate points those passes make and keep for each other
        self._cache_size = settings.cached_factorizations + (2 * settings.max_substeps
                                                             if settings.refresh_point == "anchored" else 0)
        #: the iterate points refresh rule 1 built in each sub-step (by its anchored point's key), for the later
        #: passes of the same step ("Pass points")
        self._pass_points: OrderedDict[str, list[JacobianPoint]] = OrderedDict()
        #: the passes through each sub-step (by its sub-step key), for the later passes of the step ("Warm start")
        self._earlier_passes: OrderedDict[tuple, list[EarlierPass]] = OrderedDict()

    # ------------------------------------------------------------------ start
    def start(self, attitude: Attitude, P: np.ndarray, t0: float = 0.0) -> TransientState:
        """A state at rest at ``attitude`` with the (steady) pressure P (nx, ny)."""
        _, H_cell, h_node = self.bearing.spacing_fields(attitude)
        P = np.array(P, float).ravel()
        PH = P * H_cell.ravel()
        a = attitude.as_array()
        return TransientState(t0, a, P, PH, P.copy(), PH.copy(), a.copy(), P.copy(), a.copy(), 0.0, 0.0, 0.0, 0.0,
                              float(h_node.min()))

    # ------------------------------------------------------------------ stepping
    def substeps(self, state: TransientState, h: float) -> int:
        """Number of sub-steps for a communication step h (module docstring): from the state only."""
        s = self.settings
        n = math.ceil(h / s.max_substep * (1 - 1e-12)) if math.isfinite(s.max_substep) else 1
        if state.step_last > 0 and state.motion > 0:
            n = max(n, math.ceil(state.motion * h / state.step_last / s.motion_fraction))
        return int(min(max(n, 1), s.max_substeps))

    def advance(self, state: TransientState, attitude: Attitude, h: float) -> TransientState:
        """The state at t + h, the attitude moving linearly from state.attitude to ``attitude``."""
        if not (math.isfinite(h) and h > 0):
            raise ValueError(f"communication step {h!r} s must be positive")
        a0 = state.attitude
        a1 = attitude.as_array()
        n = self.substeps(state, h)
        counters = dict(state.counters)
        counters["steps"] += 1
        counters["last_substeps"] = n
        s = replace(state, counters=counters)
        for i in range(1, n + 1):
            s = self._substep_or_bisect(s, a0 + (a1 - a0) * (i / n), h / n, 0, (state, h * i / n))
        return replace(s, time=state.time + h, motion=self._relative_motion(a1 - a0, a1), step_last=h)

    def _substep_or_bisect(self, s: TransientState, a_end: np.ndarray, dt: float, depth: int,
                           anchor: tuple | None = None) -> TransientState:
        try:
            return self._substep(s, a_end, dt, anchor=anchor)
        except TransientConvergenceError:
            try:   # BDF2 is not positivity preserving; backward Euler (an M-matrix step) is
                s1 = self._substep(s, a_end, dt, order=1, anchor=anchor)
                return replace(s1, counters={**s1.counters, "euler_steps": s1.counters.get("euler_steps", 0) + 1})
            except TransientConvergenceError:
                pass
            if depth >= self.settings.max_bisections:
                raise
            s = replace(s, counters={**s.counters, "bisections": s.counters.get("bisections", 0) + 1})
            mid = 0.5 * (s.attitude + a_end)
            s = self._substep_or_bisect(s, mid, dt / 2, depth + 1)
            return self._substep_or_bisect(s, a_end, dt / 2, depth + 1)

    def _substep(self, s: TransientState, a_end: np.ndarray, dt: float, order: int = 2,
                 anchor: tuple | None = None) -> TransientState:
        b, cfg = self.bearing, self.settings
        dtau = self.omega * dt
        counters = dict(s.counters)
        if order == 2 and s.dt_last > 0 and dt > cfg.max_step_ratio * s.dt_last:
            order = 1   # variable-step BDF2 is zero-stable only for ratios below 1 + sqrt(2)
            counters["ratio_euler_steps"] = counters.get("ratio_euler_steps", 0) + 1
        if order == 2:
            r = dt / s.dt_last if s.dt_last > 0 else 1.0
            alpha = (1 + 2 * r) / ((1 + r) * dtau)
        else:
            alpha = 1.0 / dtau
        # the sub-step's key: its step's start state (the array of its pressure, which every restored copy of
        # that state shares and the kept passes keep alive), its end time within the step, alpha and order
        key = (id(anchor[0].P), anchor[1], alpha, order) if anchor is not None and cfg.warm_start else None
        earlier = self._earlier_passes.get(key, []) if key is not None else []
        for done in earlier:
            if done.repeated_by(s, a_end, dt):
                return done.replayed_from(s)
        if order == 2:
            history = ((1 + r) * s.PH - r * r / (1 + r) * s.PH_old) / dtau
        else:
            history = s.PH / dtau
        att = Attitude.from_array(a_end)
        Hf, Hc, h_node = b.spacing_fields(att)
        Hf = b.face_film(Hf)
        term = TimeTerm(b.sigma, alpha, history)
        mask = self._mask
        jac = s.jacobian
        # rule 1's clearance: each node's, the lesser of the sub-step's start and end, floored (_distance)
        floor = max(b.min_film, cfg.refresh_clearance)
        nodes = np.maximum(np.minimum(b.cells.nodes.spacing(Attitude.from_array(s.attitude)).ravel(),
                                      h_node.ravel()), floor)
        clearance = (float(nodes.min()), nodes)
        reason = None
        if jac is None or self._moved(jac, a_end, clearance):
            reason = "refresh_motion"
        elif abs(alpha / jac.alpha - 1) > 0.3:
            reason = "refresh_alpha"
        krylov = cfg.krylov_iterations > 0
        newton = False                   # the next correction is a Newton step at the iterate
        if reason is not None:   # refresh rule 1, from the sub-step's anchored point
            point = self._anchor(anchor, alpha) if anchor is not None else None
            off = self._distance(a_end - point.attitude, clearance) if point else math.inf
            if off <= 1 or (krylov and off <= KRYLOV_REACH):
                newton = off > 1   # the anchored LU then preconditions Newton-Krylov steps
                jac = point
                counters["factorizations"] += 1
                counters["refresh_anchored"] = counters.get("refresh_anchored", 0) + 1
            else:
                jac = self._pass_point(point, s.P, att, alpha, clearance, counters, reason)
        lu, S = self._factors(jac)
        # predictor: extrapolation through the last three sub-steps plus the sensitivity response to the
        # part of the attitude increment that the same extrapolation of the attitude did not foresee; or, in
        # a later pass of the step, the nearest earlier pass's pressure moved by S to this pass's attitude,
        # when that pass ended nearer to this one's attitude than the extrapolation does ("Warm start")
        w2, w1, w0 = _extrapolation_weights(dt, s.dt_last, s.dt_before)
        surprise = a_end - (w2 * s.attitude + w1 * s.attitude_old + w0 * s.attitude_older)
        away, nearest = min(((self._corner_motion(a_end - e.a_end), e) for e in earlier), key=lambda x: x[0],
                            default=(math.inf, None))
        if away < self._corner_motion(surprise):
            d = a_end - nearest.a_end
            P = nearest.result.P + d[0] * S[0] + d[1] * S[1] + d[2] * S[2]
            P = np.maximum(P, 0.5 * nearest.result.P)
            counters["warm_starts"] = counters.get("warm_starts", 0) + 1
        else:
            P = w2 * s.P + w1 * s.P_old + w0 * s.P_older + surprise[0] * S[0] + surprise[1] * S[1] + surprise[2] * S[2]
            P = np.maximum(P, 0.5 * s.P)
        k = total = 0
        last = math.inf
        stalled_at = None
        fresh = newton                   # the correction is a Newton step (fresh LU, or Newton-Krylov)
        tol = cfg.tolerance * max(1.0, float(P.max()))
        R, _ = b.residual_jacobian(P, Hf, Hc, term, jacobian=False)
        rnorm = float(np.linalg.norm(R))
        while True:
            k += 1
            total += 1
            dP = None
            if newton:   # Newton-Krylov: the Jacobian at P, GMRES preconditioned with the kept LU
                _, J = b.residual_jacobian(P, Hf, Hc, term)
                dP, its = preconditioned_gmres(J.dot, lu.solve, -R, cfg.krylov_tolerance, cfg.krylov_iterations)
                counters["krylov_iterations"] = counters.get("krylov_iterations", 0) + its
                counters["newton_krylov_steps"] = counters.get("newton_krylov_steps", 0) + 1
                if dP is None:   # the kept LU is too far from P to precondition: a Newton step with a fresh one,
                    jac = self._refactor(P, att, alpha, counters, "refresh_iteration")   # no more Krylov here
                    lu, S = self._factors(jac)
                    newton = krylov = False
                    counters["krylov_failures"] = counters.get("krylov_failures", 0) + 1
            if dP is None:
                dP = lu.solve(-R)
            counters["chord_iterations"] += 1
            step = float(np.max(np.abs(dP))) if dP.size else 0.0
            if not math.isfinite(step):
                raise TransientConvergenceError(f"the pressure correction is not finite at t = {s.time + dt:.9g} s")
            Pu = P[mask]
            rate = step / last if math.isfinite(last) else 1.0   # observed contraction: leaves ~ rate * step
            if (step <= tol or (rate < 0.5 and rate * step <= tol)) and not np.any(dP < -0.9 * Pu):
                P = P.copy()
                P[mask] = Pu + dP
                break
            lam = 1.0
            while True:   # backtracking on |R| for Newton steps (chord steps are judged below)
                trial = P.copy()
                trial[mask] = np.maximum(Pu + lam * dP, 0.1 * Pu)
                R_t, _ = b.residual_jacobian(trial, Hf, Hc, term, jacobian=False)
                rnorm_t = float(np.linalg.norm(R_t))
                if not fresh or rnorm_t <= (1.0 - 1e-4 * lam) * rnorm or lam < 1.0 / 32:
                    break
                lam *= 0.5
                counters["line_search"] = counters.get("line_search", 0) + 1
            clipped = bool(np.any(Pu + lam * dP < 0.1 * Pu))
            if total >= cfg.max_iterations:
                raise TransientConvergenceError(
                    f"the bearing step to t = {s.time + dt:.9g} s did not converge: |dP| = {step:.3g} after {total} "
                    f"iterations ({counters['factorizations']} factorizations so far)")
            if not fresh and rnorm_t >= rnorm:
                # a chord step that does not reduce the residual is discarded: a Newton step from P instead
                if krylov:
                    newton = True
                else:
                    jac = self._refactor(P, att, alpha, counters, "refresh_iteration")
                    lu, S = self._factors(jac)
                fresh, last, k = True, math.inf, 0
                continue
            if clipped and stalled_at is not None and step > 0.5 * stalled_at:
                raise TransientConvergenceError(
                    f"the bearing step to t = {s.time + dt:.9g} s stalls at the positivity bound of the pressure "
                    f"(|dP| = {step:.3g} twice after fresh Jacobians)")
            stalled_at = step if clipped and fresh else None
            P, R, rnorm = trial, R_t, rnorm_t
            if newton:   # Newton-Krylov goes on until convergence (the kept LU is known to be stale)
                fresh, last = True, step
            elif clipped or lam < 1.0 or step > cfg.refresh_rate * last or k >= cfg.max_chord:
                if krylov:   # rule 2: a Newton step, by Krylov while the kept LU preconditions it
                    newton = True
                else:
                    jac = self._refactor(P, att, alpha, counters, "refresh_iteration")
                    lu, S = self._factors(jac)
                fresh, last, k = True, math.inf, 0
            else:
                fresh, last = False, step
        PH = P * Hc.ravel()
        counters["substeps"] += 1
        result = replace(s, time=s.time + dt, attitude=a_end, P=P, PH=PH, P_old=s.P, PH_old=s.PH,
                         attitude_old=s.attitude, P_older=s.P_old, attitude_older=s.attitude_old,
                         dt_last=dt, dt_before=s.dt_last,
                         min_clearance=float(h_node.min()), jacobian=jac, counters=counters)
        if key is not None:
            kept = self._earlier_passes.setdefault(key, [])
            kept.append(EarlierPass(s, a_end.copy(), dt, result))
            del kept[:-KEPT_PASSES]
            self._earlier_passes.move_to_end(key)
            while len(self._earlier_passes) > 2 * cfg.max_substeps:
                self._earlier_passes.popitem(last=False)
        return result

    def _relative_motion(self, da: np.ndarray, a: np.ndarray) -> float:
        """The sub-step rule's measure of an attitude change da that ends at the attitude a (1): the largest
        relative spacing change max_i |dh_i| / c_i over the grid nodes, dh_i = da . (1, L - x_i, y_i - W/2) and
        c_i the node's clearance at a, not below ``substep_clearance`` (nor the film floor)."""
        b = self.bearing
        c = np.maximum(b.cells.nodes.spacing(Attitude.from_array(a)).ravel(),
                       max(b.min_film, self.settings.substep_clearance))
        return float(np.max(self._node_motion(da) / c))

    def _node_motion(self, da: np.ndarray) -> np.ndarray:
        """|dh_i| (m) at the grid nodes for an attitude change da: |da . (1, L - x_i, y_i - W/2)|."""
        return np.abs(da[0] + da[1] * self._arm_pitch + da[2] * self._arm_roll)

    def _corner_motion(self, da: np.ndarray) -> float:
        """Largest spacing change (m) at the slider's corners for an attitude change da."""
        return float(np.max(np.abs((self._corner_arms * da).sum(axis=1))))

    def _distance(self, da: np.ndarray, clearance: tuple) -> float:
        """The attitude change da in refresh distances: max_i |dh_i| / (refresh_motion c_i) over the grid nodes,
        ``clearance`` = (min c_i, c_i). The corners' largest change over the least clearance bounds it and is
        returned when it is within one distance (callers compare with 1 and KRYLOV_REACH only)."""
        least, nodes = clearance
        bound = self._corner_motion(da) / (self.settings.refresh_motion * least)
        if bound <= 1.0:
            return bound
        return float(np.max(self._node_motion(da) / nodes)) / self.settings.refresh_motion

    def _moved(self, jac: JacobianPoint, a_end: np.ndarray, clearance: tuple) -> bool:
        return self._distance(a_end - jac.attitude, clearance) > 1.0

    # ------------------------------------------------------------------ factorizations
    def _anchor(self, anchor: tuple, alpha: float) -> JacobianPoint | None:
        """Rule 1's refresh point for a sub-step ending ``tau`` after the start state s0 of its communication step.

        A function of (s0, tau, alpha) only, never of the step's input, so every coupling pass of one step
        (each restoring s0) shares its factorization through the cache (the key is a digest of the point):
        the pressure of s0 and its attitude extrapolated at its last rate, a0 + tau (a0 - a_old) / dt_last.
        None when the iterate point is to be used (settings.refresh_point "iterate").
        """
        if self.settings.refresh_point != "anchored":
            return None
        s0, tau = anchor
        w = tau / s0.dt_last if s0.dt_last > 0 else 0.0
        a = s0.attitude + w * (s0.attitude - s0.attitude_old)
        P = s0.P.copy()
        digest = hashlib.blake2b(P.tobytes(), digest_size=16)
        digest.update(a.tobytes())
        digest.update(np.float64(alpha).tobytes())
        return JacobianPoint(f"anchor:{digest.hexdigest()}", P, a, alpha)

    def _pass_point(self, anchor: JacobianPoint | None, P: np.ndarray, att: Attitude, alpha: float,
                    clearance: tuple, counters: dict, reason: str) -> JacobianPoint:
        """A Jacobian refresh at the iterate (P, att) by refresh rule 1, too far from the anchored point ``anchor``:
        the point that an earlier coupling pass of the same communication step built in the same sub-step (same
        anchor), when ``att`` is within the refresh distance of it; else a new one at the iterate, kept for the
        passes after this one."""
        if anchor is None:
            return self._refactor(P, att, alpha, counters, reason)
        a = att.as_array()
        built = self._pass_points.setdefault(anchor.key, [])
        self._pass_points.move_to_end(anchor.key)
        for jac in built:
            if not self._moved(jac, a, clearance):
                counters["factorizations"] += 1
                counters["refresh_shared"] = counters.get("refresh_shared", 0) + 1
                return jac
        jac = self._refactor(P, att, alpha, counters, reason)
        built.append(jac)
        while len(self._pass_points) > self.settings.max_substeps:
            self._pass_points.popitem(last=False)
        return jac

    def _refactor(self, P: np.ndarray, att: Attitude, alpha: float, counters: dict, reason: str) -> JacobianPoint:
        jac = JacobianPoint(f"{self._token}:{self._next_key}", P.copy(), att.as_array(), alpha)
        self._next_key += 1
        counters["factorizations"] += 1
        counters[reason] = counters.get(reason, 0) + 1
        self._factorize(jac)
        return jac

    def _factorize(self, jac: JacobianPoint):
        """LU of the time-discrete Jacobian at ``jac`` and the step sensitivity S = dP/da there (3, n)."""
        b = self.bearing
        att = Attitude.from_array(jac.attitude)
        Hf, Hc, _ = b.spacing_fields(att)
        term = TimeTerm(b.sigma, jac.alpha, np.zeros(b.shape))
        _, J, dJdH = b.residual_jacobian(jac.P, Hf, Hc, term, spacing_derivative=True)
        lu = b.factorize(J)
        face_sens, cell_sens = b.film_sensitivities(att)
        dR = np.stack([(b.divergence(dJdH * face_sens[k]).ravel()
                        + b.sigma * jac.alpha * b.area_nd.ravel() * jac.P * cell_sens[k].ravel())[self._mask]
                       for k in range(3)], axis=1)
        S = np.zeros((3, jac.P.size))
        S[:, self._mask] = lu.solve(-dR).T    # the three back-substitutions in one call
        self._lus[jac.key] = (lu, S)
        while len(self._lus) > self._cache_size:
            self._lus.popitem(last=False)
        return lu, S

    def _factors(self, jac: JacobianPoint):
        """(LU, S) of ``jac``: cached, or rebuilt from its point (identical factors)."""
        got = self._lus.get(jac.key)
        if got is None:
            return self._factorize(jac)
        self._lus.move_to_end(jac.key)
        return got

    # ------------------------------------------------------------------ outputs
    def loads(self, state: TransientState, stiffness: bool = False) -> TransientLoads:
        """Air + contact + intermolecular load at the state."""
        b = self.bearing
        att = Attitude.from_array(state.attitude)
        dF = (state.P - 1.0) * self._pa_area      # loads.integrate's (F, Mp, Mr) without its F+ / F- split
        air = np.array([dF.sum(), (dF * self._arm_pitch).sum(), (dF * self._arm_roll).sum()])
        hdi = self.hdi.loads(att, stiffness=stiffness)
        return TransientLoads(air + hdi.total, air, hdi, state.min_clearance,
                              float(state.P.max() * b.conditions.ambient_pressure))

    def linearize(self, state: TransientState) -> tuple[np.ndarray, np.ndarray]:
        """(K, C) at the state (module docstring): 3x3 each, SI, positive for a restoring bearing; K of the
        air film plus the contact and intermolecular stiffness (:meth:`hdi_stiffness`)."""
        K, C = self.air_linearization(state)
        return K + self.hdi_stiffness(Attitude.from_array(state.attitude)), C

    def hdi_stiffness(self, attitude: Attitude) -> np.ndarray:
        """-d(contact + intermolecular load)/d(attitude) (3x3, SI) at ``attitude``: closed form, no solve."""
        return self.hdi.loads(attitude, stiffness=True).stiffness

    def air_linearization(self, state: TransientState) -> tuple[np.ndarray, np.ndarray]:
        """(K, C) of the air film alone at the state: one factorization of the steady Jacobian and six
        triangular-solve pairs."""
        b = self.bearing
        att = Attitude.from_array(state.attitude)
        Hf, Hc, _ = b.spacing_fields(att)
        P = state.P
        _, J, dJdH = b.residual_jacobian(P, Hf, Hc, spacing_derivative=True)
        lu = b.factorize(J)
        face_sens, cell_sens = b.film_sensitivities(att)
        n_all = P.size
        K = np.empty((3, 3))
        C = np.empty((3, 3))
        scale = b.sigma / self.omega
        for k in range(3):
            dR = b.divergence(dJdH * face_sens[k]).ravel()[self._mask]
            dP = np.zeros(n_all)
            dP[self._mask] = lu.solve(-dR)
            K[:, k] = -b.load_sensitivity(dP.reshape(b.shape))
            source = scale * b.area_nd.ravel() * (Hc.ravel() * dP + P * cell_sens[k].ravel())
            dPr = np.zeros(n_all)
            dPr[self._mask] = lu.solve(-source[self._mask])
            C[:, k] = -b.load_sensitivity(dPr.reshape(b.shape))
        return K, C


# ---------------------------------------------------------------------- static start
@dataclass(frozen=True)
class Equilibrium:
    """Static attitude carrying the targets with air + HDI loads, its pressure and linearization."""

    attitude: Attitude
    P: np.ndarray                 # (nx, ny)
    loads: TransientLoads
    stiffness: np.ndarray
    damping: np.ndarray
    iterations: int
    wall_time: float


def static_equilibrium(transient: TransientBearing, targets: np.ndarray, initial: Attitude | None = None,
                       tol: float = 1e-10, max_iter: int = 30) -> Equilibrium:
    """Attitude at which air + contact + intermolecular loads equal ``targets`` = (F, Mp, Mr).

    Outer fixed point on the HDI part: the air bearing alone is balanced (static.StaticSolver,
    Broyden) against targets - HDI(a), and a is updated until it stops moving (the HDI
    stiffness of a flying slider is orders of magnitude below the air bearing's, so this
    contracts fast); then the steady pressure there and (K, C) of TransientBearing.linearize.
    """
    t0 = time.perf_counter()
    targets = np.asarray(targets, float)
    solver = StaticSolver(transient.bearing)
    att = initial if initial is not None else Attitude(15e-9, 100e-6, 0.0)
    hdi = transient.hdi.loads(att).total
    for it in range(1, max_iter + 1):
        st = solver.solve(targets - hdi, initial=att, tol=tol, stiffness=False, damping=False)
        moved = np.abs(st.attitude.as_array() - att.as_array()) / np.array([1e-9, 1e-6, 1e-6])
        att = st.attitude
        hdi = transient.hdi.loads(att).total
        if np.max(moved) < 1e-6 and it > 1:
            break
    else:
        raise ConvergenceError(f"static equilibrium with head-disk forces did not settle in {max_iter} iterations")
    sol = transient.bearing.solve(att, P0=st.pressure.P)
    state = transient.start(att, sol.P)
    K, C = transient.linearize(state)
    return Equilibrium(att, sol.P, transient.loads(state), K, C, it, time.perf_counter() - t0)

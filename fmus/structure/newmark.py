"""Newmark-family time integration of M x'' + C x' + K x = f(t): average acceleration or generalized-alpha.

rho_inf = 1 (default) is the average-acceleration (trapezoidal) rule, gamma = 1/2, beta = 1/4:
unconditionally stable, second-order accurate, free of numerical damping. rho_inf < 1 is the
generalized-alpha method (Chung and Hulbert, J. Appl. Mech. 60 (1993) 371): second-order accurate
and unconditionally stable too, with the spectral radius falling from 1 at low frequency to
rho_inf as omega h -> infinity, so modes the step cannot resolve (a stiff contact at a slider
corner, MHz against a 1 us step) are damped instead of ringing undamped forever:

    alpha_m = (2 rho_inf - 1) / (rho_inf + 1),   alpha_f = rho_inf / (rho_inf + 1),
    gamma = 1/2 - alpha_m + alpha_f,             beta = (1 - alpha_m + alpha_f)^2 / 4,

    M a_(n+1-alpha_m) + C v_(n+1-alpha_f) + K x_(n+1-alpha_f) = f_(n+1-alpha_f),
    y_(n+1-alpha) = (1 - alpha) y_(n+1) + alpha y_n,

with the Newmark relations x1 = p + beta h^2 a1, p = x0 + h v0 + h^2 (1/2 - beta) a0, and
v1 = v0 + h ((1 - gamma) a0 + gamma a1). Divided by (1 - alpha_f), one step solves

    K_eff x1 = f1 + M p c_m / (beta h^2) + C (gamma p / (beta h) - v0 - h (1 - gamma) a0)
               + a_f (f0 - C v0 - K x0) - a_m M a0,
    K_eff    = K + gamma/(beta h) C + c_m/(beta h^2) M,
    c_m = (1 - alpha_m)/(1 - alpha_f),  a_f = alpha_f/(1 - alpha_f),  a_m = alpha_m/(1 - alpha_f).

At rho_inf = 1 (alpha_m = alpha_f = 1/2, c_m = a_f = a_m = 1) the last two terms are the residual of
the equation of motion at t0, zero for every state this integrator produces, and the step is the
average-acceleration step exactly; it is then skipped. f0 is the load the state was reached
with (NewmarkState.f). The factorizations of K_eff are kept and reused (the last few step sizes)
(dense LU for reduced models, sparse LU for full ones, or the matrices' own ``factorize()`` for
structured ones such as modal_form.DiagonalPlusLowRank).

**Impact steps.** A contact much shorter than the step (a slider corner's asperity contact lasts
nanoseconds) enters a step only through its end-of-step force f1. Every member above then carries
that force into the next step through a0 and f0 (the load is taken to vary linearly over a step):
a contact that ends inside the next step still pushes for its whole length, and when the steps
grow after a halved impact the push grows with them. That adds energy: a mass thrown back from a
stiff unilateral spring returns up to 2.8 times faster than it came (rho_inf = 0.8, 1 us steps;
tests/test_newmark_and_acceleration.py), which spun the slider up after its landing. A step with
``impact=True`` uses instead the Newmark member gamma = 1, beta = 1/2,

    x1 = x0 + h v0 + h^2/2 a1,   v1 = v0 + h a1,   M a1 + C v1 + K x1 = f1,
    (K + 2/h C + 2/h^2 M) x1 = f1 + M (2/h^2)(x0 + h v0) + C (2/h x0 + v0),

in which neither a0 nor f0 appears: the impulse of the step is h f1, the contact force acts as a
constant over the step it was found in and not beyond. It is first-order accurate and dissipative
(unconditionally stable, 2 beta >= gamma >= 1/2): the rebound is never faster than the impact.
The master takes the steps of a head-disk contact its smallest sub-step does not follow this way
(orchestrator/coupling.py; it resolves the others in sub-steps); the state it leaves satisfies the
equation of motion at t1, so the generalized-alpha steps resume from it as from an initial state.
"""
from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

GAMMA = 0.5
BETA = 0.25
#: factorizations kept per integrator: a halved step and its neighbours, regular and impact
CACHED_FACTORIZATIONS = 6


@dataclass
class NewmarkState:
    """Displacement, velocity and (algorithmic) acceleration at one time, and the load f there.

    f may be None for a state in equilibrium with its acceleration (M a + C v + K x = f), as an
    initial state or any average-acceleration state is; generalized-alpha needs it.
    """

    x: np.ndarray
    v: np.ndarray
    a: np.ndarray
    f: np.ndarray | None = None

    def copy(self) -> "NewmarkState":
        return NewmarkState(self.x.copy(), self.v.copy(), self.a.copy(), None if self.f is None else self.f.copy())

    @classmethod
    def at_rest(cls, n: int) -> "NewmarkState":
        return cls(np.zeros(n), np.zeros(n), np.zeros(n))


class NewmarkIntegrator:
    """Steps a linear second-order system; matrices dense (ndarray), scipy.sparse, or structured
    (``@``, sums, scalar multiples and ``factorize()``, as modal_form.DiagonalPlusLowRank)."""

    def __init__(self, M, C, K, rho_inf: float = 1.0):
        if not (math.isfinite(rho_inf) and 0.0 <= rho_inf <= 1.0):
            raise ValueError(f"rho_inf = {rho_inf!r}: the high-frequency spectral radius must be in [0, 1] "
                             "(1: average acceleration, no numerical damping)")
        self.M, self.C, self.K = M, C, K
        self.sparse = sp.issparse(K)
        self.rho_inf = float(rho_inf)
        alpha_m = (2.0 * rho_inf - 1.0) / (rho_inf + 1.0)
        alpha_f = rho_inf / (rho_inf + 1.0)
        self.gamma = 0.5 - alpha_m + alpha_f
        self.beta = 0.25 * (1.0 - alpha_m + alpha_f) ** 2
        self._c_m = (1.0 - alpha_m) / (1.0 - alpha_f)
        self._a_f = alpha_f / (1.0 - alpha_f)
        self._a_m = alpha_m / (1.0 - alpha_f)
        #: factorizations of K_eff per (h, impact), the most recent few (halved steps alternate h)
        self._solves: OrderedDict[tuple[float, bool], object] = OrderedDict()

    def _solver(self, h: float, impact: bool):
        key = (h, impact)
        if key in self._solves:
            self._solves.move_to_end(key)
            return self._solves[key]
        if impact:
            K_eff = self.K + (2.0 / h) * self.C + (2.0 / (h * h)) * self.M
        else:
            K_eff = self.K + (self.gamma / (self.beta * h)) * self.C + (self._c_m / (self.beta * h * h)) * self.M
        solve = self._factor(K_eff)
        self._solves[key] = solve
        if len(self._solves) > CACHED_FACTORIZATIONS:
            self._solves.popitem(last=False)
        return solve

    def _factor(self, K_eff):
        """A solve function for K_eff."""
        if hasattr(K_eff, "factorize"):
            return K_eff.factorize()
        if self.sparse:
            return spla.splu(sp.csc_matrix(K_eff)).solve
        lu = sla.lu_factor(np.asarray(K_eff))
        return lambda rhs: sla.lu_solve(lu, rhs)

    def initial_acceleration(self, x: np.ndarray, v: np.ndarray, f: np.ndarray) -> np.ndarray:
        """a0 from the equation of motion at the start time."""
        rhs = f - self.C @ v - self.K @ x
        if hasattr(self.M, "factorize"):
            return self.M.factorize()(rhs)
        if self.sparse:
            return spla.spsolve(sp.csc_matrix(self.M), rhs)
        return np.linalg.solve(np.asarray(self.M), rhs)

    def step(self, state: NewmarkState, f1: np.ndarray, h: float, impact: bool = False) -> NewmarkState:
        """Advance by h with the load f1 at the end of the step; returns a new state (with f = f1).

        ``impact``: take the step with the memory-free member gamma = 1, beta = 1/2 (module docstring)."""
        if h <= 0.0 or not np.isfinite(h):
            raise ValueError(f"Newmark step size must be positive and finite, got {h!r}")
        solve = self._solver(h, impact)
        x0, v0, a0 = state.x, state.v, state.a
        if impact:
            x1 = solve(f1 + self.M @ ((2.0 / (h * h)) * (x0 + h * v0)) + self.C @ ((2.0 / h) * x0 + v0))
            a1 = (2.0 / (h * h)) * (x1 - x0 - h * v0)
            return NewmarkState(x1, v0 + h * a1, a1, np.array(f1, float, copy=True))
        gamma, beta = self.gamma, self.beta
        p = x0 + h * v0 + (h * h * (0.5 - beta)) * a0
        rhs = (f1 + self.M @ ((self._c_m / (beta * h * h)) * p)
               + self.C @ ((gamma / (beta * h)) * p - v0 - (h * (1.0 - gamma)) * a0))
        if self.rho_inf < 1.0:
            f0 = state.f if state.f is not None else self.M @ a0 + self.C @ v0 + self.K @ x0
            rhs = rhs + self._a_f * (f0 - self.C @ v0 - self.K @ x0) - self._a_m * (self.M @ a0)
        x1 = solve(rhs)
        a1 = (x1 - p) / (beta * h * h)
        v1 = v0 + h * ((1.0 - gamma) * a0 + gamma * a1)
        return NewmarkState(x1, v1, a1, np.array(f1, float, copy=True))

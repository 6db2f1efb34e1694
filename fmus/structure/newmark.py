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
with (NewmarkState.f). The factorization of K_eff is kept and reused while h does not change
(dense LU for reduced models, sparse LU for full ones, or the matrices' own ``factorize()`` for
structured ones such as modal_form.DiagonalPlusLowRank).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

GAMMA = 0.5
BETA = 0.25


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
        self._h = None
        self._solve = None

    def _factorize(self, h: float) -> None:
        K_eff = self.K + (self.gamma / (self.beta * h)) * self.C + (self._c_m / (self.beta * h * h)) * self.M
        if hasattr(K_eff, "factorize"):
            self._solve = K_eff.factorize()
        elif self.sparse:
            self._solve = spla.splu(sp.csc_matrix(K_eff)).solve
        else:
            lu = sla.lu_factor(np.asarray(K_eff))
            self._solve = lambda rhs: sla.lu_solve(lu, rhs)
        self._h = h

    def initial_acceleration(self, x: np.ndarray, v: np.ndarray, f: np.ndarray) -> np.ndarray:
        """a0 from the equation of motion at the start time."""
        rhs = f - self.C @ v - self.K @ x
        if hasattr(self.M, "factorize"):
            return self.M.factorize()(rhs)
        if self.sparse:
            return spla.spsolve(sp.csc_matrix(self.M), rhs)
        return np.linalg.solve(np.asarray(self.M), rhs)

    def step(self, state: NewmarkState, f1: np.ndarray, h: float) -> NewmarkState:
        """Advance by h with the load f1 at the end of the step; returns a new state (with f = f1)."""
        if h <= 0.0 or not np.isfinite(h):
            raise ValueError(f"Newmark step size must be positive and finite, got {h!r}")
        if h != self._h:
            self._factorize(h)
        x0, v0, a0 = state.x, state.v, state.a
        gamma, beta = self.gamma, self.beta
        p = x0 + h * v0 + (h * h * (0.5 - beta)) * a0
        rhs = (f1 + self.M @ ((self._c_m / (beta * h * h)) * p)
               + self.C @ ((gamma / (beta * h)) * p - v0 - (h * (1.0 - gamma)) * a0))
        if self.rho_inf < 1.0:
            f0 = state.f if state.f is not None else self.M @ a0 + self.C @ v0 + self.K @ x0
            rhs = rhs + self._a_f * (f0 - self.C @ v0 - self.K @ x0) - self._a_m * (self.M @ a0)
        x1 = self._solve(rhs)
        a1 = (x1 - p) / (beta * h * h)
        v1 = v0 + h * ((1.0 - gamma) * a0 + gamma * a1)
        return NewmarkState(x1, v1, a1, np.array(f1, float, copy=True))

"""Acceleration of the per-step coupling fixed point x = H(x), as swappable strategies.

x is the (scaled) vector of structure inputs the coupling iterates on: the bearing force and
moments and the ramp contact forces. H is one pass "structure step, then bearing and ramp
contact". Each strategy turns the current iterate x_k and its image H(x_k) into x_{k+1}:

- :class:`Relaxation`: x_{k+1} = x_k + w r_k with r_k = H(x_k) - x_k (w = 1: Gauss-Seidel);
- :class:`Aitken`: dynamic relaxation, w_k = -w_{k-1} r_{k-1}.(r_k - r_{k-1}) / |r_k - r_{k-1}|^2
  (Irons & Tuck 1969; Kuettler & Wall 2008);
- :class:`IQNILS`: interface quasi-Newton with an inverse Jacobian from least squares
  (Degroote, Bathe & Vierendeels 2009): with V = [dr], W = [dH] of previous iterations,
  c = argmin |V c + r_k| and x_{k+1} = H(x_k) + W c; columns may be kept from previous steps.
  They describe this step only while the interface behaves as it did there: when the step's
  first residual is above ``reuse_below`` (a contact closing or opening since, which the
  predictor missed), the step starts afresh with relaxation instead. Stale columns from the
  other side of a contact kink throw the second pass deep into the contact (10^4 N seen in
  case II at 1.40 ms) and cost about twice the passes.
- :class:`ModelChord`: the chord method x_{k+1} = x_k - M r_k on a model G of the Jacobian
  dH/dx (the master builds G from the bearing's stiffness and the structure's step compliance,
  orchestrator/coupling.py), M = (G - I)^{-1} corrected by the secants of the step's own passes
  (multi-secant Broyden). It needs no history from earlier steps, so it serves the steps where
  that history is worthless: those that start far from their solution.

``estimates_error``: the update x_{k+1} - x_k of a quasi-Newton strategy (IQN-ILS, the model
chord) is its estimate of the error left in x_k, which the master's ``update_test`` uses to stop.
"""
from __future__ import annotations

from collections import deque

import numpy as np


def filtered(V: np.ndarray, W: np.ndarray, eps: float) -> tuple[np.ndarray, np.ndarray]:
    """The columns of V (and the same of W) not (nearly) linearly dependent on newer ones, the newest first:
    a column is dropped when its part orthogonal to the kept ones is below ``eps`` of its norm (QR filtering)."""
    keep = []
    basis = np.zeros((V.shape[0], 0))
    for j in range(V.shape[1]):
        v = V[:, j]
        norm = np.linalg.norm(v)
        if norm == 0.0:
            continue
        rest = v - basis @ (basis.T @ v)
        if np.linalg.norm(rest) > eps * norm and basis.shape[1] < V.shape[0]:
            basis = np.column_stack([basis, rest / np.linalg.norm(rest)])
            keep.append(j)
    return V[:, keep], W[:, keep]


class Relaxation:
    name = "relaxation"
    estimates_error = False   # its update is w r: no estimate of the error (a slow mode hides behind a small r)

    def __init__(self, omega: float = 1.0):
        self.omega = omega

    def start_step(self) -> None:
        pass

    def update(self, x: np.ndarray, hx: np.ndarray) -> np.ndarray:
        return x + self.omega * (hx - x)

    def end_step(self) -> None:
        pass


class Aitken:
    name = "aitken"
    estimates_error = False

    def __init__(self, omega0: float = 0.5, omega_max: float = 1.0):
        self.omega0 = omega0
        self.omega_max = omega_max
        self.omega = omega0
        self._r_prev = None

    def start_step(self) -> None:
        self._r_prev = None
        self.omega = min(abs(self.omega), self.omega_max) or self.omega0

    def update(self, x: np.ndarray, hx: np.ndarray) -> np.ndarray:
        r = hx - x
        if self._r_prev is not None:
            dr = r - self._r_prev
            denom = float(dr @ dr)
            if denom > 0.0:
                self.omega = -self.omega * float(self._r_prev @ dr) / denom
        self._r_prev = r
        return x + self.omega * r

    def end_step(self) -> None:
        pass


class IQNILS:
    name = "iqn-ils"
    estimates_error = True    # its update is a quasi-Newton step: the error of x_k as its secant model sees it

    def __init__(self, omega0: float = 0.5, reuse_steps: int = 4, filter_eps: float = 1e-10,
                 reuse_below: float = 1e-2):
        self.omega0 = omega0
        self.reuse_steps = reuse_steps
        self.filter_eps = filter_eps
        self.reuse_below = reuse_below
        self._use_old = True
        self._old: deque[tuple[list, list]] = deque(maxlen=max(reuse_steps, 1))
        self._V: list[np.ndarray] = []
        self._W: list[np.ndarray] = []
        self._r_prev = self._hx_prev = None

    def __setstate__(self, state: dict) -> None:
        # checkpoints written before the reuse rule existed resume with its default
        self.__dict__.update({"reuse_below": 1e-2, "_use_old": True, **state})

    def start_step(self) -> None:
        self._V, self._W = [], []
        self._r_prev = self._hx_prev = None

    def update(self, x: np.ndarray, hx: np.ndarray) -> np.ndarray:
        r = hx - x
        if self._r_prev is not None:
            self._V.insert(0, r - self._r_prev)
            self._W.insert(0, hx - self._hx_prev)
        else:
            self._use_old = float(np.max(np.abs(r))) <= self.reuse_below
        self._r_prev, self._hx_prev = r, hx
        old = self._old if self._use_old else ()
        V = self._V + [v for step in old for v in step[0]]
        W = self._W + [w for step in old for w in step[1]]
        if not V:
            return x + self.omega0 * r
        Vm, Wm = filtered(np.column_stack(V), np.column_stack(W), self.filter_eps)
        if Vm.shape[1] == 0:
            return x + self.omega0 * r
        c, *_ = np.linalg.lstsq(Vm, -r, rcond=None)
        return hx + Wm @ c

    def end_step(self) -> None:
        if self.reuse_steps > 0 and self._V:
            self._old.appendleft((list(self._V), list(self._W)))


class ModelChord:
    """The chord iteration on a model G of the Jacobian of H (scaled variables), corrected by the step's secants.

    r(x) = H(x) - x has the model Jacobian G - I. The first pass moves x by -M0 r with M0 = (G - I)^{-1};
    after it, the inverse model is the least change of M0 that maps the step's residual differences
    dR = [r_(i+1) - r_i] onto its iterate differences dX = [x_(i+1) - x_i] (the multi-secant, "generalized"
    Broyden update; Fang & Saad 2009, Haelterman et al. 2009):

        M = M0 + (dX - M0 dR) (dR^T dR)^-1 dR^T,      x_(k+1) = x_k - M0 r_k - (dX - M0 dR) c,
        c = argmin |dR c - r_k|.

    On a linear map M is then exact on the span of the secants, so the error the model leaves shrinks
    with every pass instead of by the model's error rate (the plain chord, 0.03-0.07 per pass with the
    slider held on the disk). Columns (nearly) dependent on newer ones are dropped (QR filtering, as in
    IQN-ILS). It is not a strategy of its own on the command line."""
    name = "model-chord"
    estimates_error = True

    def __init__(self, G: np.ndarray, filter_eps: float = 1e-10):
        self._inverse = np.linalg.inv(G - np.eye(G.shape[0]))
        self.filter_eps = filter_eps
        self._dX: list[np.ndarray] = []
        self._dR: list[np.ndarray] = []
        self._x_prev = self._r_prev = None

    def start_step(self) -> None:
        pass

    def update(self, x: np.ndarray, hx: np.ndarray) -> np.ndarray:
        r = hx - x
        if self._r_prev is not None:
            self._dX.insert(0, x - self._x_prev)
            self._dR.insert(0, r - self._r_prev)
        self._x_prev, self._r_prev = x, r
        x_next = x - self._inverse @ r
        if self._dR:
            dR, dX = filtered(np.column_stack(self._dR), np.column_stack(self._dX), self.filter_eps)
            if dR.shape[1]:
                c, *_ = np.linalg.lstsq(dR, r, rcond=None)
                x_next -= (dX - self._inverse @ dR) @ c
        return x_next

    def end_step(self) -> None:
        pass


STRATEGIES = {"aitken": Aitken, "iqn-ils": IQNILS, "relaxation": Relaxation}


def make(name: str, **options):
    try:
        return STRATEGIES[name](**options)
    except KeyError:
        raise ValueError(f"unknown acceleration {name!r}; choose one of {', '.join(STRATEGIES)}") from None

"""Flow factors Q(D) of the generalized Reynolds equation (rarefied-gas Poiseuille flow).

Q multiplies the Poiseuille (pressure-driven) flow P H^3 grad P; Q = 1 is the continuum. All
models are written in the local inverse Knudsen number D = (sqrt(pi)/2) h / lambda = D_0 P H
(operating.py), with the Knudsen number Kn = lambda / h = sqrt(pi) / (2 D).

- ``continuum``:     Q = 1.
- ``first-order``:   Q = 1 + 6 Kn                (Burgdorfer 1959, first-order slip, full accommodation).
- ``second-order``:  Q = 1 + 6 Kn + 6 Kn^2       (Hsia and Domoto 1983, second-order slip).
- ``fukui-kaneko``:  Q = Q_P(D) / (D / 6), the Poiseuille flow rate Q_P of the linearized
  Boltzmann (BGK) equation with diffuse walls (Fukui and Kaneko, ASME J. Tribol. 110 (1988) 253)
  relative to its continuum value D/6, through the widely used piecewise fit of their database
  (Fukui and Kaneko, ASME J. Tribol. 112 (1990) 78):

      Q_P = D/6 + 1.0162 + 1.0653/D - 2.1354/D^2                    5    <= D
      Q_P = 0.13852 D + 1.25087 + 0.15653/D - 0.00969/D^2           0.15 <= D < 5
      Q_P = -2.22919 D + 2.10673 + 0.01653/D - 0.0000694/D^2        0.01 <= D < 0.15

  Below D = 0.01 (spacing of a few tenths of a nm, reached only near contact) the fit's last
  term turns Q_P negative; there we continue it with the free-molecular asymptote of plane
  Poiseuille flow, Q_P(D) = Q_P(0.01) + ln(0.01/D)/sqrt(pi), continuous at D = 0.01.

Each model returns Q and dQ/dD (for the Newton Jacobian; None when called with derivative=False). ``fukui-kaneko`` is the default.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

SQRT_PI = math.sqrt(math.pi)

#: (lower bound of D, coefficients a, b, c, e of Q_P = a D + b + c/D + e/D^2), high D first
FUKUI_KANEKO_FIT = (
    (5.0, (1.0 / 6.0, 1.0162, 1.0653, -2.1354)),
    (0.15, (0.13852, 1.25087, 0.15653, -0.00969)),
    (0.01, (-2.22919, 2.10673, 0.01653, -0.0000694)),
)
_FK_DMIN = 0.01


class FlowFactorError(ValueError):
    """Unknown slip model name."""


def _continuum(D, derivative=True):
    return np.ones_like(D), (np.zeros_like(D) if derivative else None)


def _first_order(D, derivative=True):
    c = 3.0 * SQRT_PI  # 6 Kn = 3 sqrt(pi) / D
    return 1.0 + c / D, (-c / D**2 if derivative else None)


def _second_order(D, derivative=True):
    c1, c2 = 3.0 * SQRT_PI, 1.5 * math.pi  # 6 Kn, 6 Kn^2 = 1.5 pi / D^2
    return 1.0 + c1 / D + c2 / D**2, (-c1 / D**2 - 2.0 * c2 / D**3 if derivative else None)


def poiseuille_flow_rate(D, derivative: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
    """Fukui-Kaneko Poiseuille flow rate Q_P(D) and dQ_P/dD (None unless ``derivative``), dimensionless."""
    D = np.asarray(D, float)
    q = np.empty_like(D)
    dq = np.empty_like(D) if derivative else None
    upper = math.inf
    for lower, (a, b, c, e) in FUKUI_KANEKO_FIT:
        m = np.flatnonzero((D >= lower) & (D < upper))
        upper = lower
        d = D[m]
        r = 1.0 / d
        q[m] = a * d + b + r * (c + e * r)
        if derivative:
            dq[m] = a - r * r * (c + 2.0 * e * r)
    m = np.flatnonzero(D < _FK_DMIN)
    if m.size:
        a, b, c, e = FUKUI_KANEKO_FIT[-1][1]
        q_min = a * _FK_DMIN + b + c / _FK_DMIN + e / _FK_DMIN**2
        d = D[m]
        q[m] = q_min + np.log(_FK_DMIN / d) / SQRT_PI
        if derivative:
            dq[m] = -1.0 / (SQRT_PI * d)
    return q, dq


def _fukui_kaneko(D, derivative=True):
    qp, dqp = poiseuille_flow_rate(D, derivative)
    q = 6.0 * qp / D
    return q, (6.0 * dqp / D - q / D if derivative else None)


@dataclass(frozen=True)
class FlowFactor:
    """A named flow-factor model: ``model(D, derivative) -> (Q, dQ/dD or None)`` on arrays.

    ``rate`` (optional) gives the Poiseuille flow rate q(D) = D Q(D) / 6 alone, without the
    derivative: the residual then writes Q P H^3 = 6 q H^2 / D_0 (P cancels) and saves the
    division by D (reynolds.AirBearing.residual_jacobian).
    """

    name: str
    model: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
    reference: str
    rate: Callable[[np.ndarray], np.ndarray] | None = None

    def __call__(self, D, derivative: bool = True):
        return self.model(np.asarray(D, float), derivative)


FLOW_FACTORS = {
    "continuum": FlowFactor("continuum", _continuum, "no slip (Q = 1)"),
    "first-order": FlowFactor("first-order", _first_order, "Burgdorfer (1959), Q = 1 + 6 Kn"),
    "second-order": FlowFactor("second-order", _second_order, "Hsia and Domoto (1983), Q = 1 + 6 Kn + 6 Kn^2"),
    "fukui-kaneko": FlowFactor("fukui-kaneko", _fukui_kaneko, "Fukui and Kaneko (1988, 1990), linearized Boltzmann",
                               lambda D: poiseuille_flow_rate(D, False)[0]),
}
_ALIASES = {"fk": "fukui-kaneko", "first": "first-order", "second": "second-order", "1st": "first-order",
            "2nd": "second-order", "no-slip": "continuum"}
DEFAULT_FLOW_FACTOR = "fukui-kaneko"


def get_flow_factor(name: str | FlowFactor = DEFAULT_FLOW_FACTOR) -> FlowFactor:
    """The flow-factor model of that name (case and '_' versus '-' do not matter)."""
    if isinstance(name, FlowFactor):
        return name
    key = str(name).strip().lower().replace("_", "-").replace(" ", "-")
    key = _ALIASES.get(key, key)
    if key not in FLOW_FACTORS:
        raise FlowFactorError(f"unknown slip model {name!r}; choose one of {', '.join(FLOW_FACTORS)}")
    return FLOW_FACTORS[key]

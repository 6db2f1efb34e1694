"""The master's impact steps (orchestrator/coupling.py) on a slider dropped onto a stiff contact.

Reference: energy conservation. The contact law is elastic, so the slider must not leave faster
than it came; the master's strong coupling exchanges only end-of-step loads, and a contact of a few
nanoseconds inside 1 us steps is unresolved. Two stand-in FMUs (the same calls the master makes on
real ones): a 0.1 mg rigid slider integrated by fmus/structure/newmark.py, with or without the
``integrator.impact_step`` input, and a bearing that is only a Hertz-like asperity contact.
"""
from __future__ import annotations

import numpy as np
import pytest

from fmus.contract import ATTITUDE_NAMES, LOAD_NAMES
from fmus.structure.newmark import NewmarkIntegrator, NewmarkState
from orchestrator.coupling import IMPACT_INPUT, RAMP_GAPS, UNKNOWNS, CoupledSystem, CouplingSettings
from orchestrator.ramp import RampContact
from standins import StandIn

MASS, STIFFNESS, SPEED = 1e-7, 1e15, 5.0   # kg, N/m^1.5, m/s


class Slider(StandIn):
    """x'' m = F (bearing.force); outputs the flying height x and its rate."""

    def __init__(self, height: float, impact_input: bool):
        super().__init__(list(UNKNOWNS) + list(ATTITUDE_NAMES) + list(RAMP_GAPS) + ([IMPACT_INPUT] if impact_input else []))
        self.integrator = NewmarkIntegrator(np.eye(1) * MASS, np.zeros((1, 1)), np.zeros((1, 1)), rho_inf=0.8)
        self.state = NewmarkState(np.array([height]), np.array([-SPEED]), np.zeros(1), np.zeros(1))
        self.values.update({RAMP_GAPS[0]: 1.0, RAMP_GAPS[1]: 1.0, IMPACT_INPUT: False})
        self._write()

    def do_step(self, t, h):
        self.state = self.integrator.step(self.state, np.array([self.values["bearing.force"]]), h,
                                          impact=bool(self.values.get(IMPACT_INPUT, False)))
        self._write()

    def _write(self):
        self.values["slider.flying_height"] = float(self.state.x[0])
        self.values["slider.flying_height_rate"] = float(self.state.v[0])

    def get_state(self):
        return self.state

    def set_state(self, state):
        self.state = state
        self._write()


class AsperityContact(StandIn):
    """F = k (-h)^1.5 for h < 0, all of it contact; no air, no memory."""

    def __init__(self):
        super().__init__(list(ATTITUDE_NAMES) + list(LOAD_NAMES) + ["bearing.contact_force", "static.flying_height",
                                                                    "static.pitch", "static.roll"])

    def do_step(self, t, h):
        gap = self.values["slider.flying_height"]
        force = STIFFNESS * (-gap) ** 1.5 if gap < 0.0 else 0.0
        self.values.update({"bearing.force": force, "bearing.contact_force": force})

    def get_state(self):
        return None

    def set_state(self, state):
        pass


def drop(phase: float, impact_input: bool, dt: float = 1e-6, steps: int = 40) -> tuple[Slider, CoupledSystem]:
    """The slider dropped from ``phase`` of a step's travel above the disk, after ``steps`` steps."""
    slider, contact = Slider(phase * SPEED * dt, impact_input), AsperityContact()
    system = CoupledSystem(slider, contact, RampContact(False, 1e5, 180e-6),
                           CouplingSettings(tolerance=1e-9, max_iterations=200))
    system.start(0.0, steps * dt, {"static.preload": 0.0, "static.pitch_moment": 0.0, "static.roll_moment": 0.0},
                 {}, {})
    for k in range(steps):
        system.step(k * dt, dt)
    assert slider.state.x[0] > 0.0 and not system.contact   # it left the disk
    return slider, system


def rebound_ratio(phase: float, impact_input: bool) -> tuple[float, int]:
    """Rebound speed over impact speed of a drop, and the impact steps it took."""
    slider, system = drop(phase, impact_input)
    return float(slider.state.v[0]) / SPEED, system.impact_steps


@pytest.mark.parametrize("phase", [0.1, 0.3, 0.5, 0.7, 0.9])
def test_with_impact_steps_the_slider_never_leaves_faster_than_it_came(phase):
    ratio, impact_steps = rebound_ratio(phase, impact_input=True)
    assert 0.0 <= ratio <= 1.0
    assert impact_steps >= 2      # the step that ends in contact and the one that starts in it


def test_without_them_the_end_of_step_contact_force_throws_it_back_faster():
    """The same drops through a structure that has no impact input (a third-party FMU): the master
    cannot help, and the generalized-alpha steps add energy at some phase."""
    assert max(rebound_ratio(phase, impact_input=False)[0] for phase in (0.1, 0.3, 0.5, 0.7, 0.9)) > 1.5


@pytest.mark.parametrize("phase", [0.1, 0.5, 0.9])
def test_the_recorded_contact_impulse_is_the_momentum_the_contact_took(phase):
    """coupling.contact_impulse (CoupledSystem.contact_impulse) against the momentum balance of the free
    slider: the contact is the only force, every step that carries it is an impact step (impulse h f1),
    so the impulse is m (v_after - v_before) to rounding."""
    slider, system = drop(phase, impact_input=True)
    assert system.contact_impulse == pytest.approx(MASS * (slider.state.v[0] + SPEED), rel=1e-9)
    assert system.contact_impulse > MASS * SPEED   # it bounced: more than the momentum it came with

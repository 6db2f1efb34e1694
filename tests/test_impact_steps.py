"""The master's contact sub-steps and impact steps (orchestrator/coupling.py) on a slider dropped onto a
Hertz contact, F = k (-x)^(3/2).

References: energy conservation and Hertz's impact. The contact law is elastic, so the slider must
not leave faster than it came; the master's strong coupling exchanges only end-of-step loads.
A contact of 3.7 ns (5 m/s on k = 1e15 N/m^1.5) is shorter than the smallest sub-step (1 us / 256)
and is taken by impact steps; one of 0.58 us (0.5 m/s on 1e10) is resolved by the contact-force
error control and must reproduce Hertz's solution: peak force k delta_m^(3/2) with
delta_m = (5 m v^2 / (4 k))^(2/5), contact time (2 delta_m / v) B(2/5, 1/2) / (5/2), restitution 1.
Two stand-in FMUs (the same calls the master makes on real ones): a 0.1 mg rigid slider integrated by
fmus/structure/newmark.py, with or without the ``integrator.impact_step`` input, and a bearing that
is only the Hertz contact.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.special import beta

from fmus.contract import ATTITUDE_NAMES, LOAD_NAMES
from fmus.structure.newmark import NewmarkIntegrator, NewmarkState
from orchestrator.coupling import IMPACT_INPUT, RAMP_GAPS, UNKNOWNS, CoupledSystem, CouplingError, CouplingSettings
from orchestrator.ramp import RampContact
from standins import StandIn

MASS, STIFFNESS, SPEED = 1e-7, 1e15, 5.0   # kg, N/m^1.5, m/s


class Slider(StandIn):
    """x'' m = F (bearing.force); outputs the flying height x and its rate."""

    def __init__(self, height: float, impact_input: bool, speed: float = SPEED):
        super().__init__(list(UNKNOWNS) + list(ATTITUDE_NAMES) + list(RAMP_GAPS) + ([IMPACT_INPUT] if impact_input else []))
        self.integrator = NewmarkIntegrator(np.eye(1) * MASS, np.zeros((1, 1)), np.zeros((1, 1)), rho_inf=0.8)
        self.state = NewmarkState(np.array([height]), np.array([-speed]), np.zeros(1), np.zeros(1))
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

    def __init__(self, stiffness: float = STIFFNESS):
        super().__init__(list(ATTITUDE_NAMES) + list(LOAD_NAMES) + ["bearing.contact_force", "static.flying_height",
                                                                    "static.pitch", "static.roll"])
        self.stiffness = stiffness

    def do_step(self, t, h):
        gap = self.values["slider.flying_height"]
        force = self.stiffness * (-gap) ** 1.5 if gap < 0.0 else 0.0
        self.values.update({"bearing.force": force, "bearing.contact_force": force})

    def get_state(self):
        return None

    def set_state(self, state):
        pass


def drop(phase: float, impact_input: bool, dt: float = 1e-6, steps: int = 40,
         contact_tolerance: float = CouplingSettings.contact_tolerance) -> tuple[Slider, CoupledSystem]:
    """The slider dropped from ``phase`` of a step's travel above the disk, after ``steps`` steps."""
    slider, contact = Slider(phase * SPEED * dt, impact_input), AsperityContact()
    system = CoupledSystem(slider, contact, RampContact(False, 1e5, 180e-6),
                           CouplingSettings(tolerance=1e-9, max_iterations=200, contact_tolerance=contact_tolerance))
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
    assert impact_steps >= 1      # the smallest sub-step does not follow a contact of 3.7 ns


def test_without_them_the_end_of_step_contact_force_throws_it_back_faster():
    """The same drops through a structure that has no impact input (a third-party FMU): the master
    cannot help, and the generalized-alpha steps add energy at some phase."""
    assert max(rebound_ratio(phase, impact_input=False)[0] for phase in (0.1, 0.3, 0.5, 0.7, 0.9)) > 1.5


@pytest.mark.parametrize("phase", [0.1, 0.5, 0.9])
@pytest.mark.parametrize("contact_tolerance, rel", [(np.inf, 1e-9), (CouplingSettings.contact_tolerance, 5e-2)])
def test_the_recorded_contact_impulse_is_the_momentum_the_contact_took(phase, contact_tolerance, rel):
    """coupling.contact_impulse (CoupledSystem.contact_impulse) against the momentum balance of the free
    slider: the contact is the only force. Where every step that carries it is an impact step (impulse
    h f1; contact_tolerance inf) the impulse is m (v_after - v_before) to rounding. With the error control
    the steps the smallest sub-step resolves are generalized-alpha steps, whose impulse the master sums by
    the trapezoidal rule, exact for equal steps only (the sub-steps around the contact are not: 2.8 % at
    phase 0.1, where a 3.7 ns contact meets 3.9 ns sub-steps; 0.07 % for the resolved contact below)."""
    slider, system = drop(phase, impact_input=True, contact_tolerance=contact_tolerance)
    assert system.contact_impulse == pytest.approx(MASS * (slider.state.v[0] + SPEED), rel=rel)
    assert system.contact_impulse > MASS * SPEED   # it bounced: more than the momentum it came with


class Recorded(CoupledSystem):
    """The master, keeping (sub-step length, contact force at its start and end, impact step) of every
    accepted sub-step."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.samples: list[tuple[float, float, float, bool]] = []
        self.rejected = 0   # attempts in contact rejected for their contact error

    def _converge(self, *args, **kwargs):
        try:
            return super()._converge(*args, **kwargs)
        except CouplingError as error:
            self.rejected += error.reason == "contact" and self.contact
            raise

    def _accept(self, x, impact, h):
        f0 = self.contact_force
        super()._accept(x, impact, h)
        self.samples.append((h, f0, self.contact_force, impact))


SOFT, SLOW = 1e10, 0.5     # N/m^1.5, m/s: a contact of 0.58 us, 0.31 N
PRELOAD = 0.01             # N: the contact error's floor (CouplingSettings.contact_floor = 1 preload)


def hertz(mass: float, stiffness: float, speed: float) -> tuple[float, float]:
    """Hertz's impact of a rigid mass: (peak force N, contact time s)."""
    delta = (5.0 * mass * speed**2 / (4.0 * stiffness)) ** 0.4
    return stiffness * delta**1.5, 2.0 * delta / speed * beta(0.4, 0.5) / 2.5


def resolved_drop(contact_tolerance: float, impact_input: bool = True, phase: float = 0.5, dt: float = 1e-6,
                  master: type = Recorded):
    """The slow drop on the soft contact, dropped from ``phase`` of a step's travel above it, through ``master``
    (a Recorded master)."""
    slider, contact = Slider(phase * SLOW * dt, impact_input, speed=SLOW), AsperityContact(SOFT)
    system = master(slider, contact, RampContact(False, 1e5, 180e-6),
                    CouplingSettings(tolerance=1e-10, max_iterations=200, contact_tolerance=contact_tolerance))
    system.start(0.0, 4 * dt, {"static.preload": PRELOAD, "static.pitch_moment": 0.0, "static.roll_moment": 0.0},
                 {}, {})
    peak = 0.0
    for k in range(4):
        system.step(k * dt, dt)
        peak = max(peak, system.step_peak_force)
    assert slider.state.x[0] > 0.0 and not system.contact   # it left the disk
    h, _, force, _ = (np.array(c) for c in zip(*system.samples))
    touching = np.flatnonzero(force > 0.0)
    # from the middle of the sub-step the contact starts in (the first that ends in contact) to the middle of
    # the one it ends in (the first after the last in contact): the contact time, within half a sub-step
    ends = np.cumsum(h)
    duration = ends[touching[-1]] - ends[touching[0]] + 0.5 * (h[touching[0]] + h[touching[-1] + 1])
    return slider, system, peak, (duration, 0.5 * (h[touching[0]] + h[touching[-1] + 1]))


@pytest.mark.parametrize("phase", [0.1, 0.5, 0.9])
def test_a_resolved_contact_is_hertzs_impact(phase):
    slider, system, peak, (duration, within) = resolved_drop(0.02, phase=phase)
    f_max, t_contact = hertz(MASS, SOFT, SLOW)
    assert system.impact_steps <= 2     # followed throughout but at the kinks of its power-law onset and end
    assert peak == pytest.approx(f_max, rel=5e-3)
    assert abs(duration - t_contact) <= within + 2e-3 * t_contact
    assert -slider.state.v[0] / SLOW == pytest.approx(-1.0, abs=5e-3)    # it leaves as fast as it came
    assert system.contact_impulse == pytest.approx(2.0 * MASS * SLOW, rel=5e-3)


def test_the_resolved_peak_converges_with_the_contact_tolerance():
    """The sampled peak's error falls with the tolerance (the error control's h ~ tolerance^(1/2) makes the
    peak's sampling error ~ tolerance: -0.69 % at 0.08, -0.086 % at 0.005), and the contact takes more
    sub-steps (34 and 85)."""
    f_max, _ = hertz(MASS, SOFT, SLOW)
    (_, coarse, peak_coarse, _), (_, fine, peak_fine, _) = (resolved_drop(tol) for tol in (0.08, 0.005))
    assert abs(peak_fine - f_max) < 0.2 * abs(peak_coarse - f_max)
    touching = [sum(f1 > 0.0 for _, _, f1, _ in system.samples) for system in (coarse, fine)]
    assert touching[1] > 2 * touching[0]


def test_a_resolved_contact_needs_no_impact_input():
    """A third-party structure without ``integrator.impact_step`` gets the same resolved contact."""
    slider, system, peak, _ = resolved_drop(0.02, impact_input=False)
    assert -slider.state.v[0] / SLOW == pytest.approx(-1.0, abs=5e-3)
    assert peak == pytest.approx(hertz(MASS, SOFT, SLOW)[0], rel=5e-3)


def test_the_contact_error_sees_a_long_step_after_a_contact_ends():
    """The error of the contact force's load path (CoupledSystem.contact_error) against hand values: a force
    falling from 79 to 58 mN over 7.8 ns extrapolates to zero 22 ns into the next step; a 62.5 ns step that ends
    at zero carries the 58 mN on linearly (case III at 1.8945 ms, before the test): 2/3 of it is still there
    at 22 ns, far above the tolerance. An 8 ns step meets its extrapolation and passes."""
    system = CoupledSystem(Slider(1e-6, True), AsperityContact(), RampContact(False, 1e5, 180e-6), CouplingSettings())
    system.contact_force, system.previous_step = 0.058, (7.8e-9, 0.0787)
    tau = 0.058 / ((0.0787 - 0.058) / 7.8e-9)
    assert system.contact_deviation(62.5e-9, 0.0) == pytest.approx(0.058 * (1 - tau / 62.5e-9))
    assert system.contact_deviation(62.5e-9, 0.0) > 30 * 0.02 * 0.058
    assert system.contact_deviation(7.8e-9, 0.058 - 0.0207) < 1e-12     # on the extrapolation


class Unpredicted(Recorded):
    """The master without the contact error's prediction: every longer sub-step in a contact is tried first."""

    def predicted_contact_ratio(self, h):
        return 0.0


def test_the_predicted_contact_error_spares_the_rejected_attempts():
    """A step in contact that the last step's error predicts to fail is split without an attempt
    (CoupledSystem.predicted_contact_ratio). Against the same drop with every longer sub-step tried first:
    Hertz's impact as closely, with few of the converged attempts that are then rejected, about as many
    sub-steps and fewer passes."""
    f_max, _ = hertz(MASS, SOFT, SLOW)
    (slider, predicted, peak, _), (_, tried, _, _) = (resolved_drop(CouplingSettings.contact_tolerance, master=m)
                                                      for m in (Recorded, Unpredicted))
    assert peak == pytest.approx(f_max, rel=5e-3) and -slider.state.v[0] / SLOW == pytest.approx(-1.0, abs=5e-3)
    # measured: 4 attempts in contact rejected for their contact error against 36, 63 sub-steps against 107,
    # 213 passes against 394
    assert predicted.rejected < tried.rejected / 4
    assert len(predicted.samples) < 1.05 * len(tried.samples)
    assert predicted.passes < tried.passes


def test_a_contact_leaves_no_step_memory():
    """The halvings a contact's error asks for are not the step memory's: the steps after the contact's end fly
    at the full step (a convergence failure's halvings are, tests/test_coupling.py)."""
    slider, system, _, _ = resolved_drop(0.02)
    assert system.start_depth == 0
    h, f0, f1, _ = (np.array(c) for c in zip(*system.samples))
    last = np.flatnonzero(f1 > 0.0)[-1]
    after_step = np.flatnonzero(np.isclose(np.cumsum(h), np.ceil(np.sum(h[: last + 1]) / 1e-6) * 1e-6))[0]
    assert np.all(h[after_step + 1:] == 1e-6)

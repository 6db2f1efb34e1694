"""The master's model chord (orchestrator/coupling.py, acceleration.ModelChord).

References: (1) a linear fixed point, which the chord on the exact Jacobian reaches in one update
and, corrected by its secants, on a wrong model within n + 1 passes;
(2) the monolithic solution of the same integrator (each step's load solved directly by brentq),
which the model chord must reproduce while taking fewer passes than IQN-ILS alone
(``chord_above = inf``). The problem is the one
that made the chord necessary: a slider pressed onto the disk by its preload and held there by a
stiff repulsion (the case II slider trapped at 1.2 nm), where one microsecond step has a fixed-point
gain of ~200 and IQN-ILS starts every step with a blind relaxation. Stand-in FMUs
(tests/standins.py, tests/test_impact_steps.py): a rigid 0.6 mg slider under a sinusoidal base excitation,
and a bearing whose force F = P exp(-(h - h0)/lambda) is all contact, reporting its stiffness
K = F/lambda as ``bearing.K_11`` like the Reynolds bearing.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from fmus.contract import ATTITUDE_NAMES, LOAD_NAMES
from orchestrator.acceleration import IQNILS, ModelChord
from orchestrator.coupling import STIFFNESS_NAMES, CoupledSystem, CouplingSettings
from orchestrator.ramp import RampContact
from standins import StandIn
from test_impact_steps import Slider

PRELOAD, HEIGHT, DECAY = 24.5e-3, 1.2e-9, 0.1e-9      # N, m, m
MASS = 0.6e-6                                          # kg
BASE_ACCELERATION, BASE_FREQUENCY = 2000.0, 20e3       # m/s^2, Hz


def test_the_chord_on_the_exact_jacobian_of_a_linear_map_lands_on_its_fixed_point():
    rng = np.random.default_rng(3)
    A, b = rng.normal(size=(5, 5)) * 30.0, rng.normal(size=5)   # a map with a gain far beyond 1
    x_star = np.linalg.solve(np.eye(5) - A, b)
    x0 = rng.normal(size=5)
    x1 = ModelChord(A).update(x0, A @ x0 + b)
    assert np.allclose(x1, x_star, rtol=1e-12, atol=1e-12)


def test_the_secants_correct_a_wrong_model_so_a_linear_map_converges_within_n_plus_one_passes():
    """The multi-secant correction is exact on the span of the step's secants: with n independent secants of
    a linear map on R^n the next update lands on the fixed point (at most n + 1 passes), where the plain chord
    on a 40 % wrong model only creeps or diverges (the reference: the fixed point solved directly)."""
    rng = np.random.default_rng(7)
    n = 5
    A, b = rng.normal(size=(n, n)) * 30.0, rng.normal(size=n)
    x_star = np.linalg.solve(np.eye(n) - A, b)
    G = A * (1.0 + 0.4 * rng.uniform(-1.0, 1.0, size=(n, n)))   # the model: every entry up to 40 % off

    def errors(chord: ModelChord, passes: int) -> list[float]:
        x, out = np.zeros(n), []
        for _ in range(passes):
            x = chord.update(x, A @ x + b)
            out.append(float(np.max(np.abs(x - x_star)) / np.max(np.abs(x_star))))
        return out

    corrected = errors(ModelChord(G), n + 1)
    plain = ModelChord(G)
    plain.update = lambda x, hx: x - plain._inverse @ (hx - x)   # the chord without its secants
    assert corrected[-1] < 1e-10
    assert min(errors(plain, n + 1)) > 1e-3


class PressedSlider(Slider):
    """The rigid slider of tests/test_impact_steps.py (mass MASS), pressed down by the preload and
    shaken by the base: m x'' = F - P + m a sin(2 pi f t)."""

    def __init__(self):
        super().__init__(HEIGHT, impact_input=False)
        self.integrator.__init__(np.eye(1) * MASS, np.zeros((1, 1)), np.zeros((1, 1)), rho_inf=0.8)
        self.state = type(self.state)(np.array([HEIGHT]), np.zeros(1), np.zeros(1), np.array([0.0]))

    def do_step(self, t, h):
        shake = MASS * BASE_ACCELERATION * math.sin(2 * math.pi * BASE_FREQUENCY * (t + h))
        load = self.values["bearing.force"]
        self.state = self.integrator.step(self.state, np.array([load - PRELOAD + shake]), h)
        self._write()


class StiffRepulsion(StandIn):
    """A contact force F = P exp(-(h - h0)/lambda), K_11 = -dF/dh, the other stiffness entries 0."""

    def __init__(self):
        super().__init__(list(ATTITUDE_NAMES) + list(LOAD_NAMES) + list(STIFFNESS_NAMES) +
                         ["bearing.contact_force", "static.flying_height", "static.pitch", "static.roll"])
        self.values["slider.flying_height"] = HEIGHT
        self._write()

    def do_step(self, t, h):
        self._write()

    def _write(self):
        # continued linearly (C1) 10 decay lengths below h0, where the iteration may send the slider
        depth = (HEIGHT - self.values["slider.flying_height"]) / DECAY
        force = PRELOAD * math.exp(min(depth, 10.0)) * (1.0 + max(depth - 10.0, 0.0))
        self.values.update({"bearing.force": force, "bearing.contact_force": force,   # all of it contact
                            "bearing.K_11": PRELOAD * math.exp(min(depth, 10.0)) / DECAY})

    def get_state(self):
        return self.values["slider.flying_height"]

    def set_state(self, state):
        self.values["slider.flying_height"] = state
        self._write()


def _monolithic(steps: int = 100, dt: float = 1e-6) -> np.ndarray:
    """The same integrator with each step's load solved directly: F = B(h(F)) by bisection-secant
    (brentq) on the scalar load, to 1e-15 N, with no coupling iteration at all."""
    slider, bearing = PressedSlider(), StiffRepulsion()
    heights = []
    for k in range(steps):
        start = slider.get_state()

        def mismatch(load):
            slider.set_state(start)
            slider.values["bearing.force"] = load
            slider.do_step(k * dt, dt)
            bearing.set_state(slider.state.x[0])
            return load - bearing.values["bearing.force"]

        mismatch(brentq(mismatch, 0.0, 1.0, xtol=1e-15, rtol=1e-14))
        heights.append(slider.state.x[0])
    return np.array(heights)


def _run(settings: CouplingSettings, steps: int = 100, dt: float = 1e-6):
    slider, bearing = PressedSlider(), StiffRepulsion()
    system = CoupledSystem(slider, bearing, RampContact(False, 1e5, 180e-6), settings)
    system.start(0.0, steps * dt, {"static.preload": PRELOAD, "static.pitch_moment": 0.0,
                                   "static.roll_moment": 0.0}, {}, {})
    heights, passes = [], 0
    for k in range(steps):
        passes += system.step(k * dt, dt).iterations
        heights.append(slider.state.x[0])
    return np.array(heights), passes, system


def test_the_model_chord_reaches_the_monolithic_solution_of_a_slider_held_by_a_stiff_repulsion_in_fewer_passes():
    reference = _monolithic()
    heights, chord_passes, system = _run(CouplingSettings())
    _, iqn_passes, iqn = _run(CouplingSettings(chord_above=math.inf))
    swing = np.ptp(reference)
    assert swing > 5e-12                                   # the base does move the slider on its film
    assert system.halved_steps == 0                        # so the same 1 us steps as the reference
    # the tolerance's load error (1e-6 of the preload) over the film stiffness P/lambda is 1e-16 m
    assert np.max(np.abs(heights - reference)) < 1e-15
    assert iqn.chord_steps == 0 and system.chord_steps > 0
    assert chord_passes < 0.6 * iqn_passes


def test_a_chord_on_a_wrong_stiffness_hands_the_step_to_iqn_ils():
    """A bearing that reports a stiffness 1000 times too small: the chord is then nearly the plain
    Gauss-Seidel pass, which diverges at this gain; with no halving allowed, every step still
    converges because the diverging chord hands it to IQN-ILS (without that the run stops)."""
    class Understated(StiffRepulsion):
        def _write(self):
            super()._write()
            self.values["bearing.K_11"] *= 1e-3

    slider = PressedSlider()
    system = CoupledSystem(slider, Understated(), RampContact(False, 1e5, 180e-6), CouplingSettings(max_halvings=0))
    system.start(0.0, 1e-4, {"static.preload": PRELOAD, "static.pitch_moment": 0.0, "static.roll_moment": 0.0},
                 {}, {})
    for k in range(50):
        system.step(k * 1e-6, 1e-6)
    assert system.chord_steps > 0 and system.halved_steps == 0
    assert np.max(np.abs(slider.state.x[0] - _monolithic(50)[-1])) < 1e-15


def test_a_bearing_without_stiffness_outputs_keeps_iqn_ils():
    class NoStiffness(StiffRepulsion):
        def __init__(self):
            super().__init__()
            for name in STIFFNESS_NAMES:
                del self.variables[name]

    system = CoupledSystem(PressedSlider(), NoStiffness(), RampContact(False, 1e5, 180e-6), CouplingSettings())
    system.start(0.0, 1e-5, {"static.preload": PRELOAD, "static.pitch_moment": 0.0, "static.roll_moment": 0.0},
                 {}, {})
    for k in range(5):
        system.step(k * 1e-6, 1e-6)
    assert system._read_stiffness() is None and system.chord_steps == 0 and isinstance(system.acceleration, IQNILS)


def test_chord_settings_are_checked():
    with pytest.raises(ValueError, match="chord_above"):
        CouplingSettings(chord_above=0.0)
    with pytest.raises(ValueError, match="chord_rate"):
        CouplingSettings(chord_rate=1.0)


def test_the_command_line_switches_the_chord_off_and_the_summary_counts_every_pass(built_fmus, tmp_path):
    """``hddshock run --no-chord``: recorded in summary.json, which also counts every pass (those of
    attempts abandoned for a halving included, so never fewer than the converged passes per step)."""
    from orchestrator.cli import main

    for flags, chord in (([], True), (["--no-chord"], False)):
        out = tmp_path / str(chord)
        assert main(["run", "--case", "I", "--structure", str(built_fmus["structure"]), "--bearing",
                     str(built_fmus["linear"]), "--t-end", "2e-5", "--out", str(out), *flags]) == 0
        coupling = json.loads((out / "I" / "summary.json").read_text())["coupling"]
        assert coupling["model_chord"] is chord and coupling["chord_steps"] == 0   # linear bearing: no K outputs
        assert coupling["passes"] >= round(coupling["mean_iterations"] * 20)

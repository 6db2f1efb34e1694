"""Time-dependent Reynolds bearing (fmus/airbearing/reynolds/dynamic.py), verified against independent limits.

The shipped femto design on a coarse grid (61 x 49) keeps the run times short; every comparison is
made on one and the same discretization, so the grid does not enter the tolerances.
"""
from __future__ import annotations

import copy
import math
from dataclasses import fields, replace
import pickle

import numpy as np
import pytest
from scipy.optimize import brentq

from fmus.airbearing.reynolds import Attitude, OperatingConditions, load_design
from fmus.airbearing.reynolds.dynamic import (_SUBSTEP_INPUTS, FilmBearing, TransientBearing, TransientSettings,
                                              TransientState, continuous_flow_factor, static_equilibrium)
from fmus.airbearing.reynolds.flow_factor import get_flow_factor
from fmus.airbearing.reynolds.hdi import HdiModel
from fmus.airbearing.reynolds.spacing import corner_arms
from fmus.airbearing.reynolds.static import static_targets

GRID = (61, 49)


def _transient(settings=TransientSettings()):
    design = load_design()
    bearing = FilmBearing(design, OperatingConditions(), grid=GRID)
    return TransientBearing(bearing, HdiModel(design, bearing.cells), settings)


@pytest.fixture(scope="module")
def flying():
    """(TransientBearing, Equilibrium) of the default design under the paper's 24.5 mN gram load."""
    tb = _transient()
    eq = static_equilibrium(tb, static_targets(tb.bearing.design, 24.5e-3), initial=Attitude(11e-9, 105e-6, -4e-6))
    return tb, eq


def _harmonic_response(tb, eq, axis, amplitude, frequency, dt, cycles=3.0):
    """In-phase and quadrature load response (3,) each to attitude[axis] = a0 + amplitude sin(w t), fitted after one cycle."""
    a0 = eq.attitude.as_array()
    state = tb.start(eq.attitude, eq.P)
    n = int(round(cycles / frequency / dt))
    t = dt * np.arange(1, n + 1)
    loads = np.empty((n, 3))
    for k in range(n):
        a = a0.copy()
        a[axis] += amplitude * math.sin(2 * math.pi * frequency * t[k])
        state = tb.advance(state, Attitude.from_array(a), dt)
        loads[k] = tb.loads(state).total
    keep = t > 1.0 / frequency
    w = 2 * math.pi * frequency
    basis = np.stack([np.sin(w * t[keep]), np.cos(w * t[keep]), np.ones(keep.sum())], axis=1)
    coef = np.linalg.lstsq(basis, loads[keep], rcond=None)[0]
    return coef[0], coef[1]


def test_equilibrium_carries_the_load_with_hdi_forces(flying):
    """Static start: air + contact + intermolecular loads equal the targets; the intermolecular part is attractive."""
    tb, eq = flying
    targets = static_targets(tb.bearing.design, 24.5e-3)
    assert np.allclose(eq.loads.total, targets, rtol=0, atol=1e-9 * targets[0] * np.array([1, 1e-3, 1e-3]))
    assert eq.loads.hdi.intermolecular[0] < 0 and eq.loads.hdi.contact[0] == 0.0
    # a step at rest keeps the equilibrium (BDF2 started from the steady state)
    state = tb.advance(tb.start(eq.attitude, eq.P), eq.attitude, 1e-6)
    assert np.allclose(tb.loads(state).total, eq.loads.total, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("axis, amplitude", [(0, 0.05e-9), (1, 0.2e-6)])
def test_low_frequency_harmonic_motion_reproduces_static_stiffness_and_squeeze_damping(flying, axis, amplitude):
    """1 kHz heave or pitch: dynamic K within 5 % of the static stiffness (direct sensitivity of the steady
    equations) and dynamic C within 3 % of the low-frequency squeeze damping of the linearized steady theory."""
    tb, eq = flying
    in_phase, quadrature = _harmonic_response(tb, eq, axis, amplitude, 1e3, 2e-6)
    K = -in_phase / amplitude
    C = -quadrature / (amplitude * 2 * math.pi * 1e3)
    assert K[axis] == pytest.approx(eq.stiffness[axis, axis], rel=0.05)
    assert C[axis] == pytest.approx(eq.damping[axis, axis], rel=0.03)
    assert K[axis] > 0 and C[axis] > 0


def test_squeeze_damping_falls_off_quadratically_with_frequency(flying):
    """Linear theory: C(w) = C0 (1 - (w/w_c)^2 + ...), so the damping deficit quadruples from 1 to 2 kHz."""
    tb, eq = flying
    deficit = []
    for f in (1e3, 2e3):
        _, quadrature = _harmonic_response(tb, eq, 0, 0.05e-9, f, 2e-6)
        C = -quadrature[0] / (0.05e-9 * 2 * math.pi * f)
        deficit.append(1 - C / eq.damping[0, 0])
    assert deficit[0] > 0
    assert deficit[1] / deficit[0] == pytest.approx(4.0, rel=0.25)


class _FreeSlider:
    """A rigid slider (mass, pitch and roll inertia of the design) under a constant suspension load, coupled
    implicitly to the transient bearing: Newmark average acceleration, Newton on the end-of-step attitude
    with the step's Jacobian from finite differences and Broyden updates."""

    def __init__(self, tb, eq, targets):
        d = tb.bearing.design
        L = d.length
        m = d.mass
        # generalized coordinates (h, pitch, roll) at the trailing-edge centre; centre of mass at (L/2, W/2)
        self.M = np.array([[m, m * L / 2, 0], [m * L / 2, m * L**2 / 4 + d.pitch_inertia, 0], [0, 0, d.roll_inertia]])
        self.tb, self.targets = tb, np.asarray(targets, float)
        self.state = tb.start(eq.attitude, eq.P)
        self.a = eq.attitude.as_array()
        self.v = np.zeros(3)
        self.acc = np.linalg.solve(self.M, tb.loads(self.state).total - self.targets)

    def _residual(self, a1, base, dt):
        s1 = self.tb.advance(self.state, Attitude.from_array(a1), dt)
        acc1 = self.Minv @ (self.tb.loads(s1).total - self.targets)
        return a1 - base - dt**2 / 4 * acc1, s1, acc1

    def step(self, dt):
        self.Minv = np.linalg.inv(self.M)
        base = self.a + dt * self.v + dt**2 / 4 * self.acc
        a1 = self.a + dt * self.v  # predictor (the stiff bearing keeps the slider close to its last attitude)
        G, s1, acc1 = self._residual(a1, base, dt)
        J = np.empty((3, 3))   # Jacobian of the discrete step by finite differences
        for k, delta in enumerate((1e-12, 1e-9, 1e-9)):
            d = np.zeros(3)
            d[k] = delta
            J[:, k] = (self._residual(a1 + d, base, dt)[0] - G) / delta
        for _ in range(30):
            if np.all(np.abs(G) < np.array([1e-14, 1e-11, 1e-11])):
                break
            da = -np.linalg.solve(J, G)
            a1 = a1 + da
            G_new, s1, acc1 = self._residual(a1, base, dt)
            J = J + np.outer(G_new - G - J @ da, da) / (da @ da)   # Broyden update
            G = G_new
        else:
            raise AssertionError(f"free-slider step did not converge: residual {G}")
        self.v = self.v + dt / 2 * (self.acc + acc1)
        self.a, self.acc, self.state = a1, acc1, s1


def test_step_in_load_settles_on_the_static_attitude_of_the_new_load(flying):
    """A free slider at equilibrium under 24.5 mN gets 30 mN (a step with a 20 us smooth rise); after 200 us it rests
    at the static attitude that static_equilibrium finds for 30 mN (0.1 % of h and pitch, 0.05 urad of roll)."""
    tb0, eq = flying
    tb = TransientBearing(tb0.bearing, tb0.hdi, TransientSettings(tolerance=1e-9))
    before = static_targets(tb.bearing.design, 24.5e-3)
    after = static_targets(tb.bearing.design, 30e-3)
    slider = _FreeSlider(tb, eq, before)
    history = []
    for k in range(1, 201):
        w = min(1.0, k / 20)
        slider.targets = before + w * w * (3 - 2 * w) * (after - before)
        slider.step(1e-6)
        history.append(slider.a.copy())
    new = static_equilibrium(tb, after, initial=eq.attitude).attitude.as_array()
    assert new[0] < eq.attitude.flying_height  # heavier: lower
    assert slider.a[0] == pytest.approx(new[0], rel=1e-3)
    assert slider.a[1] == pytest.approx(new[1], rel=1e-3)
    assert slider.a[2] == pytest.approx(new[2], abs=5e-8)
    late = np.array(history[-20:]).mean(axis=0)   # no slow drift left: the last 20 us average agrees as well
    assert late[:2] == pytest.approx(new[:2], rel=1e-3)


def _shock_like(tb, eq, dt, t_end=300e-6):
    """Prescribed shock-like excursion (smooth, 200 us): the slider dips by up to 4 nm, rises, returns; pitch and roll
    swing by 10 and 2 urad."""
    a0 = eq.attitude.as_array()
    state = tb.start(eq.attitude, eq.P)
    out = []
    for k in range(1, int(round(t_end / dt)) + 1):
        t = k * dt
        bump = math.sin(math.pi * t / 200e-6) ** 2 if t < 200e-6 else 0.0
        s = math.sin(2 * math.pi * t / 200e-6) * bump
        a = a0 + np.array([-5e-9 * s, 10e-6 * bump * bump, 2e-6 * s])
        state = tb.advance(state, Attitude.from_array(a), dt)
        out.append(tb.loads(state).total)
    return np.array(out)


def test_halving_the_time_step_changes_a_shock_like_response_by_less_than_two_percent(flying):
    """Self-convergence of BDF2: the load history at dt = 2 us and 1 us (no sub-stepping) differ by < 2 % of its range,
    and the difference shrinks at second order from 4 us to 2 us to 1 us."""
    tb0, eq = flying
    tb = TransientBearing(tb0.bearing, tb0.hdi, TransientSettings(max_substep=math.inf))
    coarse, mid, fine = (_shock_like(tb, eq, dt) for dt in (4e-6, 2e-6, 1e-6))
    swing = np.ptp(fine[:, 0])
    e_mid = np.max(np.abs(mid[:, 0] - fine[1::2, 0]))
    e_coarse = np.max(np.abs(coarse[:, 0] - mid[1::2, 0]))
    assert e_mid < 0.02 * swing
    assert e_coarse / e_mid > 3.0  # ~4 for a second-order scheme


def test_a_corner_driven_to_zero_and_negative_spacing_gives_contact_without_failure(flying):
    """Rolling the slider until its lowest corner is 2 nm into the disk: contact force appears, the pressure solve and
    every output stay finite, and the contact roll moment has the sign of the contact side."""
    tb, eq = flying
    a0 = eq.attitude.as_array()
    state = tb.start(eq.attitude, eq.P)
    nodes = tb.bearing.cells.nodes
    lowest = lambda droll: float(nodes.spacing(Attitude.from_array(a0 + np.array([0.0, 0.0, droll]))).min())
    droll = brentq(lambda r: lowest(r) + 2e-9, 0.0, 1e-3)     # the lowest corner 2 nm into the disk
    seen = []
    for k in range(1, 61):
        a = a0 + np.array([0.0, 0.0, droll * min(1.0, k / 40)])     # roll > 0 lowers the y = 0 side
        state = tb.advance(state, Attitude.from_array(a), 1e-6)
        loads = tb.loads(state)
        assert np.all(np.isfinite(loads.total)) and np.all(np.isfinite(state.P))
        seen.append((state.min_clearance, loads.hdi.contact[0], loads.hdi.contact[2]))
    clearance, contact, roll_moment = np.array(seen).T
    assert clearance.min() < 0.0
    assert contact[-1] > 0.0 and roll_moment[-1] < 0.0
    assert np.all(contact[clearance > tb.hdi.contact.onset] == 0.0)
    K, C = tb.linearize(state)
    assert np.all(np.isfinite(K)) and np.all(np.isfinite(C)) and K[0, 0] > eq.stiffness[0, 0]


def _replay(tb, start, P0, path, dt, **changes):
    """(sub-steps per step, loads (total F, Mp, Mr, air F, Mp, Mr) after each step) of the attitudes ``path`` in
    steps of dt from ``start`` with pressure P0, by a copy of ``tb`` with its settings changed by ``changes``."""
    tb_c = TransientBearing(tb.bearing, tb.hdi, replace(tb.settings, **changes))
    state, substeps, loads = tb_c.start(start, P0), [], []
    for a in path:
        substeps.append(tb_c.substeps(state, dt))
        state = tb_c.advance(state, Attitude.from_array(a), dt)
        out = tb_c.loads(state)
        loads.append(np.r_[out.total, out.air])
    return np.array(substeps), np.array(loads)


#: the reference of the sub-step floor's tests: the rule down to the film floor, with the cap lifted so that it
#: never binds (the default cap of 8 would bind at the film floor and make it no finer than the default)
FILM_FLOOR = {"substep_clearance": 0.0, "max_substeps": 64}


def test_a_corner_in_contact_needs_no_sub_steps_below_the_substep_clearance(flying):
    """Against the same motion resolved down to the film floor (substep_clearance = 0, the rule
    before session 4): rolling the lowest corner 4.5 nm into the disk and back over 120 us, the
    default 10 nm floor of the sub-step rule takes at most two sub-steps per 1 us step where the film floor
    takes four times as many or more at the contact and nearly twice as many in all (measured: 120 against 239),
    and the loads agree to 1e-4 of their peak (the air part, the only one the sub-steps change, to 2e-3 of its
    own)."""
    tb, eq = flying
    a0 = eq.attitude.as_array()
    nodes = tb.bearing.cells.nodes
    lowest = lambda droll: float(nodes.spacing(Attitude.from_array(a0 + np.array([0.0, 0.0, droll]))).min())
    droll = brentq(lambda r: lowest(r) + 4.5e-9, 0.0, 1e-3)

    path = [a0 + np.array([0.0, 0.0, droll * (1 - abs(k - 60) / 60)]) for k in range(120)]
    n_floor, resolved = _replay(tb, eq.attitude, eq.P, path, 1e-6, **FILM_FLOOR)
    n, loads = _replay(tb, eq.attitude, eq.P, path, 1e-6)
    assert n.max() <= 2 and n_floor.max() >= 4 * n.max() and n.sum() < 0.6 * n_floor.sum()
    peak = np.abs(resolved).max(axis=0)
    assert np.all(np.abs(loads[:, :3] - resolved[:, :3]).max(axis=0) <= 1e-4 * peak[:3])
    assert np.all(np.abs(loads[:, 3:] - resolved[:, 3:]).max(axis=0) <= 2e-3 * peak[3:])


def test_a_slider_pitching_about_a_corner_in_contact_takes_sub_steps_by_each_nodes_clearance(flying):
    """The sub-step rule bounds each node's spacing change by a fraction of that node's clearance. A slider
    pitching at 100 kHz by +-50 urad with its lowest trailing corner held 2 nm in the disk moves its leading
    edge by up to 27 nm per 1 us step at 60-150 nm of clearance, its contacting corner barely: at most 5
    sub-steps per step, and a third or less of what the largest corner motion over the least clearance (the
    rule until session 10) asks, up to 10 per step (measured: 154 against 480 after the first 10 steps).
    Against the same motion resolved with 32 sub-steps per step the loads agree to 5e-4 of their peak
    (pitch moment 5e-3), the air part to 6e-3 of its own (measured: 2.4e-4, 3.2e-3, 4.2e-3; the corner
    rule 1.7e-4, 2.3e-3, 3.1e-3)."""
    tb, eq = flying
    a0 = eq.attitude.as_array()
    nodes = tb.bearing.cells.nodes
    lowest = lambda droll: float(nodes.spacing(Attitude.from_array(a0 + np.array([0.0, 0.0, droll]))).min())
    droll = brentq(lambda r: lowest(r) + 2e-9, 0.0, 1e-3)
    dt, ramp = 1e-6, 10
    path = [a0 + np.array([0.0, 50e-6 * math.sin(2 * math.pi * 100e3 * k * dt), droll * min(1.0, k / ramp)])
            for k in range(1, 81)]
    n, loads = _replay(tb, eq.attitude, eq.P, path, dt)
    _, resolved = _replay(tb, eq.attitude, eq.P, path, dt, max_substep=dt / 32, max_substeps=64,
                          motion_fraction=tb.settings.motion_fraction / 4)
    # what the corner rule asks for each step's own motion: the corners' largest spacing change over the least
    # clearance at the step's end
    arms = corner_arms(tb.bearing.design)
    previous = [a0] + path[:-1]
    corner_rule = [math.ceil(np.abs(arms @ (a1 - a0_)).max()
                             / (tb.settings.motion_fraction * max(float(nodes.spacing(Attitude.from_array(a1)).min()),
                                                                  tb.settings.substep_clearance)))
                   for a0_, a1 in zip(previous[ramp:], path[ramp:])]
    assert n[ramp:].max() <= 5 and max(corner_rule) >= 10 and 3 * n[ramp:].sum() <= sum(corner_rule)
    peak = np.abs(resolved).max(axis=0)
    assert np.all(np.abs(loads[:, :3] - resolved[:, :3]).max(axis=0) <= np.array([5e-4, 5e-3, 5e-4]) * peak[:3])
    assert np.all(np.abs(loads[:, 3:] - resolved[:, 3:]).max(axis=0) <= 6e-3 * peak[3:])


@pytest.mark.parametrize("speed", [0.1, 1.0])
def test_a_landing_approach_needs_no_sub_steps_below_the_substep_clearance(flying, speed):
    """A landing-like heave at 0.1 and 1 m/s, in the 20 ns steps a coupled landing takes: from 50 nm above
    the flying attitude down until the lowest node is 5 nm into the disk, and back. Against the same motion
    resolved down to the film floor (substep_clearance = 0, up to 64 sub-steps per step): the default 10 nm
    floor takes fewer sub-steps (measured: 67 against 221 at 0.1 m/s, 29 against 85 at 1 m/s, where the cap
    of 8 binds at the contact), and the loads agree to 2e-5 of their peak, the air part to 3e-3 of its own,
    the impulse of the total load to 3e-5 (measured: 4.7e-6, 1.0e-3, 6.3e-6 at 0.1 m/s; 1.1e-7, 3.8e-6,
    3.9e-9 at 1 m/s)."""
    tb, eq = flying
    top = eq.attitude.as_array() + np.array([50e-9, 0.0, 0.0])
    nodes = tb.bearing.cells.nodes
    dz = brentq(lambda z: float(nodes.spacing(Attitude.from_array(top + np.array([z, 0, 0]))).min()) + 5e-9, -1e-6, 0.0)
    dt = 20e-9
    n_half = int(round(-dz / speed / dt))
    P_top = tb.bearing.solve(Attitude.from_array(top), P0=eq.P).P

    path = [top + np.array([dz * (1 - abs(k + 1 - n_half) / n_half), 0.0, 0.0]) for k in range(2 * n_half + 1)]
    n_floor, resolved = _replay(tb, Attitude.from_array(top), P_top, path, dt, **FILM_FLOOR)
    n, loads = _replay(tb, Attitude.from_array(top), P_top, path, dt)
    assert n.sum() < n_floor.sum()
    peak = np.abs(resolved).max(axis=0)
    assert np.all(np.abs(loads[:, :3] - resolved[:, :3]).max(axis=0) <= 2e-5 * peak[:3])
    assert np.all(np.abs(loads[:, 3:] - resolved[:, 3:]).max(axis=0) <= 3e-3 * peak[3:])
    assert abs(loads[:, 0].sum() / resolved[:, 0].sum() - 1) < 3e-5


def test_state_is_not_changed_by_advance_and_a_repeat_is_bit_identical(flying):
    """advance is a function of (state, input): repeating a step from a kept state gives identical arrays."""
    tb, eq = flying
    s0 = tb.start(eq.attitude, eq.P)
    a = eq.attitude.as_array() + np.array([1e-9, 2e-6, 0.0])
    s1 = tb.advance(s0, Attitude.from_array(a), 1e-6)
    s1b = tb.advance(s0, Attitude.from_array(a), 1e-6)
    assert np.array_equal(s1.P, s1b.P) and np.array_equal(s0.P, eq.P.ravel())
    # a state is a value: its arrays are read-only, so the FMU's saved copies may share them
    saved = copy.deepcopy(s1)
    assert saved.P is s1.P and saved.counters == s1.counters and saved.counters is not s1.counters
    with pytest.raises(ValueError):
        s1.P[0] = 2.0
    restored = copy.deepcopy(pickle.loads(pickle.dumps(s1)))     # a serialized state is frozen again when copied
    assert not restored.PH.flags.writeable and np.array_equal(restored.PH, s1.PH)
    s2, s2b = (tb.advance(st, Attitude.from_array(a + 1e-10), 1e-6) for st in (s1, restored))
    assert np.array_equal(s2.P, s2b.P) and np.array_equal(s2.PH, s2b.PH)


def test_continuous_fukui_kaneko_removes_the_jumps_and_stays_within_the_fit():
    """The published fit jumps by 0.14 % and 0.27 % of Q_P at D = 5 and 0.15; the blend is continuous and within 0.3 %."""
    D = np.geomspace(0.02, 50, 400001)
    Q, dQ = continuous_flow_factor("fukui-kaneko")(D)
    Q0, _ = get_flow_factor("fukui-kaneko")(D)
    assert np.max(np.abs(np.diff(Q)) / Q[1:]) < 1e-4
    assert np.max(np.abs(Q / Q0 - 1)) < 3e-3
    interior = slice(1, -1)
    assert np.allclose(np.gradient(Q, D)[interior], dQ[interior], rtol=2e-3)


def test_fast_flow_rate_and_loads_equal_their_direct_forms(flying):
    """The residual's one-pass continuous Fukui-Kaneko rate q(D) (dynamic._continuous_fk_rate_value) and the
    Jacobian's rate and slope (dynamic._continuous_fk_rate_and_slope) against the piece-by-piece form with masks
    (_continuous_fk_rate): bit-identical on every piece, blend and boundary, and 6 q / D is the model's Q; the
    exponential scheme's unmasked A and A' against its masked form (bit-identical); TransientBearing.loads' air
    part against loads.integrate of the gauge pressure."""
    from fmus.airbearing.reynolds import dynamic
    from fmus.airbearing.reynolds.loads import integrate
    from fmus.airbearing.reynolds.reynolds import _scheme_exponential

    blend_ends = np.array([dynamic._BLEND_LO, dynamic._BLEND_HI])
    D = np.concatenate([np.geomspace(1e-4, 100, 200001), [5.0, 0.15, 0.01], 5.0 * blend_ends, 0.15 * blend_ends])
    flow = continuous_flow_factor("fukui-kaneko")
    q = flow.rate(D)
    assert np.array_equal(q, dynamic._continuous_fk_rate(D, False)[0])
    for part in (D > 6, (D > 0.15 * dynamic._BLEND_LO) & (D < 0.3)):   # the top piece only; no D below the blend
        assert np.array_equal(flow.rate(D[part]), dynamic._continuous_fk_rate(D[part], False)[0])
    assert np.allclose(6 * q / D, flow(D)[0], rtol=1e-15, atol=0)
    slow = dynamic._continuous_fk_rate(D, True)
    for part in (slice(None), D > 6):
        fast = dynamic._continuous_fk_rate_and_slope(D[part])
        assert all(np.array_equal(f, s[part]) for f, s in zip(fast, slow))
    x = np.concatenate([np.geomspace(1e-5, 700.0, 100001), [1e-5, 700.0]])
    masked = _scheme_exponential(np.concatenate([x, [0.0]]), True)    # x = 0 takes the masked form
    assert all(np.array_equal(f, m[:-1]) for f, m in zip(_scheme_exponential(x, True), masked))
    tb, eq = flying
    b = tb.bearing
    state = tb.advance(tb.start(eq.attitude, eq.P), Attitude.from_array(eq.attitude.as_array() + [-1e-9, 2e-6, 0]), 1e-6)
    gauge = (state.P.reshape(b.shape) - 1.0) * b.conditions.ambient_pressure
    air = np.array(integrate(gauge, b.area, b.arm_pitch, b.arm_roll)[:3])
    assert np.allclose(tb.loads(state).air, air, rtol=1e-13, atol=1e-13 * abs(air[0]))


def test_lift_off_to_microns_and_crash_back_into_the_disk(flying):
    """The paper's case III in prescribed form: the slider lifts to 6 um in 150 us (air force falls to ~0, squeeze
    suction while lifting, nothing at rest at the top), drops back into the disk within 100 us (the trailing pad 2 nm into it) and stays 50 us:
    the solver never fails, the contact force carries the landing, every load stays finite."""
    tb, eq = flying
    a0 = eq.attitude.as_array()
    state = tb.start(eq.attitude, eq.P)
    top, dip = 6e-6, eq.attitude.flying_height + 2e-9
    record = []
    for k in range(1, 301):
        t = k * 1e-6
        if t <= 150e-6:
            h = a0[0] + top * math.sin(0.5 * math.pi * t / 150e-6) ** 2
        elif t <= 250e-6:
            h = a0[0] + top - (top + dip) * ((t - 150e-6) / 100e-6) ** 2
        else:
            h = a0[0] - dip
        state = tb.advance(state, Attitude(h, a0[1], a0[2]), 1e-6)
        loads = tb.loads(state)
        assert np.all(np.isfinite(loads.total))
        record.append((t, state.min_clearance, loads.air[0], loads.hdi.contact[0]))
    t, clearance, air, contact = np.array(record).T
    peak = int(np.argmax(clearance))                # at rest 6 um up: no bearing left to speak of
    assert clearance[peak] > 5.9e-6 and abs(air[peak]) < 0.01 * eq.loads.air[0]
    assert air[:50].min() < 0.0                     # lifting fast: squeeze suction
    assert clearance[-1] < 0.0 and np.all(contact[t > 250e-6] > 0.0)
    assert np.all(contact[clearance > tb.hdi.contact.onset] == 0.0)


def test_a_head_slap_corner_landing_at_metres_per_second_never_fails(flying):
    """The landing after a lift-off in the coupled case II run (pitch -32 mrad, roll 3 mrad: the leading-edge corner
    first) falling at 4.5 m/s from 1.5 um above the disk to 0.75 um into it, in 0.1 us steps. Limit case: the squeeze
    film cushions (air force > 0, rising as the corner closes in) and past contact the Greenwood-Williamson force
    grows with the penetration; the pressure solve must not fail (BDF2 -> backward Euler fallback, line search,
    node-wise positivity bound), every load stays finite."""
    tb, eq = flying
    nodes = tb.bearing.cells.nodes
    tilt = np.array([0.0, -32e-3, 3e-3])
    lowest = float(nodes.spacing(Attitude.from_array(tilt)).min())     # clearance of the lowest point at h_ref = 0
    state = tb.start(Attitude(1.5e-6 - lowest, tilt[1], tilt[2]), tb.bearing.solve(Attitude(1.5e-6 - lowest, tilt[1],
                                                                                              tilt[2])).P)
    seen = []
    for k in range(1, 6):
        a = Attitude(1.5e-6 - 4.5 * 0.1e-6 * k - lowest, tilt[1], tilt[2])
        state = tb.advance(state, a, 0.1e-6)
        loads = tb.loads(state)
        assert np.all(np.isfinite(loads.total)) and np.all(np.isfinite(state.P)) and state.P.min() > 0
        seen.append((state.min_clearance, loads.air[0], loads.hdi.contact[0]))
    clearance, air, contact = np.array(seen).T
    assert clearance[-1] < -0.7e-6 and np.all(np.diff(clearance) < 0)
    assert air[0] > 0 and air[1] > air[0]
    assert contact[-1] > contact[-2] > 0.0


def _head_slap_start(tb):
    """A state two 0.1 us steps into the head-slap approach (4.5 m/s, 1.5 um above the disk) and the next input."""
    tilt = np.array([0.0, -32e-3, 3e-3])
    lowest = float(tb.bearing.cells.nodes.spacing(Attitude.from_array(tilt)).min())
    at = lambda k: Attitude(1.5e-6 - 4.5 * 0.1e-6 * k - lowest, tilt[1], tilt[2])
    state = tb.start(at(0), tb.bearing.solve(at(0)).P)
    for k in (1, 2):
        state = tb.advance(state, at(k), 0.1e-6)
    return state, at(3).as_array()


def _head_slap_counting_factorizations(flying, monkeypatch):
    """A fresh TransientBearing on the fixture's bearing, the head-slap state and next input (_head_slap_start), the
    step's motion, and a list that gets one entry per FilmBearing.factorize call."""
    tb0, _ = flying
    tb = TransientBearing(tb0.bearing, tb0.hdi)
    state, a_end = _head_slap_start(tb)
    calls = []
    real = type(tb.bearing).factorize
    monkeypatch.setattr(type(tb.bearing), "factorize", lambda self, J: calls.append(1) or real(self, J))
    return tb, state, a_end, a_end - state.attitude, calls


def test_coupling_passes_from_one_state_share_the_factorization_and_repeat_bit_identically(flying, monkeypatch):
    """A coupling master restores the start-of-step state for every pass. Reference: the step is a function of
    (state, input) alone, so (1) a pass repeated after passes with other inputs, and the same pass in a fresh
    TransientBearing (empty factorization cache), give bit-identical pressures; (2) with the anchored refresh point
    the Jacobians of a step that moves the slider by most of its clearance (three sub-steps, each refreshed) are
    factorized in the first pass only, for the passes of a converging iteration (inputs within 2 % of the step's
    motion, inside the refresh threshold of 0.2 times the clearance); a pass 10 % off takes Newton-Krylov steps
    preconditioned by them (without Krylov it refactorizes), one 20 % off (beyond 3 refresh distances in its last
    sub-step) refactorizes there."""
    tb0, _ = flying
    tb, state, a_end, motion, factorize_calls = _head_slap_counting_factorizations(flying, monkeypatch)
    first = tb.advance(state, Attitude.from_array(a_end), 0.1e-6)
    assert first.counters["refresh_anchored"] > state.counters.get("refresh_anchored", 0)
    calls_first = len(factorize_calls)
    assert first.counters["last_substeps"] == 3 and calls_first >= 3
    others = [tb.advance(state, Attitude.from_array(a_end + f * motion), 0.1e-6) for f in (0.02, -0.005, 0.001)]
    assert len(factorize_calls) == calls_first            # the other passes reuse the first pass's factorizations
    off = tb.advance(state, Attitude.from_array(a_end + 0.1 * motion), 0.1e-6)
    assert len(factorize_calls) == calls_first
    assert off.counters["newton_krylov_steps"] > first.counters.get("newton_krylov_steps", 0)
    tb.advance(state, Attitude.from_array(a_end + 0.2 * motion), 0.1e-6)
    assert len(factorize_calls) > calls_first
    no_krylov = TransientBearing(tb0.bearing, tb0.hdi, TransientSettings(krylov_iterations=0))
    no_krylov.advance(state, Attitude.from_array(a_end), 0.1e-6)
    calls_first = len(factorize_calls)
    no_krylov.advance(state, Attitude.from_array(a_end + 0.1 * motion), 0.1e-6)
    assert len(factorize_calls) > calls_first
    calls_first = len(factorize_calls)
    again = tb.advance(state, Attitude.from_array(a_end), 0.1e-6)
    fresh = TransientBearing(tb0.bearing, tb0.hdi).advance(state, Attitude.from_array(a_end), 0.1e-6)
    assert len(factorize_calls) > calls_first            # the fresh instance rebuilt them
    for repeat in (again, fresh):
        assert np.array_equal(repeat.P, first.P) and np.array_equal(repeat.PH, first.PH)
        assert repeat.counters == first.counters
    assert not np.array_equal(others[0].P, first.P)


def test_a_pass_next_to_an_earlier_one_reuses_its_far_from_anchor_factorization(flying, monkeypatch):
    """A sub-step too far from its anchored point (a pass 20 % off the step's motion, beyond three refresh
    distances in its last sub-step) is factorized at the iterate. The coupling's next pass of the same step moves
    the slider by a tiny fraction of that (its input 0.02 % of the motion further): it reuses that factorization
    instead of building its own, so the two passes cost one factorization there. Reference: the same pass in a
    fresh TransientBearing, which factorizes at its own iterate: the pressures agree to the chord tolerance (the
    chord iteration converges to the same solution from either Jacobian); a repeat from the same state with the
    same input (a rollback) is bit-identical to the pass that reused it."""
    tb0, _ = flying
    tb, state, a_end, motion, calls = _head_slap_counting_factorizations(flying, monkeypatch)
    tb.advance(state, Attitude.from_array(a_end), 0.1e-6)
    far = tb.advance(state, Attitude.from_array(a_end + 0.2 * motion), 0.1e-6)
    assert far.counters.get("refresh_shared", 0) == 0
    before = len(calls)
    near_input = Attitude.from_array(a_end + 0.2002 * motion)
    near = tb.advance(state, near_input, 0.1e-6)
    assert len(calls) == before and near.counters["refresh_shared"] >= 1
    fresh = TransientBearing(tb0.bearing, tb0.hdi).advance(state, near_input, 0.1e-6)
    assert fresh.counters.get("refresh_shared", 0) == 0
    scale = max(1.0, float(fresh.P.max()))
    assert np.max(np.abs(near.P - fresh.P)) < 10 * TransientSettings().tolerance * scale
    again = tb.advance(state, near_input, 0.1e-6)
    assert np.array_equal(again.P, near.P) and again.counters == near.counters


def _converging_passes(tb, eq, offsets):
    """The passes of one communication step as a converging coupling master makes them: a state 40 us into the
    shock-like excursion (_shock_like's path), then one pass per offset, each restoring that state and ending
    off the step's final attitude by ``offset`` times the step's motion. Returns (state, inputs, passes)."""
    def at(k):
        t = k * 1e-6
        bump = math.sin(math.pi * t / 200e-6) ** 2
        s = math.sin(2 * math.pi * t / 200e-6) * bump
        return eq.attitude.as_array() + np.array([-5e-9 * s, 10e-6 * bump * bump, 2e-6 * s])
    state = tb.start(eq.attitude, eq.P)
    for k in range(1, 41):
        state = tb.advance(state, Attitude.from_array(at(k)), 1e-6)
    motion = at(41) - state.attitude
    inputs = [Attitude.from_array(at(41) + f * motion) for f in offsets]
    return state, inputs, [tb.advance(state, a, 1e-6) for a in inputs]


def test_later_coupling_passes_start_from_the_nearest_earlier_pass_and_repeats_stay_bit_identical(flying):
    """Warm start (module docstring). Reference: the same passes with solver.warm_start off, where a pass is a
    function of (state, input) alone. Five passes of one step converging on its input (offsets 10 %, 2 %, 0.4 %,
    0.08 %, 0 of the step's motion): the last two end nearer to an earlier pass than to the extrapolated attitude,
    start from that pass moved by S and take fewer chord iterations (measured: 2 2 2 1 1 against 2 2 2 2 2); they
    agree with the cold passes to the chord tolerance (measured: 2e-5 of it), the others are the cold ones
    exactly; a repeat of the third pass after the others returns it bit for bit (P, P H, counters), an input
    1e-15 away from it is not taken for a repeat."""
    tb0, eq = flying
    offsets = (0.1, 0.02, 0.004, 0.0008, 0.0)
    runs = {}
    for warm in (True, False):
        tb = TransientBearing(tb0.bearing, tb0.hdi, TransientSettings(warm_start=warm))
        runs[warm] = (tb, *_converging_passes(tb, eq, offsets))
    (tb, state, inputs, warm), (tb_cold, _, _, cold) = runs[True], runs[False]
    chord = {name: [p.counters["chord_iterations"] - state.counters["chord_iterations"] for p in passes]
             for name, passes in (("warm", warm), ("cold", cold))}
    assert sum(chord["warm"][1:]) < sum(chord["cold"][1:]) and chord["warm"][0] == chord["cold"][0]
    assert [p.counters.get("warm_starts", 0) for p in warm] == [0, 0, 0, 1, 1]
    tol = TransientSettings().tolerance * max(1.0, float(cold[-1].P.max()))
    for w, c in zip(warm, cold):
        assert np.array_equal(w.P, c.P) if w.counters.get("warm_starts", 0) == 0 else np.max(np.abs(w.P - c.P)) < tol
    again = tb.advance(state, inputs[2], 1e-6)
    assert np.array_equal(again.P, warm[2].P) and np.array_equal(again.PH, warm[2].PH)
    assert again.counters == warm[2].counters
    near = tb.advance(state, Attitude.from_array(inputs[2].as_array() * (1 + 1e-15)), 1e-6)
    assert not np.array_equal(near.P, warm[2].P)    # not a repeat: a warm-started pass of its own
    assert np.array_equal(tb_cold.advance(state, inputs[2], 1e-6).P, cold[2].P)


def test_a_sub_step_reads_only_what_an_exact_repeat_compares(flying):
    """EarlierPass.repeated_by returns a kept result when the start state's _SUBSTEP_INPUTS, its time, dt_last,
    dt_before and Jacobian point, the end attitude and the length are the same. Every other field of the state
    must then leave a sub-step unchanged, or a rollback's repeat would return a wrong result: changing them
    (motion, step_last, min_clearance, counters) gives the same sub-step bit for bit (warm start off, so no
    kept pass is returned), and a new field of TransientState fails this test until it is sorted into one
    list or the other."""
    tb0, eq = flying
    compared = set(_SUBSTEP_INPUTS) | {"time", "dt_last", "dt_before", "jacobian"}
    unread = {"motion", "step_last", "min_clearance", "counters"}
    assert compared | unread == {f.name for f in fields(TransientState)} and not compared & unread
    tb = TransientBearing(tb0.bearing, tb0.hdi, TransientSettings(warm_start=False))
    state, inputs, _ = _converging_passes(tb, eq, (0.0,))
    other = replace(state, motion=3.0 * state.motion + 1.0, step_last=0.5 * state.step_last,
                    min_clearance=-1e-9, counters={**state.counters, "steps": 0, "substeps": 7})
    a_end = inputs[0].as_array()
    one, two = (tb._substep(s, a_end, 1e-6) for s in (state, other))
    for name in _SUBSTEP_INPUTS + ("dt_last", "dt_before", "min_clearance"):
        assert np.array_equal(getattr(one, name), getattr(two, name)), name
    # the same Jacobian point (a point built at an iterate is keyed uniquely, so compare where it lies)
    assert all(np.array_equal(getattr(one.jacobian, f), getattr(two.jacobian, f)) for f in ("P", "attitude", "alpha"))


def test_iterate_refresh_point_and_step_ratio_settings(flying):
    """The session-2 solver stays available (refresh_point = "iterate", max_step_ratio = inf, no Krylov) and agrees
    with the default to the chord tolerance; a sub-step 10x the last one is taken with backward Euler by default
    (variable-step BDF2 is zero-stable only below the ratio 1 + sqrt 2, Grigorieff 1983); bad settings name
    themselves."""
    tb0, eq = flying
    runs = {}
    for name, settings in (("default", TransientSettings()),
                           ("session2", TransientSettings(refresh_point="iterate", refresh_clearance=0.0,
                                                          max_step_ratio=math.inf, krylov_iterations=0))):
        tb = TransientBearing(tb0.bearing, tb0.hdi, settings)
        state, a_end = _head_slap_start(tb)
        runs[name] = tb.advance(state, Attitude.from_array(a_end), 0.1e-6)
        motion = a_end - state.attitude   # 10 % off: Newton-Krylov steps by default (test above)
        runs[name + " far"] = tb.advance(state, Attitude.from_array(a_end + 0.1 * motion), 0.1e-6)
        short = tb.advance(tb.start(eq.attitude, eq.P), eq.attitude, 0.1e-6)
        long = tb.advance(short, eq.attitude, 1e-6)
        assert long.counters["last_substeps"] == 1
        assert long.counters.get("ratio_euler_steps", 0) == (1 if name == "default" else 0)
    assert runs["default far"].counters["newton_krylov_steps"] > 0
    for which in ("", " far"):
        scale = max(1.0, float(runs["default" + which].P.max()))
        difference = np.max(np.abs(runs["default" + which].P - runs["session2" + which].P))
        assert difference < 10 * TransientSettings().tolerance * scale
    for kwargs, named in (({"refresh_point": "fast"}, "solver.refresh_point"),
                          ({"refresh_clearance": -1e-9}, "solver.refresh_clearance"),
                          ({"refresh_clearance": math.nan}, "solver.refresh_clearance"),
                          ({"max_step_ratio": 0.5}, "solver.max_step_ratio"),
                          ({"max_step_ratio": math.nan}, "solver.max_step_ratio"),
                          ({"krylov_iterations": -1}, "solver.krylov_iterations"),
                          ({"krylov_tolerance": 1.0}, "solver.krylov_tolerance")):
        with pytest.raises(ValueError, match=named.replace(".", r"\.")):
            TransientSettings(**kwargs)


def test_preconditioned_gmres_solves_a_sparse_system_with_a_nearby_factorization():
    """Reference: scipy's direct sparse solve. A nonsymmetric sparse system (a 2-D convection-diffusion stencil)
    preconditioned by the LU of the same operator with 20 % weaker convection: GMRES reaches the requested relative
    residual 1e-10 (the true residual) and agrees with spsolve; with too few iterations allowed it reports failure."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    from fmus.airbearing.reynolds.dynamic import preconditioned_gmres

    n = 30
    eye = sp.identity(n)
    lap = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(n, n))
    conv = sp.diags([-1.0, 1.0], [-1, 0], shape=(n, n))
    operator = lambda c: (sp.kron(eye, lap) + sp.kron(lap, eye) + c * sp.kron(eye, conv) + 0.1 * sp.identity(n * n))
    A = operator(2.0).tocsc()
    lu = spla.splu(operator(1.6).tocsc())
    rng = np.random.default_rng(4)
    b = rng.standard_normal(n * n)
    x, its = preconditioned_gmres(A.dot, lu.solve, b, 1e-10, 40)
    assert x is not None and its < 40
    assert np.linalg.norm(A @ x - b) <= (1e-10 + 1e-14) * np.linalg.norm(b)   # the true residual, up to rounding
    assert np.allclose(x, spla.spsolve(A, b), rtol=0, atol=1e-8 * np.max(np.abs(x)))
    assert preconditioned_gmres(A.dot, lu.solve, b, 1e-10, 2)[0] is None

"""Building blocks checked against analytic results."""
from __future__ import annotations

import numpy as np
import pytest

from fmus.structure.newmark import NewmarkIntegrator, NewmarkState
from orchestrator.acceleration import IQNILS, Aitken, Relaxation


def test_newmark_is_second_order_on_a_damped_oscillator():
    """x'' + 2 zeta w x' + w^2 x = 0, x(0) = 1: against the closed-form solution."""
    w, zeta, t_end = 2 * np.pi * 50.0, 0.05, 0.05
    wd = w * np.sqrt(1 - zeta**2)
    exact = np.exp(-zeta * w * t_end) * (np.cos(wd * t_end) + zeta * w / wd * np.sin(wd * t_end))
    errors = []
    for n in (200, 400, 800):
        integ = NewmarkIntegrator(np.eye(1), np.eye(1) * 2 * zeta * w, np.eye(1) * w**2)
        x0 = np.ones(1)
        s = NewmarkState(x0, np.zeros(1), integ.initial_acceleration(x0, np.zeros(1), np.zeros(1)))
        for _ in range(n):
            s = integ.step(s, np.zeros(1), t_end / n)
        errors.append(abs(s.x[0] - exact))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.allclose(orders, 2.0, atol=0.1)


def test_newmark_conserves_energy_of_an_undamped_stiff_mode():
    """Average acceleration is unconditionally stable and energy-conserving: w dt = 10."""
    w = 1e6
    integ = NewmarkIntegrator(np.eye(1), np.zeros((1, 1)), np.eye(1) * w**2)
    s = NewmarkState(np.ones(1), np.zeros(1), -w**2 * np.ones(1))
    for _ in range(1000):
        s = integ.step(s, np.zeros(1), 1e-5)
    energy = 0.5 * s.v[0] ** 2 + 0.5 * w**2 * s.x[0] ** 2
    assert energy == pytest.approx(0.5 * w**2, rel=1e-9)


@pytest.mark.parametrize("rho_inf", [0.9, 0.8, 0.6])
def test_generalized_alpha_is_second_order_with_a_forced_damped_oscillator(rho_inf):
    """x'' + 2 zeta w x' + w^2 x = F sin(W t) from rest: against the closed-form solution (homogeneous part
    plus the steady-state response), with the load entering at both step ends (alpha_f weighting)."""
    w, zeta, W, F, t_end = 2 * np.pi * 50.0, 0.05, 2 * np.pi * 30.0, 1.0, 0.05
    wd = w * np.sqrt(1 - zeta**2)
    G = F / complex(w**2 - W**2, 2 * zeta * w * W)        # x_p = Im(G e^{i W t})
    xp0, vp0 = G.imag, (G * 1j * W).imag
    A, B = -xp0, (-vp0 - zeta * w * xp0) / wd                # homogeneous part cancels x_p, x_p' at t = 0
    exact = np.exp(-zeta * w * t_end) * (A * np.cos(wd * t_end) + B * np.sin(wd * t_end)) \
        + (G * np.exp(1j * W * t_end)).imag
    errors = []
    for n in (200, 400, 800):
        h = t_end / n
        integ = NewmarkIntegrator(np.eye(1), np.eye(1) * 2 * zeta * w, np.eye(1) * w**2, rho_inf=rho_inf)
        s = NewmarkState(np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1))
        for k in range(1, n + 1):
            s = integ.step(s, np.array([F * np.sin(W * k * h)]), h)
        errors.append(abs(s.x[0] - exact))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.allclose(orders, 2.0, atol=0.15)


@pytest.mark.parametrize("rho_inf", [0.9, 0.8, 0.5, 0.0])
def test_generalized_alpha_damps_an_unresolved_mode_at_its_spectral_radius(rho_inf):
    """Chung and Hulbert (1993): the spectral radius of the amplification matrix (x, h v, h^2 a)_n -> _(n+1)
    tends to rho_inf as w h -> inf (here 1e4) and to 1 for a resolved mode (w h = 0.01, within 1e-6)."""
    def spectral_radius(wh):
        h = 1e-6
        w = wh / h
        integ = NewmarkIntegrator(np.eye(1), np.zeros((1, 1)), np.eye(1) * w**2, rho_inf=rho_inf)
        A = np.empty((3, 3))
        for j, e in enumerate(np.eye(3)):
            s = integ.step(NewmarkState(e[:1], e[1:2] / h, e[2:] / h**2, np.zeros(1)), np.zeros(1), h)
            A[:, j] = [s.x[0], h * s.v[0], h * h * s.a[0]]
        return float(np.max(np.abs(np.linalg.eigvals(A))))
    assert spectral_radius(1e4) == pytest.approx(rho_inf, abs=5e-3)
    assert spectral_radius(0.01) == pytest.approx(1.0, abs=1e-6)


def _rebound_ratio(rho_inf: float, steps: list[float], phase: float, impact_steps: bool, speed: float = 5.0) -> float:
    """A 0.1 mg mass hits a Hertz-like unilateral spring f = k (-x)^1.5 (k = 1e15 N/m^1.5: a few ns of
    contact at 5 m/s) with the contact force taken implicitly at the end of each step, as the coupled
    step takes the bearing's contact load; ``phase`` places the surface within the first step.
    ``impact_steps``: the master's rule (orchestrator/coupling.py), a step that starts or ends in
    contact is an impact step. Returns the rebound speed over the impact speed."""
    from scipy.optimize import brentq

    m, k = 1e-7, 1e15
    integ = NewmarkIntegrator(np.eye(1) * m, np.zeros((1, 1)), np.zeros((1, 1)), rho_inf=rho_inf)
    s = NewmarkState(np.array([phase * steps[0] * speed]), np.array([-speed]), np.zeros(1), np.zeros(1))
    in_contact = False

    def contact_force(h, impact):
        x_free = integ.step(s, np.zeros(1), h, impact).x[0]
        compliance = integ.step(s, np.ones(1), h, impact).x[0] - x_free   # x1 is affine in the end-of-step load
        def gap(f):
            x1 = x_free + compliance * f
            return f - (k * (-x1) ** 1.5 if x1 < 0.0 else 0.0)
        return 0.0 if gap(0.0) >= 0.0 else brentq(gap, 0.0, 1e6, xtol=1e-16, rtol=1e-15)

    for h in steps:
        impact = impact_steps and in_contact
        f = contact_force(h, impact)
        if impact_steps and f > 0.0 and not impact:   # ends in contact: redone as an impact step
            impact = True
            f = contact_force(h, impact)
        s = integ.step(s, np.array([f]), h, impact)
        in_contact = f > 0.0
    return s.v[0] / speed


#: 1 us steps; and the master's pattern at an impact: halved to 1/64, then growing back
FIXED = [1e-6] * 60
GROWING = [1e-6] + [1e-6 / 64] * 8 + [1e-6 / 32] * 4 + [1e-6 / 16] * 4 + [1e-6 / 8] * 4 + [1e-6 / 4] * 4 \
    + [1e-6 / 2] * 4 + [1e-6] * 40


@pytest.mark.parametrize("steps", [FIXED, GROWING], ids=["fixed", "growing"])
def test_impact_steps_do_not_add_energy_in_unresolved_impacts(steps):
    """Against energy conservation: an elastic contact returns the mass at most as fast as it came
    (e = 1, reached when the step resolves the few-ns contact: checked below with 10 ps steps).
    With steps 10 to 200 times longer than the contact and the impact's phase anywhere within a
    step, the generalized-alpha steps (rho_inf = 0.8) carry the end-of-step contact force into the
    next step and throw the mass back up to 2.8 times faster; impact steps keep the rebound ratio
    at or below 1."""
    phases = np.linspace(0.005, 0.995, 21)
    assert max(_rebound_ratio(0.8, steps, ph, impact_steps=True) for ph in phases) <= 1.0
    assert max(_rebound_ratio(0.8, steps, ph, impact_steps=False) for ph in phases) > 2.0


def test_a_resolved_impact_is_elastic():
    """The contact law itself is elastic: with 10 ps steps (the contact lasts a few ns) the mass
    leaves at the speed it came, with or without impact steps."""
    resolved = [1e-11] * 4000
    assert _rebound_ratio(0.8, resolved, 0.5, impact_steps=False) == pytest.approx(1.0, abs=0.02)
    assert _rebound_ratio(0.8, resolved, 0.5, impact_steps=True) == pytest.approx(1.0, abs=0.02)


def test_an_impact_step_satisfies_the_equation_of_motion_and_forgets_the_previous_load():
    """The gamma = 1, beta = 1/2 step: M a1 + C v1 + K x1 = f1 at its end, v1 = v0 + h a1,
    x1 = x0 + h v0 + h^2/2 a1, and the same result whatever a0 and f0 the state carries."""
    rng = np.random.default_rng(5)
    A = rng.normal(size=(4, 4))
    M, K = np.eye(4) + 0.1 * A @ A.T, 10 * np.eye(4) + A @ A.T
    C = 0.01 * K
    integ = NewmarkIntegrator(M, C, K, rho_inf=0.8)
    x0, v0, f1, h = rng.normal(size=4), rng.normal(size=4), rng.normal(size=4), 1e-3
    s1 = integ.step(NewmarkState(x0, v0, rng.normal(size=4), rng.normal(size=4)), f1, h, impact=True)
    s2 = integ.step(NewmarkState(x0, v0, 1e6 * rng.normal(size=4), 1e6 * rng.normal(size=4)), f1, h, impact=True)
    assert np.allclose(M @ s1.a + C @ s1.v + K @ s1.x, f1, atol=1e-9 * np.abs(M @ s1.a).max())  # rounding of 2/h^2
    assert np.allclose(s1.v, v0 + h * s1.a) and np.allclose(s1.x, x0 + h * v0 + 0.5 * h * h * s1.a)
    assert np.allclose(s1.x, s2.x, rtol=1e-12) and np.allclose(s1.v, s2.v, rtol=1e-12)


def test_generalized_alpha_at_rho_one_is_the_average_acceleration_step():
    """rho_inf = 1 gives alpha_m = alpha_f = 1/2: the step equals average acceleration (to roundoff)."""
    rng = np.random.default_rng(3)
    A = rng.normal(size=(4, 4))
    M, K = np.eye(4) + 0.1 * A @ A.T, 10 * np.eye(4) + A @ A.T
    C = 0.01 * K
    x0, v0 = rng.normal(size=4), rng.normal(size=4)
    f0, f1 = rng.normal(size=4), rng.normal(size=4)
    avg = NewmarkIntegrator(M, C, K)
    a0 = avg.initial_acceleration(x0, v0, f0)
    s_avg = avg.step(NewmarkState(x0, v0, a0), f1, 1e-3)
    s_ga = NewmarkIntegrator(M, C, K, rho_inf=1.0 - 1e-12).step(NewmarkState(x0, v0, a0, f0), f1, 1e-3)
    assert np.allclose(s_ga.x, s_avg.x, rtol=1e-9, atol=1e-12)


def test_generalized_alpha_rejects_a_spectral_radius_outside_zero_to_one():
    with pytest.raises(ValueError, match="rho_inf"):
        NewmarkIntegrator(np.eye(1), np.zeros((1, 1)), np.eye(1), rho_inf=1.5)


@pytest.mark.parametrize("strategy, max_iterations", [(Aitken(0.5), 60), (IQNILS(0.5), 5)])
def test_accelerations_solve_a_divergent_linear_fixed_point(strategy, max_iterations):
    """x = H(x) = A x + b with spectral radius 1.8 (plain iteration diverges).

    IQN-ILS recovers the exact inverse Jacobian of a linear map of dimension n in n + 1 iterations.
    """
    rng = np.random.default_rng(1)
    Q, _ = np.linalg.qr(rng.normal(size=(4, 4)))
    A = Q @ np.diag([-1.8, 0.5, -0.3, 0.9]) @ Q.T
    b = rng.normal(size=4)
    exact = np.linalg.solve(np.eye(4) - A, b)
    x = np.zeros(4)
    strategy.start_step()
    for k in range(max_iterations):
        hx = A @ x + b
        if np.linalg.norm(hx - x) < 1e-10:
            break
        x = strategy.update(x, hx)
    assert np.allclose(x, exact, atol=1e-8)


def test_plain_relaxation_diverges_on_that_problem():
    A, b = np.diag([-1.8]), np.ones(1)
    x, r = np.zeros(1), Relaxation(1.0)
    for _ in range(20):
        x = r.update(x, A @ x + b)
    assert abs(x[0]) > 100


def _passes(strategy, A, b, x0, tol=1e-10, limit=60):
    x = x0.copy()
    strategy.start_step()
    for k in range(1, limit + 1):
        hx = A @ x + b
        if np.max(np.abs(hx - x)) < tol:
            strategy.end_step()
            return k, x
        x = strategy.update(x, hx)
    return limit, x


def test_iqn_ils_reuses_old_columns_only_for_a_step_that_starts_near_its_solution():
    """The reuse rule, against a fresh IQN-ILS on the same linear map x = A x + b: a step whose
    first residual is above ``reuse_below`` (the predictor missed a contact closing) makes exactly
    the iterates of a fresh start; a step that starts near its solution uses the columns of the
    previous steps and converges in 2 passes. (What the rule saves is measured on the coupled case
    II at 1.40 ms, where stale columns from the other side of a contact kink mislead: docs/coupling.md.)"""
    rng = np.random.default_rng(7)
    Q, _ = np.linalg.qr(rng.normal(size=(4, 4)))
    A = Q @ np.diag([-1.8, 0.5, -0.3, 0.9]) @ Q.T
    iqn = IQNILS(0.5, reuse_steps=4, reuse_below=1e-2)
    x = np.zeros(4)
    for step in range(3):
        _, x = _passes(iqn, A, 1e-3 * (step + 1) * np.ones(4), x)
    near, _ = _passes(iqn, A, 1e-3 * 4 * np.ones(4), x + 1e-4)
    assert near <= 2
    far_b = 1e-3 * 4 * np.ones(4) + 0.5
    far, x_far = _passes(iqn, A, far_b, x)
    fresh, x_fresh = _passes(IQNILS(0.5, reuse_steps=4), A, far_b, x)
    assert far == fresh and np.array_equal(x_far, x_fresh)

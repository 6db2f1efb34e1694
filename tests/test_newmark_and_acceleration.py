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

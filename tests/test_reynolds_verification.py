"""Verification of the generalized Reynolds equation solver (fmus/airbearing/reynolds).

Each test names the independent reference it compares to: analytic solutions, limit cases, a
linearized-Boltzmann solution computed here, grid-convergence studies, perturbed re-solves.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from fmus.airbearing.reynolds import (DEFAULT_DESIGN, DEFAULT_GRID, AirBearing, Attitude, OperatingConditions,
                                      StaticSolver, TimeTerm, design_from_dict, get_flow_factor, load_design,
                                      poiseuille_flow_rate, solve_static_attitude, static_targets)

MU, PA = 1.806e-5, 101325.0
GRAM_LOAD = 24.5e-3


def flat_slider(length=1e-3, width=20e-3):
    """A plane slider (one etch level over the whole surface)."""
    return design_from_dict({
        "name": "flat", "base_depth": 1e-6,
        "slider": {"length": length, "width": width, "thickness": 3e-4, "mass": 1e-6,
                   "pitch_inertia": 1e-12, "roll_inertia": 1e-12},
        "regions": [{"name": "surface", "depth": 0.0,
                     "polygon": [[0, 0], [length, 0], [length, width], [0, width]]}]})


def translating(speed, **kw):
    """A runner translating at ``speed`` along the slider axis (uniform velocity, zero skew)."""
    return OperatingConditions(rpm=60.0, radius=speed / (2 * math.pi), skew=0.0, uniform_velocity=True, **kw)


@pytest.mark.parametrize("K", [1.0, 2.0])
def test_incompressible_limit_matches_infinitely_wide_inclined_slider(K):
    """Small bearing number, continuum: the centre line of a slider 20 L wide against the analytic
    incompressible solution of the infinitely wide plane inclined slider, h = h_o (1 + K (1 - x/L)),

        p(x) = 6 mu U L / h_o^2 * K X (1 - X) / ((2 + K) (1 + K (1 - X))^2),
        W'   = 6 mu U L^2 / (K^2 h_o^2) * (ln(1 + K) - 2 K / (2 + K))   (load per unit width),

    load per unit width and centre of pressure within 1 %.
    """
    L = 1e-3
    ho, U = 1e-6, 0.01  # bearing number 6 mu U L / (p_a h_o^2) = 0.011: gauge pressure ~1e-3 p_a
    design, cond = flat_slider(L), translating(U)
    bearing = AirBearing(design, cond, grid=(121, 61), slip="continuum")
    sol = bearing.solve(Attitude(ho, K * ho / L, 0.0))
    j = bearing.shape[1] // 2
    x = bearing.grid.x
    p = sol.pressure[:, j] - PA
    W_num = np.trapezoid(p, x)
    W_ref = 6 * MU * U * L**2 / (K**2 * ho**2) * (math.log(1 + K) - 2 * K / (2 + K))
    X = np.linspace(0, 1, 20001)
    p_ref = 6 * MU * U * L / ho**2 * K * X * (1 - X) / ((2 + K) * (1 + K * (1 - X)) ** 2)
    xcp_ref = np.trapezoid(p_ref * X, X) / np.trapezoid(p_ref, X)
    xcp_num = np.trapezoid(p * x, x) / W_num / L
    assert W_num == pytest.approx(W_ref, rel=0.01)
    assert xcp_num == pytest.approx(xcp_ref, rel=0.01)


def plane_slider_1d_reference(bearing_number, K, knudsen_outlet):
    """Infinitely wide plane slider, compressible, first-order slip (Kn_o = 0: continuum), solved
    independently as an ODE: the mass flux Lambda P H - Q P H^3 P' = c is constant, so

        P' = (Lambda P H - c) / (Q P H^3),   Q = 1 + 6 Kn_o / (P H),   H = 1 + K (1 - X),

    integrated backward from P(1) = 1 (the stable direction through the trailing-edge layer) with
    c found by Brent's method so that P(0) = 1. Returns the load per width int (P - 1) dX and the
    centre of pressure X_cp."""
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq

    def H(X):
        return 1 + K * (1 - X)

    def run(c, dense=False):
        def rhs(X, P):
            return [(bearing_number * P[0] * H(X) - c) / ((1 + 6 * knudsen_outlet / (P[0] * H(X))) * P[0] * H(X) ** 3)]

        def low(X, P):
            return P[0] - 1e-3

        def high(X, P):
            return P[0] - 1e3

        low.terminal = high.terminal = True
        sol = solve_ivp(rhs, (1, 0), [1.0], method="LSODA", rtol=1e-12, atol=1e-14, events=(low, high),
                        dense_output=dense)
        if sol.status == 1:
            return (-1e3 if sol.t_events[0].size else 1e3), sol
        return sol.y[0, -1] - 1, sol

    c = brentq(lambda c: run(c)[0], 0.0, bearing_number * (1 + K), xtol=1e-15, rtol=1e-15, maxiter=200)
    X = np.linspace(0, 1, 200001)
    P = run(c, dense=True)[1].sol(X)[0]
    W = np.trapezoid(P - 1, X)
    return W, np.trapezoid((P - 1) * X, X) / W


@pytest.mark.parametrize("slip", ["continuum", "first-order"])
@pytest.mark.parametrize("bearing_number", [10.0, 100.0])
def test_compressible_plane_slider_matches_1d_reference(bearing_number, slip):
    """Nonlinear compressible regime with and without slip: the centre line of a plane slider
    20 L wide against the 1-D ODE solution above (h_o = 200 nm, K = 1, Kn_o = 63.5/200 for the
    slip case): load per width and centre of pressure within 0.1 %."""
    L, ho, K = 1e-3, 200e-9, 1.0
    mfp = 63.5e-9 if slip == "first-order" else 1e-15
    U = bearing_number * PA * ho**2 / (6 * MU * L)
    bearing = AirBearing(flat_slider(L), translating(U, mean_free_path=mfp), grid=(201, 61), slip=slip)
    sol = bearing.solve(Attitude(ho, K * ho / L, 0.0))
    X = bearing.grid.x / L
    P = sol.P[:, bearing.shape[1] // 2]
    W = np.trapezoid(P - 1, X)
    W_ref, xcp_ref = plane_slider_1d_reference(bearing_number, K, mfp / ho if slip == "first-order" else 0.0)
    assert W == pytest.approx(W_ref, rel=1e-3)
    assert np.trapezoid((P - 1) * X, X) / W == pytest.approx(xcp_ref, rel=1e-3)


@pytest.mark.parametrize("scheme", ["exponential", "power-law"])
@pytest.mark.parametrize("bearing_number", [1e5, 1e6])
def test_high_bearing_number_PH_tends_to_inlet_value(bearing_number, scheme):
    """Compressible limit Lambda -> infinity (based on h_o): along a streamline P H keeps its inlet
    value P = 1, H = H_inlet (the asymptotic solution of the Reynolds equation), except in the
    trailing-edge boundary layer. Checked on the centre line of a wide plane slider, 5-95 % of the
    length, with P positive and monotone (no oscillation of the convection scheme)."""
    L, ho, K = 1e-3, 100e-9, 1.0
    U = bearing_number * PA * ho**2 / (6 * MU * L)
    bearing = AirBearing(flat_slider(L, 10e-3), translating(U), grid=(201, 41), slip="continuum", scheme=scheme)
    sol = bearing.solve(Attitude(ho, K * ho / L, 0.0))
    X = bearing.grid.x / L
    P = sol.P[:, bearing.shape[1] // 2]
    PH = P * (1 + K * (1 - X)) / (1 + K)
    core = (X > 0.05) & (X < 0.95)
    assert np.max(np.abs(PH[core] - 1.0)) < 5e-3
    assert np.all(np.diff(P[X < 0.95]) >= -1e-12)
    assert sol.P.min() > 0.999


def test_newton_jacobian_matches_finite_differences_of_residual():
    """The analytic Jacobian of the discrete residual against central differences of the residual
    itself (default design, Fukui-Kaneko flow factor, both convection schemes)."""
    design = load_design()
    for scheme in ("exponential", "power-law"):
        b = AirBearing(design, OperatingConditions(), grid=(41, 35), scheme=scheme)
        att = Attitude(11e-9, 105e-6, -3e-6)
        sol = b.solve(att)
        Hf, Hc, _ = b.spacing_fields(att)
        rng = np.random.default_rng(1)
        P = sol.P.ravel() * (1 + 0.05 * rng.standard_normal(sol.P.size))
        P[~b.unknown.ravel()] = 1.0
        R, J = b.residual_jacobian(P, Hf, Hc, TimeTerm(b.sigma, 3.0, np.ones(b.shape)))
        v = np.zeros(P.size)
        v[b.unknown.ravel()] = rng.standard_normal(b.n_unknowns)
        eps = 1e-7
        Rp, _ = b.residual_jacobian(P + eps * v, Hf, Hc, TimeTerm(b.sigma, 3.0, np.ones(b.shape)), jacobian=False)
        Rm, _ = b.residual_jacobian(P - eps * v, Hf, Hc, TimeTerm(b.sigma, 3.0, np.ones(b.shape)), jacobian=False)
        fd = (Rp - Rm) / (2 * eps)
        assert np.linalg.norm(J @ v[b.unknown.ravel()] - fd) < 1e-6 * np.linalg.norm(fd)


def test_factorize_in_the_grid_order_solves_as_superlu_with_its_own_ordering():
    """AirBearing.factorize (the minimum-degree order computed once per grid) against SuperLU ordering
    the same Jacobian itself at the call: the solutions agree to round-off and the fill is the same;
    a matrix of another pattern is refused."""
    b = AirBearing(load_design(), OperatingConditions(), grid=(41, 35))
    att = Attitude(11e-9, 105e-6, -3e-6)
    sol = b.solve(att)
    Hf, Hc, _ = b.spacing_fields(att)
    rng = np.random.default_rng(3)
    for alpha in (0.0, 3.0, 3e3):   # steady, and time-discrete Jacobians of long and short sub-steps
        P = sol.P.ravel() * (1 + 0.02 * rng.standard_normal(sol.P.size))
        _, J = b.residual_jacobian(P, Hf, Hc, TimeTerm(b.sigma, alpha, np.zeros(b.shape)))
        rhs = rng.standard_normal(b.n_unknowns)
        own = spla.splu(J, permc_spec="MMD_AT_PLUS_A", options={"SymmetricMode": True})
        lu = b.factorize(J)
        x = lu.solve(rhs)
        assert np.linalg.norm(x - own.solve(rhs)) < 1e-12 * np.linalg.norm(x)
        assert np.linalg.norm(J @ x - rhs) < 1e-10 * np.linalg.norm(rhs)
        assert lu.nnz == own.L.nnz + own.U.nnz
    with pytest.raises(ValueError, match="pattern"):
        b.factorize(sp.eye(b.n_unknowns, format="csc"))


def _direct_residual_jacobian(b, P, H, H_cell, term):
    """The finite-volume residual and Jacobian written out half-face by half-face from the module docstring of
    reynolds.py (Q from the flow factor's model, Gamma = Q P_f H^3, scatters by np.bincount): the reference
    for the optimized AirBearing.residual_jacobian (face factors kept per spacing, q(D) G, slice divergence)."""
    f = b.faces
    pa, pb = P[f.a], P[f.b]
    pf = 0.5 * (pa + pb)
    Q, dQ = b.flow_factor(b.D0 * pf * H)
    Dc = Q * pf * H**3 * f.w_over_d
    F = f.lam_w * H
    x = np.abs(F) / Dc
    A, dA = b._A(x)
    T = Dc * A + np.maximum(-F, 0.0)
    J = F * pa + T * (pa - pb)
    n_all = P.size
    R = (np.bincount(f.a, weights=J, minlength=n_all) - np.bincount(f.b, weights=J, minlength=n_all)
         + term.sigma * b.area_nd.ravel() * (term.alpha * H_cell.ravel() * P - term.history.ravel()))
    cross = (pa - pb) * (A - x * dA) * 0.5 * H**3 * (Q + pf * dQ * b.D0 * H) * f.w_over_d
    rows, cols = b.number[f.a], b.number[f.b]
    ok_a, ok_b = rows >= 0, cols >= 0
    Jm = np.zeros((b.n_unknowns, b.n_unknowns))
    np.add.at(Jm, (rows[ok_a], rows[ok_a]), (F + T + cross)[ok_a])
    np.add.at(Jm, (rows[ok_a & ok_b], cols[ok_a & ok_b]), (-T + cross)[ok_a & ok_b])
    np.add.at(Jm, (cols[ok_b & ok_a], rows[ok_b & ok_a]), -(F + T + cross)[ok_b & ok_a])
    np.add.at(Jm, (cols[ok_b], cols[ok_b]), -(-T + cross)[ok_b])
    Jm[np.diag_indices(b.n_unknowns)] += term.sigma * term.alpha * (b.area_nd * H_cell.reshape(b.shape))[b.unknown]
    return R[b.unknown.ravel()], Jm


@pytest.mark.parametrize("slip", ["continuum", "first-order", "second-order", "fukui-kaneko"])
def test_optimized_residual_and_jacobian_equal_the_direct_half_face_formula(slip):
    """AirBearing.residual_jacobian (face factors shared per spacing, q(D) G = Q P_f H^3 w/d, the divergence by
    slices of the face layout) against the half-face formula written out directly (_direct_residual_jacobian), to
    rounding: every slip model, both convection schemes, steady and with a time term, a flying attitude and one
    with half-faces near the film floor (FilmBearing, continuous Fukui-Kaneko, whose D spans every piece)."""
    from fmus.airbearing.reynolds.dynamic import FilmBearing

    design = load_design()
    rng = np.random.default_rng(3)
    cases = [(AirBearing(design, OperatingConditions(), grid=(31, 25), slip=slip, scheme=scheme), att)
             for scheme in ("exponential", "power-law")
             for att in (Attitude(11e-9, 105e-6, -3e-6), Attitude(3e-9, 150e-6, 8e-6))]
    cases.append((FilmBearing(design, OperatingConditions(), grid=(31, 25), slip=slip), Attitude(-1e-9, 200e-6, 20e-6)))
    for b, att in cases:
        Hf, Hc, _ = b.spacing_fields(att)
        P = 1.0 + 3.0 * rng.random(b.shape[0] * b.shape[1])
        for term in (TimeTerm(b.sigma, 0.0, np.zeros(b.shape)), TimeTerm(b.sigma, 3.0, rng.random(b.shape))):
            R0, J0 = _direct_residual_jacobian(b, P, Hf, Hc, term)
            R, J = b.residual_jacobian(P, Hf, Hc, term)
            R_film, _ = b.residual_jacobian(P, b.face_film(Hf), Hc, term, jacobian=False)
            scale = np.abs(R0).max()
            assert np.abs(R - R0).max() <= 1e-13 * scale
            assert np.abs(R_film - R0).max() <= 1e-13 * scale       # the residual alone: q(D) G, A(x) alone
            assert np.abs(J.toarray() - J0).max() <= 1e-13 * np.abs(J0).max()
        R_steady, _ = b.residual_jacobian(P, Hf, Hc, None, jacobian=False)
        assert np.abs(R_steady - _direct_residual_jacobian(b, P, Hf, Hc, TimeTerm(b.sigma, 0.0, np.zeros(b.shape)))[0]
                      ).max() <= 1e-13 * np.abs(R_steady).max()


def _flying_height(grid, slip="fukui-kaneko"):
    return solve_static_attitude(load_design(), OperatingConditions(), GRAM_LOAD, grid=grid, slip=slip,
                                 stiffness=False, tol=1e-8).attitude.flying_height


def _observed_order(f1, f2, f3, ratio=2.0):
    return math.log(abs(f1 - f2) / abs(f2 - f3)) / math.log(ratio)


def test_grid_convergence_default_design(capsys):
    """Grid-convergence study of the default design at the paper's operating point: the flying
    height changes by less than 1 % when the default grid is doubled (2x the intervals along x
    and y); the observed order from three grids in ratio 2 is reported and at least first order."""
    nx, ny = DEFAULT_GRID
    grids = [((nx - 1) // 2 + 1, (ny - 1) // 2 + 1), (nx, ny), (2 * nx - 1, 2 * ny - 1)]
    fh = [_flying_height(g) for g in grids]
    order = _observed_order(*fh)
    with capsys.disabled():
        print(f"\n[grid convergence] FH on {grids}: {[f'{h * 1e9:.4f} nm' for h in fh]}; "
              f"change on doubling the default grid {abs(fh[2] - fh[1]) / fh[2] * 100:.2f} %; observed order {order:.2f}")
    assert abs(fh[2] - fh[1]) / fh[2] < 0.01
    assert order > 1.0


@pytest.mark.slow
def test_grid_convergence_default_design_fine(capsys):
    """As above on the default, doubled and quadrupled grids: the differences shrink, and the
    default grid is within 1 % of the finest grid's flying height (observed order reported)."""
    nx, ny = DEFAULT_GRID
    grids = [(nx, ny), (2 * nx - 1, 2 * ny - 1), (4 * nx - 3, 4 * ny - 3)]
    fh = [_flying_height(g) for g in grids]
    with capsys.disabled():
        print(f"\n[grid convergence, fine] FH on {grids}: {[f'{h * 1e9:.4f} nm' for h in fh]}; differences "
              f"{(fh[1] - fh[0]) * 1e9:+.4f}, {(fh[2] - fh[1]) * 1e9:+.4f} nm; observed order {_observed_order(*fh):.2f}")
    assert abs(fh[2] - fh[1]) < abs(fh[1] - fh[0])
    assert abs(fh[0] - fh[2]) / fh[2] < 0.01


def test_convection_schemes_converge_to_one_static_attitude(capsys):
    """The power-law scheme (Patankar's fit of the exponential one, A(x) = max(0, (1 - x/10)^5)) is another
    discretization of the same equation: on three grids in ratio 2 the two schemes' static flying heights and
    pitches approach each other (the difference shrinks on every refinement), and at each of the two coarser
    grids the difference in flying height, pitch and roll is under a fifth of what refining the exponential
    scheme's grid changes (so the choice of scheme is inside the discretization error)."""
    def attitude(grid, scheme):
        st = solve_static_attitude(load_design(), OperatingConditions(), GRAM_LOAD, grid=grid, scheme=scheme,
                                   stiffness=False, tol=1e-8)
        return st.attitude.as_array()

    grids = [(51, 41), (101, 81), (201, 161)]
    exponential = np.array([attitude(g, "exponential") for g in grids])
    power_law = np.array([attitude(g, "power-law") for g in grids])
    scheme_gap = np.abs(power_law - exponential)
    grid_change = np.abs(np.diff(exponential, axis=0))
    with capsys.disabled():
        print(f"\n[convection schemes] flying height gap {[f'{d * 1e9:.4f}' for d in scheme_gap[:, 0]]} nm against "
              f"grid changes {[f'{d * 1e9:.3f}' for d in grid_change[:, 0]]} nm on {grids}")
    assert np.all(np.diff(scheme_gap[:, :2], axis=0) < 0)
    assert np.all(scheme_gap[:2] < 0.2 * grid_change)


def test_slip_ordering():
    """Rarefaction raises the Poiseuille flow (Q > 1), which lowers the load capacity at a given
    spacing (Burgdorfer 1959), so at the same load the slider flies lower with slip. At this
    operating point (Kn ~ 0.4-6) the flow factors order Q_continuum < Q_first < Q_FK < Q_second,
    so the flying heights order continuum > first-order > Fukui-Kaneko > second-order."""
    fh = {s: _flying_height((81, 67), s) for s in ("continuum", "first-order", "fukui-kaneko", "second-order")}
    assert fh["continuum"] > fh["first-order"] > fh["fukui-kaneko"] > fh["second-order"]
    D = np.array([0.2, 0.886, 2.0])  # Kn = sqrt(pi)/(2 D) = 4.4, 1, 0.44
    q = {s: get_flow_factor(s)(D)[0] for s in fh}
    assert np.all(q["continuum"] < q["first-order"]) and np.all(q["first-order"] < q["fukui-kaneko"])
    assert np.all(q["fukui-kaneko"] < q["second-order"])


def test_symmetric_design_at_zero_skew_has_zero_roll():
    """Mirror symmetry about y = W/2: a symmetric design (the default with its trailing pad and
    step centred) under a runner translating along x (zero skew, uniform velocity) has zero roll
    and zero roll moment."""
    raw = json.loads(DEFAULT_DESIGN.read_text())
    for region in raw["regions"]:
        if region["name"] in ("centre trailing pad", "trailing step"):
            ys = [p[1] for p in region["polygon"]]
            shift = raw["slider"]["width"] / 2 - (min(ys) + max(ys)) / 2
            region["polygon"] = [[p[0], p[1] + shift] for p in region["polygon"]]
    design = design_from_dict(raw)
    cond = OperatingConditions(skew=0.0, uniform_velocity=True)
    st = solve_static_attitude(design, cond, GRAM_LOAD, grid=(81, 67), stiffness=False)
    assert abs(st.attitude.roll) < 1e-12
    P = st.pressure.P
    assert np.allclose(P, P[:, ::-1], rtol=1e-9, atol=1e-9)


def bgk_poiseuille_flow_rate(delta, n_cells=200, n_speeds=80, c_max=7.0):
    """Plane Poiseuille flow rate of the linearized BGK equation with diffuse walls, solved here.

    Channel -1/2 <= x <= 1/2, rarefaction delta (= D): c dphi/dx + delta phi = delta u - 1/2,
    u = pi^-1/2 int phi exp(-c^2) dc, phi = 0 entering from the walls; G = -2 int u dx (G -> delta/6
    in the continuum). Integrating along characteristics with a piecewise-constant source on
    n_cells cells gives u = K (delta u - 1/2) with the exact cell kernel, K summed over a
    Gauss-Legendre rule in c = c_max t^2.
    """
    h = 1.0 / n_cells
    xc = -0.5 + h * (np.arange(n_cells) + 0.5)
    t, wt = np.polynomial.legendre.leggauss(n_speeds)
    t, wt = 0.5 * (t + 1), 0.5 * wt
    c = c_max * t**2
    wc = wt * 2 * c_max * t * np.exp(-c**2)
    d = np.abs(xc[:, None] - xc[None, :])
    near, far = np.maximum(d - h / 2, 0), d + h / 2
    K = sum(w * (np.exp(-delta * near / ci) - np.exp(-delta * far / ci)) for ci, w in zip(c, wc))
    K[np.diag_indices(n_cells)] = sum(w * 2 * (1 - np.exp(-delta * h / (2 * ci))) for ci, w in zip(c, wc))
    K /= math.sqrt(math.pi) * delta
    u = np.linalg.solve(np.eye(n_cells) - delta * K, -0.5 * K.sum(axis=1))
    return -2 * u.sum() * h


def test_fukui_kaneko_fit_against_linearized_boltzmann_reference():
    """The Fukui-Kaneko fit Q_P(D) against an independent solution of the linearized BGK equation
    (the kinetic model of Fukui and Kaneko's database) computed above: within 1 % from the
    free-molecular to the slip regime. The reference itself reproduces the published BGK values
    of Cercignani (G(1) = 1.5389, G(0.5) = 1.6018) to 2e-4 and, at D = 30, the slip-flow
    asymptote D/6 + 1.0162 (Kramers' slip coefficient of the BGK model) within 1 %."""
    D = np.array([0.01, 0.05, 0.1, 0.5, 1.0, 2.0, 5.0, 10.0, 30.0])
    ref = np.array([bgk_poiseuille_flow_rate(d) for d in D])
    fit, _ = poiseuille_flow_rate(D)
    assert np.max(np.abs(fit / ref - 1)) < 0.01
    assert ref[4] == pytest.approx(1.5389, abs=2e-4)
    assert ref[3] == pytest.approx(1.6018, abs=2e-4)
    assert ref[-1] == pytest.approx(30 / 6 + 1.0162, rel=0.01)


def test_flow_factor_derivatives_and_continuity():
    """dQ/dD of every model against central differences; the published fit's pieces meet within
    0.3 % at D = 0.15 (a 0.27 % step) and D = 5 (0.14 %), and the free-molecular continuation
    below D = 0.01 joins it continuously."""
    D = np.geomspace(0.003, 50, 97)
    for name in ("continuum", "first-order", "second-order", "fukui-kaneko"):
        q, dq = get_flow_factor(name)(D)
        fd = (get_flow_factor(name)(D * (1 + 1e-6))[0] - get_flow_factor(name)(D * (1 - 1e-6))[0]) / (2e-6 * D)
        assert np.allclose(dq, fd, rtol=1e-4, atol=1e-9)
    for b, rel in ((0.01, 1e-9), (0.15, 3e-3), (5.0, 3e-3)):
        lo, hi = poiseuille_flow_rate(np.array([b * (1 - 1e-12), b]))[0]
        assert lo == pytest.approx(hi, rel=rel)


def test_stiffness_agrees_with_perturbed_resolve():
    """The static stiffness (direct sensitivity of the discrete equations) against re-solved
    pressures: central-difference stiffness within 0.5 %, and the load change of a combined
    small attitude perturbation (0.1 nm, 1 urad, 1 urad) predicted by -K da within 2 %."""
    st = solve_static_attitude(load_design(), OperatingConditions(), GRAM_LOAD, grid=(81, 67), damping=False)
    K = st.stiffness
    solver = StaticSolver(AirBearing(load_design(), OperatingConditions(), grid=(81, 67)))
    K_fd, _ = solver.linearize(st.attitude, damping=False, method="finite-difference")
    assert np.all(np.abs(K_fd - K) <= 5e-3 * np.abs(K).max(axis=1, keepdims=True))
    assert np.all(np.diag(K) > 0)
    da = np.array([0.1e-9, 1e-6, 1e-6])
    moved = solver.bearing.solve(Attitude.from_array(st.attitude.as_array() + da)).loads.as_array()
    change = moved - st.loads.as_array()
    assert np.allclose(change, -K @ da, rtol=0.02, atol=0.02 * np.abs(K @ da).max())


def test_squeeze_damping_matches_slow_transient_motion():
    """Low-frequency squeeze damping C against time-stepping the full equation with the TimeTerm
    hook (backward Euler): under a slow steady descent dh/dt = -v the force exceeds the
    quasi-static force at the same spacing by C_11 v (the definition of viscous damping), within 1 %."""
    design, cond = load_design(), OperatingConditions()
    st = solve_static_attitude(design, cond, GRAM_LOAD, grid=(61, 51))
    b = AirBearing(design, cond, grid=(61, 51))
    v = 1e-6  # m/s: 1 nm per ms, slow against the bearing's time constant
    dt = 2e-6
    a0 = st.attitude.as_array()
    P_prev = b.solve(st.attitude).P
    H_prev = b.spacing_fields(st.attitude)[1]
    omega = cond.omega
    for n in range(1, 81):  # 160 us: the start-up transient has died out
        att = Attitude.from_array(a0 - np.array([v * n * dt, 0, 0]))
        dtau = omega * dt
        term = TimeTerm(b.sigma, 1.0 / dtau, P_prev * H_prev / dtau)
        sol = b.solve(att, P0=P_prev, time_term=term)
        P_prev, H_prev = sol.P, b.spacing_fields(att)[1]
    quasi_static = AirBearing(design, cond, grid=(61, 51)).solve(att).loads.force
    assert sol.loads.force - quasi_static == pytest.approx(st.damping[0, 0] * v, rel=0.01)


def test_static_solution_balances_load_and_torques():
    """Equilibrium: the static attitude carries the gram load at the load point and the static
    torques, F = W, Mp = W (L - x_f) - tau_p, Mr = W (y_f - W/2) - tau_r, to the solver tolerance."""
    design = load_design()
    tau_p, tau_r = 1e-7, -2e-8
    st = solve_static_attitude(design, OperatingConditions(), GRAM_LOAD, tau_p, tau_r, grid=(81, 67),
                               stiffness=False, tol=1e-9)
    target = static_targets(design, GRAM_LOAD, tau_p, tau_r)
    assert target[1] == pytest.approx(GRAM_LOAD * (design.length - design.load_point[0]) - tau_p)
    scale = np.array([GRAM_LOAD, GRAM_LOAD * design.length, GRAM_LOAD * design.width])
    assert np.all(np.abs(st.loads.as_array() - target) / scale < 1e-8)


def test_spacing_derivative_from_the_jacobian_evaluation_matches_difference_quotients_of_the_residual():
    """dJ/dH of residual_jacobian(..., spacing_derivative=True) for a uniform scaling of the face spacing,
    H (1 + e), summed by the divergence, against central differences of the steady residual in e (steps 1e-3 and
    1e-4: within 1e-7 of the change, the error falling as the step squared, so the derivative is exact); without
    the Jacobian the option is refused."""
    b = AirBearing(load_design(), OperatingConditions(), grid=(41, 33))
    att = Attitude(12e-9, 110e-6, -3e-6)
    Hf, Hc, _ = b.spacing_fields(att)
    P = b.solve(att).P.ravel()
    _, _, dJdH = b.residual_jacobian(P, Hf, Hc, spacing_derivative=True)
    dR = b.divergence(dJdH * Hf).ravel()[b.unknown.ravel()]     # d/de of R(H (1 + e)) at e = 0
    errors = []
    for eps in (1e-3, 1e-4):
        Rp, _ = b.residual_jacobian(P, Hf * (1 + eps), Hc, jacobian=False)
        Rm, _ = b.residual_jacobian(P, Hf * (1 - eps), Hc, jacobian=False)
        fd = (Rp - Rm) / (2 * eps)
        errors.append(np.max(np.abs(dR - fd)) / np.max(np.abs(fd)))
    assert errors[1] <= 1e-7 and errors[1] <= 0.05 * errors[0]
    with pytest.raises(ValueError, match="spacing_derivative needs jacobian=True"):
        b.residual_jacobian(P, Hf, Hc, jacobian=False, spacing_derivative=True)

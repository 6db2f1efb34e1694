"""Head-disk interface forces (fmus/airbearing/reynolds/hdi.py) against independent references."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from fmus.airbearing.reynolds import Attitude, OperatingConditions, design_from_dict, load_design
from fmus.airbearing.reynolds.hdi import (GreenwoodWilliamson, HdiModel, HdiParameterError, Intermolecular, SubCells,
                                          gaussian_moment_integral, parabolic_cylinder_form)


def _flat_design(length=0.8e-3, width=0.6e-3):
    """A slider whose whole surface is one flat pad (no recess): closed-form integrals apply."""
    return design_from_dict({
        "name": "flat", "units": {"length": "mm", "depth": "um"},
        "slider": {"length": length * 1e3, "width": width * 1e3, "thickness": 0.2, "mass": 1e-6,
                   "pitch_inertia": 1e-13, "roll_inertia": 1e-13},
        "base_depth": 2.0,
        "regions": [{"name": "pad", "depth": 0.0,
                     "polygon": [[0, 0], [length * 1e3, 0], [length * 1e3, width * 1e3], [0, width * 1e3]]}],
    })


def _model(design, n=(41, 31), **kwargs):
    x = np.linspace(0, design.length, n[0])
    y = np.linspace(0, design.width, n[1])
    return HdiModel(design, SubCells(design, x, y), **kwargs)


@pytest.mark.parametrize("n", [0.5, 1.5])
@pytest.mark.parametrize("t", [-30.0, -10.5, -9.5, -5.8, -3.0, 0.0, 1.0, 4.0, 5.8, 6.5, 7.5, 7.999])
def test_gaussian_moment_integral_matches_quadrature(n, t):
    """F_n(t) = int_t^inf (s - t)^n phi(s) ds: the tabulated closed form (parabolic cylinder) and the asymptotic
    branch vs. scipy quad, at table nodes and between them (t = +-5.8: where pbdv changes method)."""
    ref = quad(lambda s: (s - t) ** n * math.exp(-0.5 * s * s) / math.sqrt(2 * math.pi), t, max(t, 0) + 40,
               limit=400, epsabs=0, epsrel=1e-12)[0]
    assert gaussian_moment_integral(n, np.array([t]))[0] == pytest.approx(ref, rel=1e-8)


@pytest.mark.parametrize("n", [0.5, 1.5])
def test_gaussian_moment_table_follows_the_parabolic_cylinder_form(n):
    """The ln F_n table (cubic Hermite with the exact slope -n F_(n-1)/F_n) against pbdv's closed form at
    200001 points of [-10, 8): within 1e-8 (measured: 3.9e-9 at most, near t = 5.8 where pbdv changes method)."""
    t = np.linspace(-10.0, 8.0, 200001)[:-1]
    assert np.max(np.abs(gaussian_moment_integral(n, t) / parabolic_cylinder_form(n, t) - 1.0)) < 1e-8


def test_contact_pressure_is_greenwood_williamson_and_its_derivative():
    """p_c = (4/3) eta E' sqrt(R) int (z - d)^1.5 phi_sigma(z) dz, by direct quadrature in SI units; dp/dh by differences."""
    gw = GreenwoodWilliamson(sigma=1e-9, density=1e15, radius=50e-9, modulus=1e11, offset=0.5e-9)
    for h in (-2e-9, 0.0, 1e-9, 3e-9):
        d = h - gw.offset
        integral = quad(lambda z: (z - d) ** 1.5 * math.exp(-0.5 * (z / gw.sigma) ** 2) / (gw.sigma * math.sqrt(2 * math.pi)),
                        d, d + 40 * gw.sigma, epsabs=0, epsrel=1e-11)[0]
        ref = 4 / 3 * gw.density * gw.modulus * math.sqrt(gw.radius) * integral
        p, dp = gw.pressure(np.array([h]))
        assert p[0] == pytest.approx(ref, rel=1e-7)
        eps = 1e-13
        fd = (gw.pressure(np.array([h + eps]))[0] - gw.pressure(np.array([h - eps]))[0]) / (2 * eps)
        assert dp[0] == pytest.approx(fd[0], rel=1e-5)
    assert gw.pressure(np.array([gw.onset + 1e-9]))[0][0] == 0.0


def test_contact_grows_smoothly_through_zero_and_negative_spacing():
    """Monotone, finite and positive from 20 sigma inside the roughness to out of contact: no failure at h <= 0."""
    gw = GreenwoodWilliamson()
    h = np.linspace(-20 * gw.sigma, gw.onset, 4001)
    p, dp = gw.pressure(h)
    assert np.all(np.isfinite(p)) and np.all(np.isfinite(dp))
    assert np.all(np.diff(p) <= 0) and p[0] > 0 and p[-1] == 0
    # the branch switch at t = -10 is continuous to the series accuracy
    t = np.array([-10 - 1e-9, -10 + 1e-9])
    f = gaussian_moment_integral(1.5, t)
    assert abs(f[0] - f[1]) < 1e-7 * f[0]


def test_intermolecular_pressure_formula_zero_crossing_and_floor():
    """p = -A/(6 pi h^3) + B/(45 pi h^9) (Hua et al. 2007); zero at h0 = (2B/15A)^(1/6); 0 at and below h0."""
    im = Intermolecular()
    h = np.array([0.5e-9, 1e-9, 5e-9, 11e-9])
    p, dp = im.pressure(h)
    assert np.allclose(p, -1e-19 / (6 * np.pi * h**3) + 1e-76 / (45 * np.pi * h**9), rtol=1e-13)
    assert p[-1] == pytest.approx(-1e-19 / (6 * np.pi * 11e-9**3))   # ~ -4 kPa at the flying height
    h0 = (2e-76 / 15e-19) ** (1 / 6)
    assert im.zero_force_spacing == pytest.approx(h0)
    scale = 1e-19 / (6 * np.pi * h0**3)       # either term at h0, ~4e8 Pa
    assert im.pressure(np.array([h0 * (1 + 1e-9)]))[0][0] == pytest.approx(0.0, abs=1e-7 * scale)
    below, dbelow = im.pressure(np.array([0.0, -1e-9, 0.5 * h0]))
    assert np.all(below == 0) and np.all(dbelow == 0)
    fd = (im.pressure(h * (1 + 1e-7))[0] - im.pressure(h * (1 - 1e-7))[0]) / (2e-7 * h)
    assert np.allclose(dp, fd, rtol=1e-5)
    # the mask-free path (every spacing above h0, the flying film) and the masked one give the same values
    mixed = np.concatenate([h, [0.0, 0.5 * h0]])
    p_mixed, dp_mixed = im.pressure(mixed)
    assert np.array_equal(p_mixed[:4], p) and np.array_equal(dp_mixed[:4], dp)
    assert np.array_equal(im.pressure(h, derivative=False)[0], p) and im.pressure(h, derivative=False)[1] is None


def test_integrated_loads_of_a_parallel_and_a_pitched_flat_slider():
    """Flat slider: uniform spacing gives F = p(h) A and moments p A (L/2, 0); pitched: 1-D quadrature of p(h(x))."""
    design = _flat_design()
    model = _model(design)
    L, W = design.length, design.width
    area = L * W
    att = Attitude(1.0e-9, 0.0, 0.0)
    loads = model.loads(att)
    pc = GreenwoodWilliamson().pressure(np.array([1.0e-9]))[0][0]
    pim = Intermolecular().pressure(np.array([1.0e-9]))[0][0]
    assert loads.contact == pytest.approx([pc * area, pc * area * L / 2, 0.0], rel=1e-12, abs=1e-18)
    assert loads.intermolecular == pytest.approx([pim * area, pim * area * L / 2, 0.0], rel=1e-12, abs=1e-18)
    # pitched: h = h0 + pitch (L - x); the sub-cell midpoint rule converges to the 1-D integral
    pitch = 4e-6
    att = Attitude(0.2e-9, pitch, 0.0)
    fine = _model(design, n=(801, 5))
    got = fine.loads(att).contact
    p = lambda x: GreenwoodWilliamson().pressure(np.array([0.2e-9 + pitch * (L - x)]))[0][0]
    F = W * quad(p, 0, L, points=[L - 2e-3 * L], limit=400)[0]
    Mp = W * quad(lambda x: p(x) * (L - x), 0, L, limit=400)[0]
    assert got[0] == pytest.approx(F, rel=1e-4)
    assert got[1] == pytest.approx(Mp, rel=1e-4)
    assert got[2] == pytest.approx(0.0, abs=1e-12 * F)


def test_roll_moment_sign_and_stiffness_against_finite_differences():
    """A corner of the y = W side in contact: Mr > 0 (docs/interface.md); K = -dload/da matches central differences."""
    design = _flat_design()
    model = _model(design)
    att = np.array([0.5e-9, 1e-6, -3e-6])     # roll < 0 lowers the y = W side
    loads = model.loads(Attitude.from_array(att), stiffness=True)
    assert loads.contact[0] > 0 and loads.contact[2] > 0
    steps = np.array([1e-13, 1e-10, 1e-10])
    K = np.empty((3, 3))
    for k in range(3):
        d = np.zeros(3)
        d[k] = steps[k]
        plus = model.loads(Attitude.from_array(att + d)).total
        minus = model.loads(Attitude.from_array(att - d)).total
        K[:, k] = -(plus - minus) / (2 * steps[k])
    assert np.allclose(loads.stiffness, K, rtol=1e-4, atol=1e-6 * np.abs(K).max())


def test_air_shear_is_couette_with_slip_for_uniform_film():
    """Uniform spacing, ambient pressure, uniform disk velocity: F_x = mu U cos(skew) A / (h + 2 lambda) (Burgdorfer)."""
    design = _flat_design()
    model = _model(design)
    cond = OperatingConditions(uniform_velocity=True)
    h = 50e-9
    pressure = np.full((41, 31), cond.ambient_pressure)
    fx, fy = model.air_shear(Attitude(h, 0.0, 0.0), pressure, cond)
    tau = cond.viscosity * cond.speed / (h + 2 * cond.mean_free_path)
    area = design.length * design.width
    assert fx == pytest.approx(tau * math.cos(cond.skew) * area, rel=1e-12)
    assert fy == pytest.approx(tau * math.sin(cond.skew) * area, rel=1e-12)


def test_air_shear_poiseuille_part_is_minus_half_h_grad_p():
    """Linear pressure p = p_a (1 + g x) at a uniform spacing adds -(h/2) dp/dx A to F_x (momentum balance)."""
    design = _flat_design()
    model = _model(design)
    cond = OperatingConditions(uniform_velocity=True)
    h = 50e-9
    x = np.linspace(0, design.length, 41)
    base = np.full((41, 31), cond.ambient_pressure)
    grad = 1e8  # Pa/m
    ramp = base + grad * x[:, None]
    lam = lambda p: cond.mean_free_path * cond.ambient_pressure / p
    f0 = model.air_shear(Attitude(h, 0.0, 0.0), base, cond)
    f1 = model.air_shear(Attitude(h, 0.0, 0.0), ramp, cond)
    # the Couette part changes through the local mean free path; remove it with the same sub-cell weights
    cells = model.cells
    couette = lambda p: (cond.viscosity / (h + 2 * lam(p.ravel()[cells.owner])) * cells.area).sum()
    du = cond.speed * math.cos(cond.skew) * (couette(ramp) - couette(base))
    area = design.length * design.width
    assert f1[0] - f0[0] - du == pytest.approx(-0.5 * h * grad * area, rel=1e-9)


def test_air_shear_poiseuille_part_of_a_tilted_slider_is_the_cell_sums_of_h_times_the_pressure_gradient():
    """A pitched, rolled slider on a non-uniform grid under a curved pressure: the Poiseuille part of the shear
    equals -(1/2) sum_i (int_cell h dA)_i (grad p)_i with np.gradient's central differences, summed cell by
    cell (the weights air_shear builds once agree with this sum to rounding)."""
    design = load_design()
    x = np.linspace(0, design.length, 37) ** 1.1 / design.length ** 0.1      # non-uniform spacing
    y = np.linspace(0, design.width, 29)
    model = HdiModel(design, SubCells(design, x, y))
    cond = OperatingConditions(uniform_velocity=True)
    att = Attitude(12e-9, 120e-6, -8e-6)
    X, Y = np.meshgrid(x, y, indexing="ij")
    base = np.full(X.shape, cond.ambient_pressure)
    curved = base * (1.0 + 3.0 * np.sin(np.pi * X / design.length) ** 2 * (1.0 + Y / design.width))
    cells = model.cells
    h = cells.samples.spacing(att)
    lam = cond.mean_free_path * cond.ambient_pressure / curved.ravel()[cells.owner]
    couette = np.array([(cond.viscosity / (h + 2 * lam) * u * cells.area).sum()
                        for u in cond.disk_velocity(cells.samples.x, cells.samples.y, design.length, design.width)])
    h_area = np.bincount(cells.owner, weights=h * cells.area, minlength=cells.node_area.size)
    gx, gy = np.gradient(curved, x, y)
    expected = couette - 0.5 * np.array([(h_area * gx.ravel()).sum(), (h_area * gy.ravel()).sum()])
    got = model.air_shear(att, curved, cond)
    assert abs(expected[0] - couette[0]) > 0.05 * abs(expected[0])      # the gradient part is not small
    assert got == pytest.approx(expected, rel=1e-12, abs=1e-12 * np.abs(expected).max())


@pytest.mark.parametrize("name, kwargs", [
    ("contact.sigma", {"sigma": 0.0}), ("contact.density", {"density": -1.0}),
    ("contact.radius", {"radius": float("nan")}), ("contact.modulus", {"modulus": 0.0}),
    ("contact.friction", {"friction": -0.1}), ("contact.offset", {"offset": float("inf")}),
])
def test_nonphysical_contact_parameters_are_named(name, kwargs):
    with pytest.raises(HdiParameterError, match=name.replace(".", r"\.")):
        GreenwoodWilliamson(**kwargs)


def test_nonphysical_intermolecular_parameters_are_named():
    with pytest.raises(HdiParameterError, match=r"intermolecular\.B"):
        Intermolecular(B=0.0)
    with pytest.raises(HdiParameterError, match=r"intermolecular\.A"):
        Intermolecular(A=-1e-19)


def test_a_recessed_corner_tilted_into_the_disk_carries_contact():
    """A slider whose trailing half is a 2 um-deep recess, pitched 20 mrad and rolled 14 mrad (the case II lift-off
    attitude): its recessed trailing corner is driven 0.5 um into the disk while the pad stays microns clear.
    Limit case: the corner must carry contact and push the y = 0 side up (roll moment < 0), exactly as the same
    corner of a flat slider lifted by the recess depth does; and at a small tilt the recess never reaches the
    disk, so the loads are those of the pad alone."""
    L, W = 0.8e-3, 0.6e-3
    design = design_from_dict({
        "name": "recessed-trailing-half", "units": {"length": "mm", "depth": "um"},
        "slider": {"length": L * 1e3, "width": W * 1e3, "thickness": 0.2, "mass": 1e-6,
                   "pitch_inertia": 1e-13, "roll_inertia": 1e-13},
        "base_depth": 2.0,
        "regions": [{"name": "pad", "depth": 0.0, "polygon": [[0, 0], [L * 500, 0], [L * 500, W * 1e3], [0, W * 1e3]]}],
    })
    model = _model(design)
    pitch, roll = 20e-3, 14e-3
    h_ref = -0.5e-6 - 2.0e-6 + roll * W / 2      # recessed corner (x = L, y = 0) 0.5 um into the disk
    tilted = Attitude(h_ref, pitch, roll)
    assert model.min_clearance(tilted) == pytest.approx(-0.5e-6, abs=1e-9)
    loads = model.loads(tilted)
    assert loads.contact[0] > 0.0 and loads.contact[2] < 0.0
    flat = _model(_flat_design(L, W)).loads(Attitude(h_ref + 2.0e-6, pitch, roll))
    assert np.allclose(loads.contact, flat.contact, rtol=1e-9)     # the same corner, the pads clear in both
    level = Attitude(5e-9, 0.0, 0.0)
    pad_only = HdiModel(design, model.cells, depth_cutoff=math.inf).loads(level)
    assert np.allclose(model.loads(level).intermolecular, pad_only.intermolecular, rtol=1e-12)

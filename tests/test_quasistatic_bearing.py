"""The quasi-static bearing: its table against the steady Reynolds solver it tabulates, and its FMU.

References: fresh steady Reynolds solves (reynolds.dynamic.FilmBearing.solve) at the table's nodes
and between them; the Reynolds static equilibrium with head-disk forces and its stiffness from
the direct sensitivity (quasistatic.reynolds_reference, what the ReynoldsBearing FMU starts
from); central differences of the lookup (for the analytic spline stiffness). A small table on a
coarse Reynolds grid (41 x 33) keeps the test fast; the shipped table's accuracy is measured in
docs/bearings.md.
"""
from __future__ import annotations

import numpy as np
import pytest

from fmus.airbearing.quasistatic import (BearingSetup, LoadTable, QuasiStaticBearing, TableAxes, TableError,
                                         cached_table, reynolds_reference, table_key)
from fmus.airbearing.reynolds import Attitude
from fmus.airbearing.reynolds.static import static_targets

SETUP = BearingSetup(grid=(41, 33))
AXES = TableAxes(n_h=16, pitch_min=0.0, pitch_max=250e-6, n_pitch=11, roll_min=-60e-6, roll_max=60e-6, n_roll=5,
                 pitch_scale=60e-6)
LOAD = 24.5e-3


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    import os

    old = os.environ.get("HDDSHOCK_CACHE")
    os.environ["HDDSHOCK_CACHE"] = str(tmp_path_factory.mktemp("cache"))
    try:
        table = cached_table(SETUP, AXES)
        again = cached_table(SETUP, AXES)     # from the cache: no second build
    finally:
        if old is None:
            del os.environ["HDDSHOCK_CACHE"]
        else:
            os.environ["HDDSHOCK_CACHE"] = old
    assert again.build_time == table.build_time and np.array_equal(again.air, table.air)
    bearing = SETUP.film_bearing()
    return QuasiStaticBearing(table, SETUP, bearing), bearing


@pytest.fixture(scope="module")
def reference():
    return reynolds_reference(SETUP, static_targets(SETUP.design, LOAD))


def _scale():
    return np.array([LOAD, LOAD * SETUP.design.length, LOAD * SETUP.design.width])


def test_at_the_nodes_the_lookup_is_the_steady_solver(model):
    """Interpolation passes through the tabulated steady solves; the total adds the exact HDI load."""
    qs, bearing = model
    u, p, r = AXES.u_nodes(), AXES.pitch_nodes(), AXES.roll_nodes()
    for i, j, k in ((1, 0, 0), (9, 4, 2), (12, 5, 1), (15, 10, 4), (13, 3, 3)):
        a = np.array([float(AXES.h_of_u(u[i])), p[j], r[k]])
        solved = bearing.solve(Attitude.from_array(a), P0=np.ones(bearing.shape)).loads.as_array()
        assert np.max(np.abs(qs.air_loads(a) - solved) / _scale()) < 1e-8
        hdi = qs.hdi.loads(Attitude.from_array(a)).total
        assert np.allclose(qs.loads(a), solved + hdi, rtol=0, atol=1e-8 * LOAD)
    # u = 0 is h = infinity: lifted off, no air load, and the load fades smoothly toward it
    far = [abs(qs.loads(np.array([h, 100e-6, 0.0]))[0]) for h in (1e-6, 1e-5, 1e-4, 1e-2)]
    assert far[3] < far[2] < far[1] and far[3] < 1e-4 * LOAD


def test_between_nodes_the_interpolation_error_is_bounded(model):
    """Cell centres against fresh solves, in the flying band: every node of the cubic stencil around
    the cell (4 x 4 x 4 nodes) flies (minimum clearance >= 3 nm; a node in contact carries the
    floored-film pressure spike, which the spline spreads over its neighbours, docs/bearings.md)
    and h <= 37 nm.

    The bound (2 % of the gram load, 1.5 % of its moments) is this coarse table's accuracy class
    (41 x 33 Reynolds grid; pitch nodes 13-55 urad apart, roll 30 urad), measured once and recorded
    in docs/bearings.md; the shipped table is finer."""
    qs, bearing = model
    u, p, r = AXES.u_nodes(), AXES.pitch_nodes(), AXES.roll_nodes()
    errors = []
    for i in range(5, 12, 2):
        for j in range(1, 10, 3):
            for k in range(4):
                corners = [np.array([float(AXES.h_of_u(u[a])), p[b], r[c]])
                           for a in range(max(i - 1, 1), min(i + 3, len(u)))
                           for b in range(max(j - 1, 0), min(j + 3, len(p)))
                           for c in range(max(k - 1, 0), min(k + 3, len(r)))]
                if min(qs.min_clearance(c) for c in corners) < 3e-9:
                    continue
                a = np.array([float(AXES.h_of_u((u[i] + u[i + 1]) / 2)), (p[j] + p[j + 1]) / 2, (r[k] + r[k + 1]) / 2])
                solved = bearing.solve(Attitude.from_array(a), P0=np.ones(bearing.shape)).loads.as_array()
                errors.append(np.abs(qs.air_loads(a) - solved) / _scale())
    errors = np.array(errors)
    assert len(errors) >= 15
    assert np.max(errors[:, 0]) < 0.02 and np.max(errors[:, 1:]) < 0.015


def test_the_static_attitude_carries_the_gram_load_and_matches_the_reynolds_bearing(model, reference):
    """The table's own equilibrium carries the targets exactly; it lies within the interpolation
    error of the Reynolds static attitude, where the lookup gives the gram load within 0.1 %."""
    qs, _ = model
    targets = static_targets(SETUP.design, LOAD)
    a = qs.static_attitude(targets)
    assert np.max(np.abs(qs.loads(a) - targets) / _scale()) < 1e-9
    assert a[0] == pytest.approx(reference.attitude[0], rel=0.01)
    assert a[1] == pytest.approx(reference.attitude[1], rel=0.01)
    assert abs(a[2] - reference.attitude[2]) < 0.1e-6
    assert qs.loads(reference.attitude)[0] == pytest.approx(LOAD, rel=1e-3)


def test_the_table_stiffness_agrees_with_the_reynolds_static_stiffness(model, reference):
    """Central differences of the lookup at the Reynolds static attitude against the direct-sensitivity
    K of the steady Reynolds bearing (with HDI): the diagonal and the h-pitch couplings within 3 %;
    the analytic spline stiffness equals the differences."""
    qs, _ = model
    a0 = reference.attitude
    steps = (0.05e-9, 0.5e-6, 0.5e-6)
    K = np.empty((3, 3))
    for k, step in enumerate(steps):
        d = np.zeros(3)
        d[k] = step
        K[:, k] = -(qs.loads(a0 + d) - qs.loads(a0 - d)) / (2 * step)
    Kr = reference.stiffness
    for i, j in ((0, 0), (1, 1), (2, 2), (0, 1), (1, 0)):
        assert K[i, j] == pytest.approx(Kr[i, j], rel=0.03), (i, j)
    assert np.allclose(qs.stiffness(a0), K, rtol=1e-3, atol=1e-6 * np.abs(K).max(axis=1, keepdims=True))


def test_contact_and_outside_the_table(model):
    """At zero and negative spacing the load stays finite and contact pushes back harder the deeper the
    slider goes (the exact GW term); outside the box the air part is held and the model says so."""
    qs, _ = model
    forces = [qs.loads(np.array([h, 100e-6, 0.0]))[0] for h in (1e-9, 0.0, -1e-9, -2e-9)]
    assert np.all(np.isfinite(forces)) and forces[0] < forces[1] < forces[2] < forces[3]
    assert qs.hdi_loads(np.array([-2e-9, 100e-6, 0.0])).contact[0] > 0
    assert not qs.outside(np.array([10e-9, 100e-6, 0.0]))
    for a in ([-2e-9, 100e-6, 0.0], [10e-9, 400e-6, 0.0], [10e-9, 100e-6, 90e-6]):
        assert qs.outside(np.array(a))
    assert np.array_equal(qs.air_loads(np.array([10e-9, 400e-6, 0.0])), qs.air_loads(np.array([10e-9, 250e-6, 0.0])))


def test_bad_table_input_is_named(model, tmp_path):
    qs, _ = model
    with pytest.raises(TableError, match="table.n_pitch"):
        TableAxes(n_pitch=1)
    with pytest.raises(TableError, match="table.h_min"):
        TableAxes(h_min=-1.0)
    with pytest.raises(TableError, match="pitch_max"):
        TableAxes(pitch_min=1e-4, pitch_max=0.0)
    other = BearingSetup(grid=(41, 33), min_film=0.2e-9)
    assert table_key(other, AXES) != qs.table.key
    assert table_key(BearingSetup(grid=(41, 33), scheme="power-law"), AXES) != qs.table.key
    with pytest.raises(TableError, match="other bearing parameters"):
        QuasiStaticBearing(qs.table, other)
    with pytest.raises(TableError, match="F > 0"):
        qs.static_attitude([0.0, 0.0, 0.0])
    (tmp_path / "bad.npz").write_bytes(b"not a table")
    with pytest.raises(TableError, match="not a readable bearing table"):
        LoadTable.load(tmp_path / "bad.npz")


# ---------------------------------------------------------------------------------------- FMU
@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    from orchestrator.build import build_fmu

    return build_fmu("quasistatic", tmp_path_factory.mktemp("quasistatic_fmu"))


def test_the_fmu_is_valid_starts_in_equilibrium_and_reports_its_stiffness(fmu):
    """fmpy validation; the static attitude (calculated parameter) carries the preload; K_ij equal
    central differences of bearing.force etc. through the FMU's own inputs; no rebuild of the
    shipped table."""
    from fmpy.validation import validate_fmu

    from orchestrator.fmu import Fmu
    from orchestrator.run import check_fmu

    assert validate_fmu(str(fmu)) == []
    check_fmu(fmu, "bearing")
    targets = static_targets(SETUP.design, LOAD)
    with Fmu(fmu, "qs") as b:
        b.setup(0.0, 1e-3)
        b.set(dict(zip(("static.preload", "static.pitch_moment", "static.roll_moment"), map(float, targets))))
        b.enter_initialization()
        a0 = np.array([b.get(n) for n in ("static.flying_height", "static.pitch", "static.roll")])
        b.set(dict(zip(("slider.flying_height", "slider.pitch", "slider.roll"), a0)))
        b.exit_initialization()
        assert not any("rebuilding" in m for m in b.log)
        assert b.get("bearing.force") == pytest.approx(LOAD, rel=1e-9)
        assert b.get("bearing.pitch_moment") == pytest.approx(targets[1], rel=1e-8)
        assert 9e-9 < a0[0] < 13e-9 and 80e-6 < a0[1] < 130e-6
        names = ("slider.flying_height", "slider.pitch", "slider.roll")
        loads = ("bearing.force", "bearing.pitch_moment", "bearing.roll_moment")
        K = np.array([[b.get(f"bearing.K_{i}{j}") for j in (1, 2, 3)] for i in (1, 2, 3)])
        t = 0.0
        for k, step in enumerate((0.05e-9, 0.5e-6, 0.5e-6)):
            col = []
            for sign in (1, -1):
                a = a0.copy()
                a[k] += sign * step
                b.set(dict(zip(names, a)))
                b.do_step(t, 1e-6)
                t += 1e-6
                col.append([b.get(n) for n in loads])
            fd = -(np.array(col[0]) - np.array(col[1])) / (2 * step)
            assert np.allclose(K[:, k], fd, rtol=1e-3, atol=1e-6 * np.abs(K[:, k]).max())
        assert b.get("bearing.outside_table") == 0.0


def test_changed_parameters_rebuild_the_table_with_a_message(fmu, tmp_path, monkeypatch):
    """A smaller grid and table than the shipped one: the slave says it rebuilds, builds, caches."""
    from orchestrator.fmu import Fmu

    monkeypatch.setenv("HDDSHOCK_CACHE", str(tmp_path))
    targets = static_targets(SETUP.design, LOAD)
    small = {"grid.nx": 41, "grid.ny": 33, "table.n_h": 8, "table.n_pitch": 5, "table.pitch_min": 0.0,
             "table.pitch_scale": 60e-6,
             "table.pitch_max": 250e-6, "table.n_roll": 3, "table.roll_min": -60e-6, "table.roll_max": 60e-6}
    with Fmu(fmu, "qs_small") as b:
        b.setup(0.0, 1e-3)
        b.set({**small, **dict(zip(("static.preload", "static.pitch_moment", "static.roll_moment"),
                                   map(float, targets)))})
        b.enter_initialization()
        a0 = [b.get(n) for n in ("static.flying_height", "static.pitch", "static.roll")]
        h0 = a0[0]
        b.set(dict(zip(("slider.flying_height", "slider.pitch", "slider.roll"), a0)))
        b.exit_initialization()
        assert any("rebuilding the table" in m for m in b.log)
        assert 8e-9 < h0 < 12e-9
        assert b.get("bearing.force") == pytest.approx(LOAD, rel=1e-9)
    assert len(list((tmp_path / "bearing_tables").glob("table-*.npz"))) == 1

"""A generated test structure with the drive's ports: a beam grillage plate on corner supports.

The reduction and the importers are tested and benchmarked on it before (and besides) the finite
element drive model. The plate of size a x b in the (x, y) plane is a grillage of Euler-Bernoulli
beams along x and y (bending stiffness E I, torsion G J, consistent mass) with nodal DOFs

    (w, w_x, w_y)  =  (z displacement in m, slope dw/dx, slope dw/dy),

clamped at its four corner nodes (the "screws"). The rotations about +y and +x are
theta_y = -w_x and theta_x = w_y. Attached to it, as in the drive:

* a "slider": a rigid body with DOFs (z_s, pitch_s, roll_s) on a z spring k_z with dashpot c_z
  (non-proportional damping) and rotational springs k_p, k_r to the plate node under it;
* a top and a bottom "ramp tip": point masses on springs to the base (the screws' frame);
* "spindle" and "pivot" points: two plate nodes.

Rayleigh damping C = alpha M + beta K is added to the dashpot. The six inputs and eleven outputs
follow :mod:`fmus.structure.reduced_model`; base.acceleration is the inertial load -M r of a unit
base acceleration, r = 1 on every z DOF (the rigid translation in z, the held corners included).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..full_model import FullModel
from ..reduced_model import INPUTS, OUTPUTS


def _beam_bending(EI: float, rhoA: float, L: float) -> tuple[np.ndarray, np.ndarray]:
    """Hermite beam (w1, w1', w2, w2'): stiffness EI/L^3 [...] and consistent mass rhoA L/420 [...]."""
    k = EI / L**3 * np.array([[12, 6 * L, -12, 6 * L],
                              [6 * L, 4 * L * L, -6 * L, 2 * L * L],
                              [-12, -6 * L, 12, -6 * L],
                              [6 * L, 2 * L * L, -6 * L, 4 * L * L]])
    m = rhoA * L / 420.0 * np.array([[156, 22 * L, 54, -13 * L],
                                     [22 * L, 4 * L * L, 13 * L, -3 * L * L],
                                     [54, 13 * L, 156, -22 * L],
                                     [-13 * L, -3 * L * L, -22 * L, 4 * L * L]])
    return k, m


@dataclass
class GrillageMatrices:
    """The grillage before its corners are held: matrices over all DOFs and what each DOF is."""

    K: sp.csr_matrix
    M: sp.csr_matrix
    C: sp.csr_matrix
    node: np.ndarray            # node number of each DOF (plate grid node p -> p + 1)
    direction: tuple            # 'UZ' (w), 'ROTY' (slope w_x), 'ROTX' (slope w_y) on the plate
    dof: dict                   # named DOF indices: slider z/pitch/roll, ramp tips, port nodes' w
    corners: tuple              # node numbers of the four held corners
    info: dict


def grillage_matrices(nx: int = 24, ny: int = 18, a: float = 0.07, b: float = 0.05, t: float = 1e-3,
                      E: float = 70e9, rho: float = 2700.0, nu: float = 0.33,
                      alpha: float = 50.0, beta: float = 2e-9) -> GrillageMatrices:
    """Assemble the unsupported grillage (3 (nx+1)(ny+1) + 5 DOFs) with nx x ny beam cells.

    a, b, t in m; E in Pa; rho in kg/m^3; alpha in 1/s, beta in s (Rayleigh damping).
    """
    if nx < 4 or ny < 4:
        raise ValueError(f"grillage needs nx, ny >= 4 cells, got nx={nx}, ny={ny}")
    nnx, nny = nx + 1, ny + 1
    dx, dy = a / nx, b / ny
    G = E / (2 * (1 + nu))
    # each grid beam carries the strip of plate of its spacing
    def strip(width):
        I = width * t**3 / 12.0
        return E * I / (1 - nu**2), rho * width * t, G * 2 * I  # EI, rho A, GJ (J = w t^3/3 ~ 2 I for thin strip)

    node = lambda i, j: j * nnx + i
    n_plate = 3 * nnx * nny
    n = n_plate + 5  # slider (z, pitch, roll), top ramp z, bottom ramp z
    rows, cols, kv, mv = [], [], [], []

    def add(dofs, k, m):
        dofs = np.asarray(dofs)
        rows.append(np.repeat(dofs, len(dofs)))
        cols.append(np.tile(dofs, len(dofs)))
        kv.append(np.asarray(k, float).ravel())
        mv.append(np.asarray(m, float).ravel())

    EIx, rAx, GJx = strip(dy)
    EIy, rAy, GJy = strip(dx)
    kb, mb = _beam_bending(EIx, rAx, dx)
    kt = GJx / dx * np.array([[1, -1], [-1, 1]])
    mt = rAx * (dy**2 / 12.0) * dx / 6.0 * np.array([[2, 1], [1, 2]])
    for j in range(nny):
        for i in range(nx):
            p, q = node(i, j), node(i + 1, j)
            add([3 * p, 3 * p + 1, 3 * q, 3 * q + 1], kb, mb)      # bending in x: (w, w_x)
            add([3 * p + 2, 3 * q + 2], kt, mt)                    # torsion: twist of w_y along x
    kb, mb = _beam_bending(EIy, rAy, dy)
    kt = GJy / dy * np.array([[1, -1], [-1, 1]])
    mt = rAy * (dx**2 / 12.0) * dy / 6.0 * np.array([[2, 1], [1, 2]])
    for i in range(nnx):
        for j in range(ny):
            p, q = node(i, j), node(i, j + 1)
            add([3 * p, 3 * p + 2, 3 * q, 3 * q + 2], kb, mb)      # bending in y: (w, w_y)
            add([3 * p + 1, 3 * q + 1], kt, mt)

    plate_mass = rho * a * b * t
    s_node = node(int(0.7 * nx), int(0.6 * ny))      # disk under the slider
    r_node = node(nx, int(0.35 * ny))                 # disk at the ramp (edge)
    sp_node, pv_node = node(nx // 2, ny // 2), node(int(0.2 * nx), int(0.8 * ny))
    zs, ps, rs, zt, zb = range(n_plate, n_plate + 5)
    m_s = 1.6e-6                                      # kg, a femto slider
    Ip, Ir = m_s * (0.85e-3**2) / 12, m_s * (0.7e-3**2) / 12
    k_z, k_p, k_r = 30.0, 1e-3, 1e-3                  # N/m, N.m/rad: a suspension's order
    # z spring slider-plate (plate w at s_node, slider z)
    w_s = 3 * s_node
    add([zs, w_s], k_z * np.array([[1, -1], [-1, 1]]), np.zeros((2, 2)))
    # rotational springs: pitch_s - theta_y = pitch_s + w_x ; roll_s - theta_x = roll_s - w_y
    add([ps, w_s + 1], k_p * np.array([[1, 1], [1, 1]]), np.zeros((2, 2)))
    add([rs, w_s + 2], k_r * np.array([[1, -1], [-1, 1]]), np.zeros((2, 2)))
    add([zs, ps, rs], np.zeros((3, 3)), np.diag([m_s, Ip, Ir]))
    # ramp tips on springs to the base
    m_ramp, k_ramp = 2e-4, 5e5
    add([zt], [[k_ramp]], [[m_ramp]])
    add([zb], [[k_ramp]], [[m_ramp]])

    K = sp.coo_matrix((np.concatenate(kv), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)).tocsr()
    M = sp.coo_matrix((np.concatenate(mv), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)).tocsr()
    c_z = 2 * 0.05 * np.sqrt(k_z * m_s)               # 5 % of critical on the slider z mode
    Cd = sp.coo_matrix((c_z * np.array([1, -1, -1, 1.0]), ([zs, zs, w_s, w_s], [zs, w_s, zs, w_s])), shape=(n, n))
    C = (alpha * M + beta * K + Cd).tocsr()

    slider_node, ramp_top_node, ramp_bottom_node = 10001, 10002, 10003
    node_of = np.concatenate([np.repeat(np.arange(nnx * nny) + 1, 3),
                              [slider_node] * 3, [ramp_top_node, ramp_bottom_node]])
    direction = ("UZ", "ROTY", "ROTX") * (nnx * nny) + ("UZ", "ROTY", "ROTX", "UZ", "UZ")
    dof = dict(slider_z=zs, slider_pitch=ps, slider_roll=rs, ramp_top=zt, ramp_bottom=zb,
               disk=w_s, disk_ramp=3 * r_node, spindle=3 * sp_node, pivot=3 * pv_node)
    corners = tuple(node(i, j) + 1 for i in (0, nx) for j in (0, ny))
    xy = np.array([[i * dx, j * dy] for j in range(nny) for i in range(nnx)])
    info = dict(model="grillage", nx=nx, ny=ny, plate_mass_kg=plate_mass, node_xy=xy,
                rayleigh_alpha=alpha, rayleigh_beta=beta)
    return GrillageMatrices(K=K, M=M, C=C, node=node_of, direction=direction, dof=dof, corners=corners, info=info)


def grillage_model(nx: int = 24, ny: int = 18, **kwargs) -> FullModel:
    """The grillage held at its four corners with the drive's ports, as a FullModel.

    Keyword arguments as :func:`grillage_matrices`.
    """
    g = grillage_matrices(nx, ny, **kwargs)
    n = g.K.shape[0]
    corner = np.isin(g.node, g.corners)
    free = np.flatnonzero(~corner)
    index = -np.ones(n, dtype=int)
    index[free] = np.arange(free.size)
    K, M, C = (A[free][:, free].tocsc() for A in (g.K, g.M, g.C))
    nf = free.size
    d = g.dof
    zs, ps, rs, zt, zb, w_s, w_r = (d[k] for k in ("slider_z", "slider_pitch", "slider_roll", "ramp_top",
                                                  "ramp_bottom", "disk", "disk_ramp"))

    def vec(terms):
        v = np.zeros(nf)
        for dof, c in terms:
            v[index[dof]] += c
        return v

    # inertial load of a unit base acceleration: the rigid translation r along z moves the held
    # corners too, so the load on the free DOFs is -(M_ff r_f + M_fb r_b) = -(M r)_free
    r = np.array([1.0 if dd == "UZ" else 0.0 for dd in g.direction])
    base_load = -(g.M @ r)[free]
    B = np.column_stack([
        vec([(zs, 1.0), (w_s, -1.0)]),
        vec([(ps, 1.0), (w_s + 1, 1.0)]),
        vec([(rs, 1.0), (w_s + 2, -1.0)]),
        vec([(w_r, -1.0), (zt, 1.0)]),
        vec([(w_r, 1.0), (zb, -1.0)]),
        base_load,
    ])
    Cq = np.vstack([
        vec([(zs, 1.0), (w_s, -1.0)]),
        vec([(ps, 1.0), (w_s + 1, 1.0)]),
        vec([(rs, 1.0), (w_s + 2, -1.0)]),
        vec([(zs, 1.0)]),
        vec([(w_s, 1.0)]),
        vec([(zt, 1.0), (w_r, -1.0)]),
        vec([(w_r, 1.0), (zb, -1.0)]),
        vec([(zt, 1.0)]),
        vec([(w_r, 1.0)]),
        vec([(d["spindle"], 1.0)]),
        vec([(d["pivot"], 1.0)]),
    ])
    info = dict(g.info, dof_node=g.node[free], dof_direction=[g.direction[k] for k in free])
    return FullModel(M=M, C=C, K=K, B=B, Cq=Cq, Cv=np.zeros_like(Cq), inputs=INPUTS, outputs=OUTPUTS, info=info)

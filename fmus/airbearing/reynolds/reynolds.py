"""Finite-volume Newton solver of the generalized Reynolds equation on an ABS.

Equation (operating.py for the scaling), in conservation form with the mass flux J:

    sigma d(PH)/dtau + div J = 0,      J = Lambda P H - Q(D) P H^3 grad P,      D = D_0 P H,

on the slider, P = 1 on its edges. Steady here; the time term is a hook (``TimeTerm``) that the
transient bearing adds (BDF2: alpha = 1.5/dtau, history = (4 (PH)^n - (PH)^(n-1)) / (2 dtau)).

Discretization (vertex-centred finite volumes, Patankar 1980, ch. 5). Each node owns the cell
between the midpoints to its neighbours; every cell face is split in two half-faces, each with
the spacing H and the bearing-number component Lambda_n sampled at its own centre, so an etch
step lying on a grid line is seen exactly by the half-faces on either side. The outflow through
a half-face of width w from node a to its neighbour b at distance d is, with phi = P,

    J_ab = F phi_a + (D A(|F|/D) + max(-F, 0)) (phi_a - phi_b),
    F = Lambda_n H w,   D = Gamma w / d,   Gamma = Q(D_0 P_f H) P_f H^3,   P_f = (phi_a + phi_b)/2,

where A is the exponential scheme A(x) = x / (e^x - 1) (exact for 1-D convection-diffusion with
constant coefficients) or Patankar's power law A(x) = max(0, (1 - 0.1 x)^5). For cell Peclet
numbers |F|/D >> 1 (bearing numbers 1e5-1e6) the flux tends to pure upwinding of P H, so the
scheme stays monotone; where diffusion dominates it is the central difference.

Newton's method on the residual R_a = sum of outflows (+ time term), with the analytic Jacobian
(including the derivatives of Q and of A through Gamma), a sparse LU factorization (SuperLU) per
iteration, positivity-preserving damping and a backtracking line search. The sparsity pattern, the
scatter maps and the fill-reducing order of the LU (``factorize``) are built once per grid, the
spacing-only half-face factors once per spacing (FaceFilm), and the net outflow of the nodes is
summed by slices of the half-face layout; the last factorization is kept (``factorization``) so
linear solves at a converged state (sensitivities, damping, a transient step) reuse it.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .design import SliderDesign
from .flow_factor import DEFAULT_FLOW_FACTOR, FlowFactor, get_flow_factor
from .grid import Grid, GridRefinement, build_grid
from .loads import BearingLoads, integrate
from .operating import REFERENCE_SPACING, OperatingConditions
from .spacing import Attitude, SpacingError, SurfaceSamples

DEFAULT_GRID = (161, 133)
SCHEMES = ("exponential", "power-law")


class OrderedLU:
    """LU factors of J in a fixed symmetric order p (position i of the permuted system holds unknown
    p[i]): J x = b is solved as (P J P^T) x[p] = b[p]."""

    def __init__(self, lu, order: np.ndarray):
        self._lu, self._order = lu, order

    @property
    def nnz(self) -> int:
        """The fill of L + U (builds both as sparse matrices: for reports, not inner loops)."""
        return int(self._lu.L.nnz + self._lu.U.nnz)

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        x = np.empty_like(rhs, dtype=float)
        x[self._order] = self._lu.solve(np.ascontiguousarray(rhs[self._order]))
        return x


#: SuperLU's supernode panel width (its default is 10): 4 factorizes the Jacobian of the FMU's 101 x 81 grid
#: in about 18 % less time (161 x 133: 11 %, 201 x 161: 3 %), the same fill (docs/history/study_speed.md, session 15)
PANEL_SIZE = 4


class _FillOrder:
    """The minimum-degree order of one CSC pattern and the map of its entries into the permuted matrix."""

    def __init__(self, J: sp.csc_matrix):
        probe = spla.splu(J, permc_spec="MMD_AT_PLUS_A", options={"SymmetricMode": True})
        self.order = np.argsort(probe.perm_c)
        self.indices, self.indptr = J.indices.copy(), J.indptr.copy()
        numbered = sp.csc_matrix((np.arange(1, J.nnz + 1, dtype=float), self.indices, self.indptr), shape=J.shape)
        permuted = numbered[self.order][:, self.order].tocsc()
        permuted.sort_indices()
        self._take = permuted.data.astype(np.int64) - 1
        self._p_indices, self._p_indptr = permuted.indices, permuted.indptr

    def factorize(self, J: sp.csc_matrix) -> OrderedLU:
        if not (np.array_equal(J.indptr, self.indptr) and np.array_equal(J.indices, self.indices)):
            raise ValueError("factorize: the matrix does not have the grid's Jacobian pattern")
        Jp = sp.csc_matrix((J.data[self._take], self._p_indices, self._p_indptr), shape=J.shape)
        return OrderedLU(spla.splu(Jp, permc_spec="NATURAL", options={"SymmetricMode": True}, panel_size=PANEL_SIZE),
                         self.order)


class ConvergenceError(RuntimeError):
    """Newton's method did not converge for the pressure field."""


class SchemeError(ValueError):
    """Unknown convection scheme name."""


def _unmasked(x) -> bool:
    """Every x in [1e-5, 700] (the usual case): the exponential scheme needs neither its small-x series nor
    its overflow cap, and the same operations on each x without the masks give the same values."""
    return bool(x.size) and x.min() >= 1e-5 and x.max() <= 700.0


def _scheme_exponential(x, derivative=True):
    """A(x) = x/(e^x - 1) and A'(x) (None unless ``derivative``), x >= 0; without the masks when _unmasked."""
    if derivative and _unmasked(x):
        em1 = np.expm1(x)
        a = x / em1
        return a, a * (1.0 / x - 1.0 - 1.0 / em1)
    xs = np.minimum(x, 700.0)
    small = xs < 1e-5
    em1 = np.expm1(np.where(small, 1.0, xs))
    a = np.where(small, 1.0 - 0.5 * xs, xs / em1)
    if not derivative:
        return a, None
    da = np.where(small, -0.5 + xs / 6.0, a * (1.0 / np.where(small, 1.0, xs) - 1.0 - 1.0 / em1))
    return a, da


def _scheme_exponential_value(x):
    """A(x) = x/(e^x - 1) alone: one expm1 and one division when _unmasked (the usual case)."""
    if _unmasked(x):
        return x / np.expm1(x)
    return _scheme_exponential(x, False)[0]


def _scheme_power_law(x, derivative=True):
    """A(x) = max(0, (1 - 0.1 x)^5) and A'(x) (None unless ``derivative``), x >= 0; the powers by products
    (``t**5`` takes numpy's general pow, ten times the time of the three products)."""
    t = np.maximum(0.0, 1.0 - 0.1 * x)
    t4 = t * t
    t4 *= t4
    return t4 * t, (-0.5 * t4 if derivative else None)


_SCHEME_FUNCS = {"exponential": _scheme_exponential, "power-law": _scheme_power_law}
_SCHEME_VALUES = {"exponential": _scheme_exponential_value, "power-law": lambda x: _scheme_power_law(x, False)[0]}


@dataclass
class TimeTerm:
    """sigma * cell area / L^2 * (alpha H P - history) added to the residual of every unknown node.

    ``history`` is an array over all grid nodes (nx, ny); the Jacobian gains sigma area alpha H
    on its diagonal. alpha = 0 and history = 0 is the steady problem.
    """

    sigma: float
    alpha: float
    history: np.ndarray


@dataclass(frozen=True)
class PressureSolution:
    """Converged pressure for one attitude. P is p/p_a on the grid nodes (nx, ny)."""

    attitude: Attitude
    P: np.ndarray
    H: np.ndarray                   # cell-average spacing / h_m on the nodes
    loads: BearingLoads
    grid: Grid
    ambient_pressure: float
    newton_iterations: int
    wall_time: float
    h_m: float = REFERENCE_SPACING

    @property
    def pressure(self) -> np.ndarray:
        """Absolute pressure p (Pa) on the grid nodes (nx, ny)."""
        return self.P * self.ambient_pressure

    @property
    def spacing(self) -> np.ndarray:
        """Cell-average spacing h (m) on the grid nodes (nx, ny)."""
        return self.H * self.h_m


@dataclass(frozen=True)
class FaceFilm:
    """The half-face factors of one film spacing H, shared by every residual at that spacing.

    F = Lambda_n w H (convection), |F|, max(-F, 0), D_0 H (D = D_0 P_f H), H^3 w/d, and, for a flow
    factor with a ``rate`` q(D) = D Q / 6, G = 6 H^2 (w/d) / D_0, so that Gamma w/d = Q P_f H^3 w/d = q G.
    Built by AirBearing.face_film once per spacing (a time step's sub-step), not once per residual.
    """

    H: np.ndarray
    F: np.ndarray
    abs_F: np.ndarray
    neg_F: np.ndarray
    D0H: np.ndarray
    H3wd: np.ndarray | None      # for a flow factor without ``rate`` (None otherwise)
    G: np.ndarray | None


@dataclass
class _Faces:
    a: np.ndarray          # node index (flattened, i * ny + j) on the minus side
    b: np.ndarray          # node index on the plus side
    w_over_d: np.ndarray   # half-face width / node distance (dimensionless)
    lam_w: np.ndarray      # Lambda_n * width
    surf: SurfaceSamples   # spacing at the half-face centres


class AirBearing:
    """The discretized bearing of one design, operating condition, grid and flow-factor model.

    No global state: everything the solver caches (grid, sample geometry, sparsity pattern, last
    factorization and last solution for warm starts) lives in this object.
    """

    def __init__(self, design: SliderDesign, conditions: OperatingConditions,
                 grid: tuple[int, int] | Grid = DEFAULT_GRID, slip: str | FlowFactor = DEFAULT_FLOW_FACTOR,
                 scheme: str = "exponential", refinement: GridRefinement = GridRefinement(),
                 h_m: float = REFERENCE_SPACING):
        if scheme not in _SCHEME_FUNCS:
            raise SchemeError(f"unknown convection scheme {scheme!r}; choose one of {', '.join(SCHEMES)}")
        self.design = design
        self.conditions = conditions
        self.flow_factor = get_flow_factor(slip)
        self.scheme = scheme
        self._A = _SCHEME_FUNCS[scheme]
        self._A_value = _SCHEME_VALUES[scheme]
        self._abs_lam_w = self._neg_lam_w = self._G_factor = None   # face_film's grid factors, made on first use
        self.h_m = h_m
        self.grid = grid if isinstance(grid, Grid) else build_grid(design, *grid, refinement=refinement)
        self.D0 = conditions.inverse_knudsen_scale(h_m)
        self.sigma = conditions.squeeze_number(design.length, h_m)
        self._build_geometry()
        self._build_pattern()
        self._check_face_layout()
        self.last_solution: PressureSolution | None = None
        self._lu = None
        self._lu_solution: PressureSolution | None = None

    # ------------------------------------------------------------------ geometry
    def _build_geometry(self) -> None:
        d, g = self.design, self.grid
        L = d.length
        x, y = g.x, g.y
        nx, ny = g.shape
        self.shape = (nx, ny)
        dx, dy = np.diff(x), np.diff(y)
        # cell (control volume) extents around each node
        hx = np.concatenate([dx, [0.0]]) / 2 + np.concatenate([[0.0], dx]) / 2
        hy = np.concatenate([dy, [0.0]]) / 2 + np.concatenate([[0.0], dy]) / 2
        self.area = np.outer(hx, hy)                                # m^2
        self.area_nd = self.area / L**2                             # cell area in units of L^2
        self.X, self.Y = np.meshgrid(x, y, indexing="ij")
        self.arm_pitch = L - self.X
        self.arm_roll = self.Y - d.width / 2
        idx = np.arange(nx * ny).reshape(nx, ny)
        scale = self.conditions.bearing_number_scale(L, self.h_m)

        # x-directed half-faces: between (i, m+s) and (i+1, m+s), y in the s-half of [y_m, y_m+1]
        I, M, S = np.meshgrid(np.arange(nx - 1), np.arange(ny - 1), np.arange(2), indexing="ij")
        fx = 0.5 * (x[I] + x[I + 1])
        fy = y[M] + dy[M] * (0.25 + 0.5 * S)
        wx = dy[M] / 2
        ux, _ = self.conditions.disk_velocity(fx, fy, L, d.width)
        xa, xb = idx[I, M + S], idx[I + 1, M + S]
        xwd = wx / dx[I]
        xlam = scale * ux * wx / L
        # y-directed half-faces: between (m+s, j) and (m+s, j+1)
        M2, J, S2 = np.meshgrid(np.arange(nx - 1), np.arange(ny - 1), np.arange(2), indexing="ij")
        gx = x[M2] + dx[M2] * (0.25 + 0.5 * S2)
        gy = 0.5 * (y[J] + y[J + 1])
        wy = dx[M2] / 2
        _, uy = self.conditions.disk_velocity(gx, gy, L, d.width)
        ya, yb = idx[M2 + S2, J], idx[M2 + S2, J + 1]
        ywd = wy / dy[J]
        ylam = scale * uy * wy / L
        cat = lambda u, v: np.concatenate([u.ravel(), v.ravel()])
        self.faces = _Faces(cat(xa, ya), cat(xb, yb), cat(xwd, ywd), cat(xlam, ylam),
                            SurfaceSamples(d, cat(fx, gx), cat(fy, gy)))

        # quadrant centres of every cell: cell-average spacing and the nodal clearance
        qx, qy, qa = [], [], []
        for sx in (-1, 1):
            for sy in (-1, 1):
                # extent of the quadrant toward the (sx, sy) neighbour; zero beyond the slider's edge
                ddx = np.concatenate([[0.0], dx]) if sx < 0 else np.concatenate([dx, [0.0]])
                ddy = np.concatenate([[0.0], dy]) if sy < 0 else np.concatenate([dy, [0.0]])
                DX, DY = np.meshgrid(ddx, ddy, indexing="ij")
                qx.append(self.X + sx * DX / 4)
                qy.append(self.Y + sy * DY / 4)
                qa.append(DX * DY / 4)
        qx, qy, qa = np.stack(qx), np.stack(qy), np.stack(qa)
        self._quad = SurfaceSamples(d, qx, qy)
        self._quad_area = qa
        # nodal clearance: attitude at the node plus the highest surface touching it
        qrec = d.recess(qx, qy)
        qrec = np.where(qa > 0, qrec, np.inf)
        node_recess = qrec.min(axis=0)
        self._node = SurfaceSamples(d, self.X, self.Y, recess=node_recess)
        self.unknown = np.zeros((nx, ny), bool)
        self.unknown[1:-1, 1:-1] = True

    def _build_pattern(self) -> None:
        """CSC pattern of the interior Jacobian and the sparse map that sums the face entries into its values."""
        nx, ny = self.shape
        n_all = nx * ny
        number = -np.ones(n_all, int)
        number[self.unknown.ravel()] = np.arange(int(self.unknown.sum()))
        self.n_unknowns = int(self.unknown.sum())
        self.number = number
        f = self.faces
        ra, rb = number[f.a], number[f.b]
        # entries: (a,a) (a,b) (b,a) (b,b) for each face, then the diagonal
        rows = np.concatenate([ra, ra, rb, rb, np.arange(self.n_unknowns)])
        cols = np.concatenate([ra, rb, ra, rb, np.arange(self.n_unknowns)])
        valid = (rows >= 0) & (cols >= 0)
        n = self.n_unknowns
        keys = np.where(valid, cols * n + rows, -1)  # column-major: CSC order
        uniq, slot = np.unique(keys[valid], return_inverse=True)
        self._indices = (uniq % n).astype(np.int32)
        counts = np.bincount((uniq // n).astype(int), minlength=n)
        self._indptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int32)
        # entry k of (jaa, jab, -jaa, -jab, diag) adds to the CSC value slot[k]: as one sparse map of
        # u = (jaa, jab, diag), a row per slot holding its entries in the order of k, so _assembly @ u sums
        # every slot in the same order (the same floating-point additions) as a scatter-add of the entries
        m = f.a.size
        column = np.concatenate([np.arange(2 * m), np.arange(2 * m), 2 * m + np.arange(n)])[valid]
        sign = np.concatenate([np.ones(2 * m), -np.ones(2 * m), np.ones(n)])[valid]
        order = np.argsort(slot, kind="stable")
        starts = np.concatenate([[0], np.cumsum(np.bincount(slot, minlength=len(uniq)))])
        self._assembly = sp.csr_matrix((sign[order], column[order], starts), shape=(len(uniq), 2 * m + n))
        self._ordering = None   # the LU's fill-reducing order of this pattern, made by the first factorize

    def factorize(self, J: sp.csc_matrix) -> "OrderedLU":
        """Sparse LU (SuperLU) of a Jacobian from ``residual_jacobian`` (this grid's fixed pattern).

        The fill-reducing order depends on the pattern only, so it is computed once per grid (minimum
        degree on J^T + J, as ``permc_spec="MMD_AT_PLUS_A"`` does at every call) and every later
        factorization gets J symmetrically permuted into it, with SuperLU's ``NATURAL`` order and
        symmetric-mode (diagonal) pivoting: the same fill and factors to round-off, a quarter less time
        at the 101 x 81 grid (the ordering was that part of each call).
        """
        if self._ordering is None:
            self._ordering = _FillOrder(J)
        return self._ordering.factorize(J)

    def _check_face_layout(self) -> None:
        """The half-face order divergence relies on (x half-faces (i, m, s) from node (i, m + s) to
        (i + 1, m + s), then y half-faces (m, j, s) from (m + s, j) to (m + s, j + 1), C order)."""
        nx, ny = self.shape
        idx = np.arange(nx * ny).reshape(nx, ny)
        I, M, S = np.meshgrid(np.arange(nx - 1), np.arange(ny - 1), np.arange(2), indexing="ij")
        xa, xb = idx[I, M + S].ravel(), idx[I + 1, M + S].ravel()
        ya, yb = idx[I + S, M].ravel(), idx[I + S, M + 1].ravel()
        if not (np.array_equal(self.faces.a, np.concatenate([xa, ya]))
                and np.array_equal(self.faces.b, np.concatenate([xb, yb]))):
            raise RuntimeError("half-face order differs from the one AirBearing.divergence assumes")
        self._n_xfaces = xa.size

    def divergence(self, J: np.ndarray) -> np.ndarray:
        """Net outflow of the half-face fluxes J at every node (nx, ny): the sum over the faces of J (out of
        the face's minus node) and -J (into its plus node), by slices of the face layout instead of scatters."""
        nx, ny = self.shape
        n1 = self._n_xfaces
        Jx = J[:n1].reshape(nx - 1, ny - 1, 2)
        Jy = J[n1:].reshape(nx - 1, ny - 1, 2)
        out = np.zeros((nx, ny))
        gx = np.empty((nx - 1, ny))          # full x-faces: node (i, j) to (i + 1, j), both halves
        gx[:, :-1] = Jx[:, :, 0]
        gx[:, -1] = 0.0
        gx[:, 1:] += Jx[:, :, 1]
        out[:-1] += gx
        out[1:] -= gx
        gy = np.empty((nx, ny - 1))          # full y-faces: node (i, j) to (i, j + 1)
        gy[:-1] = Jy[:, :, 0]
        gy[-1] = 0.0
        gy[1:] += Jy[:, :, 1]
        out[:, :-1] += gy
        out[:, 1:] -= gy
        return out

    def face_film(self, H_face: np.ndarray) -> FaceFilm:
        """The half-face factors of the film spacing H_face (FaceFilm) for residual_jacobian.

        |F| = |Lambda_n w| H and max(-F, 0) = max(-Lambda_n w, 0) H exactly (H > 0), from factors of the grid.
        """
        f = self.faces
        H = np.asarray(H_face, float)
        if self._abs_lam_w is None:
            self._abs_lam_w, self._neg_lam_w = np.abs(f.lam_w), np.maximum(-f.lam_w, 0.0)
            self._G_factor = (6.0 / self.D0) * f.w_over_d
        HH = H * H
        if self.flow_factor.rate is not None:
            G, H3wd = HH * self._G_factor, None
        else:
            G, H3wd = None, HH * H * f.w_over_d
        return FaceFilm(H, f.lam_w * H, self._abs_lam_w * H, self._neg_lam_w * H, self.D0 * H, H3wd, G)

    # ------------------------------------------------------------------ spacing
    def spacing_fields(self, attitude: Attitude):
        """(H at half-faces, cell-average H on nodes, nodal clearance h in m) for an attitude."""
        hf = self.faces.surf.spacing(attitude)
        hq = self._quad.spacing(attitude)
        hn = self._node.spacing(attitude)
        if np.any(hf <= 0) or np.any((hq <= 0) & (self._quad_area > 0)):
            k = int(np.argmin(hf))
            raise SpacingError(
                f"the slider touches the disk at attitude h = {attitude.flying_height:.4g} m, "
                f"pitch = {attitude.pitch:.4g} rad, roll = {attitude.roll:.4g} rad: spacing "
                f"{hf[k]:.3g} m at (x, y) = ({self.faces.surf.x[k]:.4g}, {self.faces.surf.y[k]:.4g}) m; "
                "raise the flying height or reduce pitch/roll (contact forces come with the transient bearing)")
        H_cell = (hq * self._quad_area).sum(axis=0) / self.area / self.h_m
        return hf / self.h_m, H_cell, hn

    # ------------------------------------------------------------------ residual
    def residual_jacobian(self, P: np.ndarray, H_face, H_cell: np.ndarray,
                          time_term: TimeTerm | None = None, jacobian: bool = True, spacing_derivative: bool = False):
        """Residual on the unknown nodes and the CSC Jacobian dR/dP there (P over all nodes, flat); with
        ``spacing_derivative`` also dJ/dH at every half-face (residual_spacing_derivative) from the same
        flow-factor and scheme evaluations: (R, J, dJ/dH).

        ``H_face`` is the half-face spacing, or its FaceFilm (face_film) when several residuals share
        one spacing. The fluxes are those of the module docstring; without the Jacobian and with a
        flow factor that has a ``rate`` q(D), Gamma w/d = q(D_0 P_f H) G (FaceFilm.G), equal to
        Q P_f H^3 w/d to rounding. The net outflow of each node is summed by slices of the half-face
        layout (divergence), not by scatters.
        """
        if spacing_derivative and not jacobian:
            raise ValueError("residual_jacobian: spacing_derivative needs jacobian=True (they share its evaluations)")
        f = self.faces
        film = H_face if isinstance(H_face, FaceFilm) else self.face_film(H_face)
        pa, pb = P.take(f.a), P.take(f.b)
        pf = 0.5 * (pa + pb)
        Dk = film.D0H * pf
        rate = self.flow_factor.rate
        if jacobian:             # Q and dQ/dD, A and dA/dx once, for the fluxes and their derivatives
            Q, dQ = self.flow_factor(Dk, True)
            H3 = film.H**3
            Dc = Q * pf * H3 * f.w_over_d
        elif rate is not None:
            Dc = rate(Dk) * film.G
        else:
            Dc = self.flow_factor(Dk, False)[0] * pf * film.H3wd
        xpe = film.abs_F / Dc
        if jacobian:
            A, dA = self._A(xpe, True)
        else:
            A = self._A_value(xpe)
        T = Dc * A
        T += film.neg_F
        diff = pa - pb
        J = film.F * pa          # F phi_a + T (phi_a - phi_b), in place
        J += T * diff
        R2 = self.divergence(J)[1:-1, 1:-1]
        if time_term is not None:
            shape = self.shape
            Pi = P.reshape(shape)[1:-1, 1:-1]
            Hi = np.asarray(H_cell).reshape(shape)[1:-1, 1:-1]
            hist = np.asarray(time_term.history).reshape(shape)[1:-1, 1:-1]
            R2 = R2 + time_term.sigma * self.area_nd[1:-1, 1:-1] * (time_term.alpha * Hi * Pi - hist)
        R = R2.ravel()
        if not jacobian:
            return R, None
        dT_dD = A - xpe * dA
        dgamma = H3 * (Q + pf * dQ * film.D0H)
        dD_half = 0.5 * dgamma * f.w_over_d
        cross = diff * dT_dD * dD_half
        jaa = film.F + T + cross
        jab = -T + cross
        diag = np.zeros(self.n_unknowns)
        if time_term is not None:
            diag = time_term.sigma * time_term.alpha * (self.area_nd * H_cell.reshape(self.shape))[self.unknown]
        data = self._assembly @ np.concatenate([jaa, jab, diag])
        Jm = sp.csc_matrix((data, self._indices, self._indptr), shape=(self.n_unknowns, self.n_unknowns))
        if not spacing_derivative:
            return R, Jm
        # dJ/dH = Lambda w P_a + (P_a - P_b) dT/dH, T = Gamma A(|F| / Gamma) + max(-F, 0), F = Lambda w H,
        # Gamma = Q(D_0 P_f H) P_f H^3 w/d
        dD_dH = pf * (3.0 * film.H**2 * Q + H3 * dQ * self.D0 * pf) * f.w_over_d
        dT_dH = dT_dD * dD_dH + dA * np.sign(film.F) * f.lam_w - f.lam_w * (film.F < 0)
        return R, Jm, f.lam_w * pa + diff * dT_dH

    # ------------------------------------------------------------------ Newton
    def solve(self, attitude: Attitude, P0: np.ndarray | None = None, time_term: TimeTerm | None = None,
              tol: float = 1e-9, max_iter: int = 60) -> PressureSolution:
        """Pressure for a prescribed attitude (warm-started from ``P0`` or the last solution)."""
        t0 = time.perf_counter()
        H_face, H_cell, h_node = self.spacing_fields(attitude)
        if P0 is None:
            P0 = self.last_solution.P if self.last_solution is not None else None
        P = np.ones(self.shape) if P0 is None else np.array(P0, float).reshape(self.shape)
        P = P.ravel()
        P[~self.unknown.ravel()] = 1.0
        mask = self.unknown.ravel()
        R, Jm = self.residual_jacobian(P, H_face, H_cell, time_term)
        rnorm = np.linalg.norm(R)
        for it in range(1, max_iter + 1):
            lu = self.factorize(Jm)
            dP = lu.solve(-R)
            if not np.all(np.isfinite(dP)):
                raise ConvergenceError("Newton step is not finite: the Jacobian is singular for this attitude")
            Pu = P[mask]
            self._lu = lu
            if np.max(np.abs(dP)) < tol * max(1.0, float(np.max(Pu))):
                P[mask] = Pu + dP  # converged: the remaining correction is below tol
                break
            neg = dP < 0
            step = 1.0
            if np.any(neg):  # keep P above a tenth of its current value
                step = min(1.0, float(np.min(0.9 * Pu[neg] / -dP[neg])))
            accepted = False
            for _ in range(12):  # backtracking on the residual norm (residual only, no Jacobian)
                trial = P.copy()
                trial[mask] = Pu + step * dP
                R_new, _ = self.residual_jacobian(trial, H_face, H_cell, time_term, jacobian=False)
                rn = np.linalg.norm(R_new)
                if rn < (1.0 - 1e-4 * step) * rnorm:
                    accepted = True
                    break
                step *= 0.5
            if not accepted and np.max(np.abs(dP)) < 1e-6 * max(1.0, float(np.max(Pu))):
                P[mask] = Pu + dP  # residual at round-off level: the full step is the converged state
                break
            P, rnorm = trial, rn
            R, Jm = self.residual_jacobian(P, H_face, H_cell, time_term)
            if not accepted and step < 1e-3:
                raise ConvergenceError(
                    f"Newton line search stalled at iteration {it} (residual {rnorm:.3e}); "
                    "the attitude may be too far from a flying state, or refine the grid")
        else:
            raise ConvergenceError(f"Newton did not converge in {max_iter} iterations (last residual {rnorm:.3e})")
        P = P.reshape(self.shape)
        loads = self._loads(P, h_node)
        sol = PressureSolution(attitude, P, H_cell, loads, self.grid, self.conditions.ambient_pressure, it,
                               time.perf_counter() - t0, self.h_m)
        self.last_solution = sol
        self._lu_solution = sol
        return sol

    def residual_spacing_derivative(self, P: np.ndarray, H_face: np.ndarray) -> np.ndarray:
        """dJ/dH at every half-face (analytic), for J the face outflow at pressure P (flat, all nodes)."""
        return self.residual_jacobian(P, H_face, None, spacing_derivative=True)[2]

    def attitude_sensitivity(self, solution: PressureSolution) -> tuple[np.ndarray, np.ndarray]:
        """dP/d(h, pitch, roll) (3, nx, ny; per m, rad, rad) and d(F, Mp, Mr)/d(h, pitch, roll) (3x3).

        Direct sensitivity of the converged (steady) discrete system: J dP/da = -dR/da, with
        dR/da from the analytic dJ/dH and dH/da = (1, L - x, y - W/2)/h_m at the half-faces; one
        back-substitution per attitude component with the factorization of the solve that
        produced ``solution`` (refactorized at ``solution`` if another solve came since).
        """
        H_face, H_cell, _ = self.spacing_fields(solution.attitude)
        P = solution.P.ravel()
        dJdH = self.residual_spacing_derivative(P, H_face)
        if self._lu_solution is not solution:  # the kept factorization belongs to another state
            _, Jm = self.residual_jacobian(P, H_face, H_cell)
            self._lu = self.factorize(Jm)
            self._lu_solution = solution
        lu = self._lu
        dPda = np.zeros((3,) + self.shape)
        dload = np.empty((3, 3))
        for k, sens in enumerate(self.faces.surf.sensitivities()):
            g = dJdH * sens / self.h_m
            dR = self.divergence(g)[1:-1, 1:-1].ravel()
            dPda[k][self.unknown] = lu.solve(-dR)
            dload[:, k] = self.load_sensitivity(dPda[k])
        return dPda, dload

    def cell_spacing_sensitivity(self) -> np.ndarray:
        """d(cell-average H)/d(h, pitch, roll) on the nodes, (3, nx, ny), per m, rad, rad."""
        return np.stack([(s * self._quad_area).sum(axis=0) / self.area / self.h_m
                         for s in self._quad.sensitivities()])

    def min_clearance(self, attitude: Attitude) -> float:
        """Minimum spacing over the ABS (m) at ``attitude`` (geometry only, no pressure solve)."""
        return float(self._node.spacing(attitude).min())

    def min_clearance_location(self, attitude: Attitude) -> tuple[float, float]:
        """(x, y) (m) of the minimum spacing at ``attitude``."""
        k = np.unravel_index(np.argmin(self._node.spacing(attitude)), self.shape)
        return float(self.X[k]), float(self.Y[k])

    def factorization(self) -> "OrderedLU | None":
        """The LU factorization (``factorize``) of the Jacobian from the last Newton iteration of the last
        solve (or None); it belongs to ``last_solution`` (to round-off of the final update)."""
        return self._lu

    # ------------------------------------------------------------------ loads
    def _loads(self, P: np.ndarray, h_node: np.ndarray) -> BearingLoads:
        pa = self.conditions.ambient_pressure
        gauge = (P - 1.0) * pa
        F, Mp, Mr, Fp, Fn = integrate(gauge, self.area, self.arm_pitch, self.arm_roll)
        kp = np.unravel_index(np.argmax(P), P.shape)
        kh = np.unravel_index(np.argmin(h_node), h_node.shape)
        return BearingLoads(F, Mp, Mr, Fp, Fn, float(P[kp] * pa), (float(self.X[kp]), float(self.Y[kp])),
                            float(h_node[kh]), (float(self.X[kh]), float(self.Y[kh])))

    def load_sensitivity(self, field_nodes: np.ndarray) -> np.ndarray:
        """d(F, Mp, Mr)/dP for a nodal perturbation field dP (nx, ny) -> (3,) (N, N m, N m)."""
        g = field_nodes * self.conditions.ambient_pressure * self.area
        return np.array([g.sum(), (g * self.arm_pitch).sum(), (g * self.arm_roll).sum()])


def solve_pressure(design: SliderDesign, conditions: OperatingConditions, attitude: Attitude,
                   grid: tuple[int, int] | Grid = DEFAULT_GRID, slip: str = DEFAULT_FLOW_FACTOR,
                   scheme: str = "exponential") -> PressureSolution:
    """Pressure field and loads of ``design`` flying at a prescribed ``attitude``."""
    return AirBearing(design, conditions, grid=grid, slip=slip, scheme=scheme).solve(attitude)

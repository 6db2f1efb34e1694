"""Head-disk interface forces: asperity contact, intermolecular force and air shear, integrated over the ABS.

All pressures act on the slider, positive pushing it away from the disk (docs/interface.md), and
are integrated like the air pressure into (F, Mp, Mr) about the trailing-edge centre:

    F = int p dA,   Mp = int p (L - x) dA,   Mr = int p (y - W/2) dA.

**Asperity contact** (Greenwood and Williamson 1966, "Contact of nominally flat surfaces",
Proc. R. Soc. A 295, 300-319; the form used for the HDI by Yu et al. 2006 and CML Air). The
composite rough surface carries ``density`` eta asperities per m^2 with summits of radius R whose
heights are Gaussian with standard deviation sigma about a mean asperity plane lying ``offset``
above the mean surface plane. At a local mean-plane spacing h the separation from the asperity
plane is d = h - offset, and elastic (Hertz) asperities give

    p_c(h) = (4/3) eta E' sqrt(R) sigma^(3/2) F_{3/2}(d / sigma),
    F_n(t) = int_t^inf (s - t)^n phi(s) ds,   phi the standard normal density,

with E' the composite modulus, 1/E' = (1 - nu_1^2)/E_1 + (1 - nu_2^2)/E_2. F_n has the closed form
F_n(t) = Gamma(n + 1) exp(-t^2/4) D_{-n-1}(t) / sqrt(2 pi) in the parabolic cylinder function D
(scipy.special.pbdv), used for -10 <= t < 8 through a table: ln F_n at 9001 points, interpolated by
cubic Hermite polynomials with the exact slope d ln F_n/dt = -n F_{n-1}/F_n (dF_n/dt = -n F_{n-1}).
The table agrees with quadrature to 4e-9 relative. Its largest error is near t = 5.8, where pbdv
changes method and its node values and slopes are not quite consistent. Against pbdv the table
agrees to 3e-10 elsewhere and to 1e-13 on [-5, 3]. Per point it is 30 times faster than pbdv,
which took 3.5 % of a landing's wall time. Below t = -10 (the slider pressed into the
roughness by more than 10 sigma) the expansion F_n(t) = u^n (1 + C(n,2)/u^2 + 3 C(n,4)/u^4 +
15 C(n,6)/u^6), u = -t, is exact to 1e-9; above t = 8, F_{3/2} < 4e-17 and is taken as zero.
The contact pressure is finite, smooth and growing for zero and negative spacing, so contact
carries the load wherever the slider meets the disk. dp_c/dh = -(3/2)(4/3) eta E' sqrt(R)
sigma^(1/2) F_{1/2}(d/sigma) gives the contact stiffness. Friction: tau_c = mu_f p_c, along the
disk velocity.

Defaults are those of CML Air's partial-contact input (UC Berkeley Computer Mechanics Lab):
sigma = 0.5 nm, eta = 5e15 m^-2, R = 20 nm, E' = 111.59 GPa, friction coefficient 0.3; offset 0.

**Intermolecular force** (Hua, Liu, Yu, Zhou 2007 after Israelachvili; the Lennard-Jones
potential between two flat half-spaces):

    p_im(h) = -A / (6 pi h^3) + B / (45 pi h^9),      A = 1e-19 J (Hamaker), B = 1e-76 J m^6,

attractive (< 0) above the zero-force separation h_0 = (2B / (15A))^(1/6) (0.23 nm for the
defaults), repulsive below it. The repulsive wall grows as h^-9 and is singular at h = 0; at and
below h_0 the solid contact (above) takes over, so p_im is set to zero for h <= h_0, which keeps it
continuous, bounded (the strongest attraction is -A / (9 pi h_m^3) at h_m = (2B/(5A))^(1/6): -1.8e8 Pa at 0.27 nm)
and defined for zero and negative spacing.

**Air shear** on the slider from the film between the moving disk (velocity U) and the slider,

    tau = mu U / (h + 2 lambda) - (h / 2) grad p,       lambda = lambda_a p_a / p,

the Couette part with Burgdorfer's first-order slip and the exact Poiseuille wall shear (a
momentum balance, independent of the slip model). Tangential: it enters neither F nor the
moments about the trailing-edge centre (it acts in the ABS plane through the reference point).

Sums over the surface are written as element-wise products and reductions, not BLAS dot
products: a multithreaded BLAS on a loaded machine can take milliseconds to wake its threads.

The surface is sampled at the centres of the sub-cells of the finite-volume grid (each node's
cell split in four at the node, so an etch edge on a grid line never cuts a sub-cell and every
sub-cell sees one depth); only sub-cells whose recess is below ``depth_cutoff`` (the cavity
floor is microns away, where p_c = 0 and p_im < 1e-3 Pa) are kept for contact and intermolecular
forces; air shear uses every sub-cell.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.interpolate import CubicHermiteSpline
from scipy.special import pbdv

from .design import SliderDesign
from .operating import OperatingConditions
from .spacing import Attitude, SurfaceSamples, corner_arms

#: recess (m) beyond which a sub-cell reaches the disk only at large tilts: it joins the contact and
#: intermolecular sums when a bound of its spacing at the current attitude falls below this
DEPTH_CUTOFF = 0.5e-6
_T_ASYMPTOTIC = -10.0    # below: asymptotic series of F_n
_T_ZERO = 8.0            # above: F_3/2 < 4e-17, taken as zero
_TABLE_POINTS = 9001     # nodes of the ln F_n table on [_T_ASYMPTOTIC, _T_ZERO] (spacing 0.002)


class HdiParameterError(ValueError):
    """A non-physical contact or intermolecular parameter (the message names it)."""

    def __init__(self, message: str, parameter: str):
        super().__init__(message)
        self.parameter = parameter


def _check_positive(name: str, value: float, meaning: str, allow_zero: bool = False) -> None:
    ok = isinstance(value, (int, float, np.floating)) and math.isfinite(value) and (
        value >= 0 if allow_zero else value > 0)
    if not ok:
        bound = ">= 0" if allow_zero else "> 0"
        raise HdiParameterError(f"{name} = {value!r} is not physical; give {meaning}, {bound}", name)


def _binom(n: float, k: int) -> float:
    out = 1.0
    for i in range(k):
        out *= (n - i) / (i + 1)
    return out


def parabolic_cylinder_form(n: float, t: np.ndarray) -> np.ndarray:
    """F_n(t) = Gamma(n + 1) exp(-t^2/4) D_{-n-1}(t) / sqrt(2 pi) (module docstring), for n > -1."""
    d, _ = pbdv(-n - 1.0, t)
    return math.gamma(n + 1.0) / math.sqrt(2.0 * math.pi) * np.exp(-0.25 * t * t) * d


@lru_cache(maxsize=None)
def _log_moment_table(n: float) -> CubicHermiteSpline:
    """ln F_n on [_T_ASYMPTOTIC, _T_ZERO] as a cubic Hermite spline through _TABLE_POINTS nodes, with the exact
    slope d ln F_n / dt = -n F_{n-1} / F_n (module docstring)."""
    t = np.linspace(_T_ASYMPTOTIC, _T_ZERO, _TABLE_POINTS)
    f = parabolic_cylinder_form(n, t)
    return CubicHermiteSpline(t, np.log(f), -n * parabolic_cylinder_form(n - 1.0, t) / f)


def gaussian_moment_integral(n: float, t: np.ndarray) -> np.ndarray:
    """F_n(t) = int_t^inf (s - t)^n phi(s) ds for the standard normal phi, n > 0 (module docstring)."""
    t = np.asarray(t, float)
    out = np.zeros(t.shape)
    mid = (t >= _T_ASYMPTOTIC) & (t < _T_ZERO)
    if np.any(mid):
        out[mid] = np.exp(_log_moment_table(float(n))(t[mid]))
    low = t < _T_ASYMPTOTIC
    if np.any(low):
        u = -t[low]
        inv = 1.0 / (u * u)
        series = 1.0 + inv * (_binom(n, 2) + inv * (3.0 * _binom(n, 4) + inv * 15.0 * _binom(n, 6)))
        out[low] = u**n * series
    return out


@dataclass(frozen=True)
class GreenwoodWilliamson:
    """Elastic asperity contact (module docstring); SI units."""

    sigma: float = 0.5e-9            # asperity height standard deviation (m)
    density: float = 5e15            # asperities per m^2
    radius: float = 20e-9            # asperity summit radius (m)
    modulus: float = 111.59e9        # composite elastic modulus E' (Pa)
    offset: float = 0.0              # mean asperity plane above the mean surface plane (m)
    friction: float = 0.3            # Coulomb friction coefficient of the asperity contacts

    def __post_init__(self):
        _check_positive("contact.sigma", self.sigma, "the asperity height standard deviation in m")
        _check_positive("contact.density", self.density, "the number of asperities per m^2")
        _check_positive("contact.radius", self.radius, "the asperity summit radius in m")
        _check_positive("contact.modulus", self.modulus, "the composite elastic modulus E' in Pa")
        _check_positive("contact.friction", self.friction, "the asperity friction coefficient", allow_zero=True)
        if not math.isfinite(self.offset):
            raise HdiParameterError(f"contact.offset = {self.offset!r} must be a finite distance in m",
                                    "contact.offset")

    @property
    def scale(self) -> float:
        """(4/3) eta E' sqrt(R) sigma^(3/2) (Pa)."""
        return 4.0 / 3.0 * self.density * self.modulus * math.sqrt(self.radius) * self.sigma**1.5

    @property
    def onset(self) -> float:
        """Spacing (m) above which p_c is exactly zero: offset + 8 sigma."""
        return self.offset + _T_ZERO * self.sigma

    def pressure(self, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(p_c, dp_c/dh) at mean-plane spacings h (m); Pa and Pa/m."""
        t = (np.asarray(h, float) - self.offset) / self.sigma
        p = self.scale * gaussian_moment_integral(1.5, t)
        dp = -1.5 * self.scale / self.sigma * gaussian_moment_integral(0.5, t)
        return p, dp


@dataclass(frozen=True)
class Intermolecular:
    """Lennard-Jones film pressure between flat surfaces (module docstring); SI units."""

    A: float = 1e-19                 # Hamaker constant (J)
    B: float = 1e-76                 # repulsion constant (J m^6)

    def __post_init__(self):
        _check_positive("intermolecular.A", self.A, "the Hamaker constant in J", allow_zero=True)
        _check_positive("intermolecular.B", self.B, "the repulsion constant in J m^6")

    @property
    def zero_force_spacing(self) -> float:
        """h_0 where p_im = 0 (m)."""
        return (2.0 * self.B / (15.0 * self.A)) ** (1.0 / 6.0) if self.A > 0 else 0.0

    def pressure(self, h: np.ndarray, derivative: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
        """(p_im, dp_im/dh) at spacings h (m); zero at and below h_0; dp_im/dh None unless ``derivative``."""
        h = np.asarray(h, float)
        floor = max(self.zero_force_spacing, 1e-12)
        on = None if h.size and h.min() > floor else h > floor   # None: the flying film, every sample attracts
        hh = h if on is None else h[on]
        h3 = hh * hh * hh
        h9 = h3 * h3 * h3
        p_on = (-self.A / (6.0 * math.pi)) / h3 + (self.B / (45.0 * math.pi)) / h9
        dp_on = (self.A / (2.0 * math.pi)) / (h3 * hh) - (self.B / (5.0 * math.pi)) / (h9 * hh) if derivative else None
        if on is None:
            return p_on, dp_on
        p = np.zeros(h.shape)
        p[on] = p_on
        dp = None
        if derivative:
            dp = np.zeros(h.shape)
            dp[on] = dp_on
        return p, dp


@dataclass(frozen=True)
class HdiLoads:
    """Integrated HDI loads (SI): each (F, Mp, Mr) about the trailing-edge centre."""

    contact: np.ndarray
    intermolecular: np.ndarray
    contact_friction: float        # magnitude of the asperity friction force (N)
    contact_area: float            # nominal area of the sub-cells in contact, p_c > 0 (m^2)
    stiffness: np.ndarray          # 3x3, -d(contact + intermolecular)/d(h, pitch, roll)

    @property
    def total(self) -> np.ndarray:
        return self.contact + self.intermolecular


def subcell_samples(x: np.ndarray, y: np.ndarray):
    """Sub-cell centres, areas and owning nodes of a tensor grid (module docstring).

    Returns (xc, yc, area, ix, iy): 1-D centres (2(nx-1),), (2(ny-1),), the 2-D areas and the
    node index owning each sub-interval along x and y.
    """
    def axis(v):
        mids = 0.5 * (v[1:] + v[:-1])
        edges = np.empty(2 * len(v) - 1)
        edges[0::2] = v
        edges[1::2] = mids
        k = np.arange(len(edges) - 1)
        return 0.5 * (edges[1:] + edges[:-1]), np.diff(edges), (k + 1) // 2

    xc, wx, ix = axis(np.asarray(x, float))
    yc, wy, iy = axis(np.asarray(y, float))
    return xc, yc, np.outer(wx, wy), ix, iy


class SubCells:
    """The sub-cells of a tensor finite-volume grid as surface samples (module docstring).

    ``samples`` (SurfaceSamples, flat), ``area`` (m^2), ``owner`` (flat node index i * ny + j of
    the node whose cell contains the sub-cell), ``node_area`` (the cell areas, m^2, flat) and the
    nodal clearance samples ``nodes`` (each node with the highest surface touching it).
    """

    def __init__(self, design: SliderDesign, x: np.ndarray, y: np.ndarray):
        x, y = np.asarray(x, float), np.asarray(y, float)
        xc, yc, area, ix, iy = subcell_samples(x, y)
        X, Y = np.meshgrid(xc, yc, indexing="ij")
        self.samples = SurfaceSamples(design, X.ravel(), Y.ravel())
        self.area = area.ravel()
        self.owner = (ix[:, None] * len(y) + iy[None, :]).ravel()
        n_nodes = len(x) * len(y)
        self.node_area = np.bincount(self.owner, weights=self.area, minlength=n_nodes)
        recess = self.samples.static - design.profile(self.samples.x, self.samples.y)
        node_recess = np.full(n_nodes, np.inf)
        np.minimum.at(node_recess, self.owner, recess)
        NX, NY = np.meshgrid(x, y, indexing="ij")
        self.nodes = SurfaceSamples(design, NX.ravel(), NY.ravel(), recess=node_recess)
        self.shape = (len(x), len(y))
        self.x, self.y = x, y

    def cell_sum(self, values: np.ndarray) -> np.ndarray:
        """Integral over each node's cell of a sub-cell field, sum of values dA (flat, per node)."""
        return np.bincount(self.owner, weights=values * self.area, minlength=self.node_area.size)

    def cell_average(self, values: np.ndarray) -> np.ndarray:
        """Area average over each node's cell of a sub-cell field (flat, per node)."""
        return self.cell_sum(values) / self.node_area


class HdiModel:
    """Contact, intermolecular and air-shear forces of one design on one grid (module docstring)."""

    def __init__(self, design: SliderDesign, cells: SubCells,
                 contact: GreenwoodWilliamson = GreenwoodWilliamson(),
                 intermolecular: Intermolecular = Intermolecular(), depth_cutoff: float = DEPTH_CUTOFF):
        self.design, self.cells, self.contact, self.intermolecular = design, cells, contact, intermolecular
        allc = cells.samples
        near = np.flatnonzero(allc.static < depth_cutoff)
        self._near = SurfaceSamples(design, allc.x[near], allc.y[near])
        self._near_area = cells.area[near]
        self._arms = np.stack(self._near.sensitivities())            # (3, n): 1, L - x, y - W/2
        self._arms_area = self._arms * self._near_area                # (3, n): the load weights of a pressure
        # recessed sub-cells reach the disk only at large tilts (a corner landing after a lift-off):
        # they join when a lower bound of their spacing, the lowest recess plus the attitude's plane at
        # the slider's lowest corner, falls below the cutoff
        self.depth_cutoff = depth_cutoff
        far = np.flatnonzero(allc.static >= depth_cutoff)
        self._far = SurfaceSamples(design, allc.x[far], allc.y[far])
        self._far_area = cells.area[far]
        self._far_arms = np.stack(self._far.sensitivities())
        self._far_lowest = float(self._far.static.min()) if far.size else math.inf
        self._corner_arms = corner_arms(design)
        self._velocity_for = None
        self._velocity = None
        self._gradient_weights = None

    def spacing(self, attitude: Attitude) -> np.ndarray:
        """Spacing (m) at the near-disk sub-cells."""
        return self._near.spacing(attitude)

    def min_clearance(self, attitude: Attitude) -> float:
        """Minimum nodal spacing over the ABS (m; < 0 where the slider would penetrate the disk's mean plane)."""
        return float(self.cells.nodes.spacing(attitude).min())

    def _samples(self, attitude: Attitude):
        """(spacing, arms, area, arms * area) of the sub-cells that can reach the disk at ``attitude``."""
        h = self._near.spacing(attitude)
        a = attitude.as_array()
        plane = min(float(c[0] * a[0] + c[1] * a[1] + c[2] * a[2]) for c in self._corner_arms)
        if self._far_lowest + plane >= self.depth_cutoff:
            return h, self._arms, self._near_area, self._arms_area
        hf = self._far.spacing(attitude)
        reach = np.flatnonzero(hf < self.depth_cutoff)
        arms = np.concatenate([self._arms, self._far_arms[:, reach]], axis=1)
        area = np.concatenate([self._near_area, self._far_area[reach]])
        return np.concatenate([h, hf[reach]]), arms, area, arms * area

    def loads(self, attitude: Attitude, stiffness: bool = False) -> HdiLoads:
        """Contact and intermolecular loads at ``attitude``; their 3x3 stiffness when asked."""
        h, arms, area, arms_area = self._samples(attitude)
        contact = np.zeros(3)
        friction = area_c = 0.0
        K = np.zeros((3, 3))
        # no sample below the contact onset (offset + 8 sigma, where p_c is exactly 0): no contact sums
        touching = np.flatnonzero(h < self.contact.onset) if h.size and h.min() < self.contact.onset else ()
        if len(touching):
            pc, dpc = self.contact.pressure(h[touching])
            w = pc * area[touching]
            contact = (arms[:, touching] * w).sum(axis=1)
            friction = self.contact.friction * float(w.sum())
            area_c = float(area[touching][pc > 0].sum())
            if stiffness:
                a = arms[:, touching]
                K -= np.einsum("in,jn,n->ij", a, a, dpc * area[touching])
        pim, dpim = self.intermolecular.pressure(h, derivative=stiffness)
        inter = (arms_area * pim).sum(axis=1)
        if stiffness:
            K -= np.einsum("in,jn,n->ij", arms, arms, dpim * area)
        return HdiLoads(contact, inter, friction, area_c, K)

    def air_shear(self, attitude: Attitude, pressure: np.ndarray, conditions: OperatingConditions,
                  film_floor: float = 0.0) -> np.ndarray:
        """(F_x, F_y) (N) of the air shear on the slider for a nodal pressure field (Pa, (nx, ny)).

        Spacings below ``film_floor`` (contact) are raised to it, as in the Reynolds film. The Poiseuille
        part, -(1/2) sum_i (int_cell h dA)_i (grad p)_i, is taken by _poiseuille_weights where no spacing is
        floored (linear in the attitude and in p), by np.gradient of p otherwise.
        """
        d, cells = self.design, self.cells
        h = cells.samples.spacing(attitude)
        floored = h.min() < film_floor
        if floored:
            h = np.maximum(h, film_floor)
        if self._velocity_for != conditions:   # the disk velocity times the sub-cell area, kept per conditions
            ux, uy = conditions.disk_velocity(cells.samples.x, cells.samples.y, d.length, d.width)
            self._velocity = (ux * cells.area, uy * cells.area)
            self._velocity_for = conditions
        ux_area, uy_area = self._velocity
        p = np.asarray(pressure, float)
        pa = conditions.ambient_pressure
        two_lam = (2.0 * conditions.mean_free_path * pa) / np.maximum(p.ravel(), 1e-3 * pa)   # 2 lambda per node
        couette = conditions.viscosity / (h + two_lam[cells.owner])
        if floored:
            gx, gy = np.gradient(p.reshape(cells.shape), cells.x, cells.y)
            h_area = cells.cell_sum(h)   # int h dA per cell
            poiseuille = (float((h_area * gx.ravel()).sum()), float((h_area * gy.ravel()).sum()))
        else:
            a, flat = attitude.as_array(), p.ravel()
            poiseuille = tuple(float(((W[0] + a[0] * W[1] + a[1] * W[2] + a[2] * W[3]) * flat).sum())
                               for W in self._poiseuille_weights())
        return np.array([float((couette * ux_area).sum()) - 0.5 * poiseuille[0],
                         float((couette * uy_area).sum()) - 0.5 * poiseuille[1]])

    def _poiseuille_weights(self) -> tuple[np.ndarray, np.ndarray]:
        """(W_x, W_y), each (4, nx ny): sum_i (int_cell h dA)_i (grad p)_i = sum_k a_k (W_k . p),
        a = (1, h, pitch, roll).

        With the spacing unfloored, int_cell h dA = sum_k a_k B_k, B_k the cell sums of s_k dA over the sub-cells,
        s = (static spacing, 1, L - x, y - W/2); np.gradient is linear, grad_x p = D_x p along x and
        grad_y p = p D_y^T along y (D the 1-D operators, np.gradient of the identity), so
        sum_i B_i (D_x p)_i = (D_x^T B) . p and sum_i B_i (p D_y^T)_i = (B D_y) . p. Built once per model.
        """
        if self._gradient_weights is None:
            cells, s = self.cells, self.cells.samples
            D_x = np.gradient(np.eye(len(cells.x)), cells.x, axis=0)
            D_y = np.gradient(np.eye(len(cells.y)), cells.y, axis=0)
            B = [cells.cell_sum(f).reshape(cells.shape) for f in (s.static, *s.sensitivities())]
            self._gradient_weights = (np.stack([(D_x.T @ b).ravel() for b in B]),
                                      np.stack([(b @ D_y).ravel() for b in B]))
        return self._gradient_weights

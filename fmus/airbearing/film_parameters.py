"""FMU parameters shared by the bearings built on the Reynolds film: design, operating point, grid, slip, HDI.

The ReynoldsBearing and QuasiStaticBearing FMUs declare these rows in the same order, names, units
and defaults, so a host can move a parameter set from one bearing to the other unchanged.
"""
from __future__ import annotations

from ..fmi.variables import Var
from .reynolds import DEFAULT_FLOW_FACTOR, OperatingConditions
from .reynolds.dynamic import MIN_FILM
from .reynolds.hdi import GreenwoodWilliamson, Intermolecular

_GW, _IM, _OP = GreenwoodWilliamson(), Intermolecular(), OperatingConditions()


def film_parameter_vars(grid: tuple[int, int], grid_what: str = "Grid") -> tuple[Var, ...]:
    """Parameter rows (SI units) with the shipped defaults; ``grid`` the default (nx, ny) of the Reynolds grid."""
    return (
        Var("bearing.design", "parameter", None,
            "ABS design: a JSON file path, or empty for the shipped femto default", "", "String"),
        Var("operating.rpm", "parameter", "1", "Disk speed in revolutions per minute", _OP.rpm),
        Var("operating.radius", "parameter", "m", "Radial position of the slider centre", _OP.radius),
        Var("operating.skew", "parameter", "rad", "Skew angle, from the slider axis to the disk velocity", _OP.skew),
        Var("operating.ambient_pressure", "parameter", "Pa", "Ambient pressure", _OP.ambient_pressure),
        Var("operating.viscosity", "parameter", "Pa.s", "Air viscosity", _OP.viscosity),
        Var("operating.mean_free_path", "parameter", "m", "Mean free path of air at ambient pressure",
            _OP.mean_free_path),
        Var("grid.nx", "parameter", None, f"{grid_what} nodes along the slider length", grid[0], "Integer"),
        Var("grid.ny", "parameter", None, f"{grid_what} nodes across the slider width", grid[1], "Integer"),
        Var("bearing.slip", "parameter", None, "Flow factor: continuum, first-order, second-order or fukui-kaneko",
            DEFAULT_FLOW_FACTOR, "String"),
        Var("contact.sigma", "parameter", "m", "Asperity height standard deviation (Greenwood-Williamson)",
            _GW.sigma),
        Var("contact.density", "parameter", "1/m2", "Asperity density (areal)", _GW.density),
        Var("contact.radius", "parameter", "m", "Asperity summit radius", _GW.radius),
        Var("contact.modulus", "parameter", "Pa", "Composite elastic modulus E'", _GW.modulus),
        Var("contact.offset", "parameter", "m", "Mean asperity plane above the mean surface plane", _GW.offset),
        Var("contact.friction", "parameter", "1", "Asperity friction coefficient", _GW.friction),
        Var("intermolecular.A", "parameter", "J", "Hamaker constant of p = -A/(6 pi h^3) + B/(45 pi h^9)", _IM.A),
        Var("intermolecular.B", "parameter", "J.m6", "Repulsion constant B of p = -A/(6 pi h^3) + B/(45 pi h^9)",
            _IM.B),
        Var("film.min_spacing", "parameter", "m", "Floor of the Reynolds film spacing in contact", MIN_FILM),
    )

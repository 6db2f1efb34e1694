"""FMU parameters shared by the bearings built on the Reynolds film: design, operating point, grid, slip, HDI.

The ReynoldsBearing and QuasiStaticBearing FMUs declare these rows in the same order, names, units
and defaults, so a host can move a parameter set from one bearing to the other unchanged, and read
them back into model objects with the functions below (each raises a ValueError naming the variable).
"""
from __future__ import annotations

import json

from ..fmi.variables import Var
from .reynolds import DEFAULT_FLOW_FACTOR, OperatingConditions, OperatingError, load_design
from .reynolds.reynolds import SCHEMES
from .reynolds.design import DesignError, SliderDesign
from .reynolds.dynamic import MIN_FILM
from .reynolds.flow_factor import FlowFactor, FlowFactorError, get_flow_factor
from .reynolds.hdi import GreenwoodWilliamson, HdiParameterError, Intermolecular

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
        Var("grid.scheme", "parameter", None,
            "Convection scheme of the finite volumes: exponential (exact for 1-D constant coefficients) or power-law "
            "(Patankar's fit of it, a quarter less time per residual)", SCHEMES[0], "String"),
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


def film_design(values: dict, default: SliderDesign) -> SliderDesign:
    """The design ``bearing.design`` names: a JSON file, or ``default`` when empty."""
    path = values["bearing.design"]
    if not path:
        return default
    try:
        return load_design(path)
    except FileNotFoundError:
        raise ValueError(f"bearing.design = {path!r}: no such file; give the path of a design JSON "
                         "or leave it empty for the shipped default") from None
    except (DesignError, OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"bearing.design = {path!r}: {exc}") from None


def film_conditions(values: dict) -> OperatingConditions:
    """The operating point of the ``operating.*`` parameters."""
    try:
        return OperatingConditions(rpm=float(values["operating.rpm"]), radius=float(values["operating.radius"]),
                                   skew=float(values["operating.skew"]),
                                   ambient_pressure=float(values["operating.ambient_pressure"]),
                                   viscosity=float(values["operating.viscosity"]),
                                   mean_free_path=float(values["operating.mean_free_path"]))
    except OperatingError as exc:
        raise ValueError(f"operating.{exc.quantity}: {exc}") from None


def film_slip(values: dict) -> FlowFactor:
    """The flow factor ``bearing.slip`` names."""
    try:
        return get_flow_factor(values["bearing.slip"])
    except FlowFactorError as exc:
        raise ValueError(f"bearing.slip = {values['bearing.slip']!r}: {exc}") from None


def film_scheme(values: dict) -> str:
    """The convection scheme ``grid.scheme`` names (reynolds.SCHEMES)."""
    scheme = values["grid.scheme"]
    if scheme not in SCHEMES:
        raise ValueError(f"grid.scheme = {scheme!r}: unknown convection scheme; choose one of {', '.join(SCHEMES)}")
    return scheme


def film_hdi(values: dict) -> tuple[GreenwoodWilliamson, Intermolecular]:
    """Asperity contact and intermolecular models of the ``contact.*`` and ``intermolecular.*`` parameters."""
    try:
        contact = GreenwoodWilliamson(values["contact.sigma"], values["contact.density"], values["contact.radius"],
                                      values["contact.modulus"], values["contact.offset"], values["contact.friction"])
        return contact, Intermolecular(values["intermolecular.A"], values["intermolecular.B"])
    except HdiParameterError as exc:
        raise ValueError(str(exc)) from None


def film_setup(values: dict, default: SliderDesign):
    """The steady bearing (quasistatic.BearingSetup) of these parameter values; a ValueError naming the variable."""
    from .quasistatic import BearingSetup   # here: the ReynoldsBearing FMU does not need the table's module

    film_slip(values)
    contact, intermolecular = film_hdi(values)
    return BearingSetup(film_design(values, default), film_conditions(values),
                        (int(values["grid.nx"]), int(values["grid.ny"])), values["bearing.slip"], contact,
                        intermolecular, float(values["film.min_spacing"]), film_scheme(values))

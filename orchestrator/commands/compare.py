"""``hddshock compare``: one shock case with several bearing models, overlaid, with where they deviate."""
from __future__ import annotations

import sys
from pathlib import Path


def register(subparsers) -> None:
    p = subparsers.add_parser("compare", help="run one case with several bearings and overlay the results",
                              description="Run one operational shock case with several bearing FMUs (built-in names "
                                          "or paths), overlay clearance, force, pitch and roll, and report where "
                                          "the decoupled models (linear, quasi-static) deviate from the dynamic "
                                          "Reynolds bearing.")
    p.add_argument("--bearings", default="linear,quasistatic,reynolds", metavar="A,B,...",
                   help="comma-separated bearings: linear, quasistatic, reynolds or paths of bearing FMUs "
                        "(default linear,quasistatic,reynolds)")
    p.add_argument("--case", default="I", help="I (rigid base, default), II (aluminum base) or III (with ramp)")
    p.add_argument("--structure", default=None, metavar="PATH.fmu", help="a structure FMU (default: ours)")
    p.add_argument("--t-end", type=float, default=5e-3, metavar="S", help="end time, s (default 5e-3)")
    p.add_argument("--dt", type=float, default=1e-6, metavar="S", help="communication step, s (default 1e-6)")
    p.add_argument("--threshold", type=float, default=0.10,
                   help="relative clearance deviation from the Reynolds run reported as deviating (default 0.10)")
    p.add_argument("--linear-defaults", action="store_true",
                   help="run the built-in linear bearing with its own default K and C instead of the Reynolds "
                        "bearing linearized at the case's static load")
    p.add_argument("--bearing-parameter", action="append", default=None, metavar="NAME=VALUE",
                   help="set a parameter on every bearing that has it, SI units, repeatable (e.g. grid.nx=161: the "
                        "Reynolds and quasi-static bearings, and the Reynolds bearing the linear one is linearized from)")
    p.add_argument("--out", default="comparison", metavar="DIR", help="output folder (default ./comparison)")
    p.set_defaults(func=handle)


def handle(args) -> int:
    from ..build import resolve_fmu
    from ..cases import select
    from ..compare import compare, parse_bearings
    from ..errors import UsageError
    from ..overrides import shared_parameters
    from ..run import RunSettings

    if args.case == "all":
        raise UsageError("--case all: compare runs one case; choose I, II or III")
    if not (0.0 < args.threshold < 10.0):
        raise UsageError(f"--threshold {args.threshold!r}: give a relative deviation such as 0.1 (10 %)")
    (case,) = select(args.case)
    settings = RunSettings(args.t_end, args.dt)
    bearings = parse_bearings(args.bearings)
    structure = resolve_fmu(args.structure or "structure", "--structure")
    parameters = shared_parameters(args.bearing_parameter, {b.label: b.fmu for b in bearings}, "--bearing-parameter")
    result = compare(case, bearings, structure, settings, Path(args.out),
                     linear_parameters=not args.linear_defaults, threshold=args.threshold,
                     bearing_parameters=parameters)
    for name, r in result["bearings"].items():
        if "min_clearance_m" in r:
            print(f"{name}: {r['status']}, clearance {r['min_clearance_m'] * 1e9:.2f}..{r['max_clearance_m'] * 1e9:.2f}"
                  f" nm, bearing force {r['min_bearing_force_N'] * 1e3:.2f}..{r['max_bearing_force_N'] * 1e3:.2f} mN,"
                  f" {r['wall_time_s']:.1f} s", file=sys.stdout)
        else:
            print(f"{name}: {r['status']}: {r['error']}", file=sys.stdout)
    print(f"comparison: {Path(args.out) / 'comparison.md'}", file=sys.stdout)
    return 0

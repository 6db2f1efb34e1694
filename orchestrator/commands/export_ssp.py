"""``hddshock export-ssp``: the coupled system as an SSP 1.0 package for other simulators."""
from __future__ import annotations

from pathlib import Path


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "export-ssp", help="write the coupled system (structure + bearing) as an SSP 1.0 package",
        description="Write SystemStructure.ssd, the two FMUs and their parameter values (.ssv) as an SSP 1.0 "
                    "package, runnable by any SSP master (libcosim, fmpy.ssp) and by `hddshock run --ssp`.")
    p.add_argument("--out", required=True, metavar="PACKAGE.ssp", help="the package to write")
    p.add_argument("--case", default="II", help="I, II or III (default II); III's ramp contact is a law of our "
                                                "master, applied by `hddshock run --ssp` only")
    p.add_argument("--bearing", default="linear", help="linear, or the path of a bearing FMU meeting docs/interface.md")
    p.add_argument("--structure", default=None, metavar="PATH.fmu", help="a structure FMU (default: ours)")
    p.add_argument("--t-end", type=float, default=5e-3, metavar="S", help="stop time of the default experiment, s")
    p.add_argument("--dt", type=float, default=1e-6, metavar="S", help="communication step, s (default 1e-6)")
    p.add_argument("--ramp-stiffness", type=float, default=1e5, metavar="N_PER_M", help="disk-ramp contact stiffness")
    p.add_argument("--ramp-clearance", type=float, default=180e-6, metavar="M", help="disk-ramp design clearance, m")
    p.add_argument("--bearing-parameter", action="append", default=None, metavar="NAME=VALUE",
                   help="a parameter value of the bearing FMU for the package, as for run (repeatable)")
    p.add_argument("--structure-parameter", action="append", default=None, metavar="NAME=VALUE",
                   help="a parameter value of the structure FMU for the package, as for run (repeatable)")
    p.set_defaults(func=handle)


def handle(args) -> int:
    from ..build import resolve_fmu
    from ..cases import select
    from ..errors import UsageError
    from ..overrides import fmu_parameters
    from ..ramp import RampContact
    from ..run import RunSettings, check_fmu
    from ..ssp import export_ssp

    if args.case == "all":
        raise UsageError("--case all: a package holds one case; choose I, II or III")
    case = select(args.case)[0]
    RunSettings(args.t_end, args.dt)  # validates --t-end and --dt
    RampContact(True, args.ramp_stiffness, args.ramp_clearance)
    if not args.out.endswith(".ssp"):
        raise UsageError(f"--out {args.out}: an SSP package's name ends in .ssp")
    bearing = resolve_fmu(args.bearing, "--bearing")
    structure = resolve_fmu(args.structure or "structure", "--structure")
    check_fmu(bearing, "bearing")
    check_fmu(structure, "structure")
    out = export_ssp(Path(args.out), structure, bearing, case, args.t_end, args.dt, args.ramp_stiffness,
                     args.ramp_clearance,
                     fmu_parameters(args.bearing_parameter, bearing, "bearing", "--bearing-parameter"),
                     fmu_parameters(args.structure_parameter, structure, "structure", "--structure-parameter"))
    print(f"case {case.name} ({case.description}), {bearing.name} + {structure.name} -> {out}")
    return 0

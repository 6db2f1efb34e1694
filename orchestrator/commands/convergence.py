"""``hddshock convergence``: the communication-step and tolerance study behind the run defaults."""
from __future__ import annotations

import json
import sys
from pathlib import Path


def register(subparsers) -> None:
    p = subparsers.add_parser("convergence", help="check that halving dt and tightening the tolerance change little",
                              description="Run a case at (dt, tol), (dt/2, tol) and (dt, tol/10) and report the "
                                          "relative change of every summary value.")
    p.add_argument("--case", default="all", help="I, II, III or all (default)")
    p.add_argument("--bearing", default="reynolds",
                   help="reynolds (default, as for run), quasistatic, linear, or the path of a bearing FMU")
    p.add_argument("--t-end", type=float, default=5e-3, metavar="S")
    p.add_argument("--dt", type=float, default=1e-6, metavar="S")
    p.add_argument("--tolerance", type=float, default=1e-6)
    p.add_argument("--out", default="results/convergence", metavar="DIR")
    p.set_defaults(func=handle)


def handle(args) -> int:
    from ..build import default_fmu, resolve_fmu
    from ..cases import select
    from ..convergence import study, worst_change
    from ..coupling import CouplingSettings
    from ..run import RunSettings, check_fmu

    bearing = resolve_fmu(args.bearing, "--bearing")
    structure = default_fmu("structure")
    check_fmu(bearing, "bearing")
    settings = RunSettings(args.t_end, args.dt, CouplingSettings(tolerance=args.tolerance))
    out = Path(args.out)
    results = {}
    for case in select(args.case):
        result = study(case, structure, bearing, settings, out / case.name)
        results[case.name] = result
        print(f"case {case.name}: largest relative change {worst_change(result) * 100:.2f} % "
              f"(half dt: {max(result['changes']['half_dt'].values()) * 100:.2f} %, "
              f"tolerance/10: {max(result['changes']['tight_tolerance'].values()) * 100:.2f} %)", file=sys.stdout)
    out.mkdir(parents=True, exist_ok=True)
    (out / "convergence.json").write_text(json.dumps(results, indent=2) + "\n")
    return 0

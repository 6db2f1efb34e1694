"""``hddshock convergence``: the communication-step and tolerance study behind the run defaults."""
from __future__ import annotations

from pathlib import Path


def register(subparsers) -> None:
    p = subparsers.add_parser("convergence",
                              help="check that halving dt and tightening the tolerances change little",
                              description="Run a case at (dt, tol, ctol), (dt/2, tol, ctol), (dt, tol/10, ctol) and "
                                          "(dt, tol, ctol/4), ctol the head-disk contact tolerance, and report the "
                                          "relative change of every summary value; with --bearing-grid also the "
                                          "base settings on a finer bearing grid.")
    p.add_argument("--case", default="all", help="I, II, III or all (default)")
    p.add_argument("--bearing", default="reynolds",
                   help="reynolds (default, as for run), quasistatic, linear, or the path of a bearing FMU")
    p.add_argument("--structure", default=None, metavar="PATH.fmu",
                   help="a structure FMU meeting docs/interface.md (default: ours)")
    p.add_argument("--t-end", type=float, default=5e-3, metavar="S")
    p.add_argument("--dt", type=float, default=1e-6, metavar="S")
    p.add_argument("--tolerance", type=float, default=1e-6)
    p.add_argument("--contact-tolerance", type=float, default=None, metavar="REL",
                   help="as for run (default 0.02); a quarter of it in the tight_contact run")
    p.add_argument("--bearing-grid", nargs=2, type=int, default=None, metavar=("NX", "NY"),
                   help="a fifth run, fine_grid, with the bearing's grid.nx, grid.ny set to NX, NY (e.g. 161 133 "
                        "against the Reynolds bearing's 101 x 81; over a grid of --bearing-parameter): the air "
                        "bearing's spatial convergence")
    p.add_argument("--bearing-parameter", action="append", default=None, metavar="NAME=VALUE",
                   help="set a parameter of the bearing FMU in every run, as for run (repeatable)")
    p.add_argument("--out", default="results/convergence", metavar="DIR")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="runs side by side in N worker processes (default: one per core, at most one per run)")
    p.add_argument("--reuse", action="store_true",
                   help="read a variant's completed run already in DIR/<case>/<variant>/ (same FMUs, step, "
                        "tolerance and end time) instead of running it again")
    p.add_argument("--checkpoint-every", type=int, default=0, metavar="N",
                   help="each run writes its checkpoint every N steps (hddshock run --resume continues it; "
                        "then --reuse)")
    p.set_defaults(func=handle)


def handle(args) -> int:
    from ..build import resolve_fmu
    from ..cases import select
    from ..convergence import CRITERION, VARIANTS, study, worst_change
    from ..coupling import CouplingSettings
    from ..errors import UsageError
    from ..overrides import fmu_parameters
    from ..run import RunSettings, check_fmu
    from ..workers import default_workers
    from .run import contact_tolerance_option

    bearing = resolve_fmu(args.bearing, "--bearing")
    structure = resolve_fmu(args.structure or "structure", "--structure")
    check_fmu(bearing, "bearing")
    check_fmu(structure, "structure")
    parameters = fmu_parameters(args.bearing_parameter, bearing, "bearing", "--bearing-parameter")
    grid = None
    if args.bearing_grid is not None:
        grid = tuple(args.bearing_grid)
        fmu_parameters([f"grid.nx={grid[0]}", f"grid.ny={grid[1]}"], bearing, "bearing", "--bearing-grid")
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers {args.workers}: give a positive number of processes (1: one run after the other)")
    if args.checkpoint_every < 0:
        raise UsageError(f"--checkpoint-every {args.checkpoint_every}: give a positive number of steps (0: none)")
    contact_tolerance = contact_tolerance_option(args.contact_tolerance)
    try:
        coupling = CouplingSettings(tolerance=args.tolerance, contact_tolerance=contact_tolerance)
    except ValueError as exc:
        raise UsageError(f"--tolerance: {exc}") from None
    settings = RunSettings(args.t_end, args.dt, coupling)
    cases = select(args.case)
    out = Path(args.out)
    n_runs = len(cases) * (len(VARIANTS) + (grid is not None))
    workers = args.workers if args.workers is not None else default_workers(n_runs)
    results = study(cases, structure, bearing, settings, out, workers, args.reuse, args.checkpoint_every,
                    bearing_grid=grid, bearing_parameters=parameters)
    failed = False
    for name, result in results.items():
        changes = result["changes"]
        parts = [f"{label}: {max(changes[v].values()) * 100:.2f} % to {result['compared_until_s'][v] * 1e3:.4g} ms"
                 for v, label in result["labels"].items() if v in changes]
        if not parts:
            print(f"case {name}: nothing to compare ({', '.join(f'{v} {s}' for v, s in result['status'].items())})")
            failed = True
            continue
        print(f"case {name}: largest relative change {worst_change(result) * 100:.2f} % ({', '.join(parts)})")
        over = sorted({q for c in changes.values() for q, v in c.items() if v >= CRITERION})
        if over:
            print(f"  over {CRITERION:.0%}: {', '.join(over)} (runs agree until "
                  f"{', '.join(f'{t * 1e3:.4g} ms' for t in result['agree_until_s'].values())}; convergence.md)")
        whole = result["whole_span_changes"]
        for q in sorted({q for c in whole.values() for q, v in c.items() if v >= CRITERION}):
            print(f"  {q}: judged up to where the runs last part "
                  f"({', '.join(f'{t * 1e3:.4g} ms' for t in result['parted_s'].values())}); over the whole span "
                  f"{', '.join(f'{c[q] * 100:.2f} %' for c in whole.values())} (convergence.md)")
        failed |= any(s != "completed" for s in result["status"].values())
    print(f"written: {out / 'convergence.json'}, {out / 'convergence.md'}")
    return 1 if failed else 0

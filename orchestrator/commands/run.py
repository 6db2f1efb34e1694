"""``hddshock run``: the paper's operational shock cases on the embedded default models."""
from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path


def register(subparsers) -> None:
    p = subparsers.add_parser("run", help="simulate the operational shock cases (the main job)",
                              description="Simulate the reference paper's operational shock cases with strong "
                                          "coupling of the structure and bearing FMUs.")
    p.add_argument("--case", default="all", help="I (rigid base), II (aluminum base), III (with ramp) or all (default)")
    p.add_argument("--bearing", default=None,
                   help="reynolds (default: the dynamic Reynolds air bearing), quasistatic (tabulated steady bearing), linear, or the path of a bearing FMU "
                        "meeting docs/interface.md")
    p.add_argument("--structure", default=None, metavar="PATH.fmu",
                   help="a structure FMU meeting docs/interface.md (default: ours)")
    p.add_argument("--t-end", type=float, default=None, metavar="S", help="end time, s (default 5e-3)")
    p.add_argument("--dt", type=float, default=None, metavar="S", help="communication step, s (default 1e-6)")
    p.add_argument("--coupling", choices=("strong", "loose"), default="strong")
    p.add_argument("--acceleration", choices=("aitken", "iqn-ils"), default="iqn-ils")
    p.add_argument("--tolerance", type=float, default=1e-6, help="relative interface residual (default 1e-6)")
    p.add_argument("--max-iterations", type=int, default=50)
    p.add_argument("--no-chord", action="store_true",
                   help="iterate every step with --acceleration alone, without the model chord for steps that start "
                        "far from their solution (docs/coupling.md)")
    p.add_argument("--contact-tolerance", type=float, default=None, metavar="REL",
                   help="error of a head-disk contact force over a sub-step, relative to the force (below the "
                        "preload: to the preload); the master halves until it is met (default 0.02; inf: contacts "
                        "taken by impact steps, unresolved; docs/coupling.md)")
    p.add_argument("--ramp-clearance", type=float, default=None, metavar="M", help="disk-ramp design clearance, m")
    p.add_argument("--ramp-stiffness", type=float, default=None, metavar="N_PER_M", help="disk-ramp contact stiffness")
    p.add_argument("--no-ramp", action="store_true", help="disable disk-ramp contact in every case")
    p.add_argument("--bearing-parameter", action="append", default=None, metavar="NAME=VALUE",
                   help="set a parameter of the bearing FMU, SI units, repeatable (e.g. grid.scheme=power-law, "
                        "grid.nx=161); checked against the FMU's model description before any run")
    p.add_argument("--structure-parameter", action="append", default=None, metavar="NAME=VALUE",
                   help="set a parameter of the structure FMU, SI units, repeatable (e.g. integrator.rho_infinity=0.9)")
    p.add_argument("--out", default="results", metavar="DIR", help="output folder (default ./results)")
    p.add_argument("--ssp", default=None, metavar="PACKAGE.ssp",
                   help="run an SSP package (hddshock export-ssp, or one you edited): its FMUs, parameters and "
                        "default experiment, with our strong coupling; --t-end/--dt/--ramp-* still override")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="cases run side by side in N worker processes (default: one per core, at most one per "
                        "case; 1: one after the other in this process)")
    p.add_argument("--checkpoint-every", type=int, default=None, metavar="N",
                   help="write DIR/<case>/checkpoint every N steps and at the end (for --resume)")
    p.add_argument("--resume", default=None, metavar="DIR",
                   help="continue the interrupted run checkpointed in DIR (a case folder); other options come "
                        "from the checkpoint")
    p.set_defaults(func=handle)


def handle(args) -> int:
    from ..build import resolve_fmu
    from ..cases import select
    from ..coupling import CouplingSettings
    from ..errors import UsageError
    from ..overrides import fmu_parameters
    from ..run import RunSettings, check_fmu
    from ..workers import default_workers, run_cases

    if args.checkpoint_every is not None and args.checkpoint_every < 1:
        raise UsageError(f"--checkpoint-every {args.checkpoint_every}: give a positive number of steps")
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers {args.workers}: give a positive number of processes (1: the cases one after "
                         "the other)")
    if args.resume:
        from ..checkpoint import resume_run

        if args.ssp or args.bearing_parameter or args.structure_parameter:
            raise UsageError("--resume continues a checkpointed run with its own FMUs, parameters and settings; "
                             "drop --ssp, --bearing-parameter and --structure-parameter")
        summary = resume_run(args.resume, checkpoint_every=args.checkpoint_every)
        _report(summary, Path(args.resume))
        return 0
    ssp = None
    if args.ssp:
        if args.case != "all" or args.bearing is not None or args.structure:
            raise UsageError(f"--ssp {args.ssp} runs the package's own case and FMUs; drop --case, --bearing "
                             "and --structure, or edit the package")
        from ..ssp import read_ssp

        ssp = read_ssp(args.ssp)
        if ssp.start_time != 0.0:
            raise UsageError(f"--ssp {args.ssp}: DefaultExperiment startTime is {ssp.start_time:g} s; runs start at "
                             "0 in static equilibrium (docs/interface.md): set startTime=\"0\"")
    run = ssp.run if ssp else {}
    t_end = _first(args.t_end, ssp.stop_time if ssp else None, 5e-3)
    dt = _first(args.dt, ssp.step_size if ssp else None, 1e-6)
    ramp_stiffness = _first(args.ramp_stiffness, float(run["rampStiffness"]) if "rampStiffness" in run else None, 1e5)
    ramp_clearance = _first(args.ramp_clearance, ssp.parameters["structure"].get("ramp.clearance") if ssp else None,
                            180e-6)
    cases = [ssp.case()] if ssp else select(args.case)
    if args.no_ramp:
        cases = [dataclasses.replace(case, ramp=False) for case in cases]
    try:
        coupling = CouplingSettings(args.coupling, args.acceleration, args.tolerance, args.max_iterations,
                                    chord_above=math.inf if args.no_chord else CouplingSettings.chord_above,
                                    contact_tolerance=contact_tolerance_option(args.contact_tolerance))
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    settings = RunSettings(t_end, dt, coupling, ramp_stiffness, ramp_clearance)
    from ..ramp import RampContact

    RampContact(True, ramp_stiffness, ramp_clearance)  # validate before any work
    if ssp:
        structure, bearing = ssp.fmus["structure"], ssp.fmus["bearing"]
        parameters = {"structure_parameters": {**ssp.master_parameters("structure"), "ramp.clearance": ramp_clearance},
                      "bearing_parameters": ssp.master_parameters("bearing")}
    else:
        bearing = resolve_fmu(args.bearing or "reynolds", "--bearing")
        structure = resolve_fmu(args.structure or "structure", "--structure")
        parameters = {"structure_parameters": {}, "bearing_parameters": {}}
    check_fmu(bearing, "bearing")
    check_fmu(structure, "structure")
    parameters["bearing_parameters"].update(
        fmu_parameters(args.bearing_parameter, bearing, "bearing", "--bearing-parameter"))
    parameters["structure_parameters"].update(
        fmu_parameters(args.structure_parameter, structure, "structure", "--structure-parameter"))
    from ..errors import RunError
    from ..study import write_study

    workers = args.workers if args.workers is not None else default_workers(len(cases))
    failures = []

    def finished(case, outcome) -> None:
        if isinstance(outcome, RunError):   # its results so far are written; the other cases go on
            failures.append(str(outcome))
        else:
            _report(outcome, Path(args.out) / case.name)

    run_cases(cases, structure, bearing, settings, Path(args.out), workers, on_finish=finished,
              checkpoint_every=args.checkpoint_every or 0, **parameters)
    report = write_study(Path(args.out), [case.name for case in cases])
    if report:
        print(f"report: {report} (figures in {report.parent / 'figures'})", file=sys.stdout)
    if failures:
        raise RunError("; ".join(failures))
    return 0


def contact_tolerance_option(value: float | None) -> float:
    """The ``--contact-tolerance`` of run and convergence: the default when not given; UsageError unless positive."""
    from ..coupling import CouplingSettings
    from ..errors import UsageError

    if value is None:
        return CouplingSettings.contact_tolerance
    if not value > 0.0:
        raise UsageError(f"--contact-tolerance {value!r}: give the relative error of a contact force over a sub-step, "
                         "a positive number (e.g. 0.02; inf: contacts taken by impact steps)")
    return value


def _first(*values):
    """The first value that is not None (an explicit option, then the package's, then the default)."""
    return next(v for v in values if v is not None)


def _report(summary: dict, folder: Path) -> None:
    contacts = summary.get("head_disk_contact_events", 0)
    impulse = f" ({summary['head_disk_contact_impulse_Ns'] * 1e6:.3g} uN s)" if contacts else ""
    print(f"case {summary['case']} ({summary['description']}): max disk displacement "
          f"{summary['max_disk_displacement_m'] * 1e6:.1f} um, clearance "
          f"{summary['min_clearance_m'] * 1e9:.2f}..{summary['max_clearance_m'] * 1e9:.1f} nm, "
          f"ramp contact {'yes' if summary['ramp_contact'] else 'no'}, head-disk contacts {contacts}{impulse}, "
          f"{summary['coupling']['mean_iterations']:.2f} iterations/step, {summary['wall_time_s']:.1f} s "
          f"-> {folder}", file=sys.stdout)
    for warning in summary.get("warnings", []):
        print(f"  warning: {warning}", file=sys.stdout)

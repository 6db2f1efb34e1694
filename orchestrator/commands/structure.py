"""``hddshock structure``: build the reduced structure model, list and draw the full model's modes.

    hddshock structure build [--variant aluminum|rigid] [--refine N] [--tol T] [--rtol R] [--out FILE] [--json]
    hddshock structure build --from K.mtx M.mtx [C.mtx] --ports ports.json [--mapping FILE] [--json]
    hddshock structure modes [--variant ...] [--refine N] [--count N] [--out DIR]

``build`` writes the reduced model (.npz) that the Structure FMU loads: it is built once per set
of inputs and kept in the cache ($HDDSHOCK_CACHE, default ~/.cache/hddshock); ``--out`` copies it
to a chosen path. ``--from`` takes the stiffness and mass (and optionally damping) matrix files
exported by an FE code (Matrix Market .mtx or Harwell-Boeing .matrix as ANSYS HBMAT writes it),
with the port definition (docs/mor.md, "Importing matrices").
"""
from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

from ..errors import UsageError

VARIANTS = ("aluminum", "rigid")


def register(subparsers) -> None:
    parser = subparsers.add_parser("structure", help="build the reduced structure model; list and draw modes",
                                   description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="structure_command", required=True, metavar="ACTION")

    def model_options(p):
        p.add_argument("--variant", choices=VARIANTS, default="aluminum",
                       help="aluminum base and cover, or the rigid base of the paper's Case I (default aluminum)")
        p.add_argument("--refine", type=float, default=1.0, help="mesh refinement of the drive model (default 1)")

    build = sub.add_parser("build", help="build and reduce the structure model (cached)")
    model_options(build)
    build.add_argument("--from", dest="from_files", nargs="+", metavar="FILE",
                       help="exported matrices: STIFFNESS MASS [DAMPING] (.mtx or HBMAT .matrix)")
    build.add_argument("--ports", metavar="JSON", help="port definition for --from (nodes of slider, disk, ramp, base)")
    build.add_argument("--mapping", metavar="FILE", help="DOF mapping of the export (ANSYS .mapping); overrides the port file's")
    build.add_argument("--f-target", type=float, default=200e3, metavar="HZ",
                       help="keep the port response up to this frequency (default 200000 Hz)")
    build.add_argument("--tol", type=float, default=1e-3,
                       help="size rule: change of the estimated port response between two sizes, relative to "
                            "each port pair's peak up to --f-target, that stops the growth (default 1e-3)")
    build.add_argument("--rtol", type=float, default=5e-2,
                       help="size rule: pointwise relative change of the estimated port response up to "
                            "--f-target / 2 that stops the growth, together with --tol (default 5e-2)")
    build.add_argument("--out", metavar="FILE", help="also write the reduced model here (.npz)")
    build.add_argument("--no-cache", action="store_true", help="rebuild even if a cached model exists")
    build.add_argument("--json", action="store_true", help="print one JSON object with the model's summary")
    build.set_defaults(func=handle_build)

    modes = sub.add_parser("modes", help="natural frequencies and mode-shape plots (PNG) of the full model")
    model_options(modes)
    modes.add_argument("--count", type=int, default=20, help="number of modes (default 20)")
    modes.add_argument("--plot", type=int, default=6, help="how many of them to draw (default 6)")
    modes.add_argument("--out", metavar="DIR", default="structure_modes", help="output directory (default structure_modes)")
    modes.add_argument("--json", action="store_true", help="print the frequencies as JSON")
    modes.set_defaults(func=handle_modes)


def _check_common(args) -> None:
    if not args.refine > 0:
        raise UsageError(f"--refine {args.refine:g}: the refinement must be positive (1 is the default mesh)")


def handle_build(args) -> int:
    _check_common(args)
    if not args.f_target > 0:
        raise UsageError(f"--f-target {args.f_target:g}: the frequency target must be positive (Hz)")
    for flag, value in (("--tol", args.tol), ("--rtol", args.rtol)):
        if not value > 0 or value != value or value == float("inf"):
            raise UsageError(f"{flag} {value:g}: the tolerance must be a positive number (e.g. {flag} 1e-3)")
    from fmus.structure import library
    from fmus.structure.importers import ImportFormatError
    from fmus.structure.mor import StructureModelError

    progress = not args.json and sys.stderr.isatty()
    try:
        if args.from_files:
            if not 2 <= len(args.from_files) <= 3:
                raise UsageError("--from takes STIFFNESS MASS [DAMPING] matrix files")
            if not args.ports:
                raise UsageError("--from needs --ports ports.json naming the port and base DOFs (docs/mor.md)")
            for f in args.from_files + [args.ports] + ([args.mapping] if args.mapping else []):
                if not Path(f).is_file():
                    raise UsageError(f"{f}: file not found")
            K, M, *C = args.from_files
            model = library.imported_reduced_model(K, M, args.ports, damping=C[0] if C else None,
                                                   mapping=args.mapping, f_target_hz=args.f_target, tol=args.tol, rtol=args.rtol,
                                                   use_cache=not args.no_cache, progress=progress)
        else:
            if args.ports or args.mapping:
                raise UsageError("--ports and --mapping belong to --from (imported matrices)")
            model = library.reduced_model(variant=args.variant, refine=args.refine, f_target_hz=args.f_target,
                                          tol=args.tol, rtol=args.rtol, use_cache=not args.no_cache, progress=progress)
    except (ImportFormatError, StructureModelError) as exc:
        raise UsageError(str(exc)) from None
    except ValueError as exc:  # the FE model's parameter and size errors
        raise UsageError(str(exc)) from None
    path = Path(model.info["cache_file"])
    if args.out:
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        if path.is_file():
            shutil.copyfile(path, out)
        else:
            model.save(out)
        path = out
    info = model.info
    summary = dict(
        variant=info.get("variant"), refine=info.get("refine"), full_dof=info.get("full_dof"),
        reduced_dof=model.n, frequencies_hz=info.get("frequencies_hz"),
        reduced_frequencies_hz=info.get("reduced_frequencies_hz"), mode_mac=info.get("mode_mac"),
        build_time_s=info.get("build_time_s"), reduction_time_s=info.get("reduction_time_s"),
        f_target_hz=info.get("f_target_hz"), tol=info.get("tol"), rtol=info.get("rtol"), converged=info.get("converged"),
        stopped_by=info.get("stopped_by"), cached=info.get("cached"),
        model_file=str(path),
    )
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"{summary['variant']}: {summary['full_dof']} DOF reduced to {summary['reduced_dof']} "
              f"(port response to {summary['f_target_hz'] / 1e3:g} kHz"
              f"{'' if summary['converged'] else ', NOT converged: stopped by ' + str(summary['stopped_by'])})")
        print(f"  build {summary['build_time_s']:.1f} s, reduction {summary['reduction_time_s']:.1f} s"
              f"{' (cached)' if summary['cached'] else ''}")
        print("  mode   full Hz      reduced Hz")
        for k, (f, fr) in enumerate(zip(summary["frequencies_hz"] or [], summary["reduced_frequencies_hz"] or [])):
            print(f"  {k + 1:4d} {f:12.2f} {fr:12.2f}" if fr is not None else f"  {k + 1:4d} {f:12.2f}   (not excited by the ports)")
        print(f"  wrote {path}")
    return 0


def handle_modes(args) -> int:
    _check_common(args)
    if args.count < 1:
        raise UsageError(f"--count {args.count}: need at least one mode")
    if not 0 <= args.plot <= args.count:
        raise UsageError(f"--plot {args.plot}: must be between 0 and --count ({args.count})")
    from fmus.structure.fe import build_drive
    from fmus.structure.mor import StructureModelError, full_modes
    from fmus.structure.mor.plots import plot_mode_shapes

    try:
        full = build_drive(variant=args.variant, refine=args.refine)
        freqs, shapes = full_modes(full, args.count, source=f"drive ({args.variant})")
    except (StructureModelError, ValueError) as exc:
        raise UsageError(str(exc)) from None
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    files = plot_mode_shapes(full, freqs, shapes, out, count=args.plot, title=f"{args.variant} drive")
    table = out / "frequencies.csv"
    table.write_text("mode,frequency_hz\n" + "".join(f"{k + 1},{f:.6g}\n" for k, f in enumerate(freqs)))
    result = dict(variant=args.variant, full_dof=full.n, frequencies_hz=freqs.tolist(),
                  csv=str(table), png=[str(f) for f in files])
    if args.json:
        print(json.dumps(result))
    else:
        for k, f in enumerate(freqs):
            print(f"mode {k + 1:3d}: {f:12.2f} Hz")
        print(f"wrote {table} and {len(files)} mode-shape plots in {out}")
    return 0

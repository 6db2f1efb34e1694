"""``hddshock resistance``: critical shock amplitude against pulse width, and the disk-ramp contact
force against base stiffness, on Dask."""
from __future__ import annotations

import sys
from pathlib import Path


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "resistance", help="shock resistance curve (critical G vs pulse width) and ramp force vs base stiffness",
        description="For each pulse width, bisect on the shock amplitude for the critical amplitude of head-disk "
                    "contact and of lift-off (the widths in parallel on Dask), and plot critical G against pulse "
                    "width; and run the paper's shock for factors on the base stiffness to plot the maximum "
                    "disk-ramp contact force against it. Resumable: points already run in --out are reused. "
                    "See docs/sweeps.md.")
    p.add_argument("--widths", default="0.5e-3,1e-3,2e-3", metavar="S,S,...",
                   help="pulse widths, s (default 0.5e-3,1e-3,2e-3)")
    p.add_argument("--bearing", default="linear", help="linear, or the path of a bearing FMU meeting docs/interface.md")
    p.add_argument("--bearing-parameter", action="append", default=None, metavar="NAME=VALUE",
                   help="set a parameter of the bearing FMU in every run, as for run (repeatable); a sweep's "
                        "bearing.NAME")
    p.add_argument("--case", default="III", help="base case of the curve: I, II or III (default III, with the ramp)")
    p.add_argument("--structure-model", default=None,
                   help="structure model of the curve's case (default: the case's; e.g. lumped-aluminum)")
    p.add_argument("--sign", choices=("positive", "negative"), default="positive",
                   help="shock direction (positive: the paper's, the clearance rises first)")
    p.add_argument("--events", default="contact,liftoff", help="contact, liftoff or both (default)")
    p.add_argument("--g-min", type=float, default=20.0, metavar="G", help="lowest amplitude searched, g0 (default 20)")
    p.add_argument("--g-max", type=float, default=2000.0, metavar="G", help="highest amplitude searched (default 2000)")
    p.add_argument("--rtol", type=float, default=0.02, help="relative width of the final bracket (default 0.02)")
    p.add_argument("--start", type=float, default=0.5e-3, metavar="S", help="pulse start time, s (default 0.5e-3)")
    p.add_argument("--t-after", type=float, default=2.5e-3, metavar="S",
                   help="time simulated after the pulse ends, s (default 2.5e-3: 5 ms in all for a 2 ms pulse)")
    p.add_argument("--dt", type=float, default=1e-6, metavar="S", help="communication step, s (default 1e-6)")
    p.add_argument("--stiffness-factors", default="0.5,1,2,4", metavar="F,F,...",
                   help="factors on the base floor stiffness for the ramp force study (default 0.5,1,2,4)")
    p.add_argument("--stiffness-amplitude", type=float, default=400.0, metavar="G",
                   help="shock amplitude of the ramp force study, g0 (default 400, the paper's; 2 ms, case III)")
    p.add_argument("--stiffness-t-end", type=float, default=5e-3, metavar="S",
                   help="simulated time of the ramp force study, s (default 5e-3, the paper's)")
    p.add_argument("--study", choices=("both", "curve", "stiffness"), default="both")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None, help="a running Dask scheduler (default: local)")
    p.add_argument("--workers", type=int, default=None, metavar="N", help="local worker processes (default: cores)")
    p.add_argument("--out", default="results/resistance", metavar="DIR", help="output folder (default results/resistance)")
    p.set_defaults(func=handle)


def _numbers(text: str, flag: str) -> list[float]:
    from ..errors import UsageError

    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise UsageError(f"{flag} {text!r}: give comma-separated numbers, e.g. 0.5e-3,1e-3,2e-3") from None
    if not values:
        raise UsageError(f"{flag} {text!r}: give at least one value")
    if any(not v > 0.0 or v != v or v == float("inf") for v in values):
        raise UsageError(f"{flag} {text!r}: every value must be a positive number")
    if len(set(values)) != len(values):
        raise UsageError(f"{flag} {text!r}: a value is repeated")
    return values


def handle(args) -> int:
    from ..errors import UsageError
    from ..sweep import plots
    from ..sweep.cluster import check_address, connect, dashboard
    from ..sweep.execute import Study, check_workers, prepare
    from ..sweep.keys import code_version
    from ..sweep.resistance import (EVENTS, PointFactory, check_range, curve_chains, expected_runs,
                                    stiffness_chain, stiffness_points)

    curve = args.study in ("both", "curve")
    stiffness = args.study in ("both", "stiffness")
    widths = _numbers(args.widths, "--widths") if curve else []
    factors = _numbers(args.stiffness_factors, "--stiffness-factors") if stiffness else []
    events = [e.strip() for e in args.events.split(",") if e.strip()]
    unknown = [e for e in events if e not in EVENTS]
    if unknown or not events:
        raise UsageError(f"--events {args.events!r}: choose contact, liftoff or contact,liftoff")
    check_range(args.g_min, args.g_max, args.rtol)
    if not args.t_after >= 0.0:
        raise UsageError(f"--t-after {args.t_after!r} must be zero or positive")
    if args.scheduler is not None:
        check_address(args.scheduler)
    code = code_version()
    sign = 1 if args.sign == "positive" else -1
    common = {"bearing": args.bearing, "dt_s": args.dt}
    if args.bearing_parameter:
        from ..build import resolve_fmu
        from ..overrides import fmu_parameters

        values = fmu_parameters(args.bearing_parameter, resolve_fmu(args.bearing, "--bearing"), "bearing",
                                "--bearing-parameter")
        common.update({f"bearing.{name}": value for name, value in values.items()})
    curve_base = {**common, "case": args.case, "sign": sign, "start_s": args.start}
    if args.structure_model:
        curve_base["structure_model"] = args.structure_model
    curve_factory = PointFactory(curve_base, code)
    chains = curve_chains(curve_factory, widths, events, args.start, args.t_after, args.g_min, args.g_max,
                          args.rtol) if curve else []
    # the base stiffness is a parameter of the lumped drive (docs/sweeps.md), so that study runs on it
    stiffness_base = {**common, "case": "III", "structure_model": "lumped-aluminum", "sign": 1,
                      "amplitude_g": args.stiffness_amplitude,
                      "width_s": 2e-3, "start_s": 0.5e-3, "t_end_s": args.stiffness_t_end}
    s_points = stiffness_points(PointFactory(stiffness_base, code), factors) if stiffness else []
    first = [curve_factory(amplitude_g=args.g_max, width_s=w, t_end_s=args.start + w + args.t_after)
             for w in widths[:1]] + s_points[:1]
    out = Path(args.out)
    with connect(args.scheduler, args.workers) as client:
        fmus = prepare(first)
        check_workers(client, code, args.scheduler)
        print(f"resistance: {len(widths)} widths x {len(events)} events, {len(factors)} stiffness points on "
              f"{len(client.scheduler_info()['workers'])} Dask workers; results in {out}", file=sys.stderr)
        print(f"Dask dashboard: {dashboard(client)}", file=sys.stderr)
        expected = len(widths) * (len(events) * expected_runs(args.g_min, args.g_max, args.rtol)
                                  - 2 * (len(events) - 1)) + len(factors)
        study = Study(client, out, fmus, ["case", "amplitude_g", "width_s", "base_stiffness_factor"],
                      table_name="evaluations", expected=expected)
        all_chains = chains + ([stiffness_chain(s_points, factors)] if stiffness else [])
        try:
            results = study.run(all_chains)
        except KeyboardInterrupt:
            print(f"resistance: interrupted; {len(study.rows())} finished runs kept in {out}; rerun the same "
                  f"command to resume", file=sys.stderr)
            raise
    c = study.counts
    print(f"resistance: {c.submitted} runs ({c.completed} completed, {c.failed} failed, {c.crashed} crashed), "
          f"{c.from_journal} from earlier runs -> {study.table_path}", file=sys.stderr)
    meta = {"bearing": args.bearing, "code_version": code, "dt_s": args.dt}
    if curve:
        brackets = [b.as_dict() for b in results[:len(chains)]]
        title = (f"case {args.case}, {args.sign} half-sine shocks, {args.bearing} bearing")
        plots.write_data(out / "resistance_curve", brackets,
                         {**meta, "case": args.case, "sign": args.sign, "start_s": args.start,
                          "t_after_s": args.t_after, "g_min": args.g_min, "g_max": args.g_max, "rtol": args.rtol})
        plots.resistance_curve(out / "resistance_curve.png", brackets, title, args.g_min, args.g_max)
        print("pulse width  event     critical G   bracket            runs")
        for b in brackets:
            crit = f"{b['critical_g']:.4g}" if b["critical_g"] else "-"
            lo = f"{b['lower_g']:.4g}" if b["lower_g"] else "-"
            hi = f"{b['upper_g']:.4g}" if b["upper_g"] else "-"
            print(f"{b['width_s'] * 1e3:8.3g} ms  {b['event']:8s}  {crit:>10s}   ({lo}, {hi}]"
                  f"{'':4s}{b['evaluations']:3d}  {b['note']}")
        print(f"-> {out / 'resistance_curve.png'}")
    if stiffness:
        rows = results[-1]
        plots.write_data(out / "ramp_force_vs_base_stiffness", rows,
                         {**meta, "case": "III", "amplitude_g": args.stiffness_amplitude, "width_s": 2e-3,
                          "start_s": 0.5e-3, "t_end_s": args.stiffness_t_end})
        plots.ramp_force_vs_stiffness(out / "ramp_force_vs_base_stiffness.png", rows,
                                      f"case III, {args.stiffness_amplitude:g} G 2 ms half-sine, {args.bearing} bearing")
        print("base stiffness factor  spindle stiffness N/m  max ramp contact force N  status")
        for r in rows:
            force = r["max_ramp_contact_force_N"]
            print(f"{r['base_stiffness_factor']:21.3g}  {r['base_spindle_stiffness_N_per_m']:21.4g}  "
                  f"{'-' if force is None else f'{force:.4g}':>24s}  {r['status']}")
        print(f"-> {out / 'ramp_force_vs_base_stiffness.png'}")
    return 0

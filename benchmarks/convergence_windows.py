"""Head-disk contact by time window across the runs of an ``hddshock convergence`` study.

Peak contact forces depend on the (sub-)step that carries them; the contact impulse does not
(docs/coupling.md, "Contact impulse"). After a landing the variants follow different trajectories
(``agree_until_s`` of convergence.json), so their peaks are compared event by event only by chance;
per time window this script sets side by side, for each variant: the contact impulse received in
the window (from ``coupling.contact_impulse``), the largest contact force sampled at step ends and
the smallest minimum clearance.

    python benchmarks/convergence_windows.py STUDY_DIR --case II [--edges-ms 0 1.3 1.5 2.45 2.5 2.7 3.5 4.25 5]
                                             [--out FILE.json]

STUDY_DIR is the --out folder of ``hddshock convergence``.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from orchestrator.convergence import VARIANTS
from orchestrator.results import read_csv


def windows(study: Path, case: str, edges: list[float]) -> dict:
    """{variant: [{window, impulse_Ns, change vs base, max_sampled_force_N, min_clearance_m}]} over the runs present."""
    series = {v: read_csv(p) for v in VARIANTS
              if (p := study / case / v / case / "timeseries.csv").is_file()}
    out = {}
    for v, s in series.items():
        t, impulse = s["time"], s["coupling.contact_impulse"]
        rows = []
        for a, b in zip(edges[:-1], edges[1:]):
            if b > t[-1] + 1e-12:
                break
            m = (t >= a) & (t <= b)
            rows.append({"window_s": [a, b], "impulse_Ns": float(np.interp(b, t, impulse) - np.interp(a, t, impulse)),
                         "max_sampled_force_N": float(s["bearing.contact_force"][m].max()),
                         "min_clearance_m": float(s["bearing.min_clearance"][m].min())})
        out[v] = rows
    for v in out:
        for row, ref in zip(out[v], out.get("base", [])):
            scale = max(abs(ref["impulse_Ns"]), 1e-8)   # the convergence study's 10 nN s floor
            row["impulse_change"] = abs(row["impulse_Ns"] - ref["impulse_Ns"]) / scale
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("study", type=Path)
    parser.add_argument("--case", required=True)
    parser.add_argument("--edges-ms", nargs="+", type=float, default=[0, 1.3, 1.5, 2.45, 2.5, 2.7, 3.5, 4.25, 5])
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    result = windows(args.study, args.case, [e * 1e-3 for e in args.edges_ms])
    for v, rows in result.items():
        print(f"case {args.case} {v}")
        for r in rows:
            a, b = r["window_s"]
            print(f"  {a * 1e3:5.2f}-{b * 1e3:5.2f} ms  impulse {r['impulse_Ns']:10.4g} N s "
                  f"({r['impulse_change'] * 100:6.2f} % from base)  max sampled force {r['max_sampled_force_N']:8.3g} N  "
                  f"min clearance {r['min_clearance_m'] * 1e9:9.4g} nm")
    if args.out:
        args.out.write_text(json.dumps({"case": args.case, "windows": result}, indent=1) + "\n")


if __name__ == "__main__":
    main()

"""Verification of the reduced FE drive against the full FE drive (issue 5, item 4).

    python benchmarks/verify_drive_reduction.py [--variants aluminum rigid] [--refine 1]
                                                [--points 120] [--f-min 10] [--f-max 1e5] [--no-cache]

For each variant: the reduced model exactly as the Structure FMU gets it
(``fmus.structure.library.reduced_model``, cached in $HDDSHOCK_CACHE; ``--no-cache`` reduces
afresh) against the full model built again (``fmus.structure.fe.build_drive``), by
``fmus.structure.mor.verify.verify_reduction``: port FRFs of all 6 x 11 port pairs at --points
log-spaced frequencies from --f-min to --f-max plus f = 0 (one complex sparse LU per frequency
of the full model, no modal truncation), errors per band (f <= 20 kHz, f <= 100 kHz) and the
worst pairs, the lowest 20 eigenfrequencies, the static response, symmetry and definiteness.

Writes benchmarks/verify_drive_reduction.json and verify_drive_reduction.png (full and
reduced |H| overlaid for slider.gap / slider.force and disk.displacement / base.acceleration,
and their relative error), and the same errors of every smaller model the size rule checked on
the way (the leading blocks of the nested reduced model: ``truncations``).
"""
from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import scipy.linalg as sla  # noqa: E402

from fmus.structure.fe import build_drive  # noqa: E402
from fmus.structure.library import reduce_with_modes, reduced_model  # noqa: E402
from fmus.structure.mor.frf import frf_pair_errors  # noqa: E402
from fmus.structure.mor.modal_response import modal_response  # noqa: E402
from fmus.structure.mor.reduce import rayleigh_coefficients_of  # noqa: E402
from fmus.structure.mor.verify import band_errors, verify_reduction  # noqa: E402

PLOTTED = (("slider.gap", "slider.force"), ("disk.displacement", "base.acceleration"))


def frequency_grid(f_min: float, f_max: float, points: int) -> np.ndarray:
    """f = 0 (the static response) and ``points`` log-spaced frequencies (Hz)."""
    return np.r_[0.0, np.geomspace(f_min, f_max, points)]


def plot(results: dict, path: Path) -> None:
    variants = list(results)
    fig, axes = plt.subplots(2, len(PLOTTED) * len(variants), figsize=(4.6 * len(PLOTTED) * len(variants), 6.4),
                             sharex=True, squeeze=False, gridspec_kw=dict(height_ratios=(3, 1.3)))
    col = 0
    for v in variants:
        f, H, Hr, red = results[v]
        err = frf_pair_errors(H[f > 0], Hr[f > 0])
        fp = f[f > 0]
        for out, inp in PLOTTED:
            o, i = red.outputs.index(out), red.inputs.index(inp)
            ax, ex = axes[0, col], axes[1, col]
            ax.loglog(fp, np.abs(H[f > 0, o, i]), "k-", lw=2.2, label=f"full ({red.info['full_dof']} DOF)")
            ax.loglog(fp, np.abs(Hr[f > 0, o, i]), "C1--", lw=1.2, label=f"reduced ({red.n} DOF)")
            ax.set(title=f"{v}: {out} / {inp}", ylabel="|H| (SI)")
            ax.legend(fontsize=8)
            ax.grid(True, which="both", alpha=0.3)
            ex.loglog(fp, np.maximum(err[:, o, i], 1e-16), "C3-", lw=1)
            for band, tol in ((20e3, 0.01), (100e3, 0.05)):
                ex.hlines(tol, fp[0], band, colors="0.4", linestyles=":")
            ex.set(xlabel="frequency (Hz)", ylabel="relative error")
            ex.grid(True, which="both", alpha=0.3)
            col += 1
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def truncation_study(red, freqs, H, f_full) -> list[dict]:
    """Errors of the leading k x k blocks of the reduced model against the full model, for each
    size k the size rule checked. The basis is nested (each block is appended, the reduced
    matrices keep the Krylov order), so the leading block of size k *is* the reduced model the
    reduction would have returned had it stopped at k: this shows how much of the final size the
    issue's tolerances need. Responses by mor.modal_response (exact), frequencies by eigh."""
    ray = rayleigh_coefficients_of(red)
    w = 2 * np.pi * freqs
    rows = []
    sizes = sorted({int(h["size"]) for h in red.info.get("size_history", [])} | {red.n})
    for k in sizes:
        K, C, M = (np.asarray(A)[:k, :k] for A in (red.K, red.C, red.M))
        Hk = modal_response(K, C, M, np.asarray(red.B)[:k], np.asarray(red.Cq)[:, :k], np.asarray(red.Cv)[:, :k],
                            w, rayleigh=ray)
        bands = [band_errors(freqs, H, Hk, red.inputs, red.outputs, b) for b in (20e3, 100e3)]
        f_red = np.sqrt(np.maximum(sla.eigh(K, M, eigvals_only=True), 0.0))[:len(f_full)] / (2 * np.pi)
        rows.append(dict(size=k, frf_error_20khz=bands[0]["max_error"], frf_error_100khz=bands[1]["max_error"],
                         worst_100khz=bands[1]["worst_pairs"][0] if bands[1]["worst_pairs"] else None,
                         eigen_error=float(np.abs(f_red / f_full - 1.0).max()) if len(f_red) == len(f_full) else None))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--variants", nargs="+", default=["aluminum", "rigid"], choices=("aluminum", "rigid"))
    ap.add_argument("--refine", type=float, default=1.0)
    ap.add_argument("--points", type=int, default=120)
    ap.add_argument("--f-min", type=float, default=10.0)
    ap.add_argument("--f-max", type=float, default=100e3)
    ap.add_argument("--no-cache", action="store_true", help="reduce afresh instead of loading the cached model")
    ap.add_argument("--out", type=Path, default=Path(__file__).parent, help="folder of the JSON and PNG (default: beside this script)")
    args = ap.parse_args()
    freqs = frequency_grid(args.f_min, args.f_max, args.points)
    report, curves = dict(refine=args.refine, load_average=os.getloadavg()[0], variants={}), {}
    for v in args.variants:
        t0 = time.perf_counter()
        full = build_drive(v, refine=args.refine)
        t_build = time.perf_counter() - t0
        t0 = time.perf_counter()
        red = (reduce_with_modes(full, source=f"drive ({v})") if args.no_cache
               else reduced_model(v, refine=args.refine))
        t_red = time.perf_counter() - t0
        rep, H, Hr = verify_reduction(full, red, freqs, progress=True)
        rep.update(build_s=t_build, reduce_or_load_s=t_red, cached=bool(red.info.get("cached", False)),
                   reduction_time_s=red.info.get("reduction_time_s"), converged=red.info.get("converged"),
                   damping_patterns=red.info.get("damping_patterns"))
        for b in rep["frf"]:
            b.pop("pairs")  # the five worst are kept
        rep["truncations"] = truncation_study(red, freqs, H, np.asarray(rep["eigen"]["full_hz"]))
        rep["size_history"] = red.info.get("size_history")
        for t in rep["truncations"]:
            print(f"  {v} truncated to {t['size']:5d}: FRF <= 20 kHz {t['frf_error_20khz']:.2e}, "
                  f"<= 100 kHz {t['frf_error_100khz']:.2e}, eigen {t['eigen_error']:.1e}", flush=True)
        report["variants"][v] = rep
        curves[v] = (freqs, H, Hr, red)
        short = {b["band_hz"]: (b["max_error"], b["worst_pairs"][0]["output"], b["worst_pairs"][0]["input"])
                 for b in rep["frf"]}
        print(f"{v}: {full.n} -> {red.n} DOF; FRF errors {short}; eigen {rep['eigen']['max_abs_rel_error']:.2e}; "
              f"static {rep['static_error']['error']:.2e}; full FRF {rep['timing']['full_per_frequency_s']:.2f} s/frequency; "
              f"passed {rep['passed']}", flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "verify_drive_reduction.json").write_text(json.dumps(report, indent=1))
    plot(curves, args.out / "verify_drive_reduction.png")
    print(f"wrote {args.out / 'verify_drive_reduction.json'} and .png")


if __name__ == "__main__":
    main()

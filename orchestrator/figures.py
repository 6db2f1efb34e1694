"""Figures of a shock study, like the reference paper's Figs. 6, 7, 8, 10, 11, 12 and 13, and where the
coupling's work went (its passes per step).

Each function takes ``{case name: time series}`` (columns of timeseries.csv by variable name,
SI units) and writes one PNG; axes are in the units engineers read them in (ms, um, nm, mN).
"""
from __future__ import annotations

from pathlib import Path

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .run import contact_force_peaks  # noqa: E402

Series = dict[str, np.ndarray]
COLORS = {"I": "tab:blue", "II": "tab:orange", "III": "tab:green"}


def _figure(rows: int = 1, cols: int = 1, height: float = 3.2):
    fig, axes = plt.subplots(rows, cols, figsize=(6.4 * cols, height * rows), squeeze=False)
    return fig, axes.ravel()


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def _ms(s: Series) -> np.ndarray:
    return s["time"] * 1e3


def disk_displacement(runs: dict[str, Series], path: Path) -> Path:
    """Fig. 6: disk displacement under the top slider's trailing-edge centre."""
    fig, (ax,) = _figure()
    for name, s in runs.items():
        ax.plot(_ms(s), s["disk.displacement"] * 1e6, label=f"case {name}", color=COLORS.get(name))
    ax.set(xlabel="time (ms)", ylabel="disk displacement (µm)", title="Disk displacement under the slider")
    ax.grid(alpha=0.3)
    ax.legend()
    return _save(fig, path)


def base_displacement(runs: dict[str, Series], path: Path) -> Path:
    """Fig. 7: base displacement at the spindle and the pivot, one panel per case with a flexible base."""
    flexible = {n: s for n, s in runs.items() if np.any(s["base.displacement_spindle"] != 0.0)} or runs
    fig, axes = _figure(1, len(flexible))
    for ax, (name, s) in zip(axes, flexible.items()):
        ax.plot(_ms(s), s["base.displacement_spindle"] * 1e6, label="spindle")
        ax.plot(_ms(s), s["base.displacement_pivot"] * 1e6, label="pivot")
        ax.set(xlabel="time (ms)", ylabel="base displacement (µm)", title=f"Base displacement, case {name}")
        ax.grid(alpha=0.3)
        ax.legend()
    return _save(fig, path)


def ramp_and_disk(runs: dict[str, Series], path: Path, clearance: float = 180e-6) -> Path:
    """Fig. 8: ramp tip and disk displacement at the ramp, with the clearance band."""
    fig, axes = _figure(1, len(runs))
    for ax, (name, s) in zip(axes, runs.items()):
        ramp = s["ramp.displacement"] * 1e6
        ax.plot(_ms(s), s["disk.ramp_displacement"] * 1e6, label="disk at the ramp")
        ax.plot(_ms(s), ramp, label="ramp tip")
        ax.plot(_ms(s), ramp + clearance * 1e6, "k:", lw=0.8, label="ramp ± clearance")
        ax.plot(_ms(s), ramp - clearance * 1e6, "k:", lw=0.8)
        ax.set(xlabel="time (ms)", ylabel="displacement (µm)", title=f"Ramp and disk, case {name}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    return _save(fig, path)


def min_clearance(runs: dict[str, Series], path: Path, zoom: float | None = None) -> Path:
    """Figs. 10 and 11: minimum clearance over the ABS; ``zoom`` caps the axis (nm) for Fig. 11."""
    fig, axes = _figure(len(runs), 1, height=2.4)
    for ax, (name, s) in zip(axes, runs.items()):
        ax.plot(_ms(s), s["bearing.min_clearance"] * 1e9, color=COLORS.get(name))
        ax.axhline(0.0, color="k", lw=0.6)
        if zoom is not None:
            ax.set_ylim(min(-1.0, float(np.min(s["bearing.min_clearance"])) * 1e9 * 1.1), zoom)
        ax.set(xlabel="time (ms)", ylabel="min clearance (nm)", title=f"Minimum clearance, case {name}")
        ax.grid(alpha=0.3)
    return _save(fig, path)


def bearing_force(runs: dict[str, Series], path: Path) -> Path:
    """Fig. 12: air bearing force (the total force less contact, where the bearing reports it)."""
    fig, axes = _figure(len(runs), 1, height=2.4)
    for ax, (name, s) in zip(axes, runs.items()):
        air = s["bearing.air_force"] if "bearing.air_force" in s else s["bearing.force"] - s["bearing.contact_force"]
        ax.plot(_ms(s), air * 1e3, color=COLORS.get(name))
        ax.set(xlabel="time (ms)", ylabel="air bearing force (mN)", title=f"Air bearing force, case {name}")
        ax.grid(alpha=0.3)
    return _save(fig, path)


def contact_force(runs: dict[str, Series], path: Path) -> Path:
    """Fig. 13: head-disk contact force, the largest of each step's sub-steps (where the run records it: the
    peaks of resolved contacts fall between the recorded steps), and the contact impulse received since the
    start (dashed, right axis)."""
    fig, axes = _figure(len(runs), 1, height=2.4)
    for ax, (name, s) in zip(axes, runs.items()):
        ax.plot(_ms(s), contact_force_peaks(s.__getitem__) * 1e3, color=COLORS.get(name))
        ax.set(xlabel="time (ms)", ylabel="contact force (mN)", title=f"Head-disk contact force, case {name}")
        if "coupling.contact_impulse" in s:
            right = ax.twinx()
            right.plot(_ms(s), s["coupling.contact_impulse"] * 1e6, color="0.3", ls="--", lw=1)
            right.set(ylabel="impulse (µN s)")
        ax.grid(alpha=0.3)
    return _save(fig, path)


def coupling_passes(runs: dict[str, Series], path: Path) -> Path:
    """Where a run's work goes: the accepted coupling passes of each step (``coupling.iterations``, those of
    its sub-steps summed) and, dashed on the right axis, the share of all of them made by each time."""
    fig, axes = _figure(len(runs), 1, height=2.4)
    for ax, (name, s) in zip(axes, runs.items()):
        passes = s["coupling.iterations"]
        ax.semilogy(_ms(s), np.maximum(passes, 1.0), color=COLORS.get(name), lw=0.8)
        ax.yaxis.set_major_locator(matplotlib.ticker.LogLocator(subs=(1.0, 2.0, 5.0)))
        ax.yaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
        ax.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set(xlabel="time (ms)", ylabel="passes per step",
               title=f"Coupling passes, case {name}: {passes.sum():.0f} accepted, {passes.mean():.2f} per step")
        right = ax.twinx()
        right.plot(_ms(s), 100.0 * np.cumsum(passes) / max(passes.sum(), 1.0), color="0.3", ls="--", lw=1)
        right.set(ylabel="share made (%)", ylim=(0.0, 100.0))
        ax.grid(alpha=0.3)
    return _save(fig, path)


def all_figures(runs: dict[str, Series], folder: Path, clearance: float = 180e-6) -> dict[str, Path]:
    """Every figure of the study into ``folder``; returns {figure id: path}."""
    folder.mkdir(parents=True, exist_ok=True)
    out = {
        "fig06_disk_displacement": disk_displacement(runs, folder / "fig06_disk_displacement.png"),
        "fig07_base_displacement": base_displacement(runs, folder / "fig07_base_displacement.png"),
        "fig08_ramp_and_disk": ramp_and_disk({n: s for n, s in runs.items() if n != "I"} or runs,
                                             folder / "fig08_ramp_and_disk.png", clearance),
        "fig10_min_clearance": min_clearance(runs, folder / "fig10_min_clearance.png"),
        "fig11_min_clearance_zoom": min_clearance(runs, folder / "fig11_min_clearance_zoom.png", zoom=350.0),
        "fig12_air_bearing_force": bearing_force(runs, folder / "fig12_air_bearing_force.png"),
        "fig13_contact_force": contact_force(runs, folder / "fig13_contact_force.png"),
    }
    if all("coupling.iterations" in s for s in runs.values()):
        out["coupling_passes"] = coupling_passes(runs, folder / "coupling_passes.png")
    return out

"""The study report: each case beside what the reference paper reports, with the figures.

The paper's numbers (section 3 of the reference): Case I maximum disk displacement 127 um, no
disk-ramp and no head-disk contact; Case II 453 um with the base making up more than 70 % of it,
clearance above 300 nm then down to zero (minor head-disk contacts); Case III the ramp cuts the
disk displacement amplitude by about 30 %, disk-ramp contact from about 1.2 ms, lift-off with the
clearance up to about 6 um, then big head-disk contacts.

The paper's "more than 70 %" is the difference the base makes between its two cases, relative to
the flexible one: (453 - 127) / 453 = 72 % (its section 3.1: "This difference is caused by the base
displacement"). The report forms the same share from our cases I and II; the base's own
displacement under the spindle over the disk's (Fig. 7 against Fig. 6, which the paper plots but
does not quote) is listed beside it without a verdict.
"""
from __future__ import annotations

from pathlib import Path

PAPER = {
    "I": {"max_disk_displacement_m": 127e-6, "ramp_contact": False, "head_disk_contact": False},
    "II": {"max_disk_displacement_m": 453e-6, "base_share_min": 0.70, "max_clearance_m": 300e-9,
           "ramp_contact": False, "head_disk_contact": True, "contacts": "minor"},
    "III": {"disk_displacement_reduction": 0.30, "ramp_contact_first_time_s": 1.2e-3,
            "max_clearance_m": 6e-6, "liftoff": True, "head_disk_contact": True, "ramp_contact": True,
            "contacts": "big"},
}
TOLERANCE = 0.25  # the "within about 25 %"


def _um(x):
    return "–" if x is None else f"{x * 1e6:.0f} µm"


def _nm(x):
    return "–" if x is None else f"{x * 1e9:.0f} nm"


def _yes(x):
    return "–" if x is None else ("yes" if x else "no")


def _ms(x):
    return "–" if x is None else f"{x * 1e3:.2f} ms"


def _within(value, reference) -> str:
    if value is None or reference is None:
        return ""
    return "✓" if abs(value - reference) <= TOLERANCE * abs(reference) else f"✗ ({(value / reference - 1) * 100:+.0f} %)"


def modelled(summary: dict) -> dict:
    """The summary with its peak values taken up to ``modelled_until_s`` when the run left what the
    models describe (orchestrator/run.py): the values to compare."""
    return {**summary, **(summary.get("modelled_span") or {})}


def comparison_rows(summaries: dict[str, dict]) -> list[tuple[str, str, str, str, str]]:
    """(case, quantity, ours, paper, verdict) rows, from the modelled span of each run."""
    rows = []
    summaries = {name: modelled(s) for name, s in summaries.items()}
    for name, s in summaries.items():
        paper = PAPER.get(name, {})
        disk = s["max_disk_displacement_m"]
        until = s.get("modelled_until_s")
        if until is not None:
            rows.append((name, "values below taken up to", _ms(until), "–", "(the run's warning)"))
        rows.append((name, "max disk displacement", _um(disk), _um(paper.get("max_disk_displacement_m")),
                     _within(disk, paper.get("max_disk_displacement_m"))))
        if "base_share_min" in paper:
            rigid = summaries.get("I", {}).get("max_disk_displacement_m")
            if rigid is not None and disk:
                share = 1.0 - rigid / disk
                rows.append((name, "base share of the disk displacement, (II - I) / II", f"{share * 100:.0f} %",
                             "> 70 %", "✓" if share > paper["base_share_min"] else "✗"))
            spindle = s["base_displacement_spindle_max_m"] / disk if disk else 0.0
            rows.append((name, "base at the spindle / disk displacement (peaks)", f"{spindle * 100:.0f} %",
                         "– (Figs. 6, 7)", ""))
        if "disk_displacement_reduction" in paper and summaries.get("II", {}).get("max_disk_displacement_m"):
            cut = 1.0 - disk / summaries["II"]["max_disk_displacement_m"]
            rows.append((name, "disk displacement cut by the ramp (vs II)", f"{cut * 100:.0f} %", "≈ 30 %",
                         _within(cut, paper["disk_displacement_reduction"])))
        rows.append((name, "disk-ramp contact", _yes(s["ramp_contact"]), _yes(paper.get("ramp_contact")),
                     "✓" if paper.get("ramp_contact") is None or s["ramp_contact"] == paper["ramp_contact"] else "✗"))
        if "ramp_contact_first_time_s" in paper:
            rows.append((name, "first disk-ramp contact", _ms(s["ramp_contact_first_time_s"]),
                         _ms(paper["ramp_contact_first_time_s"]),
                         _within(s["ramp_contact_first_time_s"], paper["ramp_contact_first_time_s"])))
        rows.append((name, "clearance range", f"{_nm(s['min_clearance_m'])} … {_nm(s['max_clearance_m'])}",
                     f"max {_nm(paper['max_clearance_m'])}" if "max_clearance_m" in paper else "–",
                     _within(s["max_clearance_m"], paper.get("max_clearance_m"))))
        rows.append((name, "head-disk contact", _yes(s["head_disk_contact"]), _yes(paper.get("head_disk_contact")),
                     "✓" if paper.get("head_disk_contact") is None
                     or s["head_disk_contact"] == paper["head_disk_contact"] else "✗"))
        if s.get("head_disk_contact_events"):   # impulses: set by the drive, where peaks are set by the step
            rows.append((name, "head-disk contacts: events, total and largest impulse",
                         f"{s['head_disk_contact_events']}, {s['head_disk_contact_impulse_Ns'] * 1e6:.3g} µN s, "
                         f"{s['max_contact_event_impulse_Ns'] * 1e6:.3g} µN s", paper.get("contacts", "–"), ""))
        if "liftoff" in paper:
            rows.append((name, "slider lift-off", _yes(s["liftoff"]), _yes(paper["liftoff"]),
                         "✓" if s["liftoff"] == paper["liftoff"] else "✗"))
    return rows


def write_report(summaries: dict[str, dict], figures: dict[str, Path], folder: Path, notes: str = "") -> Path:
    """report.md in ``folder``: settings, the comparison table, the figures."""
    lines = ["# Operational shock study", ""]
    first = next(iter(summaries.values()))
    lines += [f"400 G-class shock: {first['shock']['pulse']} of {first['shock']['amplitude_g']:g} G, "
              f"{first['shock']['width_s'] * 1e3:g} ms from {first['shock']['start_s'] * 1e3:g} ms; "
              f"communication step {first['dt_s'] * 1e6:g} µs, {first['t_end_s'] * 1e3:g} ms simulated, "
              f"{first['coupling']['mode']} coupling.", ""]
    lines += ["| case | model | status | iterations/step (mean, max) | wall time |", "|---|---|---|---|---|"]
    for name, s in summaries.items():
        lines.append(f"| {name} | {s['description']} ({s['structure_model']}) | {s['status']} | "
                     f"{s['coupling']['mean_iterations']:.2f}, {s['coupling']['max_iterations']} | "
                     f"{s['wall_time_s']:.1f} s |")
    warned = [(name, w) for name, s in summaries.items() for w in s.get("warnings", [])]
    if warned:
        lines += ["", "**Warnings**", ""] + [f"- case {name}: {w}" for name, w in warned]
    lines += ["", "## Against the reference paper", "",
              f"✓: within {TOLERANCE * 100:.0f} % of the paper (or the same yes/no); ✗: not, with the deviation.", "",
              "| case | quantity | this run | paper | |", "|---|---|---|---|---|"]
    lines += [f"| {' | '.join(row)} |" for row in comparison_rows(summaries)]
    if notes:
        lines += ["", "## Why it differs", "", notes]
    lines += ["", "## Figures", ""]
    for key, path in figures.items():
        lines += [f"![{key}]({Path(path).relative_to(folder).as_posix() if Path(path).is_relative_to(folder) else path})", ""]
    path = folder / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path

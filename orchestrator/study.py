"""The study's figures and report from the per-case results a run left in its output folder."""
from __future__ import annotations

import json
from pathlib import Path

from .figures import all_figures
from .report import write_report
from .results import read_csv

#: what the report says about the remaining differences to the paper (docs/study.md has the detail)
NOTES = (
    "The drive is our own parametric model of a 5 mm, 2.5-inch drive, not the paper's ANSYS model: the "
    "paper gives neither the disk and floor thicknesses nor the suspension and bearing data, so peak "
    "displacements differ by the stiffness of those parts (docs/structure.md, docs/study.md). The air bearing "
    "is our femto design flown at the paper's operating point (docs/airbearing.md). Case I: the rigid-base "
    "response is quasi-static, so it scales with the disk's stiffness (our 0.635 mm glass disk moves about a "
    "quarter less). Cases II and III: our 0.8 mm floor without ribs, board or cover screws is softer than the "
    "paper's base, and the disk moves about 50 % more; the share the base adds, (II - I) / II, is above the "
    "paper's 70 % as in the paper. At the slider: the suspension's load beam is 30 um thick, the one default "
    "chosen with the coupled results in view (with 51 um, as until session 18, the slider lifts off by "
    "0.6-0.9 mm in cases II and III; docs/structure.md). With it the drive sits just at its lift-off "
    "threshold, as the paper's results imply for its drive: in case II the bearing's suction holds the "
    "slider through the pulse and a corner touches lightly, where the paper's clearance first "
    "rises by some 300 nm; in case III the ramp holding the disk pulls the slider off by about 10 um (the "
    "paper: about 6 um), a height that near the threshold is sensitive to every part of the suspension, and "
    "it comes back with big head-disk contacts, bounces of 0.4-0.5 N that the master resolves in sub-steps of "
    "a few nanoseconds (contacts.csv; docs/coupling.md, \"Resolved contacts\"). The trends the paper "
    "reports (ramp contact near 1.2 ms in case III cutting the disk displacement, clearance rising and the "
    "air bearing force falling under the positive shock, head-disk contact in cases II and III only, lift-off "
    "in case III only) are reproduced."
)


def write_study(out_dir: Path, case_names: list[str]) -> Path | None:
    """Figures and report.md for the cases that have results; None if none has."""
    out_dir = Path(out_dir)
    done = [n for n in case_names if (out_dir / n / "summary.json").is_file()]
    if not done:
        return None
    summaries = {n: json.loads((out_dir / n / "summary.json").read_text()) for n in done}
    runs = {n: read_csv(out_dir / n / "timeseries.csv") for n in done}
    clearance = next(iter(summaries.values())).get("ramp_clearance_m", 180e-6)
    figures = all_figures(runs, out_dir / "figures", clearance)
    return write_report(summaries, figures, out_dir, NOTES)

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
    "response is quasi-static, so it scales with the disk's stiffness (our 0.635 mm glass disk moves 24 % less). "
    "Cases II and III: our 0.8 mm floor without ribs, board or cover screws is softer than the paper's base, and "
    "the disk moves about 50 % more. At the slider, the suspension's inertia, the arm and (case III) the ramp "
    "holding the disk demand up to 18 mN of bearing tension around 1.36 ms (benchmarks/diagnose_liftoff.py), "
    "more than the design's sub-ambient suction (about 10 mN), so the slider lifts off in case II too. Once "
    "free, the suspension (10.2 N/m, no lift limiter, no contact with the cover in the model) unbends by about "
    "0.1 mm per mN of missing tension: 0.6-0.9 mm, not the paper's 6 um. It is all or nothing: the same "
    "structure with an idealised bearing does not lift off below about 298 G; a lighter load beam or a stiffer "
    "arm, both without a cited source in our model, would keep it on. The landing is a head slap at metres per "
    "second that the air film and the disk catch; the slider bounces and returns with head-disk contacts of up "
    "to a few newtons. The steps in contact are impact steps, which cannot add energy, so how much of the "
    "landing's energy a bounce keeps is set by the step rather than by the contact (docs/coupling.md, "
    "docs/study.md). The trends the paper reports (ramp contact near 1.2 ms in case III cutting the disk "
    "displacement, clearance rising and the air bearing force falling under the positive shock, head-disk "
    "contact in cases II and III only) are reproduced."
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

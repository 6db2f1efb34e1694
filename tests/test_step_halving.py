"""The master's lost-pass halving rules (orchestrator/coupling.py, docs/coupling.md "Step halving"), on a scripted pair.

Two stand-in FMUs (tests/standins.py): a structure whose outputs do not matter here, and a
bearing whose load over a step longer than ``longest`` swings between +-1000 N from pass to pass (a slider
that the step's trial loads throw microns into the disk and back: every pass leaves a relative residual
near 1), and is a constant load over shorter steps (the half steps converge at once). Reference: the
count of passes, by the rule's definition, and the steps the run takes.
"""
from __future__ import annotations

import pytest

from fmus.contract import ATTITUDE_NAMES, LOAD_NAMES
from orchestrator.coupling import RAMP_GAPS, UNKNOWNS, CouplingSettings, CoupledSystem
from orchestrator.ramp import RampContact
from standins import StandIn

PRELOAD = 24.5e-3


class _ValuesState(StandIn):
    """A stand-in whose state is its values and whose step changes nothing (the structure here: the master's
    passes only need its outputs to exist)."""

    def do_step(self, t, h):
        pass

    def get_state(self):
        return dict(self.values)

    def set_state(self, state):
        self.values = dict(state)


class _SwingingBearing(_ValuesState):
    """Over a step longer than ``longest`` its load swings between +-``swing`` N from pass to pass (its pass count
    survives a state restore); over shorter steps it is the preload."""

    def __init__(self, names, longest, swing):
        super().__init__(names)
        self.longest, self.swing, self.calls = longest, swing, 0

    def do_step(self, t, h):
        self.calls += 1
        load = PRELOAD if h <= self.longest else self.swing * (-1.0) ** self.calls
        self.values.update({LOAD_NAMES[0]: load, LOAD_NAMES[1]: 0.0, LOAD_NAMES[2]: 0.0})


def _system(lost_passes: int, longest: float, swing: float = 1000.0, **settings) -> CoupledSystem:
    structure = _ValuesState(list(UNKNOWNS) + list(ATTITUDE_NAMES) + list(RAMP_GAPS))
    structure.values.update({gap: 1e-4 for gap in RAMP_GAPS})
    statics = ["static.flying_height", "static.pitch", "static.roll"]
    bearing = _SwingingBearing(list(ATTITUDE_NAMES) + list(LOAD_NAMES) + ["bearing.contact_force"] + statics, longest,
                               swing)
    bearing.values.update({"static.flying_height": 10e-9, LOAD_NAMES[0]: PRELOAD})
    system = CoupledSystem(structure, bearing, RampContact(False, 1e5, 180e-6),
                           CouplingSettings(lost_passes=lost_passes, step_memory=False, **settings))
    system.start(0.0, 1e-5, {"static.preload": PRELOAD, "static.pitch_moment": 0.0, "static.roll_moment": 0.0},
                 {}, {})
    return system


@pytest.mark.parametrize("lost_passes", [2, 4])
def test_a_step_whose_first_passes_are_all_lost_is_halved_after_lost_passes_passes(lost_passes):
    """A 1 us step over which every pass is lost (bearing load +-1000 N against a 24.5 mN preload), its halves
    converging: the step is given up after exactly ``lost_passes`` passes, then each half takes the passes a
    converging step takes (the same as the whole step takes when it is short enough to converge)."""
    short = _system(lost_passes, longest=1e-6)
    converged = short.step(0.0, 1e-6)
    assert converged.substeps == 1
    system = _system(lost_passes, longest=0.6e-6)
    report = system.step(0.0, 1e-6)
    assert report.substeps == 2 and system.halved_steps == 1
    assert system.passes == lost_passes + 2 * converged.iterations
    assert report.iterations == 2 * converged.iterations     # the report counts the accepted sub-steps' passes


@pytest.mark.parametrize("swing, lost_load, given_up_after", [(1e4, 1e5, 1), (1e4, float("inf"), 2),
                                                               (1000.0, 1e5, 2)])
def test_a_first_pass_with_an_out_of_reach_load_halves_the_step_at_once(swing, lost_load, given_up_after):
    """lost_load: a 1 us step whose first pass returns 1e4 N, 4.1e5 preloads (the first pass of case II's landing
    returned 9e6 N of asperity contact), is given up after that pass, above lost_load = 1e5 preloads; with
    lost_load = inf, or a first load of 1000 N (4.1e4 preloads), after lost_passes = 2 passes. Reference: the
    pass count by the rules' definitions; the halves converge as before."""
    converged = _system(2, longest=1e-6, swing=swing).step(0.0, 1e-6)
    system = _system(2, longest=0.6e-6, swing=swing, lost_load=lost_load)
    report = system.step(0.0, 1e-6)
    assert report.substeps == 2 and system.halved_steps == 1
    assert system.passes == given_up_after + 2 * converged.iterations


def test_lost_passes_and_lost_load_are_validated():
    """At least two passes: one pass says nothing about where the iteration is going; a load bound must be
    positive (inf: the bound is off)."""
    with pytest.raises(ValueError, match="lost_passes"):
        CouplingSettings(lost_passes=1)
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="lost_load"):
            CouplingSettings(lost_load=bad)

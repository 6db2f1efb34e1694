"""Stand-in FMUs for tests of the master (orchestrator/coupling.py): the calls CoupledSystem makes on an Fmu."""
from __future__ import annotations

import numpy as np


class StandIn:
    """What the master calls on an FMU: refs by name, reals, set/get, setup; subclasses add do_step and states."""

    def __init__(self, names):
        self.variables = dict.fromkeys(names)
        self.values = dict.fromkeys(names, 0.0)
        self._names = list(names)

    def refs(self, names):
        return [self._names.index(n) for n in names]

    def set_reals(self, refs, values):
        for r, v in zip(refs, values):
            self.values[self._names[r]] = float(v)

    def get_reals(self, refs, names=None):
        return np.array([self.values[self._names[r]] for r in refs])

    def set(self, values):
        self.values.update(values)

    def get(self, name):
        return self.values[name]

    def setup(self, *args):
        pass

    enter_initialization = exit_initialization = setup

    def free_state(self, state):
        pass

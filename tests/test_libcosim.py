"""The coupled system (Structure + LinearBearing) in the Open Simulation Platform's libcosim.

libcosim runs the SSP package we export with its fixed-step (Jacobi) algorithm. References:

1. the same Jacobi scheme re-done on our fmpy wrapper with libcosim's time points
   (orchestrator.libcosim.jacobi_reference): libcosim must reproduce it bit for bit;
2. our loose (Gauss-Seidel) coupling at the same step. With our end-of-step input convention
   (docs/interface.md) libcosim's loop structure -> bearing -> structure is lagged by 2 steps,
   ours by 1; both errors are first order in h and proportional to the lag, so libcosim's error
   against the strong (monolithic) solution is twice ours, and |libcosim - loose| equals our own
   loose coupling error |loose - strong| to leading order. Stated tolerance: per variable
   max|libcosim - loose| <= 1.25 max|loose - strong| (the 25 % is the higher-order remainder,
   < 3 % measured at these steps; where the loose coupling has no error, the disk, 1e-9 of the range:
   the rounding another process adds to the structure's modal form), and for the slider attitude the
   difference halves with h (order 0.8 .. 1.3). The recorded bearing outputs are bounded only: libcosim records the
   bearing evaluated at the lagged attitude, which cancels part of the first-order term.

The step sizes are below the explicit schemes' stability limit (the 2-step lag halves it against
our loose coupling's ~0.4 us, docs/coupling.md).
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

libcosimpy = pytest.importorskip("libcosimpy", reason="libcosimpy is not installed (pip install libcosimpy)")

from orchestrator.build import RECIPES, build_fmu  # noqa: E402
from orchestrator.cases import Case, Shock  # noqa: E402
from orchestrator.coupling import CouplingSettings  # noqa: E402
from orchestrator.libcosim import jacobi_reference, run_libcosim  # noqa: E402
from orchestrator.results import read_csv  # noqa: E402
from orchestrator.run import RunSettings, run_case  # noqa: E402
from orchestrator.ssp import export_ssp  # noqa: E402

CASE = Case("II", "aluminum base, no ramp", "lumped-aluminum", ramp=False,
            shock=Shock(amplitude_g=100.0, width=2e-4, start=0.0))
T_END = 6e-5
OUTPUTS = {"structure": ["slider.flying_height", "slider.pitch", "disk.displacement"],
           "bearing": ["bearing.force", "bearing.pitch_moment"]}

#: Outputs computed on demand in initialization mode, as FMI 2.0 requires of InitialUnknowns
#: (a master reads them to set the other FMU's inputs before the first step). The shipped
#: ContractSlave computes them only in fmi2ExitInitializationMode; this is the fix proposed for
#: fmus/fmi/slave.py, applied here to test FMUs until it lands there.
INITIAL_OUTPUTS = '''
    def enter_initialization_mode(self):
        self._initializing = True

    def get_real(self, vrs):
        if getattr(self, "_initializing", False):
            self._guard("initialization", self._initialize)
        return super().get_real(vrs)

    def exit_initialization_mode(self):
        self._initializing = False
        super().exit_initialization_mode()
'''


@pytest.fixture(scope="module")
def init_fmus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("libcosim_fmus")
    return {kind: build_fmu(dataclasses.replace(RECIPES[kind], identifier=RECIPES[kind].identifier + "Init",
                                                class_body=INITIAL_OUTPUTS), folder)
            for kind in ("structure", "linear")}


def ours(fmus, tmp_path, mode: str, dt: float) -> dict[str, np.ndarray]:
    settings = RunSettings(t_end=T_END, dt=dt, coupling=CouplingSettings(mode=mode, tolerance=1e-11), progress=False)
    run_case(CASE, fmus["structure"], fmus["linear"], settings, tmp_path / mode)
    series = read_csv(tmp_path / mode / CASE.name / "timeseries.csv")
    return {f"{c}.{n}": series[n][1:] for c, names in OUTPUTS.items() for n in names}


def max_rel(a: np.ndarray, b: np.ndarray, reference: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(reference - reference[0])))


def test_libcosim_runs_our_package_and_agrees_with_our_loose_coupling(init_fmus, tmp_path):
    differences = []
    for dt in (5e-8, 2.5e-8):
        package = export_ssp(tmp_path / f"system_{dt:g}.ssp", init_fmus["structure"], init_fmus["linear"], CASE,
                             T_END, dt)
        cosim = run_libcosim(package, T_END, dt, OUTPUTS)
        jacobi = jacobi_reference(init_fmus["structure"], init_fmus["linear"], CASE, T_END, dt, OUTPUTS)
        for name in jacobi:
            assert np.array_equal(cosim[name], jacobi[name]), name
        loose = ours(init_fmus, tmp_path / f"{dt:g}", "loose", dt)
        strong = ours(init_fmus, tmp_path / f"{dt:g}", "strong", dt)
        row = {}
        for name, ref in strong.items():
            lag = max_rel(cosim[name], loose[name], ref)
            own = max_rel(loose[name], ref, ref)
            # up to the rounding another process adds to the structure's modal form (1e-10 of the range)
            assert lag <= max(1.25 * own, 1e-9), (dt, name, lag, own)
            row[name] = lag
        differences.append(row)
    for name in ("structure.slider.flying_height", "structure.slider.pitch"):
        order = np.log2(differences[0][name] / differences[1][name])
        assert 0.8 < order < 1.3, (name, differences)
    assert differences[0]["structure.slider.flying_height"] > 1e-4  # the lag is visible: the test can fail


def test_libcosim_starts_the_shipped_fmus_in_equilibrium(built_fmus, tmp_path):
    """No shock: a master that reads outputs during initialization must keep the static attitude."""
    case = dataclasses.replace(CASE, shock=Shock(pulse="none"))
    package = export_ssp(tmp_path / "rest.ssp", built_fmus["structure"], built_fmus["linear"], case, 1e-6, 1e-7)
    cosim = run_libcosim(package, 1e-6, 1e-7, {"structure": ["slider.flying_height"], "bearing": ["bearing.force"]})
    assert np.max(np.abs(cosim["structure.slider.flying_height"] - 11.2e-9)) < 1e-18
    assert np.max(np.abs(cosim["bearing.bearing.force"] - 24.5e-3)) < 1e-15

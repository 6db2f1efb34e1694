"""Our FMUs in a plain C FMI 2.0 host (tests/native/host.c): no libpython, no LD_PRELOAD, no env.

The host dlopen's each FMU's binaries/linux64/<id>.so and runs instantiate, setupExperiment,
initialization, doStep, get/setReal, get/set/serialize/deserialize/free FMUstate, terminate and
freeInstance. References: the same call sequence driven by fmpy in this Python process (values
must agree to 1e-12 of their range, the structure in its modal form to 1e-10: the same code on the same
inputs), the linear bearing's analytic force,
and the host's own check that a restored state repeats the steps bit for bit.
"""
from __future__ import annotations

import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from orchestrator.build import RECIPES, build_fmu
from orchestrator.fmu import Fmu

HOST_SOURCE = Path(__file__).parent / "native" / "host.c"
DT, STEPS = 1e-5, 40  # the structure's 400 G pulse starts at 0.5 ms: phases 2-4 are inside it

#: per FMU: the input the host sets after phase 1, its value, the outputs it prints, the steps
#: per phase; FMUs without an entry (recipes added later) get their first input 1 % off its
#: start, all outputs, 5 steps per phase (a Reynolds step is costly)
SCENARIOS = {
    "structure": ("bearing.force", 0.030, ["slider.flying_height", "slider.pitch", "disk.displacement",
                                          "ramp.top_gap", "base.total_acceleration"], STEPS),
    "linear": ("slider.flying_height", 12.2e-9, ["bearing.force", "bearing.pitch_moment", "bearing.min_clearance"],
               STEPS),
}


def scenario(fmu: Path, kind: str):
    if kind in SCENARIOS:
        return SCENARIOS[kind]
    md = read_model_description(str(fmu))
    first = next(v for v in md.modelVariables if v.causality == "input" and v.type == "Real")
    outputs = [v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    return first.name, float(first.start) * 1.01, outputs, 5


@pytest.fixture(scope="module")
def every_fmu(built_fmus, tmp_path_factory):
    """Every FMU of orchestrator.build.RECIPES (the session's builds, the others built here)."""
    folder = tmp_path_factory.mktemp("recipes")
    return {kind: built_fmus[kind] if kind in built_fmus else build_fmu(kind, folder) for kind in RECIPES}


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    cc = shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler (cc) on this machine: the native host cannot be built")
    exe = tmp_path_factory.mktemp("native") / "host"
    subprocess.run([cc, "-O1", "-Wall", "-Werror", str(HOST_SOURCE), "-o", str(exe), "-ldl"], check=True)
    return exe


def run_native(host: Path, fmu: Path, tmp: Path, kind: str) -> tuple[np.ndarray, str]:
    md = read_model_description(str(fmu))
    refs = {v.name: v.valueReference for v in md.modelVariables}
    name, value, outputs, steps = scenario(fmu, kind)
    unzipped = tmp / "unzipped"
    with zipfile.ZipFile(fmu) as z:
        z.extractall(unzipped)
    binary = unzipped / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    done = subprocess.run(
        [str(host), str(binary), md.guid, (unzipped / "resources").as_uri(), repr(DT), str(steps),
         str(refs[name]), repr(value), ",".join(str(refs[o]) for o in outputs)],
        capture_output=True, text=True, env={"PATH": "/usr/bin:/bin"}, timeout=300)
    assert done.returncode == 0, f"native host failed ({done.returncode}): {done.stderr[-2000:]}"
    lines = done.stdout.strip().splitlines()
    rows = np.array([[float(x) for x in line.split()] for line in lines[:-1]])
    return rows, lines[-1]


def run_fmpy(fmu: Path, kind: str) -> np.ndarray:
    """Phases 1 and 2 of the host, through fmpy in this process."""
    name, value, outputs, steps = scenario(fmu, kind)
    rows = []
    with Fmu(fmu, "fmpy") as f:
        f.setup(0.0)
        f.enter_initialization()
        f.exit_initialization()
        refs = f.refs(outputs)
        t = 0.0
        for phase in (1, 2):
            if phase == 2:
                f.set_reals(f.refs([name]), [value])
            for k in range(steps):
                f.do_step(t, DT)
                t += DT
                rows.append([phase, k, t, *f.get_reals(refs)])
    return np.array(rows)


@pytest.mark.parametrize("kind", list(RECIPES))
def test_native_c_host_runs_the_fmu_through_the_whole_life_cycle(host, every_fmu, tmp_path, kind):
    rows, last = run_native(host, every_fmu[kind], tmp_path, kind)
    assert last == "rollback-identical 1 deserialized-identical 1"
    _, _, outputs, steps = scenario(every_fmu[kind], kind)
    assert rows.shape == (4 * steps, 3 + len(outputs))
    expected = run_fmpy(every_fmu[kind], kind)
    # same numbers as in a Python host, to rounding: BLAS kernels may sum in another order in another
    # process (array alignment, threads); bit identity is checked within the host (rollback line). The
    # structure's modal form (its default) amplifies that rounding: the low modes' share of a port is summed
    # against the 25 MHz modes' terms (measured: 7e-12 of the pitch's range)
    assert np.array_equal(rows[: 2 * steps, :3], expected[:, :3])
    scale = np.max(np.abs(expected[:, 3:]), axis=0)
    rounding = 1e-10 if kind == "structure" else 1e-12
    assert np.all(np.abs(rows[: 2 * steps, 3:] - expected[:, 3:]) <= rounding * scale)
    phase2 = rows[steps: 2 * steps, 3:]
    assert not np.array_equal(rows[:steps, 3:], phase2)  # the input set after phase 1 changed the outputs
    if kind == "linear":  # F = F0 - K_11 (h - h0), K_11 = 1.2e6 N/m, 1 nm above the static height
        assert phase2[:, 0] == pytest.approx(24.5e-3 - 1.2e6 * 1e-9, rel=1e-12)


def test_the_fmu_binary_is_the_shim_and_needs_no_libpython(every_fmu, tmp_path):
    """The FMU's binary has no libpython among its DT_NEEDED libraries (it loads it at run time);
    pythonfmu's original is shipped beside it."""
    readelf = shutil.which("readelf")
    for fmu in every_fmu.values():
        md = read_model_description(str(fmu))
        identifier = md.coSimulation.modelIdentifier
        with zipfile.ZipFile(fmu) as z:
            names = z.namelist()
            assert f"binaries/linux64/pythonfmu/{identifier}.so" in names
            shim = Path(z.extract(f"binaries/linux64/{identifier}.so", tmp_path))
        if readelf:
            dynamic = subprocess.run([readelf, "-d", str(shim)], capture_output=True, text=True, check=True).stdout
            needed = [line for line in dynamic.splitlines() if "(NEEDED)" in line]
            assert needed and not any("python" in line for line in needed), needed


def test_without_a_compiler_the_build_keeps_the_plain_binary_and_says_so(tmp_path, monkeypatch):
    from orchestrator.build import build_fmu

    monkeypatch.setenv("CC", "no-such-compiler-hddshock")
    with pytest.warns(UserWarning, match="kept pythonfmu's plain binary.*no C compiler"):
        fmu = build_fmu("linear", tmp_path)
    with zipfile.ZipFile(fmu) as z:
        names = z.namelist()
    assert "binaries/linux64/LinearBearing.so" in names
    assert not any(n.startswith("binaries/linux64/pythonfmu/") for n in names)
    with Fmu(fmu, "plain") as f:  # still runs in a Python host
        f.setup(0.0)
        f.enter_initialization()
        f.exit_initialization()
        f.do_step(0.0, 1e-6)
        assert f.get("bearing.force") == pytest.approx(24.5e-3)

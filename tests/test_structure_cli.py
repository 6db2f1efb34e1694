"""``hddshock structure``: build from imported matrices (cached), JSON summary, bad input.

Reference: the CLI's JSON must agree with the library's reduced model of the same inputs
(full and reduced frequencies paired, sizes), and a second call must come from the cache.
The FE drive path of the CLI is exercised in the slow test (it builds and reduces the drive).
"""
from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.io
import scipy.sparse as sp

from fmus.structure.mor.grillage import grillage_matrices
from fmus.structure.reduced_model import ReducedModel
from orchestrator.cli import main

from test_importers import explicit_ports, write_hbmat, write_mapping


@pytest.fixture()
def export(tmp_path, monkeypatch):
    monkeypatch.setenv("HDDSHOCK_CACHE", str(tmp_path / "cache"))
    g = grillage_matrices(8, 6)
    scipy.io.mmwrite(str(tmp_path / "K.mtx"), sp.coo_matrix(g.K), symmetry="symmetric")
    write_hbmat(tmp_path / "M.matrix", g.M)
    write_mapping(tmp_path / "drive.mapping", g)
    ports = explicit_ports(g)
    ports["mapping"] = "drive.mapping"
    ports["damping"] = {"alpha": 50.0, "beta": 2e-9}
    (tmp_path / "ports.json").write_text(json.dumps(ports))
    return tmp_path


def test_build_from_imported_matrices_json_and_cache(export, capsys):
    args = ["structure", "build", "--from", str(export / "K.mtx"), str(export / "M.matrix"),
            "--ports", str(export / "ports.json"), "--f-target", "10000", "--json"]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("variant", "full_dof", "reduced_dof", "frequencies_hz", "reduced_frequencies_hz",
                "build_time_s", "reduction_time_s"):
        assert key in out
    assert out["variant"] == "imported" and out["cached"] is False
    assert out["full_dof"] == 3 * 63 - 12 + 5 and 0 < out["reduced_dof"] < out["full_dof"]
    assert len(out["frequencies_hz"]) == 20
    f, fr = np.array(out["frequencies_hz"]), np.array(out["reduced_frequencies_hz"], dtype=float)
    assert np.all(np.abs(fr[f < 5e3] / f[f < 5e3] - 1) < 0.005)
    model = ReducedModel.load(out["model_file"])
    assert model.n == out["reduced_dof"]
    assert main(args) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["cached"] is True and again["model_file"] == out["model_file"]


def test_build_errors_are_one_line_usage_errors(export, capsys):
    assert main(["structure", "build", "--from", str(export / "K.mtx")]) == 2
    assert "--from takes STIFFNESS MASS" in capsys.readouterr().err
    assert main(["structure", "build", "--from", str(export / "K.mtx"), str(export / "M.matrix")]) == 2
    assert "--ports" in capsys.readouterr().err
    assert main(["structure", "build", "--from", str(export / "nope.mtx"), str(export / "M.matrix"),
                 "--ports", str(export / "ports.json")]) == 2
    assert "nope.mtx: file not found" in capsys.readouterr().err
    (export / "bad.mtx").write_text("%%MatrixMarket matrix coordinate real general\n2 2 1\n1 1 x\n")
    assert main(["structure", "build", "--from", str(export / "bad.mtx"), str(export / "M.matrix"),
                 "--ports", str(export / "ports.json")]) == 2
    err = capsys.readouterr().err
    assert "bad.mtx:3" in err and "Traceback" not in err
    assert main(["structure", "build", "--refine", "0"]) == 2
    assert "--refine" in capsys.readouterr().err


@pytest.mark.slow
def test_build_drive_json(tmp_path, monkeypatch, capsys):
    """The built-in drive through the CLI (builds and reduces the FE model: minutes)."""
    monkeypatch.setenv("HDDSHOCK_CACHE", str(tmp_path))
    assert main(["structure", "build", "--variant", "rigid", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["variant"] == "rigid" and out["reduced_dof"] < out["full_dof"]
    assert main(["structure", "modes", "--out", str(tmp_path / "modes"), "--count", "6", "--plot", "2"]) == 0
    assert (tmp_path / "modes" / "mode_01.png").is_file()


@pytest.mark.parametrize("flag", ["--tol", "--rtol"])
@pytest.mark.parametrize("value", ["0", "-0.001", "nan"])
def test_size_rule_tolerances_must_be_positive(export, capsys, flag, value):
    """A non-positive (or NaN) size-rule tolerance is a one-line usage error naming the flag, raised
    before anything is built."""
    assert main(["structure", "build", "--variant", "rigid", flag, value]) == 2
    err = capsys.readouterr().err
    assert flag in err and "positive" in err and "Traceback" not in err


def test_rtol_reaches_the_size_rule_cache_key_and_json(export, capsys):
    """--tol and --rtol are passed to the reduction's size rule (a looser rule gives a smaller or
    equal model), echoed in --json, and part of the cache key (a different rtol is not served the
    cached model of another)."""
    base = ["structure", "build", "--from", str(export / "K.mtx"), str(export / "M.matrix"),
            "--ports", str(export / "ports.json"), "--f-target", "10000", "--json"]
    assert main(base + ["--tol", "1e-3", "--rtol", "0.05"]) == 0
    tight = json.loads(capsys.readouterr().out)
    assert main(base + ["--tol", "1e-1", "--rtol", "0.5"]) == 0
    loose = json.loads(capsys.readouterr().out)
    assert (tight["tol"], tight["rtol"]) == (1e-3, 0.05) and (loose["tol"], loose["rtol"]) == (0.1, 0.5)
    assert loose["cached"] is False and loose["model_file"] != tight["model_file"]
    assert loose["reduced_dof"] <= tight["reduced_dof"]
    assert ReducedModel.load(loose["model_file"]).info["rtol"] == 0.5

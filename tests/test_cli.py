"""The `birod` CLI: default scene, result files, exit codes 0 / 1 / 2, nothing written on bad input."""
import json
import subprocess
import sys

import numpy as np
import pytest

from birod_ocp.cli import main

from malformed_cases import CASES


def test_default_scene_solves_and_writes(tmp_path, capsys):
    out = tmp_path / "birod-out"
    assert main(["solve", "--out", str(out)]) == 0
    rec = json.loads((out / "result.json").read_text())
    assert rec["success"] is True and rec["status"] == "success"
    for key in ("model", "effects", "nlp", "timing", "iterations", "max_residual", "error_estimate", "summary"):
        assert key in rec
    assert rec["nlp"]["variables"] > 0 and rec["nlp"]["constraints"] > 0
    assert rec["max_residual"] <= 1e-10
    data = np.load(out / "solution.npz")
    for k in ("s0", "S", "r", "N3", "alpha", "alpha_minus", "alpha_plus", "n3_minus", "n3_plus"):
        assert k in data and np.all(np.isfinite(data[k]))
    # the tensions add up to the birod tension (4.4) in the written samples
    assert np.allclose(data["n3_minus"] + data["n3_plus"], data["N3"], atol=1e-12)
    assert (out / "line.png").stat().st_size > 0
    assert "wrote" in capsys.readouterr().out


def test_solver_failure_exit_1(tmp_path, capsys):
    out = tmp_path / "o"
    code = main(["solve", "--out", str(out), "--set", "solve.max_iter=1", "--no-plots"])
    assert code == 1
    rec = json.loads((out / "result.json").read_text())
    assert rec["success"] is False and rec["status"] == "max_iter"
    assert "solve.max_iter" in capsys.readouterr().err


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_malformed_scene_exit_2_nothing_written(tmp_path, capsys, case):
    ident, text, keypath, line = case[:4]
    scene = tmp_path / "scene.yaml"
    scene.write_text(text)
    out = tmp_path / "out"
    code = main(["solve", str(scene), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert keypath in err
    assert not out.exists()


def test_bad_override_and_missing_file(tmp_path, capsys):
    assert main(["solve", "--out", str(tmp_path / "o"), "--set", "solve.intervalz=3"]) == 2
    assert "solve.intervalz" in capsys.readouterr().err
    assert main(["validate", str(tmp_path / "nope.yaml")]) == 2
    assert not (tmp_path / "o").exists()


def test_no_traceback_for_user_mistakes(tmp_path):
    scene = tmp_path / "s.yaml"
    scene.write_text("model: line\nrods: {minus: {length: -1}}\n")
    p = subprocess.run([sys.executable, "-m", "birod_ocp.cli", "validate", str(scene)],
                       capture_output=True, text=True)
    assert p.returncode == 2
    assert "Traceback" not in p.stderr and "rods.minus" in p.stderr

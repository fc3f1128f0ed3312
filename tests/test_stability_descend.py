"""Issue 13, item 3: `solve.descend: true` and `birod solve --descend` leave an unstable
equilibrium for a stable neighbour (birod_ocp.stability.descend.descend_result).

The issue's column: planar, minus rod inextensible (bend 0.01), plus rod bend 0.02, stretch 1000,
a = 0.01 (K = 0.13, (5.26)), L = 1, clamped at S = 0, a dead end force 5.8 x the Euler load
P_E = pi^2 K / (4 L^2) and no end moment. The straight state is solved first (index 1); the
buckled one it descends to is Euler's elastica with a free end, theta(0) = 0, theta'(L) = 0:
K theta'' + P sin theta = 0, whose first integral gives L sqrt(P/K) = K(m), m = sin^2(theta_L/2)
(complete elliptic integral), so theta_L = 2 arcsin sqrt(m) = 2.95823 (scipy ellipk + brentq).
TIP_ABS 1e-6: measured |end_angle| - theta_L = 3e-11 on 30 intervals of degree 3 (the minus rod is
inextensible, so the elastica is exact for this birod); 1e-6 leaves margin for the mesh and the
solver tolerance 1e-10 and still tells the elastica from any other shape (the next mode differs
by O(1) rad).
"""
import json
import subprocess
import sys

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import ellipk

from birod_ocp import Problem, load_scenes

K = 0.13
P = 5.8 * np.pi**2 * K / 4
TIP_ABS = 1e-6
COLUMN = f"""
name: column
model: planar
rods:
  minus: {{length: 1.0, inextensible: true, stiffness: {{bend: 0.01}}}}
  plus: {{length: 1.0, stiffness: {{stretch: 1000.0, bend: 0.02}}}}
attachment: {{distance: 0.01}}
boundary: {{start: clamped, end: {{force: [{-P!r}, 0.0], moment: 0.0}}}}
solve: {{degree: 3, intervals: 30, tolerance: 1.0e-10, homotopy: off}}
"""


def elastica_tip_angle():
    m = brentq(lambda m: ellipk(m) - np.sqrt(P / K), 0.5, 1 - 1e-15, xtol=1e-15)
    return 2 * np.arcsin(np.sqrt(m))


def birod(*args):
    return subprocess.run([sys.executable, "-m", "birod_ocp.cli", *args], capture_output=True, text=True)


@pytest.mark.parametrize("how", [["--descend"], ["--set", "solve.descend=true"]])
def test_the_unstable_column_buckles_with_descend(tmp_path, how):
    f = tmp_path / "col.yaml"
    f.write_text(COLUMN)
    out = tmp_path / "out"
    p = birod("solve", str(f), "--out", str(out), "--no-plots", *how)
    assert p.returncode == 0, p.stderr
    assert "stability: index 0 (stable)" in p.stdout and "descended from index 1" in p.stdout
    data = json.loads((out / "result.json").read_text())
    st = data["stability"]
    assert data["success"] and st["index"] == 0 and st["stable"] is True
    d = st["descended"]
    assert d["from_index"] == 1 and d["to_index"] == 0 and d["descents"] == 1
    assert d["to_energy"] < d["from_energy"]
    assert "Descended (solve.descend) from an unstable equilibrium (index 1" in data["message"]
    assert abs(data["summary"]["end_angle"]) == pytest.approx(elastica_tip_angle(), abs=TIP_ABS)


def test_without_descend_the_straight_state_stays_and_a_stable_result_is_untouched(tmp_path):
    f = tmp_path / "col.yaml"
    f.write_text(COLUMN)
    sc = load_scenes(str(f))[0]
    straight = Problem(sc).solve_scene_settings()
    assert straight.stability["index"] == 1 and "descended" not in straight.stability
    assert abs(straight.summary["end_angle"]) < 1e-8
    sc = load_scenes(str(f), overrides=["solve.descend=true", f"boundary.end={{force: [{-0.5 * P / 5.8}, 0.0], "
                                                               "moment: 0.0}"])[0]
    res = Problem(sc).solve_scene_settings()  # below the Euler load: stable, nothing to do
    assert res.stability["index"] == 0 and "descended" not in res.stability and "Descended" not in res.message


def test_descend_key_is_validated(tmp_path):
    f = tmp_path / "col.yaml"
    f.write_text(COLUMN.replace("homotopy: off}", "homotopy: off, descend: maybe}"))
    p = birod("validate", str(f))
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert "solve.descend" in p.stderr and "maybe" in p.stderr

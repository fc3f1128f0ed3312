"""Issue 7: the pitchfork of a growing homogeneous 3D birod, detected by the sweep driver, agrees
with the hill/M boundary of V(theta) computed independently: g* = 2 + sqrt(3) from (7.9) with
U2 = 0, Gamma = 2/3 (errata E9: A = B with A = (1 - Gamma)(g^2 + 1/g), B = 1 + g)."""
from pathlib import Path

import numpy as np
import pytest

from birod_ocp.scene import load_scenes
from birod_ocp.sweep import run_sweep

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_3d_pitchfork_at_the_hill_M_boundary():
    scene = load_scenes(ROOT / "configs" / "sweep-pitchfork-3d.yaml")[0]
    res = run_sweep(scene)
    assert res.success, res.message
    points = sorted(e["parameter"] for e in res.events if e["type"] == "branch_point")
    assert points, "no branch point detected"
    g_star = 2 + np.sqrt(3)
    assert points[0] == pytest.approx(g_star, rel=1e-3)
    # the next ones are the k-oscillating branches (kappa L / pi = k), all after g*
    assert all(p > g_star for p in points[1:])

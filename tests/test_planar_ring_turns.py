"""The planar closed ring's turning direction (issue 14): boundary: {closed: {turns: n}} closes the
ring with theta(L) = theta(0) + 2 pi n; `closed` alone is n = 1. Both directions of a ring whose
plus rod is 10 % longer: the lower-energy one turns with the sign of the reference curvature and has
the longer rod outside -- decided by the energy, independently of the model's sign conventions."""
import numpy as np
import pytest

from birod_ocp.errors import SceneError
from birod_ocp.problem import Problem
from birod_ocp.scene import load_scene_text

RING = """
model: planar
rods:
  minus: {{length: 2.0, stiffness: {{stretch: 1.0, bend: 0.01}}}}
  plus: {{length: 2.2, stiffness: {{stretch: 2.0, bend: 0.03}}}}
attachment: {{distance: 0.1}}
boundary: {boundary}
solve: {{degree: 4, intervals: 40, tolerance: 1.0e-10}}
"""


def ring(boundary):
    prob = Problem(load_scene_text(RING.format(boundary=boundary))[0])
    res = prob.solve()
    assert res.success, res.message
    return prob, res


def test_both_turning_directions_and_the_lower_energy_one():
    rings = {n: ring(f"{{closed: {{turns: {n}}}}}") for n in (1, -1)}
    E = {n: r.summary["elastic_energy"] for n, (p, r) in rings.items()}
    low = min(E, key=E.get)
    assert E[-low] > 1.1 * E[low]  # clearly distinct (measured 0.479 vs 0.397, ratio 1.20)
    uhat = rings[low][1].summary["reference_curvature_uhat2"]
    uhat = uhat["mean"] if isinstance(uhat, dict) else uhat
    assert np.sign(uhat) == low  # the lower-energy ring turns with the reference curvature
    for n, (prob, res) in rings.items():
        d = prob.samples(res, 81)
        assert d["theta"][-1] - d["theta"][0] == pytest.approx(2 * np.pi * n, abs=1e-9)
        radius = {k: np.hypot(d[f"x_{k}"] - d[f"x_{k}"][:-1].mean(), d[f"y_{k}"] - d[f"y_{k}"][:-1].mean()).mean()
                  for k in ("minus", "plus")}
        assert (radius["plus"] > radius["minus"]) == (n == low)  # longer rod outside <=> lower energy
    # `closed` is one counter-clockwise turn: the same ring as turns: 1; 'auto' picks the lower one
    p1, r1 = ring("closed")
    assert r1.summary["elastic_energy"] == pytest.approx(E[1], rel=1e-12)
    pa, ra = ring("{closed: {turns: auto}}")
    assert pa.model.turns == low and ra.summary["elastic_energy"] == pytest.approx(E[low], rel=1e-12)


def test_turns_zero_is_refused():
    with pytest.raises(SceneError) as info:
        load_scene_text(RING.format(boundary="{closed: {turns: 0}}"))
    assert info.value.keypath == "boundary.closed.turns"

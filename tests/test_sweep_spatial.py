"""Issue 7: the pitchfork of a growing homogeneous 3D birod (configs/sweep-pitchfork-3d.yaml:
identical inextensible rods, U2 = 0, Gamma = 2/3, free glue and ends, g = t), swept by the driver:
the detected branch point against the hill/M boundary (7.9), both helical branches followed
against theta*(g) from the corrected V(theta) (errata E9), and the even-crossing guard.

Tolerances, each justified:
BP_RTOL 1e-3: the issue's requirement. The critical mode at g* is uniform in theta, which the
    collocation represents exactly, so only the location bracket (1e-7 of the span) limits the
    agreement: measured ~1e-9.
HELIX_RTOL = CLOSED_FORM_RTOL (1e-8): a helix (uniform theta) is a constant state of the
    collocation equations, exact up to the solver tolerance 1e-10; the residual is amplified into
    theta by 1 / V''(theta*) ~ 1 / (A sin^2 theta*) <= 10 at the compared points (g >= 3.8);
    measured ~1e-11.
LOCATE_ABS 1e-6: the same branch point located by the same test function from two different
    brackets; each location is converged to 1e-7 of a span <= 0.2 (2e-8); 1e-6 leaves margin
    and is far below the 0.039 separation of the two points.
"""
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from birod_ocp.scene import load_scenes
from birod_ocp.sweep import run_sweep
from tolerances import CLOSED_FORM_RTOL
from examples_loader import load_example

ROOT = Path(__file__).resolve().parents[1]
G_STAR = 2 + np.sqrt(3)  # (7.9) with U2 = 0, Gamma = 2/3 (E9): g^2 - 4 g + 1 = 0
BP_RTOL, HELIX_RTOL, LOCATE_ABS = 1e-3, CLOSED_FORM_RTOL, 1e-6


def scene(*overrides):
    return load_scenes(ROOT / "configs" / "sweep-pitchfork-3d.yaml", overrides=list(overrides))[0]



def theta_star(g, gamma=2 / 3, b=1.0, E=1.0, a_u2=0.0):
    """Root in (0, pi/2) of V'(theta) = -B sin theta + (A/2) sin 2 theta for the corrected
    V = B cos theta - (A/4) cos 2 theta (E9), identical rods: A = g^2 (b - Gamma) E + (b - Gamma) E / g,
    B = g b E (1 - a u2) + b E (1 - a u2); found numerically (not from cos theta = B/A)."""
    A = g**2 * (b - gamma) * E + (b - gamma) * E / g
    B = g * b * E * (1 - a_u2) + b * E * (1 - a_u2)
    dV = lambda th: -B * np.sin(th) + 0.5 * A * np.sin(2 * th)
    return brentq(dV, 1e-9, np.pi / 2, xtol=1e-15, rtol=1e-15)


@pytest.mark.slow
def test_3d_pitchfork_both_helical_branches_at_theta_star(tmp_path):
    path, res, bps = load_example("sweep_pitchfork_3d").main(
        tmp_path, overrides=["sweep.from=3.6", "sweep.to=3.85", "sweep.steps=5"])
    assert res.success, res.message
    assert path.stat().st_size > 0 and (tmp_path / "sweep-pitchfork-3d" / "bifurcation.png").is_file()
    assert bps[0] == pytest.approx(G_STAR, rel=BP_RTOL)
    assert len(bps) == 2 and bps[1] > G_STAR  # then the first k-oscillating one, 3.771
    # switch_branches: 1 -> both helical branches of the first branch point only
    assert {s.branch for s in res.steps} == {0, 1, 2}
    theta = {}
    for b in (1, 2):
        steps = [s for s in res.steps if s.branch == b]
        assert min(s.parameter for s in steps) > bps[0] and steps[-1].parameter == 3.85
        compared = [s for s in steps if s.milestone and s.parameter >= 3.8]
        assert len(compared) >= 2
        for s in compared:
            th = s.summary["theta"]
            assert th["max"] - th["min"] < 1e-8 * abs(th["mean"])  # uniform: a helix (7.2)
            assert abs(th["mean"]) == pytest.approx(theta_star(s.parameter), rel=HELIX_RTOL)
            theta[b, s.parameter] = th["mean"], s.summary["elastic_energy"]
    for (b, g), (th, e) in theta.items():
        if b == 1:  # mirror images: opposite theta, the same energy
            assert th * theta[2, g][0] < 0 and th == pytest.approx(-theta[2, g][0], rel=HELIX_RTOL)
            assert e == pytest.approx(theta[2, g][1], rel=HELIX_RTOL)


@pytest.mark.slow
def test_even_crossing_guard_finds_two_branch_points_in_one_step():
    """Steps 3.6 -> 3.7 -> 3.8: the second holds g* = 3.732 and the first k-oscillating branch
    point 3.771, so det G_V has the same sign at both ends of it. Without the stability index
    (solve.stability off: the guard is what remains; with the index the step is subdivided by
    crossings.py, tests/test_sweep_crossings.py)."""
    sc = scene("sweep.switch_branches=false", "solve.stability=off")
    coarse = dict(start=3.6, stop=3.8, steps=2)
    bp = lambda r: [e["parameter"] for e in r.events if e["type"] == "branch_point"]
    off = run_sweep(sc, control={"guard_min": 0}, **coarse)
    assert off.success and bp(off) == []  # masked: the sign test alone sees nothing
    on = run_sweep(sc, **coarse)
    fine = run_sweep(sc, start=3.7, stop=3.8, steps=10, control={"guard_min": 0})  # 0.01 apart: no masking
    assert on.success and len(bp(fine)) == 2
    assert bp(on) == pytest.approx(bp(fine), abs=LOCATE_ABS)
    assert bp(on)[0] == pytest.approx(G_STAR, rel=BP_RTOL)
    assert len(on.steps) < len(fine.steps)  # refined only where needed

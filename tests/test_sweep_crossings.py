"""Issue 13, item 4: every branch point found in sweeps, from the change of the stability index
between accepted steps (birod_ocp/continuation/crossings.py).

Reference (independent of the collocation, the Hessian, det G_V and the sweep): the straight state
theta = 0 of the homogeneous inextensible 3D birod of configs/sweep-pitchfork-3d.yaml (identical
rods, bend stiffness E = 1 in both directions, twist ratio Gamma = 2/3, free glue and ends,
L0 = 6 the minus rod's length, g = dS+/dS-) has the reduced energy per unit S- (Sec. 7.3)
    L(theta, theta') = (1/2) E theta'^2 / (1 + g) - V(theta),  V = B cos theta - (A/4) cos 2 theta,
    A = (1 - Gamma)(g^2 + 1/g),  B = 1 + g                       (E9, errata)
The theta'^2 coefficient: theta' is the difference of the two rods' curvatures about the common
axis d1, u1- = q1 (per S-) and u1+ = (q1 + theta')/g (per S+); minimising the energy per unit
S-, (E/2)(q1^2 + (q1 + theta')^2 / g), over q1 gives q1 = -theta'/(1 + g) and (E/2) theta'^2/(1 + g)
(checked against models.homogeneous.reduced_lagrangian: 1/3, 1/4, 1/5 at g = 2, 3, 4). The second
variation about theta = 0, int (E/(1+g)) phi'^2 + (B - A) phi^2 with free (Neumann) ends, has the
eigenfunctions cos(k pi s/L0), so the straight state's k-th eigenvalue crosses zero where
    A - B = (k pi / L0)^2 / (1 + g),   k = 0, 1, 2, ...          (R)
k = 0 is the hill/M boundary g^2 - 4 g + 1 = 0 (g* = 2 + sqrt 3); on g in [1, 5] there are eight
roots (k = 0..7), found here by brentq.

BP_ABS 1e-6 (the issue's requirement): measured |located - (R)| <= 3.3e-7 on 20 intervals of
degree 4 (the cos(7 pi s / L0) mode has 3.5 wavelengths per 20 intervals: discretisation error
~3e-7) plus the Illinois bracket (1e-7 of the span = 4e-7, but converged far below it in
practice).
"""
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.optimize import brentq

from birod_ocp.scene import load_scenes
from birod_ocp.sweep import run_sweep
from birod_ocp.continuation.control import Cursor, StepControl
from birod_ocp.continuation.crossings import DEGENERATE_RTOL, crossing_check, degenerate
from birod_ocp.continuation.natural import natural_step

ROOT = Path(__file__).resolve().parents[1]
BP_ABS = 1e-6
GAMMA, L0 = 2 / 3, 6.0


def reference_branch_points(lo=1.0, hi=5.0):
    def f(g, k):
        return (1 - GAMMA) * (g**2 + 1 / g) - (1 + g) - (k * np.pi / L0) ** 2 / (1 + g)

    out = []
    for k in range(20):
        if f(hi, k) < 0:
            break
        out.append(brentq(f, max(lo, 2.0), hi, args=(k,), xtol=1e-14))  # f < 0 at g = 2 for every k
    return out


def branch_points(res):
    return [e for e in res.events if e["type"] == "branch_point"]


def test_reference_roots():
    ref = reference_branch_points()
    assert len(ref) == 8 and ref[0] == pytest.approx(2 + np.sqrt(3), abs=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("steps, control", [(20, {}), (4, {"guard_min": 0})])
def test_pitchfork_sweep_finds_every_branch_point_of_the_straight_state(steps, control):
    """The default 20-step sweep (steps of 0.2: 3.6 -> 3.8 holds g* and 3.7709) and a 4-step one
    with the even-crossing guard off (one step of 1 over [3, 4] holds four crossings): the index
    alone subdivides until each crossing is alone, so all eight are found, each a simple crossing
    (multiplicity 1, located on det G_V), and the index counts them. Without the index
    (solve.stability off) the same 4-step sweep finds 4 of the 8 (measured; 20 steps with the
    guard off: 6 of 8). ~7 s each: the stability assessment of ~30 solves on 20 intervals."""
    sc = load_scenes(ROOT / "configs" / "sweep-pitchfork-3d.yaml", overrides=["sweep.switch_branches=false"])[0]
    res = run_sweep(sc, steps=steps, control=control)
    assert res.success, res.message
    bps = branch_points(res)
    ref = reference_branch_points()
    assert [e["parameter"] for e in bps] == pytest.approx(ref, abs=BP_ABS)
    assert all(e["multiplicity"] == 1 for e in bps)
    idx = [s.summary["stability"]["index"] for s in res.steps]
    assert idx[0] == 0 and idx[-1] == len(ref)
    assert all(abs(b - a) <= 1 for a, b in zip(idx, idx[1:]))  # every crossing isolated in a step


def test_crossing_check_rule():
    """(X2): consistent iff n <= 1 and n = number of sign flips mod 2; unknown index: consistent."""
    assert crossing_check(0, 0, 0) == (0, True)
    assert crossing_check(0, 1, 1) == (1, True)
    assert crossing_check(3, 2, 1) == (1, True)
    assert crossing_check(0, 2, 0) == (2, False)
    assert crossing_check(0, 1, 0) == (1, False)
    assert crossing_check(0, 0, 1) == (0, False)
    assert crossing_check(None, 2, 0) == (None, True)
    # a fold and a branch point in one arclength step: flips = 2, index back where it was
    assert crossing_check(1, 1, 2) == (0, True)


def test_degenerate_groups():
    v = [-1.0, 2.0, 2.0 * (1 + 0.1 * DEGENERATE_RTOL), 5.0]
    assert degenerate(1, v, 3, [-3.0, -1.5, -1.5, 4.0])
    assert not degenerate(1, v, 3, [-3.0, -1.5, -1.4, 4.0])  # distinct at one end: subdivide
    assert not degenerate(1, v, 2, v)                         # a single crossing is never 'degenerate'


class FakePath:
    """A synthetic path: G_V = diag(mu_i(lam)), mu_i = c_i - lam (sign det G_V = prod sign mu_i),
    the 'equilibrium' x constant, and the stability block's spectrum exactly mu (so the index is
    #{c_i < lam}). Exercises the natural step's index logic alone, with known crossings c_i."""
    label = "lam"
    rebuilds = False

    def __init__(self, c):
        self.c = np.asarray(sorted(c), float)
        self.solves = 0

    def _res(self, lam, with_stability=True):
        mu = np.sort(self.c - lam)
        st = {"index": int(np.count_nonzero(mu < 0)), "lowest_eigenvalues": list(mu)} if with_stability else None
        raw = {"x": np.ones(3), "lam_x": np.zeros(3), "lam_g": np.zeros(3)}
        return SimpleNamespace(success=True, raw=raw, status="solved", message="", iterations=1, summary={},
                               stability=st, lam=lam)

    def solve(self, lam, guess=None, finish=True):
        self.solves += 1
        prob = SimpleNamespace(assess_stability=lambda r: self._res(r.lam))
        return self._res(lam, with_stability=finish), prob

    def jacobians(self, x, lam):
        return np.diag(self.c - lam), None

    def clip(self, x):
        return x


def run_fake(c, stop=1.0, h=1.0):
    path = FakePath(c)
    ctl = StepControl(first=h, max_step=h, min_step=1e-9, span=stop, guard_min=0.0)
    r0 = path._res(0.0)
    cur = Cursor(0, "natural", 0.0, r0.raw, h, test=int(np.sign(np.prod(path.c))), sigma=None,
                 index=r0.stability["index"], eigs=r0.stability["lowest_eigenvalues"])
    events, indices = [], [cur.index]
    while not cur.done:
        out = natural_step(path, cur, ctl, [stop], 1.0, True, False)
        assert out.failure is None
        cur = out.cursor
        events += out.events
        indices.append(cur.index)
    return events, indices, path.solves


def test_one_step_over_a_double_and_two_close_crossings():
    """Crossings at 0.31 (a double eigenvalue, as from a symmetry), 0.4987 and 0.5213, inside one step
    0 -> 1: the index jumps 0 -> 4. Subdivision isolates 0.4987 and 0.5213 (each located on det G_V);
    the double one is recognised as such (equal eigenvalues at both ends) instead of being
    subdivided down to the floor, and located on its eigenvalue with multiplicity 2."""
    events, indices, solves = run_fake([0.31, 0.31, 0.4987, 0.5213, 3.0])
    assert [(e["multiplicity"], e.get("located_by", "det")) for e in events] == [(2, "eigenvalue"), (1, "det"),
                                                                                 (1, "det")]
    # located to the Illinois bracket, locate_tol = 1e-7 of the span (1 here)
    assert [e["parameter"] for e in events] == pytest.approx([0.31, 0.4987, 0.5213], abs=1e-6)
    assert indices[-1] == 4
    assert solves < 80  # measured 55; 104 when the double eigenvalue is subdivided to the floor


def test_crossings_closer_than_the_floor_are_one_event_of_their_multiplicity():
    # 2e-6 apart: distinct eigenvalues (5e-6 relative), below the floor 1e-5
    events, indices, _ = run_fake([0.4, 0.400002, 3.0])
    assert len(events) == 1 and events[0]["multiplicity"] == 2
    assert events[0]["parameter"] == pytest.approx(0.4, abs=1e-6)
    assert "not separated" in events[0]["note"]

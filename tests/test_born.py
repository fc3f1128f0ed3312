"""The born route of the frustration path (strategy/born.py, issue 22): the spatial reflection,
the switch onto a born branch and the route's own completeness, against the analytic enumeration
of Sec. 7.3 (homogeneous birods: strategy/branches.py, independent of deflation and of the path).

Fig. 15's birod on 20 intervals (the mesh of the benchmark's first row): the route, not the mesh,
is under test; tests/test_deflation_3d.py checks the configs' own 60 intervals."""
import numpy as np
import pytest

from birod_ocp import Problem, load_scenes
from birod_ocp.strategy import born
from birod_ocp.strategy.deflation import SAME_BRANCH, Deflation, mirror_signs
from birod_ocp.strategy.equilibria import solve_all
from birod_ocp.strategy.frustration import FRUSTRATION, frustration_problem

FIG15 = "configs/fig15-16-large-u2.yaml"


@pytest.fixture(scope="module")
def fig15():
    prob = Problem(load_scenes(FIG15, overrides=["solve.intervals=20"])[0])
    return prob, prob.spec.branches.enumerate(prob)


def test_the_spatial_reflection_maps_each_analytic_state_onto_its_mirror_image(fig15):
    """R (y -> -y with the frame conjugated and theta -> -theta: models/spatial.py mirror_odd) maps
    every analytic state onto a root of the equations: each k-oscillating state onto the one with
    -theta (which the enumeration does not list), the right-handed helix onto the left-handed one,
    the planar state onto itself. The residual at R x is the solver's rounding (1e-10 tolerance in
    scaled rows; R only permutes signs of rows): 1e-9 leaves a margin of 10; a wrong sign on any
    state field leaves O(1) residuals (measured: 6.5 .. 29 for each single field left out)."""
    prob, analytic = fig15
    R = mirror_signs(prob)
    assert R is not None
    g = prob.solver.newton
    p = np.atleast_1d(prob.parameters(None))
    helices = []
    for b in analytic:
        x = np.asarray(b.result.raw["x"], float)
        assert np.max(np.abs(g.residual(R * x, p))) < 1e-9, (b.kind, b.k)
        if b.kind == "helix":
            helices.append(x)
        if b.kind == "planar":
            assert np.sqrt(np.mean((R * x - x) ** 2)) <= SAME_BRANCH  # symmetric: its own image
    assert len(helices) == 2
    # the two helices are each other's image (to the solver's rounding, amplified by the condition ~1e2)
    assert np.sqrt(np.mean((R * helices[0] - helices[1]) ** 2)) < 1e-8


def test_a_switch_from_the_bracket_above_a_birth_lands_on_the_born_branch_near_it(fig15):
    """The helices are born where the planar state's first eigenvalue crosses zero (lam_u ~ 0.7407
    at 20 intervals: between 0.734 and 0.742, its index 0 and 1 there). From the planar state at
    the bracket's top, along its unstable mode, at amplitude a with lam free, the bordered Newton
    converges onto the born branch at a lam inside the bracket (a pitchfork: lam - lam* ~ a^2) and
    at amplitude a (to the Newton tolerance); walked to lam_u = 1 it is a helix of the enumeration."""
    prob, analytic = fig15
    fprob = frustration_problem(prob)
    held = dict(zip(prob.bvp.p_names, prob.parameters(None)))
    arc = born.Arc(fprob, held, FRUSTRATION)
    lo, hi = 0.734375, 0.7421875
    x1 = prob.solve().raw["x"]
    x_lo, ok_lo = arc.solve_at(x1, lo)
    x_hi, ok_hi = arc.solve_at(x1, hi)
    assert ok_lo and ok_hi
    assert arc.unstable_modes(x_lo, lo)[0] == 0
    idx, modes = arc.unstable_modes(x_hi, hi)
    assert idx == 1
    a = born.SWITCH_AMPLITUDE
    V, lam_b, tau = born._switch(arc, x_hi, hi, modes[0], x_hi - x_lo, a)
    assert lo < lam_b < hi
    sec = x_hi - x_lo  # zero here: the planar state is straight at every lam (its stresses alone grow)
    c = modes[0] - ((modes[0] @ sec) / (sec @ sec) * sec if sec @ sec > 0 else 0.0)
    assert c @ (V - x_hi) / (c @ modes[0]) == pytest.approx(a, abs=1e-9)
    assert np.max(np.abs(arc.residual(V, lam_b))) <= arc.tol
    Vt, steps, crossings, why = born._walk(arc, V, lam_b, tau)
    assert Vt is not None, why
    d = Deflation(2.0, 1.0)
    for b in analytic:
        d.add(b.result.raw["x"])
    R = mirror_signs(prob)
    k, dist = min((d.nearest(Vt), d.nearest(R * Vt)), key=lambda t: t[1])
    # the same equilibrium of the same discretisation: to the solver's rounding (amplified ~1e2)
    assert dist < 1e-8 and analytic[k].kind == "helix"


def test_fig15_by_the_born_route_alone_is_the_analytic_set_with_its_indices(fig15):
    """The route's own completeness (every crossing of the planar state met, every born branch at
    lam_u = 1, the Morse count 1) holds on Fig. 15, so the full frustration path is not run; the
    13 states are the 8 of the enumeration and the 5 mirror images of the oscillating ones, each
    with the analytic index (helices 0, planar K + 1 = 6, k-oscillating k)."""
    prob, analytic = fig15
    branches, report = solve_all(prob)
    assert report.born is not None
    primary = [r for r in report.born["branches"] if not r["secondary"]]
    assert len(primary) == 6 and all(r["outcome"] == "reached lam = 1" for r in primary)
    assert all(b.found_by.startswith(("cold start", "frustration path: born", "mirror image")) for b in branches)
    assert len(branches) == 13 and report.count["consistent"]
    # every state, the cold start included, carries the error estimate the scene asks for (halving by
    # default), as a `birod solve` of it would
    assert prob.scene.data["solve"]["estimate"] == "halving"
    assert {b.result.error_estimate_method for b in branches} == {"halving"}
    R = mirror_signs(prob)
    d = Deflation(2.0, 1.0)
    for b in analytic:
        d.add(b.result.raw["x"])
    seen = set()
    for b in branches:
        x = np.asarray(b.result.raw["x"], float)
        k, dist = d.nearest(x)
        kr, dr = d.nearest(R * x)
        k, how = (k, "same") if dist <= dr else (kr, "mirror")
        assert min(dist, dr) < 1e-8
        a = analytic[k]
        expected = {"helix": 0, "planar": 6}.get(a.kind, a.k)
        assert b.index == expected, (a.kind, a.k, b.index)
        seen.add((k, how) if a.kind == "oscillating" else (k, "same"))
    assert len(seen) == 13  # none twice


def test_the_born_route_starts_the_users_guess_files_too(tmp_path):
    """solve.deflation.starts holds for the born route as for every route: a guess.npz (a branch
    `birod solve --branches all` wrote: the analytic route's helix) is a deflated start, reported
    by its key path; here it lies on a state the route found already (deflated there, the start
    finds nothing new: 'failed' or 'known branch'), so the route stays complete. (Before, the born
    route returned without starting it.)"""
    from birod_ocp.cli import main

    out = tmp_path / "o"
    assert main(["solve", FIG15, "--set", "solve.intervals=20", "--branches", "all", "--out", str(out),
                 "--no-plots"]) == 0
    guess = out / "branches" / "helix-0-left" / "guess.npz"
    sc = load_scenes(FIG15, overrides=["solve.intervals=20", f"solve.deflation={{starts: [{str(guess)!r}]}}"])[0]
    branches, report = Problem(sc).solve_all()
    mine = [s for s in report["starts"] if s["start"].startswith("solve.deflation.starts[0]")]
    assert len(mine) == 1 and mine[0]["outcome"] in ("failed", "known branch")
    assert report["born"]["complete"] and len(branches) == 13


@pytest.mark.slow
def test_a_larger_reference_curvature_where_the_full_path_missed_a_pair():
    """Fig. 15's birod with Uhat2 = 1.3 (K = 9 oscillating states below kappa L / pi): the born route
    finds the 21 equilibria of the analytic enumeration (12 branches of V(theta) and 9 mirror images)
    with their indices, and the cross-check confirms them. The full frustration path (before) found
    20 there: the 2-oscillating pair missed and an index-0 state outside the analytic set counted
    (measured on the configs' 60 intervals)."""
    from birod_ocp.strategy.branches import cross_check

    prob = Problem(load_scenes(FIG15, overrides=["rods.minus.intrinsic.u2=1.3", "rods.plus.intrinsic.u2=1.3",
                                                 "solve.deflation.max_branches=24"])[0])
    cc = cross_check(prob)
    assert cc.agree and cc.report["complete"].startswith("confirmed by the analytic count")
    assert cc.report["born"]["complete"] and len(cc.deflated) == 21
    assert sorted(b.index for b in cc.deflated) == [0, 0] + [k for k in range(1, 10) for _ in (0, 1)] + [10]


def test_a_budget_the_born_route_reaches_is_reported_and_the_full_path_not_run():
    """solve.deflation.max_branches = 8 on Fig. 15 (13 states): the born route stops at it; the full
    frustration path would meet the same budget, so it is not run (it took minutes on a strongly
    frustrated scene), and the report says which budget ended the search, never silently."""
    prob = Problem(load_scenes(FIG15, overrides=["solve.intervals=20", "solve.deflation.max_branches=8"])[0])
    branches, report = prob.solve_all()
    assert len(branches) == 8 and report["stopped_by"] == "solve.deflation.max_branches = 8 reached"
    assert report["born"]["complete"] is False
    assert not any(s["path"] == "frustration" and s["start"].startswith("continue") for s in report["load_path"])

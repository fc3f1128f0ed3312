"""Every equilibrium of the homogeneous 3D birods of Figs. 15 and 17 by deflation alone (issue 22),
against the analytic enumeration of Sec. 7.3 (the cross-check of strategy/branches.py).

Deflation knows nothing of V(theta): it follows the birod from its unfrustrated state along the
frustration path (strategy/frustration.py) and finds each state where it is born. The reference
is independent of it: the count 3 + K of the enumeration (the helices and the planar state at the
extrema of V, the k-oscillating states for k = 1..K below kappa L / pi: K = 5 for Fig. 16, 7 for
Fig. 18) and the indices of the reduced functional (tests/test_stability.py checks them by Jacobi
fields): helices 0, the planar state K + 1, the k-oscillating state k. The equations have each
k-oscillating state with its mirror image theta -> -theta (the enumeration lists one per k), so
the full set is 3 + 2K equilibria: each analytic branch, and each oscillating one's mirror.
Deflation alone must find exactly that set, with those indices: a state missed, one counted twice
or one outside it fails the test.

Mesh: the configs' own, 60 intervals of degree 4 (where, before, deflation found 7 of Fig. 15's 13
and 15 of Fig. 17's 17: the frustration path's index counted at one penalty over-counted there, and
born states were carried to the next value in one step; docs/guide/deflation-3d.md).
"""
import numpy as np
import pytest

from birod_ocp import Problem, load_scenes
from birod_ocp.strategy.branches import BOTH, DEFLATION, all_branches
from birod_ocp.strategy import frustration_path as path_module
from birod_ocp.strategy.deflation import path_index
from birod_ocp.strategy.frustration_path import SETTLED, _walk, near_at
from birod_ocp.strategy.frustration import FRUSTRATION, frustration_problem

# Fig. 17 has 17 equilibria: above the default budget solve.deflation.max_branches = 16 (hitting it
# is reported, and would fail the "starts exhausted" check below)
BUDGET = ["solve.deflation.max_branches=24"]


@pytest.mark.slow
@pytest.mark.parametrize("config, K", [("configs/fig15-16-large-u2.yaml", 5), ("configs/fig17-18-large-g.yaml", 7)],
                         ids=["fig15", "fig17"])
def test_deflation_alone_finds_the_analytic_set_with_its_indices_at_the_configs_mesh(config, K):
    prob = Problem(load_scenes(config, overrides=BUDGET)[0])
    assert len(prob.solver.tr.mesh) - 1 == 60  # the configs' own mesh
    how, shape, branches, report = all_branches(prob, cross=True)
    cc = report["cross_check"]
    checked = [b for b in branches if b.analytic is not None]
    assert shape["shape"] == "M" and len(checked) == cc["analytic"] == 3 + K
    deflated = {id(d): d for b in branches for d, _ in b.deflated}
    assert len(deflated) == cc["deflated"] == 3 + 2 * K  # every state once: none missed, none twice
    for c in checked:
        a = c.analytic
        expected = {"helix": 0, "planar": K + 1}.get(a.kind, a.k)
        assert a.result.success and a.index == expected, (a.kind, a.k, a.index)
        # every deflated equilibrium matched to this branch has its index
        assert all(d.index == expected for d, _ in c.deflated), (a.kind, a.k, [d.index for d, _ in c.deflated])
        hows = sorted(how for _, how in c.deflated)
        assert hows == (["same"] if a.k == 0 else ["mirror", "same"]), (a.kind, a.k, a.handedness, hows)
        assert c.row()["route"] == BOTH
    # no deflated equilibrium outside the analytic set and its mirror images
    assert cc["deflated_unmatched"] == [] and cc["index_mismatches"] == []
    mirrors = [b for b in branches if b.analytic is None]
    assert len(mirrors) == K
    assert all(b.row()["route"] == DEFLATION and [how for _, how in b.deflated] == ["mirror"] for b in mirrors)
    assert cc["agree"] and report["complete"].startswith("confirmed by the analytic count")
    assert report["stopped_by"] == "starts exhausted"
    # by the born route alone (strategy/born.py), without the full frustration path: on Fig. 17 a
    # crossing's switch from its step's top met the next crossing's pair (lam_u 0.7203 for the step
    # (0.6875, 0.71875]) until it was tried again from the half that holds the crossing
    assert report["born"]["complete"]
    assert all(not d.found_by.startswith("frustration x") for d in deflated.values())


def test_the_frustration_paths_index_is_the_eigenvalues_at_the_configs_mesh():
    """Fig. 15 at 60 intervals, lam_u = 0.748: between the helices' birth (0.742) and the
    1-oscillating state's (0.75) the planar state has one negative eigenvalue. The index the path
    counts (SETTLED: until two penalties agree) is that one; the count at the first penalty alone
    said 2 there (a spurious birth, searched for in vain: 12 failed starts, the budget spent)."""
    prob = Problem(load_scenes("configs/fig15-16-large-u2.yaml")[0])
    fprob = frustration_problem(prob)
    held = dict(zip(prob.bvp.p_names, prob.parameters(None)))
    pvec = fprob.parameters({**held, FRUSTRATION: 0.125})
    res = fprob.finish(fprob.solver.solve(pvec, fprob.model.guess(dict(zip(fprob.bvp.p_names, pvec)))))
    for lam in (0.25, 0.375, 0.5, 0.625, 0.7, 0.748):  # the planar state, warm solves along the path
        res = near_at(fprob, held, FRUSTRATION, lam, res)
        assert res.success
    st = fprob.assess_stability(res).stability
    negative = int(np.sum(np.asarray(st["lowest_eigenvalues"]) < 0))
    # the eigenvalues are far from zero (-0.25, +0.09 measured; marginal below 1e-6): their signs are sure
    assert min(abs(v) for v in st["lowest_eigenvalues"]) > 1e-3
    assert negative == st["index"] == 1
    assert path_index(fprob, res, SETTLED) == 1


def test_the_frustration_path_ends_on_the_scenes_own_equations_and_starts_unfrustrated():
    """lam_u = 1 is the scene (the same equilibrium from the same guess, to the solver's
    tolerance); lam_u = 0 is the unfrustrated birod: no stored energy (the straight stress-free
    rods). Fig. 15's birod on 10 intervals: the rewrite, not the mesh, is under test."""
    prob = Problem(load_scenes("configs/fig15-16-large-u2.yaml", overrides=["solve.intervals=10"])[0])
    fprob = frustration_problem(prob)
    held = dict(zip(prob.bvp.p_names, prob.parameters(None)))
    own = prob.solve()
    for lam, energy in ((1.0, own.summary["total_energy"]), (0.0, 0.0)):
        pvec = fprob.parameters({**held, FRUSTRATION: lam})
        res = fprob.finish(fprob.solver.solve(pvec, fprob.model.guess(dict(zip(fprob.bvp.p_names, pvec)))))
        assert res.success
        # energies O(10): the solver's tolerance 1e-10 in scaled residuals gives ~1e-9 in the energy
        assert res.summary["total_energy"] == pytest.approx(energy, abs=1e-8)
    unfrustrated = load_scenes("configs/fig15-16-large-u2.yaml", overrides=["solve.intervals=10",
                                                                            "rods.minus.intrinsic.u2=0.0",
                                                                            "rods.plus.intrinsic.u2=0.0"])[0]
    assert frustration_problem(Problem(unfrustrated)) is None  # nothing to vary: no path


def test_a_walk_whose_point_before_is_at_its_start_is_one_warm_solve_on_a_smooth_stretch(monkeypatch):
    """A born branch's point before its walk may be its birth search's at the walk's start itself (a
    zero-length secant). That is no predictor: the walk takes the whole step where it converges, as
    without one, and lands on the branch's own point there (the planar state of Fig. 17, lam_u 0.5
    -> 0.625, on 10 intervals: the walk, not the mesh, is under test). Before, the drift test against
    a predicted move of zero refused every step down to WALK_ABS (9 warm solves measured, then lost)."""
    prob = Problem(load_scenes("configs/fig17-18-large-g.yaml", overrides=["solve.intervals=10"])[0])
    fprob = frustration_problem(prob)
    held = dict(zip(prob.bvp.p_names, prob.parameters(None)))
    pvec = fprob.parameters({**held, FRUSTRATION: 0.125})
    res = fprob.finish(fprob.solver.solve(pvec, fprob.model.guess(dict(zip(fprob.bvp.p_names, pvec)))))
    for lam in (0.25, 0.375, 0.5):
        res = near_at(fprob, held, FRUSTRATION, lam, res)
    reference = near_at(fprob, held, FRUSTRATION, 0.625, res)  # the branch's own point: one warm solve
    x = np.asarray(res.raw["x"], float)
    assert np.sqrt(np.mean((np.asarray(reference.raw["x"]) - x) ** 2)) > 10 * path_module.WALK_ABS  # a real move
    solves = []
    solve_from = path_module._solve_from
    monkeypatch.setattr(path_module, "_solve_from", lambda *a: solves.append(a[3]) or solve_from(*a))
    out, kept = _walk(fprob, held, FRUSTRATION, res, 0.5, 0.625, before=(0.5, x))
    assert solves == [0.625] and kept == pytest.approx(0.125)
    # the same warm solve from the same point: equal to rounding (the solver's 1e-10 in scaled units)
    assert np.max(np.abs(np.asarray(out.raw["x"]) - np.asarray(reference.raw["x"]))) < 1e-8

"""Every equilibrium of the homogeneous 3D birods of Figs. 15 and 17 by deflation alone (issue 22),
against the analytic enumeration of Sec. 7.3 (the cross-check of strategy/branches.py).

Deflation knows nothing of V(theta): it follows the birod from its unfrustrated state along the
frustration path (strategy/frustration.py) and finds each state where it is born. The reference
is independent of it: the count 3 + K of the enumeration (the helices and the planar state at the
extrema of V, the k-oscillating states for k = 1..K below kappa L / pi: K = 5 for Fig. 16, 7 for
Fig. 18) and the indices of the reduced functional (tests/test_stability.py checks them by Jacobi
fields): helices 0, the planar state K + 1, the k-oscillating state k. The equations have each
k-oscillating state with its mirror image theta -> -theta (the enumeration lists one per k), so
the full set is 3 + 2K equilibria: each analytic branch, and each oscillating one's mirror. Deflation
alone finds all of Fig. 15's and all but one pair of Fig. 17's (REACHED); what it finds must be in
that set, with those indices.

Mesh: 20 intervals of degree 4 (the paper's configs use 60). The count is the physics' (kappa L / pi),
not the mesh's; at 20 intervals the enumeration still converges all 3 + K branches with the indices
above (checked here: the analytic side of the comparison runs on the same mesh), and the search
takes a third of the 60-interval time, which keeps the two cases within CI's budget.
"""
import pytest

from birod_ocp import Problem, load_scenes
from birod_ocp.strategy.branches import ANALYTIC, BOTH, DEFLATION, all_branches
from birod_ocp.strategy.frustration import FRUSTRATION, frustration_problem

MESH = ["solve.intervals=20"]


# what deflation alone reaches (measured, 20 intervals): all 13 of Fig. 15; 15 of Fig. 17's 17, all
# but its 1-oscillating pair (a domain wall between the two helices whose translation mode is nearly
# neutral, cf. tests/test_stability.py: the path loses it between its birth and lam_u = 1). Fig. 17's
# is a lower bound, so that a better search still passes; there the cross-check must say "not confirmed"
REACHED = {"fig15": 13, "fig17": 15}


@pytest.mark.slow
@pytest.mark.parametrize("config, K, name", [("configs/fig15-16-large-u2.yaml", 5, "fig15"),
                                             ("configs/fig17-18-large-g.yaml", 7, "fig17")], ids=["fig15", "fig17"])
def test_deflation_alone_against_the_analytic_set_and_its_indices(config, K, name):
    prob = Problem(load_scenes(config, overrides=MESH)[0])
    how, shape, branches, report = all_branches(prob, cross=True)
    cc = report["cross_check"]
    checked = [b for b in branches if b.analytic is not None]
    assert shape["shape"] == "M" and len(checked) == cc["analytic"] == 3 + K
    deflated = {id(d): d for b in branches for d, _ in b.deflated}
    assert len(deflated) == cc["deflated"] >= REACHED[name]
    for c in checked:
        a = c.analytic
        expected = {"helix": 0, "planar": K + 1}.get(a.kind, a.k)
        assert a.result.success and a.index == expected, (a.kind, a.k, a.index)
        # every deflated equilibrium matched to this branch has its index
        assert all(d.index == expected for d, _ in c.deflated), (a.kind, a.k, [d.index for d, _ in c.deflated])
        hows = [how for _, how in c.deflated]
        assert hows.count("same") <= 1 and len(hows) <= (1 if a.k == 0 else 2)  # itself, and its mirror image
        if a.k == 0:  # the helices and the planar state: the ones the mode starts alone missed
            assert hows == ["same"], (a.kind, a.handedness)
        assert c.row()["route"] == (BOTH if "same" in hows else ANALYTIC)
    # no deflated equilibrium outside the analytic set and its mirror images
    assert cc["deflated_unmatched"] == [] and cc["index_mismatches"] == []
    mirrors = [b for b in branches if b.analytic is None]
    assert all(b.row()["route"] == DEFLATION and b.row()["deflation"].startswith("mirror image of") for b in mirrors)
    full = len(deflated) == 3 + 2 * K
    assert full or name != "fig15"
    assert cc["agree"] == full and report["complete"].startswith("confirmed" if full else "not confirmed")
    assert report["stopped_by"] == "starts exhausted"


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

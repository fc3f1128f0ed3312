"""Every equilibrium of the homogeneous 3D birods of Figs. 15 and 17 by deflation alone (issue 22),
against the analytic enumeration of Sec. 7.3 (the cross-check of strategy/branches.py).

Deflation knows nothing of V(theta): it follows the birod from its unfrustrated state along the
frustration path (strategy/frustration.py) and finds each state where it is born. The reference
is independent of it: the count 3 + K of the enumeration (the helices and the planar state at the
extrema of V, the k-oscillating states for k = 1..K below kappa L / pi: K = 5 for Fig. 16, 7 for
Fig. 18) and the indices of the reduced functional (tests/test_stability.py checks them by Jacobi
fields): helices 0, the planar state K + 1, the k-oscillating state k. The equations have each
k-oscillating state with its mirror image theta -> -theta (the enumeration lists one per k), so
deflation finds 3 + 2K equilibria: each analytic branch, and each oscillating one's mirror.

Mesh: 20 intervals of degree 4 (the paper's configs use 60). The count is the physics' (kappa L / pi),
not the mesh's; at 20 intervals the enumeration still converges all 3 + K branches with the indices
above (checked here: the analytic side of the comparison runs on the same mesh), and the search
takes a third of the 60-interval time, which keeps the two cases within CI's budget.
"""
import numpy as np
import pytest

from birod_ocp import Problem, load_scenes
from birod_ocp.strategy.branches import BOTH, DEFLATION, all_branches, cross_check
from birod_ocp.strategy.frustration import FRUSTRATION, frustration_problem

MESH = ["solve.intervals=20"]


@pytest.mark.slow
@pytest.mark.parametrize("config, K", [("configs/fig15-16-large-u2.yaml", 5), ("configs/fig17-18-large-g.yaml", 7)],
                         ids=["fig15", "fig17"])
def test_deflation_alone_finds_the_analytic_set_with_its_indices(config, K):
    prob = Problem(load_scenes(config, overrides=MESH)[0])
    cc = cross_check(prob)
    ok = [c for c in cc.checked if c.analytic.result is not None and c.analytic.result.success]
    assert len(ok) == len(cc.checked) == 3 + K
    for c in cc.checked:
        a = c.analytic
        expected = {"helix": 0, "planar": K + 1}.get(a.kind, a.k)
        assert a.index == expected, (a.kind, a.k, a.index)
        assert c.deflated, f"deflation missed the {a.kind} k = {a.k}"
        assert all(d.index == expected for d, _ in c.deflated), (a.kind, a.k, [d.index for d, _ in c.deflated])
        hows = sorted(how for _, how in c.deflated)
        # a constant-theta state is one NLP point; an oscillating one comes with its mirror image
        assert hows == (["same"] if a.k == 0 else ["mirror", "same"]), (a.kind, a.k, hows)
    assert not cc.unmatched and cc.agree and len(cc.deflated) == 3 + 2 * K
    assert cc.report["complete"].startswith("confirmed by the analytic count")
    assert cc.report["stopped_by"] == "starts exhausted"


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


@pytest.mark.slow
def test_cross_checked_branches_say_their_route():
    """all_branches(cross=True): the analytic rows say both routes produced them and what deflation
    found of them; each mirror image is a row of deflation's own."""
    prob = Problem(load_scenes("configs/fig15-16-large-u2.yaml", overrides=MESH)[0])
    how, shape, branches, report = all_branches(prob, cross=True)
    rows = [b.row() for b in branches]
    assert shape["shape"] == "M" and report["cross_check"]["agree"]
    assert [r["route"] for r in rows].count(BOTH) == 8 and [r["route"] for r in rows].count(DEFLATION) == 5
    assert all(r["deflation"] != "not found" for r in rows)
    assert np.isfinite([b.energy for b in branches]).all()

"""Issue 26, item 2: the stability formulation's derivatives assembled per interval
(birod_ocp.stability.assembly) against the whole-graph symbolic route it replaced (tests/whole_graph.py),
and the formulation built lazily, at the first index asked for (birod_ocp.stability.cache).

ASSEMBLY_RTOL: both routes differentiate the same expressions exactly (CasADi AD of the interval
    Functions vs of the whole MX graph); they differ only in the order of floating-point
    operations, so entries agree to a few ulps of the largest (measured max |difference| / max
    |entry| <= 4e-16 on every case below, at the solution and at a perturbed point with random
    multipliers). 1e-10 is the issue's bound: far above round-off, far below any wrong term (a
    missing interval, boundary row or scale factor is O(1) relative).
EIG_RTOL: the eigenvalues of the two routes' pencils, |dlam| / max(1, |lam|): the matrices differ
    by ~1e-16 relative, the same Lanczos start vector and shifts follow the same path, and a
    symmetric perturbation dH moves an eigenvalue of (Z^T H Z, Z^T M Z) by at most |dH| / mu_min(M)
    on the null space (Weyl); measured <= 3e-13 (the line bar's dense route), 1e-10 leaves margin
    over eigsh's own tolerance (1e-10 on the Ritz residual, which both routes meet from the same
    start). MODE_TOL: 1 - |cos| of the M-angle between the two routes' modes (simple eigenvalues,
    gaps >= 0.5 here), measured <= 2e-16.
"""
import gc
import weakref

import numpy as np
import pytest

from birod_ocp import Problem, load_scenes
from birod_ocp.stability import FORMULATIONS, formulation
from birod_ocp.stability.formulation import EnergyFormulation
from birod_ocp.stability.index import second_variation
from test_stability import INEXTENSIBLE, K_INEXT, LINE_BAR  # the tests' scenes, and the reference route
from whole_graph import WholeGraph, metric_by_blocks

ASSEMBLY_RTOL = 1e-10
EIG_RTOL = 1e-10
MODE_TOL = 1e-10
P3 = 0.8 * np.pi**2 * 2.0 / (4 * 2.0**2)  # tests/test_stability.py: the 3D column of index 1

CASES = {  # (scene text or config, overrides, index of the solved state)
    "line": (LINE_BAR, [], 0),
    "planar": (INEXTENSIBLE, [f"boundary.end={{force: [{-4.1 * np.pi**2 * K_INEXT}, 0.0], angle: 0.0}}"], 2),
    "planar_radau": (INEXTENSIBLE, [f"boundary.end={{force: [{-4.1 * np.pi**2 * K_INEXT}, 0.0], angle: 0.0}}",
                                    "solve.scheme=radau"], 2),
    "planar_cantilever": ("configs/cantilever-large-deflection.yaml", ["solve.intervals=20"], 0),
    "spatial_column": ("configs/fig15-16-large-u2.yaml", [
        "solve.intervals=30", "solve.branches=one", "rods.minus.length=2.0", "rods.plus.length=2.0",
        "rods.minus.intrinsic.u2=0.0", "rods.plus.intrinsic.u2=0.0", "solve.homotopy=off",
        f"boundary={{start: clamped, end: {{force: [0.0, 0.0, {-P3}]}}}}"], 1),
    "spatial_fig15": ("configs/fig15-16-large-u2.yaml", ["solve.intervals=20", "solve.branches=one"], 6),
}


def problem(tmp_path, case, stability="off"):
    src, overrides, _ = CASES[case]
    if not src.startswith("configs/"):
        f = tmp_path / "scene.yaml"
        f.write_text(src)
        src = str(f)
    return Problem(load_scenes(src, overrides=[*overrides, f"solve.stability={stability}"])[0])


def rel(a, b) -> float:
    """max |a - b| / max |b| (sparse or dense)."""
    d = a - b
    d = d.data if hasattr(d, "data") and not isinstance(d, np.ndarray) else d
    return float(np.abs(d).max(initial=0.0) / max(np.abs(b).max(), 1e-300))


@pytest.mark.parametrize("case", sorted(CASES))
def test_assembled_blocks_equal_the_whole_graph_route(tmp_path, case):
    """Gradient, constraint Jacobian and Lagrangian Hessian at the solution (its own multipliers)
    and at a perturbed point with random multipliers; then the index, the lowest eigenvalues and
    the modes of second_variation from both routes. The metric equals the per-block build bit for bit."""
    prob = problem(tmp_path, case)
    res = prob.solve()
    assert res.success
    tr = prob.solver.tr
    new, old = EnergyFormulation(tr), WholeGraph(tr)
    assert abs(new.metric - metric_by_blocks(tr)).max() == 0.0  # the same products, vectorised
    V, p = res.raw["x"], res.p
    rng = np.random.default_rng(0)
    for X, lam in ((V, new.multipliers(V, p)[0]), (V + 1e-2 * rng.standard_normal(V.size), rng.standard_normal(new.m))):
        J = new.jacobian(X, p)
        assert J.shape == (new.m, new.n) and rel(J, old.jacobian(X, p)) <= ASSEMBLY_RTOL
        assert rel(new.gradient(X, p), old.gradient(X, p)) <= ASSEMBLY_RTOL
        H = new.hessian(X, p, lam)
        assert abs(H - H.T).max() == 0.0 and rel(H, old.hessian(X, p, lam)) <= ASSEMBLY_RTOL
    a, b = second_variation(new, V, p, modes=True), second_variation(old, V, p, modes=True)
    assert a["index"] == b["index"] == CASES[case][2]
    la, lb = np.array(a["lowest_eigenvalues"]), np.array(b["lowest_eigenvalues"])
    assert la.size == lb.size > 0
    assert np.all(np.abs(la - lb) <= EIG_RTOL * np.maximum(1.0, np.abs(lb)))
    M = new.metric
    for va, vb in zip(a["_modes"].T, b["_modes"].T):
        cos = abs(va @ (M @ vb)) / np.sqrt((va @ (M @ va)) * (vb @ (M @ vb)))
        assert 1.0 - cos <= MODE_TOL


def test_a_problem_with_stability_on_builds_the_formulation_at_the_first_index(tmp_path):
    """Problem() builds no formulation; the first successful solve asks for the index and builds
    one (FORMULATIONS.built + 1); a later solve reuses it; the cache lets it go with its
    transcription (it holds transcriptions weakly, and the formulation keeps none)."""
    built = FORMULATIONS.built
    prob = problem(tmp_path, "planar", stability="on")
    tr = prob.solver.tr
    assert FORMULATIONS.built == built and tr not in FORMULATIONS
    res = prob.solve()
    assert res.stability["index"] == 2
    assert FORMULATIONS.built == built + 1 and tr in FORMULATIONS
    form = formulation(tr)
    again = prob.solve(guess=res)  # a warm re-solve (a sweep step's path): the same formulation
    assert again.success and again.stability["index"] == 2
    assert formulation(tr) is form and FORMULATIONS.built == built + 1
    held, ref = len(FORMULATIONS), weakref.ref(tr)
    del prob, res, again, tr, form
    gc.collect()  # (other tests' transcriptions may go too: hence <=)
    assert ref() is None and len(FORMULATIONS) <= held - 1

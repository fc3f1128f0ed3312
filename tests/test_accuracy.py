"""What accuracy costs: measured orders on a birod scene with an exact solution, the halved-mesh
error estimate against the true error, refinement to a target and its honest failure."""
import numpy as np
import pytest

from birod_ocp.problem import Problem
from birod_ocp.scene import load_scene_text

from tolerances import ORDER_ABS

ARC = """
model: planar
rods:
  minus: {{length: 2.0, stiffness: {{stretch: 5.0, bend: 0.02}}, intrinsic: {{u2: 1.5}}}}
  plus: {{length: 2.2, stiffness: {{stretch: 3.0, bend: 0.01}}, intrinsic: {{u2: 0.5}}}}
attachment: {{distance: 0.1}}
boundary: {{start: clamped, end: free}}
solve: {{scheme: {scheme}, degree: {degree}, intervals: {N}, tolerance: 1.0e-13, estimate: defect}}
"""


def arc_error(scheme, degree, N):
    """Unloaded birod with constant reference curvature: its shape is exactly the circular arc
    x = sin(u S)/u, y = (1 - cos(u S))/u (u, L from the algebraic reference state, exact)."""
    prob = Problem(load_scene_text(ARC.format(scheme=scheme, degree=degree, N=N))[0])
    res = prob.solve()
    assert res.success, res.message
    u, L = res.summary["reference_curvature_uhat2"]["mean"], res.summary["reference_length_L"]
    sig = np.linspace(0, 1, N + 1)  # mesh points (uniform S since g^- is uniform)
    X = res.trajectory.x(sig)
    names = prob.bvp.x_names
    x, y = X[names.index("x")], X[names.index("y")]
    S = L * sig
    err = max(np.abs(x - np.sin(u * S) / u).max(), np.abs(y - (1 - np.cos(u * S)) / u).max()) / 2.0  # / L0-
    return err, prob, res


ORDERS = [("legendre", 1, (8, 16)), ("legendre", 2, (4, 8)), ("legendre", 3, (2, 4)),
          ("radau", 1, (16, 32)), ("radau", 2, (8, 16)), ("radau", 3, (4, 8))]


@pytest.mark.parametrize("scheme,degree,Ns", ORDERS)
def test_measured_order_on_a_birod_scene(scheme, degree, Ns):
    e1, e2 = (arc_error(scheme, degree, N)[0] for N in Ns)
    order = np.log2(e1 / e2)
    expected = 2 * degree if scheme == "legendre" else 2 * degree - 1
    assert abs(order - expected) < ORDER_ABS, (e1, e2, order)


@pytest.mark.parametrize("scheme,degree", [("legendre", 2), ("radau", 2), ("legendre", 3)])
def test_halving_estimate_tracks_true_error_within_factor_10(scheme, degree):
    from birod_ocp.accuracy import halving_estimate

    for N in (4, 8, 16):
        err, prob, res = arc_error(scheme, degree, N)
        est, fine, _ = halving_estimate(prob.solver, res)
        assert fine.success
        assert err / 10 <= est <= 10 * err, (N, err, est)


SHARP = """
model: planar
rods:
  minus: {length: 1.0, stiffness: {stretch: 10.0, bend: 0.01}, intrinsic: {u2: "3*tanh((s0 - 0.5)/0.02)"}}
  plus: {length: 1.0, stiffness: {stretch: 10.0, bend: 0.01}}
attachment: {distance: 0.05}
boundary: {start: clamped, end: free}
solve: {degree: 3, intervals: 8, target_error: 1.0e-8, tolerance: 1.0e-12}
"""


def test_refinement_reaches_target_on_a_sharp_feature():
    sc = load_scene_text(SHARP)[0]
    prob = Problem(sc)
    res = prob.solve_scene_settings()
    assert res.success, res.message
    ref = res.refinement
    assert ref["reached"] and ref["achieved"] <= 1e-8 and len(ref["intervals"]) >= 2
    # the refined mesh is graded: the sharp transition at s0 = 0.5 gets the smallest intervals
    h = np.diff(prob.solver.tr.mesh)
    mid = np.argmin(np.abs(0.5 * (prob.solver.tr.mesh[:-1] + prob.solver.tr.mesh[1:]) - 0.5))
    assert h[mid] < 0.5 * h.max()
    # independent check of the achieved accuracy against a much finer uniform solve
    fine = Problem(sc, mesh=np.linspace(0.0, 1.0, 2049))
    rf = fine.solve()  # plain solve: no refinement
    assert rf.success
    m = prob.solver.tr.mesh
    true = np.abs(res.trajectory.x(m) - rf.trajectory.x(m)) / prob.bvp.x_scale[:, None]
    assert true.max() <= 10 * 1e-8


def test_refinement_reports_failure_when_limit_too_small():
    sc = load_scene_text(SHARP)[0].with_overrides(["solve.max_intervals=12"])
    res = Problem(sc).solve_scene_settings()
    assert not res.success and res.status == "target_not_reached"
    assert "solve.target_error" in res.message and not res.refinement["reached"]


def test_accuracy_command_writes_csv_pareto_and_orders(tmp_path):
    import csv
    import json
    from pathlib import Path

    from birod_ocp.cli import main

    root = Path(__file__).resolve().parents[1]
    code = main(["accuracy", str(root / "configs" / "cantilever-large-deflection.yaml"), "--out", str(tmp_path),
                 "--intervals", "4,8,16", "--degrees", "2", "--schemes", "legendre,radau"])
    assert code == 0
    rows = list(csv.DictReader(open(tmp_path / "accuracy.csv")))
    assert len(rows) == 6 and all(r["success"] == "True" for r in rows)
    orders = json.loads((tmp_path / "orders.json").read_text())["orders"]
    assert abs(orders["legendre-2"]["measured"] - 4) < 0.5 and abs(orders["radau-2"]["measured"] - 3) < 0.5
    assert (tmp_path / "pareto.png").stat().st_size > 0
    # argparse: bad option values exit 2 (main returns argparse's code)
    assert main(["accuracy", str(root / "configs" / "cantilever-large-deflection.yaml"), "--intervals", "4,-2"]) == 2


def test_accuracy_study_of_a_3d_oscillating_branch(tmp_path):
    """`birod accuracy --branch 1` on the 3D oscillating scene: every point converges to the
    1-oscillating state and Legendre 3 shows its order 6 between 8, 16 and 32 intervals (docs/guide/accuracy.md:
    6.24 over this asymptotic range; ORDER_ABS + 0.35 around the declared 6);
    no such branch -> exit 1; a planar scene -> exit 2 (a located error, no traceback)."""
    import csv
    import json
    from pathlib import Path

    from birod_ocp.cli import main

    scene = str(Path(__file__).resolve().parents[1] / "configs" / "accuracy-3d-oscillating.yaml")
    code = main(["accuracy", scene, "--branch", "1", "--out", str(tmp_path), "--intervals", "8,16,32",
                 "--degrees", "3", "--schemes", "legendre"])
    assert code == 0
    rows = list(csv.DictReader(open(tmp_path / "accuracy.csv")))
    assert len(rows) == 3 and all(r["success"] == "True" for r in rows)
    err = [float(r["error"]) for r in rows]
    assert err[0] > err[1] > err[2] and err[0] < 1e-2   # the same state, refined (not another branch)
    orders = json.loads((tmp_path / "orders.json").read_text())
    assert orders["branch"] == 1
    assert abs(orders["orders"]["legendre-3"]["measured"] - 6) < ORDER_ABS + 0.35
    assert orders["orders"]["legendre-3"]["status"] == "asymptotic"
    assert main(["accuracy", scene, "--branch", "9", "--out", str(tmp_path / "x"), "--intervals", "8",
                 "--degrees", "3", "--schemes", "legendre"]) == 1
    planar = str(Path(scene).with_name("cantilever-large-deflection.yaml"))
    assert main(["accuracy", planar, "--branch", "1", "--out", str(tmp_path / "y")]) == 2

"""`birod solve --branches all` says which route produced each branch and what the list is worth
(issue 22, items 2 and 3): on a homogeneous 3D birod the analytic V(theta) of Sec. 7.3 and, with
solve.branches_cross_check: true, deflation too, matched (strategy/branches.py cross_check); on
any other scene deflation alone, "not proven" complete.

References independent of both routes: Fig. 15's birod (configs/fig15-16-large-u2.yaml) has
3 + K branches with K = 5 (kappa L / pi, Fig. 16), the helices of index 0, the planar state of
index K + 1 and the k-oscillating state of index k (the reduced functional's pattern,
tests/test_stability.py checks it by Jacobi fields); the equations have each k-oscillating state
with its mirror image theta -> -theta, so 3 + 2K = 13 equilibria in all. 12 intervals of degree 4
keep those indices (checked below on the analytic side) at a fraction of the configs' 60. The
planar column (tests/columns.py) at P = 5 pi^2 K / L^2 has 1 + 2n = 5 equilibria (n = 2, the
elastica: tests/test_deflation.py).

The deflated search is budgeted (solve.deflation.max_branches = 2) so that its list is short of
the 13 by construction: the verdict must then say "not confirmed", name what only one route found,
and the solve still succeeds (the verdict is about the search, not a failure).
"""
import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from columns import COLUMN, K_INEXT

ROOT = Path(__file__).resolve().parents[1]
FIG15 = ROOT / "configs" / "fig15-16-large-u2.yaml"
K = 5  # k-oscillating branches of Fig. 15's birod (Fig. 16)


def birod(*argv, cwd=None):
    """`python -m birod_ocp.cli ARGV` with this checkout first on the path: (exit code, stdout, stderr)."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
           "MPLBACKEND": "Agg"}
    p = subprocess.run([sys.executable, "-m", "birod_ocp.cli", *map(str, argv)], capture_output=True, text=True,
                       env=env, cwd=cwd, timeout=900)
    return p.returncode, p.stdout, p.stderr


def table(out: Path) -> list[dict]:
    with open(out / "branches.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def expected_index(row) -> int:
    return {"helix": 0, "planar": K + 1}.get(row["branch"], int(row["k"]))


def test_a_budgeted_cross_check_is_not_confirmed_and_names_what_only_the_analytic_route_found(tmp_path):
    out = tmp_path / "o"
    code, stdout, stderr = birod("solve", FIG15, "--branches", "all", "--out", out, "--no-plots", "--format", "npz",
                                 "--set", "solve.intervals=12", "--set", "solve.branches_cross_check=true",
                                 "--set", "solve.deflation.max_branches=2")
    assert code == 0, stderr  # every listed branch converged: "not confirmed" is no failure of the solve
    rows = table(out)
    analytic = [r for r in rows if r["route"] in ("analytic", "both")]
    assert len(analytic) == 3 + K and [r["branch"] for r in analytic].count("helix") == 2
    assert all(int(r["index"]) == expected_index(r) for r in analytic), [(r["branch"], r["index"]) for r in rows]
    # the route says whether deflation found the analytic branch itself
    assert all((r["route"] == "both") == r["deflation"].startswith("itself") for r in analytic)
    assert all(r["found_by"] for r in rows if r["route"] == "both")  # how deflation found it
    assert all(not r["found_by"] and not r["deflations"] for r in rows if r["route"] == "analytic")
    mirrors = [r for r in rows if r["route"] == "deflation"]
    assert all(r["deflation"].startswith("mirror image of ") for r in mirrors)
    found = sum(r["route"] == "both" for r in rows) + len(mirrors)
    # the budget stops the search far short of the 13 (measured: 3, a pair born on the frustration path is
    # accepted together, so max_branches = 2 may end at 3)
    assert 1 <= found < 3 + 2 * K
    res = json.loads((out / "result.json").read_text())
    s = res["summary"]
    assert res["success"] and s["branches_route"] == "both"
    assert s["deflation"]["stopped_by"] == "solve.deflation.max_branches = 2 reached"
    verdict = s["branches_complete"]
    assert verdict.startswith(f"not confirmed: deflation found {found} of the {3 + 2 * K} equilibria the analytic "
                              "count implies")
    assert f"completeness: {verdict}" in stdout and s["deflation"]["complete"] == verdict
    cc = s["deflation"]["cross_check"]
    assert cc["agree"] is False and cc["implied"] == 3 + 2 * K and cc["deflated"] == found  # no unmatched one
    label = lambda r: r["branch"] + (f" ({r['handedness']})" if r["branch"] == "helix" else "")
    assert sorted(cc["analytic_only"]) == sorted(label(r) for r in analytic if r["route"] == "analytic")
    assert "found by the analytic route only: " in verdict and "found by deflation only: none" in verdict
    assert [r["route"] for r in s["branches"]] == [r["route"] for r in rows]  # result.json has the table
    for r in rows:  # every branch has its directory and re-solvable scene, as without the cross-check
        sc = (out / r["directory"] / "scene.yaml").read_text()
        assert "branches: one" in sc and "guess: guess.npz" in sc


@pytest.mark.slow
def test_the_full_cross_check_confirms_fig15_and_its_mirror_images_re_solve(tmp_path):
    """Fig. 15's birod at 20 intervals, where deflation alone reaches all 13 equilibria
    (tests/test_deflation_3d.py): every analytic branch is 'both', each of the K mirror images
    is a row (route deflation) with its own directory, and the verdict is the analytic count."""
    out = tmp_path / "o"
    code, stdout, stderr = birod("solve", FIG15, "--branches", "all", "--out", out, "--no-plots", "--format", "npz",
                                 "--set", "solve.intervals=20", "--set", "solve.branches_cross_check=true")
    assert code == 0, stderr
    rows = table(out)
    assert [r["route"] for r in rows] == ["both"] * (3 + K) + ["deflation"] * K
    assert all(int(r["index"]) == expected_index(r) for r in rows[:3 + K])
    mirrors = rows[3 + K:]
    assert sorted(int(r["k"]) for r in mirrors) == list(range(1, K + 1))
    for m in mirrors:  # its own equilibrium: theta negated (to 1e-6 rad, MIRROR_THETA_ABS), the same index
        a = next(r for r in rows[:3 + K] if r["k"] == m["k"])
        assert m["branch"] == f"{a['branch']} mirror" and m["directory"] == f"branches/oscillating-{m['k']}-mirror"
        assert float(m["theta_min"]) == pytest.approx(-float(a["theta_max"]), abs=1e-6)
        assert int(m["index"]) == int(a["index"]) and float(m["nearest_branch"]) > 1e-3
    verdict = json.loads((out / "result.json").read_text())["summary"]["branches_complete"]
    assert verdict.startswith(f"confirmed by the analytic count: the {3 + K} branches of V(theta) (Sec. 7.3) and {K} "
                              f"mirror images theta -> -theta are the {3 + 2 * K} equilibria deflation found")
    assert f"completeness: {verdict}" in stdout
    m = mirrors[0]  # a mirror image re-solves from its directory, as every branch does
    again = tmp_path / "again"
    code, _, stderr = birod("solve", out / m["directory"] / "scene.yaml", "--out", again, "--no-plots",
                            "--format", "npz")
    assert code == 0, stderr
    th = np.load(again / "solution.npz")["theta"]
    assert th.min() == pytest.approx(float(m["theta_min"]), abs=1e-6)


def test_without_the_cross_check_every_branch_is_analytic_and_the_verdict_says_so(tmp_path):
    out = tmp_path / "o"
    code, stdout, stderr = birod("solve", FIG15, "--branches", "all", "--out", out, "--no-plots", "--format", "npz",
                                 "--set", "solve.intervals=12")
    assert code == 0, stderr
    rows = table(out)
    assert len(rows) == 3 + K and all(r["route"] == "analytic" for r in rows)
    s = json.loads((out / "result.json").read_text())["summary"]
    assert s["branches_route"] == "analytic" and "deflation" not in s
    assert s["branches_complete"].startswith("not cross-checked: the analytic enumeration (Sec. 7.3) solved "
                                             f"{3 + K} of its {3 + K} branches")
    assert f"completeness: {s['branches_complete']}" in stdout


def test_a_planar_column_says_what_deflation_searched_and_that_nothing_is_cross_checked(tmp_path):
    scene = tmp_path / "column.yaml"
    P = 5.0 * np.pi ** 2 * K_INEXT  # n = 2: 1 + 2n = 5 equilibria
    scene.write_text(COLUMN.replace("force: [-1.0, 0.0]", f"force: [{-P}, 0.0]"))
    out = tmp_path / "o"
    code, stdout, stderr = birod("solve", scene, "--branches", "all", "--out", out, "--no-plots",
                                 "--set", "solve.branches_cross_check=true")
    assert code == 0, stderr
    rows = table(out)
    assert len(rows) == 5 and all(r["route"] == "deflation" and r["found_by"] for r in rows)
    s = json.loads((out / "result.json").read_text())["summary"]
    assert s["branches_route"] == "deflation" and s["deflation"]["starts_tried"] == len(s["deflation"]["starts"])
    verdict = s["branches_complete"]
    assert verdict.startswith("not proven: deflation finds the equilibria its starts reach")
    assert "solve.branches_cross_check: the planar model has no analytic enumeration" in verdict
    assert s["deflation"]["cross_check"]["skipped"].endswith("nothing to cross-check")
    assert f"completeness: {verdict}" in stdout


def test_a_bad_cross_check_setting_is_a_located_error(tmp_path):
    scene = tmp_path / "s.yaml"
    scene.write_text(FIG15.read_text().replace("branches: all}", "branches: all, branches_cross_check: yes please}"))
    out = tmp_path / "o"
    code, _, stderr = birod("solve", scene, "--out", out)
    assert code == 2 and "Traceback" not in stderr
    assert "solve.branches_cross_check" in stderr and "true or false" in stderr and "s.yaml:" in stderr
    assert not out.exists()

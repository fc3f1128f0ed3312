"""Accuracy studies that tell the asymptotic order from the pre-asymptotic range (issue 30): pair
slopes, the asymptotic-range rule, status flags, other-branch detection, the error floor and the
recommendation -- pure kernels on synthetic error sequences, then the issue's 3D case and a
recommendation checked on the planar cantilever."""
import csv
import json
from pathlib import Path

import numpy as np
import pytest

from birod_ocp.accuracy.branch import characteristic, crossing_counts
from birod_ocp.accuracy.orders import (TOL, Series, asymptotic_tail, assess, error_floor, other_branch_reason,
                                       pair_slopes)
from birod_ocp.accuracy.recommend import EXTRAPOLATE, predicted_intervals, recommend

from tolerances import ORDER_ABS

ROOT = Path(__file__).resolve().parents[1]
N4 = (16, 32, 64, 128)
ISSUE_RADAU3 = (6.22e-2, 1.63e-2, 6.01e-4, 1.95e-5)  # the errors the issue reports (Radau d = 3)


def series(e, declared, N=N4, excluded=None, cost=None):
    return Series("radau", 3, declared, tuple(N), tuple(e), tuple(cost or [1e-3 * n for n in N]),
                  tuple(excluded or [""] * len(N)))


# -- pair slopes and the range rule ----------------------------------------------------------------------------------
def test_pair_slopes_are_log_ratios_also_for_non_doubling_meshes():
    N = np.array([10, 15, 40, 41])
    e = 3.0 * N ** -4.0
    assert np.allclose(pair_slopes(N, e), 4.0, atol=1e-12)  # exact power law: every slope is the order
    s = pair_slopes(N4, ISSUE_RADAU3)  # the issue: "the last ratio is 30.8 = 2^4.95"
    assert np.allclose(s, np.log2(np.array(ISSUE_RADAU3[:-1]) / ISSUE_RADAU3[1:]), rtol=1e-14)
    assert abs(s[-1] - 4.95) < 0.005 and abs(s[0] - 1.93) < 0.005


def test_tail_grows_backwards_and_stops_at_the_first_disagreeing_slope():
    N = np.array([4, 8, 16, 32, 64, 128])
    # slopes 1 (pre-asymptotic), then 5.0, 5.2, 4.9, 5.1: the tail starts at N = 8
    e = np.cumprod([1.0, 2.0 ** -1, 2.0 ** -5.0, 2.0 ** -5.2, 2.0 ** -4.9, 2.0 ** -5.1])
    assert asymptotic_tail(N, e) == 1
    # the last two slopes disagree by more than 2 TOL: no tail, however good the earlier ones
    e2 = np.cumprod([1.0, 2.0 ** -5, 2.0 ** -5, 2.0 ** -5, 2.0 ** -4, 2.0 ** -6])
    assert asymptotic_tail(N, e2) is None
    assert asymptotic_tail(N[:2], e[:2]) is None  # one slope agrees with itself: no evidence


# -- every status flag on synthetic sequences (no solves) ------------------------------------------------------------
def test_issue_sequence_is_asymptotic_over_the_trailing_meshes_and_pre_asymptotic_at_16():
    rep = assess(series(ISSUE_RADAU3, 5), floor=1e-9)
    assert rep.status == "asymptotic" and rep.range == (32, 64, 128)
    assert abs(rep.measured - 5) <= TOL  # (4.76 + 4.95) / 2 = 4.86: the least-squares slope of 3 doubled meshes
    assert rep.regimes == ("pre_asymptotic", "asymptotic", "asymptotic", "asymptotic")
    assert rep.fit_all < 4.2  # the all-point fit the issue complained about (3.97): kept for comparison
    assert rep.next_intervals is None and "32, 64, 128" in rep.message


def test_pre_asymptotic_says_refine_with_the_next_mesh():
    rep = assess(series([1e-1, 5e-2, 1e-2, 1e-3], 5), floor=1e-12)  # slopes 1.0, 2.3, 3.3
    assert rep.status == "pre_asymptotic" and rep.next_intervals == 256
    assert "refine" in rep.message and "256" in rep.message
    assert set(rep.regimes) == {"pre_asymptotic"}


def test_order_mismatch_when_the_tail_agrees_on_another_order():
    rep = assess(series([2.0 * n ** -4.0 for n in N4], 6), floor=1e-14)
    assert rep.status == "order_mismatch" and abs(rep.measured - 4) < 1e-9 and rep.range == N4
    assert "declared 6" in rep.message and rep.next_intervals == 256


def test_reference_limited_excludes_errors_within_10x_of_the_reference_error():
    floor, note = error_floor(reference_error=1e-10, tolerance=1e-13)
    assert floor == pytest.approx(1e-9) and "reference" in note
    assert error_floor(1e-16, 1e-10)[0] == pytest.approx(1e-9)  # then the tolerance sets it
    e = [2.0 * n ** -6.0 for n in (4, 8, 16, 32)]  # 4.9e-4, 7.6e-6, 1.2e-7, 1.9e-9 ~ 2 x floor
    e[-1] = 0.9e-9  # the finest point measures the reference: within 10x of its error
    rep = assess(series(e, 6, N=(4, 8, 16, 32)), floor, note)
    assert rep.regimes[-1] == "reference_limited" and rep.range == (4, 8, 16)
    assert rep.status == "asymptotic"  # the order is established on the coarser meshes ...
    rep2 = assess(series(e[1:], 6, N=(8, 16, 32)), floor, note)
    assert rep2.status == "reference_limited"  # ... and not with only two meshes above the floor
    assert "1e-09" in rep2.message and "reference" in rep2.message and rep2.range == (8, 16)


def test_other_branch_points_are_flagged_and_never_fitted():
    # the issue's Radau d = 2: N = 16 failed, N = 32 converged to an error of 1.15
    names, ref_counts = ["theta", "rz"], [4, 3]
    why = other_branch_reason(1.15, [4, 0], ref_counts, names)
    assert why.startswith("other_branch") and "O(1)" in why and "rz 0 (reference 3)" in why
    assert other_branch_reason(1e-3, [5, 3], ref_counts, names).endswith("theta 5 (reference 4)")
    assert "index 2 (reference 4)" in other_branch_reason(1e-3, [4, 3], ref_counts, names, index=2, ref_index=4)
    assert other_branch_reason(0.16, [4, 3], ref_counts, names, index=4, ref_index=4) == ""
    e = [np.inf, 1.15, 0.159, 2.01e-2]
    rep = assess(series(e, 3, excluded=["failed", why, "", ""]), floor=1e-9)
    assert rep.regimes[:2] == ("failed", "other_branch")
    assert rep.range == (64, 128) and rep.measured == pytest.approx(np.log2(0.159 / 2.01e-2))
    assert rep.status == "pre_asymptotic" and "256" in rep.message  # one pair slope is no agreeing tail
    # a wrong-branch point inside an otherwise clean sequence does not enter the fit
    clean = [3.0 * n ** -5.0 for n in N4]
    bad = list(clean)
    bad[1] = 10 * clean[1]
    rep = assess(series(bad, 5, excluded=["", "other_branch: x", "", ""]), floor=1e-14)
    assert rep.range == (16, 64, 128) and abs(rep.measured - 5) < 1e-9


def test_crossing_counts_with_hysteresis():
    s = np.linspace(0, 1, 1601)
    th_m = 0.3
    ref = th_m + 0.5 * np.cos(4 * np.pi * s)  # 4-oscillating theta about th_m
    rows, mid, hw = characteristic(np.vstack([ref, 1e-3 * s]), np.array([1.0, 1.0]))
    assert list(rows) == [0] and mid[0] == pytest.approx(th_m, abs=1e-6)  # the flat state is not characteristic
    wiggly = ref + 0.02 * np.sin(200 * np.pi * s)  # a coarse solution's wiggles, below the band
    assert crossing_counts(np.vstack([wiggly]), mid, hw)[0] == crossing_counts(ref[None], mid, hw)[0] == 4
    other = th_m + 0.5 * np.cos(3 * np.pi * s)  # 3 half oscillations: another branch
    assert crossing_counts(other[None], mid, hw)[0] == 3


# -- recommend (pure) ------------------------------------------------------------------------------------------------
def test_recommend_interpolates_by_the_order_and_picks_the_cheapest():
    N = (4, 8, 16, 32)
    fast = Series("legendre", 3, 6, N, tuple(1e-2 * n ** -6.0 for n in N), tuple(0.01 * n for n in N), ("",) * 4)
    slow = Series("radau", 2, 3, N, tuple(1e-2 * n ** -3.0 for n in N), tuple(0.002 * n for n in N), ("",) * 4)
    studied = [(s, assess(s, 1e-14)) for s in (fast, slow)]
    target = 1e-8
    rec = recommend(studied, target, floor=1e-14)
    # legendre-3: (1e-2 / 1e-8)^(1/6) = 10 intervals at 0.1 s; radau-2: its measured N = 32 misses 1e-8
    # (3e-7), its law needs 100 intervals (extrapolated, <= EXTRAPOLATE x 32) at 0.2 s
    assert (rec.status, rec.scheme, rec.degree, rec.intervals, rec.basis) == ("ok", "legendre", 3, 10, "interpolated")
    assert rec.predicted_error == pytest.approx(target) and rec.predicted_cost_s == pytest.approx(0.1, rel=1e-9)
    assert predicted_intervals(studied[1][1], target) in (100, 101) and 101 <= EXTRAPOLATE * 32
    # a looser target: radau-2 (1e4^(1/3) = 21.5 -> 22 intervals, 0.044 s) beats legendre-3 (5, 0.05 s)
    rec = recommend(studied, 1e-6, floor=1e-14)
    assert (rec.scheme, rec.degree, rec.intervals) == ("radau", 2, 22)
    assert recommend(studied, 1e-15, floor=1e-14).status == "below_floor"
    assert recommend(studied[1:], 1e-12, floor=1e-14).status == "none"


# -- the issue's case and the cantilever recommendation (solves) -----------------------------------------------------
def test_issue_case_radau_order_5_over_the_trailing_range(tmp_path):
    """The issue's run, with solve.stability off: stability indices (of the 9 enumerated branches,
    the reference and 16 points) are half its 16 s CPU, and the index criterion of other_branch is
    covered above; Radau only is no cheaper. Radau d = 3 shows order 5 over N = 32..128 with
    N = 16 pre-asymptotic; Radau d = 2's N = 32 converges to another solution (error 1.15, other
    crossings) and is excluded; Legendre 2 and 3 are asymptotic (the issue's 5.60 for Legendre 3
    was the all-point fit)."""
    from birod_ocp.cli import main

    code = main(["accuracy", str(ROOT / "configs" / "fig17-18-large-g.yaml"), "--branch", "4", "--out",
                 str(tmp_path), "--intervals", "16,32,64,128", "--degrees", "2,3", "--set", "solve.stability=off"])
    assert code == 0
    data = json.loads((tmp_path / "orders.json").read_text())
    r3 = data["orders"]["radau-3"]
    assert r3["status"] == "asymptotic" and abs(r3["measured"] - 5) <= TOL and r3["range"] == [32, 64, 128]
    assert r3["regimes"]["16"] == "pre_asymptotic"
    rows = {(r["scheme"], r["degree"], r["intervals"]): r for r in csv.DictReader(open(tmp_path / "accuracy.csv"))}
    assert rows[("radau", "3", "16")]["regime"] == "pre_asymptotic"
    assert abs(float(rows[("radau", "3", "128")]["pair_slope"]) - 4.95) < ORDER_ABS  # log2(6.0e-4 / 1.95e-5)
    wrong = rows[("radau", "2", "32")]
    assert wrong["regime"] == "other_branch"
    assert "O(1)" in wrong["other_branch"] and "crossings" in wrong["other_branch"]
    assert rows[("radau", "2", "16")]["regime"] == "failed"
    assert data["orders"]["radau-2"]["range"] == [64, 128] and data["orders"]["radau-2"]["status"] == "pre_asymptotic"
    for d in (2, 3):
        o = data["orders"][f"legendre-{d}"]
        assert o["status"] == "asymptotic" and abs(o["measured"] - 2 * d) <= TOL
    ref = data["reference"]
    assert 0 <= ref["error_estimate"] < 1e-9 and ref["crossings"]["theta"] == 4  # 4-oscillating: theta crosses 4x
    assert data["floor"]["value"] >= 10 * ref["error_estimate"]


def test_recommendation_for_1e8_on_the_cantilever_is_met_when_solved(tmp_path):
    """--recommend 1e-8 from a small study; the recommended setting, re-solved through the scene, is
    checked against an independent reference (Legendre 6 on 8x its intervals: errors ~1e-14)."""
    from birod_ocp.cli import main
    from birod_ocp.problem import Problem
    from birod_ocp.scene import load_scenes

    scene = ROOT / "configs" / "cantilever-large-deflection.yaml"
    code = main(["accuracy", str(scene), "--out", str(tmp_path), "--intervals", "4,8,16", "--degrees", "2,3",
                 "--recommend", "1e-8"])
    assert code == 0
    rec = json.loads((tmp_path / "orders.json").read_text())["recommendation"]
    assert rec["status"] == "ok" and rec["met"] and rec["achieved_error"] <= 1e-8
    sc = load_scenes(str(scene))[0]
    n = rec["intervals"]
    prob = Problem(sc.with_overrides([f"solve.scheme={rec['scheme']}", f"solve.degree={rec['degree']}",
                                      f"solve.intervals={n}"]))
    res = prob.solve()
    fine = Problem(sc.with_overrides(["solve.scheme=legendre", "solve.degree=6", f"solve.intervals={8 * n}"]))
    rf = fine.solve()
    assert res.success and rf.success
    m = np.linspace(0, 1, n + 1)
    err = (np.abs(res.trajectory.x(m) - rf.trajectory.x(m)) / prob.bvp.x_scale[:, None]).max()
    assert err <= 1e-8 and err == pytest.approx(rec["achieved_error"], rel=0.05)
    # a target that is no positive number: argparse names the option, exit 2, nothing written
    assert main(["accuracy", str(scene), "--out", str(tmp_path / "bad"), "--recommend", "-1"]) == 2
    assert not (tmp_path / "bad").exists()
    # below the study's error floor (10x the tolerance 1e-12): refused as unverifiable, no check solve
    assert main(["accuracy", str(scene), "--out", str(tmp_path / "low"), "--intervals", "4,8", "--degrees", "2",
                 "--schemes", "legendre", "--recommend", "1e-13"]) == 0
    low = json.loads((tmp_path / "low" / "orders.json").read_text())["recommendation"]
    assert low["status"] == "below_floor" and "achieved_error" not in low

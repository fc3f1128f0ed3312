"""Issue 17: every input gets a clear error (exit 2, nothing written) or an honest answer.

Each test reproduces one defect found on main (described in its docstring) and fails on it.
The scenes are the line and planar examples of docs/guide/scene-format.md (tests/data/readme-*.yaml).
"""
import json
import logging
import subprocess
import sys
from pathlib import Path

import pytest

from birod_ocp.cli import main

DATA = Path(__file__).parent / "data"
LINE, PLANAR = DATA / "readme-line.yaml", DATA / "readme-planar.yaml"


def cli(*args, cwd=None):
    """`birod ARGS` in a child process (so a segfault or traceback is seen as such)."""
    return subprocess.run([sys.executable, "-m", "birod_ocp.cli", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd, timeout=600)


def files_under(root: Path) -> set:
    return {p.relative_to(root) for p in root.rglob("*")}


# -- 1. --out checked before any work -----------------------------------------------------------
@pytest.mark.parametrize("command", [
    ["solve", LINE, "--no-plots"],
    ["accuracy", LINE, "--intervals", "4", "--degrees", "2", "--schemes", "radau"],
    ["sweep", LINE, "--over", "growth.time", "--from", "0", "--to", "1", "--steps", "1"],
])
@pytest.mark.parametrize("where", ["file", "inside-file"])
def test_out_that_is_a_file_exit_2_before_work(tmp_path, capsys, command, where):
    """Was: a FileExistsError / NotADirectoryError traceback, exit 1, for solve only after the
    whole computation."""
    f = tmp_path / "afile"
    f.write_text("keep me")
    out = f if where == "file" else f / "sub"
    before = files_under(tmp_path)
    assert main([*map(str, command), "--out", str(out)]) == 2
    err = capsys.readouterr()
    assert "--out" in err.err and str(out) in err.err
    assert err.out == ""  # refused before any solve printed progress
    assert files_under(tmp_path) == before and f.read_text() == "keep me"


def test_out_not_creatable_names_out(tmp_path, capsys):
    """Was: a bare '[Errno 2] No such file or directory' without the flag."""
    assert main(["solve", str(LINE), "--no-plots", "--out", "/proc/birod-x"]) == 2
    assert "--out /proc/birod-x" in capsys.readouterr().err


def test_accuracy_unknown_scheme_exit_2(tmp_path, capsys):
    """Was: ValueError: unknown collocation scheme 'gauss' (traceback, exit 1)."""
    out = tmp_path / "acc"
    assert main(["accuracy", str(LINE), "--schemes", "gauss", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--schemes" in err and "'gauss'" in err and "legendre" in err
    assert not out.exists()


def test_multi_scene_name_cannot_escape_out(tmp_path, capsys):
    """Was: a scene named ../../elsewhere wrote result.json two levels above --out."""
    text = LINE.read_text()
    (tmp_path / "m.yaml").write_text(text + "\n---\n" + text.replace("name: line-example", "name: ../../elsewhere"))
    before = files_under(tmp_path)
    assert main(["solve", str(tmp_path / "m.yaml"), "--out", str(tmp_path / "a" / "b"), "--no-plots"]) == 2
    assert "name" in capsys.readouterr().err
    assert files_under(tmp_path) == before


@pytest.mark.parametrize("override, key", [("rods.minus.length=1e200", "rods.minus.length"),
                                           ("growth.time=1e308", "growth.time"),
                                           ("loads.force=[0, \"-1e-300*s0\"]", "loads.force[1]")])
def test_values_outside_double_precision_exit_2(tmp_path, capsys, override, key):
    """Was: rods.minus.length=1e200 -> ValueError 'scales must be positive and finite' (traceback);
    growth.time=1e308 -> success with g ~ 5e306 and "mean": null in result.json."""
    out = tmp_path / "o"
    assert main(["solve", str(PLANAR), "--set", override, "--out", str(out), "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert key in err and "1e+100" in err
    assert not out.exists()


def test_sweep_to_outside_double_precision_exit_2(tmp_path, capsys):
    """Found by the fuzz harness: --to 1e300 over growth.time ran (exit 1, 'diverging')."""
    out = tmp_path / "o"
    assert main(["sweep", str(LINE), "--from", "0", "--to", "1e300", "--steps", "1", "--out", str(out)]) == 2
    assert "sweep.to" in capsys.readouterr().err and not out.exists()


@pytest.mark.parametrize("command", ["validate", "solve", "sweep"])
def test_directory_as_scene_says_so(tmp_path, capsys, command):
    """Was: 'no such scene file' for a directory that exists."""
    assert main([command, str(tmp_path)] + (["--out", str(tmp_path / "o")] if command != "validate" else [])) == 2
    assert "a directory, expected a scene YAML file" in capsys.readouterr().err


# -- 2. IPOPT options against the installed IPOPT --------------------------------------------------
def test_crashing_linear_solver_refused_not_loaded(tmp_path):
    """Was: linear_solver ma97 + method ipopt -> segmentation fault (exit 139, no output). The
    probe runs in a child; if ma97 happens to work on this machine the scene is simply valid."""
    from birod_ocp.colloc.ipopt_options import _probe

    crashes = "crash" in _probe((("linear_solver", "ma97"),))
    p = cli("solve", LINE, "--set", "solve.ipopt={linear_solver: ma97}", "--set", "solve.method=ipopt",
            "--out", tmp_path / "o", "--no-plots")
    assert p.returncode in (0, 2) and "Traceback" not in p.stderr
    if crashes:
        assert p.returncode == 2 and "solve.ipopt.linear_solver" in p.stderr and "crashed" in p.stderr
        assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("options, key, words", [
    ("{linear_solvr: mumps}", "solve.ipopt.linear_solvr", ["did you mean 'linear_solver'?"]),
    ("{mu_strategy: fast}", "solve.ipopt.mu_strategy", ["monotone", "adaptive", "'fast'"]),
    ("{tol: -1}", "solve.ipopt.tol", ["0 <"]),
    ("{linear_solver: nosuch}", "solve.ipopt.linear_solver", ["mumps"]),
])
def test_bad_ipopt_options_exit_2_with_key(tmp_path, capsys, options, key, words):
    """Was: 'No such IPOPT option' RuntimeError traceback (exit 1), or Invalid_Option after a homotopy."""
    assert main(["validate", str(LINE), "--set", f"solve.ipopt={options}"]) == 2
    err = capsys.readouterr().err
    assert key in err and all(w in err for w in words), err


def test_unavailable_hsl_solver_refused(capsys):
    """Was: ma27 -> 'IPOPT ended with Invalid_Option ... Try another initial guess' after a homotopy.
    Only meaningful where libhsl is absent (as in CI); where it loads, the scene is valid."""
    from birod_ocp.colloc.ipopt_options import _probe

    ok = _probe((("linear_solver", "ma27"),)).get("status") == "Solve_Succeeded"
    code = main(["validate", str(LINE), "--set", "solve.ipopt={linear_solver: ma27}"])
    if ok:
        assert code == 0
    else:
        err = capsys.readouterr().err
        assert code == 2 and "solve.ipopt.linear_solver" in err and "ma27" in err


def test_good_ipopt_options_accepted():
    assert main(["validate", str(LINE), "--set", "solve.ipopt={linear_solver: mumps, mu_strategy: adaptive}"]) == 0


# -- 3. logging ----------------------------------------------------------------------------------
def test_newton_fallback_log_message_formats(caplog):
    """Was: '--- Logging error ---' (2 placeholders, 3 arguments) whenever Newton fell back to IPOPT."""
    from birod_ocp import Problem
    from birod_ocp.cli import default_scene_text
    from birod_ocp.scene import load_scene_text

    # the default scene needs 2 Newton iterations, so a cap of 1 forces the IPOPT fallback
    sc = load_scene_text(default_scene_text(), overrides=["solve.max_iter=1", "solve.homotopy=off"])[0]
    with caplog.at_level(logging.INFO, logger="birod_ocp"):
        res = Problem(sc).solve()
    assert res.fallback is not None  # Newton (capped at 1 iteration) did fall back
    msgs = [r.getMessage() for r in caplog.records]  # raises TypeError on a bad format string
    assert any("Newton ended with Newton_Max_Iter after 1 iterations" in m for m in msgs), msgs


# -- 4. physical consistency: balance against the applied loads, finite numbers ----------------------
def test_force_and_moment_kernels_on_a_cantilever():
    """Straight cantilever along x, clamped at 0, uniform load (0, -q), free end: by hand
    n(s) = (0, -q(L - s)), m(s) = -q (L - s)^2 / 2 (from n' + f = 0, m' + r' x n = 0)."""
    import numpy as np

    from birod_ocp.models.balance import force_balance, moment_balance_2d

    q, L = 0.3, 2.0
    x, w = np.polynomial.legendre.leggauss(5)
    s, w = L * (x + 1) / 2, w * L / 2
    f = np.vstack([0 * s, -q + 0 * s])
    n0, nL, m0, mL = np.array([0, -q * L]), np.zeros(2), -q * L**2 / 2, 0.0
    r = np.vstack([s, 0 * s])
    assert np.allclose(force_balance(n0, nL, w, f), 0, atol=1e-14)
    assert abs(moment_balance_2d(m0, mL, [0, 0], [L, 0], n0, nL, w, r, f, 0 * s)) < 1e-14
    # a wrong clamp moment or force is seen, by exactly the error made
    assert abs(moment_balance_2d(m0 + 0.1, mL, [0, 0], [L, 0], n0, nL, w, r, f, 0 * s) + 0.1) < 1e-14
    assert np.allclose(force_balance(n0 + [0, 0.2], nL, w, f), [0, -0.2], atol=1e-14)


def test_moment_kernel_3d_rod_along_z():
    """Rod r = (0, 0, s), distributed force (q, 0, 0): N(s) = (q (L-s), 0, 0) and, from
    A' + r' x N = 0, A(s) = (0, q (L-s)^2 / 2, 0); the balance must vanish."""
    import numpy as np

    from birod_ocp.models.balance import moment_balance_3d

    q, L = 0.7, 1.5
    x, w = np.polynomial.legendre.leggauss(4)
    s, w = L * (x + 1) / 2, w * L / 2
    r, F, l = np.vstack([0 * s, 0 * s, s]), np.vstack([q + 0 * s, 0 * s, 0 * s]), np.zeros((3, s.size))
    A0, N0 = np.array([0, q * L**2 / 2, 0]), np.array([q * L, 0, 0])
    res = moment_balance_3d(A0, np.zeros(3), np.zeros(3), [0, 0, L], N0, np.zeros(3), w, r, F, l)
    assert np.allclose(res, 0, atol=1e-14)


def test_stiff_plus_rod_is_ill_conditioned_not_success(tmp_path, capsys):
    """Was: E = 1e40 -> success with start force [5.2e6, 2.0e7] where the balance demands the
    resultant of the load, ~[0, -0.01]. The ratio EI/(f L) ~ 1e37 is in the message."""
    out = tmp_path / "o"
    assert main(["solve", str(PLANAR), "--set", "rods.plus.material.youngs_modulus=1e40", "--out", str(out),
                 "--no-plots"]) == 1
    rec = json.loads((out / "result.json").read_text())
    assert rec["status"] == "ill_conditioned" and rec["success"] is False
    assert "stiffness-to-load ratio" in rec["message"] and "e+37" in rec["message"]


@pytest.mark.parametrize("E", [1e9, 1e14])
def test_resolvable_stiffness_passes_and_balances(tmp_path, E):
    """At E = 1e9 (the scene-format example's) and 1e14 (stiffness-to-load ratio 1e11, below the 1e14 limit of
    models/balance.py) the answer is right: success, and the start force is the resultant of the load,
    -0.01 x L (L the reference length), independently of the check. (E = 1e20, ratio 1e17, passed
    while this birod's diagonal beta was a number frozen at the scene's values; with beta an
    unknown of the NLP (issue 31) it is, honestly, ill_conditioned, as docs/guide/result-files.md says of ratios
    above 1e14.)"""
    out = tmp_path / "o"
    assert main(["solve", str(PLANAR), "--set", f"rods.plus.material.youngs_modulus={E}", "--out", str(out),
                 "--no-plots"]) == 0
    rec = json.loads((out / "result.json").read_text())
    L = rec["summary"]["reference_length_L"]
    # the collocation integrates the constant load exactly: only solver noise (1e-12 relative)
    assert rec["summary"]["start_force"][1] == pytest.approx(-0.01 * L, rel=1e-9)


@pytest.mark.parametrize("sets, ok", [
    (["rods.minus.length=395"], False),                         # 197 half-waves of the load on 10 intervals
    (["rods.minus.length=395", "solve.intervals=400"], True),  # resolved: the same scene balances
])
def test_underresolved_load_is_unbalanced(sets, ok):
    """Found by the fuzz harness: the line example with L0- = 395 (load -0.01 sin(pi s0)) ended
    'success' with max residual 2e-16 (Newton solves the discrete equations exactly) while its
    N3 missed the load's resultant by 3 % (the collocation cannot integrate the load on this
    mesh). The refined mesh passes: the check measures the answer, not the scene."""
    from birod_ocp import Problem, load_scenes

    res = Problem(load_scenes(LINE, overrides=sets)[0]).solve()
    assert res.success is ok and (ok or res.status == "unbalanced"), res.message


def test_loose_tolerance_cannot_accept_the_guess():
    """Found by the fuzz harness: solve.tolerance 0.5 let Newton accept the planar example's
    initial guess (0 iterations, residual 2e-2) as 'success' though its end force is off by the
    whole load. The balance check caps its tolerance at BALANCE_RTOL_MAX = 1e-3."""
    from birod_ocp import Problem, load_scenes

    res = Problem(load_scenes(PLANAR, overrides=["solve.tolerance=0.5"])[0]).solve()
    assert not res.success and res.status == "unbalanced" and res.iterations == 0
    loose = Problem(load_scenes(PLANAR, overrides=["solve.tolerance=0.01"])[0]).solve()
    assert loose.success  # 4e-4 off the balance: within the user's own 1e-2 (and the 1e-3 cap)


def test_wrong_loads_are_unbalanced():
    """The check compares with the scene's loads: the solution of load -0.01 judged against a
    scene whose load is -0.02 is off by the whole load (and the ratio is moderate: unbalanced)."""
    from birod_ocp import Problem, load_scenes
    from birod_ocp.models.balance import check_balance

    prob = Problem(load_scenes(PLANAR)[0])
    res = prob.solve()
    assert res.success and check_balance(prob.model, res, prob.spec.balance) is None
    other = Problem(load_scenes(PLANAR, overrides=["loads.force=[0, -0.02]"])[0])
    status, message = check_balance(other.model, res, other.spec.balance)
    assert status == "unbalanced" and "force" in message


def test_non_finite_summary_is_not_success():
    """Was: growth.time=1e308 -> success with "mean": null (an overflowed mean) in result.json."""
    from birod_ocp import Problem, load_scenes
    from birod_ocp.models.balance import physical_check

    prob = Problem(load_scenes(LINE)[0])
    res = prob.solve()
    assert res.success
    res.summary["g"]["mean"] = float("inf")
    res = physical_check(prob.model, res, prob.spec.balance)  # results are frozen: a new one
    assert res.status == "non_finite" and not res.success and "summary.g.mean" in res.message


# -- 5. free-free planar birods: gauge fixed as in 3D -----------------------------------------------
@pytest.mark.parametrize("start", ["free", "pinned"])
def test_free_free_planar_gauge_gives_the_unloaded_shape(start):
    """Was: a singular Newton step, an IPOPT fallback, and an error estimate of rigid-body drift.
    Now r(0) = 0, theta(0) = 0 fix the rigid motion: Newton converges without fallback, and the
    shape equals the clamped-free one (an unloaded birod takes its stress-free reference shape
    whatever holds it; the clamp r(0) = 0, theta(0) = 0 is the same convention)."""
    from birod_ocp import Problem, load_scenes

    base = ["loads=null"]
    # pinned-free: the rotation about the pin was free too (the same singular Newton step)
    free = Problem(load_scenes(PLANAR, overrides=base + [f"boundary.start={start}"])[0]).solve(estimate="halving")
    held = Problem(load_scenes(PLANAR, overrides=base)[0]).solve(estimate="halving")
    assert free.success and free.method == "newton" and free.fallback is None
    for key in ("end_position", "end_angle", "reference_length_L"):
        # both are Newton solves of the same discrete shape to ~1e-13 residuals
        assert free.summary[key] == pytest.approx(held.summary[key], abs=1e-10), key
    assert abs(free.summary["end_angle"]) > 1e-3  # the shape is curved: the check is not vacuous
    assert free.error_estimate < 1e-10  # measures the (smooth) solution, not a drift


def test_planar_pulled_at_both_ends_aligns_with_the_force():
    """Both ends pulled by +-F along x, no end held: the translation is gauged (r(0) = 0), the
    end force condition follows from the balance, and the equilibrium (an independent fact of
    statics: with no distributed load n is constant = F and m(L) = m(0) = 0 needs the chord
    parallel to F) has its end on the x axis."""
    from birod_ocp import Problem, load_scenes

    res = Problem(load_scenes(PLANAR, overrides=["loads=null", "boundary.start={force: [-0.1, 0]}",
                                                 "boundary.end={force: [0.1, 0]}"])[0]).solve()
    assert res.success and res.fallback is None
    assert abs(res.summary["end_position"][1]) < 1e-12 * res.summary["end_position"][0]
    assert res.summary["start_force"] == pytest.approx([0.1, 0.0], abs=1e-12)


@pytest.mark.parametrize("ends", [["boundary.start={force: [-0.1, 0]}", "boundary.end={force: [0.2, 0]}"],
                                  ["boundary.start=pinned", "boundary.end={force: [0, 0], moment: 0.01}"]])
def test_planar_unbalanced_free_birod_exit_2(tmp_path, capsys, ends):
    out = tmp_path / "o"
    assert main(["solve", str(PLANAR), "--set", "loads=null", *sum([["--set", e] for e in ends], []),
                 "--out", str(out)]) == 2
    assert "balance" in capsys.readouterr().err and not out.exists()


def test_free_free_planar_with_loads_exit_2(tmp_path, capsys):
    """Like 3D: a free birod under (unbalanced) loads has no equilibrium; refused with the key.
    (`birod validate` does not build models yet; the registry work makes it refuse this too.)"""
    out = tmp_path / "o"
    assert main(["solve", str(PLANAR), "--set", "boundary.start=free", "--out", str(out)]) == 2
    assert "loads" in capsys.readouterr().err and not out.exists()


# -- 6. sweep step control ---------------------------------------------------------------------------
class _Path:
    """A fake natural path whose solution is x(lam) = lam^2 (exact solves), G_V = [[1]]
    (regular) unless `singular`, dg/dlam = -2 lam; `fail` makes every solve fail."""
    label = "p"

    def __init__(self, fail=False, singular=False):
        self.fail, self.singular = fail, singular

    def solve(self, lam, guess=None, finish=True):
        from types import SimpleNamespace

        import numpy as np

        raw = {"x": np.array([lam * lam]), "lam_x": np.zeros(1), "lam_g": np.zeros(1)}
        return SimpleNamespace(success=not self.fail, raw=raw, iterations=2, summary={},
                               status="max_iter" if self.fail else "success", message="m"), None

    def jacobians(self, x, lam):
        import numpy as np

        return np.array([[0.0 if self.singular else 1.0]]), np.array([-2.0 * lam])

    def clip(self, x):
        return x


def _cursor():
    import numpy as np

    from birod_ocp.continuation.control import Cursor

    raw = {"x": np.array([1.0]), "lam_x": np.zeros(1), "lam_g": np.zeros(1)}
    # last accepted step 0 -> 1: its secant slope (1) is half the true slope at 1 (2)
    return Cursor(0, "natural", 1.0, raw, h=1.0, prev_lam=0.0, prev_x=np.array([0.0]))


def test_rejected_step_discards_the_large_steps_secant():
    """Was: after a rejection the secant over the last (large) step was kept; its relative error
    |x'(1) H - dx| / |dx| = 1 does not shrink with the step, so halving never helped and a smooth
    path 'failed even at the minimum step'. With x = lam^2 from lam = 1 (secant slope 1, true 2)
    the step to 2 is rejected (the corrector moved 2x the predicted step), and the retry without
    the secant is accepted at a smaller step, exactly on the path."""
    from birod_ocp.continuation.control import StepControl
    from birod_ocp.continuation.natural import natural_step

    ctl = StepControl(first=1.0, max_step=1.0, min_step=1e-3, span=2.0, guard_min=0.0)
    out = natural_step(_Path(), _cursor(), ctl, [3.0], 1.0, detect=False, tangent_ok=False)
    assert out.failure is None
    lam = out.cursor.lam
    assert 1.0 < lam < 2.0 and out.cursor.raw["x"][0] == pytest.approx(lam * lam, rel=1e-15)
    # with the tangent (exact for a ParameterPath) the first retry is accepted too
    out = natural_step(_Path(), _cursor(), ctl, [3.0], 1.0, detect=False, tangent_ok=True)
    assert out.failure is None and out.cursor.lam == pytest.approx(1.5)


def test_fold_is_claimed_only_with_evidence():
    """Was: every failure at the minimum step said 'Near a fold ... try method arclength'."""
    from birod_ocp.continuation.control import StepControl
    from birod_ocp.continuation.natural import natural_step

    ctl = StepControl(first=1.0, max_step=1.0, min_step=0.1, span=2.0, guard_min=0.0)
    regular = natural_step(_Path(fail=True), _cursor(), ctl, [3.0], 1.0, detect=False, tangent_ok=True).failure
    assert "Near a fold" not in regular and "nothing indicates a fold" in regular and "solve.max_iter" in regular
    singular = natural_step(_Path(fail=True, singular=True), _cursor(), ctl, [3.0], 1.0, detect=False,
                            tangent_ok=True).failure
    assert "Near a fold" in singular and "arclength" in singular


def test_sweep_over_youngs_modulus_reaches_its_end(tmp_path):
    """Was: 1e10 -> 1e12 in 5 steps failed 'even at the minimum step ... Near a fold' on a path
    without a fold (the planar example stiffens monotonically)."""
    import csv

    out = tmp_path / "sw"
    assert main(["sweep", str(PLANAR), "--over", "rods.plus.material.youngs_modulus", "--from", "1e10",
                 "--to", "1e12", "--steps", "5", "--out", str(out)]) == 0
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    assert float(rows[-1]["parameter"]) == pytest.approx(1e12)
    assert {round(float(r["parameter"]) / 1e10) for r in rows} >= {1, 21, 41, 60, 80, 100}  # the milestones


# -- resource exhaustion: refused before any allocation ---------------------------------------------
@pytest.mark.parametrize("args, key, limit", [
    (["validate", LINE, "--set", "solve.intervals=300000000"], "solve.intervals", "8192"),
    (["validate", LINE, "--set", "outputs.samples=1e9"], "outputs.samples", "1000000"),
    (["sweep", LINE, "--to", "2", "--steps", "1000000000"], "sweep.steps", "100000"),
    (["accuracy", LINE, "--intervals", "4,1000000"], "--intervals", "4096"),
])
def test_absurd_sizes_exit_2_with_the_limit(tmp_path, capsys, args, key, limit):
    """Was: a traceback after allocating memory (hundreds of millions of intervals)."""
    assert main([*map(str, args), *(["--out", str(tmp_path / "o")] if args[0] != "validate" else [])]) == 2
    err = capsys.readouterr().err
    assert key in err and limit in err  # the limit is in the message
    assert not (tmp_path / "o").exists()


def test_yaml_alias_bomb_exit_2(tmp_path, capsys):
    """Was: aliases expanding to millions of nodes were built (10^7 here) before validation."""
    text = "model: line\na: &a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]\n"
    for prev, cur in zip("abcdef", "bcdefg"):
        text += f"{cur}: &{cur} [" + ", ".join([f"*{prev}"] * 10) + "]\n"
    (tmp_path / "bomb.yaml").write_text(text)
    assert main(["validate", str(tmp_path / "bomb.yaml")]) == 2
    assert "100000 YAML nodes" in capsys.readouterr().err

"""Sweeps (issue 7): milestones, warm starts, resume, folds passed by pseudo-arclength, branch
points against a closed form, branch switching, CLI exit codes, the two sweep examples.

Tolerances, each justified:
BP_RTOL 1e-3 (the issue's requirement): the branch point is bracketed by bisection to 1e-7 of the
    span and the collocation error of the critical growth time at 20 intervals, degree 3 is
    below 1e-8 (smooth first mode); the measured agreement is ~1e-8.
Fold: the independent estimate is the largest parameter on a finely sampled arclength branch.
    Near a fold lam(s) = lam_f - c (s - s_f)^2, so the sampled maximum lies below lam_f by at
    most the drop from it to its farther neighbour (a parabola's vertex exceeds its highest
    sample by at most that drop when neighbouring spacings differ by less than ~2.4x).
"""
import csv
import json
from pathlib import Path

import numpy as np
import pytest

from birod_ocp import Problem, load_scenes
from birod_ocp.cli import main
from birod_ocp.errors import SceneError
from birod_ocp.sweep import run_sweep, sweep
from examples_loader import load_example

ROOT = Path(__file__).resolve().parents[1]
BP_RTOL = 1e-3


def scene(name, *overrides):
    return load_scenes(ROOT / "configs" / f"{name}.yaml", overrides=list(overrides))[0]



def euler_critical_time(sc) -> float:
    """Closed form of the first clamped-clamped buckling of the growing birod (configs/
    sweep-buckling.yaml): k (L - 1) = 4 pi^2 K with L = 1 + c t, K and k from the birod's own
    linearised law at t = 0 (independent of the detector)."""
    res = Problem(sc).solve()
    Kmat = res.summary["stiffness_matrix"]
    k, K = Kmat[0][0], Kmat[1][1]
    c = sc.data["growth"]["plus"]["coefficient"]
    assert sc.data["growth"]["minus"]["coefficient"] == c  # g = 1: straight, stress free
    return 4 * np.pi**2 * K / (k * c)


@pytest.mark.parametrize("sparse", [True, False])
def test_smallest_singular_values_against_a_dense_svd(monkeypatch, sparse):
    """Subspace inverse iteration with the LU (linalg.py) against numpy's SVD, with scipy's
    SuperLU and with the numpy fallback used when scipy is absent at run time. 4 sweeps with a
    gap sigma_1 / sigma_3 <= 0.1 converge like 0.1^8: rel 1e-6 is loose."""
    import scipy.sparse as sp

    from birod_ocp.continuation import linalg

    if not sparse:
        monkeypatch.setattr(linalg, "_sp", None)
        monkeypatch.setattr(linalg, "_splu", None)
    rng = np.random.default_rng(3)
    Q, R = (np.linalg.qr(rng.standard_normal((60, 60)))[0] for _ in range(2))
    A = Q @ np.diag(np.r_[1e-4, -3e-3, np.linspace(0.5, 20, 58)]) @ R
    fac = linalg.Factor(sp.csc_matrix(A) if sparse else A)
    ref = np.linalg.svd(A, compute_uv=False)[::-1][:2]
    assert linalg.smallest_singular(fac, k=2, sweeps=4) == pytest.approx(ref, rel=1e-6)
    assert fac.sign == int(np.sign(np.linalg.det(A)))
    b = rng.standard_normal(60)
    assert fac.solve(b, transpose=True) == pytest.approx(np.linalg.solve(A.T, b), rel=1e-9, abs=1e-9)


def test_guard_flags_a_pair_of_crossings_inside_one_step():
    """J(lam) = Q diag(lam - a, lam - b, 1, 2, ...) R: det J keeps its sign over a step holding
    both a and b; the signed smallest singular value (guard.py) sees the pair coming."""
    from birod_ocp.continuation.guard import near_miss, secant_slope, signed_sigma
    from birod_ocp.continuation.linalg import Factor

    rng = np.random.default_rng(4)
    Q, R = (np.linalg.qr(rng.standard_normal((12, 12)))[0] for _ in range(2))

    def sigma(lam, a, b):
        return signed_sigma(Factor(Q @ np.diag(np.r_[lam - a, lam - b, np.arange(1.0, 11.0)]) @ R))

    for (a, b), flagged in (((3.73, 3.77), True), ((3.95, 3.99), False), ((3.83, 3.87), False)):
        s = [sigma(lam, a, b) for lam in (3.6, 3.7, 3.8)]
        # |signed sigma| is the exact min |lam - a|, |lam - b| (rel 1e-9: a 12 x 12 problem)
        assert [abs(v) for v in s] == pytest.approx([min(abs(l - a), abs(l - b)) for l in (3.6, 3.7, 3.8)],
                                                    rel=1e-9)
        assert np.sign(s[1]) == np.sign(s[2])  # det alone: nothing happened in (3.7, 3.8)
        assert near_miss(s[1], secant_slope(s[0], s[1], 0.1), 0.1, s[2]) is flagged
    s = [sigma(lam, 3.75, 3.99) for lam in (3.6, 3.7, 3.8)]
    assert np.sign(s[1]) != np.sign(s[2])  # a single crossing changes the sign: no guard needed
    assert not near_miss(s[1], secant_slope(s[0], s[1], 0.1), 0.1, s[2])


def test_milestones_hit_exactly():
    sc = scene("sweep-buckling", "sweep.switch_branches=false")
    res = run_sweep(sc, stop=3.0, milestones=[0.3, 1.7, 2.9], max_step=0.5)
    lam = res.column("parameter")
    assert res.success and lam[-1] == 3.0
    for m in (0.3, 1.7, 2.9):
        assert m in lam.tolist()  # exactly, not approximately
    assert np.all(np.diff(lam) > 0) and np.all(np.diff(lam) <= 0.5 + 1e-15)
    res = run_sweep(sc, stop=3.0, steps=7)
    assert res.column("parameter").tolist() == [0.0] + [3.0 * k / 7 for k in range(1, 8)]
    assert all(s.milestone for s in res.steps[1:])


def test_warm_started_steps_need_fewer_iterations_than_cold_solves():
    sc = scene("sweep-snap-arch")  # loaded arch below its limit load: the cold guess is the unloaded arch
    res = run_sweep(sc, start=0.0, stop=1.5, steps=10, method="natural")
    cold = Problem(sc.with_overrides(["solve.homotopy=off"]))  # one solve from the model's guess
    for st in res.steps[1:]:
        c = cold.solve(p={"t": st.parameter})
        assert c.success and st.result.warm_started
        assert st.iterations < c.iterations, (st.parameter, st.iterations, c.iterations)


BUCKLING = dict(stop=4.5, steps=9)  # the branch point (t = 3.26) and both switched branches


@pytest.fixture(scope="module")
def buckling(tmp_path_factory):
    """The growing clamped-clamped birod swept through its pitchfork, both branches followed."""
    out = tmp_path_factory.mktemp("buckling")
    return run_sweep(scene("sweep-buckling"), checkpoint=out, **BUCKLING), out


def test_branch_point_located_and_both_branches_followed(buckling):
    res, _ = buckling
    t_star = euler_critical_time(scene("sweep-buckling"))
    bps = [e for e in res.events if e["type"] == "branch_point"]
    assert res.success and len(bps) == 1 and {s.branch for s in res.steps} == {0, 1, 2}
    assert bps[0]["parameter"] == pytest.approx(t_star, rel=BP_RTOL)
    end = {b: [s for s in res.steps if s.branch == b][-1] for b in (0, 1, 2)}
    assert all(s.parameter == 4.5 for s in end.values())
    m = {b: s.summary["start_moment"] for b, s in end.items()}
    assert abs(m[0]) < 1e-9 and abs(m[1]) > 0.1 and m[2] == pytest.approx(-m[1], rel=1e-6)  # mirror images
    assert min(s.parameter for s in res.steps if s.branch > 0) > t_star  # supercritical
    arc = run_sweep(scene("sweep-buckling"), method="arclength", switch_branches=False, start=2.5, stop=4.0)
    bp_arc = [e["parameter"] for e in arc.events if e["type"] == "branch_point"]
    assert bp_arc == [pytest.approx(t_star, rel=BP_RTOL)]


def test_resume_after_interruption_gives_the_same_table(buckling, tmp_path):
    full, full_dir = buckling
    sc = scene("sweep-buckling")

    class Interrupted(Exception):
        pass

    def interrupt(step):
        if step.index == 11:  # inside the first switched branch
            raise Interrupted

    with pytest.raises(Interrupted):
        run_sweep(sc, checkpoint=tmp_path, callback=interrupt, **BUCKLING)
    seen = []
    resumed = run_sweep(sc, checkpoint=tmp_path, resume=True, callback=seen.append, **BUCKLING)
    restored = [s.index for s in resumed.steps if s.restored]
    assert resumed.success and restored == list(range(len(restored))) and len(restored) >= 12
    assert [s.index for s in seen] == list(range(len(restored), len(full.steps)))  # nothing lost or redone
    assert (tmp_path / "sweep.csv").read_text() == (full_dir / "sweep.csv").read_text()
    assert [s.row() for s in resumed.steps] == [s.row() for s in full.steps]
    with np.load(full_dir / "steps.npz") as a, np.load(tmp_path / "steps.npz") as b:
        assert sorted(a.files) == sorted(b.files)
        assert all(np.array_equal(a[k], b[k]) for k in a.files)
    # a finished sweep is not recomputed
    again = run_sweep(sc, checkpoint=tmp_path, resume=True, callback=seen.append, **BUCKLING)
    assert "nothing recomputed" in again.message and len(seen) == len(full.steps) - len(restored)
    assert [s.row() for s in again.steps] == [s.row() for s in full.steps]


def test_snap_arch_example_passes_both_folds(tmp_path):
    path, folds, res, rise = load_example("sweep_snap_arch").main(tmp_path, overrides=["sweep.steps=2"])
    assert path.stat().st_size > 0 and (tmp_path / "sweep-snap-arch" / "bifurcation.png").is_file()
    assert res.success and res.steps[-1].parameter == 3.0
    assert [e["type"] for e in res.events] == ["fold", "fold"]
    upper, lower = folds[0]["parameter"], folds[1]["parameter"]
    assert 1.6 < upper < 1.8 and 0.5 < lower < 0.7
    assert rise[0] > 0.05 and rise[-1] < -0.04  # the arch snapped through to the inverted side
    lam = res.column("parameter")
    back = int(np.argmax(np.diff(lam) < 0))  # passed: after the limit load the parameter goes back
    assert back > 0 and lam[: back + 1].max() <= upper + 1e-9 and lam[back + 1] < lam[back]
    # independent estimate: the largest parameter on a finely sampled branch through the fold
    fine = run_sweep(scene("sweep-snap-arch"), start=1.65, stop=1.75, steps=1, max_step=0.005)
    lam = fine.column("parameter")
    k = int(np.argmax(lam))
    drop = max(lam[k] - lam[k - 1], lam[k] - lam[k + 1])
    assert lam[k] <= upper + 1e-9 and upper - lam[k] <= drop


def test_bimetal_example_parts_from_timoshenko(tmp_path):
    path, dT, u_birod, u_timo, res = load_example("sweep_bimetal").main(tmp_path, steps=20)
    assert path.stat().st_size > 0
    assert dT.tolist() == [200.0 * k / 20 for k in range(21)]
    ratio = u_birod[1:] / u_timo[1:]
    c_dT = 2e-3 * dT[1:]
    assert abs(ratio[0] - 1) < c_dT[0]  # first-order agreement as dT -> 0 (Sec. 5.3)
    assert np.all(np.diff(ratio) < 0) and ratio[-1] < 0.9  # they part at large dT


def test_scene_value_sweep_is_one_nlp():
    """A sweep over a scene value is a parameter sweep of one built NLP (issue 11), natural or
    arclength; a value that fixes the mesh (a rod length) is still rebuilt per step."""
    sc = scene("sweep-buckling", "sweep.switch_branches=false")
    for method in ("natural", "arclength"):
        res = run_sweep(sc, over="rods.plus.stiffness.stretch", start=3000.0, stop=2000.0, steps=2, method=method)
        lam = res.column("parameter")
        assert res.success and lam[0] == 3000.0 and lam[-1] == pytest.approx(2000.0) and np.all(np.diff(lam) < 0)
        k = [s.summary["stiffness_matrix"][0][0] for s in res.steps]  # k = k- + k+ at each parameter value
        assert k == pytest.approx(1000.0 + lam, rel=1e-12)
        assert res.nlps_built == 1
    with pytest.raises(SceneError, match="method"):
        sweep(sc, over="rods.minus.length", start=1.0, stop=1.1, method="arclength")


# -- CLI ---------------------------------------------------------------------------------------------
def test_cli_sweep_writes_and_does_not_recompute(tmp_path, capsys):
    out = tmp_path / "o"
    cfg = str(ROOT / "configs" / "sweep-buckling.yaml")
    assert main(["sweep", cfg, "--to", "2", "--steps", "2", "--out", str(out)]) == 0
    for name in ("sweep.csv", "steps.npz", "bifurcation.png", "sweep.json", "sweep.done"):
        assert (out / name).is_file(), name
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    assert [float(r["parameter"]) for r in rows] == [0.0, 1.0, 2.0]
    with np.load(out / "steps.npz") as z:
        assert {"0/x", "2/y", "2/N3"} <= set(z.files)
    assert json.loads((out / "sweep.json").read_text())["status"] == "success"
    mtime = (out / "steps.npz").stat().st_mtime_ns
    assert main(["sweep", cfg, "--to", "2", "--steps", "2", "--out", str(out), "--resume"]) == 0
    assert "nothing recomputed" in capsys.readouterr().out and (out / "steps.npz").stat().st_mtime_ns == mtime
    # another sweep in the same directory: --resume refuses, exit 2
    assert main(["sweep", cfg, "--to", "3", "--steps", "2", "--out", str(out), "--resume"]) == 2
    assert "another scene or other sweep settings" in capsys.readouterr().err


@pytest.mark.parametrize("args, keypath", [
    (["--steps", "2", "--set", "sweep.stepz=3"], "sweep.stepz"),
    (["--steps", "2", "--method", "bogus"], "sweep.method"),
    (["--milestones", "1,9"], "sweep.milestones[1]"),
    (["--over", "rods.minus.length", "--from", "1", "--to", "1.1", "--method", "arclength"],
     "sweep.method"),  # a length fixes the mesh: rebuilt per step, natural only
    (["--steps", "2", "--quantity", "end_angel"], "sweep.quantity"),  # found after the first solve
    (["--steps", "2", "--switch-branches", "0"], "sweep.switch_branches"),
    (["--steps", "2", "--set", "sweep.frames=[1]"], "sweep.frames"),
])
def test_cli_sweep_bad_input_exit_2_nothing_written(tmp_path, capsys, args, keypath):
    out = tmp_path / "o"
    code = main(["sweep", str(ROOT / "configs" / "sweep-buckling.yaml"), "--to", "2", "--out", str(out)] + args)
    err = capsys.readouterr().err
    # a value from a flag is reported with the flag (issue 18), one from --set as an override
    by_flag = "--set" not in args
    assert code == 2 and keypath in err and (("argument --" in err) if by_flag else ("<--set>" in err))
    assert not out.exists()


def test_cli_sweep_frames_one_png_per_accepted_step(tmp_path, capsys):
    out, frames = tmp_path / "o", tmp_path / "frames"
    cfg = str(ROOT / "configs" / "sweep-buckling.yaml")
    assert main(["sweep", cfg, "--to", "4", "--steps", "2", "--switch-branches", "1", "--frames", str(frames),
                 "--out", str(out)]) == 0
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    assert len(rows) > 3 and {r["branch"] for r in rows} == {"0", "1", "2"}  # the buckled branches too
    names = sorted(p.name for p in frames.glob("*.png"))
    assert names == [f"{int(r['step']):05d}.png" for r in rows]
    assert all((frames / n).stat().st_size > 0 for n in names)
    # the YAML key, relative to the output directory; a scene without a shape is refused (exit 2)
    res = run_sweep(scene("sweep-buckling"), stop=1.0, steps=1, frames="pics", checkpoint=tmp_path / "o2")
    assert sorted(p.name for p in (tmp_path / "o2" / "pics").glob("*.png")) == ["00000.png", "00001.png"]
    assert res.success
    line = str(ROOT / "configs" / "fig7-neo-hookean-stiffening.yaml")
    assert main(["sweep", line, "--to", "2", "--frames", str(frames), "--out", str(tmp_path / "o3")]) == 2
    assert "sweep.frames" in capsys.readouterr().err


def test_cli_natural_sweep_stops_at_the_fold_exit_1(tmp_path, capsys):
    out = tmp_path / "o"
    code = main(["sweep", str(ROOT / "configs" / "sweep-snap-arch.yaml"), "--method", "natural", "--from", "1.5",
                 "--to", "2", "--steps", "1", "--min-step", "0.02", "--set", "solve.max_iter=40", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 1 and "arclength" in err and "growth.time = " in err
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    assert 1.5 <= float(rows[-1]["parameter"]) < 1.6865  # every accepted step before the fold is kept
    assert not (out / "sweep.done").exists()

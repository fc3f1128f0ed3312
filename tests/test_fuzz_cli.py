r"""CLI fuzz harness (issue 17, item 7): random scene mutations, random `--set` values and option
combinations for `birod solve | validate | accuracy | sweep`, each run in a child process (so a
segfault or an uncaught exception is seen, not suffered).

Invariants checked on every example:
  * exit code in {0, 1, 2} (a signal, e.g. -11 SIGSEGV, fails);
  * no Python traceback on stderr;
  * nothing is written outside --out (the child's working directory holds only the scene file,
    a decoy file and --out);
  * exit 2 writes nothing (--out is not created, the decoy is untouched);
  * exit 0 of `solve` => result.json has success true, only finite numbers (no NaN, inf or null
    where a number belongs), and its stresses balance the scene's loads: re-checked here from
    solution.npz (trapezoid rule on the written samples, independent of birod_ocp.models.balance's
    Gauss quadrature of the trajectory).

Examples: FUZZ_EXAMPLES (default 40, ~20-30 s: the CI budget); for a local campaign
    FUZZ_EXAMPLES=400 FUZZ_RANDOM=1 FUZZ_LOG=fuzz.jsonl MPLBACKEND=Agg \
        python -m pytest -q -m slow tests/test_fuzz_cli.py
(FUZZ_RANDOM: new examples each run instead of the fixed derandomized set; FUZZ_LOG: one JSON line
per example; FUZZ_SHRINK=1: let Hypothesis shrink a failure to a minimal command line, slow
because every example is a child process).
"""
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).parent / "data"
SCENES = {"line": (DATA / "readme-line.yaml").read_text(), "planar": (DATA / "readme-planar.yaml").read_text()}
EXAMPLES = int(os.environ.get("FUZZ_EXAMPLES", "40"))  # 0.4-0.7 s each (measured: 300 in 114 s, 60 in 44 s)
TIMEOUT_S = 240

# keys of the scene-format example scenes (docs/guide/scene-format.md; and some that do not exist); values
# from the brief: 0, negative, huge, tiny, NaN, strings, plus ordinary ones so that some runs succeed
KEYS = {
    "line": ["rods.minus.length", "rods.minus.stiffness.stretch", "rods.plus.material.youngs_modulus",
             "rods.plus.section.width", "growth.time", "growth.plus.thermal", "loads.force", "boundary.end.force",
             "boundary.start", "boundary.end", "solve.intervals", "solve.degree", "solve.tolerance",
             "solve.max_iter", "solve.scheme", "solve.method", "solve.ipopt", "solve.homotopy",
             "solve.estimate", "rods.minus.inextensible", "model", "name", "no.such.key"],
    "planar": ["rods.minus.length", "rods.plus.length", "rods.minus.stiffness.bend",
               "rods.plus.material.youngs_modulus",
               "rods.plus.material.poisson_ratio", "rods.plus.intrinsic.u2", "attachment.distance",
               "attachment.centreline", "growth.time", "growth.plus.stretch", "loads.force", "loads.moment",
               "boundary.start", "boundary.end", "boundary.end.force", "solve.intervals", "solve.degree",
               "solve.tolerance", "solve.method", "solve.ipopt", "rods.plus.inextensible", "name"],
}
PLAUSIBLE = st.sampled_from(["0.5", "0.9", "1.5", "2", "0.1", "0.01", "10", "1e3", "1e6", "8", "3"])
VALUES = st.one_of(
    PLAUSIBLE,
    st.sampled_from(["0", "-1", "-0.5", "1e300", "1e-300", "1e40", "1e-40", "nan", ".nan", ".inf", "-.inf",
                     "abc", "''", "[]", "{}", "null", "true", "2", "0.5", "3", "1e5", "[0, 0]", "[0, -0.02]",
                     "[1, 2, 3]", "free", "fixed", "clamped", "pinned", "closed", "\"s0*t\"", "\"1/0\"",
                     "\"log(s0)\"", "radau", "newton", "ipopt", "off", "{linear_solver: ma97}",
                     "{linear_solver: ma27}", "{linear_solver: mumps}", "{max_iter: 1}", "{tol: -1}",
                     "{no_such_option: 1}", "{force: [0, 0.01], moment: 0.001}", "{position: [1, 0]}"]),
    st.floats(allow_nan=True, allow_infinity=True, width=64).map(repr),
    st.integers(-10, 3000).map(str),  # sizes above the limits are refused; below them, solves stay short
    st.text("abc01.-e", min_size=0, max_size=6),
)
OUT_KINDS = st.sampled_from(["fresh", "fresh", "fresh", "nested", "existing-file", "inside-file"])


@st.composite
def invocations(draw):
    model = draw(st.sampled_from(sorted(SCENES)))
    command = draw(st.sampled_from(["solve", "solve", "validate", "accuracy", "sweep"]))
    sets = [f"{k}={v}" for k, v in draw(st.lists(st.tuples(st.sampled_from(KEYS[model]), VALUES),
                                                 max_size=3))]
    args = []
    if command == "solve":
        args += draw(st.sampled_from([["--no-plots"], ["--no-plots"], []]))
    elif command == "accuracy":
        args += ["--intervals", draw(st.sampled_from(["2,4", "4", "0", "x", "3,1000000"])),
                 "--degrees", draw(st.sampled_from(["2", "1,2", "10", "0"])),
                 "--schemes", draw(st.sampled_from(["radau", "legendre", "gauss", "radau,legendre", ""]))]
    elif command == "sweep":
        args += ["--over", draw(st.sampled_from(["growth.time", "growth.time", "rods.minus.length", "model", "t",
                                                 "no.such.key"])),
                 "--from", draw(st.sampled_from(["0", "1", "-1", "nan", "abc"])),
                 "--to", draw(st.sampled_from(["1", "2", "1e300", "0"])),
                 "--steps", draw(st.sampled_from(["1", "2", "0", "-3"]))]
        args += draw(st.sampled_from([[], ["--method", "arclength"], ["--method", "natural"], ["--method", "zig"]]))
    return model, command, sets, args, draw(OUT_KINDS)


def _numbers_finite(obj, path=""):
    """Key path of the first non-finite number in a JSON object (json.load turns NaN into nan)."""
    if isinstance(obj, dict):
        for k, v in obj.items():
            bad = _numbers_finite(v, f"{path}.{k}")
            if bad:
                return bad
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            bad = _numbers_finite(v, f"{path}[{i}]")
            if bad:
                return bad
    elif isinstance(obj, float) and not math.isfinite(obj):
        return path or "<root>"
    return None


def _trapz(y, x):
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x)))


def _check_balance_from_files(out: Path, model: str):
    """n(L) - n(0) + int f dS = 0 from the written samples, relative to the load (trapezoid rule,
    O(h^2) with 201 samples: 1e-3 is far above its error and far below an O(1) imbalance)."""
    from birod_ocp import load_scenes

    sc = load_scenes(out / "scene.yaml")[0]
    data = np.load(out / "solution.npz")
    t = float(json.loads((out / "result.json").read_text())["parameters"].get("t", sc.data["growth"]["time"]))
    loads = sc.data.get("loads") or {}
    s0, S = data["s0"], data["S"]
    if model == "line":
        n = data["N3"][None, :]
        f = np.atleast_2d(np.broadcast_to(loads["force"].evaluate(s0=s0, t=t), s0.shape)) if loads.get("force") \
            else np.zeros_like(n)
    else:
        n = np.vstack([data["nx"], data["ny"]])
        f = np.vstack([np.broadcast_to(e.evaluate(s0=s0, t=t), s0.shape) for e in loads["force"]]) \
            if loads.get("force") else np.zeros_like(n)
    resid = n[:, -1] - n[:, 0] + np.array([_trapz(fi, S) for fi in f])
    scale = max(float(np.abs(f).max(initial=0.0)) * abs(S[-1] - S[0]), float(np.abs(n[:, [0, -1]]).max()), 1e-300)
    assert np.all(np.abs(resid) <= 1e-3 * scale + 1e-12 * float(np.abs(n).max(initial=0.0))), (resid, scale)


def _listing(root: Path) -> dict:
    return {str(p.relative_to(root)): (p.stat().st_size if p.is_file() else -1) for p in root.rglob("*")}


def run_example(tmp: Path, model, command, sets, args, out_kind):
    work = tmp / "work"
    work.mkdir()
    (work / "scene.yaml").write_text(SCENES[model])
    decoy = work / "decoy.txt"
    decoy.write_text("do not touch")
    out = {"fresh": work / "out", "nested": work / "a" / "b" / "out", "existing-file": decoy,
           "inside-file": decoy / "out"}[out_kind]
    cmd = [sys.executable, "-m", "birod_ocp.cli", command, "scene.yaml"]
    for s in sets:
        cmd += ["--set", s]
    cmd += args
    if command != "validate":
        cmd += ["--out", str(out.relative_to(work))]
    before = _listing(work)
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=str(ROOT))
    p = subprocess.run(cmd, cwd=work, capture_output=True, text=True, timeout=TIMEOUT_S, env=env)
    what = f"{' '.join(cmd[3:])}\n--- stderr ---\n{p.stderr[-3000:]}"
    assert p.returncode in (0, 1, 2), f"exit {p.returncode}: {what}"
    assert "Traceback" not in p.stderr, what
    after = _listing(work)
    outside = {k for k in set(after) | set(before) if after.get(k) != before.get(k)}
    if command != "validate" and out_kind in ("fresh", "nested"):
        rel = str(out.relative_to(work))
        parents = {str(Path(rel).parents[i]) for i in range(len(Path(rel).parents) - 1)}
        outside = {k for k in outside if not (k == rel or k.startswith(rel + os.sep) or k in parents)}
    assert not outside, f"written outside --out: {sorted(outside)}: {what}"
    assert decoy.read_text() == "do not touch", what
    if p.returncode == 2:
        assert after == before, f"exit 2 wrote {sorted(set(after) - set(before))}: {what}"
    if p.returncode == 0 and command == "solve":
        rec = json.loads((out / "result.json").read_text())
        assert rec["success"] is True and rec["status"] == "success", what
        assert rec["max_residual"] is not None and rec["error_estimate"] is not None, what
        assert _numbers_finite(rec) is None, f"non-finite {_numbers_finite(rec)}: {what}"
        assert "null" not in json.dumps(rec["summary"]), what
        _check_balance_from_files(out, model)
    if os.environ.get("FUZZ_LOG"):  # one JSON line per example: what ran and how it ended
        with open(os.environ["FUZZ_LOG"], "a") as fh:
            fh.write(json.dumps({"cmd": cmd[3:], "out": out_kind, "exit": p.returncode,
                                 "last": (p.stderr.strip().splitlines() or [""])[-1][:300]}) + "\n")
    return p.returncode


@pytest.mark.slow
@settings(max_examples=EXAMPLES, deadline=None, derandomize=not os.environ.get("FUZZ_RANDOM"),
          phases=[Phase.explicit, Phase.generate] + ([Phase.shrink] if os.environ.get("FUZZ_SHRINK") else []),
          database=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(inv=invocations())
def test_cli_fuzz(tmp_path_factory, inv):
    run_example(tmp_path_factory.mktemp("fuzz"), *inv)


@pytest.mark.parametrize("inv", [
    # the defects of issue 17, as fuzz examples (kept: they must stay fixed)
    ("planar", "solve", ["solve.ipopt={linear_solver: ma97}", "solve.method=ipopt"], ["--no-plots"], "fresh"),
    ("planar", "solve", ["rods.plus.material.youngs_modulus=1e40"], ["--no-plots"], "fresh"),
    ("line", "solve", ["growth.time=1e308"], ["--no-plots"], "fresh"),
    ("line", "accuracy", [], ["--schemes", "gauss"], "fresh"),
    ("line", "solve", [], ["--no-plots"], "inside-file"),
    ("line", "sweep", [], ["--to", "1", "--steps", "1"], "existing-file"),
    ("planar", "solve", ["solve.ipopt={no_such_option: 1}"], ["--no-plots"], "nested"),
])
def test_fuzz_regressions(tmp_path, inv):
    run_example(tmp_path, *inv)

"""Issue 32, sections 2 and 3: resources are refused before they are allocated, and every input
has one reading, the documented one.

Each test reproduces one defect found on main (its docstring says what happened) and fails on
it. Bad input: exit 2, the key path (or flag) and the limit in the message, no traceback, nothing
written. Timings of "refused quickly" are measured around `main()` in a child process (the
import of casadi is not the refusal's cost), with a generous bound: the defects took minutes or
gigabytes, the refusals take milliseconds.
"""
import http.server
import json
import logging
import math
import subprocess
import sys
import threading
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from birod_ocp import expr
from birod_ocp.atlas.api import resolve
from birod_ocp.atlas.driver import Atlas
from birod_ocp.atlas.engines import SchedulerUnavailable, check_scheduler, cores
from birod_ocp.cli import main
from birod_ocp.errors import SceneError
from birod_ocp.scene import load_scenes
from birod_ocp.scene.yamlnodes import MAX_TEXT, parse_override

DATA = Path(__file__).parent / "data"
LINE, PLANAR = DATA / "readme-line.yaml", DATA / "readme-planar.yaml"
DESIGN = Path(__file__).parents[1] / "configs" / "design-bimetal-curvature.yaml"
# the issue asks for refusals within 2 s; measured here 0.04-1.05 s on a loaded 2-core machine (the alias
# chain is the slowest: 100,000 nodes built before the limit). 3 s leaves a loaded CI room and is still
# 20x below the defects (30-120 s, or a MemoryError)
FAST_S = 3.0

_TIMED = """import json, sys, time
from birod_ocp.cli import main
import birod_ocp.scene, birod_ocp.models.registry, birod_ocp.atlas.command, birod_ocp.problem  # imports are not timed
t = time.perf_counter()
code = main(sys.argv[1:])
print(json.dumps({"code": code, "s": time.perf_counter() - t}))
"""


def timed_main(*args, cwd=None, timeout=120):
    """(exit code, seconds in main(), stderr) of `birod ARGS` in a child process."""
    p = subprocess.run([sys.executable, "-c", _TIMED, *map(str, args)], capture_output=True, text=True,
                       cwd=cwd, timeout=timeout)
    assert "Traceback" not in p.stderr, p.stderr[-3000:]
    rec = json.loads(p.stdout.strip().splitlines()[-1])
    return rec["code"], rec["s"], p.stderr


def run(capsys, *args):
    code = main([str(a) for a in args])
    return code, capsys.readouterr().err


# -- 2. resources -------------------------------------------------------------------------------
def test_atlas_grid_over_the_point_limit_exit_2_before_allocating(tmp_path):
    """Was: `--grid growth.time=0:1:1000000000` allocated 7.45 GiB and died with a MemoryError
    traceback (here 10^12 points: three axes of 10^4)."""
    code, s, err = timed_main("atlas", LINE, "--grid", "growth.time=0:1:10000", "rods.minus.length=1:2:10000",
                              "rods.plus.length=1:2:10000", "--out", tmp_path / "o")
    assert code == 2 and s < FAST_S, (code, s, err)
    assert "--grid" in err and "at most 100000 points" in err and "1000000000000 points" in err
    assert not (tmp_path / "o").exists()


def test_atlas_point_limit_is_raised_explicitly():
    """max_points (--max-points) raises the limit, up to its ceiling."""
    sc = load_scenes(LINE)[0]
    with pytest.raises(SceneError, match="at most 2 points"):
        resolve(sc, {"grid": ["growth.time=0:1:3"], "max_points": 2})
    spec, _, _ = resolve(sc, {"grid": ["growth.time=0:1:3"], "max_points": 3})
    assert spec.max_points == 3 and spec.axes[0].n == 3
    with pytest.raises(SceneError, match="max_points"):
        resolve(sc, {"grid": ["growth.time=0:1:3"], "max_points": 10**6 + 1})
    with pytest.raises(SceneError, match=r"sample\[0\].*at most 100000 points"):
        resolve(sc, {"sample": ["lhs:1000000000", "growth.time=0:1"]})


def test_atlas_grid_values_rounding_to_duplicates_exit_2(tmp_path, capsys):
    """Was: `--grid growth.time=1:1.0000000000000002:3` a ValueError traceback."""
    code, err = run(capsys, "atlas", LINE, "--grid", "growth.time=1:1.0000000000000002:3", "--out", tmp_path / "o")
    assert code == 2 and "--grid[0]" in err and "3 distinct values" in err
    assert not (tmp_path / "o").exists()


def test_atlas_workers_capped_at_cores_and_chains_unless_forced(caplog):
    """Was: `--workers 12` started 12 processes for 2 points. The cap is min(cores, chains): at
    most one point of a chain is in flight (a 2-point line is one chain; --no-chain: 2)."""
    sc = load_scenes(LINE)[0]
    for chain, chains in ((True, 1), (False, 2)):
        spec, params, rebuild = resolve(sc, {"grid": ["growth.time=0:1:2"], "workers": 12, "chain": chain})
        with caplog.at_level(logging.WARNING):
            at = Atlas(sc, spec, params, rebuild)
        assert at.spec.workers == min(cores(), chains) < 12
        assert "workers 12 capped" in caplog.text and "--force-workers" in caplog.text
    spec, params, rebuild = resolve(sc, {"grid": ["growth.time=0:1:2"], "workers": 12, "force_workers": True})
    assert Atlas(sc, spec, params, rebuild).spec.workers == 12


def test_design_starts_bounded(capsys):
    """Was: `design.starts: 1000000000` accepted; the runs went on until killed."""
    code, err = run(capsys, "validate", DESIGN, "--set", "design.starts=1000000000")
    assert code == 2 and "design.starts" in err and "[1, 1000]" in err


def _alias_chain() -> str:
    """A 341-character --set value expanding to 10^9 nodes (9 levels of 10 aliases)."""
    levels = ["a: &a [x, x, x, x, x, x, x, x, x, x]"]
    for prev, cur in zip("abcdefgh", "bcdefghi"):
        levels.append(f"{cur}: &{cur} [" + ",".join([f"*{prev}"] * 10) + "]")
    return "{" + ", ".join(levels) + "}"


def test_set_alias_chain_refused_quickly():
    """Was: an alias chain in `--set sweep=...` hung at 1.7 GB (the file limit did not apply)."""
    code, s, err = timed_main("validate", LINE, "--set", "sweep=" + _alias_chain(), timeout=60)
    assert code == 2 and s < FAST_S, (code, s, err)
    assert "<--set>: sweep" in err and "100000 YAML nodes" in err


def test_huge_scene_refused_unread(tmp_path):
    """Was: a 33 MB scene was composed in full (2 GB, still running at 120 s)."""
    big = tmp_path / "big.yaml"
    big.write_text(LINE.read_text() + "sweep: [" + "1, " * 11_000_000 + "]\n")
    code, s, err = timed_main("validate", big, timeout=60)
    assert code == 2 and s < FAST_S, (code, s, err)
    assert f"at most {MAX_TEXT} characters" in err and str(big) in err


@pytest.mark.parametrize("where", ["file", "set"])
def test_deep_flow_nesting_refused_while_composing(tmp_path, where):
    """Was: `[` x 600 a RecursionError traceback (the depth check ran after composition)."""
    deep = "[" * 600 + "]" * 600
    if where == "file":
        f = tmp_path / "deep.yaml"
        f.write_text(LINE.read_text() + f"sweep: {deep}\n")
        code, s, err = timed_main("validate", f)
        assert f"{f}:{len(LINE.read_text().splitlines()) + 1}:" in err  # the line of the 65th '['
    else:
        code, s, err = timed_main("validate", LINE, "--set", f"sweep={deep}")
        assert "<--set>: sweep" in err
    assert code == 2 and s < FAST_S and "at most 64 levels of nesting" in err


def test_text_limit_applies_to_set_values():
    with pytest.raises(SceneError, match=f"at most {MAX_TEXT} characters"):
        parse_override("name=" + "x" * (MAX_TEXT + 1))


# -- expressions --------------------------------------------------------------------------------
def test_long_sum_parses_and_builds_without_recursion():
    """Was: a 1,000-term sum a RecursionError (a left-deep tree evaluated recursively). Now a
    flat chain: numpy and CasADi (SX and MX, a Function and its Jacobian) give the closed form
    sum_{i<1000} i s0 = 499500 s0 (exact in double precision for s0 = 0.5: integers times 2^-1)."""
    e = expr.parse("+".join(f"{i}*s0" for i in range(1000)), {"s0"})
    assert e.evaluate(s0=0.5) == 499500 * 0.5
    for S in (ca.SX, ca.MX):
        s = S.sym("s")
        f = ca.Function("f", [s], [e.casadi(s0=s), ca.jacobian(e.casadi(s0=s), s)])
        val, jac = f(0.5)
        assert float(val) == 249750.0 and float(jac) == 499500.0
    assert expr.parse("1-2-3", ()).value == -4.0 and expr.parse("8/4/2", ()).value == 1.0  # left to right


@pytest.mark.parametrize("text, what", [
    ("(" * 200 + "s0" + ")" * 200, "nesting deeper than 50"),
    ("2^" * 200 + "s0", "nesting deeper than 50"),
    ("-" * 1000 + "s0", "nesting deeper than 50"),
    ("sin(" * 150 + "s0" + ")" * 150, "nesting deeper than 50"),
    ("(" * 51 + "s0" + ")" * 51, "nesting deeper than 50"),
    ("s0+" * 350_000 + "s0", "characters (the limit is 100000)"),
], ids=["parentheses-200", "power-chain-200", "unary-minus-1000", "calls-150", "parentheses-51", "1-MB"])
def test_deep_or_long_expressions_refused_with_the_limit(text, what):
    """Was: a RecursionError traceback (nesting 200 deep, chains of ^ or unary minus, 1 MB)."""
    with pytest.raises(expr.ExprError, match=what.replace("(", r"\(").replace(")", r"\)")) as exc:
        expr.parse(text, {"s0"})
    assert len(str(exc.value)) < 300  # the text is not repeated in full


def test_expressions_at_the_nesting_limit_parse_on_a_deep_stack():
    """MAX_DEPTH levels of calls (the parser's deepest recursion, ~9 frames a level) parse with 400
    frames of stack already used (a deep caller: pytest, the CLI, the validator)."""
    text = "sin(" * expr.MAX_DEPTH + "s0" + ")" * expr.MAX_DEPTH
    value = 2.0
    for _ in range(expr.MAX_DEPTH):
        value = math.sin(value)

    def nested(k):
        return expr.parse(text, {"s0"}).evaluate(s0=2.0) if k == 0 else nested(k - 1)
    assert nested(400) == pytest.approx(value, rel=1e-15)  # the same libm sin, applied in the same order


def test_deep_expression_in_a_scene_exit_2_with_the_key(capsys):
    code, err = run(capsys, "validate", PLANAR, "--set", "growth.plus={stretch: '" + "(" * 200 + "1" + ")" * 200 + "'}")
    assert code == 2 and "growth.plus.stretch" in err and "nesting deeper than 50" in err


# -- dask -----------------------------------------------------------------------------------------
class _Quiet(http.server.BaseHTTPRequestHandler):
    def log_message(self, *args):
        pass


@pytest.fixture
def http_port():
    srv = http.server.ThreadingHTTPServer(("127.0.0.1", 0), _Quiet)
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    yield srv.server_address[1]
    srv.shutdown()


@pytest.mark.parametrize("address, said", [
    ("garbage", "expected 'local' (a LocalCluster) or a scheduler address"),
    ("tcp://host-without-port", "expected 'local'"),
    ("tcp://127.0.0.1:1", "no Dask scheduler"),
    ("tcp://192.0.2.1:8786", "no Dask scheduler"),  # TEST-NET-1: unroutable (or refused)
    ("HTTP", "Dask scheduler"),
])
def test_bogus_dask_address_exit_2_nothing_written(tmp_path, capsys, http_port, address, said):
    """Was: tracebacks after 30-60 s, 'Unable to allocate 3.07 EiB' (an HTTP reply read as a
    Dask frame length) and a stray atlas.json."""
    address = f"tcp://127.0.0.1:{http_port}" if address == "HTTP" else address
    code, err = run(capsys, "atlas", LINE, "--grid", "growth.time=0:1:2", "--dask", address, "--dask-timeout", "1",
                    "--out", tmp_path / "o")
    assert code == 2 and said in err and "--dask" in err, err
    assert not (tmp_path / "o").exists()


def test_a_real_scheduler_passes_the_probe():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=0, processes=False, protocol="tcp", dashboard_address=None) as cl:
        check_scheduler(cl.scheduler_address, 5.0)
    with pytest.raises(SchedulerUnavailable):
        check_scheduler("tcp://127.0.0.1:1", 0.5)


# -- 3. input meaning -----------------------------------------------------------------------------
@pytest.mark.parametrize("form, readings", [
    ("010", "YAML 1.1 reads 8, YAML 1.2 10"), ("1:30", "YAML 1.1 reads 90"), ("0b11", "YAML 1.1 reads 3"),
    ("1_0", "YAML 1.1 reads 10"), ("0o10", "YAML 1.2 8"), ("0x10", "YAML 1.1 reads 16"),
])
@pytest.mark.parametrize("where", ["file", "set"])
def test_yaml_1_1_number_forms_refused_with_both_readings(tmp_path, capsys, form, readings, where):
    """Was: `length: 010` read as 8, `1:30` as 90, `0b11` as 3, `1_0` as 10 (YAML 1.1 resolvers)."""
    if where == "file":
        f = tmp_path / "s.yaml"
        f.write_text(LINE.read_text().replace("length: 1.0\n    stiffness", f"length: {form}\n    stiffness"))
        code, err = run(capsys, "validate", f)
        assert f"{f}:6: rods.minus.length" in err
    else:
        code, err = run(capsys, "validate", LINE, "--set", f"rods.minus.length={form}")
        assert "<--set>: rods.minus.length" in err
    assert code == 2 and readings in err and "plain decimal number" in err
    if form == "010":
        assert "write 10 or 8" in err


def test_decimal_numbers_and_quoted_forms_unchanged():
    sc = load_scenes(LINE, overrides=["rods.minus.length=10", "solve.intervals=12", "rods.plus.length='2'"])[0]
    assert sc.raw["rods"]["minus"]["length"] == 10 and sc.raw["solve"]["intervals"] == 12
    assert parse_override("a=-0")[2] == 0 and parse_override("a=010.5")[2] == 10.5
    assert parse_override("a='010'")[2] == "010"


def test_duplicate_keys_in_set_flow_mapping_refused(capsys):
    """Was: `--set 'boundary.end={force: 0.1, force: 0.2}'` accepted (the last won)."""
    code, err = run(capsys, "validate", LINE, "--set", "boundary.end={force: 0.1, force: 0.2}")
    assert code == 2 and "boundary.end.force" in err and "duplicate key 'force'" in err


def test_control_character_in_a_file_located(tmp_path, capsys):
    """Was: a ReaderError traceback (the loader was built outside the error handling)."""
    f = tmp_path / "ctl.yaml"
    f.write_text(LINE.read_text().replace("name: line-example", "name: line\x07example"))
    code, err = run(capsys, "validate", f)
    assert code == 2 and f"{f}:2:" in err and "#x0007 at column 11" in err


# -- design targets and bounds -------------------------------------------------------------------
@pytest.mark.parametrize("override, key", [
    ("design.objective[0].target=1e300", "design.objective[0].target"),
    ("design.objective[0].target='1/0'", "design.objective[0].target"),
    ("design.objective[0].weight=1e300", "design.objective[0].weight"),
])
def test_design_targets_outside_double_precision_exit_2(tmp_path, capsys, override, key):
    """Was: target 1e300 an OverflowError traceback (its square); '1/0' ran, exit 1, files written."""
    code, err = run(capsys, "design", DESIGN, "--set", override, "--out", tmp_path / "o", "--no-plots")
    assert code == 2 and key in err and "1e+100" in err, err
    assert not (tmp_path / "o").exists()


def test_design_bound_outside_double_precision_exit_2(tmp_path, capsys):
    """Was: `upper: 1e300` ran (the optimiser's scale 1e300) and exited 1 with files written."""
    f = tmp_path / "d.yaml"
    f.write_text(DESIGN.read_text().replace("upper: 1000.0", "upper: 1.0e300"))
    code, err = run(capsys, "design", f, "--out", tmp_path / "o", "--no-plots")
    assert code == 2 and "design.variables.growth.time.upper" in err and "1e+100" in err
    assert not (tmp_path / "o").exists()


# -- guess.npz -----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def guess_arrays(tmp_path_factory):
    """A real guess.npz of the scene-format line scene (tests/data/readme-line.yaml), as a dict of arrays."""
    from birod_ocp.post.guessfile import write_guess
    from birod_ocp.problem import Problem

    prob = Problem(load_scenes(LINE)[0])
    res = prob.solve()
    assert res.success
    path = write_guess(tmp_path_factory.mktemp("g") / "guess.npz", prob, res)
    with np.load(path) as f:
        return {k: np.array(f[k]) for k in f.files}


def _spoil(z, how):
    z = dict(z)
    x = next(k for k in z if k.startswith("x/"))
    if how == "short-state":
        z[x] = z[x][:-5]
        return z, x
    if how == "empty":
        z["sigma"] = np.zeros(0)
        return z, "sigma"
    if how == "2-d":
        z[x] = np.stack([z[x], z[x]])
        return z, x
    if how == "strings":
        z[x] = z[x].astype(str)
        return z, x
    if how == "decreasing":
        z["sigma"] = z["sigma"][::-1].copy()
        return z, "sigma"
    w = next((k for k in z if k.startswith("w/")), "w/extra")  # a constant as a vector
    z[w] = np.array([1.0, 2.0])
    return z, w


@pytest.mark.parametrize("how", ["short-state", "empty", "2-d", "strings", "decreasing", "vector-constant"])
def test_malformed_guess_npz_names_the_array(tmp_path, capsys, guess_arrays, how):
    """Was: numpy tracebacks (np.interp of mismatched lengths, float() of a vector, ...)."""
    z, name = _spoil(guess_arrays, how)
    np.savez(tmp_path / "g.npz", **z)
    code, err = run(capsys, "solve", LINE, "--set", f"solve.guess={tmp_path / 'g.npz'}", "--out", tmp_path / "o",
                    "--no-plots")
    assert code == 2 and "solve.guess" in err and f"{name} of shape" in err, err
    assert not (tmp_path / "o").exists()


def test_well_formed_guess_npz_still_read(tmp_path, capsys, guess_arrays):
    np.savez(tmp_path / "g.npz", **guess_arrays)
    code, err = run(capsys, "solve", LINE, "--set", f"solve.guess={tmp_path / 'g.npz'}", "--out", tmp_path / "o",
                    "--no-plots")
    assert code == 0, err

r"""`--set` fuzz campaign (issue 32): random override values aimed at the reader's limits -- huge
and deep YAML (alias chains, long flow lists, nesting), the number forms YAML 1.1 and 1.2 read
differently, long and deep expressions, control characters, duplicate keys -- on the line scene
of docs/guide/scene-format.md, for `birod validate` and `birod solve`.

Invariants on every example:
  * exit code in {0, 1, 2};
  * no exception escapes main() (a RecursionError, MemoryError or ReaderError would) and no
    traceback is printed;
  * exit 2 writes nothing (--out is not created);
  * every example ends within PER_EXAMPLE_S (the limits bound the reader's work: the defects
    hung for minutes).

The examples run in this process, not in a child as tests/test_fuzz_cli.py does: what is fuzzed
here is the reader, in Python, and a child costs ~3 s of imports per example. Examples:
FUZZ_SET_EXAMPLES (default 25, ~10-20 s); a local campaign:
    FUZZ_SET_EXAMPLES=500 FUZZ_RANDOM=1 FUZZ_LOG=set.jsonl MPLBACKEND=Agg \
        python -m pytest -q -m slow tests/test_fuzz_set.py
"""
import json
import os
import tempfile
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from birod_ocp.cli import main

LINE = Path(__file__).parent / "data" / "readme-line.yaml"
EXAMPLES = int(os.environ.get("FUZZ_SET_EXAMPLES", "25"))
PER_EXAMPLE_S = 30.0  # a solve of the scene-format line scene takes ~1 s; a refusal milliseconds to ~1 s

KEYS = ["sweep", "rods.minus.length", "rods.plus.material.youngs_modulus", "growth.time", "growth.plus",
        "loads.force", "boundary.end", "boundary.end.force", "solve.intervals", "solve.degree", "outputs.samples",
        "name", "design"]

NUMBER_FORMS = st.sampled_from(["010", "-010", "+010", "00", "0o7", "0O17", "0x1F", "0b101", "1_000", "1_0.5", "1:30",
                                "1:30:00", "12:30.5", "1__0", "0", "-0", "1e400", "-1e400", "1e-400", ".5", "5.",
                                "0.0", "1e3", "2", "0.5", "'010'", "'1:30'", "\"0x10\"", "10", "1.0"])


@st.composite
def alias_chain(draw):
    width, depth = draw(st.integers(1, 12)), draw(st.integers(1, 10))
    levels = ["l0: &l0 [" + ", ".join(["x"] * width) + "]"]
    for k in range(1, depth):
        levels.append(f"l{k}: &l{k} [" + ", ".join([f"*l{k - 1}"] * width) + "]")
    return "{" + ", ".join(levels) + "}"


def _nest(d, kind):
    return {"list": "[" * d + "]" * d, "map": "{a: " * d + "1" + "}" * d,
            "block": "".join(f"\n{'  ' * i}a:" for i in range(d)) + " 1"}[kind]


HUGE_YAML = st.one_of(
    alias_chain(),
    st.tuples(st.sampled_from([10, 1000, 19_000, 21_000]), st.sampled_from(["1, ", "[], ", "a, "])).map(
        lambda t: "[" + t[1] * t[0] + "]"),
    st.tuples(st.integers(1, 700), st.sampled_from(["list", "map", "block"])).map(lambda t: _nest(*t)),
    st.sampled_from(["{force: 0.1, force: 0.2}", "{a: 1, a: 1}", "{<<: {a: 1}, a: 2}", "[*nope]", "&a [*a]",
                     "1\x07", "\x00", "a\x1bb", "'\x7f'", "--- 1\n--- 2", "!!python/object:os.system ls",
                     "!!binary AA=="]),
)


def _expression(kind, n):
    return {"sum": "+".join(["0.001*s0"] * n), "parens": "(" * n + "s0" + ")" * n,
            "power": "1+" + "1^" * n + "s0", "minus": "1+" + "-" * n + "s0",
            "calls": "sin(" * n + "s0" + ")" * n, "long": "1+" + "s0*0+" * n + "0"}[kind]


EXPRESSIONS = st.tuples(st.sampled_from(["sum", "parens", "power", "minus", "calls", "long"]),
                        st.sampled_from([1, 10, 99, 100, 101, 300, 1000, 20_000])).map(
    lambda t: "'" + _expression(*t) + "'")
TEXT = st.text("[]{}:,&*!|>'\"#%@`-? 01.eaZ\t\n", max_size=24)
VALUES = st.one_of(NUMBER_FORMS, HUGE_YAML, EXPRESSIONS, TEXT)


def _override(key, value):
    if key == "growth.plus" and value.startswith("'"):  # an expression where the line scene takes one
        return f"growth.plus={{stretch: {value}}}"
    return f"{key}={value}"


def run_example(capsys, command, sets):
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "o"
        args = [command, str(LINE)] + [a for s in sets for a in ("--set", s)]
        if command == "solve":
            args += ["--no-plots", "--out", str(out)]
        t = time.perf_counter()
        code = main(args)  # an exception here fails the example: it would be a traceback
        took = time.perf_counter() - t
        err = capsys.readouterr().err
        what = f"{' '.join(a[:200] for a in args)}\n--- stderr ---\n{err[-2000:]}"
        assert code in (0, 1, 2), what
        assert "Traceback" not in err, what
        if code == 2:
            assert not out.exists(), what
        assert took < PER_EXAMPLE_S, f"{took:.1f} s: {what}"
        if os.environ.get("FUZZ_LOG"):  # one JSON line per example: how it ended
            with open(os.environ["FUZZ_LOG"], "a") as fh:
                fh.write(json.dumps({"command": command, "sets": [v[:120] for v in sets], "exit": code, "s": took,
                                     "last": (err.strip().splitlines() or [""])[-1][:200]}) + "\n")
        return code


@pytest.mark.slow
@settings(max_examples=EXAMPLES, deadline=None, derandomize=not os.environ.get("FUZZ_RANDOM"),
          phases=[Phase.explicit, Phase.generate], database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(command=st.sampled_from(["validate", "validate", "solve"]),
       sets=st.lists(st.tuples(st.sampled_from(KEYS), VALUES).map(lambda kv: _override(*kv)), min_size=1, max_size=2))
def test_set_fuzz(capsys, command, sets):
    run_example(capsys, command, sets)


@pytest.mark.parametrize("sets", [
    # the defects of issue 32 as fixed examples (they must stay fixed)
    ["sweep={l0: &l0 [x,x,x,x,x,x,x,x,x,x], l1: &l1 [*l0,*l0,*l0,*l0,*l0,*l0,*l0,*l0,*l0,*l0], "
     "l2: &l2 [*l1,*l1,*l1,*l1,*l1,*l1,*l1,*l1,*l1,*l1], l3: &l3 [*l2,*l2,*l2,*l2,*l2,*l2,*l2,*l2,*l2,*l2], "
     "l4: &l4 [*l3,*l3,*l3,*l3,*l3,*l3,*l3,*l3,*l3,*l3], l5: &l5 [*l4,*l4,*l4,*l4,*l4,*l4,*l4,*l4,*l4,*l4]}"],
    ["sweep=" + "[" * 600 + "]" * 600],
    ["rods.minus.length=010"], ["solve.intervals=1_0"], ["growth.time=1:30"], ["outputs.samples=0b11"],
    ["boundary.end={force: 0.1, force: 0.2}"],
    ["growth.plus={stretch: '" + "(" * 200 + "1" + ")" * 200 + "'}"],
    ["loads.force='" + "+".join(["0.001*s0"] * 1000) + "'"],
], ids=["alias-chain", "deep-list", "010", "1_0", "1:30", "0b11", "duplicate-key", "deep-expression", "1000-terms"])
def test_set_fuzz_regressions(capsys, sets):
    assert run_example(capsys, "solve", sets) in ((0,) if sets[0].startswith("loads") else (2,))

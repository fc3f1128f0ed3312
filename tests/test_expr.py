"""Safe expressions: grammar, errors with columns, numpy/CasADi agreement."""

import math
import pickle

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from birod_ocp.expr import Expr, ExprError, constant, parse

ST = frozenset({"s0", "t"})
# numpy and CasADi evaluate the same float operations; 1e-12 relative allows for
# different libm implementations of transcendental functions.
RTOL = 1e-12


@pytest.mark.parametrize("text, value", [
    ("1 + 2*3", 7.0), ("(1 + 2)*3", 9.0), ("8/4/2", 1.0), ("2 - 3 - 4", -5.0),
    ("2^3^2", 512.0), ("2**3**2", 512.0), ("-2^2", -4.0), ("-2**2", -4.0), ("2^-1", 0.5),
    ("-(2)^2", -4.0), ("(-2)^2", 4.0), ("+3", 3.0), ("--3", 3.0), ("2*-3", -6.0),
    ("1e-3", 1e-3), ("2.0e5", 2e5), (".5", 0.5), ("5.", 5.0), ("1E+2", 100.0),
    ("pi", math.pi), ("cos(pi)", -1.0), ("atan2(1, 1)", math.pi / 4), ("min(2, 3)", 2.0),
    ("max(2, 3)", 3.0), ("abs(-1.5)", 1.5), ("sqrt(16)", 4.0), ("exp(log(3))", 3.0),
    ("2*3^2", 18.0), ("1 - 2^2*3", -11.0), ("  7  ", 7.0),
])
def test_precedence_and_constants(text, value):
    e = parse(text, ST)
    assert e.is_constant and e.symbols == frozenset()
    assert e.value == pytest.approx(value, rel=1e-15)


def test_numbers_give_constants():
    assert parse(3, ST).value == 3.0 and parse(2.5, ST).is_constant
    assert constant(1.5).value == 1.5
    with pytest.raises(ExprError):
        parse(True, ST)
    with pytest.raises(ExprError):
        parse([1], ST)


def test_symbols_used_and_evaluate_broadcasts():
    e = parse("1 + 0.5*s0*t", ST)
    assert e.symbols == ST and not e.is_constant
    s0 = np.linspace(0.0, 1.0, 5)
    np.testing.assert_allclose(e.evaluate(s0=s0, t=2.0), 1 + s0)
    assert isinstance(e.evaluate(s0=0.5, t=2.0), float)
    c = parse("2", ST)
    np.testing.assert_array_equal(c.evaluate(s0=s0, t=0.0), np.full(5, 2.0))
    with pytest.raises(ExprError, match="not constant"):
        _ = e.value
    with pytest.raises(ExprError, match="needs a value for t"):
        e.evaluate(s0=1.0)


def test_casadi_types():
    e = parse("s0^2 + t", ST)
    x = ca.SX.sym("x")
    out = e.casadi(s0=x, t=1.0)
    assert isinstance(out, ca.SX)
    assert float(ca.Function("f", [x], [out])(3.0)) == 10.0
    m = ca.MX.sym("m")
    assert isinstance(parse("2", ST).casadi(s0=m, t=0.0), ca.MX)
    assert float(parse("1/4", ST).casadi()) == 0.25


@pytest.mark.parametrize("text, col, what", [
    ("1 + x", 5, "unknown symbol 'x'"), ("s0 + T", 6, "unknown symbol 'T'"),
    ("1 +", 4, "unexpected end"), ("2 3", 3, "unexpected '3'"), ("(1 + 2", 7, "expected ')'"),
    ("1 + 2)", 6, "unexpected ')'"), ("foo(1)", 1, "unknown function 'foo'"),
    ("sin(1, 2)", 1, "takes 1 argument"), ("atan2(1)", 1, "takes 2 arguments"),
    ("a.b", 2, "unexpected character '.'"), ("s0.real", 3, "unexpected character '.'"),
    ("__import__('os')", 12, "unexpected character"), ("__import__(s0)", 1, "unknown function"),
    ("1 # 2", 3, "unexpected character '#'"), ("", 1, "empty"), ("sin", 1, "without arguments"),
    ("2 ** * 3", 6, "unexpected '*'"), ("x[0]", 2, "unexpected character '['"),
    ("s0 t", 4, "unexpected 't'"), ("lambda", 1, "unknown symbol 'lambda'"),
    ("1; 2", 2, "unexpected character ';'"),
])
def test_errors_name_the_problem_and_column(text, col, what):
    with pytest.raises(ExprError) as info:
        parse(text, ST)
    assert info.value.column == col
    assert what in str(info.value)
    assert isinstance(info.value, ValueError)


def test_unknown_symbol_lists_allowed():
    with pytest.raises(ExprError, match=r"allowed symbols: s0, t"):
        parse("theta + 1", ST)
    assert parse("theta^2", {"theta"}).symbols == {"theta"}


def test_expr_is_immutable_hashable_picklable():
    e = parse("1 + s0", ST)
    with pytest.raises(AttributeError):
        e.text = "2"
    assert e == parse("1+s0", ST) and hash(e) == hash(parse("1+s0", ST))
    assert pickle.loads(pickle.dumps(e)) == e
    assert repr(e) == "Expr('1 + s0')"
    assert parse(e, ST) is e
    with pytest.raises(ExprError):
        parse(e, {"t"})


def test_composition():
    e = parse("s0", ST) * 2 + 1
    assert e.evaluate(s0=3.0) == 7.0 and e.symbols == {"s0"}
    assert (constant(2.0) * constant(0.5)).value == 1.0
    assert (1 - parse("t", ST)).evaluate(t=0.25) == 0.75
    assert (-parse("t", ST) ** 2).evaluate(t=3.0) == -9.0


def test_non_finite_constants_do_not_raise():
    assert math.isinf(parse("1/0", ST).value)
    assert math.isinf(parse("10^400", ST).value)


# ---------------------------------------------------------------- numpy vs casadi (hypothesis)

_LEAVES = st.sampled_from(["s0", "t", "2", "0.5", "pi", "1e-1"])
_UNARY = ["sin", "cos", "tanh", "atan", "exp", "abs", "sinh"]


def _grow(children):
    binop = st.tuples(children, st.sampled_from(["+", "-", "*"]), children).map(
        lambda x: f"({x[0]} {x[1]} {x[2]})")
    unary = st.tuples(st.sampled_from(_UNARY), children).map(lambda x: f"{x[0]}({x[1]})")
    two = st.tuples(st.sampled_from(["min", "max", "atan2"]), children, children).map(
        lambda x: f"{x[0]}({x[1]}, {x[2]})")
    neg = children.map(lambda c: f"-{c}")
    square = children.map(lambda c: f"{c}^2")
    return binop | unary | two | neg | square


EXPRESSIONS = st.recursive(_LEAVES, _grow, max_leaves=8)
_VALUES = st.floats(-2.0, 2.0, allow_nan=False)


@settings(max_examples=150, deadline=None)
@given(EXPRESSIONS, _VALUES, _VALUES)
def test_numpy_and_casadi_agree(text, s0, t):
    e = parse(text, ST)
    xs, xt = ca.SX.sym("s0"), ca.SX.sym("t")
    f = ca.Function("f", [xs, xt], [e.casadi(s0=xs, t=xt)])
    with np.errstate(all="ignore"):
        expected = e.evaluate(s0=s0, t=t)
    got = float(f(s0, t))
    if math.isfinite(expected):
        assert got == pytest.approx(expected, rel=RTOL, abs=1e-12)
    else:
        assert not math.isfinite(got)


@settings(max_examples=50, deadline=None)
@given(EXPRESSIONS)
def test_reparse_of_text_is_identical(text):
    e = parse(text, ST)
    assert parse(e.text, ST) == e
    assert isinstance(e, Expr)

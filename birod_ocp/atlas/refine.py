"""Refining an atlas: locate where a row predicate changes along one key by bisection, solving
the midpoints with the atlas' own job (`Atlas.evaluate`: the same worker task, NLP and rows as
the table's points), for several brackets at once (one round = one batch of points).

    at = atlas(scene, grid=[...], stability=True, quantities=["stability.index"])
    res = at.run()
    brackets = crossings(res.rows, at.spec, key="U2", side=lambda rows: rows[0]["stability.index"] > 0)
    found = bisect(at, brackets, "U2", side, xtol=1e-10)   # [Bracket(fixed, lo, hi, rows_lo, rows_hi)]

`side(rows)` gets a point's rows (one per branch with branches: all) and returns False/True for
the two sides (None: undecidable, e.g. a failed solve -- bisection then stops on that bracket
and says so). Plain bisection: after n rounds a bracket is (hi - lo) / 2^n wide, and the
change lies inside it whatever the predicate's values between the grid points.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, field

__all__ = ["Bracket", "crossings", "bisect"]
log = logging.getLogger(__name__)


@dataclass
class Bracket:
    fixed: dict           # the other keys' values
    lo: float             # side(lo) is False ...
    hi: float             # ... side(hi) True (lo > hi allowed: the key runs downwards)
    rounds: int = 0
    stopped: str = ""     # why bisection stopped early ('' if it reached xtol)
    evaluated: list = field(default_factory=list)  # (value, side) of every midpoint

    @property
    def mid(self) -> float:
        return 0.5 * (self.lo + self.hi)

    @property
    def width(self) -> float:
        return abs(self.hi - self.lo)


def _by_point(rows) -> dict:
    out = {}
    for r in rows:
        out.setdefault(r["point"], []).append(r)
    return out


def crossings(rows, spec, key: str, side) -> list:
    """Brackets along the grid key `key`: every pair of neighbouring grid points (all other keys
    equal) where side(rows) goes False -> True or True -> False, as Bracket(lo: False side, hi:
    True side)."""
    axes = {a.key: a.values() for a in spec.axes}
    if key not in axes:
        raise ValueError(f"crossings: {key!r} is not a grid key of the atlas ({', '.join(axes)})")
    others = [k for k in axes if k != key]
    lines = {}
    for pts in _by_point(rows).values():
        r0 = pts[0]
        lines.setdefault(tuple(r0[k] for k in others), []).append((r0[key], side(pts)))
    out = []
    for fixed, line in lines.items():
        line.sort()
        for (x0, s0), (x1, s1) in zip(line, line[1:]):
            if s0 is None or s1 is None or s0 == s1:
                continue
            lo, hi = (x0, x1) if not s0 else (x1, x0)
            out.append(Bracket(dict(zip(others, fixed)), lo, hi))
    return out


def bisect(at, brackets: list, key: str, side, xtol: float, max_rounds: int = 200, engine=None) -> list:
    """Halve every bracket until it is at most xtol wide; each round solves the midpoints of the
    open brackets as one batch through `at.evaluate`. Returns the brackets (updated in place)."""
    open_ = [b for b in brackets if b.width > xtol]
    for _ in range(max_rounds):
        if not open_:
            break
        mids = [b.mid for b in open_]
        results = at.evaluate([{**b.fixed, key: m} for b, m in zip(open_, mids)], engine=engine)
        still = []
        for b, m, rows in zip(open_, mids, results):
            s = side(rows)
            b.evaluated.append((m, s))
            if s is None:
                b.stopped = f"undecidable at {key} = {m!r}: " + "; ".join(str(r.get("message")) for r in rows)
                log.warning("bisection stopped: %s", b.stopped)
                continue
            if s:
                b.hi = m
            else:
                b.lo = m
            b.rounds += 1
            if b.width > xtol:
                still.append(b)
        open_ = still
    for b in open_:
        b.stopped = f"max_rounds = {max_rounds} reached"
    return brackets

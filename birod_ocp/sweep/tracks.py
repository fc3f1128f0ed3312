"""The branches of a deflated sweep (deflated.py): each a `Track` with its last point, where and
how it was born, and how a checkpoint holds it (checkpoint.py chunks: metadata + arrays)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Track", "RAW"]
RAW = ("x", "lam_x", "lam_g")  # the primal-dual point a warm start needs


@dataclass
class Track:
    """One branch followed across the sweep: its id (the table's `branch`), its last accepted
    point (lam, the raw primal-dual vectors, its stability index), the point before it (the
    secant predictor), how it was born, `searched`: the index up to which the branches born at
    its branch points have been searched for (the births of an index rise), and `modes`: its
    softest stable modes as perturbations of the NLP vector (probes.py's directions; from the
    last search that computed them: a probe needs a direction, not this point's eigenvector)."""

    id: int
    lam: float
    raw: dict
    index: int | None
    born: str
    born_at: float
    searched: int = 0
    prev_lam: float | None = None
    prev_x: np.ndarray | None = None
    points: int = 0
    modes: list = field(default_factory=list, repr=False)
    result: object = field(default=None, repr=False)  # its last SolveResult (None when restored)

    def advance(self, lam: float, res) -> None:
        """Accept `res` as the branch's point at lam (the old point becomes the secant's)."""
        self.prev_lam, self.prev_x = self.lam, np.asarray(self.raw["x"], float)
        self.lam, self.raw, self.result = float(lam), {k: res.raw[k] for k in RAW}, res

    def to_state(self, prefix: str) -> tuple[dict, dict]:
        meta = {"id": self.id, "lam": self.lam, "index": self.index, "born": self.born, "born_at": self.born_at,
                "searched": self.searched, "prev_lam": self.prev_lam, "points": self.points}
        arrays = {f"{prefix}raw.{k}": np.asarray(self.raw[k], float) for k in RAW}
        if self.prev_x is not None:
            arrays[f"{prefix}prev_x"] = self.prev_x
        arrays.update({f"{prefix}mode{j}": np.asarray(v, float) for j, v in enumerate(self.modes)})
        meta["modes"] = len(self.modes)
        return meta, arrays

    @classmethod
    def from_state(cls, meta: dict, arrays, prefix: str) -> "Track":
        raw = {k: np.array(arrays[f"{prefix}raw.{k}"]) for k in RAW}
        prev = arrays.get(f"{prefix}prev_x")
        meta = dict(meta)
        modes = [np.array(arrays[f"{prefix}mode{j}"]) for j in range(meta.pop("modes", 0))]
        return cls(raw=raw, prev_x=None if prev is None else np.array(prev), modes=modes, **meta)

    def summary(self, ended: dict | None = None) -> dict:
        """Its line of sweep.json's branch list: born where and how, ended where and why."""
        out = {"branch": self.id, "born_at": self.born_at, "born": self.born, "points": self.points,
               "last": self.lam, "index": self.index}
        if ended is not None:  # its last row is at ended_at (bisected steps may have gone a little further)
            out.update(last=ended["parameter"], ended_at=ended["parameter"], ended=ended["reason"])
        return out

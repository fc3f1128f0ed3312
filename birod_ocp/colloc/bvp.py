"""Model-agnostic boundary-value problem for a differential-algebraic system (the 'model' layer output).

On the normalised coordinate s in [0, 1]:

    x'(s) = f(x, z, w, p, s)          ODE (nx)
    0     = h(x, z, w, p, s)          algebraic constraints (nz), e.g. constitutive laws
    0     = r(x(0), x(1), w, p)       boundary conditions (nr = nx + nw for a square system)

x are states, z algebraic unknowns, w unknown constants (e.g. a uniform growth ratio g^-), p
parameters fixed per solve (growth time t, loads, design values). A *local* parameter is
piecewise constant in s: on K equal segments of [0, 1] it takes the values of K other
parameters (`local`: (index of the local parameter, (indices of its K segment values))); every
place that evaluates f, h or outputs at points s uses `p_at(p, s)`, and the mesh has the segment
ends as mesh points, so an interval sees one segment value (designed growth profiles: the
interval's expression then depends on one parameter, not on all K). Optional: objective
terminal(xa, xb, w, p) + int_0^1 quad ds, and path inequalities lb <= c(x, z, w, p, s) <= ub.

Energy (optional, not the NLP objective): the model's total potential energy, one named
component per row (e.g. rods, glue, loads),
    E_k = energy_terminal_k(xa, xb, w, p) + int_0^1 energy_k(x, z, w, p, s) ds,
integrated by the transcription with the collocation quadrature (Transcription.energy_fn).
`energy_scale` makes it dimensionless; `config_names` are the unknowns (states and algebraic
unknowns) that describe the configuration: the energy's admissible variations move them subject
to their own ODEs and the boundary rows that involve only them (the kinematic constraints); the
other unknowns (stresses: the multipliers of those constraints; reference-state unknowns) are
held (birod_ocp.stability).

Scales are the nominal magnitudes of each unknown and residual, chosen by the model from the
scene's own units (lengths, stiffnesses). They make the NLP dimensionless and define the
dimensionless residuals used for the success check.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import casadi as ca
import numpy as np

__all__ = ["BVP", "Guess", "z_rootfinder"]


def _arr(v, n, default):
    if v is None:
        return np.full(n, default, float)
    a = np.atleast_1d(np.asarray(v, float))
    if a.size == 1 and n != 1:
        a = np.full(n, float(a[0]))
    if a.shape != (n,):
        raise ValueError(f"expected {n} values, got {a.shape}")
    return a


@dataclass
class BVP:
    s: ca.SX
    x: ca.SX
    z: ca.SX
    w: ca.SX
    p: ca.SX
    f: ca.SX
    h: ca.SX
    xa: ca.SX
    xb: ca.SX
    r: ca.SX
    x_names: tuple
    z_names: tuple = ()
    w_names: tuple = ()
    p_names: tuple = ()
    x_scale: np.ndarray | None = None
    z_scale: np.ndarray | None = None
    w_scale: np.ndarray | None = None
    h_scale: np.ndarray | None = None
    r_scale: np.ndarray | None = None
    x_lb: np.ndarray | None = None
    x_ub: np.ndarray | None = None
    z_lb: np.ndarray | None = None
    z_ub: np.ndarray | None = None
    w_lb: np.ndarray | None = None
    w_ub: np.ndarray | None = None
    quad: ca.SX | None = None
    terminal: ca.SX | None = None
    c: ca.SX | None = None
    c_lb: np.ndarray | None = None
    c_ub: np.ndarray | None = None
    local: tuple = ()
    energy: ca.SX | None = None
    energy_terminal: ca.SX | None = None
    energy_names: tuple = ()
    energy_scale: float = 1.0
    config_names: tuple = ()
    lu: str = "csparse"  # Newton's first factorisation (colloc/newton.py): 'csparse' or 'splu'
    _z_rootfinders: dict = field(default_factory=dict, init=False, repr=False, compare=False)  # z_rootfinder

    def __post_init__(self):
        self.nx, self.nz, self.nw, self.np = (v.numel() for v in (self.x, self.z, self.w, self.p))
        self.nr = self.r.numel()
        if self.f.numel() != self.nx or self.h.numel() != self.nz:
            raise ValueError("f must have nx rows and h nz rows")
        if len(self.x_names) != self.nx or len(self.z_names) != self.nz or len(self.w_names) != self.nw:
            raise ValueError("one name per state / algebraic unknown / constant is required")
        self.x_scale = _arr(self.x_scale, self.nx, 1.0)
        self.z_scale = _arr(self.z_scale, self.nz, 1.0)
        self.w_scale = _arr(self.w_scale, self.nw, 1.0)
        self.h_scale = _arr(self.h_scale, self.nz, 1.0)
        self.r_scale = _arr(self.r_scale, self.nr, 1.0)
        for name, n, d in (("x_lb", self.nx, -np.inf), ("x_ub", self.nx, np.inf), ("z_lb", self.nz, -np.inf),
                           ("z_ub", self.nz, np.inf), ("w_lb", self.nw, -np.inf), ("w_ub", self.nw, np.inf)):
            setattr(self, name, _arr(getattr(self, name), n, d))
        for sc in (self.x_scale, self.z_scale, self.w_scale, self.h_scale, self.r_scale):
            if np.any(~np.isfinite(sc)) or np.any(sc <= 0):
                raise ValueError("scales must be positive and finite")
        self.nc = 0 if self.c is None else self.c.numel()
        if self.nc:
            self.c_lb = _arr(self.c_lb, self.nc, -np.inf)
            self.c_ub = _arr(self.c_ub, self.nc, np.inf)
        self.ne = len(self.energy_names)
        if self.ne:
            for name in ("energy", "energy_terminal"):
                if getattr(self, name) is None or getattr(self, name).numel() != self.ne:
                    raise ValueError(f"{name} needs one row per energy name {self.energy_names}")
        if not (np.isfinite(self.energy_scale) and self.energy_scale > 0):
            raise ValueError("energy_scale must be positive and finite")
        unknown = set(self.config_names) - set(self.x_names) - set(self.z_names)
        if unknown:
            raise ValueError(f"config_names {sorted(unknown)} are not states or algebraic unknowns")

    def selection(self, sigma) -> ca.DM:
        """Sparse (np m, np) 0/1 matrix A with reshape(A p, np, m)[:, i] = the parameters at
        sigma_i (column-major): p itself, each local parameter replaced by the value of the segment
        containing sigma_i: k = ceil(K (sigma - 1e-9)) - 1 in [0, K - 1], a segment end belonging
        to the left segment, as the expression sum_k (c_k - c_k-1) step(s0 - s_k - 1e-9 L) of the
        same profile does (design/profiles.py)."""
        sigma = np.atleast_1d(np.asarray(sigma, float))
        m, n = sigma.size, self.np
        src = np.tile(np.arange(n), (m, 1))  # (m, n): which entry of p each slot takes
        for j, seg in self.local:
            k = np.ceil(len(seg) * (sigma - 1e-9)).astype(int) - 1
            src[:, j] = np.asarray(seg)[np.clip(k, 0, len(seg) - 1)]
        rows = np.arange(m * n)
        return ca.DM(ca.Sparsity.triplet(m * n, n, rows.tolist(), src.ravel().tolist()), 1.0)

    def p_at(self, p, sigma):
        """Parameter vectors at the points sigma (m,): numeric p (np,) -> array (np, m); a CasADi
        p (np, 1) -> (np, m) expression. Without local parameters p is repeated."""
        sigma = np.atleast_1d(np.asarray(sigma, float))
        m = sigma.size
        if isinstance(p, (ca.MX, ca.SX)):
            return ca.repmat(p, 1, m) if not self.local else ca.reshape(ca.mtimes(self.selection(sigma), p), self.np, m)
        p = np.asarray(p if p is not None else [], float).reshape(-1)
        if not self.local:
            return np.tile(p.reshape(-1, 1), (1, m))
        return np.array(ca.reshape(ca.mtimes(self.selection(sigma), ca.DM(p)), self.np, m))

    @property
    def is_square(self) -> bool:
        return self.nr == self.nx + self.nw and self.nc == 0

    @cached_property
    def functions(self) -> dict:
        """Named CasADi Functions of the problem (f, h, r, c, quad, terminal, energy, energy_terminal),
        built once."""
        args = [self.x, self.z, self.w, self.p, self.s]
        names = ["x", "z", "w", "p", "s"]
        out = {
            "f": ca.Function("f", args, [self.f], names, ["f"]),
            "h": ca.Function("h", args, [self.h], names, ["h"]),
            "r": ca.Function("r", [self.xa, self.xb, self.w, self.p], [self.r], ["xa", "xb", "w", "p"], ["r"]),
        }
        zero = ca.SX(0)
        out["quad"] = ca.Function("quad", args, [self.quad if self.quad is not None else zero])
        out["terminal"] = ca.Function("terminal", [self.xa, self.xb, self.w, self.p],
                                      [self.terminal if self.terminal is not None else zero])
        out["c"] = ca.Function("c", args, [self.c if self.c is not None else ca.SX(0, 1)])
        out["energy"] = ca.Function("energy", args, [self.energy if self.ne else ca.SX(0, 1)], names, ["e"])
        out["energy_terminal"] = ca.Function("energy_terminal", [self.xa, self.xb, self.w, self.p],
                                             [self.energy_terminal if self.ne else ca.SX(0, 1)],
                                             ["xa", "xb", "w", "p"], ["e"])
        return out

    def z_rootfinder(self, m: int) -> ca.Function:
        """Newton on h(x, z, w, p, s) = 0 for z (colloc.evaluation.z_rootfinder), mapped over m
        points; built once per m, the 16 latest kept (sweeps and atlases sample every step:
        rebuilding it cost a few ms per summary)."""
        cache = self._z_rootfinders
        if m not in cache:
            if len(cache) > 16:
                cache.clear()
            cache[m] = self._z_rootfinder.map(m)
        return cache[m]

    @cached_property
    def _z_rootfinder(self) -> ca.Function:
        return z_rootfinder(self)


@dataclass
class Guess:
    """Initial guess: callables of s (array (m,)) returning (n, m) arrays, or constants."""

    x: object = 0.0
    z: object = 0.0
    w: object = 0.0

    def with_state(self, k: int, value) -> "Guess":
        """This guess with state k (an index of BVP.x_names) replaced by `value`, a number or a
        function of s: a seed, e.g. a constant theta for a helix or an IVP profile for an
        oscillating branch. Needs a callable x (a model's guess)."""
        base = self.x
        if not callable(base):
            raise TypeError("with_state needs a guess whose x is a function of s")

        def gx(s):
            X = base(s)
            X[k] = value(s) if callable(value) else value
            return X

        return Guess(x=gx, z=self.z, w=self.w)

    @staticmethod
    def sample(spec, s: np.ndarray, n: int) -> np.ndarray:
        if callable(spec):
            v = np.asarray(spec(s), float).reshape(n, s.size)
        else:
            v = np.broadcast_to(np.asarray(spec, float).reshape(-1, 1) if np.ndim(spec) else float(spec), (n, s.size))
        return np.array(v, float)


def z_rootfinder(bvp) -> ca.Function:
    """(z0 (nz,), [x; w; p; s]) -> z with h(x, z, w, p, s) = 0: Newton from z0 to |h| <= 1e-14
    ('fast_newton': the same iteration as 'newton' with a dense QR solve of the small dh/dz, half
    its cost per point, measured over the 401 points of a planar summary; roots equal to 1 ulp)."""
    rest = ca.vertcat(bvp.x, bvp.w, bvp.p, bvp.s)
    return ca.rootfinder("zc", "fast_newton", ca.Function("hz", [bvp.z, rest], [bvp.h]),
                         {"error_on_fail": False, "abstol": 1e-14})

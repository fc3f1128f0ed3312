"""The model interface: scene -> BVP (+ guess, post-processing). Drivers (CLI, sweeps, design)
use only this interface and never the physics."""
from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from ..colloc.bvp import BVP, Guess
from ..colloc.evaluation import Probe
from ..expr import Expr
from ..growth import growth_maps

__all__ = ["Model", "Builder", "consistent_z", "sample_outputs", "energy_summary"]

ELASTIC_COMPONENTS = ("rods", "glue")  # the stored elastic energy; "loads" is the load potential
ORDER = {"rods": 0, "glue": 1, "loads": 2}


class Builder:
    """Collects named unknowns, equations and scales while a model writes its physics once."""

    def __init__(self):
        self.s = ca.SX.sym("sigma")
        self.x, self.z, self.w, self.p = [], [], [], []
        self.f, self.h, self.r, self.post = [], [], [], {}
        self.scales = {}
        self.bounds = {}
        self.h_scale, self.r_scale = [], []
        self.r_names = []
        self.energies, self.energy_terms = {}, {}
        self.energy_scale, self.config = 1.0, ()
        self._out_fns: dict = {}     # output_function's Functions, by m (None: not mapped)
        self._out_stacks: dict = {}  # output_stack's (Function, layout), by (m, names)
        self._ends: dict | None = None  # the end-state symbols of ends()

    def _add(self, where, name, scale, lb=-np.inf, ub=np.inf):
        v = ca.SX.sym(name)
        where.append((name, v))
        self.scales[name] = float(scale)
        self.bounds[name] = (lb, ub)
        return v

    def state(self, name, scale=1.0, lb=-np.inf, ub=np.inf):
        return self._add(self.x, name, scale, lb, ub)

    def algebraic(self, name, scale=1.0, lb=-np.inf, ub=np.inf):
        return self._add(self.z, name, scale, lb, ub)

    def constant(self, name, scale=1.0, lb=-np.inf, ub=np.inf):
        return self._add(self.w, name, scale, lb, ub)

    def parameter(self, name):
        v = ca.SX.sym(name)
        self.p.append((name, v))
        return v

    def ode(self, name, rhs):
        self.f.append((name, rhs))

    def equation(self, residual, scale):
        self.h.append(residual)
        self.h_scale.append(float(scale))

    def boundary(self, name, residual, scale):
        self.r.append(residual)
        self.r_scale.append(float(scale))
        self.r_names.append(name)

    def energy(self, name, integrand):
        """Add `integrand` (per unit sigma, of x, z, w, p, s) to the energy component `name`."""
        self.energies[name] = self.energies.get(name, 0) + integrand
        self.energy_terms.setdefault(name, 0)

    def energy_terminal(self, name, expr):
        """Add an end term (written with the ends() symbols, e.g. -F . r(L)) to component `name`."""
        self.energy_terms[name] = self.energy_terms.get(name, 0) + expr
        self.energies.setdefault(name, 0)

    def configuration(self, names, energy_scale: float):
        """The unknowns that describe the configuration (varied by the energy's admissible
        variations) and the energy scale that makes the energy dimensionless."""
        self.config, self.energy_scale = tuple(names), float(energy_scale)

    def output(self, name, expr):
        """A named quantity of (x, z, w, p, s) sampled in results (stresses, sub-rod stretches...)."""
        self.post[name] = expr

    def output_function(self, m: int | None = None) -> ca.Function:
        """The named outputs as one Function of (x, z, w, p, s); mapped over m points if given.
        Built once (and once per m): summaries of every sweep or atlas step reuse it."""
        cache = self._out_fns
        if None not in cache:
            args = [ca.vertcat(*[v for _, v in g]) if g else ca.SX(0, 1) for g in (self.x, self.z, self.w, self.p)]
            names = list(self.post)
            cache[None] = ca.Function("outputs", args + [self.s], [self.post[n] for n in names],
                                      ["in_x", "in_z", "in_w", "in_p", "in_s"], names)
        if m is not None and m not in cache:
            if len(cache) > 16:
                base = cache[None]
                cache.clear()
                cache[None] = base
            cache[m] = cache[None].map(m)
        return cache[m if m is not None else None]

    def output_stack(self, m: int, names: tuple | None = None) -> tuple:
        """(F, layout): the named outputs (default all) stacked in one column, F mapped over m
        points (one (k, m) array per call instead of one CasADi matrix per output: the conversions
        cost more than the evaluation in a sweep's summary), layout = ((name, first row, rows), ...).
        Built once per (m, names), like output_function."""
        cache = self._out_stacks
        key = m if names is None else (m, tuple(names))
        base = "base" if names is None else ("base", tuple(names))
        if key not in cache:
            if base not in cache:
                args = [ca.vertcat(*[v for _, v in g]) if g else ca.SX(0, 1) for g in (self.x, self.z, self.w, self.p)]
                names = list(self.post) if names is None else list(names)
                outs = [ca.vec(ca.SX(self.post[n])) for n in names]
                sizes = [int(o.numel()) for o in outs]
                starts = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(int)
                cache[base] = (ca.Function("outputs_stacked", args + [self.s], [ca.vertcat(*outs)]),
                               tuple(zip(names, starts.tolist(), sizes)))
            if len(cache) > 32:
                cache.clear()
                return self.output_stack(m, names)
            fn, layout = cache[base]
            cache[key] = (fn.map(m), layout)
        return cache[key]

    def bvp(self) -> BVP:
        xn = [n for n, _ in self.x]
        fdict = dict(self.f)
        if set(fdict) != set(xn):
            raise ValueError(f"one ODE per state: states {xn}, ODEs {list(fdict)}")
        x = ca.vertcat(*[v for _, v in self.x])
        xa, xb = ca.SX.sym("xa", len(xn)), ca.SX.sym("xb", len(xn))
        r = ca.vertcat(*self.r) if self.r else ca.SX(0, 1)
        # boundary residuals are written with a(name)/b(name) = ca.SX states at the ends
        r = ca.substitute(r, ca.vertcat(self._ends["a"], self._ends["b"]), ca.vertcat(xa, xb)) if self.r else r
        en = list(self.energies)
        energy = ca.vertcat(*[ca.SX(self.energies[n]) for n in en]) if en else None
        eterm = ca.vertcat(*[ca.SX(self.energy_terms[n]) for n in en]) if en else None
        if en and self._ends is not None:
            eterm = ca.substitute(eterm, ca.vertcat(self._ends["a"], self._ends["b"]), ca.vertcat(xa, xb))
        sc = lambda group: np.array([self.scales[n] for n, _ in group])
        lb = lambda group: np.array([self.bounds[n][0] for n, _ in group])
        ub = lambda group: np.array([self.bounds[n][1] for n, _ in group])
        return BVP(
            s=self.s, x=x, z=ca.vertcat(*[v for _, v in self.z]) if self.z else ca.SX(0, 1),
            w=ca.vertcat(*[v for _, v in self.w]) if self.w else ca.SX(0, 1),
            p=ca.vertcat(*[v for _, v in self.p]) if self.p else ca.SX(0, 1),
            f=ca.vertcat(*[fdict[n] for n in xn]), h=ca.vertcat(*self.h) if self.h else ca.SX(0, 1),
            xa=xa, xb=xb, r=r, x_names=tuple(xn), z_names=tuple(n for n, _ in self.z),
            w_names=tuple(n for n, _ in self.w), p_names=tuple(n for n, _ in self.p),
            x_scale=sc(self.x), z_scale=sc(self.z), w_scale=sc(self.w), h_scale=self.h_scale or None,
            r_scale=self.r_scale or None, x_lb=lb(self.x), x_ub=ub(self.x), z_lb=lb(self.z), z_ub=ub(self.z),
            w_lb=lb(self.w), w_ub=ub(self.w), energy=energy, energy_terminal=eterm, energy_names=tuple(en),
            energy_scale=self.energy_scale, config_names=self.config)

    def ends(self):
        """Symbols for the states at s = 0 ('a') and s = 1 ('b'), by name, for boundary conditions."""
        xn = [n for n, _ in self.x]
        a = ca.SX.sym("a", len(xn))
        b = ca.SX.sym("b", len(xn))
        self._ends = {"a": a, "b": b}
        return ({n: a[i] for i, n in enumerate(xn)}, {n: b[i] for i, n in enumerate(xn)})


class Model:
    """Base class. A model sets: name, effects (list of str), parameters (dict name -> value),
    and implements bvp(), guess(), post_expressions() and summary(result)."""

    name = "model"

    def __init__(self, scene):
        self.scene = scene
        self.data = scene.data
        rods = self.data["rods"]
        self.L0m = float(rods["minus"]["length"])  # s0 = L0^- sigma: every model's parameter
        self.inext = {k: bool(rods[k]["inextensible"]) for k in ("minus", "plus")}
        self._functions: dict = {}  # cached_function's Functions, by key
        self.functions_built: dict = {}  # builds per key of cached_function (once each)
        self._bvp: BVP | None = None  # bvp_cached

    def growth_time(self, b: Builder):
        """The growth time t: an NLP parameter when the scene's physics depends on it (then
        self.parameters = {'t': scene value}), else the scene's number baked in."""
        t0 = self.data["growth"]["time"]
        self.parameters = {"t": t0} if self._uses_time() else {}
        return b.parameter("t") if self.parameters else t0

    def begin_build(self):
        """What every model's physics starts from: a fresh Builder (self.B), s0 = L0- sigma, the
        growth time t (growth_time), the scene's other NLP parameters as CasADi symbols (self.env:
        name -> value for every Expr of the scene, with 't') and the growth maps of s0."""
        b = self.B = Builder()
        self._scale_exprs: dict = {}  # name -> the NLP scale as an expression of the parameters (scale())
        s0 = self.L0m * b.s
        t = self.growth_time(b)
        named = self.scene.parameters  # parameters: block symbols and promoted key paths
        self.parameters.update(named)
        self.env = {"t": t, **{n: b.parameter(n) for n in named}}
        # what varies along the rod: sigma and the local (piecewise-constant) parameters
        self.along = ca.vertcat(b.s, *[self.env[n] for n, _ in self.scene.local if n in self.env])
        return b, s0, t, growth_maps(self.data, s0, self.env)

    def val(self, v):
        """A scene number (or list of them) as a value of the build: a promoted key (an Expr
        parameter) becomes its CasADi symbol, a plain number stays a number."""
        if isinstance(v, (list, tuple)):
            return [self.val(x) for x in v]
        return v.casadi(**self.env) if isinstance(v, Expr) else v

    # to implement --------------------------------------------------------------------------------
    def bvp(self) -> BVP:
        raise NotImplementedError

    def guess(self, values=None) -> Guess:
        """The initial guess at parameter values `values` (name -> value; default the scene's)."""
        return Guess()

    def bending_stiffness(self) -> float | None:
        """The birod's bending stiffness scale K (planar (5.26), spatial EI); None: no bending."""
        return None

    def load_number(self, t: float | None = None, values: dict | None = None) -> float:
        """The largest applied load made dimensionless by K and L0-: F L^2/K, M L/K (ends),
        f L^3/K, m L^2/K (distributed), at growth time t and parameter values `values` (name ->
        value; default the scene's). Above ~1 the load bends the birod by O(1) angles and several
        equilibria can exist; 0 without loads or without bending (line model). K: planar (5.26);
        spatial the largest single-rod bending or twisting stiffness (a smaller, conservative K
        would only continue more often)."""
        K = self.bending_stiffness()
        if not K:
            return 0.0
        d, L = self.data, self.L0m
        env = dict(values or {})
        env["t"] = d["growth"]["time"] if t is None else t
        at = lambda v: np.abs(np.asarray([x.evaluate(**env) if isinstance(x, Expr) else x
                                          for x in np.atleast_1d(np.asarray(v, dtype=object))], float))
        vals = []
        for end in ("start", "end"):
            bc = d["boundary"].get(end) or {}
            if bc.get("force") is not None:
                vals.append(float(at(bc["force"]).max()) * L**2 / K)
            if bc.get("moment") is not None:
                vals.append(float(at(bc["moment"]).max()) * L / K)
        s0 = np.linspace(0.0, L, 33)
        for key, power in (("force", 3), ("moment", 2)):
            v = (d.get("loads") or {}).get(key)
            for e in (v if isinstance(v, (list, tuple)) else [v] if v is not None else []):
                with np.errstate(all="ignore"):
                    v = np.abs(np.broadcast_to(np.asarray(e.evaluate(**env, s0=s0), float), s0.shape))
                v = v[np.isfinite(v)]  # e.g. log(s0) at s0 = 0: judge the load where it is finite
                vals.append(float(v.max()) * L**power / K if v.size else 0.0)
        return max(vals, default=0.0)

    def summary(self, result) -> dict:
        return {}

    def probes(self) -> tuple:
        """The outputs summary() reads, as probes (colloc.evaluation) the solver evaluates with each
        result (output_probe); none by default (summary() then samples what it needs itself)."""
        return ()

    def cached_function(self, key: str, build):
        """The CasADi Function `key` of this model, built by `build()` once (post-processing,
        guesses and summaries of every sweep or atlas step reuse it; they are evaluated at the
        NLP parameters or at the scene's values, both fixed per model). `functions_built` counts
        the builds per key."""
        cache = self._functions
        if key not in cache:
            cache[key] = build()
            self.functions_built[key] = self.functions_built.get(key, 0) + 1
        return cache[key]

    # shared --------------------------------------------------------------------------------------
    def _uses_time(self) -> bool:
        """Does any expression of the scene's physics depend on the growth time t? (Then t is an
        NLP parameter; otherwise the scene's time is baked in.)"""
        def walk(v):
            if hasattr(v, "symbols"):
                yield "t" in v.symbols
            elif isinstance(v, dict):
                for w in v.values():
                    yield from walk(w)
            elif isinstance(v, (list, tuple)):
                for w in v:
                    yield from walk(w)
        return any(walk({k: v for k, v in self.data.items() if k not in ("solve", "outputs", "sweep")}))

    def p_symbols(self) -> ca.SX:
        """The NLP parameters' CasADi symbols (np, 1), in the BVP's order: an input of the
        model's guess and reference Functions, so they are evaluated at a solve's values."""
        return ca.vertcat(*[v for _, v in self.B.p]) if self.B.p else ca.SX(0, 1)

    def p_columns(self, values, sigma) -> np.ndarray:
        """(np, m) parameter values at the points sigma (m,): the scene's, updated by `values`
        (name -> value; None: the scene's); a local parameter takes its segment's value."""
        sigma = np.atleast_1d(np.asarray(sigma, float))
        vec = self._values_vector(values)
        if self._bvp is not None:
            return self._bvp.p_at(vec, sigma)
        return np.tile(vec.reshape(-1, 1), (1, sigma.size))

    def mid(self, expr) -> ca.SX:
        """|expr| at mid-rod, an expression of the parameters (an ingredient of a scale)."""
        return ca.fabs(ca.substitute(ca.SX(expr), self.B.s, 0.5))

    def at_values(self, expr, values=None) -> float:
        """A parameter expression (mid()) as a number at `values` (name -> value) over the scene's."""
        return float(ca.Function("v", [self.p_symbols()], [ca.SX(expr)])(self._values_vector(values)))

    def scale(self, name: str, expr) -> float:
        """A scale of the NLP (a magnitude that makes unknowns and residuals dimensionless, e.g.
        k_ref, M_s, F_s): |expr| at mid-rod at the scene's values. Recorded as an expression of the
        parameters, so a solve far from the scene's values is rescaled (scales_at; Problem.solve):
        a scale never decides success (issue 31)."""
        e = self._scale_exprs[name] = self.mid(expr)
        return self.at_values(e)

    def scales_at(self, p) -> np.ndarray:
        """The model's scales (scale(), in recording order) at the parameter vector p (np,)."""
        exprs = self._scale_exprs
        if not exprs:
            return np.zeros(0)
        fn = self.cached_function("scales", lambda: ca.Function(
            "scales", [self.p_symbols()], [ca.vertcat(*exprs.values())]))
        return np.array(fn(np.asarray(p, float))).ravel()

    def _values_vector(self, values) -> np.ndarray:
        """The parameter vector (np,) at `values` (name -> value) over the scene's."""
        return np.array([float(values[n]) if values and n in values else float(self.parameters[n])
                         for n, _ in self.B.p], float)

    def _fix_p(self, expr):
        """expr with the NLP parameters replaced by their scene values (for guesses and scales)."""
        for n, sym in self.B.p:
            expr = ca.substitute(ca.SX(expr), sym, self.parameters[n])
        return expr

    @property
    def parameter_values(self) -> np.ndarray:
        return np.array([self.parameters[n] for n in self.bvp_cached.p_names], float)

    @property
    def bvp_cached(self) -> BVP:
        """The model's BVP, built once; with the local (piecewise-constant) parameters a driver
        declared in self.local ({name: (segment value names, ...)}; see colloc/bvp.py)."""
        if self._bvp is None:
            bvp = self.bvp()
            local = dict(self.scene.local)
            if local:
                idx = {n: i for i, n in enumerate(bvp.p_names)}
                missing = [n for n in list(local) + [s for v in local.values() for s in v] if n not in idx]
                if missing:
                    raise ValueError(f"local parameters {missing} are not NLP parameters of this problem")
                bvp = dataclasses.replace(bvp, local=tuple((idx[n], tuple(idx[s] for s in seg))
                                                          for n, seg in local.items()))
            self._bvp = bvp
        return self._bvp


def consistent_z(bvp, tr, p, sigma, X=None, P=None) -> np.ndarray:
    """Algebraic unknowns at sigma made consistent with the states: Newton on h(x(s), z, w, p, s) = 0
    from the interpolated z (which is only accurate to O(h^d) between collocation points).
    X (nx, m), P (np, m): the states and parameters at sigma if the caller has them already."""
    Z0 = tr.z(sigma)
    if bvp.nz == 0:
        return Z0
    m = sigma.size
    X = tr.x(sigma) if X is None else X
    P = bvp.p_at(p, sigma) if P is None else P
    R = np.vstack([X, np.tile(np.asarray(tr.w, float).reshape(-1, 1), (1, m)), P, sigma[None, :]])
    Z = bvp.z_rootfinder(m)(Z0, R).full()
    bad = ~np.all(np.isfinite(Z), axis=0) | (np.abs(Z - Z0).max(axis=0) > 1e-3 * (1 + np.abs(Z0).max(axis=0)))
    Z[:, bad] = Z0[:, bad]
    return Z


def output_probe(model, name: str, points, names=None) -> Probe:
    """A probe (colloc.evaluation) of the model's named outputs (default all) at `points` (sigma, or
    a function of the mesh): the solver evaluates it with every result's checks."""
    fn, layout = model.B.output_stack(1, None if names is None else tuple(names))
    return Probe(name, points, fn, layout)


def probed_outputs(model, result, probe: str, sigma, names=None) -> dict:
    """The outputs `names` at sigma as `sample_outputs` gives them: result.samples[probe] when the
    solver evaluated that probe (same points and names) with the result, else sampled now."""
    got = (result.samples or {}).get(probe)
    return got if got is not None else sample_outputs(model, result, sigma, names)


def sample_outputs(model, result, sigma, names=None) -> dict:
    """The named outputs of `model` (default every one; `names`: only those, e.g. what a summary
    reads) at normalized coordinates sigma (m,), as numpy arrays: the collocation polynomials of
    x and z at sigma (z made consistent with x: consistent_z), the outputs in one stacked, mapped
    CasADi call (Builder.output_stack)."""
    tr = result.trajectory
    m = sigma.size
    bvp = model.bvp_cached
    fn, layout = model.B.output_stack(m, None if names is None else tuple(names))
    X, P = tr.x(sigma), bvp.p_at(result.p, sigma)
    Z = consistent_z(bvp, tr, result.p, sigma, X=X, P=P)
    W = np.tile(np.asarray(tr.w, float).reshape(-1, 1), (1, m))
    out = fn(X, Z, W, P, sigma).full()  # (sum of output sizes, m)
    return {k: out[i:i + n].ravel() for k, i, n in layout}


def energy_summary(result) -> dict:
    """Summary entries from the one energy functional (result.energy, integrated by the
    transcription): elastic_energy (sub-rods + glue), total_energy (+ the load potential) and
    energy_components. Empty when the solver attached no energy."""
    E = getattr(result, "energy", None)
    if not E:
        return {}
    return {"elastic_energy": float(sum(v for k, v in E.items() if k in ELASTIC_COMPONENTS)),
            "total_energy": float(sum(E.values())),
            "energy_components": {k: float(E[k]) for k in sorted(E, key=lambda k: (ORDER.get(k, 9), k))}}

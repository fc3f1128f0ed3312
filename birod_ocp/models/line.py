"""Line birods (paper Sec. 4): two sub-rods constrained on a line, r = r^+ = r^- (4.1).

Coordinate: sigma in [0, 1], s0 = L0^- sigma (the minus rod's initial arc length).
Reference state (Step 2): g^- solves k^+(1/(g g^-)) + k^-(1/g^-) = 0        (4.5)
Birod reference arc length: dS/ds0 = gamma^- / g^-                            (4.6)
Loaded state (Step 3, (3.28)): N3' + F = 0, r' = alpha, with
    N3 = k^+(alpha / g^+) + k^-(alpha / g^-),  g^+ = g g^-                    (4.2), (4.4)
Effects: uniform growth/laws -> g^- is one unknown constant (no S state); an inextensible sub-rod
fixes alpha = 1 (no stretch unknown) and its tension becomes a reaction; loads only if declared.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..colloc.bvp import Guess
from ..expr import nominal
from ..laws import tension_energy, tension_law
from .base import Model, energy_summary, output_probe, probed_outputs
from .balance import line_balance as balance_check  # the global balance of the stresses (models/balance.py)
from .spec import Effects, ModelSpec, SchemaRules, flag

__all__ = ["LineModel", "LineEffects", "SPEC"]


@dataclass(frozen=True)
class LineEffects(Effects):
    """What the scene called for and the NLP contains (result.json `effects`, in this order)."""

    inextensible_minus: bool = flag("inextensible:minus")  # alpha = 1, g^- = 1
    inextensible_plus: bool = flag("inextensible:plus")    # alpha = 1, g^- = 1/g
    uniform_reference: bool = flag()     # g^- one unknown constant (4.5)
    nonuniform_reference: bool = flag()  # g^-(s0) algebraic (4.5)
    arc_length_map: bool = flag()        # the state S(s0) (4.6)
    stretch_unknown: bool = flag()       # alpha algebraic with the law (4.4)
    distributed_force: bool = flag()     # N3' = -F (3.28)


class LineModel(Model):
    name = "line"

    def __init__(self, scene):
        super().__init__(scene)
        self._build()

    # -- physics -------------------------------------------------------------------------------
    def _build(self):
        """A short composition: the tension laws and the scale; Step 2, the reference state (4.5),
        (4.6); Step 3, the unknowns, the balance N3' + F = 0 (3.28) and the birod law (4.4); the
        ends; outputs; the energy functional."""
        b, s0, t, gm_ = self.begin_build()
        v = self._reference_step(b, s0, gm_)
        v.update(self._loaded_step(b, s0, t, v, gm_))
        a_, b_ = b.ends()
        if v["S"] is not None:
            b.boundary("S(0)", a_["S"], self.L0m)
        if v["fx"].uniform_reference:
            b.boundary("reference (4.5)", ca.substitute(v["ref"], b.s, 0.0), v["k_ref"])
        self._boundary(b, a_, b_, v["S"], v["dS"], v["k_ref"])
        for name, expr in line_outputs(v, s0).items():
            b.output(name, ca.SX(expr))
        self._declare_energy(b, v)
        self._dS, self._g_minus, self._g, self._law, self._S = v["dS"], v["g_minus"], v["g"], v["law"], v["S"]
        self._uniform = v["uniform"]
        self.effects = v["fx"]

    def _reference_step(self, b, s0, gm_) -> dict:
        """The tension laws at each rod's own s0, the force scale, uniformity, and Step 2: g^- (4.5)
        (a constant of a uniform birod, an algebraic unknown otherwise) and dS/ds0 (4.6)."""
        d = self.data
        g = gm_.g
        law = {"minus": None if self.inext["minus"] else tension_law(d["rods"]["minus"], s0, self.env),
               "plus": None if self.inext["plus"] else tension_law(d["rods"]["plus"], gm_.s0_plus, self.env)}
        k_ref = self.k_ref = self._force_scale(law, b.s)
        # is everything uniform along the rod? (then g^- is a single constant)
        uniform = _uniform([g] + [p for l in law.values() if l is not None for p in vars(l).values()], self.along)
        g_minus, ref = line_reference(b, law, g, self.inext, uniform)  # Step 2 (4.5)
        return dict(g=g, law=law, k_ref=k_ref, uniform=uniform, g_minus=g_minus, g_plus=g * g_minus, ref=ref,
                    dS=gm_.dS_minus / g_minus)  # dS/ds0 (4.6)

    def _loaded_step(self, b, s0, t, v, gm_) -> dict:
        """Step 3: states r, N3 (S when dS/ds0 varies), the stretch alpha (unless a rod is
        inextensible), the balance (3.28), the law (4.4) and the sub-rods' tensions."""
        L0m, k_ref, law = self.L0m, v["k_ref"], v["law"]
        extensible = not any(self.inext.values())
        r, N3 = b.state("r", L0m), b.state("N3", k_ref)
        F = self._distributed_force(s0, t)
        fx = LineEffects(inextensible_minus=self.inext["minus"], inextensible_plus=self.inext["plus"],
                         uniform_reference=extensible and v["uniform"],
                         nonuniform_reference=extensible and not v["uniform"],
                         arc_length_map=((extensible and not v["uniform"])
                                         or ca.depends_on(ca.SX(gm_.dS_minus), self.along)),
                         stretch_unknown=extensible, distributed_force=F is not None)
        S = b.state("S", L0m) if fx.arc_length_map else None  # the map S <-> S0^- (4.6)
        alpha = b.algebraic("alpha", 1.0, lb=1e-8) if fx.stretch_unknown else ca.SX(1.0)
        line_balance(b, L0m, alpha, v["dS"], F, S)
        if fx.stretch_unknown:
            b.equation(N3 - law["plus"].n3(alpha / v["g_plus"]) - law["minus"].n3(alpha / v["g_minus"]), k_ref)  # (4.4)
        if fx.nonuniform_reference:
            b.equation(v["ref"], k_ref)
        n_minus, n_plus = line_subtensions(law, self.inext, N3, alpha, v["g_minus"], v["g_plus"])
        return dict(r=r, N3=N3, F=F, fx=fx, S=S, alpha=alpha, n_minus=n_minus, n_plus=n_plus)

    def _declare_energy(self, b, v):
        """The total potential energy, once: the sub-rods' elastic energy per unit S, g^-+ W^-+(alpha
        / g^-+) (dE/dalpha = n3^- + n3^+ = N3 (4.4)), over dS = L0- dS/ds0 dsigma, and the dead
        loads' potential -int F r dS (- P r at each end with a force: beside its boundary row)."""
        L0m, law, alpha, dS, F = self.L0m, v["law"], v["alpha"], v["dS"], v["F"]
        W = sum(gk * tension_energy(law[k], alpha / gk) for k, gk in (("minus", v["g_minus"]), ("plus", v["g_plus"]))
                if law[k] is not None)
        b.energy("rods", L0m * dS * W)
        b.energy("loads", -L0m * dS * F * v["r"] if F is not None else ca.SX(0))
        b.configuration([n for n, _ in b.x if n != "N3"] + (["alpha"] if v["fx"].stretch_unknown else []),
                        energy_scale=v["k_ref"] * L0m)   # energy ~ k alpha^2 L

    def _boundary(self, b, a_, b_, S, dS, k_ref):
        """One condition per end, by end type: a force (N3 = +-P, applied ON the birod) or a
        position (null / 'fixed': the reference position r(0) = 0, r(L) = S(L))."""
        d, L0m = self.data, self.L0m
        for end, xs in (("start", a_), ("end", b_)):
            bc = d["boundary"][end]
            if bc.get("force") is not None:
                P = self.val(bc["force"])
                # force applied ON the birod: N3(L) = P at the end, N3(0) = -P at the start
                b.boundary(f"{end}.force", xs["N3"] - (P if end == "end" else -P), k_ref)
                b.energy_terminal("loads", -P * xs["r"])  # the dead end force's potential -P r
            else:
                pos = bc.get("position")
                if pos is None:  # 'fixed' / null: the reference position (r(0) = 0, r(L) = L)
                    pos = 0.0 if end == "start" else (
                        xs["S"] if S is not None else L0m * ca.substitute(ca.SX(dS), b.s, 1.0))
                else:
                    pos = self.val(pos)
                b.boundary(f"{end}.position", xs["r"] - pos, L0m)

    def _distributed_force(self, s0, t):
        F = (self.data.get("loads") or {}).get("force")
        if F is None:
            return None
        return F.casadi(s0=s0, **self.env)

    def _force_scale(self, law, sigma) -> float:
        vals = [self.mid(l.stiffness) for l in law.values() if l is not None]
        for end in ("start", "end"):
            P = self.data["boundary"][end].get("force")
            if P is not None:
                vals.append(self.mid(self.val(P)))
        v = self.scale("k_ref", ca.mmax(ca.vertcat(*vals))) if vals else 1.0
        return v if v > 0 else 1.0

    # -- model interface -----------------------------------------------------------------------
    def bvp(self):
        return self.B.bvp()

    def guess(self, values=None) -> Guess:
        """Linearised reference state (4.9) with small-strain stiffnesses, alpha = 1 + N3/k, at
        parameter values `values` (name -> value; default the scene's)."""
        b = self.B
        lin = self.cached_function("linear_g_minus", self._linear_g_minus)
        P = 0.0
        for end, sgn in (("end", 1.0), ("start", -1.0)):
            f = self.data["boundary"][end].get("force")
            if f is not None:
                P = sgn * nominal(f, values)
        s = np.linspace(0.0, 1.0, 401)
        row, Pm = s.reshape(1, -1), self.p_columns(values, s)
        gmv = np.array(lin(row, Pm)).ravel()
        if any(self.inext.values()):
            dS = np.array(self.cached_function("dS", lambda: ca.Function(
                "dS", [b.s, self.p_symbols()], [ca.SX(self._dS)]))(row, Pm)).ravel()
        else:
            dS = np.array(self.cached_function("dS", lambda: ca.Function(
                "dS", [b.s, self._g_minus, self.p_symbols()], [ca.SX(self._dS)]))(row, gmv.reshape(1, -1), Pm)).ravel()
        S = np.concatenate([[0.0], np.cumsum(0.5 * (dS[1:] + dS[:-1]) * np.diff(s))]) * self.L0m
        interp = lambda arr: (lambda q: np.interp(q, s, arr))
        x_names = [n for n, _ in b.x]
        scales = dict(zip(self._scale_exprs, self.scales_at(self._values_vector(values))))
        k_eff = scales.get("k_ref", self.k_ref)  # k_ref at these values (_force_scale)
        alpha0 = 1.0 + P / k_eff if self.effects.stretch_unknown else 1.0
        xs = {"r": interp(alpha0 * S), "N3": (lambda q: np.full(np.size(q), P)), "S": interp(S)}
        zs = {"g_minus": interp(gmv), "alpha": (lambda q: np.full(np.size(q), alpha0))}
        z_names = [n for n, _ in b.z]
        return Guess(x=lambda q: np.vstack([xs[n](q) for n in x_names]),
                     z=(lambda q: np.vstack([zs[n](q) for n in z_names])) if z_names else 0.0,
                     w=[float(np.mean(gmv))] if b.w else 0.0)

    def _linear_g_minus(self) -> ca.Function:
        b, g = self.B, self._g
        P = self.p_symbols()
        if self.inext["minus"]:
            return ca.Function("g0", [b.s, P], [ca.SX(1.0)])
        if self.inext["plus"]:
            return ca.Function("g0", [b.s, P], [ca.SX(1 / g)])
        kp, km = self._law["plus"].stiffness, self._law["minus"].stiffness
        return ca.Function("g0", [b.s, P], [ca.SX((kp + g * km) / (g * (kp + km)))])  # (4.9)

    def probes(self) -> tuple:
        return (output_probe(self, "summary", SUMMARY_SIGMA, SUMMARY_OUTPUTS),)

    def summary(self, result) -> dict:
        """Reference length L, g^- range, birod stiffness dN3/dalpha at alpha = 1, end values."""
        out = probed_outputs(self, result, "summary", SUMMARY_SIGMA, SUMMARY_OUTPUTS)
        S_L = float(out["S"][-1])
        summ = {
            "reference_length_L": S_L,
            "g": _range(out["g"]), "g_minus": _range(out["g_minus"]), "g_plus": _range(out["g_plus"]),
            "N3_start": float(out["N3"][0]), "N3_end": float(out["N3"][-1]),
            "position_start": float(out["r"][0]), "position_end": float(out["r"][-1]),
            "current_length": float(out["r"][-1] - out["r"][0]),
            **energy_summary(result),  # elastic_energy, total_energy, energy_components
        }
        if self._uniform and self.effects.stretch_unknown:
            k_eff = self.effective_stiffness(result)
            summ["birod_stiffness_dN3_dalpha"] = k_eff
            areas = [self.data["rods"][k].get("section_area") for k in ("minus", "plus")]
            if all(a is not None for a in areas):
                summ["youngs_modulus_effective"] = k_eff / sum(areas)  # (4.15), Fig. 8b definition
        return summ

    def effective_stiffness(self, result) -> float:
        """dN3/dalpha at alpha = 1 with the solved g^- (the birod's law N3(alpha), Step 3)."""
        gm = self._g_minus
        gmv = result.trajectory.w[0] if self.B.w else None

        def build():
            a = ca.SX.sym("a")
            law, g = self._law, self._g
            N3 = law["plus"].n3(a / (g * gm)) + law["minus"].n3(a / gm)
            args = [a, self.B.s] + ([gm] if self.B.w else []) + ([p for _, p in self.B.p])
            return ca.Function("dN", args, [ca.jacobian(N3, a)])

        fn = self.cached_function("effective_stiffness", build)
        vals = [1.0, 0.5] + ([gmv] if self.B.w else []) + list(self.bvp_cached.p_at(result.p, 0.5)[:, 0])
        return float(fn(*vals))


# -- the paper's steps as functions (symbols in, symbols out; `b` declares unknowns) ---------------
def line_outputs(v: dict, s0) -> dict:
    """Named outputs: stretches and tensions of the birod and both sub-rods, position, growth
    ratios, dS/ds0 and the reference arc length S."""
    alpha, g_minus, g_plus, dS, S = v["alpha"], v["g_minus"], v["g_plus"], v["dS"], v["S"]
    return {"s0": s0, "alpha": alpha, "alpha_minus": alpha / g_minus, "alpha_plus": alpha / g_plus,
            "n3_minus": v["n_minus"], "n3_plus": v["n_plus"], "N3": v["N3"], "r": v["r"], "g": v["g"],
            "g_minus": g_minus, "g_plus": g_plus, "dS_ds0": dS, "S": S if S is not None else s0 * dS}


def _uniform(props, sigma) -> bool:
    """Does nothing of `props` (expressions) vary along the rod?"""
    return not ca.depends_on(ca.vertcat(*[ca.SX(v) for v in props]), sigma)


def line_reference(b, law, g, inext, uniform):
    """Step 2: g^- and the reference equation (4.5) k^+(1/(g g^-)) + k^-(1/g^-) = 0 (None when a
    sub-rod is inextensible: g^- = 1, or 1/g if the plus rod is); g^- is one unknown constant
    for uniform birods, an algebraic unknown otherwise."""
    if inext["minus"]:
        return ca.SX(1.0), None
    if inext["plus"]:
        return 1 / g, None
    g_minus = b.constant("g_minus", 1.0, lb=1e-8) if uniform else b.algebraic("g_minus", 1.0, lb=1e-8)
    return g_minus, law["plus"].n3(1 / (g * g_minus)) + law["minus"].n3(1 / g_minus)  # (4.5)


def line_balance(b, L0m, alpha, dS, F, S):
    """Step 3 on sigma (d/dsigma = L0- d/ds0): r' = alpha dS/ds0, N3' = -F dS/ds0 (3.28) with F
    per unit reference length (None: no load), and S' = dS/ds0 when S is a state (4.6)."""
    b.ode("r", L0m * alpha * dS)
    if F is not None:
        b.ode("N3", -L0m * F * dS)  # (3.28)
    else:
        b.ode("N3", ca.SX(0))
    if S is not None:
        b.ode("S", L0m * dS)


def line_subtensions(law, inext, N3, alpha, g_minus, g_plus):
    """(n3^-, n3^+) from the laws (4.4) at alpha^+- = alpha/g^+-; an inextensible rod carries the
    reaction N3 - n3 of the other."""
    if inext["minus"]:
        n_plus = law["plus"].n3(alpha / g_plus)
        return N3 - n_plus, n_plus
    if inext["plus"]:
        n_minus = law["minus"].n3(alpha / g_minus)
        return n_minus, N3 - n_minus
    return law["minus"].n3(alpha / g_minus), law["plus"].n3(alpha / g_plus)


SUMMARY_SIGMA = np.linspace(0.0, 1.0, 257)  # where summary() reads these (a probe: colloc.evaluation)
SUMMARY_SIGMA.setflags(write=False)
SUMMARY_OUTPUTS = ("S", "g", "g_minus", "g_plus", "N3", "r")


def _range(v):
    v = np.asarray(v, float)
    return {"min": float(v.min()), "max": float(v.max()), "mean": float(v.mean())}


# -- the plug-in declaration (models/registry.py) ---------------------------------------------------
def _check_extensible(data, fail):
    rods = data["rods"]
    if rods["minus"]["inextensible"] and rods["plus"]["inextensible"]:
        fail("rods.plus.inextensible", "at most one inextensible rod for model 'line'", "both rods inextensible",
             hint="two glued inextensible rods on a line cannot grow differentially")


def _check_held(data, fail):
    ends = data["boundary"]
    if all(ends[e].get("force") is not None for e in ("start", "end")):
        fail("boundary", "at least one end with a position (fixed)",
             "forces at both ends: the rigid translation of the birod is undetermined")


_BENDING = ("bend", "bend2", "bend_ratio", "twist", "twist_ratio", "coupling")

SPEC = ModelSpec(
    name="line", paper="Sec. 4", model=LineModel,
    schema=SchemaRules(
        dim=1, moment_dim=0,
        unused=("rods.*.intrinsic", *(f"rods.*.stiffness.{k}" for k in _BENDING),
                "attachment.distance", "attachment.centreline", "attachment.polar_angle",
                "attachment.glue", "loads.moment", "boundary.*.angle", "boundary.*.moment"),
        stiffness_needed=(("stretch", True),), stiffness_keys=("stretch",),
        end_kinds={"fixed": {"position": None}, "free": {"force": 0.0}}, end_requires_one=True),
    checks=(_check_extensible, _check_held),
    figures=("tensions",),
    centrelines={"birod": ("r",), "minus": ("r",), "plus": ("r",)},
    sweep_quantity="current_length", templates=("strip", "pulled"),
    balance=balance_check)

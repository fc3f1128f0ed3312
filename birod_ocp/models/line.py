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

import casadi as ca
import numpy as np

from ..colloc.bvp import Guess
from ..laws import tension_energy, tension_law
from .base import Model, energy_summary, sample_outputs

__all__ = ["LineModel"]


class LineModel(Model):
    name = "line"

    def __init__(self, scene):
        super().__init__(scene)
        ends = self.data["boundary"]
        if all(ends[e].get("force") is not None for e in ("start", "end")):
            raise scene.error("boundary", "at least one end with a position (fixed)",
                              "forces at both ends: the rigid translation of the birod is undetermined")
        self._build()

    # -- physics -------------------------------------------------------------------------------
    def _build(self):
        d, L0m = self.data, self.L0m
        b, s0, t, gm_ = self.begin_build()
        g = gm_.g
        law = {"minus": None if self.inext["minus"] else tension_law(d["rods"]["minus"], s0, t),
               "plus": None if self.inext["plus"] else tension_law(d["rods"]["plus"], gm_.s0_plus, t)}
        k_ref = self._force_scale(law, b.s)
        self.k_ref = k_ref
        # is everything uniform along the rod? (then g^- is a single constant)
        props = [g] + [v for l in law.values() if l is not None for v in vars(l).values()]
        uniform = not ca.depends_on(ca.vertcat(*[ca.SX(v) for v in props]), b.s)
        effects = []
        # Step 2: the reference state (4.5)
        if self.inext["minus"]:
            g_minus = ca.SX(1.0)
            effects.append("inextensible:minus")
        elif self.inext["plus"]:
            g_minus = 1 / g
            effects.append("inextensible:plus")
        else:
            if uniform:
                g_minus = b.constant("g_minus", 1.0, lb=1e-8)
                effects.append("uniform_reference")
            else:
                g_minus = b.algebraic("g_minus", 1.0, lb=1e-8)
                effects.append("nonuniform_reference")
            ref = law["plus"].n3(1 / (g * g_minus)) + law["minus"].n3(1 / g_minus)  # (4.5)
        g_plus = g * g_minus
        dS = gm_.dS_minus / g_minus  # dS/ds0 (4.6)
        # Step 3: the loaded birod
        r = b.state("r", L0m)
        N3 = b.state("N3", k_ref)
        # the map S <-> S0^- (4.6) needs a state only when dS/ds0 varies along the rod
        if "nonuniform_reference" in effects or ca.depends_on(ca.SX(gm_.dS_minus), b.s):
            S = b.state("S", L0m)
            effects.append("arc_length_map")
        else:
            S = None
        if any(self.inext.values()):
            alpha = ca.SX(1.0)
        else:
            alpha = b.algebraic("alpha", 1.0, lb=1e-8)
            effects.append("stretch_unknown")
        b.ode("r", L0m * alpha * dS)
        F = self._distributed_force(s0, t)
        if F is not None:
            effects.append("distributed_force")
            b.ode("N3", -L0m * F * dS)  # (3.28)
        else:
            b.ode("N3", ca.SX(0))
        if S is not None:
            b.ode("S", L0m * dS)
        if "stretch_unknown" in effects:
            b.equation(N3 - law["plus"].n3(alpha / g_plus) - law["minus"].n3(alpha / g_minus), k_ref)  # (4.4)
        if "nonuniform_reference" in effects:
            b.equation(ref, k_ref)
        # sub-rod tensions: an inextensible rod carries the reaction
        if self.inext["minus"]:
            n_plus = law["plus"].n3(alpha / g_plus)
            n_minus = N3 - n_plus
        elif self.inext["plus"]:
            n_minus = law["minus"].n3(alpha / g_minus)
            n_plus = N3 - n_minus
        else:
            n_plus, n_minus = law["plus"].n3(alpha / g_plus), law["minus"].n3(alpha / g_minus)
        # boundary conditions
        a_, b_ = b.ends()
        if S is not None:
            b.boundary("S(0)", a_["S"], L0m)
        if "uniform_reference" in effects:
            b.boundary("reference (4.5)", ca.substitute(ref, b.s, 0.0), k_ref)
        for end, xs in (("start", a_), ("end", b_)):
            bc = d["boundary"][end]
            if bc.get("force") is not None:
                P = float(bc["force"])
                # force applied ON the birod: N3(L) = P at the end, N3(0) = -P at the start
                b.boundary(f"{end}.force", xs["N3"] - (P if end == "end" else -P), k_ref)
                b.energy_terminal("loads", -P * xs["r"])  # the dead end force's potential -P r
            else:
                pos = bc.get("position")
                if pos is None:  # 'fixed' / null: the reference position (r(0) = 0, r(L) = L)
                    pos = 0.0 if end == "start" else (
                        xs["S"] if S is not None else L0m * ca.substitute(ca.SX(dS), b.s, 1.0))
                else:
                    pos = float(pos)
                b.boundary(f"{end}.position", xs["r"] - pos, L0m)
        for name, expr in (("s0", s0), ("alpha", alpha), ("alpha_minus", alpha / g_minus),
                           ("alpha_plus", alpha / g_plus), ("n3_minus", n_minus), ("n3_plus", n_plus),
                           ("N3", N3), ("r", r), ("g", g), ("g_minus", g_minus), ("g_plus", g_plus),
                           ("dS_ds0", dS), ("S", S if S is not None else s0 * dS)):
            b.output(name, ca.SX(expr))
        # the total potential energy, once: the sub-rods' elastic energy per unit S, g^-+ W^-+(alpha
        # / g^-+) (dE/dalpha = n3^- + n3^+ = N3 (4.4)), over dS = L0- dS/ds0 dsigma, and the dead
        # loads' potential -int F r dS (- P r at each end with a force: beside its boundary row)
        W = sum(gk * tension_energy(law[k], alpha / gk) for k, gk in (("minus", g_minus), ("plus", g_plus))
                if law[k] is not None)
        b.energy("rods", L0m * dS * W)
        b.energy("loads", -L0m * dS * F * r if F is not None else ca.SX(0))
        b.configuration([n for n, _ in b.x if n != "N3"] + (["alpha"] if "stretch_unknown" in effects else []),
                        energy_scale=k_ref * L0m)   # energy ~ k alpha^2 L
        self._dS, self._g_minus, self._g, self._law, self._S = dS, g_minus, g, law, S
        self._uniform = uniform
        self.effects = effects

    def _distributed_force(self, s0, t):
        F = (self.data.get("loads") or {}).get("force")
        if F is None:
            return None
        return F.casadi(s0=s0, t=t)

    def _force_scale(self, law, sigma) -> float:
        vals = []
        for l in law.values():
            if l is not None:
                f = ca.Function("k", [sigma], [ca.SX(l.stiffness)])
                vals.append(abs(float(f(0.5))))
        for end in ("start", "end"):
            P = self.data["boundary"][end].get("force")
            if P is not None:
                vals.append(abs(float(P)))
        v = max(vals) if vals else 1.0
        return v if v > 0 else 1.0

    # -- model interface -----------------------------------------------------------------------
    def bvp(self):
        return self.B.bvp()

    def guess(self) -> Guess:
        """Linearised reference state (4.9) with small-strain stiffnesses, alpha = 1 + N3/k."""
        b = self.B
        lin = self._linear_g_minus()
        P = 0.0
        for end, sgn in (("end", 1.0), ("start", -1.0)):
            f = self.data["boundary"][end].get("force")
            if f is not None:
                P = sgn * float(f)
        s = np.linspace(0.0, 1.0, 401)
        gmv = np.array(lin(s)).ravel()
        if any(self.inext.values()):
            dS = np.array(ca.Function("dS", [b.s], [self._fix_p(self._dS)])(s)).ravel()
        else:
            dS = np.array(ca.Function("dS", [b.s, self._g_minus], [self._fix_p(self._dS)])(s, gmv)).ravel()
        S = np.concatenate([[0.0], np.cumsum(0.5 * (dS[1:] + dS[:-1]) * np.diff(s))]) * self.L0m
        interp = lambda arr: (lambda q: np.interp(q, s, arr))
        x_names = [n for n, _ in b.x]
        k_eff = self.k_ref
        alpha0 = 1.0 + P / k_eff if "stretch_unknown" in self.effects else 1.0
        xs = {"r": interp(alpha0 * S), "N3": (lambda q: np.full(np.size(q), P)), "S": interp(S)}
        zs = {"g_minus": interp(gmv), "alpha": (lambda q: np.full(np.size(q), alpha0))}
        z_names = [n for n, _ in b.z]
        return Guess(x=lambda q: np.vstack([xs[n](q) for n in x_names]),
                     z=(lambda q: np.vstack([zs[n](q) for n in z_names])) if z_names else 0.0,
                     w=[float(np.mean(gmv))] if b.w else 0.0)

    def _linear_g_minus(self) -> ca.Function:
        b, g = self.B, self._g
        if self.inext["minus"]:
            return ca.Function("g0", [b.s], [ca.SX(1.0)])
        if self.inext["plus"]:
            return ca.Function("g0", [b.s], [self._fix_p(1 / g)])
        kp, km = self._law["plus"].stiffness, self._law["minus"].stiffness
        return ca.Function("g0", [b.s], [self._fix_p((kp + g * km) / (g * (kp + km)))])  # (4.9)

    def summary(self, result) -> dict:
        """Reference length L, g^- range, birod stiffness dN3/dalpha at alpha = 1, end values."""
        out = sample_outputs(self, result, np.linspace(0.0, 1.0, 257))
        S_L = float(out["S"][-1])
        summ = {
            "reference_length_L": S_L,
            "g": _range(out["g"]), "g_minus": _range(out["g_minus"]), "g_plus": _range(out["g_plus"]),
            "N3_start": float(out["N3"][0]), "N3_end": float(out["N3"][-1]),
            "position_start": float(out["r"][0]), "position_end": float(out["r"][-1]),
            "current_length": float(out["r"][-1] - out["r"][0]),
            **energy_summary(result),  # elastic_energy, total_energy, energy_components
        }
        if self._uniform and "stretch_unknown" in self.effects:
            k_eff = self.effective_stiffness(result)
            summ["birod_stiffness_dN3_dalpha"] = k_eff
            areas = [self.data["rods"][k].get("section_area") for k in ("minus", "plus")]
            if all(a is not None for a in areas):
                summ["youngs_modulus_effective"] = k_eff / sum(areas)  # (4.15), Fig. 8b definition
        return summ

    def effective_stiffness(self, result) -> float:
        """dN3/dalpha at alpha = 1 with the solved g^- (the birod's law N3(alpha), Step 3)."""
        a = ca.SX.sym("a")
        gm = self._g_minus
        gmv = result.trajectory.w[0] if self.B.w else None
        law, g = self._law, self._g
        N3 = law["plus"].n3(a / (g * gm)) + law["minus"].n3(a / gm)
        dN = ca.jacobian(N3, a)
        args = [a, self.B.s] + ([gm] if self.B.w else []) + ([p for _, p in self.B.p])
        fn = ca.Function("dN", args, [dN])
        vals = [1.0, 0.5] + ([gmv] if self.B.w else []) + list(np.asarray(result.p, float))
        return float(fn(*vals))


def _range(v):
    v = np.asarray(v, float)
    return {"min": float(v.min()), "max": float(v.max()), "mean": float(v.mean())}

"""Planar birods (paper Sec. 5): the Kirchhoff system (5.9) with the birod law built from the
sub-rods' own laws (5.4)-(5.6); reference state (5.7) for any tension law; closed rings (App. C).

Coordinate sigma in [0, 1], s0 = L0^- sigma; J = dS/dsigma = L0^- gamma^-/g^- (4.6).
Reference state: the sub-rods' reference stretches ah^+- (independent of beta) solve (E.6)
    n3^+(ah^+) + n3^-(ah^-) = 0,
    m2^+((ah^- - g ah^+)/(a g)) + m2^-((ah^- - g ah^+)/a) + a n3^-(ah^-) = 0,
then g^- and uhat2 follow from (5.3) at alpha = 1 (kinematics.planar_reference).
beta = 'diagonal' is (E.3): beta (dk^+ + g dk^-) = dk^+ at ah^+-, which uncouples the linearised
law; for linear laws it is kappa/(g + kappa) (the condition under (5.21)).
Rigid motions nothing holds (free-free, pinned-free, both ends pulled; rigid_gauge) are gauged
at the start as in 3D: r(0) = 0 and/or theta(0) = 0; the end condition each replaces follows
from the balance (checked by birod_ocp.models.balance).
Loaded: states x, y, theta, nx, ny, m; algebraic u2 (and alpha unless a sub-rod is
inextensible: then beta sits on that rod, alpha = 1 and its tension is a reaction, Sec. 5.2.3).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..colloc.bvp import Guess
from ..expr import nominal
from ..growth import growth_maps
from ..kinematics import planar_reference, planar_resultants, planar_substrains
from ..laws import planar_rod_law
from .base import Model, energy_summary, output_probe, probed_outputs
from .balance import planar_balance as balance_check  # the global balance of the stresses (models/balance.py)
from .kinetics import planar_rates
from .spec import Effects, Kinetics, ModelSpec, SchemaRules, flag, held_end_kinds

__all__ = ["PlanarModel", "PlanarEffects", "SPEC"]
_trapz = getattr(np, "trapezoid", None) or np.trapz
BETA_BALANCE = "beta_balance"  # I(sigma) = int_0^sigma (beta den - num)/a: the averaged (E.3)


@dataclass(frozen=True)
class PlanarEffects(Effects):
    """What the scene called for and the NLP contains (result.json `effects`, in this order)."""

    uniform_reference: bool = flag()      # ah^+- unknown constants (E.6)
    nonuniform_reference: bool = flag()   # ah^+-(s0) algebraic (E.6)
    inextensible_minus: bool = flag("inextensible:minus")  # beta = 0, alpha = 1 (Sec. 5.2.3)
    inextensible_plus: bool = flag("inextensible:plus")    # beta = 1, alpha = 1
    diagonal_beta_unknown: bool = flag()  # beta an unknown constant with (E.3)
    arc_length_map: bool = flag()         # the state S (4.6)
    reference_shape: bool = flag()        # theta_ref, x_ref, y_ref for null end positions/angles
    stretch_unknown: bool = flag()        # alpha algebraic with N3 = N3(alpha, u2)
    distributed_force: bool = flag()
    distributed_moment: bool = flag()


class PlanarModel(Model):
    name = "planar"

    def __init__(self, scene):
        super().__init__(scene)
        d = self.data
        self.closed = bool(d["boundary"]["closed"])
        # rigid motions nothing holds are gauged at the start (rigid_gauge; refusals: _check_gauge)
        self.gauge = {} if self.closed else rigid_gauge(d["boundary"], bool(d.get("loads")))
        self._build()

    # -- physics -------------------------------------------------------------------------------
    def _build(self):
        """A short composition of the paper's steps: the sub-rods' laws and the scales; Step 2, the
        reference state (E.6) and beta; Step 3, the unknowns, kinematics (5.2)-(5.3), the balance
        (5.9) and the birod law; the ends; outputs; the energy functional."""
        b, s0, t, gm_ = self.begin_build()
        v = self._reference_step(b, s0, gm_)
        v.update(self._unknowns(b, v, gm_))
        v.update(self._balance_step(b, s0, v))
        self._end_rows(b, v)
        outs = planar_outputs(self._laws, v)
        for name, expr in outs.items():
            b.output(name, ca.SX(expr))
        self._declare_energy(b, outs, v)
        self._sym = {k: v[k] for k in ("g", "a", "beta", "ah_m", "ah_p", "g_minus", "uhat", "J")}
        self._uniform = v["uniform"]
        self.effects = PlanarEffects(
            uniform_reference=v["uniform"], nonuniform_reference=not v["uniform"],
            inextensible_minus=self.inext["minus"], inextensible_plus=self.inext["plus"],
            diagonal_beta_unknown=v["beta_eq"] is not None, arc_length_map=v["S"] is not None,
            reference_shape=v["ref_shape"], stretch_unknown=v["stretch_unknown"],
            distributed_force=v["f"] is not None, distributed_moment=v["l"] is not None)

    def _reference_step(self, b, s0, gm_) -> dict:
        """The sub-rods' laws at their own s0, the scales, and Step 2: the reference stretches
        ah^+- of (E.6) (unknown constants of a uniform birod, algebraic unknowns otherwise), beta,
        g^-, uhat2 and J = dS/dsigma."""
        d, L0m = self.data, self.L0m
        g = gm_.g
        a = d["attachment"]["distance"].casadi(**self.env)
        at = {"minus": s0, "plus": gm_.s0_plus}
        rl = self._laws = {k: planar_rod_law(d["rods"][k], at[k], self.env, self.inext[k]) for k in at}
        props = [g, a] + [p for l in rl.values() for p in l.params]
        uniform = not ca.depends_on(ca.vertcat(*[ca.SX(p) for p in props]), self.along)
        k_ref, M_s, F_s = self._set_scales(rl, a, b.s)
        ah_m, ah_p = reference_unknowns(b.constant if uniform else b.algebraic, self.inext)
        ref_eqs = reference_equations(rl, self.inext, ah_m, ah_p, g, a)
        beta, beta_eq = self._beta(rl, g, a, ah_m, ah_p, uniform)
        g_minus, uhat = planar_reference(ah_m, ah_p, g, a, beta)
        return dict(g=g, a=a, uniform=uniform, k_ref=k_ref, M_s=M_s, F_s=F_s, ah_m=ah_m, ah_p=ah_p,
                    ref_eqs=ref_eqs, ref_scales=[k_ref, M_s] if len(ref_eqs) == 2 else [M_s], beta=beta,
                    beta_eq=beta_eq, g_minus=g_minus, uhat=uhat, J=L0m * gm_.dS_minus / g_minus, s0=s0, L0m=L0m)

    def _unknowns(self, b, v, gm_) -> dict:
        """States x, y, theta, n, m (S and the reference shape when needed); algebraic u2 and alpha
        (an inextensible rod: alpha = 1); the sub-rods' strains (5.2)-(5.3), stresses and the
        birod's resultants (3.26)-(3.27)."""
        L0m, F_s, M_s = self.L0m, v["F_s"], v["M_s"]
        u = dict(x=b.state("x", L0m), y=b.state("y", L0m), th=b.state("theta", 1.0),
                 nx=b.state("nx", F_s), ny=b.state("ny", F_s), m=b.state("m", M_s))
        need_S = (not v["uniform"]) or ca.depends_on(ca.SX(gm_.dS_minus), self.along)
        u["S"] = b.state("S", L0m) if need_S else None
        u["ref_shape"] = self._needs_reference_shape()
        if u["ref_shape"]:
            u["th_h"] = b.state("theta_ref", 1.0)
            b.state("x_ref", L0m), b.state("y_ref", L0m)
        u["u2"] = b.algebraic("u2", 1.0 / L0m)
        u["stretch_unknown"] = not any(self.inext.values())
        u["alpha"] = b.algebraic("alpha", 1.0, lb=1e-8) if u["stretch_unknown"] else ca.SX(1.0)
        am, ap, um2, up2 = planar_substrains(u["alpha"], u["u2"], v["g"], v["g_minus"], v["a"], v["beta"])
        N3 = u["nx"] * ca.cos(u["th"]) + u["ny"] * ca.sin(u["th"])
        n3m, n3p, m2m, m2p = substresses(self._laws, self.inext, am, ap, um2, up2, N3)
        N3_law, M2_law = planar_resultants(n3m, n3p, m2m, m2p, v["a"], v["beta"])
        u.update(am=am, ap=ap, um2=um2, up2=up2, N3=N3, n3m=n3m, n3p=n3p, m2m=m2m, m2p=m2p,
                 N3_law=N3_law, M2_law=M2_law)
        return u

    def _balance_step(self, b, s0, v) -> dict:
        """The distributed loads, the balance (5.9) on sigma, the arc-length map and reference
        shape ODEs, the birod law N3, M2 and Step 2's rows."""
        loads = self.data.get("loads") or {}
        f, l = loads.get("force"), loads.get("moment")
        fx, fy = (f[0].casadi(s0=s0, **self.env), f[1].casadi(s0=s0, **self.env)) if f else (0, 0)
        lm = l.casadi(s0=s0, **self.env) if l is not None else 0
        J = v["J"]
        planar_balance(b, J, v["alpha"], v["u2"], v["th"], v["nx"], v["ny"], fx, fy, lm)
        if v["S"] is not None:
            b.ode("S", J)
        if v["ref_shape"]:
            reference_shape_odes(b, J, v["uhat"], v["th_h"])
        if v["stretch_unknown"]:
            b.equation(v["N3"] - v["N3_law"], v["k_ref"])
        b.equation(v["m"] - v["M2_law"], v["M_s"])
        reference_rows(b, v["uniform"], v["ref_eqs"], v["ref_scales"], v["beta_eq"], v["k_ref"])
        return dict(f=f, l=l, fx=fx, fy=fy, lm=lm)

    def _end_rows(self, b, v):
        """S(0) = 0, the reference shape's start, and the ends (_boundary: a table per end type)."""
        L0m = self.L0m
        A, B_ = b.ends()
        if v["S"] is not None:
            b.boundary("S(0)", A["S"], L0m)
        if v["beta_eq"] == BETA_BALANCE:  # the averaged (E.3) of a non-uniform birod (_beta)
            b.boundary("diagonal beta (E.3) averaged: I(0)", A[BETA_BALANCE], 1.0)
            b.boundary("diagonal beta (E.3) averaged: I(1)", B_[BETA_BALANCE], 1.0)
        if v["ref_shape"]:
            for n in ("theta_ref", "x_ref", "y_ref"):
                b.boundary(f"{n}(0)", A[n], 1.0 if n == "theta_ref" else L0m)
        self._sym = {k: v[k] for k in ("g", "a", "beta", "ah_m", "ah_p", "g_minus", "uhat", "J")}
        self._boundary(b, A, B_, L0m, v["F_s"], v["M_s"])

    def _declare_energy(self, b, outs, v):
        """The total potential energy, once (birod_ocp.colloc.transcription integrates it):
        sub-rods' elastic energy int E_dens dS (J = dS/dsigma) and the potential of the dead
        loads, -int (f . r + l theta) dS - F . r - M theta at each loaded end (the force and
        moment applied ON the birod; a planar dead moment is conservative: its work is M dtheta)."""
        J = v["J"]
        b.energy("rods", outs["energy_density"] * J)
        b.energy("loads", -J * (v["fx"] * v["x"] + v["fy"] * v["y"] + v["lm"] * v["th"]))  # ends: _boundary
        kin = ([n for n, _ in b.x if n not in ("nx", "ny", "m", BETA_BALANCE)]
               + [n for n in ("u2", "alpha") if n in b.scales])
        b.configuration(kin, energy_scale=v["M_s"])   # energy ~ K u^2 L ~ K / L0 = M_s

    def _set_scales(self, rl, a, sigma):
        """k_ref (stretch), M_s (moment ~ K u, u ~ 1/L: scales consistent in units, issue 6 item 9)
        and F_s (force: M_s / L0-, or the largest end force)."""
        d, L0m = self.data, self.L0m
        k_ref, K_s = self._scales(rl, a, sigma)
        M_s = K_s / L0m          # moment ~ K u with u ~ 1/L: scales consistent in units (issue 6, item 9)
        F_s = M_s / L0m
        for end in ("start", "end"):
            bc = d["boundary"][end] or {}
            if bc.get("force") is not None:
                F_s = ca.fmax(F_s, self.mid(ca.mmax(ca.fabs(ca.vertcat(*self.val(bc["force"]))))))
        self.k_ref, self.M_s, self.F_s = (self.scale(n, e) for n, e in (("k_ref", k_ref), ("M_s", M_s), ("F_s", F_s)))
        return self.k_ref, self.M_s, self.F_s

    def bending_stiffness(self) -> float:
        return self.M_s * self.L0m   # K of (5.26) at mid-rod

    def _scales(self, rl, a, sigma):
        """Stretch stiffness scale k_ref and birod bending scale M_s ~ (5.26), at mid-rod."""
        ks = [self.mid(l.tension.stiffness) for l in rl.values() if l.tension is not None]
        EI = [self.mid(l.bending.stiffness) for l in rl.values()]
        av = self.mid(a)
        k_ref = ca.mmax(ca.vertcat(*ks)) if ks else ca.mmax(ca.vertcat(*EI)) / av**2
        kk = ks[0] * ks[1] / (ks[0] + ks[1]) if len(ks) == 2 else (ks[0] if ks else 0.0)
        return k_ref, sum(EI) + av**2 * kk

    def _beta(self, rl, g, a, ah_m, ah_p, uniform):
        beta = self.data["attachment"]["centreline"]
        if self.inext["minus"]:
            return ca.SX(0.0), None
        if self.inext["plus"]:
            return ca.SX(1.0), None
        if beta != "diagonal":
            return ca.SX(self.val(beta)), None
        num, den = diagonal_beta_terms(rl, g, a, ah_m, ah_p)
        bsym = self.B.constant("beta", 1.0, lb=0.0, ub=1.0)
        if uniform:
            return bsym, bsym * den - num  # generalised (E.3)
        # non-uniform rods: beta is one constant (3.10); 'diagonal' is (E.3) on average over the
        # minus rod's material, int_0^1 (beta den - num) dsigma = 0 (beta = <num>/<den>): an unknown
        # of the NLP with the integral as the state I' = (beta den - num)/a, I(0) = I(1) = 0, so it
        # follows every parameter (design, sweeps) and no single point (a profile's step) decides it
        self.B.state(BETA_BALANCE, 1.0)
        self.B.ode(BETA_BALANCE, (bsym * den - num) / (a * self.k_ref))  # k_ref: a scale
        return bsym, BETA_BALANCE

    def _needs_reference_shape(self) -> bool:
        if self.closed:
            return False
        e = self.data["boundary"]["end"]
        return ("position" in e and e["position"] is None) or ("angle" in e and e["angle"] is None)

    def _boundary(self, b, A, B_, L0m, F_s, M_s):
        if self.closed:  # App. C: gauge at S = 0, closure at S = L with one full turn
            for n, v, sc in (("x", 0.0, L0m), ("y", 0.0, L0m), ("theta", 0.0, 1.0)):
                b.boundary(f"ring {n}(0)", A[n] - v, sc)
            b.boundary("ring x(L) = x(0)", B_["x"] - A["x"], L0m)
            b.boundary("ring y(L) = y(0)", B_["y"] - A["y"], L0m)
            n = self.turns = self.ring_turns()  # its sign: the turning direction (boundary.closed.turns)
            b.boundary("ring theta(L) = theta(0) + 2 pi n", B_["theta"] - A["theta"] - 2 * np.pi * n, 1.0)
            return
        # a rigid motion nothing holds (rigid_gauge): fixed at the start; the end's force / moment
        # condition it replaces follows from the balance (and is checked by birod_ocp.models.balance)
        gauge = [("x", L0m), ("y", L0m)] if self.gauge.get("translation") else []
        gauge += [("theta", 1.0)] if self.gauge.get("rotation") else []
        for n, sc in gauge:
            b.boundary(f"gauge {n}(0)", A[n], sc)
        for end, X, sgn in (("start", A, -1.0), ("end", B_, 1.0)):
            bc = {k: self.val(v) for k, v in self.data["boundary"][end].items()}  # parameters: symbols
            if "force" in bc and bc["force"] is not None:  # n(L) = F, n(0) = -F: force applied ON the birod
                if not (end == "end" and self.gauge.get("translation")):  # else n(L) = n(0), no loads
                    b.boundary(f"{end}.force.x", X["nx"] - sgn * bc["force"][0], F_s)
                    b.boundary(f"{end}.force.y", X["ny"] - sgn * bc["force"][1], F_s)
                b.energy_terminal("loads", -(bc["force"][0] * X["x"] + bc["force"][1] * X["y"]))  # -F . r
            else:
                pos = bc.get("position")
                if pos is None:
                    pos = (0.0, 0.0) if end == "start" else (X["x_ref"], X["y_ref"])
                b.boundary(f"{end}.position.x", X["x"] - pos[0], L0m)
                b.boundary(f"{end}.position.y", X["y"] - pos[1], L0m)
            if "moment" in bc and bc["moment"] is not None:
                if not (end == "end" and self.gauge.get("rotation")):  # else m(L) = m(0): n = 0, no loads
                    b.boundary(f"{end}.moment", X["m"] - sgn * bc["moment"], M_s)
                b.energy_terminal("loads", -bc["moment"] * X["theta"])  # -M theta (planar: conservative)
            else:
                ang = bc.get("angle")
                if ang is None:
                    ang = 0.0 if end == "start" else X["theta_ref"]
                b.boundary(f"{end}.angle", X["theta"] - ang, 1.0)

    # -- reference state numerically (guesses, mid-rod beta) --------------------------------------
    def _reference_function(self):
        """(sigma (m,), P (np, m)) -> (ah^-, ah^+) arrays: Newton on (E.6) at parameter values P
        (the rootfinder built once per model; p_columns gives P)."""
        rf = self.cached_function("reference_E6", self._reference_rootfinder)

        def solve(sig, P):
            sig = np.atleast_1d(sig)
            rfm = self.cached_function(f"reference_E6 x {sig.size}", lambda: rf.map(sig.size))
            sol = np.array(rfm(np.ones((2, sig.size)), np.vstack([sig[None, :], P])))
            return sol[0], sol[1]

        return solve

    def _reference_rootfinder(self):
        b = self.B
        rl = self._laws
        d = self.data
        s0 = self.L0m * b.s
        gm_ = growth_maps(d, s0, self.env)
        g, a = gm_.g, d["attachment"]["distance"].casadi(**self.env)
        v = ca.SX.sym("v", 2)
        ahm = ca.SX(1.0) if self.inext["minus"] else v[0]
        ahp = ca.SX(1.0) if self.inext["plus"] else v[1]
        scales = (self.M_s,) if any(self.inext.values()) else (self.k_ref, self.M_s)
        eqs = [e / sc for e, sc in zip(reference_equations(rl, self.inext, ahm, ahp, g, a), scales)]
        if any(self.inext.values()):
            eqs.insert(0, v[0] - 1.0 if self.inext["minus"] else v[1] - 1.0)
        return ca.rootfinder("ref", "newton", ca.Function("E6", [v, ca.vertcat(b.s, self.p_symbols())],
                                                          [ca.vertcat(*eqs)]), {"error_on_fail": False})

    def _reference_profiles(self, sig, values=None):
        """(g^-, uhat2, dS/dsigma, beta or None, ah^-, ah^+, I' or None) of the reference state at
        sigma (m,), at the parameter values `values` (name -> value; default the scene's). I': the
        averaged (E.3)'s integrand (_beta)."""
        b, sy = self.B, self._sym
        P = self.p_columns(values, sig)
        ahm, ahp = self._reference_function()(sig, P)
        bsym = [v for n, v in b.w if n == "beta"]
        vals = {"ahat_minus": ahm, "ahat_plus": ahp}

        def build():
            exprs = [sy["g_minus"], sy["uhat"], sy["J"]]
            bexpr = ca.SX.sym("beta_value")
            if bsym:  # diagonal beta from (E.3) at the guessed stretches
                num, den = diagonal_beta_terms(self._laws, sy["g"], sy["a"], sy["ah_m"], sy["ah_p"])
                exprs = [ca.substitute(e, bsym[0], bexpr) for e in exprs] + [num, den, sy["a"]]
            args = [b.s] + [v for n, v in b.w + b.z if n in vals] + [bexpr, self.p_symbols()]
            return ca.Function("refq", args, [ca.SX(e) for e in exprs])

        fn = self.cached_function("reference_profiles", build)
        given = [np.reshape(vals[n], (1, -1)) for n, v in b.w + b.z if n in vals]
        row = sig.reshape(1, -1)
        col = lambda r: np.broadcast_to(np.array(r).ravel(), sig.shape)
        beta_v, rate = None, None
        if bsym:  # num and den do not depend on beta: evaluate them first
            num, den, a = (col(r) for r in fn(row, *given, 0.0, P)[3:])
            averaged = any(n == BETA_BALANCE for n, _ in b.x)
            beta_v = float(_trapz(num, sig) / _trapz(den, sig)) if averaged else float(np.mean(num / den))
            if averaged:  # I' of _beta at the guessed beta
                rate = (beta_v * den - num) / (a * self.k_ref)  # the ODE's k_ref: the build's own
        res = [col(r) for r in fn(row, *given, beta_v or 0.0, P)]
        return res[0], res[1], res[2], beta_v, ahm, ahp, rate

    def ring_turns(self) -> int:
        """Turns n of a closed ring: boundary.closed.turns, or for 'auto' the sign of the mean
        reference curvature (the ring closing the way the birod curls by itself)."""
        n = self.data["boundary"]["turns"]
        if n != "auto":
            return int(n)
        uh = self._reference_profiles(np.linspace(0.0, 1.0, 33))[1]
        return -1 if np.mean(uh) < 0 else 1

    def guess(self, values=None) -> Guess:
        """Reference shape (theta = int uhat2 dS, alpha = 1, u2 = uhat2) with the end forces, at
        parameter values `values` (name -> value; default the scene's)."""
        b = self.B
        sig = np.linspace(0.0, 1.0, 401)
        gmv, uh, J, beta_v, ahm, ahp, rate = self._reference_profiles(sig, values)
        cum = lambda f: np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(sig))])
        S = cum(J)
        if self.closed:  # App. C: the ring is a circle of the reference length, alpha = 1
            uh = np.full_like(sig, 2 * np.pi * self.turns / S[-1])
        th = cum(uh * J)
        X, Y = cum(np.cos(th) * J), cum(np.sin(th) * J)
        end = self.data["boundary"]["end"] or {}
        F = np.array(nominal(end.get("force"), values) or [0.0, 0.0], float) \
            if "force" in end and end["force"] is not None else np.zeros(2)
        M = nominal(end.get("moment"), values) if end.get("moment") is not None else 0.0
        xs = {"x": X, "y": Y, "theta": th, "nx": np.full_like(sig, F[0]), "ny": np.full_like(sig, F[1]),
              "m": np.full_like(sig, M), "S": S, "theta_ref": th, "x_ref": X, "y_ref": Y,
              BETA_BALANCE: cum(rate) if rate is not None else np.zeros_like(sig)}
        zs = {"u2": uh, "alpha": np.ones_like(sig), "ahat_minus": ahm, "ahat_plus": ahp}
        ws = {"ahat_minus": float(np.mean(ahm)), "ahat_plus": float(np.mean(ahp)), "beta": beta_v}
        interp = lambda arr: (lambda q: np.interp(q, sig, arr))
        xn, zn, wn = [n for n, _ in b.x], [n for n, _ in b.z], [n for n, _ in b.w]
        return Guess(x=lambda q: np.vstack([interp(xs[n])(q) for n in xn]),
                     z=(lambda q: np.vstack([interp(zs[n])(q) for n in zn])) if zn else 0.0,
                     w=[ws[n] for n in wn] if wn else 0.0)

    def bvp(self):
        return self.B.bvp()

    # -- summary ---------------------------------------------------------------------------------
    def probes(self) -> tuple:
        return (output_probe(self, "summary", SUMMARY_SIGMA, SUMMARY_OUTPUTS),)

    def summary(self, result) -> dict:
        out = probed_outputs(self, result, "summary", SUMMARY_SIGMA, SUMMARY_OUTPUTS)
        rng = lambda v: {"min": float(np.min(v)), "max": float(np.max(v)), "mean": float(np.mean(v))}
        summ = {
            "reference_length_L": float(out["S"][-1]),
            "reference_curvature_uhat2": rng(out["uhat2"]),
            "g": rng(out["g"]), "g_minus": rng(out["g_minus"]), "beta": float(out["beta"][0]),
            "end_position": [float(out["x"][-1]), float(out["y"][-1])],
            "end_angle": float(out["theta"][-1]),
            "start_force": [float(out["nx"][0]), float(out["ny"][0])], "start_moment": float(out["m"][0]),
            "max_abs_u2": float(np.abs(out["u2"]).max()),
        }
        summ.update(energy_summary(result))  # elastic_energy, total_energy, energy_components
        summ["stiffness_matrix"] = self.stiffness_matrix(result)
        return summ

    def stiffness_matrix(self, result, sigma: float = 0.5):
        """Linearised birod law d(N3, M2)/d(alpha, u2) at (1, uhat2) (App. E; (5.21) for linear
        laws), at mid-rod. For an inextensible birod only dM2/du2 is returned."""
        b, sy = self.B, self._sym
        inext = any(self.inext.values())

        def build():
            al, u = ca.SX.sym("al"), ca.SX.sym("u")
            am, ap, um2, up2 = planar_substrains(al, u, sy["g"], sy["g_minus"], sy["a"], sy["beta"])
            n3m, n3p, m2m, m2p = substresses(self._laws, self.inext, am, ap, um2, up2, ca.SX(0.0))
            N3, M2 = planar_resultants(n3m, n3p, m2m, m2p, sy["a"], sy["beta"])
            Kmat = ca.jacobian(ca.vertcat(N3, M2), ca.vertcat(al, u))
            Kmat = ca.substitute(ca.substitute(Kmat, al, 1.0), u, sy["uhat"])
            syms = [b.s] + [v for _, v in b.w] + [v for _, v in b.z] + [v for _, v in b.p]
            return ca.Function("K", [ca.vertcat(*syms)], [Kmat])

        fn = self.cached_function("stiffness_matrix", build)
        tr = result.trajectory
        zvals = tr.z(np.array([sigma]))[:, 0] if b.z else []
        vals = np.concatenate([[sigma], np.asarray(tr.w, float), zvals, self.bvp_cached.p_at(result.p, sigma)[:, 0]])
        K = np.array(fn(vals))
        return [[float(K[1, 1])]] if inext else K.tolist()


SUMMARY_SIGMA = np.linspace(0.0, 1.0, 401)  # where summary() reads them (a probe: colloc.evaluation)
SUMMARY_SIGMA.setflags(write=False)
SUMMARY_OUTPUTS = ("S", "uhat2", "g", "g_minus", "beta", "x", "y", "theta", "nx", "ny", "m", "u2")  # summary() reads


# -- the paper's steps as functions (symbols in, symbols out; `b` declares unknowns) ---------------
def reference_unknowns(unknown, inext):
    """The sub-rods' reference stretches (ah^-, ah^+) of (E.6): unknowns (`unknown` declares a
    constant or an algebraic unknown), 1 on an inextensible rod."""
    if inext["minus"]:
        return ca.SX(1.0), unknown("ahat_plus", 1.0, lb=1e-8)
    if inext["plus"]:
        return unknown("ahat_minus", 1.0, lb=1e-8), ca.SX(1.0)
    return unknown("ahat_minus", 1.0, lb=1e-8), unknown("ahat_plus", 1.0, lb=1e-8)


def reference_rows(b, uniform, ref_eqs, ref_scales, beta_eq, k_ref):
    """Step 2's equations: (E.6) as algebraic equations along a non-uniform birod, or one row at
    s = 0 per unknown constant of a uniform one; (E.3) for a diagonal beta (a constant)."""
    for i, (eq, sc) in enumerate(zip(ref_eqs, ref_scales)):
        if uniform:
            b.boundary(f"reference (E.6) {i}", ca.substitute(eq, b.s, 0.0), sc)
        else:
            b.equation(eq, sc)
    if beta_eq is not None and not isinstance(beta_eq, str):  # a state's name: its end rows (_end_rows)
        b.boundary("diagonal beta (E.3)", ca.substitute(beta_eq, b.s, 0.0), k_ref)


def planar_balance(b, J, alpha, u2, th, nx, ny, fx, fy, lm):
    """(5.9) on sigma (J = dS/dsigma): r' = alpha d3, theta' = u2, n' + f = 0,
    m' + alpha (d3 x n) + l = 0, with d3 = (cos theta, sin theta) and loads per unit S."""
    b.ode("x", J * alpha * ca.cos(th))
    b.ode("y", J * alpha * ca.sin(th))
    b.ode("theta", J * u2)
    b.ode("nx", ca.SX(-J * fx))
    b.ode("ny", ca.SX(-J * fy))
    b.ode("m", -J * alpha * (ca.cos(th) * ny - ca.sin(th) * nx) - J * lm)


def reference_shape_odes(b, J, uhat, th_h):
    """The stress-free reference shape (theta_ref' = uhat2, r_ref' = d3(theta_ref)): what a null end
    position or angle refers to."""
    b.ode("theta_ref", J * uhat)
    b.ode("x_ref", J * ca.cos(th_h))
    b.ode("y_ref", J * ca.sin(th_h))


def planar_outputs(rl, v: dict) -> dict:
    """Named outputs from the build's symbols `v` (by their names in _build): resultants, both
    sub-rods' centrelines (3.16) r^-+ = r -+ a (beta, 1 - beta) d1, strains, stresses and the
    elastic energy per unit birod reference length (sum over rods of g^+- W^+-)."""
    th, x, y, a, beta = v["th"], v["x"], v["y"], v["a"], v["beta"]
    nx, ny, g, g_minus, J, L0m = v["nx"], v["ny"], v["g"], v["g_minus"], v["J"], v["L0m"]
    d1 = ca.vertcat(-ca.sin(th), ca.cos(th))
    E_dens = g_minus * rl["minus"].energy(v["am"], v["um2"]) + g * g_minus * rl["plus"].energy(v["ap"], v["up2"])
    S = v["S"]
    return {"s0": v["s0"], "S": S if S is not None else v["s0"] * J / L0m, "x": x, "y": y, "theta": th,
            "nx": nx, "ny": ny, "m": v["m"], "N3": v["N3"], "N1": -nx * ca.sin(th) + ny * ca.cos(th),
            "alpha": v["alpha"], "u2": v["u2"], "alpha_minus": v["am"], "alpha_plus": v["ap"],
            "u2_minus": v["um2"], "u2_plus": v["up2"], "n3_minus": v["n3m"], "n3_plus": v["n3p"],
            "m2_minus": v["m2m"], "m2_plus": v["m2p"],
            "x_minus": x - a * beta * d1[0], "y_minus": y - a * beta * d1[1],
            "x_plus": x + a * (1 - beta) * d1[0], "y_plus": y + a * (1 - beta) * d1[1],
            "g": g, "g_minus": g_minus, "g_plus": g * g_minus, "uhat2": v["uhat"], "beta": beta,
            "ahat_minus": v["ah_m"], "ahat_plus": v["ah_p"], "energy_density": E_dens, "dS_dsigma": J}


def rigid_gauge(ends, loaded: bool) -> dict:
    """Which rigid motions of an open planar birod nothing holds (issue 17; 3D gauges free-free too):
    'translation' when no end has a position (both ends carry given forces), 'rotation' when no
    end has an angle and no force acts anywhere (end forces 0, no loads: a pinned-free or
    free-free birod turns freely). Such a motion is fixed at the start, r(0) = 0 / theta(0) = 0,
    and the end's force / moment condition it replaces then follows from the global balance
    (_check_gauge refuses the scenes where the given loads cannot balance)."""
    forced = {e: ends[e].get("force") is not None for e in ("start", "end")}
    turned = {e: ends[e].get("moment") is not None for e in ("start", "end")}
    F = {e: np.asarray(nominal(ends[e]["force"]), float) if forced[e] else np.zeros(2) for e in forced}
    held = sum(not f for f in forced.values())  # ends whose position is held
    return {"translation": all(forced.values()),
            # two held positions fix the rotation too (pinned-pinned: not free to turn)
            "rotation": held <= 1 and all(turned.values()) and not loaded and not any(np.any(f) for f in F.values())}


def _check_gauge(data, fail) -> None:
    """A birod held at neither end must balance: no distributed loads, opposite end forces; one free
    to turn needs opposite end moments (scene checks: validate and solve refuse the same scenes)."""
    ends = data["boundary"]
    if ends["closed"]:
        return
    loaded = bool(data.get("loads"))
    gauge = rigid_gauge(ends, loaded)
    F = {e: np.asarray(nominal(ends[e]["force"]), float) if ends[e].get("force") is not None else np.zeros(2)
         for e in ("start", "end")}
    M = {e: float(nominal(ends[e]["moment"])) if ends[e].get("moment") is not None else 0.0 for e in ("start", "end")}
    if gauge["translation"] and loaded:
        fail("loads", "no distributed loads on a birod held at neither end",
             "loads (a free birod has no equilibrium under unbalanced loads; hold an end)")
    if gauge["translation"] and np.any(F["start"] + F["end"]):
        fail("boundary", "end forces that balance (start force = -end force) when no end is held",
             f"{F['start'].tolist()} and {F['end'].tolist()}")
    if gauge["rotation"] and M["start"] + M["end"] != 0.0:
        fail("boundary", "end moments that balance (start moment = -end moment) when the birod is free to turn",
             f"{M['start']:g} and {M['end']:g}")


def reference_equations(rl, inext, ah_m, ah_p, g, a) -> list:
    """(E.6) generalised to coupled laws: N3 = 0 and M2 = 0 at alpha = 1 in terms of the sub-rods'
    reference stretches (u2^- = (ah^- - g ah^+)/a, u2^+ = u2^-/g). With an inextensible rod its
    tension is the reaction -n3 of the other, leaving one equation."""
    um = (ah_m - g * ah_p) / a
    up = um / g
    if inext["minus"]:
        return [rl["plus"].m2(ah_p, up) + rl["minus"].m2(1.0, um) - a * rl["plus"].n3(ah_p, up)]
    if inext["plus"]:
        return [rl["plus"].m2(1.0, up) + rl["minus"].m2(ah_m, um) + a * rl["minus"].n3(ah_m, um)]
    return [rl["plus"].n3(ah_p, up) + rl["minus"].n3(ah_m, um),
            rl["plus"].m2(ah_p, up) + rl["minus"].m2(ah_m, um) + a * rl["minus"].n3(ah_m, um)]


def diagonal_beta_terms(rl, g, a, ah_m, ah_p):
    """beta = num/den making dN3/du2 = 0 at the reference state (a diagonal linearised law):
    beta = (a dk+/dalpha - dk+/du - g dk-/du) / (a (dk+/dalpha + g dk-/dalpha)),
    which is (E.3) when the sub-rod laws are diagonal (dk/du = 0)."""
    al, u = ca.SX.sym("al"), ca.SX.sym("u")
    um = (ah_m - g * ah_p) / a
    d = {}
    for k, ah, uu in (("minus", ah_m, um), ("plus", ah_p, um / g)):
        n = rl[k].n3(al, u)
        d[k] = [ca.substitute(ca.substitute(ca.jacobian(n, v), al, ah), u, uu) for v in (al, u)]
    num = a * d["plus"][0] - d["plus"][1] - g * d["minus"][1]
    den = a * (d["plus"][0] + g * d["minus"][0])
    return num, den


def substresses(rl, inext, am, ap, um2, up2, N3):
    """(n3^-, n3^+, m2^-, m2^+); an inextensible rod's tension is the reaction N3 - n3 of the other."""
    m2m = rl["minus"].m2(1.0 if inext["minus"] else am, um2)
    m2p = rl["plus"].m2(1.0 if inext["plus"] else ap, up2)
    n3m = None if inext["minus"] else rl["minus"].n3(am, um2)
    n3p = None if inext["plus"] else rl["plus"].n3(ap, up2)
    if n3m is None:
        n3m = N3 - n3p
    if n3p is None:
        n3p = N3 - n3m
    return n3m, n3p, m2m, m2p


# -- the plug-in declaration (models/registry.py) ---------------------------------------------------
def _check_rods(data, fail):
    """At most one inextensible rod; beta on an inextensible rod (Sec. 5.2.3); no coupling there."""
    rods = data["rods"]
    inext = {k: rods[k]["inextensible"] for k in ("minus", "plus")}
    if all(inext.values()):
        fail("rods", "at most one inextensible sub-rod",
             "both inextensible: a planar birod of two inextensible rods is rigid")
    beta = data["attachment"]["centreline"]
    for k, b_on in (("minus", 0.0), ("plus", 1.0)):
        if inext[k] and beta != "diagonal" and nominal(beta) != b_on:
            fail("attachment.centreline", f"'diagonal' or {b_on:g} (the centreline on the "
                 f"inextensible {k} rod, Sec. 5.2.3)", repr(beta))
    for k in ("minus", "plus"):
        if inext[k] and rods[k]["stiffness"].get("coupling") is not None:
            fail(f"rods.{k}.stiffness.coupling", "no coupling on an inextensible rod",
                 "a coupling (alpha = 1: it would only shift the intrinsic curvature)")


def _check_ring(data, fail):
    if data["boundary"]["closed"] and data.get("loads"):
        fail("loads", "no distributed loads on a closed ring",
             "loads (a free closed ring has no equilibrium under unbalanced loads)")


SPEC = ModelSpec(
    name="planar", paper="Sec. 5", model=PlanarModel,
    schema=SchemaRules(
        dim=2, moment_dim=1,
        unused=("rods.*.intrinsic.u1", "rods.*.intrinsic.u3",
                *(f"rods.*.stiffness.{k}" for k in ("bend2", "bend_ratio", "twist", "twist_ratio")),
                "attachment.polar_angle", "attachment.glue"),
        needed=("attachment", "attachment.distance"),
        stiffness_needed=(("stretch", True), ("bend", False)), stiffness_keys=("stretch", "bend", "coupling"),
        section_moments={"bend": "I2"},  # the thickness h lies in the plane of bending
        end_kinds=held_end_kinds(2, 1, "angle"), end_angle=True, closed_ring=True,
        # planar birods are glued rigidly with phi+- = pi/2 (paper Sec. 3.1.3, example 1)
        attachment_defaults={"centreline": "diagonal", "polar_angle": {"minus": "pi/2", "plus": "pi/2"},
                             "glue": "rigid"}),
    checks=(_check_rods, _check_ring, _check_gauge),
    figures=("shape", "stresses", "curvature"), frame="shape",
    centrelines={"birod": ("x", "y"), "minus": ("x_minus", "y_minus"), "plus": ("x_plus", "y_plus")},
    kinetics=Kinetics(rates=planar_rates, positions=("x", "y"), beta_output="beta"),
    sweep_quantity="end_angle", templates=("bimetal", "ring"),
    balance=balance_check, jacobi=True,
    # the states the reflection y -> -y negates (strategy/deflation.py: a mirror image of a root of a
    # symmetric scene is a root; checked at each root, never assumed)
    mirror_odd=frozenset({"y", "theta", "ny", "m", "u2", "y_ref", "theta_ref"}))

"""3D birods (paper Sec. 6-7) from the sub-rods' own Kirchhoff equations, with no 1/sin(theta).

Unknowns (s0 = L0^- sigma, the minus rod's initial arc length, is the birod parameter R):
  states     r^- (3), quaternion of E^- (4), total force N (3) and total moment about r^-,
             A = m^+ + m^- + a d1 x n^+ (I.10) (3), all in global components; theta and
             Q = m^+ . e1 (the plus rod's moment about the chord) unless the glue is rigid.
  algebraic  q1 = U - theta'/2, omega = theta', alpha^+- (extensible rods only), and the two
             components (n2, n3) of n^+ across the chord (its chord component does no work).
Equations:
  (r^-)' = alpha^- g^- e3,  E^-' = q x E^- (kinematics, spatial_kinematics),
  N' + F = 0 (3.28),   A' + (r^-)' x N + L = 0 (I.13),   theta' = omega,
  Q' = m^+ . (q x e1) - alpha^+ g^+ n^+ . c^- - l1          (the plus rod's moment balance (3.25)
                                                            projected on d1; c^- = -cos th e2 - sin th e3)
  A_b = m^- + m^+ + a e1 x n^+   (3 algebraic; A_b = E^-^T A),
  n^+ . e3^+ = k^+(alpha^+),  (N_b - n^+) . e3 = k^-(alpha^-)  (tensions (2.19)),  Q = m^+ . e1,
with m^+- = K^+- (u^+- - uhat^+-) in D^+- (2.20) and l1 = -dW_glue/dtheta (elastic glue, per unit s0).
Distributed force F and couple L (per unit s0) act on the minus rod.
"""
from __future__ import annotations

import dataclasses

from dataclasses import dataclass

from types import SimpleNamespace

import casadi as ca
import numpy as np

from ..colloc.bvp import Guess
from ..expr import nominal
from ..laws import tension_energy, tension_law
from . import homogeneous
from . import spatial_ends as E
from . import spatial_kinematics as K
from .base import Model, energy_summary, output_probe, probed_outputs
from .balance import spatial_balance as balance_check  # the global balance of the stresses (models/balance.py)
from .kinetics import spatial_rates
from .spec import Branches, Effects, Kinetics, ModelSpec, SchemaRules, flag, held_end_kinds

__all__ = ["SpatialModel", "SpatialEffects", "SPEC"]


@dataclass(frozen=True)
class SpatialEffects(Effects):
    """What the scene called for and the NLP contains (result.json `effects`, in this order)."""

    rigid_glue: bool = flag()           # theta prescribed: no theta, Q, omega unknowns
    inextensible_minus: bool = flag("inextensible:minus", "extensible:minus")  # alpha^- = 1 or unknown
    inextensible_plus: bool = flag("inextensible:plus", "extensible:plus")
    distributed_force: bool = flag()    # on the minus rod
    distributed_moment: bool = flag()
    elastic_glue: bool = flag()         # l1 = -dW/dtheta
    frame_start: bool = flag("frame:start")  # the start's frame held: 4 rows (q(0) = q_t)
    frame_end: bool = flag("frame:end")      # the end's frame held: 3 rows (q(L) = +-q_t)
    rotation_gauge: bool = flag()       # one rotation left free by the ends: gauge row (spatial_ends.py)
    slide: bool = flag()                # a sliding end: 2 position rows and the force along its axis
    closed_ring: bool = flag()          # both ends joined (_ring): frames matched, both sub-rods closed


class SpatialModel(Model):
    name = "spatial"

    def __init__(self, scene):
        super().__init__(scene)
        d = self.data
        self.glue = d["attachment"]["glue"]["kind"]
        ends = d["boundary"]
        self.closed = bool(ends["closed"])
        self.free_free = not self.closed and all(ends[e]["kind"] == "free" for e in ("start", "end"))
        self._build()

    def _build(self):
        """A short composition of the paper's steps: the sub-rods' data along s0 (6.1), (2.20);
        the scales; the unknowns; kinematics, balances (I.10)-(I.13) and laws; the ends
        (models/spatial_ends.py); outputs; the energy functional."""
        b, s0, t, gm_ = self.begin_build()
        rd = self._rod_data(b, s0, gm_)
        k_ref, M_s, F_s = self._set_scales(rd.law, rd.stiff, rd.a)
        u = self._unknowns(b, s0, F_s, M_s)
        kin = self._kinematics(rd, u, gm_)
        ld = self._loads(s0, t, u)
        self._balances(b, rd, u, kin, ld, gm_, M_s, k_ref)
        A0, B0 = b.ends()
        self._scales_M = M_s
        self._boundary(b, A0, B0, self.L0m, F_s, M_s, u.rigid)
        outs = spatial_outputs(rd, u, kin, ld, gm_, s0)
        for name, expr in outs.items():
            b.output(name, ca.SX(expr))
        self._declare_energy(b, outs, u, ld, M_s)
        self.effects = self._effects(u.rigid, ld)
        self._scales_ = (self.L0m, F_s, M_s)

    def _hinge(self, b, end, X, q, bc, sgn, M_s):
        """A hinged end (models/spatial_ends.py): the frame held but for the rotation about the axis
        n: vec(conj(q_t) (x) q) . t1 = . t2 = 0 (+ the norm's row at the start), and no moment about
        the axis R(q_t) n."""
        fr = bc["frame"]
        qt = E.frame_quaternion(fr, self.val(fr["twist"]))
        n_, t1, t2 = E.hinge_axes(fr["hinge"])
        res = E.frame_residual(q, qt)
        b.boundary(f"{end}.hinge.t1", ca.dot(res, ca.DM(t1)), 1.0)
        b.boundary(f"{end}.hinge.t2", ca.dot(res, ca.DM(t2)), 1.0)
        if end == "start":
            b.boundary("start.frame.norm", ca.dot(q, q) - 1, 1.0)
        w, v, n = qt[0], qt[1:4], ca.DM(n_)
        axis = n + 2 * w * ca.cross(v, n) + 2 * ca.cross(v, ca.cross(v, n))  # R(q_t) n (twist: a parameter too)
        b.boundary(f"{end}.hinge.moment", ca.dot(X_vec(X, "A"), axis), M_s)  # moment-free about the axis

    def _rod_data(self, b, s0, gm_) -> SimpleNamespace:
        """Each sub-rod's polar angle (and its rate), tension law, stiffnesses (EI1, EI2, muJ) and
        intrinsic Darboux vector, each in its rod's own s0; the distance a."""
        att, rods, L0m = self.data["attachment"], self.data["rods"], self.L0m
        at = {"minus": s0, "plus": gm_.s0_plus}
        phi = {k: att["polar_angle"][k].casadi(s0=at[k], **self.env) for k in at}  # each in its rod's own s0
        return SimpleNamespace(
            a=att["distance"].casadi(**self.env), phi=phi,
            dphi={k: ca.jacobian(ca.SX(phi[k]), b.s) / L0m for k in at},
            law={k: None if self.inext[k] else tension_law(rods[k], at[k], self.env) for k in at},
            stiff={k: ca.vertcat(*[rods[k]["stiffness"][n].casadi(s0=at[k], **self.env)
                                   for n in ("bend", "bend2", "twist")])
                   for k in at},
            uhat={k: ca.vertcat(*[rods[k]["intrinsic"][n].casadi(s0=at[k], **self.env) for n in ("u1", "u2", "u3")])
                  for k in at})

    def _unknowns(self, b, s0, F_s, M_s) -> SimpleNamespace:
        """States r^-, the frame's quaternion, N, A (and theta, Q unless the glue is rigid);
        algebraic q1 = U - theta'/2, theta', the stretches and the plus rod's force across the chord."""
        L0m, att = self.L0m, self.data["attachment"]
        u = SimpleNamespace(rigid=self.glue == "rigid")
        u.r = ca.vertcat(*[b.state(f"r{i}", L0m) for i in "xyz"])
        u.qt = ca.vertcat(*[b.state(f"q{i}", 1.0) for i in "wxyz"])
        u.N = ca.vertcat(*[b.state(f"N{i}", F_s) for i in "xyz"])
        u.A = ca.vertcat(*[b.state(f"A{i}", M_s) for i in "xyz"])
        if u.rigid:
            u.th = ca.SX(att["glue"]["theta"].casadi(s0=s0, **self.env))
            u.om, u.Q = ca.jacobian(u.th, b.s) / L0m, None
        else:
            u.th = b.state("theta", 1.0)
            u.Q = b.state("Q", M_s)
            u.om = b.algebraic("omega", 1.0 / L0m)
        u.q1 = b.algebraic("q1", 1.0 / L0m)
        u.am = ca.SX(1.0) if self.inext["minus"] else b.algebraic("alpha_minus", 1.0, lb=1e-8)
        u.ap = ca.SX(1.0) if self.inext["plus"] else b.algebraic("alpha_plus", 1.0, lb=1e-8)
        u.n2, u.n3 = b.algebraic("n2_plus", F_s), b.algebraic("n3_plus", F_s)
        return u

    def _kinematics(self, rd, u, gm_) -> SimpleNamespace:
        """The frame's Darboux vector q, both rods' strains and moments (App. I), the rotation R and
        the stresses in the frame; the plus rod's force and the chord's directions."""
        q, um, up, m_m, m_p = sub_rod_kinematics(u.q1, u.th, u.om, u.am, u.ap, gm_.dS_minus, gm_.dS_plus,
                                                 rd.a, rd.phi, rd.dphi, rd.stiff, rd.uhat)
        R = K.quat_rotation(u.qt)
        return SimpleNamespace(q=q, um=um, up=up, m_m=m_m, m_p=m_p, R=R, Nb=R.T @ u.N, Ab=R.T @ u.A,
                               nplus=ca.vertcat(0, u.n2, u.n3), cminus=ca.vertcat(0, -ca.cos(u.th), -ca.sin(u.th)),
                               e3p=ca.vertcat(0, -ca.sin(u.th), ca.cos(u.th)))

    def _loads(self, s0, t, u) -> SimpleNamespace:
        """Distributed force and moment on the minus rod (or None); the glue potential W(theta) and
        its moment l1 = -dW/dtheta (elastic glue)."""
        loads = self.data.get("loads") or {}
        ld = SimpleNamespace(
            Fd=ca.vertcat(*[f.casadi(s0=s0, **self.env) for f in loads["force"]]) if loads.get("force") else None,
            Ld=ca.vertcat(*[f.casadi(s0=s0, **self.env) for f in loads["moment"]]) if loads.get("moment") else None,
            W=None, l1=0)
        if self.glue == "elastic":
            ld.W = self._glue_energy(u.th, s0, t)
            ld.l1 = -ca.jacobian(ld.W, u.th) if not u.rigid else 0
        return ld

    def _balances(self, b, rd, u, kin, ld, gm_, M_s, k_ref):
        """(I.10)-(I.13): the total force and moment about r^-, the glue's balance about the chord
        (unless rigid), and the constitutive equations (2.20) + the tension laws."""
        gm, gp, L0m = gm_.dS_minus, gm_.dS_plus, self.L0m
        total_balance(b, L0m, u.am * gm * (kin.R @ ca.DM([0, 0, 1])), K.quat_rate(u.qt, kin.q), u.N, ld.Fd, ld.Ld)
        if not u.rigid:
            glue_balance(b, L0m, u.om, kin.q, kin.m_p, u.ap * gp * ca.dot(kin.nplus, kin.cminus), ld.l1, u.Q, M_s)
        constitutive_equations(b, kin.Ab, kin.Nb, kin.m_m, kin.m_p, rd.a, u.n2, u.n3, kin.nplus, kin.e3p, rd.law,
                               u.am, u.ap, M_s, k_ref)

    def _declare_energy(self, b, outs, u, ld, M_s):
        """The total potential energy, once (per unit sigma = L0- per unit s0): both sub-rods'
        elastic energy, the glue potential psi(theta) and the potential of the dead distributed
        force on the minus rod, -F . r^-; end forces add -F . r^- at their ends (_boundary).
        Dead couples (end moments, distributed moments) are not conservative in 3D (their work
        depends on the path of the rotation) and have no potential: excluded, and said so."""
        d, L0m = self.data, self.L0m
        b.energy("rods", L0m * outs["energy_density"])
        b.energy("glue", L0m * ld.W if self.glue == "elastic" else ca.SX(0))
        b.energy("loads", -L0m * ca.dot(ld.Fd, u.r) if ld.Fd is not None else ca.SX(0))
        self.nonconservative = (["loads.moment"] if ld.Ld is not None else []) + [
            f"boundary.{e}.moment" for e in ("start", "end")
            if d["boundary"].get(e) and np.any(nominal(d["boundary"][e].get("moment")) or 0)]  # rings: no ends
        kin = [n for n, _ in b.x if n[0] in "rq" or n == "theta"] + [n for n, _ in b.z if n in
                                                                      ("q1", "omega", "alpha_minus", "alpha_plus")]
        b.configuration(kin, energy_scale=M_s)   # energy ~ EI u^2 L ~ EI / L0 = M_s

    def _effects(self, rigid, ld) -> "SpatialEffects":
        bnd = self.data["boundary"]
        return SpatialEffects(rigid_glue=rigid, inextensible_minus=self.inext["minus"],
                              inextensible_plus=self.inext["plus"], distributed_force=ld.Fd is not None,
                              distributed_moment=ld.Ld is not None, elastic_glue=self.glue == "elastic",
                              frame_start=self.closed or E.holds_frame(bnd["start"]) or self.free_free,
                              frame_end=not self.closed and E.holds_frame(bnd["end"]),
                              closed_ring=self.closed,
                              rotation_gauge=self.gauge_axis is not None,
                              slide=any(bnd[e] and bnd[e].get("slide") for e in ("start", "end") if not bnd["closed"]))

    def _set_scales(self, law, stiff, a):
        """k_ref (stretch), M_s = EI / L0- (moment ~ EI u, u ~ 1/L: consistent in units, issue 6)
        and F_s (force: EI / (L0- a), or the largest end force), at mid-rod."""
        d, L0m = self.data, self.L0m
        EI = ca.mmax(ca.vertcat(*[self.mid(ca.mmax(stiff[k])) for k in stiff]))
        av = self._a_mid = self.mid(a)  # the guess's theta reads it at its values (guess)
        ks = [self.mid(l.stiffness) for l in law.values() if l]
        M_s, F_s = EI / L0m, EI / (L0m * av)  # moment ~ EI u, u ~ 1/L: consistent in units (issue 6)
        k_ref = ca.mmax(ca.vertcat(*ks)) if ks else F_s
        for e in () if self.closed else ("start", "end"):
            bc = d["boundary"][e]
            if bc.get("force") is not None:
                F_s = ca.fmax(F_s, self.mid(ca.mmax(ca.fabs(ca.vertcat(*self.val(bc["force"]))))))
            if bc.get("slide"):
                F_s = ca.fmax(F_s, self.mid(self.val(bc["slide"]["force"])))
        return tuple(self.scale(n, e) for n, e in (("k_ref", k_ref), ("M_s", M_s), ("F_s", F_s)))

    def _glue_energy(self, th, s0, t):
        g = self.data["attachment"]["glue"]
        if g.get("potential") is not None:
            return ca.SX(g["potential"].casadi(theta=th, s0=s0, **self.env))
        return 0.5 * self.val(g["stiffness"]) * th**2

    def _boundary(self, b, A0, B0, L0m, F_s, M_s, rigid):
        """Per end (models/spatial_ends.py): a held position (3 rows) or an applied force (3), a
        held frame (4 rows at the start, 3 at the end: the quaternion's sign is free) or an applied
        moment (3; the norm of the quaternion is fixed at the start when its frame is not); Q = 0
        at both ends (the plus rod carries no moment about the chord at an end) unless the glue
        is rigid, or theta = 0 where the end says `glue: held` (spatial_ends.holds_glue). One free
        rotation (two pins, or a pin and an end force, without distributed loads) trades the end
        moment's row about its axis for a gauge. Free-free: the start fixes the rigid motion."""
        ends = self.data["boundary"]
        if self.closed:
            self.gauge_axis = None
            return self._ring(b, A0, B0, L0m, rigid)
        axis = None if self.free_free else E.rotation_gauge(ends, bool(self.data.get("loads")))
        q0 = ca.vertcat(*[A0[f"q{n}"] for n in "wxyz"])
        for end, X, sgn in (("start", A0, -1.0), ("end", B0, 1.0)):
            bc = ends[end]
            vec = lambda p, v, sc, what: [b.boundary(f"{end}.{what}.{n}", X[f"{p}{n}"] - v[i], sc)
                                          for i, n in enumerate("xyz")]
            q = ca.vertcat(*[X[f"q{n}"] for n in "wxyz"])
            gauge = self.free_free and end == "start"
            if E.holds_position(bc) or gauge:
                pos = bc.get("position")  # not None at a held end (_check_ends)
                p = ca.DM.zeros(3) if pos is None else ca.vertcat(*self.val(pos))
                sl = bc.get("slide")
                if sl:  # held across the axis, the force given along it (N(L) = F, N(0) = -F)
                    ax, t1, t2 = _basis(nominal(sl["axis"]))
                    b.boundary(f"{end}.position.t1", ca.dot(X_vec(X, "r") - p, t1), L0m)
                    b.boundary(f"{end}.position.t2", ca.dot(X_vec(X, "r") - p, t2), L0m)
                    b.boundary(f"{end}.slide.force",
                               ca.dot(X_vec(X, "N"), ca.DM(ax)) - sgn * self.val(sl["force"]), F_s)
                    b.energy_terminal("loads", -self.val(sl["force"]) * ca.dot(X_vec(X, "r"), ca.DM(ax)))
                else:
                    vec("r", p, L0m, "position")
            elif not self.free_free:  # N(L) = F, N(0) = -F: the force applied ON the birod
                F = ca.vertcat(*self.val(bc.get("force") or [0.0, 0.0, 0.0]))
                vec("N", sgn * F, F_s, "force")
                b.energy_terminal("loads", -sum(F[i] * X[f"r{n}"] for i, n in enumerate("xyz")))  # -F . r
            if (E.holds_frame(bc) and (bc.get("frame") or {}).get("hinge") is not None) and not gauge:
                self._hinge(b, end, X, q, bc, sgn, M_s)
            elif E.holds_frame(bc) or gauge:
                fr = bc.get("frame")
                qt = E.frame_quaternion(fr, self.val(fr["twist"]) if fr else 0.0)
                if end == "start":
                    for i, n in enumerate("wxyz"):
                        b.boundary(f"start.frame.{n}", q[i] - qt[i], 1.0)
                else:
                    res = E.frame_residual(q, qt)
                    for i, n in enumerate("xyz"):
                        b.boundary(f"end.frame.{n}", res[i], 1.0)
            elif not self.free_free:
                if end == "start":
                    b.boundary("start.frame.norm", ca.dot(q, q) - 1, 1.0)
                Mv = bc.get("moment")
                dA = X_vec(X, "A") - sgn * ca.vertcat(*self.val(Mv if Mv is not None else [0.0, 0.0, 0.0]))
                if end == "end" and axis is not None:  # the row about the free axis -> the gauge
                    n_, t1, t2 = _basis(axis)
                    b.boundary("end.moment.t1", ca.dot(dA, t1), M_s)
                    b.boundary("end.moment.t2", ca.dot(dA, t2), M_s)
                    b.boundary("rotation_gauge", ca.dot(ca.DM(n_), q0[1:4]), 1.0)
                else:
                    for i, n in enumerate("xyz"):
                        b.boundary(f"{end}.moment.{n}", dA[i], M_s)
            if gauge:  # free-free (unloaded): no end force or moment
                vec("N", np.zeros(3), F_s, "force")
                vec("A", np.zeros(3), M_s, "moment")
            if not rigid and E.holds_glue(bc):  # both sub-rods' sections gripped: theta = 0, Q the reaction
                b.boundary(f"{end}.theta", X["theta"], 1.0)
            elif not rigid:
                b.boundary(f"{end}.Q", X["Q"], M_s)
        self.gauge_axis = axis

    def _ring(self, b, A0, B0, L0m, rigid):
        """Closed birod (boundary: closed): the gauge r^-(0) = 0, E^-(0) = identity (7 rows) and the
        closure r^-(L) = r^-(0), E^-(L) = E^-(0) (3 rows: the quaternion's sign is free -- it flips with
        each full turn of the frame), theta(L) = theta(0), Q(L) = Q(0): both sub-rods closed, r^+ = r^- +
        a d1. N and A need no rows: without loads N' = 0 and A(L) - A(0) = -(r(L) - r(0)) x N = 0."""
        for i, n in enumerate("xyz"):
            b.boundary(f"ring.start.position.{n}", A0[f"r{n}"], L0m)
        for n in "wxyz":
            b.boundary(f"ring.start.frame.{n}", A0[f"q{n}"] - (1.0 if n == "w" else 0.0), 1.0)
        for n in "xyz":
            b.boundary(f"ring.position.{n}", B0[f"r{n}"] - A0[f"r{n}"], L0m)
        qL = ca.vertcat(*[B0[f"q{n}"] for n in "wxyz"])
        res = E.frame_residual(qL, ca.DM([1.0, 0.0, 0.0, 0.0]))
        for i, n in enumerate("xyz"):
            b.boundary(f"ring.frame.{n}", res[i], 1.0)
        if not rigid:
            b.boundary("ring.theta", B0["theta"] - A0["theta"], 1.0)
            b.boundary("ring.Q", B0["Q"] - A0["Q"], self._scales_M)

    def bvp(self):
        # SuperLU from the first Newton step: csparse's pivoting fails the step test on these
        # Jacobians (relative residual 3e-4 .. 0.5 at N = 200 .. 1,600), and SuperLU is as fast or
        # faster on them (benchmarks/results.md, table d); skipping the failed csparse try also
        # saves its factors' memory (3,200 intervals: peak 0.79 -> 0.65 GB)
        return dataclasses.replace(self.B.bvp(), lu="splu")

    def bending_stiffness(self) -> float:
        return self._scales_[2] * self.L0m   # EI (the moment scale is EI / L0-)

    def guess(self, values=None) -> Guess:
        """At parameter values `values` (name -> value; default the scene's): a straight,
        stress-free start, theta = 0: the frame E^- interpolated from the start's held frame (or
        the identity) to the end's (spatial_ends.slerp_guess: a uniform twist for a twisted
        clamp), r^- along the start's tangent, or straight between two held positions."""
        b, L0m, ends = self.B, self.L0m, self.data["boundary"]
        if self.closed:
            return self._ring_guess()
        fr = {e: ends[e].get("frame") if E.holds_frame(ends[e]) else None for e in ("start", "end")}
        qr = {e: E.frame_rotation(fr[e]) for e in fr}
        tw = {e: float(nominal(fr[e]["twist"], values)) if fr[e] else 0.0 for e in fr}
        if not E.holds_frame(ends["end"]):
            qr["end"], tw["end"] = qr["start"], tw["start"]
        p0 = np.zeros(3)
        if E.holds_position(ends["start"]) and ends["start"].get("position") is not None:
            p0 = np.asarray(nominal(ends["start"]["position"], values), float)
        pL = ends["end"].get("position") if E.holds_position(ends["end"]) else None
        t0 = np.asarray(ca.DM(K.quat_rotation(ca.DM(qr["start"])))) @ [0, 0, 1.0]  # twist keeps e3
        dr = (np.asarray(nominal(pL, values), float) - p0) if pL is not None and not self.free_free else L0m * t0
        Q = lambda s: E.slerp_guess(qr["start"], qr["end"], tw["start"], tw["end"], np.atleast_1d(s))
        xs = {f"r{c}": (lambda i: lambda s: p0[i] + dr[i] * s)(i) for i, c in enumerate("xyz")}
        xs.update({f"q{c}": (lambda i: lambda s: Q(s)[i])(i) for i, c in enumerate("wxyz")})
        if E.holds_frame(ends["end"]) and self.glue != "rigid":  # the plus rod's tilt of a uniform twist:
            a = self.at_values(self._a_mid, values)
            sin_th = -a * (tw["end"] - tw["start"]) / L0m  # q3 = -sin(theta)/a (I.2), g = 1
            xs["theta"] = lambda s: np.arcsin(np.clip(sin_th, -0.9, 0.9)) + 0 * s
        zs = {"alpha_minus": lambda s: np.ones_like(s), "alpha_plus": lambda s: np.ones_like(s)}
        xn, zn = [n for n, _ in b.x], [n for n, _ in b.z]
        zero = lambda s: np.zeros_like(s)
        return Guess(x=lambda s: np.vstack([xs.get(n, zero)(s) for n in xn]),
                     z=lambda s: np.vstack([zs.get(n, zero)(s) for n in zn]), w=0.0)

    def _ring_guess(self) -> Guess:
        """A circle of length L0- in the plane of the rods (x-z), turning n = boundary.closed.turns
        times about +y (planar angle phi = 2 pi n s, as the planar model's theta), the chord turning
        k = boundary.closed.twists times about the tangent: q = q_y(phi) (x) q_z(2 pi k s)."""
        b, L0m, ring = self.B, self.L0m, self.data["boundary"]
        n, k = int(ring["turns"]), int(ring["twists"])
        R = L0m / (2 * np.pi * n)
        phi = lambda s: 2 * np.pi * n * s
        xs = {"rx": lambda s: R * (1 - np.cos(phi(s))), "rz": lambda s: R * np.sin(phi(s)),
              "qw": lambda s: np.cos(phi(s) / 2) * np.cos(np.pi * k * s),
              "qx": lambda s: np.sin(phi(s) / 2) * np.sin(np.pi * k * s),
              "qy": lambda s: np.sin(phi(s) / 2) * np.cos(np.pi * k * s),
              "qz": lambda s: np.cos(phi(s) / 2) * np.sin(np.pi * k * s)}
        zs = {"alpha_minus": lambda s: np.ones_like(s), "alpha_plus": lambda s: np.ones_like(s),
              "q1": lambda s: 0 * s}
        xn, zn = [m for m, _ in b.x], [m for m, _ in b.z]
        zero = lambda s: np.zeros_like(s)
        return Guess(x=lambda s: np.vstack([xs.get(m, zero)(np.asarray(s, float)) for m in xn]),
                     z=lambda s: np.vstack([zs.get(m, zero)(np.asarray(s, float)) for m in zn]), w=0.0)

    def probes(self) -> tuple:
        return (output_probe(self, "summary", SUMMARY_SIGMA, SUMMARY_OUTPUTS),)

    def summary(self, result) -> dict:
        out = probed_outputs(self, result, "summary", SUMMARY_SIGMA, SUMMARY_OUTPUTS)
        th = out["theta"]
        summ = {"theta": {"min": float(th.min()), "max": float(th.max()), "mean": float(th.mean())},
                **energy_summary(result),  # elastic_energy (rods + glue), total_energy, components
                "end_position_minus": [float(out[f"{c}_minus"][-1]) for c in "xyz"],
                "end_force": [float(out[f"N{c}"][-1]) for c in "xyz"],    # N(L): the force on the birod at S = L
                "end_moment": [float(out[f"A{c}"][-1]) for c in "xyz"],   # A(L): its moment about r^-(L)
                "max_quat_norm_error": float(np.abs(out["quat_norm"] - 1).max())}
        if self.nonconservative:
            summ["load_potential_excludes"] = list(self.nonconservative)
        if np.ptp(th) < 1e-6 * max(1.0, abs(th.mean())) and abs(th.mean()) > 1e-9:
            kap, tau = float(np.mean(out["curvature_minus"])), float(np.mean(out["torsion_minus"]))
            rad = kap / (kap**2 + tau**2)
            summ["helix_minus"] = {"curvature": kap, "torsion": tau, "radius": rad,
                                   "pitch": 2 * np.pi * abs(tau) / (kap**2 + tau**2),
                                   "handedness": "right" if tau > 0 else "left"}
        return summ


SUMMARY_SIGMA = np.linspace(0.0, 1.0, 401)  # where summary() reads them (a probe: colloc.evaluation)
SUMMARY_SIGMA.setflags(write=False)
SUMMARY_OUTPUTS = ("theta", "x_minus", "y_minus", "z_minus", "Nx", "Ny", "Nz", "Ax", "Ay", "Az", "quat_norm",
                   "curvature_minus", "torsion_minus")  # what summary() reads


def X_vec(X, p):
    """The end values of a 3-vector state (p = 'r', 'N', 'A')."""
    return ca.vertcat(*[X[f"{p}{n}"] for n in "xyz"])


def _basis(axis):
    """Unit n along axis and two unit vectors t1, t2 completing a right-handed basis."""
    n = np.asarray(axis, float) / np.linalg.norm(axis)
    t1 = np.cross(n, np.eye(3)[int(np.argmin(np.abs(n)))])
    t1 /= np.linalg.norm(t1)
    return n, ca.DM(t1), ca.DM(np.cross(n, t1))


# -- the paper's steps as functions (symbols in, symbols out; `b` declares equations) ------------
def sub_rod_kinematics(q1, th, om, am, ap, gm, gp, a, phi, dphi, stiff, uhat):
    """Darboux vector q of {c1, c+, c-} (App. I), both sub-rods' Darboux components u^+- in their
    director frames (polar angles phi^+-, per unit reference length) and their moments (2.20)
    m^+- = K^+- (u^+- - uhat^+-), in E^- components: (q, u^-, u^+, m^-, m^+)."""
    q = K.darboux_E(q1, th, am, ap, gm, gp, a)
    um = K.rod_components_minus(q - dphi["minus"] * ca.DM([0, 0, 1]), phi["minus"]) / gm
    qp_plus = K.to_plus_frame(q + om * ca.DM([1, 0, 0]), th)
    up = K.rod_components_plus(qp_plus - dphi["plus"] * ca.DM([0, 0, 1]), phi["plus"]) / gp
    m_m = K.rod_vector_minus(stiff["minus"] * (um - uhat["minus"]), phi["minus"])  # E^- comps
    m_p = K.from_plus_frame(K.rod_vector_plus(stiff["plus"] * (up - uhat["plus"]), phi["plus"]), th)
    return q, um, up, m_m, m_p


def total_balance(b, L0m, rp, dq, N, Fd, Ld):
    """On sigma (d/dsigma = L0- d/ds0): (r^-)' = rp, the quaternion's rate dq, N' + F = 0 (3.28)
    and A' + (r^-)' x N + L = 0 (I.13) with F, L per unit s0 (None: no load)."""
    for i, n in enumerate("xyz"):
        b.ode(f"r{n}", L0m * rp[i])
    for i, n in enumerate("wxyz"):
        b.ode(f"q{n}", L0m * dq[i])
    for i, n in enumerate("xyz"):
        b.ode(f"N{n}", ca.SX(-L0m * Fd[i]) if Fd is not None else ca.SX(0))
    dA = -ca.cross(rp, N) - (Ld if Ld is not None else 0)
    for i, n in enumerate("xyz"):
        b.ode(f"A{n}", L0m * dA[i])


def glue_balance(b, L0m, om, q, m_p, work, l1, Q, M_s):
    """theta' = omega and the plus rod's moment balance (3.25) projected on d1 (Q = m^+ . e1):
    Q' = m^+ . (q x e1) - alpha^+ g^+ n^+ . c^- - l1, with `work` = alpha^+ g^+ n^+ . c^-."""
    b.ode("theta", L0m * om)
    qxe1 = ca.vertcat(0, q[2], -q[1])
    b.ode("Q", L0m * (ca.dot(m_p, qxe1) - work - l1))
    b.equation(Q - m_p[0], M_s)


def constitutive_equations(b, Ab, Nb, m_m, m_p, a, n2, n3, nplus, e3p, law, am, ap, M_s, k_ref):
    """A_b = m^- + m^+ + a e1 x n^+ (3 rows, E^- components) and the tensions (2.19)
    n^+ . e3^+ = k^+(alpha^+), (N_b - n^+) . e3 = k^-(alpha^-) of the extensible rods."""
    rhs = m_m + m_p + a * ca.vertcat(0, -n3, n2)  # a e1 x n^+
    for i in range(3):
        b.equation(Ab[i] - rhs[i], M_s)
    if law["plus"] is not None:
        b.equation(ca.dot(nplus, e3p) - law["plus"].n3(ap), k_ref)
    if law["minus"] is not None:
        b.equation(Nb[2] - n3 - law["minus"].n3(am), k_ref)


# -- the plug-in declaration (models/registry.py) ---------------------------------------------------
def _check_ends(data, fail):
    """The end conditions _boundary can pose (models/spatial_ends.py): every rigid motion fixed
    exactly once. Loads need a held end; a held position fixes the translations, a held frame the
    rotations; without a held frame, two held positions (distinct) or one and an end force (nonzero)
    leave one rotation free, fixed by the gauge when there are no distributed loads -- then the end
    moments must balance about its axis; a held position at S = L needs its value."""
    ends = data["boundary"]
    loads = bool(data.get("loads"))
    if ends["closed"]:
        if loads:
            fail("loads", "no distributed loads on a closed ring",
                 "loads (a free closed birod has no equilibrium under unbalanced loads)")
        if ends["turns"] == "auto":
            fail("boundary.closed.turns", "a nonzero integer for model 'spatial' ('auto' is planar only)", "'auto'")
        return
    free_free = all(ends[e]["kind"] == "free" for e in ("start", "end"))
    if free_free and (loads or any(np.any(nominal(ends[e]["force"])) or np.any(nominal(ends[e]["moment"]))
                                   for e in ("start", "end"))):
        fail("boundary", "a held end (clamped or pinned) when loads are applied",
             "free ends with loads: a free birod has no equilibrium under unbalanced loads")
    if free_free:
        return
    pos = {e: E.holds_position(ends[e]) for e in ("start", "end")}
    frame = {e: E.holds_frame(ends[e]) for e in ("start", "end")}
    if pos["end"] and ends["end"].get("position") is None:
        fail("boundary.end.position", "a position [x, y, z] for a held end",
             "null (the reference position of the end is not known a priori)")
    if not any(pos.values()):
        fail("boundary", "at least one held end (clamped, pinned or a position)",
             "forces at both ends: the rigid translation of the birod is undetermined")
    slides = [e for e in ("start", "end") if ends[e].get("slide")]
    if slides and not any(frame.values()):
        fail(f"boundary.{slides[0]}.slide", "a sliding end with a held frame at one end (clamped, rotation, "
             "tangent/chord or twist)", "no held frame: the rotations of a sliding birod are not fixed")
    if slides and not all(pos.values()):
        fail(f"boundary.{slides[0]}.slide", "a held position at the other end",
             "a force: the translation along the slide axis is undetermined")
    if any(frame.values()) or loads:
        return
    axis = E.rotation_gauge(ends, loads)
    L = float(data["rods"]["minus"]["length"])
    if np.linalg.norm(axis) <= 1e-12 * (L if all(pos.values()) else 1.0):
        if all(pos.values()):
            fail("boundary.end.position", "a position away from the start's (two pins at one point leave "
                 "every rotation free)", f"{nominal(ends['end']['position'])}, the start's position")
        loaded = "end" if pos["start"] else "start"
        fail(f"boundary.{loaded}", "a clamp (a held frame: clamped, rotation, tangent/chord or twist) at one end, "
             "a second held position or a nonzero end force",
             "one held position and no force: every rotation about it is undetermined")
    n = axis / np.linalg.norm(axis)
    Msum = sum(np.asarray(nominal(ends[e]["moment"]), float) for e in ("start", "end"))
    scale = max([1e-300] + [float(np.abs(nominal(ends[e]["moment"])).max()) for e in ("start", "end")])
    if abs(Msum @ n) > 1e-12 * max(scale, 1.0):
        fail("boundary.end.moment", f"end moments balancing about the free axis {np.round(n, 12).tolist()} "
             "(sum of both ends' moments . axis = 0)",
             f"{Msum @ n:.6g}: a birod with no held frame cannot resist a moment about that axis")


def _check_branches(scene, model):
    """solve.branches: all only for the birods the enumeration covers (Sec. 7), with a key path."""
    if scene.data["solve"]["branches"] != "all":
        return
    try:
        homogeneous.check_enumerable(model)
    except homogeneous.BranchesUnsupported as exc:  # outside Sec. 7's assumptions: say which key
        raise scene.error(exc.keypath, exc.expected, exc.found,
                          hint="solve.branches: all covers these birods only; use solve.branches: one") from None
    except ValueError as exc:
        raise scene.error("solve.branches", "'one' unless the birod is homogeneous, inextensible, unloaded with "
                          "free ends and a free or elastic glue", f"'all' ({exc})") from None


def spatial_outputs(rd, u, kin, ld, gm_, s0) -> dict:
    """Named outputs: both sub-rods' centrelines (r^+ = r^- + a e1), strains, moments, stresses,
    the glue moment, and the elastic energy per unit s0: sum over rods of g^+- (bending/twist
    (2.20) + tension energy)."""
    gm, gp = gm_.dS_minus, gm_.dS_plus
    r, q, um, up, uhat, stiff = u.r, kin.q, kin.um, kin.up, rd.uhat, rd.stiff
    e1g = kin.R @ ca.DM([1, 0, 0])
    rplus = r + rd.a * e1g
    energy = 0.5 * ca.dot(stiff["minus"] * (um - uhat["minus"]), um - uhat["minus"]) * gm + \
        0.5 * ca.dot(stiff["plus"] * (up - uhat["plus"]), up - uhat["plus"]) * gp
    for k, al, gk in (("minus", u.am, gm), ("plus", u.ap, gp)):
        if rd.law[k] is not None:
            energy += gk * tension_energy(rd.law[k], al)
    N, A = u.N, u.A
    return {"s0": s0, "theta": u.th, "omega": u.om, "U": u.q1 + u.om / 2, "q1": u.q1, "q2": q[1], "q3": q[2],
            "alpha_minus": u.am, "alpha_plus": u.ap, "x_minus": r[0], "y_minus": r[1], "z_minus": r[2],
            "x_plus": rplus[0], "y_plus": rplus[1], "z_plus": rplus[2],
            "e1_x": e1g[0], "e1_y": e1g[1], "e1_z": e1g[2],
            "u1_minus": um[0], "u2_minus": um[1], "u3_minus": um[2],
            "u1_plus": up[0], "u2_plus": up[1], "u3_plus": up[2],
            "m1_minus": kin.m_m[0], "m1_plus": kin.m_p[0], "n3_plus": ca.dot(kin.nplus, kin.e3p),
            "n3_minus": kin.Nb[2] - u.n3,  # the minus rod's tension (a reaction if it is inextensible)
            "Nx": N[0], "Ny": N[1], "Nz": N[2], "Ax": A[0], "Ay": A[1], "Az": A[2],
            "l1": ca.SX(ld.l1), "energy_density": energy, "quat_norm": ca.dot(u.qt, u.qt),
            "curvature_minus": ca.sqrt(q[0] ** 2 + q[1] ** 2) / (u.am * gm), "torsion_minus": q[2] / (u.am * gm)}


SPEC = ModelSpec(
    name="spatial", paper="Secs. 6-7", model=SpatialModel,
    schema=SchemaRules(
        dim=3, moment_dim=3, unused=("boundary.*.angle", "rods.*.stiffness.coupling"),
        needed=("attachment", "attachment.distance"),
        stiffness_needed=(("stretch", True), ("bend", False), ("twist", False)),
        stiffness_keys=("stretch", "bend", "bend2", "twist"), section_moments={"bend": "I1", "bend2": "I2"},
        end_kinds=held_end_kinds(3, 3, "frame"), end_frame=True, closed_ring=True,
        attachment_defaults={"centreline": 0.5}),
    checks=(_check_ends,), built_checks=(_check_branches,),
    figures=("shape3d", "theta"), frame="shape3d",
    branches=Branches(check=homogeneous.check_enumerable, enumerate=homogeneous.enumerate_branches,
                      classify=homogeneous.classify_potential, potential=homogeneous.potential),
    centrelines={"birod": ("x_minus", "y_minus", "z_minus"), "minus": ("x_minus", "y_minus", "z_minus"),
                 "plus": ("x_plus", "y_plus", "z_plus")},
    kinetics=Kinetics(rates=spatial_rates, positions=("rx", "ry", "rz"),
                      requires={"theta": "vibration modes of a spatial birod need an elastic or free glue (a rigid "
                                         "glue's prescribed theta is not a state)"}),
    sweep_quantity="theta.max", templates=("helix", "cantilever"),
    balance=balance_check,
    # the states the reflection y -> -y negates, the frame conjugated by it (q -> (qw, -qx, qy, -qz)) and
    # the glue's angle reversed (theta -> -theta: Fig. 15's right- and left-handed helices): a mirror image
    # of a root of a symmetric scene is a root (strategy/deflation.py; checked at each root, never assumed)
    mirror_odd=frozenset({"ry", "qx", "qz", "Ny", "Ax", "Az", "theta", "Q", "omega", "q1", "n2_plus"}))

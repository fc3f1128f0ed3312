"""Homogeneous 3D birods (paper Sec. 7): the potential V(theta), hill/M classification, and every
unloaded branch for a given length, each solved by collocation.

The reduced Lagrangian per unit s0 is L(theta, omega) = min_U e(theta, omega, U), e the sub-rods'
energy density of the spatial model (physics written once: the model's own expression); e is
quadratic in U, so one exact Newton step in q1 = U - omega/2 eliminates it. Unloaded equilibria
solve (L_omega)' = L_theta with L_omega = 0 at free ends (7.1); V = -L(theta, 0) up to a constant.
  helices    extrema of V (theta constant; theta = 0 is the planar branch)
  k-oscillating  solutions about a minimum of V: small oscillations have wavenumber
             kappa = sqrt(-L_thth / L_omom), so a length L0 admits k = 1..floor(kappa L0 / pi) of
             them; each is seeded with the amplitude whose half period is L0/k (first integral
             H = omega L_omega - L, (7.2)) and converged by collocation.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..roots import bracketed_root, tanh_sinh

__all__ = ["Branch", "BranchesUnsupported", "check_enumerable", "energy_per_s0", "reduced_lagrangian", "potential",
           "classify_potential", "enumerate_branches", "GROUND_KINDS"]
log = logging.getLogger(__name__)
GROUND_KINDS = ("planar", "helix")  # the kinds of the k = 0 branch (no oscillation; Sec. 7.3)


class BranchesUnsupported(ValueError):
    """A scene outside what the enumeration assumes; keypath, expected, found for a SceneError."""

    def __init__(self, keypath: str, expected: str, found: str):
        super().__init__(f"{keypath}: expected {expected}, found {found}")
        self.keypath, self.expected, self.found = keypath, expected, found


@dataclass
class Branch:
    kind: str  # planar | helix | oscillating
    k: int  # number of half oscillations (0 for constant theta)
    theta_min: float
    theta_max: float
    energy: float
    handedness: str  # left | right | planar | mixed
    result: object = None
    status: str = ""

    @property
    def index(self):
        """The stability index of the branch's equilibrium (birod_ocp.stability), None if not assessed."""
        st = getattr(self.result, "stability", None) if self.result is not None else None
        return None if not st else st.get("index")

    def row(self) -> dict:
        return {"branch": self.kind if not self.k else f"{self.k}-oscillating", "k": self.k,
                "theta_min": self.theta_min, "theta_max": self.theta_max, "energy": self.energy,
                "handedness": self.handedness, "index": self.index, "status": self.status}


def energy_per_s0(model) -> ca.SX:
    """The model's stored energy per unit s0 (sub-rods + glue potential), the integrand of its
    one energy functional (BVP.energy, per unit sigma) divided by L0-: symbolic in the unknowns."""
    b = model.B
    return (b.energies["rods"] + b.energies["glue"]) / model.L0m


def reduced_lagrangian(model) -> ca.Function:
    """(theta, omega) -> (L, L_theta, L_omega, L_thth, L_omom); requires homogeneous, inextensible
    sub-rods and free or elastic glue (theta and omega unknowns, no alpha unknowns)."""
    b = model.B
    names = {n: v for n, v in b.x + b.z}
    if "theta" not in names or "alpha_minus" in names or "alpha_plus" in names:
        raise ValueError("branch enumeration needs inextensible sub-rods and a free or elastic glue")
    e = energy_per_s0(model)
    if ca.depends_on(e, b.s) or (b.p and ca.depends_on(e, ca.vertcat(*[p for _, p in b.p]))):
        e = model._fix_p(e)
        if ca.depends_on(e, b.s):
            raise ValueError("branch enumeration needs homogeneous sub-rods (nothing varying along s0)")
    th, om, q1 = names["theta"], names["omega"], names["q1"]
    e_q, e_qq = ca.jacobian(e, q1), ca.hessian(e, q1)[0]
    q1_star = -ca.substitute(e_q, q1, 0) / ca.substitute(e_qq, q1, 0)  # exact: e is quadratic in q1
    L = ca.substitute(e, q1, q1_star)
    others = [v for n, v in b.x + b.z if n not in ("theta", "omega", "q1")]
    L = ca.substitute(L, ca.vertcat(*others), ca.DM.zeros(len(others))) if others else L
    return ca.Function("L", [th, om], [L, ca.jacobian(L, th), ca.jacobian(L, om), ca.hessian(L, th)[0],
                                        ca.hessian(L, om)[0]], ["theta", "omega"],
                       ["L", "L_th", "L_om", "L_thth", "L_omom"])


def potential(model, thetas) -> np.ndarray:
    """V(theta) = -L(theta, 0) - min, on an array of angles."""
    Lf = reduced_lagrangian(model)
    V = -np.array(Lf.map(len(thetas))(np.asarray(thetas, float), 0.0)[0]).ravel()
    return V - V.min()


def _extrema(Lf, lo=-np.pi + 1e-3, hi=np.pi - 1e-3, n=2001):
    th = np.linspace(lo, hi, n)
    d = np.array(Lf.map(n)(th, 0.0)[1]).ravel()
    f = lambda x: float(Lf(x, 0.0)[1])
    roots = []
    for i in range(n - 1):
        if d[i] == 0:
            roots.append(th[i])
        elif d[i] * d[i + 1] < 0:
            roots.append(bracketed_root(f, th[i], th[i + 1], xtol=1e-14))
    roots = sorted(set(roots) | set(_hidden_pairs(Lf, f, th, d, roots)))
    out = []
    for r in roots:
        Lthth = float(Lf(r, 0.0)[3])
        out.append((r, "min" if Lthth < 0 else "max"))  # V = -L: V'' = -L_thth
    return out


def _hidden_pairs(Lf, f, th, d, roots) -> list:
    """Extrema that leave no sign change of L_theta on the grid: next to a pitchfork (the helices
    born at theta = 0 on the hill/M boundary (7.8)-(7.9)) a pair lies closer to a found root r
    than the grid spacing. Beside a simple root, L_theta has the sign of L_thth(r) (theta - r);
    where the neighbouring grid value has the other sign, L_theta changes sign again in between,
    and that root is located (its mirror on the other side alike). Without this the count of
    extrema changed about A h^2 / 2 ~ 5e-6 A (h the grid spacing) away from V''(0) = 0."""
    extra = []
    for r in roots:
        c = float(Lf(r, 0.0)[3])
        if c == 0:
            continue
        for side in (1, -1):
            j = np.searchsorted(th, r, side="right") if side > 0 else np.searchsorted(th, r, side="left") - 1
            if not 0 <= j < th.size or d[j] == 0 or np.sign(d[j]) == np.sign(c) * side:
                continue
            gap = abs(th[j] - r)
            eta = 1e-3 * gap
            while eta > 1e-15 * max(1.0, abs(r)) and np.sign(f(r + side * eta)) != np.sign(c) * side:
                eta *= 1e-3
            x = r + side * eta
            if np.sign(f(x)) == np.sign(c) * side and f(x) * d[j] < 0:
                a, b = sorted((x, th[j]))
                extra.append(bracketed_root(f, a, b, xtol=1e-14))
    return extra


def classify_potential(model) -> dict:
    """Extrema of V in (-pi, pi) and the shape of V about theta = 0: 'hill' (one maximum in
    (-pi/2, pi/2)) or 'M' (two maxima around a minimum), the criterion (7.8)."""
    ex = _extrema(reduced_lagrangian(model))
    central = [(t, k) for t, k in ex if abs(t) < np.pi / 2]
    shape = "hill" if len(central) == 1 and central[0][1] == "max" else (
        "M" if [k for _, k in central] == ["max", "min", "max"] else "other")
    return {"extrema": [{"theta": float(t), "V": kind} for t, kind in ex], "shape": shape}


def _half_period(Lf, th_m, amp):
    """Half period of the oscillation about th_m with turning point th_m + amp (symmetric V),
    from the first integral: omega(theta) = sqrt(2 (L0(theta) - L0(turning)) / L_omom), with
    theta = th_m + amp sin(phi) (tanh-sinh quadrature: the integrand has a log singularity at the
    ends as the amplitude approaches the separatrix)."""
    out_t = Lf(th_m + amp, 0.0)
    Lt, slope, curv = float(out_t[0]), float(out_t[1]), float(out_t[3])

    def integrand(phi):
        th = th_m + amp * np.sin(phi)
        out = Lf(th, 0.0)
        dL = float(out[0]) - Lt
        if dL < 1e-6 * (1.0 + abs(Lt)):  # next to a turning point: the Taylor series of L0 there,
            # with |theta - theta_t| = amp (1 - sin|phi|) = 2 amp sin^2((pi/2 - |phi|)/2) (no cancellation)
            d = 2 * amp * np.sin(0.5 * (np.pi / 2 - abs(phi))) ** 2
            dL = abs(slope) * d + 0.5 * curv * d * d
        return amp * np.cos(phi) / np.sqrt(2 * max(dL, 1e-300) / float(out[4]))

    val = tanh_sinh(integrand, -np.pi / 2, np.pi / 2)
    return float(val)


_SYM_TH = np.linspace(0.05, np.pi - 0.05, 13)  # angles at which the assumptions are checked
_SYM_RTOL = 1e-9  # of the energy's scale: round-off of L is ~1e-15 of it; any real effect is larger


def _rod_with(model, *groups) -> str:
    """The first rod whose intrinsic curvature has a non-zero component in the first group that
    has one (for the key path of an error), else both rods."""
    for comps in groups:
        for side in ("minus", "plus"):
            ex = model.data["rods"][side]["intrinsic"]
            if any(not (ex[c].is_constant and ex[c].value == 0.0) for c in comps):
                return f"rods.{side}.intrinsic"
    return "rods.minus.intrinsic / rods.plus.intrinsic"


def check_enumerable(model):
    """Refuse what the enumeration (Sec. 7, (7.1)-(7.2) and the symmetric oscillations of
    _half_period) does not cover, with a key path; returns the reduced Lagrangian otherwise:
    inextensible homogeneous sub-rods, free or elastic glue (reduced_lagrangian); free, unloaded
    ends; constant polar angles; Uhat0 = 0 (theta' = 0 at the ends (6.56): L_omega(theta, 0) = 0);
    Uhat3 = 0 and an even glue potential (V even in theta (7.6), symmetric about its extrema)."""
    d = model.data
    ends = d["boundary"]
    if ends["closed"]:
        raise BranchesUnsupported("boundary", "free start and end (unloaded branches, Sec. 7)", "closed")
    kinds = [ends[e]["kind"] for e in ("start", "end")]
    if kinds != ["free", "free"]:
        raise BranchesUnsupported("boundary", "free start and end (unloaded branches, Sec. 7)",
                                  f"start {kinds[0]}, end {kinds[1]}")
    for side in ("minus", "plus"):
        phi = d["attachment"]["polar_angle"][side]
        if not phi.is_constant:
            raise BranchesUnsupported(f"attachment.polar_angle.{side}", "a constant polar angle (its "
                                      "derivative enters Uhat3 (6.45), making V asymmetric)", repr(phi.text))
    Lf = reduced_lagrangian(model)
    n = _SYM_TH.size
    both = np.concatenate([_SYM_TH, -_SYM_TH])
    L, _, L_om, _, L_omom = (np.array(v).ravel() for v in Lf.map(2 * n)(both, 0.0))
    U0 = np.abs(L_om / L_omom).max() * model.L0m  # the omega of zero momentum, times L0: Uhat0 L0
    if not U0 <= _SYM_RTOL:
        raise BranchesUnsupported(_rod_with(model, ("u1",), ("u2",)), "Uhat0 = a (g u^+ - u^-) . d1 = 0 (6.45): "
                                  "free ends then have theta' = 0 (6.56) and constant-theta helices exist",
                                  f"|Uhat0| L0 = {U0:.3g} in this birod's energy "
                                  "(intrinsic curvature about the chord d1)")
    scale = np.abs(L).max() + np.abs(L_omom).max() / model.L0m**2
    asym = max(np.abs(L[:n] - L[n:]).max(), np.abs(L_omom[:n] - L_omom[n:]).max() / model.L0m**2) / scale
    if not asym <= _SYM_RTOL:
        where = _rod_with(model, ("u3",)) if model.glue != "elastic" else "attachment.glue"
        raise BranchesUnsupported(where, "Uhat3 = 0 (no reference twist, (6.45)) and an even glue potential: "
                                  "V(theta) = V(-theta) (7.6), so oscillations are symmetric about a minimum",
                                  f"V(theta) - V(-theta) of relative size {asym:.3g}")
    return Lf


def enumerate_branches(problem, max_k: int = 50, progress=None) -> list[Branch]:
    """Every unloaded branch of a homogeneous free-free birod of the problem's length
    (refuses, BranchesUnsupported, what check_enumerable does not cover); progress(branch) is
    called after each branch (solved or not)."""
    model = problem.model
    Lf = check_enumerable(model)
    L0 = model.L0m
    ex = _extrema(Lf)
    guess0 = model.guess()  # w = 0.0 (the spatial model's guess)
    k_th = problem.bvp.x_names.index("theta")

    def seed(fn):
        return guess0.with_state(k_th, fn)

    branches = _Reported(progress)
    for th_e, kind in ex:  # every extremum of V: constant theta (helices; theta = 0: planar)
        res = problem.solve(guess=seed(lambda s, t=th_e: t + 0 * s))
        branches.append(_branch(problem, res, 0))
    maxima = sorted(t for t, k in ex if k == "max")
    for th_m, kind in ex:
        if kind != "min":
            continue
        Lthth, Lomom = (float(v) for v in Lf(th_m, 0.0)[3:5])
        kappa = np.sqrt(max(-Lthth / Lomom, 0.0))
        K = min(int(np.floor(kappa * L0 / np.pi)), max_k)
        left = max([t for t in maxima if t < th_m], default=th_m - np.pi)
        right = min([t for t in maxima if t > th_m], default=th_m + np.pi)
        amp_max = (1 - 1e-12) * min(th_m - left, right - th_m)
        for k in range(1, K + 1):
            target = L0 / k
            try:
                amp = bracketed_root(lambda A: _half_period(Lf, th_m, A) - target, 1e-4, amp_max, xtol=1e-10)
            except ValueError:  # the amplitude lies within ~1e-12 of the separatrix (T ~ -log distance)
                log.info("k = %d: no amplitude with half period %.4g", k, target)
                branches.append(Branch("oscillating", k, np.nan, np.nan, np.nan, "", None,
                                       "unresolved: its amplitude lies within 1e-12 of the separatrix "
                                       "(beyond double precision); shorten the birod or use fewer k"))
                continue
            # seeds: the IVP profile (right near the separatrix, where the solution dwells at the
            # maxima), then a cosine of the same amplitude; the first that converges to k wins
            for prof in (_profile(Lf, th_m, amp, L0), lambda s, A=amp, k=k: th_m + A * np.cos(k * np.pi * s)):
                res = problem.solve(guess=seed(prof))
                br = _branch(problem, res, k)
                if res.success and _crossings(problem, res, th_m) == k:
                    break
                if res.success:  # converged to another branch
                    br.status = f"converged to a {_crossings(problem, res, th_m)}-oscillating state"
                    br.result = None
            branches.append(br)
    return list(branches)


class _Reported(list):
    """A list that calls progress(item) on every append."""

    def __init__(self, progress):
        super().__init__()
        self.progress = progress

    def append(self, item):
        super().append(item)
        if self.progress is not None:
            self.progress(item)


def _profile(Lf, th_m, amp, L0):
    """theta(sigma) of the oscillation with turning point th_m + amp at s0 = 0, from the initial
    value problem of (7.1), C theta'' + C' theta'^2 / 2 = L0'(theta) (L = C omega^2/2 + L0), as a
    seed: near the separatrix the profile dwells at the maxima, far from a cosine."""
    y, w = ca.SX.sym("y"), ca.SX.sym("w")
    out = Lf(y, 0.0)
    C = out[4]
    dC = ca.jacobian(C, y)
    ode = {"x": ca.vertcat(y, w), "ode": ca.vertcat(w, (out[1] - 0.5 * dC * w * w) / C)}
    grid = np.linspace(0.0, L0, 801)
    F = ca.integrator("ivp", "cvodes", ode, 0.0, grid[1:], {"abstol": 1e-12, "reltol": 1e-10})
    sol = np.concatenate([[th_m + amp], np.array(F(x0=[th_m + amp, 0.0])["xf"])[0]])
    return lambda sigma: np.interp(np.clip(sigma, 0, 1) * L0, grid, sol)


def _crossings(problem, res, th_m) -> int:
    th = problem.samples(res, 1601)["theta"] - th_m
    return int(np.sum(np.diff(np.sign(th[np.abs(th) > 1e-12])) != 0))


def _branch(problem, res, k) -> Branch:
    if not res.success:
        return Branch("oscillating" if k else "helix", k, np.nan, np.nan, np.nan, "", res, res.status)
    th = problem.samples(res, 201)["theta"]
    lo, hi = float(th.min()), float(th.max())
    if k == 0:
        kind = GROUND_KINDS[0] if abs(th.mean()) < 1e-9 else GROUND_KINDS[1]
        hand = "planar" if kind == "planar" else ("left" if th.mean() > 0 else "right")  # Sec. 7.3
    else:
        kind, hand = "oscillating", "mixed" if lo < 0 < hi else ("left" if lo > 0 else "right")
    return Branch(kind, k, lo, hi, res.summary.get("elastic_energy", np.nan), hand, res, res.status)

#!/usr/bin/env python
"""Honest benchmarks of birod_ocp through its real models (issue 15, items 5-6). Not a test.

Run from anywhere: ``python benchmarks/run.py [--quick] [--reps R] [--out benchmarks/results.md]``
(--quick: a smoke run, fewer repetitions and sizes; ~2 min). One run measures and writes:

a. planar cantilever (configs/cantilever-large-deflection.yaml) through the planar model: the
   built Problem's solve() and Problem() + solve() against scipy solve_bvp on the extensible
   elastica it reduces to (g = 1, diagonal beta), both at max error <= 1e-8 against one reference;
b. the 3D Fig. 15 k = 5 oscillating branch (configs/fig15-16-large-u2.yaml) through the spatial
   model against solve_bvp on the reduced theta-equation (7.1) and on the full 3D birod equations
   (benchmarks/full3d_bvp.py, written from Sec. 6), with the same seed, at equal accuracy;
c. the 100-step growth sweep (configs/sweep-bimetal.yaml) against one cold solve and against a
   warm-started solve_bvp loop over the same growth times (errors against the closed form);
d. scaling N = 100 ... 3,200 intervals for planar and 3D (fitted exponents), the Newton floor (one
   sparse LU of its own Jacobian x factorisations), peak memory of a 3D solve at 3,200 intervals
   (subprocess, ru_maxrss), and the planar 400 -> 800 cost split (item 6);
e. `birod solve` (default scene) with figures vs --no-plots, subprocess wall times.
Every timed pair is measured interleaved (A, B, A, B, ...); ratios are the median of the
per-repetition ratios; times shown are medians. The load average is printed with each section.
"""
from __future__ import annotations

import argparse
import cProfile
import io
import os
import platform
import pstats
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the working tree, not an installed copy
sys.path.insert(0, str(ROOT / "benchmarks"))

import casadi as ca  # noqa: E402
import numpy as np  # noqa: E402
import scipy  # noqa: E402
import scipy.sparse as sps  # noqa: E402
import scipy.sparse.linalg as spl  # noqa: E402
from scipy.integrate import solve_bvp  # noqa: E402

import birod_ocp  # noqa: E402
from birod_ocp import Problem, load_scenes  # noqa: E402
from birod_ocp.models import homogeneous as H  # noqa: E402
from birod_ocp.roots import bracketed_root  # noqa: E402
from birod_ocp.sweep import run_sweep  # noqa: E402
from full3d_bvp import Birod3D, reduced_theta  # noqa: E402

perf = time.perf_counter
TARGET = 1e-8                                    # max abs error at the solver's nodes, vs the reference
BVP_TOLS = [1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9]
MAX_NODES = 200_000


# ----------------------------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------------------------
def load():
    la = os.getloadavg()
    return f"load average {la[0]:.2f} / {la[1]:.2f} / {la[2]:.2f}"


def scene(name, *overrides):
    return load_scenes(str(ROOT / "configs" / f"{name}.yaml"), overrides=list(overrides))[0]


def val(x):
    """A scene value as a float (the loader keeps expressions with a .value, plain numbers as such)."""
    return float(getattr(x, "value", x))


def interleaved(fns: dict, reps: int) -> dict:
    """{name: [times]} with the callables run in turn, reps rounds (one warm-up round first)."""
    for f in fns.values():
        f()
    out = {k: [] for k in fns}
    for _ in range(reps):
        for k, f in fns.items():
            t0 = perf()
            f()
            out[k].append(perf() - t0)
    return out


def ratio(ts, a, b):
    """Median of the per-repetition ratios ts[a][i] / ts[b][i]."""
    return float(np.median(np.asarray(ts[a]) / np.asarray(ts[b])))


def med(x):
    return float(np.median(x))


def ms(t):
    return f"{t * 1e3:.1f}" if t < 1 else f"{t * 1e3:.0f}"


def verdict(x, goal):
    return "met" if x <= goal else "NOT met"


def cheapest_bvp(run, tols=BVP_TOLS, meshes=(None,)):
    """The cheapest (by one timing, then re-timed best of 3) solve_bvp setting whose error <= TARGET.
    run(tol, mesh) -> (time, err, nodes, sol)."""
    ok = []
    for m in meshes:
        for tol in tols:
            t, err, nodes, _ = run(tol, m)
            if err <= TARGET:
                ok.append((t, tol, m, err, nodes))
                break   # tighter tolerances only cost more on this mesh
    if not ok:
        raise SystemExit("solve_bvp never reached the target")
    ok.sort()
    best = []
    for _, tol, m, err, nodes in ok[:3]:
        t = min(run(tol, m)[0] for _ in range(3))
        best.append((t, tol, m, err, nodes))
    best.sort()
    return best[0]


def profile_top(fn, n=8):
    """cProfile's top entries by cumulative time (birod_ocp functions and CasADi calls)."""
    pr = cProfile.Profile()
    pr.enable()
    fn()
    pr.disable()
    s = io.StringIO()
    st = pstats.Stats(pr, stream=s)
    st.sort_stats("cumulative")
    rows = []
    for (file, line, name), (cc, nc, tt, ct, _) in sorted(st.stats.items(), key=lambda kv: -kv[1][3]):
        if "birod_ocp" in file or "casadi" in name.lower() or "Function_call" in name:
            short = file.split("birod_ocp/")[-1] if "birod_ocp" in file else "casadi"
            rows.append(f"{short}:{line}({name}) {ct * 1e3:.1f} ms cum, {tt * 1e3:.1f} ms own, {nc} calls")
        if len(rows) >= n:
            break
    return rows


# ----------------------------------------------------------------------------------------------
# a. planar cantilever
# ----------------------------------------------------------------------------------------------
class Elastica:
    """solve_bvp's side of the cantilever: the extensible elastica the planar birod reduces to for
    g = 1 and diagonal beta (5.26): x' = al cos th, y' = al sin th, th' = m/K, m' = -al (cos th ny -
    sin th nx), al = 1 + (nx cos th + ny sin th)/k, (nx, ny) = the tip force, k = k- + k+,
    K = K- + K+ + a^2 k- k+/(k- + k+); on s in [0, 1] (L = 1); the same straight initial guess."""

    names = ("x", "y", "theta", "m")

    def __init__(self, sc):
        rods = sc.data["rods"]
        km, kp = (rods[r]["stiffness"]["stretch"].value for r in ("minus", "plus"))
        Km, Kp = (rods[r]["stiffness"]["bend"].value for r in ("minus", "plus"))
        a = sc.data["attachment"]["distance"].value
        self.F = np.array(sc.data["boundary"]["end"]["force"], float)
        self.k, self.K = km + kp, Km + Kp + a**2 * km * kp / (km + kp)

    def rhs(self, s, Y):
        th, m = Y[2], Y[3]
        nx, ny = self.F
        c, sn = np.cos(th), np.sin(th)
        al = 1 + (nx * c + ny * sn) / self.k
        return np.vstack([al * c, al * sn, m / self.K, -al * (c * ny - sn * nx)])

    @staticmethod
    def bc(Ya, Yb):
        return np.array([Ya[0], Ya[1], Ya[2], Yb[3]])

    @staticmethod
    def guess(s):
        return np.vstack([s, 0 * s, 0 * s, 0 * s])


def planar_section(reps, log):
    log(f"[a] planar cantilever ({load()})")
    base = scene("cantilever-large-deflection")
    # reference: Legendre 6 x 400, tol 1e-12, cross-checked against solve_bvp tol 1e-11
    refp = Problem(base.with_overrides(["solve.degree=6", "solve.tolerance=1e-12", "solve.stability=off"]),
                   mesh=np.linspace(0, 1, 401))
    rres = refp.solve()
    idx = [refp.bvp.x_names.index(n) for n in Elastica.names]
    ref = lambda s: np.asarray(rres.trajectory.x(np.asarray(s, float)))[idx]
    el = Elastica(base)
    s = np.linspace(0, 1, 1001)
    sb = solve_bvp(el.rhs, el.bc, s, el.guess(s), tol=1e-11, max_nodes=MAX_NODES)
    xdiff = float(np.abs(sb.y - ref(sb.x)).max())
    if not (rres.success and sb.success and xdiff <= 1e-9):
        raise SystemExit(f"cantilever references disagree ({xdiff:.1e})")
    out = {"ref": f"birod_ocp Legendre 6 x 400 ({rres.nlp['variables']} unknowns, residual {rres.max_residual:.0e}) "
                  f"vs solve_bvp tol 1e-11 ({sb.x.size} nodes): max |difference| {xdiff:.1e}"}

    def err_of(prob, res):
        mesh = prob.solver.tr.mesh
        return float(np.abs(np.asarray(res.trajectory.x(mesh))[idx] - ref(mesh)).max())

    # birod_ocp: the scene's scheme/degree, cheapest N reaching the target, and the scene as written
    cands = {}
    for N in (2, 3, 4, 5, 6, 8, 12, 20):
        prob = Problem(base, mesh=np.linspace(0, 1, N + 1))
        res = prob.solve()
        e = err_of(prob, res) if res.success else np.inf
        log(f"[a] birod_ocp legendre {prob.scheme.degree} x {N}: error {e:.1e}")
        if e <= TARGET:
            cands[N] = (prob, res, e)
            break
    if not cands:
        raise SystemExit("the planar model never reached the target")
    Nmin = min(cands)
    settings = {"cheapest": Nmin, "as written": base.data["solve"]["intervals"]}

    def run_bvp(tol, m):
        x = np.linspace(0, 1, m)
        t0 = perf()
        sol = solve_bvp(el.rhs, el.bc, x, el.guess(x), tol=tol, max_nodes=MAX_NODES)
        t = perf() - t0
        e = float(np.abs(sol.y - ref(sol.x)).max()) if sol.success else np.inf
        return t, e, sol.x.size, sol

    tb, tol, m, eb, nodes = cheapest_bvp(run_bvp, meshes=(9, 17, 33, 65, 129))
    x0 = np.linspace(0, 1, m)
    bvp_call = lambda: solve_bvp(el.rhs, el.bc, x0, el.guess(x0), tol=tol, max_nodes=MAX_NODES)
    out["bvp"] = f"solve_bvp tol {tol:g}, initial mesh {m} -> {nodes} nodes, error {eb:.1e}"
    rows = []
    for label, N in settings.items():
        prob, res, e = cands.get(N) or (None, None, None)
        if prob is None:
            prob = Problem(base, mesh=np.linspace(0, 1, N + 1))
            res = prob.solve()
            e = err_of(prob, res)
        sc_N = base.with_overrides([f"solve.intervals={N}"])
        newton = []

        def solve_built(prob=prob):
            r = prob.solve()
            newton.append(r.timing["solve_s"])

        prob_off = Problem(base.with_overrides(["solve.stability=off"]), mesh=np.linspace(0, 1, N + 1))
        ts = interleaved({"solve": solve_built, "off": lambda p=prob_off: p.solve(),
                          "e2e": lambda sc_N=sc_N: Problem(sc_N).solve(), "bvp": bvp_call}, reps)
        nt = med(newton[1:])
        r_s, r_e = ratio(ts, "solve", "bvp"), ratio(ts, "e2e", "bvp")
        desc = (f"legendre {prob.scheme.degree} x {N} ({label}; {res.nlp['variables']} unknowns, "
                f"{res.iterations} Newton iterations, error {e:.1e})")
        rows.append(dict(case="a. planar cantilever", what=f"built solve() vs solve_bvp — {desc}",
                         ours=med(ts["solve"]), theirs=med(ts["bvp"]), ratio=r_s, goal=1.0,
                         note=f"Newton alone {ms(nt)} ms = {nt / med(ts['bvp']):.2f}x; solve() with solve.stability "
                              f"off {ms(med(ts['off']))} ms = {ratio(ts, 'off', 'bvp'):.2f}x"))
        rows.append(dict(case="a. planar cantilever", what=f"Problem() + solve() vs solve_bvp — {desc}",
                         ours=med(ts["e2e"]), theirs=med(ts["bvp"]), ratio=r_e, goal=3.0, note=""))
        log(f"[a] {label}: solve {ms(med(ts['solve']))} ms, e2e {ms(med(ts['e2e']))} ms, solve_bvp "
            f"{ms(med(ts['bvp']))} ms -> {r_s:.2f}x, {r_e:.2f}x")
        if label == "cheapest":
            out["profile_solve"] = profile_top(lambda: prob.solve())
            out["profile_e2e"] = profile_top(lambda: Problem(sc_N).solve())
    out["rows"] = rows
    return out


# ----------------------------------------------------------------------------------------------
# b. 3D Fig. 15 k = 5 branch
# ----------------------------------------------------------------------------------------------
def k5_seed(prob, k=5):
    """The seed enumerate_branches uses for the k-oscillating branch (models/homogeneous.py): the
    amplitude whose half period is L/k (first integral (7.2)) and the IVP profile of (7.1)."""
    model = prob.model
    Lf = H.check_enumerable(model)
    L0 = model.L0m
    maxima = sorted(t for t, kind in H._extrema(Lf) if kind == "max")
    amp_max = (1 - 1e-12) * min(-maxima[0], maxima[-1])
    amp = bracketed_root(lambda A: H._half_period(Lf, 0.0, A) - L0 / k, 1e-4, amp_max, xtol=1e-10)
    prof = H._profile(Lf, 0.0, amp, L0)
    return model.guess().with_state(prob.bvp.x_names.index("theta"), prof), prof, amp


def birod3d_of(sc, q0):
    """Full3D data of the Fig. 15-16 scene (identical isotropic inextensible rods, phi = 0)."""
    rods, L = sc.data["rods"], None
    Ks, uh = {}, {}
    for r in ("minus", "plus"):
        st = rods[r]["stiffness"]
        Ks[r] = (st["bend"].value, st["bend2"].value, st["twist"].value)   # (EI1, EI2, muJ), normalised by the loader
        uh[r] = tuple(rods[r]["intrinsic"][c].value for c in ("u1", "u2", "u3"))
    L, Lp = rods["minus"]["length"], rods["plus"]["length"]
    L, Lp = (getattr(v, "value", v) for v in (L, Lp))
    a = sc.data["attachment"]["distance"]
    return Birod3D(L=L, a=getattr(a, "value", a), g=Lp / L, K_minus=Ks["minus"], K_plus=Ks["plus"],
                   uhat_minus=uh["minus"], uhat_plus=uh["plus"], q0=tuple(q0))


def spatial_section(reps, log, quick):
    log(f"[b] 3D Fig. 15 k = 5 ({load()})")
    base = scene("fig15-16-large-u2")
    refp = Problem(base.with_overrides(["solve.degree=6", "solve.tolerance=1e-12", "solve.stability=off"]),
                   mesh=np.linspace(0, 1, 401))
    seed, prof, amp = k5_seed(refp)
    rres = refp.solve(guess=seed)
    if not rres.success:
        raise SystemExit(f"3D reference failed: {rres.message}")
    kth = refp.bvp.x_names.index("theta")
    ref = lambda sg: np.asarray(rres.trajectory.x(np.asarray(sg, float)))
    q0 = ref(0.0)[3:7].ravel()
    b3 = birod3d_of(base, q0)
    rhs, bc, jac, Rmax = reduced_theta(b3.L, b3.a, b3.g, b3.Km[2] / b3.Km[0],
                                       b3.g * b3.a * b3.uhat_minus[1])
    scale = b3.L / Rmax   # S- = a R: the reduced equation's R in [0, L/a]
    # the three references agree?
    S = np.linspace(0, b3.L, 361)
    full = solve_bvp(b3.rhs, b3.bc, S, b3.guess(S, prof(S / b3.L)), tol=1e-8, max_nodes=MAX_NODES)
    d_full = float(np.abs(full.y - ref(full.x / b3.L)).max())
    Rr = np.linspace(0, Rmax, 361)
    th0 = prof(Rr * scale / b3.L)
    red = solve_bvp(rhs, bc, Rr, np.vstack([th0, np.gradient(th0, Rr)]), fun_jac=jac, tol=1e-10, max_nodes=MAX_NODES)
    d_red = float(np.abs(red.y[0] - ref(red.x * scale / b3.L)[kth]).max())
    d_fr = float(np.abs(full.sol(red.x * scale)[13] - red.y[0]).max())
    out = {"ref": (f"birod_ocp Legendre 6 x 400, tol 1e-12 ({rres.nlp['variables']} unknowns); full-3D solve_bvp "
                   f"(benchmarks/full3d_bvp.py, tol 1e-8, {full.x.size} nodes, status {full.status}): max |difference| "
                   f"over all 15 states {d_full:.1e}; reduced (7.1) solve_bvp tol 1e-10 ({red.x.size} nodes): theta "
                   f"differs by {d_red:.1e} from the model, {d_fr:.1e} from full-3D solve_bvp; "
                   f"seed amplitude {amp:.6f} rad")}
    log(f"[b] {out['ref']}")
    if max(d_full, d_red, d_fr) > 1e-8 or not (full.success and red.success):
        raise SystemExit("3D references disagree: the systems are not the same")

    def err_of(prob, res, which=None):
        mesh = prob.solver.tr.mesh
        X = np.asarray(res.trajectory.x(mesh))
        R = ref(mesh)
        return float(np.abs((X - R) if which is None else (X[which] - R[which])).max())

    Ns = (40, 60, 80, 100, 120, 160, 200, 240, 320)
    found = None
    for N in Ns:
        prob = Problem(base.with_overrides(["solve.stability=off"]), mesh=np.linspace(0, 1, N + 1))
        sd = k5_seed(prob)[0]
        res = prob.solve(guess=sd)
        e = err_of(prob, res) if res.success else np.inf
        log(f"[b] birod_ocp legendre 4 x {N}: error {e:.1e} over all states ({res.iterations} iterations)")
        if e <= TARGET:
            found = (N, prob, sd, res, e)
            break
    if found is None:
        raise SystemExit("3D model never reached the target")
    N, prob, sd, res, e = found
    e_th = err_of(prob, res, kth)
    prob_st = Problem(base, mesh=np.linspace(0, 1, N + 1))   # the scene's default: stability on

    # reduced (7.1) with solve_bvp: cheapest to reach theta error <= TARGET, same seed profile
    def run_red(tol, m, jacobian=False):
        R = np.linspace(0, Rmax, m)
        th = prof(R * scale / b3.L)
        Y0 = np.vstack([th, np.gradient(th, R)])
        t0 = perf()
        sol = solve_bvp(rhs, bc, R, Y0, tol=tol, max_nodes=MAX_NODES, **({"fun_jac": jac} if jacobian else {}))
        t = perf() - t0
        er = float(np.abs(sol.y[0] - ref(sol.x * scale / b3.L)[kth]).max()) if sol.success else np.inf
        return t, er, sol.x.size, sol

    tr_, tol_r, m_r, e_r, n_r = cheapest_bvp(run_red, meshes=(91, 181, 361))

    def run_full(tol, m):
        S = np.linspace(0, b3.L, m)
        Y0 = b3.guess(S, prof(S / b3.L))
        t0 = perf()
        sol = solve_bvp(b3.rhs, b3.bc, S, Y0, tol=tol, max_nodes=MAX_NODES)
        t = perf() - t0
        er = float(np.abs(sol.y - ref(sol.x / b3.L)).max()) if sol.success else np.inf
        return t, er, sol.x.size, sol

    tf_, tol_f, m_f, e_f, n_f = cheapest_bvp(run_full, tols=[1e-4, 1e-5, 1e-6, 1e-7, 1e-8], meshes=(91, 181, 361))
    out["bvp"] = (f"reduced (7.1): tol {tol_r:g}, initial mesh {m_r} -> {n_r} nodes, theta error {e_r:.1e} "
                  f"(finite-difference Jacobian); full 3D: tol {tol_f:g}, initial mesh {m_f} -> {n_f} nodes, error "
                  f"over all 15 states {e_f:.1e}")
    newton = []

    def solve_built():
        r = prob.solve(guess=sd)
        newton.append(r.timing["solve_s"])

    Rm = np.linspace(0, Rmax, m_r)
    thm = prof(Rm * scale / b3.L)
    Y0r = np.vstack([thm, np.gradient(thm, Rm)])
    Sf = np.linspace(0, b3.L, m_f)
    Y0f = b3.guess(Sf, prof(Sf / b3.L))
    sc_off = base.with_overrides(["solve.stability=off", f"solve.intervals={N}"])
    fns = {"solve": solve_built, "solve_stab": lambda: prob_st.solve(guess=sd),
           "e2e": lambda: (lambda p: p.solve(guess=k5_seed(p)[0]))(Problem(sc_off)),
           "red": lambda: solve_bvp(rhs, bc, Rm, Y0r, tol=tol_r, max_nodes=MAX_NODES),
           "full": lambda: solve_bvp(b3.rhs, b3.bc, Sf, Y0f, tol=tol_f, max_nodes=MAX_NODES)}
    ts = interleaved(fns, max(2, reps // 2) if quick else reps)
    nt = med(newton[1:])
    desc = (f"legendre 4 x {N} ({res.nlp['variables']} unknowns, {res.iterations} Newton iterations, error {e:.1e} "
            f"all states, {e_th:.1e} theta)")
    C = "b. 3D Fig. 15 k = 5"
    rows = [dict(case=C, what=f"built solve() (stability off) vs solve_bvp on reduced (7.1) — {desc}",
                 ours=med(ts["solve"]), theirs=med(ts["red"]), ratio=ratio(ts, "solve", "red"), goal=2.0,
                 note=f"Newton alone {ms(nt)} ms = {nt / med(ts['red']):.1f}x"),
            dict(case=C, what="built solve() with the scene's default solve.stability on vs reduced (7.1)",
                 ours=med(ts["solve_stab"]), theirs=med(ts["red"]), ratio=ratio(ts, "solve_stab", "red"), goal=2.0,
                 note="stability index = an extra eigen-solve solve_bvp does not do"),
            dict(case=C, what="Problem() + seed + solve() vs reduced (7.1)", ours=med(ts["e2e"]), theirs=med(ts["red"]),
                 ratio=ratio(ts, "e2e", "red"), goal=None, note="no goal set"),
            dict(case=C, what="built solve() (stability off) vs solve_bvp on the full 3D birod equations (15 states)",
                 ours=med(ts["solve"]), theirs=med(ts["full"]), ratio=ratio(ts, "solve", "full"), goal=0.5,
                 note=f"Newton alone {nt / med(ts['full']):.2f}x"),
            dict(case=C, what="Problem() + seed + solve() vs full 3D solve_bvp", ours=med(ts["e2e"]),
                 theirs=med(ts["full"]), ratio=ratio(ts, "e2e", "full"), goal=None, note="no goal set")]
    for r in rows:
        log(f"[b] {r['what'][:60]}: {ms(r['ours'])} vs {ms(r['theirs'])} ms -> {r['ratio']:.2f}x")
    out["rows"] = rows
    out["profile_solve"] = profile_top(lambda: prob.solve(guess=sd))
    out["N"] = N
    return out


# ----------------------------------------------------------------------------------------------
# c. growth sweep
# ----------------------------------------------------------------------------------------------
class Bimetal:
    """Closed form of the unloaded clamped-free bilayer (configs/sweep-bimetal.yaml) at growth
    time t, from the sub-rods' laws alone: linear laws n3 = k (alpha - 1), m2 = K u (rectangles:
    k = E w h, K = E w h^3/12), g = gamma+/gamma- = 1 + c+ t; the reference stretches ah+- solve (E.6)
        k+ (ah+ - 1) + k- (ah- - 1) = 0,  (K+/g + K-) (ah- - g ah+)/a + a k- (ah- - 1) = 0,
    the angle grows at th' = (ah- - g ah+)/a per unit s0 and the birod's centreline (beta = kappa/(g +
    kappa), kappa = k+/k-, diagonal beta for linear laws (5.21)) at speed c = (1 - beta) ah- + beta g ah+:
    an arc, theta = th' s0, x = c sin(th' s0)/th', y = c (1 - cos(th' s0))/th'."""

    def __init__(self, path):
        import yaml

        doc = yaml.safe_load(Path(path).read_text())   # the scene file as written (sections, moduli)
        rods = doc["rods"]
        self.L = float(rods["minus"]["length"])
        self.a = float(doc["attachment"]["distance"])
        self.cp = float(doc["growth"]["plus"]["thermal"])
        self.cm = float(doc["growth"]["minus"]["thermal"])
        k, K = {}, {}
        for r in ("minus", "plus"):
            w, h = float(rods[r]["section"]["width"]), float(rods[r]["section"]["thickness"])
            E = float(rods[r]["material"]["youngs_modulus"])
            k[r], K[r] = E * w * h, E * w * h**3 / 12
        self.k, self.K = k, K

    def at(self, t):
        g = (1 + self.cp * t) / (1 + self.cm * t)
        a, k, K = self.a, self.k, self.K
        A = np.array([[k["plus"], k["minus"]],
                      [-(K["plus"] / g + K["minus"]) * g / a, (K["plus"] / g + K["minus"]) / a + a * k["minus"]]])
        ap, am = np.linalg.solve(A, [k["plus"] + k["minus"], a * k["minus"]])
        kap = k["plus"] / k["minus"]
        beta = kap / (g + kap)
        return (am - g * ap) / a * (1 + self.cm * t), ((1 - beta) * am + beta * g * ap) * (1 + self.cm * t)

    def exact(self, t, s0):
        w, c = self.at(t)
        if abs(w) < 1e-12:
            return np.vstack([c * s0, 0 * s0, 0 * s0])
        return np.vstack([c * np.sin(w * s0) / w, c * (1 - np.cos(w * s0)) / w, w * s0])


def sweep_section(reps, log):
    log(f"[c] growth sweep ({load()})")
    sc = scene("sweep-bimetal")
    bm = Bimetal(ROOT / "configs" / "sweep-bimetal.yaml")
    res = run_sweep(sc)
    ts_par = [st.parameter for st in res.steps]
    errs = []
    for st in res.steps:
        mesh = st.problem.solver.tr.mesh if st.problem is not None else None
        X = np.asarray(st.result.trajectory.x(mesh))[:3]
        errs.append(float(np.abs(X - bm.exact(st.parameter, mesh * bm.L)).max()))
    e_sweep = max(errs)
    log(f"[c] sweep: {len(res.steps)} steps, max error vs the closed form {e_sweep:.1e}")

    # solve_bvp loop: the planar Kirchhoff rod (x, y, th, nx, ny, m) on s0 in [0, L] with the birod's
    # law linearised about its reference (stretch c, curvature w from Bimetal.at): the same BVP, the
    # same solution (n = m = 0); warm-started from the previous step's solution
    kk = bm.k["minus"] + bm.k["plus"]
    KK = bm.K["minus"] + bm.K["plus"] + bm.a**2 * bm.k["minus"] * bm.k["plus"] / kk

    def loop(tol, m=21, params=ts_par):
        x = np.linspace(0, bm.L, m)
        y = np.zeros((6, m))
        y[0] = x
        worst, nodes = 0.0, 0
        for t in params:
            w, c = bm.at(t)

            def f(s, Y, w=w, c=c):
                th, nx, ny, mm = Y[2], Y[3], Y[4], Y[5]
                al = c + (nx * np.cos(th) + ny * np.sin(th)) / kk
                return np.vstack([al * np.cos(th), al * np.sin(th), w + mm / KK, 0 * th, 0 * th,
                                  -al * (np.cos(th) * ny - np.sin(th) * nx)])

            bcf = lambda ya, yb: np.array([ya[0], ya[1], ya[2], yb[3], yb[4], yb[5]])
            sol = solve_bvp(f, bcf, x, y, tol=tol, max_nodes=MAX_NODES)
            if not sol.success:
                return np.inf, sol.x.size
            x, y = sol.x, sol.y
            worst = max(worst, float(np.abs(sol.y[:3] - bm.exact(t, sol.x)).max()))
            nodes = max(nodes, sol.x.size)
        return worst, nodes

    tol_l = None
    target = max(TARGET, e_sweep)   # equal accuracy: the sweep's own error when it is above 1e-8
    for tol in BVP_TOLS:
        e_l, n_l = loop(tol)
        if e_l <= target:
            tol_l = tol
            break
    if tol_l is None:
        raise SystemExit("the solve_bvp loop never reached the target")
    sc_end = sc.with_overrides([f"growth.time={ts_par[-1]!r}"])
    fns = {"sweep": lambda: run_sweep(sc), "cold0": lambda: Problem(sc).solve(),
           "cold1": lambda: Problem(sc_end).solve(), "loop": lambda: loop(tol_l)}
    ts = interleaved(fns, max(1, reps // 2))
    C = "c. 100-step growth sweep"
    rows = [dict(case=C, what=f"sweep ({len(ts_par)} points, degree 3 x 20, error {e_sweep:.1e}) vs one cold "
                 "Problem() + solve() at the scene's dT = 0", ours=med(ts["sweep"]), theirs=med(ts["cold0"]),
                 ratio=ratio(ts, "sweep", "cold0"), goal=10.0, note=""),
            dict(case=C, what=f"the same vs one cold Problem() + solve() at dT = {ts_par[-1]:g}", ours=med(ts["sweep"]),
                 theirs=med(ts["cold1"]), ratio=ratio(ts, "sweep", "cold1"), goal=10.0, note=""),
            dict(case=C, what=f"the same vs warm-started solve_bvp loop over the same dT (tol {tol_l:g}, <= {n_l} "
                 f"nodes, error {e_l:.1e})", ours=med(ts["sweep"]), theirs=med(ts["loop"]),
                 ratio=ratio(ts, "sweep", "loop"), goal=1.0, note="")]
    for r in rows:
        log(f"[c] {r['what'][:50]}: {ms(r['ours'])} vs {ms(r['theirs'])} ms -> {r['ratio']:.2f}x")
    prof = profile_top(lambda: run_sweep(sc), n=12)
    ref = (f"closed form (class Bimetal: (E.6) from the scene file's sections and moduli, an arc per dT), checked "
           f"by the solve_bvp loop converging to it; the sweep's max error over its {len(ts_par)} points and nodes "
           f"(x, y, theta) {e_sweep:.1e}" + (f" (above 1e-8: the solve_bvp loop is held to the same {target:.1e})"
                                               if target > TARGET else ""))
    return {"rows": rows, "profile": prof, "steps": len(ts_par), "ref": ref}


# ----------------------------------------------------------------------------------------------
# d. scaling, floor, memory, the 400 -> 800 split
# ----------------------------------------------------------------------------------------------
def newton_split(prob, guess, reps=3):
    """Newton solve time and its parts at the solution V: one step Function call (Jacobian + LU +
    solve + residual), the Jacobian alone, g alone, one csparse LU (sfact + nfact + solve, as the
    step does) and scipy's splu fill-in (nnz(L + U)) with the natural and COLAMD orderings."""
    slv, nw = prob.solver, prob.solver.newton
    p = prob.parameters()
    f0 = dict(nw.factorisations)
    times = []
    for _ in range(reps):
        t0 = perf()
        res = slv.solve(p, guess)
        times.append(res.timing["solve_s"])
    nf = {k: (nw.factorisations[k] - f0[k]) / reps for k in f0}
    V = np.asarray(res.raw["x"]).ravel()
    J = nw.jacobian_fn(V, p)
    b = ca.DM(np.asarray(nw._g(V, p)).ravel())
    ls = ca.Linsol("floor", "csparse", J.sparsity())

    def lu():
        ls.sfact(J)
        ls.nfact(J)
        ls.solve(J, b)

    def best(f, n=reps + 2):
        out = []
        for _ in range(n):
            t0 = perf()
            f()
            out.append(perf() - t0)
        return min(out)

    t_lu = best(lu)
    # the factorisations' quality on this Jacobian: relative residual for a random right-hand side
    rb = np.random.default_rng(0).standard_normal(J.shape[0])
    ls.sfact(J)
    ls.nfact(J)
    xr = np.asarray(ls.solve(J, ca.DM(rb))).ravel()
    t_step, t_J, t_g = best(lambda: nw._step_lu(V, p)), best(lambda: nw.jacobian_fn(V, p)), best(lambda: nw._g(V, p))
    r, c = J.sparsity().get_triplet()
    A = sps.csc_matrix((np.asarray(J.nonzeros()).ravel(), (r, c)), shape=J.shape)
    lu_rel = float(np.abs(A @ xr - rb).max() / np.abs(rb).max())
    fill = {}
    for perm in ("NATURAL", "COLAMD"):
        t0 = perf()
        F = spl.splu(A, permc_spec=perm)
        x_s = F.solve(rb)
        fill[perm] = (int(F.L.nnz + F.U.nnz), perf() - t0, float(np.abs(A @ x_s - rb).max() / np.abs(rb).max()))
    t_splu = best(lambda: spl.splu(A, permc_spec="NATURAL").solve(rb))
    t_qr = np.nan
    if A.shape[0] <= 80_000:   # QR's cost at the largest sizes is not needed for the table
        lq = ca.Linsol("floor_qr", "qr", J.sparsity())
        t0 = perf()
        lq.sfact(J)
        lq.nfact(J)
        lq.solve(J, b)
        t_qr = perf() - t0
    # the floor: each factorisation the solve made, at the cost of the accurate LU it would need --
    # csparse where its step was kept, SuperLU where the step went to SuperLU or QR (colloc/newton.py)
    nf.setdefault("splu", 0.0)
    floor = nf["lu"] * t_lu + (nf["splu"] + nf["qr"]) * t_splu
    return {"newton": min(times), "newton_med": med(times), "iter": res.iterations, "nv": int(A.shape[0]),
            "nnz": int(A.nnz), "lu": t_lu, "step": t_step, "J": t_J, "g": t_g, "fill": fill, "fact": nf,
            "floor": floor, "splu": t_splu, "times": times, "ok": bool(res.success), "lu_rel": lu_rel, "qr": t_qr}


def scaling_section(log, quick):
    log(f"[d] scaling ({load()})")
    Ns = (100, 400, 800) if quick else (100, 200, 400, 800, 1600, 3200)
    planar = scene("cantilever-large-deflection", "solve.stability=off")
    spatial = scene("fig15-16-large-u2", "solve.stability=off")
    out = {"planar": [], "spatial": []}
    for N in Ns:
        for key, sc in (("planar", planar), ("spatial", spatial)):
            t0 = perf()
            prob = Problem(sc, mesh=np.linspace(0, 1, N + 1))
            t_build = perf() - t0
            guess = prob.model.guess() if key == "planar" else k5_seed(prob)[0]
            d = newton_split(prob, guess, reps=2 if (quick or N >= 1600) else 3)
            d["N"], d["build"] = N, t_build
            out[key].append(d)
            log(f"[d] {key} N = {N}: build {ms(t_build)} ms, Newton {ms(d['newton'])} ms ({d['iter']} it, "
                f"{d['fact']}), floor {ms(d['floor'])} ms, step {ms(d['step'])}, J {ms(d['J'])}, LU {ms(d['lu'])} ms; "
                f"csparse rel {d['lu_rel']:.0e}, QR {ms(d['qr']) if np.isfinite(d['qr']) else '-'} ms, "
                f"splu {ms(d['fill']['NATURAL'][1])} ms (rel {d['fill']['NATURAL'][2]:.0e}); "
                f"fill {d['fill']['NATURAL'][0]} / {d['fill']['COLAMD'][0]} ({load()})")
            del prob
    for key in ("planar", "spatial"):
        rs = [d for d in out[key] if d["N"] >= 200] or out[key]
        lg = np.log([d["N"] for d in rs])
        out[f"exp_{key}"] = {k: float(np.polyfit(lg, np.log([d[k] for d in rs]), 1)[0])
                             for k in ("build", "newton", "floor")}
    # peak memory: a 3D solve at 3,200 intervals (1,600 in --quick) in a fresh process
    Nm = 1600 if quick else 3200
    # VmHWM (the peak resident set of this address space, reset by exec) -- not ru_maxrss, which
    # Linux carries over from the forking parent across exec
    code = (f"import sys; sys.path.insert(0, {str(ROOT)!r}); sys.path.insert(0, {str(ROOT / 'benchmarks')!r})\n"
            "def hwm():\n"
            "    return next(int(l.split()[1]) for l in open('/proc/self/status') if l.startswith('VmHWM'))\n"
            "import numpy as np\nfrom birod_ocp import Problem, load_scenes\nfrom run import k5_seed\n"
            "base = hwm()\n"
            f"sc = load_scenes({str(ROOT / 'configs' / 'fig15-16-large-u2.yaml')!r}, "
            "overrides=['solve.stability=off'])[0]\n"
            f"prob = Problem(sc, mesh=np.linspace(0, 1, {Nm} + 1))\n"
            "built = hwm()\n"
            "res = prob.solve(guess=k5_seed(prob)[0])\n"
            "peak = hwm()\n"
            "print(base, built, peak, res.success, res.nlp['variables'])\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    try:
        base_kb, built_kb, peak_kb, ok, nv = p.stdout.split()[:5]
        out["memory"] = {"N": Nm, "base": int(base_kb) / 2**20, "built": int(built_kb) / 2**20,
                         "peak": int(peak_kb) / 2**20, "ok": ok, "nv": int(nv)}
    except ValueError:
        out["memory"] = {"N": Nm, "error": (p.stderr or p.stdout)[-500:]}
    log(f"[d] memory: {out['memory']}")
    return out


# ----------------------------------------------------------------------------------------------
# e. birod solve with and without figures
# ----------------------------------------------------------------------------------------------
def cli_section(reps, log):
    log(f"[e] birod solve ({load()})")
    tmp = Path(tempfile.mkdtemp(prefix="birod-bench-"))
    boot = f"import sys; sys.path.insert(0, {str(ROOT)!r}); from birod_ocp.cli import main; sys.exit(main())"
    env = dict(os.environ, MPLBACKEND="Agg")

    def run(*extra):
        def f():
            p = subprocess.run([sys.executable, "-c", boot, "solve", "--out", str(tmp / "out"), *extra],
                               capture_output=True, text=True, env=env, timeout=600)
            if p.returncode != 0:
                raise SystemExit(f"birod solve failed: {p.stderr[-400:]}")
        return f

    imp = f"import sys; sys.path.insert(0, {str(ROOT)!r}); import birod_ocp.cli"
    t_imp = interleaved({"import": lambda: subprocess.run([sys.executable, "-c", imp], env=env)}, 1)
    ts = interleaved({"plots": run(), "noplots": run("--no-plots")}, reps)
    r = ratio(ts, "plots", "noplots")
    log(f"[e] with figures {ms(med(ts['plots']))} ms, --no-plots {ms(med(ts['noplots']))} ms -> {r:.2f}x")
    return {"rows": [dict(case="e. CLI",
                          what="`birod solve` (default scene) with figures vs `--no-plots`, wall time of the process",
                          ours=med(ts["plots"]), theirs=med(ts["noplots"]), ratio=r, goal=1.5,
                          note=f"python + `import birod_ocp.cli` alone: {ms(med(t_imp['import']))} ms")]}


# ----------------------------------------------------------------------------------------------
# report
# ----------------------------------------------------------------------------------------------
def machine():
    try:
        cpu = next(l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name"))
    except Exception:
        cpu = platform.processor() or "unknown"
    nproc = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return (f"{cpu}, nproc = {nproc}, {platform.system()} {platform.release()}; python {platform.python_version()}, "
            f"casadi {ca.__version__}, scipy {scipy.__version__}, numpy {np.__version__}, birod_ocp "
            f"{getattr(birod_ocp, '__version__', '?')}")


def table(rows):
    L = ["| case | measurement | birod_ocp ms | other ms | ratio | goal | |", "|---|---|---:|---:|---:|---:|---|"]
    for r in rows:
        g = r["goal"]
        if r.get("unit") == "GB":
            L.append(f"| {r['case']} | {r['what']}; {r['note']} | {r['ours']:.2f} GB | | {r['ratio']:.2f} GB | "
                     f"<= {g:g} GB | {verdict(r['ratio'], g)} |")
            continue
        note = "; " + r["note"] if r["note"] else ""
        L.append(f"| {r['case']} | {r['what']}{note} | {ms(r['ours'])} | {ms(r['theirs'])} | {r['ratio']:.2f}x | "
                 f"{'' if g is None else f'<= {g:g}x'} | {'' if g is None else verdict(r['ratio'], g)} |")
    return L


def report(R, args, wall, loads):
    L = ["# Benchmarks: birod_ocp through its real models vs scipy solve_bvp", "",
         f"Generated by `python benchmarks/run.py{' --quick' if args.quick else ''}` "
         f"({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {wall:.0f} s). Not a test.", "",
         f"- machine: {machine()}",
         f"- load: {'; '.join(loads)} (2 cores shared with other jobs while this ran: the ratios are medians "
         f"of per-repetition ratios from interleaved runs, A B A B ..., after one warm-up round; "
         f"{args.reps} repetitions unless said otherwise; times are medians)",
         "- accuracy: every row compares settings that reach max |error| <= 1e-8 at their own nodes against "
         "the same reference (described per section); solve_bvp starts from the same initial guess as birod_ocp "
         "and its setting is the cheapest (tolerance, initial mesh) reaching 1e-8",
         "- *built solve()* = `Problem.solve()` on a Problem built beforehand (Newton + residual check + "
         "summary + balance check, and the stability index when solve.stability is on); *Problem() + solve()* "
         "adds the model, transcription and Newton-Jacobian construction in the same process (imports excluded)",
         "", "## Results", ""]
    rows = [r for k in ("a", "b", "c", "e") if k in R for r in R[k]["rows"]]
    d = R.get("d")
    if d:
        s16 = next((x for x in d["spatial"] if x["N"] == 1600), d["spatial"][-1])
        what = (f"3D Newton at N = {s16['N']} ({s16['nv']} unknowns, {s16['iter']} iterations) vs its floor: "
                f"one sparse LU of its own Jacobian per factorisation it made (csparse {ms(s16['lu'])} ms x "
                f"{s16['fact']['lu']:.0f}, SuperLU {ms(s16['splu'])} ms x "
                f"{s16['fact']['splu'] + s16['fact']['qr']:.0f}; {s16['fact']['qr']:.0f} fell back to QR)")
        rows.append(dict(case="d. 3D Newton", what=what, ours=s16["newton"], theirs=s16["floor"],
                         ratio=s16["newton"] / s16["floor"], goal=1.5, note="min of repetitions"))
        m = d["memory"]
        if "peak" in m:
            rows.append(dict(case="d. memory",
                             what=f"peak RSS of a 3D solve at {m['N']} intervals ({m['nv']} unknowns) in a fresh "
                             f"process (GB; after imports {m['base']:.2f} GB, after the build {m['built']:.2f} GB)",
                             ours=m["peak"], theirs=None, ratio=m["peak"], goal=0.6, unit="GB",
                             note="VmHWM of the solving process"))
    L += table(rows)
    if d:
        L += ["", "## d. Scaling (Newton from the same guess; min of repetitions)", "",
              "| model | N | unknowns | nnz(J) | build ms | Newton ms | iters | factorisations csparse/SuperLU/QR | "
              "floor ms | Newton/floor | one step ms | Jacobian ms | g ms | csparse LU ms (rel. residual) | QR ms | "
              "splu natural ms (rel. residual) | nnz(L+U) natural / COLAMD |",
              "|---|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
        for key in ("planar", "spatial"):
            for x in d[key]:
                L.append(f"| {key} | {x['N']} | {x['nv']} | {x['nnz']} | {ms(x['build'])} | {ms(x['newton'])} | "
                         f"{x['iter']} | {x['fact']['lu']:.0f}/{x['fact']['splu']:.0f}/{x['fact']['qr']:.0f} | "
                         f"{ms(x['floor'])} | {x['newton'] / x['floor']:.2f} | "
                         f"{ms(x['step'])} | {ms(x['J'])} | {ms(x['g'])} | {ms(x['lu'])} ({x['lu_rel']:.0e}) | "
                         f"{'' if not np.isfinite(x['qr']) else ms(x['qr'])} | {ms(x['fill']['NATURAL'][1])} "
                         f"({x['fill']['NATURAL'][2]:.0e}) | {x['fill']['NATURAL'][0]} / {x['fill']['COLAMD'][0]} |")
        L += ["", "Fitted exponents (time ~ N^p, least squares over N >= 200): " + "; ".join(
            f"{key}: build {d['exp_' + key]['build']:.2f}, Newton {d['exp_' + key]['newton']:.2f}, floor "
            f"{d['exp_' + key]['floor']:.2f}" for key in ("planar", "spatial")) + "."]
    for k, title in (("a", "a. planar cantilever"), ("b", "b. 3D Fig. 15 k = 5"), ("c", "c. sweep")):
        if k not in R:
            continue
        L += ["", f"## {title}: references and profiles", ""]
        for key in ("ref", "bvp"):
            if key in R[k]:
                L.append(f"- {key}: {R[k][key]}")
        for key in ("profile_solve", "profile_e2e", "profile"):
            if key in R[k]:
                what = key.replace("profile_", "") if key != "profile" else "sweep"
                L.append(f"- cProfile ({what}), top by cumulative time:")
                L += [f"  - `{line}`" for line in R[k][key]]
    L += ["", "## Notes (benchmarks/notes.md, written by hand; not regenerated)", ""]
    L += NOTES
    return "\n".join(L) + "\n"


NOTES: list = []   # filled from benchmarks/notes.md if present (explanations that need a human)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smoke run: fewer repetitions and sizes")
    ap.add_argument("--reps", type=int, default=None)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results.md"))
    ap.add_argument("--only", default="abcde", help="sections to run (letters a-e)")
    args = ap.parse_args(argv)
    args.reps = args.reps or (2 if args.quick else 5)
    import logging

    logging.disable(logging.WARNING)
    t0 = perf()
    loads = [f"start: {load()}"]
    log = lambda m: print(m, flush=True)
    R = {}
    if "a" in args.only:
        R["a"] = planar_section(args.reps, log)
        loads.append(f"after a: {load()}")
    if "b" in args.only:
        R["b"] = spatial_section(args.reps, log, args.quick)
        loads.append(f"after b: {load()}")
    if "c" in args.only:
        R["c"] = sweep_section(args.reps, log)
        loads.append(f"after c: {load()}")
    if "d" in args.only:
        R["d"] = scaling_section(log, args.quick)
        loads.append(f"after d: {load()}")
    if "e" in args.only:
        R["e"] = cli_section(max(2, args.reps // 2 + 1), log)
        loads.append(f"end: {load()}")
    notes = ROOT / "benchmarks" / "notes.md"
    if notes.exists():
        NOTES.extend(notes.read_text().splitlines())
    text = report(R, args, perf() - t0, loads)
    Path(args.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()

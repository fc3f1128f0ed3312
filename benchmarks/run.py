#!/usr/bin/env python
"""birod_ocp vs scipy.integrate.solve_bvp on the same BVPs at the same accuracy (issue 5, item 4).

Run from anywhere: ``python benchmarks/run.py [--reps 3] [--out benchmarks/results.md]``.
Not part of the test suite. One run measures, on this machine:

1. Cantilever (configs/cantilever-large-deflection.yaml): the planar birod scene (birod_ocp's
   planar model: states x, y, theta, nx, ny, m; algebraic u2, alpha; constants ahat-, ahat+, beta)
   against solve_bvp on the extensible elastica it reduces to (g = 1, diagonal beta):
   x' = a cos th, y' = a sin th, th' = m/K, m' = -a (cos th ny - sin th nx), a = 1 + (nx cos th +
   ny sin th)/k, nx = 0, ny = -P, k = k- + k+, K = K- + K+ + a^2 k- k+/(k- + k+) (5.26).
2. theta-equation (7.1) of a homogeneous 3D birod with Neumann ends, theta'' = -V'(theta),
   V = (g - U2) cos th - (1 - Gamma)/4 (1 - g + g^2) cos 2th (7.6), posed directly with the
   collocation core (BVP/Solver) on s in [0, 1] (rhs multiplied by L).

For each: a reference (birod_ocp Legendre 6 x 400 intervals, cross-checked against solve_bvp at
tol 1e-12), the cheapest setting of each solver reaching max error <= 1e-8 at its mesh nodes from
the same initial guess, wall times (best of --reps), ratios against the issue's targets, cost
growth from 200 to 1600 intervals, and the CasADi/IPOPT choices (expand, Hessian approximation,
linear solver) that move the numbers. Writes a markdown report (default benchmarks/results.md)
and prints it.
"""
from __future__ import annotations

import argparse
import io
import os
import platform
import sys
import time
from contextlib import redirect_stdout
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the working tree, not an installed copy

import casadi as ca  # noqa: E402
import numpy as np  # noqa: E402
import scipy  # noqa: E402
from scipy.integrate import solve_bvp  # noqa: E402

import birod_ocp  # noqa: E402
from birod_ocp import load_scenes, Problem  # noqa: E402
from birod_ocp.colloc.bvp import BVP, Guess  # noqa: E402
from birod_ocp.colloc.scheme import make_scheme  # noqa: E402
from birod_ocp.colloc.solve import Solver  # noqa: E402
from birod_ocp.colloc.transcription import Transcription  # noqa: E402
from birod_ocp.models import registry  # noqa: E402

perf = time.perf_counter
TARGET = 1e-8          # max abs error at the mesh nodes, against the reference
OCP_TOL = 1e-10        # birod_ocp residual tolerance (IPOPT tol 1e-11) for every timed solve
REF_TOL = 1e-12
N_LIST = [1, 2, 3, 4, 5, 6, 8, 10, 12, 16, 20, 24, 32, 40, 48, 64, 80, 96, 128, 160, 192, 256, 320, 384, 512]
DEGREES = range(2, 9)
SCHEMES = ("legendre", "radau")
BVP_TOLS = [1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 3e-6, 1e-6, 3e-7, 1e-7, 3e-8, 1e-8, 1e-9]
BVP_MESHES = [3, 5, 9, 17, 33, 65, 129, 257, 513]
SCALE_N = (200, 1600)
SCALE_SCHEME = ("legendre", 4)   # the scenes' default scheme, used for the scaling and option tables
MAX_NODES = 10**6
TABLE_ROWS = 8


# ----------------------------------------------------------------------------------------------
# the two problems
# ----------------------------------------------------------------------------------------------
class Case:
    """One BVP posed twice: as a birod_ocp BVP (build() -> bvp, guess, p) and for solve_bvp."""

    key: str
    title: str
    common: list            # indices of the birod_ocp states compared (solve_bvp's state order)
    common_names: tuple

    def build(self):
        raise NotImplementedError

    def sguess(self, s):
        raise NotImplementedError


class Cantilever(Case):
    key, title = "cantilever", "large-deflection cantilever (planar birod scene vs extensible elastica)"
    scene_file = ROOT / "configs" / "cantilever-large-deflection.yaml"

    def __init__(self):
        self.scene = load_scenes(str(self.scene_file))[0]
        rods = self.scene.data["rods"]
        km, kp = (rods[r]["stiffness"]["stretch"].value for r in ("minus", "plus"))
        Km, Kp = (rods[r]["stiffness"]["bend"].value for r in ("minus", "plus"))
        a = self.scene.data["attachment"]["distance"].value
        self.F = np.array(self.scene.data["boundary"]["end"]["force"], float)
        self.k, self.K = km + kp, Km + Kp + a**2 * km * kp / (km + kp)
        bvp, guess, _ = self.build()
        self.common_names = ("x", "y", "theta", "m")
        self.common = [bvp.x_names.index(n) for n in self.common_names]
        self._guess = guess

    def build(self):
        """Scene -> planar model -> BVP, guess, parameters (what Problem does before the NLP)."""
        model = registry.spec(self.scene.model).model(self.scene)
        bvp = model.bvp_cached
        return bvp, model.guess(), np.array([model.parameters[n] for n in bvp.p_names], float)

    def sguess(self, s):
        # the same initial guess as birod_ocp: the model's own (the straight reference shape)
        return np.asarray(self._guess.x(s))[self.common]

    def rhs(self, s, Y):
        _, _, th, m = Y
        nx, ny = self.F
        c, sn = np.cos(th), np.sin(th)
        al = 1 + (nx * c + ny * sn) / self.k
        return np.vstack([al * c, al * sn, m / self.K, -al * (c * ny - sn * nx)])

    def bc(self, Ya, Yb):
        return np.array([Ya[0], Ya[1], Ya[2], Yb[3]])

    def jac(self, s, Y):
        _, _, th, m = Y
        nx, ny = self.F
        c, sn = np.cos(th), np.sin(th)
        al = 1 + (nx * c + ny * sn) / self.k
        dal = (-nx * sn + ny * c) / self.k
        J = np.zeros((4, 4, np.size(th)))
        J[0, 2] = dal * c - al * sn
        J[1, 2] = dal * sn + al * c
        J[2, 3] = 1.0 / self.K
        J[3, 2] = -dal * (c * ny - sn * nx) - al * (-sn * ny - c * nx)
        return J

    def bc_jac(self, Ya, Yb):
        A, B = np.zeros((4, 4)), np.zeros((4, 4))
        A[0, 0] = A[1, 1] = A[2, 2] = 1.0
        B[3, 3] = 1.0
        return A, B


class Theta(Case):
    key, title = "theta", "3D theta-equation (7.1), Neumann ends (collocation core vs solve_bvp)"
    L, g, U2, Gamma, U0 = 18.0, 1.0, 3.0, 2.0 / 3.0, 0.2
    common, common_names = [0, 1], ("theta", "theta'")

    def V(self, th, cos=np.cos):
        return (self.g - self.U2) * cos(th) - (1 - self.Gamma) / 4 * (1 - self.g + self.g**2) * cos(2 * th)

    def dV(self, th, sin=np.sin):
        return -(self.g - self.U2) * sin(th) + (1 - self.Gamma) / 2 * (1 - self.g + self.g**2) * sin(2 * th)

    def d2V(self, th):
        return -(self.g - self.U2) * np.cos(th) + (1 - self.Gamma) * (1 - self.g + self.g**2) * np.cos(2 * th)

    def build(self):
        s, x = ca.SX.sym("s"), ca.SX.sym("x", 2)
        z, w, p = ca.SX.sym("z", 0), ca.SX.sym("w", 0), ca.SX.sym("p", 0)
        xa, xb = ca.SX.sym("xa", 2), ca.SX.sym("xb", 2)
        f = self.L * ca.vertcat(x[1], -self.dV(x[0], sin=ca.sin))
        bvp = BVP(s=s, x=x, z=z, w=w, p=p, f=f, h=ca.SX(0, 1), xa=xa, xb=xb,
                  r=ca.vertcat(xa[1] - self.U0, xb[1] - self.U0), x_names=("theta", "dtheta"))
        return bvp, Guess(x=self.sguess), None

    def sguess(self, s):
        s = np.atleast_1d(s)  # theta = 0.6 cos(pi S / L), S = L s
        return np.vstack([0.6 * np.cos(np.pi * s), -0.6 * np.pi / self.L * np.sin(np.pi * s)])

    def rhs(self, s, Y):
        return self.L * np.vstack([Y[1], -self.dV(Y[0])])

    def bc(self, Ya, Yb):
        return np.array([Ya[1] - self.U0, Yb[1] - self.U0])

    def jac(self, s, Y):
        J = np.zeros((2, 2, Y.shape[1]))
        J[0, 1] = self.L
        J[1, 0] = -self.L * self.d2V(Y[0])
        return J

    def bc_jac(self, Ya, Yb):
        A, B = np.zeros((2, 2)), np.zeros((2, 2))
        A[0, 1] = B[1, 1] = 1.0
        return A, B

    def first_integral(self, Y):
        return 0.5 * Y[1] ** 2 + self.V(Y[0])


# ----------------------------------------------------------------------------------------------
# runners
# ----------------------------------------------------------------------------------------------
def mesh_values(res_traj, mesh, idx):
    return np.asarray(res_traj.x(mesh))[idx]


def ocp_once(case, ref, scheme, d, N, expand=False, ipopt=None, resolves=0, method="auto"):
    """Build (model + NLP) and solve once (+ `resolves` more cold solves of the built NLP from the same
    guess, for the solve timing only); returns a dict of times and accuracy."""
    mesh = np.linspace(0.0, 1.0, N + 1)
    t0 = perf()
    bvp, guess, p = case.build()
    t1 = perf()
    solver = Solver(bvp, make_scheme(scheme, d), mesh, tolerance=OCP_TOL, expand=expand, ipopt=ipopt, method=method)
    t2 = perf()
    res = solver.solve(p, guess)
    t3 = perf()
    ipopt_s, call_s = float(res.timing["solve_s"]), t3 - t2
    post_s = call_s - ipopt_s  # residual check, trajectory, error estimate
    for _ in range(resolves):
        t4 = perf()
        again = solver.solve(p, guess)
        call_s = min(call_s, perf() - t4)
        ipopt_s = min(ipopt_s, float(again.timing["solve_s"]))
    err = float("inf")
    if res.trajectory is not None and res.success:
        err = float(np.abs(mesh_values(res.trajectory, mesh, case.common) - ref(mesh)).max())
    return {"model": t1 - t0, "nlp": t2 - t1, "build": t2 - t0, "ipopt": ipopt_s,
            "call": call_s, "post": post_s, "e2e": t3 - t0, "iter": res.iterations, "ok": bool(res.success),
            "status": res.status, "err": err, "nv": solver.size["variables"], "N": N, "scheme": scheme, "d": d,
            "expand": expand, "method": method, "used": res.method}


VARIANTS = (("auto", False), ("ipopt", False), ("ipopt", True))   # (solve.method, expand)
DEFAULT = "birod_ocp default (method auto -> Newton)"
SCALE_VARIANTS = ((DEFAULT, "auto", False), ("birod_ocp method=ipopt, expand=False", "ipopt", False),
                  ("birod_ocp method=ipopt, expand=True", "ipopt", True))


def vlabel(r):
    """The solver variant of a timing row."""
    if r.get("method", "auto") == "auto":
        return f"method auto ({r.get('used', '?')})"
    return f"method ipopt, expand={r['expand']}"


def best(runs):
    """Best (min) of each timing over repetitions; the rest from the last run."""
    out = dict(runs[-1])
    for k in ("model", "nlp", "build", "ipopt", "call", "post", "e2e", "time"):
        if k in out:
            out[k] = min(r[k] for r in runs)
    out["reps"] = len(runs)
    return out


def ocp_best(case, ref, scheme, d, N, reps, **kw):
    """reps builds, each solved twice: build and e2e best of reps, solve best of 2 reps."""
    return best([ocp_once(case, ref, scheme, d, N, resolves=1, **kw) for _ in range(reps)])


def bvp_once(case, ref, tol, m, jac=False):
    s = np.linspace(0.0, 1.0, m)
    Y0 = case.sguess(s)
    kw = {"fun_jac": case.jac, "bc_jac": case.bc_jac} if jac else {}
    t0 = perf()
    sol = solve_bvp(case.rhs, case.bc, s, Y0, tol=tol, max_nodes=MAX_NODES, **kw)
    t = perf() - t0
    err = float(np.abs(sol.y - ref(sol.x)).max()) if sol.success else float("inf")
    return {"time": t, "ok": bool(sol.success), "err": err, "nodes": int(sol.x.size), "tol": tol, "m": m,
            "status": int(sol.status), "sol": sol}


def bvp_best(case, ref, tol, m, reps, jac=False):
    """Best of 2 reps calls (as many samples as birod_ocp's solve timing)."""
    return best([bvp_once(case, ref, tol, m, jac=jac) for _ in range(2 * reps)])


# ----------------------------------------------------------------------------------------------
# stages
# ----------------------------------------------------------------------------------------------
def reference(case, log):
    bvp, guess, p = case.build()
    mesh = np.linspace(0.0, 1.0, 401)
    solver = Solver(bvp, make_scheme("legendre", 6), mesh, tolerance=REF_TOL)
    res = solver.solve(p, guess)
    if not res.success:
        raise SystemExit(f"{case.key}: reference solve failed: {res.message}")
    traj = res.trajectory
    ref = lambda s: np.asarray(traj.x(np.asarray(s, float)))[case.common]
    s = np.linspace(0.0, 1.0, 1001)
    for tol in (1e-12, 1e-11, 1e-10):  # solve_bvp's residual may not reach 1e-12 in double precision
        sb = solve_bvp(case.rhs, case.bc, s, case.sguess(s), tol=tol, max_nodes=200_000)
        if sb.success:
            break
    xdiff = float(np.abs(sb.y - ref(sb.x)).max()) if sb.success else float("inf")
    info = {"ref": ref, "traj": traj, "res": res, "scipy": sb, "xdiff": xdiff, "scipy_tol": tol,
            "desc": f"birod_ocp Legendre 6 x 400 intervals ({res.nlp['variables']} unknowns, max residual "
                    f"{res.max_residual:.1e}); solve_bvp tol {tol:g}: {sb.x.size} nodes, status {sb.status}; "
                    f"max |difference| at solve_bvp's nodes {xdiff:.1e}"}
    log(f"[{case.key}] reference: {info['desc']}")
    if xdiff > 1e-9:
        raise SystemExit(f"{case.key}: the two references disagree ({xdiff:.2e}): not the same solution")
    return info


def cantilever_api_check(case, refinfo, log):
    """Problem(scene).solve() (scene as written) vs solve_bvp tol 1e-12: end position."""
    prob = Problem(case.scene)
    res = prob.solve()
    end = np.array(res.summary["end_position"])
    sb = refinfo["scipy"]
    d = float(np.abs(end - sb.sol(1.0)[:2]).max())
    line = (f"Problem(scene).solve() as written ({res.nlp['scheme']} {res.nlp['degree']} x {res.nlp['intervals']}): "
            f"end_position = ({end[0]:.12f}, {end[1]:.12f}); solve_bvp tol {refinfo['scipy_tol']:g}: "
            f"({sb.sol(1.0)[0]:.12f}, {sb.sol(1.0)[1]:.12f}); max |difference| {d:.1e} "
            f"({'<= 1e-8: same solution' if d <= 1e-8 else 'NOT within 1e-8'}); end angle {res.summary['end_angle']:.4f} rad")
    log(f"[{case.key}] {line}")
    if d > 1e-8:
        raise SystemExit("cantilever: birod_ocp and solve_bvp disagree; stopping")
    return line


def theta_branch(case, refinfo, log):
    traj, sb = refinfo["traj"], refinfo["scipy"]
    s = np.linspace(0.0, 1.0, 4001)
    Y = np.asarray(traj.x(s))
    E = case.first_integral(Y)
    Es = case.first_integral(sb.y)
    zeros = int(np.sum(np.diff(np.sign(Y[0])) != 0))
    line = (f"branch: theta(0) = {Y[0, 0]:.10f}, theta(L) = {Y[0, -1]:.10f}, max|theta| = {np.abs(Y[0]).max():.4f}, "
            f"{zeros} zero crossings; first integral theta'^2/2 + V = {E.mean():.12f}, spread along the "
            f"reference {E.max() - E.min():.1e}, along solve_bvp {Es.max() - Es.min():.1e}")
    log(f"[{case.key}] {line}")
    return line


def search_ocp(case, ref, log):
    """Smallest N per (scheme, degree) reaching TARGET (one solve per candidate)."""
    found, trail = {}, []
    passes = lambda r: r["ok"] and r["err"] <= TARGET
    for scheme in SCHEMES:
        for d in DEGREES:
            order = 2 * d if scheme == "legendre" else 2 * d - 1
            tried, hit, i = {}, None, 0

            def run(N):
                tried[N] = ocp_once(case, ref, scheme, d, N)
                trail.append(tried[N])
                return tried[N]

            while True:
                r = run(N_LIST[i])
                if passes(r):
                    hit, j = N_LIST[i], i - 1
                    while j >= 0 and N_LIST[j] not in tried and passes(run(N_LIST[j])):  # overshot?
                        hit, j = N_LIST[j], j - 1
                    break
                if i == len(N_LIST) - 1:
                    break
                nxt = i + 1
                if r["ok"] and np.isfinite(r["err"]) and r["err"] > 0:  # jump ahead by the scheme's order
                    need = N_LIST[i] * (r["err"] / TARGET) ** (1.0 / order)
                    nxt = max(nxt, min(int(np.searchsorted(N_LIST, 0.85 * need)), len(N_LIST) - 1))
                i = nxt
            found[(scheme, d)] = tried[hit] if hit is not None else None
            msg = f"N = {hit}" if hit is not None else f"not reached with N <= {N_LIST[-1]}"
            log(f"[{case.key}] search birod_ocp {scheme} {d}: {msg} (tried {sorted(tried)})")
    return found, trail


def search_bvp(case, ref, reps, log):
    grid = []
    for tol in BVP_TOLS:
        for m in BVP_MESHES:
            grid.append(bvp_once(case, ref, tol, m))
    ok = [r for r in grid if r["ok"] and r["err"] <= TARGET]
    if not ok:
        raise SystemExit(f"{case.key}: solve_bvp never reached {TARGET}")
    ok.sort(key=lambda r: r["time"])
    timed = [bvp_best(case, ref, r["tol"], r["m"], reps) for r in ok[:6]]
    timed.sort(key=lambda r: r["time"])
    b = timed[0]
    log(f"[{case.key}] search solve_bvp: {len(ok)}/{len(grid)} settings reach {TARGET:g}; cheapest tol {b['tol']:g}, "
        f"initial mesh {b['m']}, {b['nodes']} nodes, err {b['err']:.1e}, {b['time'] * 1e3:.2f} ms")
    bj = bvp_best(case, ref, b["tol"], b["m"], reps, jac=True)
    return b, timed, grid, bj


# ----------------------------------------------------------------------------------------------
# report
# ----------------------------------------------------------------------------------------------
def ms(t):
    return f"{t * 1e3:.1f}" if t < 10 else f"{t * 1e3:.0f}"


def verdict(x, limit):
    return f"**{x:.2f}x** ({'met' if x <= limit else 'NOT met'}, target <= {limit:g})"


def machine(reps):
    try:
        cpu = next(l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name"))
    except Exception:
        cpu = platform.processor() or "unknown"
    nproc = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    load = os.getloadavg() if hasattr(os, "getloadavg") else ("?",) * 3
    return [f"- machine: {cpu}, nproc = {nproc}, {platform.system()} {platform.release()}",
            f"- python {platform.python_version()}, casadi {ca.__version__}, scipy {scipy.__version__}, "
            f"numpy {np.__version__}, birod_ocp {getattr(birod_ocp, '__version__', '?')} (working tree {ROOT})",
            f"- load average at start {load[0]:.2f} / {load[1]:.2f} / {load[2]:.2f} (other jobs may share the 2 cores: "
            f"timings are minima to filter them); time.perf_counter; build and end-to-end: best of {reps} "
            f"builds; solve: best of {2 * reps} cold solves from the same guess (each build solved twice); "
            f"solve_bvp: best of {2 * reps} calls"]


def case_report(case, R, reps):
    L = []
    add = L.append
    add(f"## {case.title}\n")
    for line in R["checks"]:
        add(f"- {line}")
    add(f"- reference: {R['ref']['desc']}")
    add(f"- error = max over the states {', '.join(case.common_names)} and the solver's mesh nodes of "
        f"|value - reference|; target <= {TARGET:g}; birod_ocp solves with tolerance {OCP_TOL:g} (residuals)")
    b, bj = R["bvp"], R["bvp_jac"]
    add("")
    add("### Cheapest settings reaching the target, same initial guess\n")
    add("| solver | setting | unknowns | iters | error | build ms (model + NLP) | solve ms | post ms | end-to-end ms "
        "| solve / solve_bvp | e2e / solve_bvp |")
    add("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    add(f"| solve_bvp | tol {b['tol']:g}, initial mesh {b['m']} -> {b['nodes']} nodes | {b['nodes'] * len(case.common)} "
        f"| | {b['err']:.1e} | 0 | {ms(b['time'])} | 0 | {ms(b['time'])} | 1 | 1 |")
    add(f"| solve_bvp + analytic fun_jac/bc_jac | same | {bj['nodes'] * len(case.common)} | | {bj['err']:.1e} | 0 | "
        f"{ms(bj['time'])} | 0 | {ms(bj['time'])} | {bj['time'] / b['time']:.2f} | {bj['time'] / b['time']:.2f} |")

    def row(lab, r):
        post = r["post"]
        add(f"| {lab} | {r['scheme']} {r['d']} x {r['N']} intervals, {vlabel(r)} | {r['nv']} | {r['iter']} | "
            f"{r['err']:.1e} | {ms(r['build'])} ({ms(r['model'])} + {ms(r['nlp'])}) | {ms(r['ipopt'])} | {ms(max(post, 0.0))} | "
            f"{ms(r['e2e'])} | "
            f"{r['ipopt'] / b['time']:.2f} | {r['e2e'] / b['time']:.2f} |")

    by_solve = sorted(R["ocp"], key=lambda r: r["ipopt"])
    shown = by_solve[:TABLE_ROWS]
    if R["best_e2e"] not in shown:
        shown.append(R["best_e2e"])
    for r in shown:
        mark = " (fastest solve)" if r is R["best_solve"] else ""
        mark += " (fastest e2e)" if r is R["best_e2e"] else ""
        row(f"birod_ocp{mark}", r)
    mins = sorted({(r["scheme"], r["d"], r["N"]) for r in R["ocp"]})
    add(f"\nSmallest N reaching {TARGET:g} per scheme and degree (all timed with method auto, and ipopt with expand False and True; the "
        f"{len(shown)} fastest solves shown): " + ", ".join(f"{s_} {d_}: {N_}" for s_, d_, N_ in mins) + ".")
    missing = [f"{s} {d}" for (s, d), v in R["found"].items() if v is None]
    if missing:
        add(f"\nNot reaching {TARGET:g} with N <= {N_LIST[-1]}: {', '.join(missing)}.")
    bs, be = R["best_solve"], R["best_e2e"]
    add("")
    bd = R["best_solve_default"]
    add(f"- solve ratio (birod_ocp solver call / solve_bvp time) at equal accuracy: {verdict(bs['ipopt'] / b['time'], 0.5)} "
        f"({vlabel(bs)}); with the library default (method auto): {verdict(bd['ipopt'] / b['time'], 0.5)} "
        f"({bd['scheme']} {bd['d']} x {bd['N']})")
    add(f"- end-to-end ratio (model + NLP construction + solve call) at equal accuracy: {verdict(be['e2e'] / b['time'], 1.0)}")
    # scaling
    add("\n### Cost growth, " + f"{SCALE_SCHEME[0]} {SCALE_SCHEME[1]}, N = {SCALE_N[0]} and {SCALE_N[1]} intervals\n")
    add("| solver | intervals | unknowns | iters | error | build ms | solve ms | end-to-end ms |")
    add("|---|---:|---:|---:|---:|---:|---:|---:|")
    for lab, rs in R["scale"].items():
        for r in rs:
            add(f"| {lab} | {r['N']} | {r['nv']} | {r['iter']} | {r['err']:.1e} | {ms(r['build'])} | {ms(r['ipopt'])} | "
                f"{ms(r['e2e'])} |")
    for lab, rs in R["scale_bvp"].items():
        for r in rs:
            add(f"| {lab} (tol {r['tol']:g}) | {r['m'] - 1} -> {r['nodes'] - 1} | {r['nodes'] * len(case.common)} | | "
                f"{r['err']:.1e} | 0 | {ms(r['time'])} | {ms(r['time'])} |")
    add("")
    add("| solver | time(1600)/time(200): build | solve | end-to-end |")
    add("|---|---:|---:|---:|")
    for lab, (r0, r1) in R["scale"].items():
        add(f"| {lab} | {r1['build'] / r0['build']:.1f} | {r1['ipopt'] / r0['ipopt']:.1f} | {r1['e2e'] / r0['e2e']:.1f} |")
    for lab, (r0, r1) in R["scale_bvp"].items():
        add(f"| {lab} | | {r1['time'] / r0['time']:.1f} | {r1['time'] / r0['time']:.1f} |")
    dflt = R["scale"][DEFAULT]
    add("")
    add(f"- birod_ocp (default) solve growth 1600/200: {verdict(dflt[1]['ipopt'] / dflt[0]['ipopt'], 10)}; "
        f"end-to-end growth: {verdict(dflt[1]['e2e'] / dflt[0]['e2e'], 10)}")
    r200 = dflt[0]
    b200 = R["scale_bvp"]["solve_bvp, same intervals"][0]
    add(f"- end to end at equal mesh, N = {r200['N']} ({SCALE_SCHEME[0]} {SCALE_SCHEME[1]}, error {r200['err']:.0e}) vs "
        f"solve_bvp on {b200['m']} initial nodes (error {b200['err']:.0e}): {verdict(r200['e2e'] / b200['time'], 1.0)}")
    # options
    add(f"\n### CasADi / IPOPT choices at N = {SCALE_N[0]} ({SCALE_SCHEME[0]} {SCALE_SCHEME[1]})\n")
    add("| variant | status | iters | build ms | solve ms | end-to-end ms | solve vs default |")
    add("|---|---|---:|---:|---:|---:|---:|")
    base = R["options"][0][1]
    for lab, r in R["options"]:
        st = r.get("status", "success" if r["ok"] else "failed")
        add(f"| {lab} | {st} | {r['iter'] if r['ok'] else ''} | {ms(r['build'])} | {ms(r['ipopt'])} | {ms(r['e2e'])} | "
            f"{r['ipopt'] / base['ipopt']:.2f} |")
    add("")
    add("### What moved the numbers (this run)\n")
    for line in findings(case, R):
        add(f"- {line}")
    add("")
    return L


def findings(case, R):
    out = []
    sc = R["scale"]
    d0, d1 = sc[DEFAULT]
    i0, i1 = sc["birod_ocp method=ipopt, expand=False"]
    e0, e1 = sc["birod_ocp method=ipopt, expand=True"]
    out.append(f"damped Newton on the square system (the default for equilibria, colloc/newton.py) vs IPOPT on the same "
               f"NLP: solve x{d0['ipopt'] / i0['ipopt']:.2f} at N = {d0['N']} and x{d1['ipopt'] / i1['ipopt']:.2f} at "
               f"N = {d1['N']} (vs IPOPT expand=False), x{d0['ipopt'] / e0['ipopt']:.2f} / x{d1['ipopt'] / e1['ipopt']:.2f} "
               f"(vs IPOPT expand=True); build x{d0['build'] / i0['build']:.2f} / x{d1['build'] / i1['build']:.2f} "
               f"(no Hessian of the Lagrangian, no KKT system; IPOPT is built only if Newton fails)")
    out.append(f"IPOPT, expand=True (SX graph) vs expand=False (mapped SX interval Function inside an MX graph): "
               f"IPOPT time x{e0['ipopt'] / i0['ipopt']:.2f} at N = {i0['N']} and x{e1['ipopt'] / i1['ipopt']:.2f} at "
               f"N = {i1['N']}; build x{e0['build'] / i0['build']:.1f} and x{e1['build'] / i1['build']:.1f}")
    opts = dict(R["options"])
    for lab in ("ipopt, expand=False, hessian_approximation=limited-memory",
                "ipopt, expand=True, hessian_approximation=limited-memory",
                "ipopt, expand=True, mumps_pivot_order=6 (QAMD)", "ipopt, expand=True, linear_solver=spral"):
        r = opts[lab]
        ref_ = opts["ipopt, expand=False"] if "expand=False" in lab else opts["ipopt, expand=True"]
        out.append(f"{lab}: IPOPT time x{r['ipopt'] / ref_['ipopt']:.2f} vs the same expand setting with the defaults "
                   f"({r['iter']} iterations, {r['status']})")
    ma = opts["ipopt, expand=True, linear_solver=ma27 (HSL)"]
    if not ma["ok"]:
        out.append("linear_solver=ma27: not available in this CasADi build (no HSL library)")
    be = R["best_e2e"]
    out.append(f"where the end-to-end time goes at the fastest end-to-end setting ({be['scheme']} {be['d']} x {be['N']}, "
               f"{vlabel(be)}): model {ms(be['model'])} ms, solver construction {ms(be['nlp'])} ms, solve "
               f"{ms(be['ipopt'])} ms, post-processing in Solver.solve (residual check, trajectory, error estimate) "
               f"{ms(be['post'])} ms, against {ms(R['bvp']['time'])} ms for solve_bvp")
    return out


def summary_report(cases, results):
    L = ["## Targets\n", "| problem | solve <= 0.5x solve_bvp (equal accuracy; best / library default) | "
         "e2e <= 1x (equal accuracy) | "
         "e2e <= 1x (equal mesh, N = 200) | "
         "time(1600)/time(200) <= 10 (solve, e2e) |", "|---|---|---|---|---|"]
    for case in cases:
        R = results[case.key]
        b = R["bvp"]
        dflt = R["scale"][DEFAULT]
        b200 = R["scale_bvp"]["solve_bvp, same intervals"][0]
        f = lambda x, lim: f"{x:.2f} {'met' if x <= lim else 'NOT met'}"
        L.append(f"| {case.key} | {f(R['best_solve']['ipopt'] / b['time'], 0.5)} / "
                 f"{f(R['best_solve_default']['ipopt'] / b['time'], 0.5)} | {f(R['best_e2e']['e2e'] / b['time'], 1)} | "
                 f"{f(dflt[0]['e2e'] / b200['time'], 1)} | {f(dflt[1]['ipopt'] / dflt[0]['ipopt'], 10)}, "
                 f"{f(dflt[1]['e2e'] / dflt[0]['e2e'], 10)} |")
    L.append("")
    return L


# ----------------------------------------------------------------------------------------------
def run_case(case, reps, log):
    R = {"checks": []}
    ref = reference(case, log)
    R["ref"] = ref
    if isinstance(case, Cantilever):
        R["checks"].append(cantilever_api_check(case, ref, log))
    else:
        R["checks"].append(theta_branch(case, ref, log))
    f = ref["ref"]
    # cheapest settings
    R["bvp"], R["bvp_timed"], R["bvp_grid"], R["bvp_jac"] = search_bvp(case, f, reps, log)
    found, R["trail"] = search_ocp(case, f, log)
    R["found"] = found
    R["ocp"] = []
    for (scheme, d), r in found.items():
        if r is None:
            continue
        for meth, ex in VARIANTS:
            t = ocp_best(case, f, scheme, d, r["N"], reps, expand=ex, method=meth)
            R["ocp"].append(t)
            log(f"[{case.key}] timed birod_ocp {scheme} {d} x {r['N']} {vlabel(t)}: build {ms(t['build'])} ms, "
                f"solve {ms(t['ipopt'])} ms, e2e {ms(t['e2e'])} ms, err {t['err']:.1e}, {t['status']}")
    R["ocp"] = [t for t in R["ocp"] if t["ok"] and t["err"] <= TARGET]
    if not R["ocp"]:
        raise SystemExit(f"{case.key}: birod_ocp never reached the target")
    R["best_solve"] = min(R["ocp"], key=lambda r: r["ipopt"])
    R["best_solve_default"] = min((r for r in R["ocp"] if r["method"] == "auto"), key=lambda r: r["ipopt"])
    R["best_e2e"] = min(R["ocp"], key=lambda r: r["e2e"])
    # scaling
    sch, d = SCALE_SCHEME
    R["scale"] = {}
    for lab, meth, ex in SCALE_VARIANTS:
        R["scale"][lab] = [ocp_best(case, f, sch, d, N, reps, expand=ex, method=meth) for N in SCALE_N]
        for r in R["scale"][lab]:
            log(f"[{case.key}] scale {lab} N={r['N']}: build {ms(r['build'])} ms, solve {ms(r['ipopt'])} ms, "
                f"e2e {ms(r['e2e'])} ms, {r['iter']} iters, {r['status']}")
    R["scale_bvp"] = {
        "solve_bvp, same intervals": [bvp_best(case, f, 1e-3, N + 1, reps) for N in SCALE_N],
        "solve_bvp, same unknowns": [bvp_best(case, f, 1e-3, N * (d + 1) + 1, reps) for N in SCALE_N],
    }
    # options at N = SCALE_N[0]
    N = SCALE_N[0]
    variants = [(DEFAULT, False, {}), ("ipopt, expand=False", False, {}), ("ipopt, expand=True", True, {}),
                ("ipopt, expand=False, hessian_approximation=limited-memory", False, {"hessian_approximation": "limited-memory"}),
                ("ipopt, expand=True, hessian_approximation=limited-memory", True, {"hessian_approximation": "limited-memory"}),
                ("ipopt, expand=True, mumps_pivot_order=6 (QAMD)", True, {"mumps_pivot_order": 6}),
                ("ipopt, expand=True, linear_solver=spral", True, {"linear_solver": "spral"}),
                ("ipopt, expand=True, linear_solver=ma27 (HSL)", True, {"linear_solver": "ma27"})]
    R["options"] = []
    for lab, ex, opts in variants:
        if lab == DEFAULT:
            r = R["scale"][DEFAULT][0]
        elif lab in ("ipopt, expand=False", "ipopt, expand=True"):
            r = R["scale"][f"birod_ocp method={lab}"][0]
        else:
            with redirect_stdout(io.StringIO()):  # linear-solver banners
                r = ocp_best(case, f, sch, d, N, 1 if "ma27" in lab else reps, expand=ex, ipopt=opts, method="ipopt")
            if "ma27" in lab and not r["ok"]:
                r["status"] = f"{r['status']} (HSL library not available)"
        R["options"].append((lab, r))
        log(f"[{case.key}] option {lab}: build {ms(r['build'])} ms, solve {ms(r['ipopt'])} ms, {r.get('status')}")
    return R


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=3, help="repetitions per timing (best of); default 3")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results.md"))
    ap.add_argument("--only", choices=("cantilever", "theta"), help="run one problem only")
    args = ap.parse_args(argv)
    t_start = perf()
    head = machine(args.reps)
    log = lambda msg: print(msg, file=sys.stderr, flush=True)
    cases = [c for c in (Cantilever(), Theta()) if args.only in (None, c.key)]
    results = {}
    for case in cases:
        results[case.key] = run_case(case, args.reps, log)
    L = ["# Benchmarks: birod_ocp vs scipy.integrate.solve_bvp\n",
         f"Generated by `python benchmarks/run.py` ({time.strftime('%Y-%m-%d %H:%M')}, {perf() - t_start:.0f} s).\n"]
    L += head
    L += ["",
          "Definitions. *build* = scene -> model -> BVP (cantilever) plus `Solver(...)` (transcription; "
          "Newton Jacobian assembly for method auto, `nlpsol` set-up for method ipopt); *solve* = the solver "
          "call (`res.timing['solve_s']`: damped Newton for method auto on these square systems, IPOPT for "
          "method ipopt); "
          "*post* = the rest of the `Solver.solve` call (guess packing, residual check, trajectory, "
          "error estimate); *end-to-end* = build + the whole `Solver.solve` call. solve_bvp has no build step: its time is the `solve_bvp` call (finite-difference "
          "Jacobians unless stated). Both start from the same initial guess sampled on their own nodes "
          "(cantilever: the model's straight reference shape; theta: 0.6 cos(pi S/L)).", ""]
    L += summary_report(cases, results)
    for case in cases:
        L += case_report(case, results[case.key], args.reps)
    load = os.getloadavg() if hasattr(os, "getloadavg") else ("?",) * 3
    L.append(f"Load average at the end: {load[0]:.2f} / {load[1]:.2f} / {load[2]:.2f}.")
    text = "\n".join(L) + "\n"
    Path(args.out).write_text(text)
    print(text)
    log(f"wrote {args.out} in {perf() - t_start:.0f} s")


if __name__ == "__main__":
    main()

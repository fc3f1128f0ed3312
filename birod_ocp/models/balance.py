"""Physical consistency of a solution, independent of the NLP's scaling (issue 17, item 4).

The residual check of colloc/solve.py divides every equation by a physical scale (forces by the
largest small-strain stiffness). When the stiffness dwarfs the loads, a residual of 1e-13 still
allows force errors of 1e-13 x stiffness: with E = 1e40 the README's planar example reported a
start force of [5.2e6, 2.0e7] where the balance demands the load's resultant [0, -0.01], and was
called a success. So success also requires that the reported stresses balance the applied
loads, to a tolerance relative to the loads themselves:

    force   n(L) - n(0) + int_0^L f dS = 0                                   (3.28) integrated
    moment  m(L) - m(0) + [r x n]_0^L + int_0^L (r x f + l) dS = 0         (3.29)/(5.9)/(I.13)

(the moment form follows from m' + r' x n + l = 0 and (r x n)' = r' x n - r x f; it uses the
positions, not r', so it is a second, independent route to the ODE the NLP integrates), plus the
prescribed end loads: n(L) = F_end, n(0) = -F_start, m likewise (loads applied ON the birod).
Integrals are Gauss-Legendre quadratures (GAUSS_POINTS per mesh interval) of the sampled outputs
and the scene's load expressions, accurate far beyond BALANCE_RTOL for smooth loads.

Kernels (pure, numpy arrays; k = number of quadrature points):
  force_balance(n0 (c,), nL (c,), w (k,), f (c, k))                  -> (c,) residual
  moment_balance_2d(m0, mL, r0 (2,), rL (2,), n0 (2,), nL (2,), w, r (2, k), f (2, k), l (k,))
  moment_balance_3d(A0 (3,), AL (3,), r0, rL, N0, NL, w, r (3, k), f (3, k), l (3, k))
The model adapters (`line_balance`, `planar_balance`, `spatial_balance`) read the samples and the
scene's loads at the result's parameter values; each model declares its own (ModelSpec.balance).
"""
from __future__ import annotations

import numpy as np

from ..expr import Expr, nominal
from ..result import physically_inconsistent
from . import spatial_ends as E  # which end conditions hold what (the spatial model's own rules)
from .base import output_probe, probed_outputs

__all__ = ["force_balance", "moment_balance_2d", "moment_balance_3d", "check_balance", "finite_record",
           "physical_check", "balance_probes", "balance_points", "line_balance", "planar_balance",
           "spatial_balance", "BALANCE_RTOL", "RATIO_MAX"]

EPS = np.finfo(float).eps
# The reported stresses must balance the loads to this fraction of the load (and stress) scale.
# Measured on every config in configs/ at its own mesh: relative balance errors 1e-16 .. 1e-10
# (collocation integrates smooth loads to O(h^2d)); a wrong answer is off by O(1) or more.
BALANCE_RTOL = 1e-6
# A looser solve.tolerance loosens the check with it (the user accepted that accuracy), up to
# BALANCE_RTOL_MAX: an answer 0.1 % off the loads' balance is never called a success. (Fuzzing:
# solve.tolerance 0.01 gave Newton points 4e-4 off the balance; 293 gave 2e-5.)
BALANCE_RTOL_MAX = 1e-3
# Stiffness-to-load ratio above which double precision cannot resolve the load: stresses are
# carried with an absolute resolution of ~eps x stiffness, i.e. 2e-2 of the load at 1e14.
RATIO_MAX = 1e14
# Absolute floor for unloaded birods only (nothing to resolve): what the solver's residual
# criterion allows, solve.tolerance x the stiffness scale per mesh interval (the end stresses of
# a free end are the sum of the intervals' continuity residuals), at least FLOOR_ULPS ulps.
FLOOR_ULPS = 64
GAUSS_POINTS = 6
_GAUSS = np.polynomial.legendre.leggauss(GAUSS_POINTS)  # (nodes, weights) on [-1, 1]


# -- kernels --------------------------------------------------------------------------------------
def force_balance(n0, nL, w, f):
    """n(L) - n(0) + sum_k w_k f_k: the integrated force balance n' + f = 0, shape (c,)."""
    return np.asarray(nL, float) - np.asarray(n0, float) + np.asarray(f, float) @ np.asarray(w, float)


def _cross2(a, b):
    return a[0] * b[1] - a[1] * b[0]


def moment_balance_2d(m0, mL, r0, rL, n0, nL, w, r, f, l):
    """m(L) - m(0) + [r x n]_0^L + int (r x f + l) dS for planar rods (5.9); a scalar."""
    r, f = np.asarray(r, float), np.asarray(f, float)
    return (mL - m0 + _cross2(rL, nL) - _cross2(r0, n0)
            + float(np.dot(_cross2(r, f) + np.asarray(l, float), w)))


def moment_balance_3d(A0, AL, r0, rL, N0, NL, w, r, f, l):
    """A(L) - A(0) + [r x N]_0^L + int (r x F + L) ds0 (I.13), shape (3,); A the moment about r."""
    r, f, l = (np.asarray(v, float) for v in (r, f, l))
    return (np.asarray(AL) - np.asarray(A0) + np.cross(rL, NL) - np.cross(r0, N0)
            + (np.cross(r.T, f.T).T + l) @ np.asarray(w, float))


# -- quadrature ------------------------------------------------------------------------------------
def _nodes(mesh):
    """Gauss-Legendre nodes and weights in sigma on every mesh interval: (k,), (k,)."""
    x, w = _GAUSS
    a, h = np.asarray(mesh[:-1]), np.diff(mesh)
    s = (a[:, None] + h[:, None] * (x[None, :] + 1) / 2).ravel()
    return s, (h[:, None] * w[None, :] / 2).ravel()


def _eval(expr, s0, env):
    with np.errstate(all="ignore"):
        return np.broadcast_to(np.asarray(expr.evaluate(**env, s0=s0), float), s0.shape)


def _val(v, env):
    """A scene number, or an NLP parameter at the result's value; lists elementwise."""
    if isinstance(v, (list, tuple)):
        return np.array([_val(x, env) for x in v], float)
    return float(v.evaluate(**env)) if isinstance(v, Expr) else float(v)


def balance_points(mesh) -> np.ndarray:
    """Where the balance checks read the outputs: sigma = 0, the Gauss-Legendre nodes of every
    mesh interval (_nodes), sigma = 1; (N GAUSS_POINTS + 2,)."""
    return np.concatenate([[0.0], _nodes(mesh)[0], [1.0]])


# the outputs each model adapter reads (at the ends and the quadrature nodes)
READS = {"line_balance": ("s0", "dS_ds0", "N3"),
         "planar_balance": ("s0", "dS_dsigma", "nx", "ny", "x", "y", "m"),
         "spatial_balance": ("s0", "Nx", "Ny", "Nz", "Ax", "Ay", "Az", "x_minus", "y_minus", "z_minus")}


def balance_probes(model, adapter) -> tuple:
    """The probe (colloc.evaluation) of the outputs `adapter` reads (READS) at balance_points,
    evaluated by the solver with each result; none without a balance check (ModelSpec.balance)."""
    return () if adapter is None else (output_probe(model, "balance", balance_points, READS[adapter.__name__]),)


def _samples(model, res, adapter):
    mesh = res.trajectory.mesh
    _, w = _nodes(mesh)
    out = probed_outputs(model, res, "balance", balance_points(mesh), READS[adapter])
    ends = {k: (v[0], v[-1]) for k, v in out.items()}
    inner = {k: v[1:-1] for k, v in out.items()}
    env = {**res.parameters, "t": float(res.parameters.get("t", model.data["growth"]["time"]))}
    return ends, inner, w, env


# -- model adapters: [(name, residual, load scale)], end stresses (force units), the stiffness
#    scale (the largest force scale the NLP carries), the lever arm (length) -------------------------
def line_balance(model, res):
    d = model.data
    ends, q, w, t = _samples(model, res, "line_balance")
    F = (d.get("loads") or {}).get("force")
    f = _eval(F, q["s0"], t) if F is not None else np.zeros_like(q["s0"])
    wS = w * model.L0m * q["dS_ds0"]  # dS = L0- dS/ds0 dsigma
    N0, NL = ends["N3"]
    checks = [("force", force_balance([N0], [NL], wS, f[None, :]), np.abs(f) @ np.abs(wS))]
    for end, sgn, val in (("start", -1.0, N0), ("end", 1.0, NL)):
        P = d["boundary"][end].get("force")
        if P is not None:
            checks.append((f"{end} force", np.array([val - sgn * _val(P, t)]), abs(_val(P, t))))
    return checks, [abs(N0), abs(NL)], float(model.k_ref), model.L0m


def planar_balance(model, res):
    d = model.data
    ends, q, w, t = _samples(model, res, "planar_balance")
    loads = d.get("loads") or {}
    s0 = q["s0"]
    f = np.vstack([_eval(e, s0, t) for e in loads["force"]]) if loads.get("force") else np.zeros((2, s0.size))
    lm = _eval(loads["moment"], s0, t) if loads.get("moment") is not None else np.zeros(s0.size)
    wS = w * q["dS_dsigma"]
    n0 = np.array([ends["nx"][0], ends["ny"][0]])
    nL = np.array([ends["nx"][1], ends["ny"][1]])
    r0 = np.array([ends["x"][0], ends["y"][0]])
    rL = np.array([ends["x"][1], ends["y"][1]])
    r = np.vstack([q["x"], q["y"]])
    m0, mL = ends["m"]
    lever = max(float(np.abs(r).max(initial=0.0)), np.abs(r0).max(), np.abs(rL).max(), model.L0m)
    f_sc = float(np.linalg.norm(f, axis=0) @ np.abs(wS))
    checks = [("force", force_balance(n0, nL, wS, f), f_sc),
              ("moment", np.array([moment_balance_2d(m0, mL, r0, rL, n0, nL, wS, r, f, lm)]),
               lever * f_sc + float(np.abs(lm) @ np.abs(wS)))]
    if not model.closed:
        for end, sgn, n_e, m_e in (("start", -1.0, n0, m0), ("end", 1.0, nL, mL)):
            bc = d["boundary"][end] or {}
            if bc.get("force") is not None:
                F = _val(bc["force"], t)
                checks.append((f"{end} force", n_e - sgn * F, float(np.abs(F).max())))
            if bc.get("moment") is not None:
                checks.append((f"{end} moment", np.array([m_e - sgn * _val(bc["moment"], t)]),
                               abs(_val(bc["moment"], t))))
    stress = [*np.abs(n0), *np.abs(nL), abs(m0) / lever, abs(mL) / lever]
    return checks, stress, float(max(model.k_ref, model.F_s)), lever


def spatial_balance(model, res):
    d = model.data
    ends, q, w, t = _samples(model, res, "spatial_balance")
    loads = d.get("loads") or {}
    s0 = q["s0"]
    z = np.zeros((3, s0.size))
    F = np.vstack([_eval(e, s0, t) for e in loads["force"]]) if loads.get("force") else z
    Lm = np.vstack([_eval(e, s0, t) for e in loads["moment"]]) if loads.get("moment") else z
    ws = w * model.L0m  # per unit s0
    vec = lambda p, i: np.array([ends[f"{p}{c}"][i] for c in "xyz"])
    N0, NL, A0, AL = vec("N", 0), vec("N", 1), vec("A", 0), vec("A", 1)
    rv = lambda i: np.array([ends[f"{c}_minus"][i] for c in "xyz"])
    r0, rL = rv(0), rv(1)
    r = np.vstack([q[f"{c}_minus"] for c in "xyz"])
    lever = max(float(np.abs(r).max(initial=0.0)), model.L0m)
    f_sc = float(np.linalg.norm(F, axis=0) @ np.abs(ws))
    checks = [("force", force_balance(N0, NL, ws, F), f_sc),
              ("moment", moment_balance_3d(A0, AL, r0, rL, N0, NL, ws, r, F, Lm),
               lever * f_sc + float(np.linalg.norm(Lm, axis=0) @ np.abs(ws)))]
    bnd = d["boundary"]
    for end, sgn, N_e, A_e in (("start", -1.0, N0, A0), ("end", 1.0, NL, AL)):
        bc = bnd.get(end)
        if bc is None:  # a closed ring: only the global balances
            continue
        if model.free_free:
            checks += [(f"{end} force", N_e, 0.0), (f"{end} moment", A_e, 0.0)]
            continue
        if bc.get("slide"):  # held across its axis: only the force along it is given
            ax = np.asarray(nominal(bc["slide"]["axis"]), float)
            ax = ax / np.linalg.norm(ax)
            Fs = _val(bc["slide"]["force"], t)
            checks.append((f"{end} slide force", np.array([N_e @ ax - sgn * Fs]), abs(Fs)))
        elif not E.holds_position(bc):
            Fv = _val(bc.get("force") or [0.0, 0.0, 0.0], t)
            checks.append((f"{end} force", N_e - sgn * Fv, float(np.abs(Fv).max())))
        fr = bc.get("frame") or {}
        if fr.get("hinge") is not None:  # moment-free about the hinge's axis only
            ax = E.hinge_axis_in_space(fr, _val(fr["twist"], t))
            checks.append((f"{end} hinge moment", np.array([A_e @ ax]), 0.0))
        if not E.holds_frame(bc):
            Mv = _val(bc.get("moment") if bc.get("moment") is not None else [0.0, 0.0, 0.0], t)
            axis = getattr(model, "gauge_axis", None)
            r = A_e - sgn * Mv
            if axis is not None:  # a free rotation: its moment row was traded for a gauge
                ax = np.asarray(axis, float) / np.linalg.norm(axis)
                r = r - (r @ ax) * ax
            checks.append((f"{end} moment", r, float(np.abs(Mv).max())))
    L0m, F_s, M_s = model._scales_
    stress = [*np.abs(N0), *np.abs(NL), *(np.abs(A0) / lever), *(np.abs(AL) / lever)]
    return checks, stress, float(F_s), lever


# -- the check ---------------------------------------------------------------------------------------
def check_balance(model, res, adapter):
    """None if res's stresses balance the applied loads, else (status, message).

    Each balance's residual is compared with rtol x (its own load scale, the largest
    applied load, the end stresses); without applied loads, the solver's own allowance
    (solve.tolerance x stiffness scale x intervals) is added; rtol is solve.tolerance clipped
    to [BALANCE_RTOL, BALANCE_RTOL_MAX]. A failure is
    `ill_conditioned` when stiffness / load > RATIO_MAX (double precision cannot resolve the
    load: nothing a solver setting fixes), else `unbalanced`."""
    if adapter is None or res.trajectory is None:
        return None
    checks, stress, stiffness, lever_arm = adapter(model, res)
    load = max([sc / (lever_arm if "moment" in n else 1.0) for n, _, sc in checks] + [0.0])  # force units
    scale = max([load] + [float(v) for v in stress])
    # with no applied load there is nothing to resolve: stresses that are zero up to a few ulps of
    # the stiffness scale are zero; under a load they must balance it to BALANCE_RTOL, whatever
    # the stiffness (the floor would hide a wrong answer exactly when stiffness >> load)
    tol = float(model.data["solve"]["tolerance"])
    rtol = min(max(BALANCE_RTOL, tol), BALANCE_RTOL_MAX)
    floor = 0.0
    if load == 0.0:  # what the solver's own criterion allows: tolerance x stiffness per interval
        floor = max(FLOOR_ULPS * EPS, tol) * stiffness * max(int(res.nlp.get("intervals", 1)), 1)
    worst = None
    for name, r, sc in checks:
        err = float(np.abs(r).max(initial=0.0)) if np.all(np.isfinite(r)) else np.inf
        lever = lever_arm if "moment" in name else 1.0  # moments: force scales x the lever arm
        allowed = rtol * max(sc, scale * lever) + floor * lever
        if not err <= allowed:
            rel = err / max(sc, scale * lever, floor * lever)
            if worst is None or rel > worst[1]:
                worst = (name, rel, err)
    if worst is None:
        return None
    name, rel, err = worst
    ratio = stiffness / load if load > 0 else np.inf
    what = (f"The reported stresses violate the global {name} balance by {err:.3g} ({rel:.2g} of the "
            f"load and stress scale; allowed {rtol:g})")
    if load > 0 and ratio > RATIO_MAX:
        return "ill_conditioned", (
            f"{what}: the stiffness-to-load ratio {ratio:.2g} exceeds {RATIO_MAX:.0e}, so double precision "
            "cannot resolve the loads against the stiffness. Rescale the problem (units), or use loads "
            "that are not negligible against the stiffness.")
    return "unbalanced", (f"{what}: the solver's residuals are small in its own scaling but the answer is "
                          "not an equilibrium of the applied loads. Try a finer mesh, a tighter "
                          "solve.tolerance, or solve.method: ipopt.")


def finite_record(record) -> str | None:
    """The key path of the first non-finite or null number in a result.json record, else None."""
    def walk(v, path):
        if isinstance(v, dict):
            for k, x in v.items():
                yield from walk(x, f"{path}.{k}" if path else k)
        elif isinstance(v, (list, tuple)):
            for i, x in enumerate(v):
                yield from walk(x, f"{path}[{i}]")
        elif isinstance(v, float) and not np.isfinite(v):
            yield path
    for k in ("max_residual", "residuals", "error_estimate", "summary", "parameters"):
        for p in walk(record.get(k), k):
            return p
        if record.get(k) is None and k in ("max_residual", "error_estimate"):
            return k
    return None


def physical_check(model, res, adapter=None):
    """`res`, or a new result downgraded from success when its numbers are not finite or its
    stresses do not balance the loads (the hook called by Problem's finishing step; results are
    frozen, result.py)."""
    if not res.success:
        return res
    bad = finite_record({"max_residual": res.max_residual, "residuals": res.residuals,
                         "error_estimate": res.error_estimate, "summary": res.summary,
                         "parameters": res.parameters})
    if bad is not None:
        return physically_inconsistent(res, "non_finite", (
            f"But {bad} is not a finite number (overflow: a value beyond double precision's "
            "range): not trusted. Check the scene's magnitudes (units)."))
    try:
        verdict = check_balance(model, res, adapter)
    except Exception as exc:  # the check must never hide a result; say it could not run
        verdict = ("unbalanced", f"The balance check could not evaluate the solution ({exc}).")
    if verdict is not None:
        return physically_inconsistent(res, *verdict)  # result.py decides: one status authority
    return res

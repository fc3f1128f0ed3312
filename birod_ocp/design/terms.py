"""Objective terms and constraints of a design, as CasADi expressions of the NLP unknowns.

Each objective term is ``weight * J``. Target terms are mean squared mismatches divided by the
square of the target's scale c (key `scale`; default max |target|, or 1 for a zero target), so
J is dimensionless, sqrt(J) is the relative RMS error, and IPOPT's tolerance means the same
for a curvature of 1e-3 /mm as for 1 /m:

    profile         J = int_0^1 (q(sigma) - target(s0))^2 dsigma / c^2  (collocation quadrature)
    at              J = mean_k (q(sigma_k) - target_k)^2 / c^2
    points          J = mean_k |r(sigma_k) - p_k|^2 / c^2              (r: a centreline)
    helix           J = ((R - R*)/R*)^2 + ((pitch - pitch*)/pitch*)^2  (spatial; minus rod at mid-length)
    curve           J = int_0^1 |r(sigma) - c(s0)|^2 dsigma / c^2         (a target curve c(s0))
    max             J = e, with -e <= q <= e at every collocation point (epigraph of max |q|)
    energy          J = E / energy scale: the model's one energy functional (colloc quadrature),
                    `which: elastic` (sub-rods + glue, default) or `total` (+ the load potential)
    growth          J = mean over the designed growth values of (gamma - 1)^2 (total growth)
    regularisation  J = sum_i (v_i - v_i,start)^2 in scaled units
    data            J = mean_k |r_k|^2, r_k the weighted residuals of measured data (design/dataterm.py)

A constraint bounds a quantity at every collocation point (or at the given sigma): lower <= q <=
upper, or q = equals.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..errors import did_you_mean
from ..expr import ExprError, parse
from ..scene.magnitudes import MAX_MAGNITUDE, MIN_MAGNITUDE
from .dataterm import build_data_term

__all__ = ["build_terms", "Built", "TARGET_TERMS"]

TARGET_TERMS = ("profile", "at", "points", "helix", "curve")


@dataclass
class Built:
    """The assembled pieces: objective terms {label: (weight, J)}, constraint rows (g, lb, ub,
    [(label, row slice, sigma)]), epigraph variables e (MX) with bounds, target info."""
    terms: dict
    g: list
    lb: list
    ub: list
    groups: list
    epigraph: list
    targets: dict
    epi_rows: list = None   # per epigraph variable: the slice of its rows (q - e, -q - e) in g
    data: list = None       # the data terms (design/dataterm.DataBuilt): residuals, extra unknowns, rows
    # {term key path: what its quantity is compared with}, as parsed and evaluated here (the figures draw it):
    # profile {"expr", and "s0", "target" at the collocation points}, at {"sigma", "target"}, points {"sigma", "points"}
    compared: dict = field(default_factory=dict)




def _floats(fail, key, v, n=None):
    vals = v if isinstance(v, list) else [v]
    try:
        out = [float(x) for x in vals]
    except (TypeError, ValueError, OverflowError):
        fail(key, "a number or a list of numbers", repr(v))
    if n is not None and len(out) not in (1, n):
        fail(key, f"one number or {n}", repr(v))
    if not all(np.isfinite(out)) or max(map(abs, out), default=0.0) > MAX_MAGNITUDE:
        # (issue 32) a target of 1e300 overflowed its square (OverflowError); the scene's range
        fail(key, f"finite numbers of magnitude <= {MAX_MAGNITUDE:g}", repr(v))
    return out


def _target_values(fail, key, text, s0):
    """(values, Expr): a target expression in s0, parsed, and evaluated at the points s0: finite,
    magnitude <= MAX_MAGNITUDE."""
    try:
        ex = parse(text, {"s0"})
    except ExprError as exc:
        fail(key, "a number or an expression in s0", repr(text), str(exc))
    tv = np.broadcast_to(np.asarray(ex.evaluate(s0=s0), float), s0.shape)
    if not np.all(np.isfinite(tv)) or np.max(np.abs(tv), initial=0.0) > MAX_MAGNITUDE:
        fail(key, f"a target finite on the rod, of magnitude <= {MAX_MAGNITUDE:g}", repr(text))
    return tv, ex


def _quantity(fail, at, t, names):
    q = t["quantity"]
    if q not in names:
        fail(f"{at}.quantity", "an output of the model: " + ", ".join(names), repr(q), did_you_mean(q, names))
    return q


def _scale(fail, at, t, target_abs: float) -> float:
    """The target's scale c: `scale`, else max |target|, else 1."""
    if t["scale"] is not None:
        c = t["scale"]
        if not c >= MIN_MAGNITUDE:  # its square divides the term
            fail(f"{at}.scale", f"a number >= {MIN_MAGNITUDE:g}", repr(t["scale"]))
        return c
    return target_abs if target_abs > 0 else 1.0


def _sigmas(fail, key, v, default):
    s = default if v is None else _floats(fail, key, v)
    if not all(0.0 <= x <= 1.0 for x in s):
        fail(key, "sigma values in [0, 1] (s0 / L0-)", repr(v))
    return s


def build_terms(spec, sampler, V, P, q_scaled, q_start, centrelines: dict, L0m: float, fail,
                values: dict | None = None, problem=None, curve0=None, assign=None) -> Built:
    """Objective terms and constraint rows of `spec` (design/spec.py) on the sampled outputs;
    `centrelines`: the model's {rod: coordinate output names} (ModelSpec.centrelines); data
    terms: curve0 and assign ({key path: positions}) of design/dataterm.build_data_term."""
    names = sampler.names
    col = sampler.at_collocation(V, P)
    wq = ca.DM(sampler.weights).T
    s0_col = L0m * sampler.sigma_col
    b = Built({}, [], [], [], [], [], {}, [], [])
    for at, t in spec.objective:
        kind, w = t["term"], t["weight"]
        label = f"{at}:{kind}" + (f":{t['quantity']}" if t.get("quantity") is not None else "")
        if kind == "profile":
            qn = _quantity(fail, at, t, names)
            tv, ex = _target_values(fail, f"{at}.target", t["target"], s0_col)
            c = _scale(fail, at, t, float(np.max(np.abs(tv))))
            J = ca.sum2(wq * (col[qn] - ca.DM(tv).T) ** 2) / c**2
            b.targets[label] = c
            b.compared[at] = {"expr": ex, "s0": np.asarray(s0_col, float), "target": np.asarray(tv, float)}
        elif kind == "at":
            qn = _quantity(fail, at, t, names)
            sig = _sigmas(fail, f"{at}.at", t["at"], [1.0])
            tv = _floats(fail, f"{at}.target", t["target"], len(sig))
            vals = sampler.at(V, P, sig)[qn]
            c = _scale(fail, at, t, float(np.max(np.abs(tv))))
            J = ca.sumsqr(vals - ca.DM(np.broadcast_to(tv, (len(sig),))).T) / len(sig) / c**2
            b.targets[label] = c
            b.compared[at] = {"sigma": np.asarray(sig, float), "target": np.broadcast_to(tv, (len(sig),)).astype(float)}
        elif kind == "points":
            comps = centrelines[t["rod"]]
            pts = t["target"]
            if not isinstance(pts, list) or not pts:
                fail(f"{at}.target", f"a list of points (each {len(comps)} numbers)", repr(pts))
            pts = [_floats(fail, f"{at}.target[{i}]", p, len(comps)) for i, p in enumerate(pts)]
            if any(len(p) != len(comps) for p in pts):
                fail(f"{at}.target", f"points of {len(comps)} coordinates", repr(t["target"]))
            sig = _sigmas(fail, f"{at}.at", t["at"], list(np.linspace(0.0, 1.0, len(pts) + 1)[1:]))
            if len(sig) != len(pts):
                fail(f"{at}.at", f"{len(pts)} sigma values (one per target point)", repr(t["at"]))
            out = sampler.at(V, P, sig)
            R = ca.vertcat(*[out[c] for c in comps])
            c = _scale(fail, at, t, float(np.max(np.abs(pts))))
            J = ca.sumsqr(R - ca.DM(np.array(pts).T)) / len(pts) / c**2
            b.targets[label] = c
            b.compared[at] = {"sigma": np.asarray(sig, float), "points": np.array(pts, float)}
        elif kind == "helix":
            if not {"curvature_minus", "torsion_minus"} <= set(names):
                fail(f"{at}.term", "a term the model has (helix: a model with the outputs curvature_minus and "
                     "torsion_minus, i.e. spatial)", repr(kind))
            R0, p0 = t["radius"], t["pitch"]
            out = sampler.at(V, P, [0.5])
            kap, tau = out["curvature_minus"], out["torsion_minus"]
            den = kap**2 + tau**2
            J = ((kap / den - R0) / R0) ** 2 + ((2 * np.pi * ca.fabs(tau) / den - p0) / p0) ** 2
            b.targets[label] = 1.0  # relative
        elif kind == "max":
            qn = _quantity(fail, at, t, names)
            e = ca.MX.sym(f"e{len(b.epigraph)}")
            b.epigraph.append(e)
            n = col[qn].numel()
            start = sum(x.numel() for x in b.g)
            b.epi_rows.append(slice(start, start + 2 * n))
            b.g += [ca.vec(col[qn]) - e, -ca.vec(col[qn]) - e]
            b.lb += [np.full(n, -np.inf)] * 2
            b.ub += [np.zeros(n)] * 2
            J = e
        elif kind == "curve":
            if t["rod"] not in centrelines:
                fail(f"{at}.rod", "a centreline of the model: " + " | ".join(centrelines), repr(t["rod"]))
            comps = centrelines[t["rod"]]
            tgt = t["target"]
            if not isinstance(tgt, list) or len(tgt) != len(comps):
                fail(f"{at}.target", f"{len(comps)} expressions in s0 (the curve's coordinates)", repr(tgt))
            cur = np.array([_target_values(fail, f"{at}.target[{i}]", e, s0_col)[0] for i, e in enumerate(tgt)])
            c = _scale(fail, at, t, float(np.max(np.abs(cur))))
            J = sum(ca.sum2(wq * (col[n] - ca.DM(cur[i]).T) ** 2) for i, n in enumerate(comps)) / c**2
            b.targets[label] = c
        elif kind == "energy":
            which = t["which"]
            tr = sampler.tr
            if tr.energy_fn is None:
                fail(f"{at}.term", "a term the model has (the model declares no energy)", repr(kind))
            E = tr.energy_fn(V, P)
            names = sampler.bvp.energy_names
            keep = [i for i, n in enumerate(names) if which == "total" or n in ("rods", "glue")]
            J = sum(E[i] for i in keep) / float(sampler.bvp.energy_scale)
        elif kind == "growth":
            grown = list((values or {}).values())  # the designed growth stretches (DesignNLP)
            if not grown:
                fail(f"{at}.term", "a design with growth variables (growth.<rod>.stretch | thermal)", repr(kind))
            J = sum((v - 1) ** 2 for v in grown) / len(grown)
        elif kind == "regularisation":
            J = ca.sumsqr(q_scaled - ca.DM(q_start))
        elif kind == "data":
            d = build_data_term(at, t, sampler, V, P, problem, centrelines, fail, curve0, (assign or {}).get(at))
            label = d.label
            b.data.append(d)
            b.g += d.g  # its own rows (monotone positions), reported with no constraint group
            b.lb += d.lb
            b.ub += d.ub
            J = d.J
        b.terms[label] = (w, J)
    for at, c in spec.constraints:
        qn = _quantity(fail, at, c, names)  # keys, equals xor lower/upper: design/spec.py CONSTRAINT
        if c["at"] is None:
            vals, sig = ca.vec(col[qn]), sampler.sigma_col
        else:
            sig = np.asarray(_sigmas(fail, f"{at}.at", c["at"], None))
            vals = ca.vec(sampler.at(V, P, sig)[qn])
        n = vals.numel()
        bound = lambda k, inf: np.full(n, inf) if c[k] is None else np.broadcast_to(
            _floats(fail, f"{at}.{k}", c[k], n), (n,))
        if c["equals"] is not None:
            lo = hi = bound("equals", None)
        else:
            lo, hi = bound("lower", -np.inf), bound("upper", np.inf)
        start = sum(x.numel() for x in b.g)
        b.g.append(vals)
        b.lb.append(np.array(lo, float))
        b.ub.append(np.array(hi, float))
        b.groups.append((f"{at}:{qn}", slice(start, start + n), np.asarray(sig, float)))
    return b

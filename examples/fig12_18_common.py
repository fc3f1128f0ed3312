"""Shared by the Sec. 7 examples (paper Figs 12-18): homogeneous birods of identical inextensible
sub-rods with isotropic sections (b = 1, twist ratio Gamma), free glue, distance a, free ends.

Paper parameters -> scene values (identical rods, polar angles phi+- = 0, plus rod grown by g):
  g            growth.plus.stretch (equal initial lengths), g = dS+/dS-
  Uhat2        = g a u2 for both rods' intrinsic.u2 (errata E9)
  Uhat3        = g Gamma a u3 for both rods' intrinsic.u3 (equivalently dphi+-/dS+- = u3, (6.45))
  Uhat0, Uhat1 = a (g u+ -+ u-).d1 (6.45); with phi+- = 0, d1 = d1- = -d1+, so
                 u1- = (Uhat1 - Uhat0)/(2a),  u1+ = -(Uhat0 + Uhat1)/(2 a g).
With these, the model's V (from the sub-rods' energy, `potential`) is (EI/a^2)(1 + g)/g times the
paper's (7.6) up to a constant (examples/fig12_potential.py measures it); in the paper's units
(R = S-/a, (EI) = EI (1 + 1/g), E+ E- = g/(1 + g)^2), V/(E+ E-) = a^2 V_model / L_omom with the
model's chord-bending inertia L_omom = EI/(1 + g).
"""
from __future__ import annotations

import numpy as np

from birod_ocp.models.homogeneous import potential, reduced_lagrangian
from birod_ocp.post.plots import save_figure

GAMMA = 2 / 3  # twist ratio of every figure of Sec. 7


def overrides(g=1.0, U0=0.0, U1=0.0, U2=0.0, U3=0.0, Gamma=None, a=1.0) -> list[str]:
    """--set style overrides of the fig12-13 scene realising the paper's (g, Uhat0..3, Gamma)."""
    G = GAMMA if Gamma is None else Gamma
    u = {"minus": ((U1 - U0) / (2 * a), U2 / (g * a), U3 / (g * G * a)),
         "plus": (-(U0 + U1) / (2 * a * g), U2 / (g * a), U3 / (g * G * a))}
    f = lambda x: repr(float(x))
    out = [f"growth.plus.stretch={f(g)}"]
    for rod, (u1, u2, u3) in u.items():
        out += [f"rods.{rod}.intrinsic.u1={f(u1)}", f"rods.{rod}.intrinsic.u2={f(u2)}",
                f"rods.{rod}.intrinsic.u3={f(u3)}", f"rods.{rod}.stiffness.twist_ratio={f(G)}"]
    return out


def v76(theta, g, U2=0.0, U3=0.0, Gamma=GAMMA):
    """The paper's (7.6) (identical rods, free glue), not shifted."""
    theta = np.asarray(theta, float)
    return (g - U2) * np.cos(theta) - (1 - Gamma) / 4 * (1 - g + g**2) * np.cos(2 * theta) - U3 * np.sin(theta)


class Potential:
    """The model's V(theta) = -L(theta, 0) (`reduced_lagrangian`, built once) with one fixed shift,
    so curves and points along a trajectory share it; min over [-pi, pi] is 0. `m` = L_omom, the
    chord-bending inertia (EI/(1 + g) for identical rods)."""

    def __init__(self, model, a=1.0, EI=1.0, g=1.0):
        self.Lf = reduced_lagrangian(model)
        self.m = float(self.Lf(0.0, 0.0)[4])
        self.a, self.EI, self.g = a, EI, g
        self.V0 = 0.0
        self.V0 = float(self.model_units(np.linspace(-np.pi, np.pi, 2001)).min())

    def model_units(self, theta):
        th = np.atleast_1d(np.asarray(theta, float))
        return -np.array(self.Lf.map(th.size)(th, 0.0)[0]).ravel() - self.V0

    def paper_units(self, theta):
        """In the units of (7.6): V_model a^2 g / ((1 + g) EI)."""
        return self.model_units(theta) * self.a**2 * self.g / ((1 + self.g) * self.EI)

    def ball(self, theta):
        """V/(E+ E-) of (7.1)-(7.2) in R = S-/a: a^2 V_model / L_omom."""
        return self.a**2 * self.model_units(theta) / self.m


def v_paper(model, theta, g, a=1.0, EI=1.0):
    """The model's V in the units of (7.6): V_model a^2 g / ((1 + g) EI), shifted to min 0."""
    return potential(model, theta) * a**2 * g / ((1 + g) * EI)


def reference_rod(uhat, length, n=400):
    """Centreline (3, n) of an unglued rod of reference length `length` with constant intrinsic
    Darboux vector uhat (director components): its frame is exp(s [uhat]x), integrated exactly
    (Rodrigues) and the tangent d3 by the trapezoidal rule - the sub-rods' reference shapes."""
    uhat = np.asarray(uhat, float)
    w = np.linalg.norm(uhat)
    s = np.linspace(0.0, length, n)
    K = np.array([[0, -uhat[2], uhat[1]], [uhat[2], 0, -uhat[0]], [-uhat[1], uhat[0], 0]])
    if w < 1e-14:
        return np.vstack([np.zeros(n), np.zeros(n), s])
    t = []
    for si in s:
        th = w * si
        R = np.eye(3) + np.sin(th) / w * K + (1 - np.cos(th)) / w**2 * K @ K
        t.append(R[:, 2])
    t = np.array(t).T
    r = np.concatenate([np.zeros((3, 1)), np.cumsum(0.5 * (t[:, 1:] + t[:, :-1]) * np.diff(s), axis=1)], axis=1)
    return r


def shape3d(ax, d, spokes=48):
    """`draw_shape3d` (both rods, spokes), then a cube centred on the birod (draw_shape3d's cube
    spans the min to max of all coordinates, which leaves tilted shapes small in a corner)."""
    from birod_ocp.post.plots import draw_shape3d

    draw_shape3d(ax, d, "-", spokes=spokes)
    P = np.vstack([np.concatenate([d[f"{c}_minus"], d[f"{c}_plus"]]) for c in "xyz"])
    c, h = 0.5 * (P.max(axis=1) + P.min(axis=1)), 0.5 * np.ptp(P, axis=1).max() * 1.02
    ax.set_xlim(c[0] - h, c[0] + h), ax.set_ylim(c[1] - h, c[1] + h), ax.set_zlim(c[2] - h, c[2] + h)
    ax.legend(fontsize="x-small", loc="upper left")


def branch_figures(prob, branches, out_dir, stem, ks, a=1.0, const_order=("right", "left", "planar"),
                   title=""):
    """<stem>_constant.png: the constant-theta branches in `const_order` (rows: V/(E+E-) with the
    state's dot, theta(S-), the 3D shape with spokes); <stem>_oscillating.png: the k-oscillating
    branches for k in ks (V/(E+E-) with the k times covered trajectory, the 3D shape)."""
    import matplotlib.pyplot as plt

    th = np.linspace(-np.pi / 2, np.pi / 2, 361)
    V_of = Potential(prob.model, a=a).ball  # V/(E+E-), one shift for curves and trajectories
    Vb = V_of(th)
    const = {b.handedness: b for b in branches if b.k == 0 and b.result is not None and b.result.success}
    paths = []
    fig = plt.figure(figsize=(12, 3.6 * len(const_order)))
    for i, hand in enumerate(const_order):
        b = const.get(hand)
        if b is None:
            continue
        d = prob.samples(b.result, 401)
        ax = fig.add_subplot(len(const_order), 3, 3 * i + 1)
        ax.plot(th, Vb, "b-", lw=1)
        ax.plot([d["theta"].mean()], V_of(d["theta"].mean()), "ko", ms=7)
        ax.set_xlabel(r"$\theta$")
        ax.set_ylabel(r"$V/(\mathcal{E}^+\mathcal{E}^-)$")
        ax.set_title(f"{b.row()['branch']} ({hand}): " + rf"$\theta$ = {d['theta'].mean():.4f}")
        ax = fig.add_subplot(len(const_order), 3, 3 * i + 2)
        ax.plot(d["s0"], d["theta"], "k-")
        ax.set_ylim(-np.pi / 2, np.pi / 2)
        ax.set_xlabel("$S^-$")
        ax.set_ylabel(r"$\theta(S^-)$")
        ax.set_title(f"energy {b.energy:.4f}")
        shape3d(fig.add_subplot(len(const_order), 3, 3 * i + 3, projection="3d"), d, spokes=48)
    fig.suptitle(f"{title}: constant-angle equilibria")
    fig.subplots_adjust(left=0.07, right=0.97, bottom=0.05, top=0.93, wspace=0.3, hspace=0.35)
    paths.append(save_figure(fig, out_dir / f"{stem}_constant.png", dpi=100, tight=False))
    osc = {b.k: b for b in branches if b.k and b.result is not None and b.result.success}
    fig = plt.figure(figsize=(4.2 * len(ks), 8))
    for j, k in enumerate(ks):
        b = osc.get(k)
        if b is None:
            continue
        d = prob.samples(b.result, 401)
        ax = fig.add_subplot(2, len(ks), j + 1)
        ax.plot(th, Vb, "b-", lw=1)
        ax.plot(d["theta"], V_of(d["theta"]), "k-", lw=3)
        ax.set_xlabel(r"$\theta$")
        ax.set_ylabel(r"$V/(\mathcal{E}^+\mathcal{E}^-)$")
        ax.set_title(f"k = {k}: energy {b.energy:.4f}")
        shape3d(fig.add_subplot(2, len(ks), len(ks) + j + 1, projection="3d"), d, spokes=48)
    fig.suptitle(f"{title}: equilibria oscillating k times about theta = 0")
    fig.subplots_adjust(left=0.06, right=0.97, bottom=0.05, top=0.9, wspace=0.35, hspace=0.25)
    paths.append(save_figure(fig, out_dir / f"{stem}_oscillating.png", dpi=100, tight=False))
    return paths


def branch_table(branches) -> list[dict]:
    """Branch rows with the IPOPT solve time and iterations."""
    rows = []
    for b in branches:
        r = b.row()
        res = b.result
        r["solve_s"] = float(res.timing.get("solve_s", np.nan)) if res is not None else np.nan
        r["iterations"] = int(res.iterations) if res is not None else -1
        rows.append(r)
    return rows


def print_table(rows, shape):
    converged = sum(r['status'] == 'success' for r in rows)
    print(f"V(theta) is {shape}-shaped; {converged} of {len(rows)} branches converged")
    print(f"  {'branch':15s} {'theta min':>10s} {'theta max':>10s} {'energy':>10s}  "
          f"{'hand':7s} {'iter':>4s} {'solve s':>8s}  status")
    for r in rows:
        print(f"  {r['branch']:15s} {r['theta_min']:10.5f} {r['theta_max']:10.5f} {r['energy']:10.5f}  "
              f"{r['handedness']:7s} {r['iterations']:4d} {r['solve_s']:8.2f}  {r['status']}")


def run_branches(config, out_dir, stem, ks, const_order, title):
    """Every unloaded branch of a homogeneous free-free birod scene (`enumerate_branches`), the
    table (printed, with solve times) and the two figures of `branch_figures`."""
    import time
    from pathlib import Path

    from birod_ocp import Problem, load_scenes
    from birod_ocp.models.homogeneous import classify_potential, enumerate_branches

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scene = load_scenes(config)[0]
    t0 = time.perf_counter()
    prob = Problem(scene)
    build_s = time.perf_counter() - t0
    shape = classify_potential(prob.model)
    t0 = time.perf_counter()
    branches = enumerate_branches(prob)
    enumerate_s = time.perf_counter() - t0
    rows = branch_table(branches)
    print(f"{scene.name}: NLP build {build_s:.2f} s, enumeration {enumerate_s:.2f} s "
          f"(IPOPT {sum(r['solve_s'] for r in rows):.2f} s)")
    print_table(rows, shape["shape"])
    dist = scene.data["attachment"]["distance"].value
    paths = branch_figures(prob, branches, out_dir, stem, ks, a=dist, const_order=const_order, title=title)
    for p in paths:
        print(f"wrote {p}")
    helix = {b.handedness: b.result.summary.get("helix_minus") for b in branches
             if b.kind == "helix" and b.result is not None and b.result.success}
    n_mesh = scene.data["solve"]["intervals"] + 1  # samples at the mesh points (superconvergent)
    samples = {b.row()["branch"] + ("" if b.k else f"-{b.handedness}"): prob.samples(b.result, n_mesh)
               for b in branches if b.result is not None and b.result.success}
    return {"rows": rows, "shape": shape, "build_s": build_s, "enumerate_s": enumerate_s, "helix": helix,
            "paths": paths, "samples": samples, "L0": float(scene.data["rods"]["minus"]["length"]),
            "L_omom": float(reduced_lagrangian(prob.model)(0.0, 0.0)[4])}

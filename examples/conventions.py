"""Conventions of birod_ocp, drawn from solved scenes (docs/guide/conventions.md; issue 18).

(a) a 3D birod (identical rods, equal u2 = 0.9, g = 1: an M-shaped V(theta) whose theta > 0 helix
    is left-handed, Sec. 7.3), both sub-rods, chords c1 and each rod's directors d1, d2, d3 at
    one point, computed from the solved positions (birod_ocp/post/conventions.py);
(b) the cross-section normal to d3^-: the frame E^- = (c1, e2, d3^-), the polar angles phi^+-,
    the directors and the sense of theta, u1, u2, u3;
(c) a planar clamped birod under an end force F: the tangent angle theta, the normal d1 on the
    plus side, and the signs of result.json's start_force = n(0) (the internal force, equal to F
    here, not the clamp's force -F) and start_moment = m(0);
(d) a closed biring: S increases counter-clockwise (theta(L) = theta(0) + 2 pi), so the +d1 side,
    where the plus rod sits, is the inside.
Every drawn convention is also checked numerically (the returned dict; tests/test_conventions.py).
Run: python examples/conventions.py [OUT_DIR]  (default docs/figures; writes conventions.png)
"""
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from birod_ocp import Problem, load_scene_text
from birod_ocp.post.conventions import planar_frame, spatial_directors, spatial_frames, theta_from_positions
from birod_ocp.post.plots import MINUS, PLUS, save_figure
from birod_ocp.templates import template_text

ROOT = Path(__file__).resolve().parents[1]
HELIX = """
name: conventions-helix
model: spatial
rods:
  minus: {length: 6.0, inextensible: true, stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666},
         intrinsic: {u2: 0.9}}
  plus: {length: 6.0, inextensible: true, stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666},
        intrinsic: {u2: 0.9}}
attachment: {distance: 1.0}
boundary: {start: free, end: free}
solve: {degree: 4, intervals: 20, tolerance: 1.0e-11}
"""


def solve_helix(theta0=1.2):
    """The theta > 0 helix of HELIX (seeded with a constant theta0)."""
    prob = Problem(load_scene_text(HELIX)[0])
    res = prob.solve(guess=prob.model.guess().with_state(prob.bvp.x_names.index("theta"), theta0))
    assert res.success, res.message
    return prob, res, prob.samples(res, 241)


def solve_template(model, example, overrides=()):
    prob = Problem(load_scene_text(template_text(model, example), overrides=list(overrides))[0])
    res = prob.solve()
    assert res.success, res.message
    return prob, res, prob.samples(res, 201)


def _arrow3(ax, p, v, color, label, scale=0.45):
    ax.quiver(*p, *(scale * v), color=color, lw=1.6, arrow_length_ratio=0.25)
    ax.text(*(p + 1.15 * scale * v), label, color=color, fontsize=8)


def panel_helix(ax, data, res):
    f = spatial_frames(data)
    th = data["theta"]
    dirs = spatial_directors(f, th)
    ax.plot(*f["r_minus"].T, label="minus rod $r^-$", **MINUS)
    ax.plot(*f["r_plus"].T, label="plus rod $r^+$", **PLUS)
    for i in range(0, len(th), 12):
        ax.plot(*np.array([f["r_minus"][i], f["r_plus"][i]]).T, color="0.7", lw=0.6)
    i = len(th) // 2
    for rod, p in (("minus", f["r_minus"][i]), ("plus", f["r_plus"][i])):
        sgn = "-" if rod == "minus" else "+"
        for j, (v, c) in enumerate(zip(dirs[rod], ("tab:green", "tab:purple", "tab:orange"))):
            _arrow3(ax, p, v[i], c, f"$d_{j + 1}^{sgn}$")
    mid = 0.5 * (f["r_minus"][i] + f["r_plus"][i])
    ax.text(*(mid + 0.1), "$c_1$", color="0.3")
    hand = res.summary["helix_minus"]["handedness"]
    ax.set_title(rf"(a) $\theta$ = {th.mean():+.3f} rad: {hand}-handed helix; chords $c_1$ (grey)", fontsize=9)
    P = np.vstack([f["r_minus"], f["r_plus"]])
    c, h = 0.5 * (P.max(0) + P.min(0)), 0.5 * np.ptp(P, 0).max()
    ax.set_xlim(c[0] - h, c[0] + h)
    ax.set_ylim(c[1] - h, c[1] + h)
    ax.set_zlim(c[2] - h, c[2] + h)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")
    ax.legend(fontsize=7, loc="upper left")


def panel_section(ax):
    """The plane normal to d3^-: e1 = c1 to the right, e2 up, d3^- out of the page."""
    a, phi = 1.0, np.pi / 7
    ax.plot([0, a], [0, 0], color="0.75", lw=1, ls=":", zorder=0)
    ax.text(0.66 * a, -0.05, "chord $a\\,c_1$", color="0.4", fontsize=8, ha="center", va="top")
    ax.plot([0], [0], "o", color=MINUS["color"], ms=14, mfc="white", mew=2)
    ax.plot([a], [0], "o", color=PLUS["color"], ms=14, mfc="white", mew=2)
    ax.text(-0.05, -0.55, "minus rod\n$d_3^-$ out of page", ha="center", va="top", fontsize=8, color=MINUS["color"])
    ax.text(a + 0.12, 0.12, "plus rod", ha="center", va="top", fontsize=8, color=PLUS["color"])
    arrow = dict(arrowstyle="->", lw=1.5)

    def vec(p, v, c, t, at, **kw):
        ax.annotate("", xy=(p[0] + v[0], p[1] + v[1]), xytext=p, arrowprops={**arrow, "color": c, **kw})
        ax.text(*at, t, color=c, fontsize=9, ha="center", va="center")

    L = 0.4
    vec((0, 0), (L, 0), "tab:green", r"$d_1^-=c_1$", (0.2, 0.08))
    vec((0, 0), (0, L), "tab:purple", r"$d_2^-=e_2$", (0.0, L + 0.08))
    vec((0, 0), (L * np.cos(phi), -L * np.sin(phi)), "tab:green", r"$d_1^-$ for $\varphi^->0$",
        (0.3, -0.3), ls="--")
    ax.text(0.3, -0.07, r"$\varphi^-$", fontsize=8)
    vec((a, 0), (-L, 0), "tab:green", r"$d_1^+=-c_1$", (a - 0.2, 0.08))
    vec((a, 0), (0, -L), "tab:purple", r"$d_2^+=-e_2$" "\n" r"($\theta=0$)", (a - 0.2, -L))
    # theta: d3^+ = cos(theta) e3 - sin(theta) e2 tilts towards -e2 for theta > 0
    ax.annotate("", xy=(a + 0.25, -0.75), xytext=(a + 0.25, -0.35),
                arrowprops=dict(arrowstyle="->", color="tab:orange", lw=1.5))
    ax.text(a + 0.3, -0.55, r"$d_3^+$ tilts to $-e_2$" "\n" r"for $\theta>0$", fontsize=8, color="tab:orange",
            va="center")
    ax.text(-0.55, 0.95, r"$\theta$: angle from $d_3^-$ to $d_3^+$ about $c_1$ (right hand)" "\n"
            r"$u_2>0$: tangent turns to its $d_1$ (to the partner, $\varphi=0$)" "\n"
            r"$u_1>0$: tangent turns to $-d_2$ (bending about $c_1$)" "\n"
            r"$u_3$: twist about $d_3$;  $\theta>0$ helix: left-handed",
            fontsize=7.5, va="top")
    ax.set_xlim(-0.6, 1.9)
    ax.set_ylim(-1.0, 1.0)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title(r"(b) cross-section: frame $E^-=(c_1, e_2, d_3^-)$, polar angles $\varphi^\pm$", fontsize=9)


def panel_planar(ax, data, res, F, exaggerate):
    x, y = data["x"], data["y"]
    k = exaggerate
    ax.plot(x, y, "k-", lw=1, label="birod centreline")
    ax.plot(x + k * (data["x_minus"] - x), y + k * (data["y_minus"] - y), label=f"minus rod (sep. x{k:g})", **MINUS)
    ax.plot(x + k * (data["x_plus"] - x), y + k * (data["y_plus"] - y), label=f"plus rod (sep. x{k:g})", **PLUS)
    d1, d3 = planar_frame(data["theta"])
    L = float(data["S"][-1])
    i = len(x) // 2
    s = 0.12 * L
    for v, c, t in ((d3[i], "tab:orange", "$d_3$"), (d1[i], "tab:green", "$d_1$ (plus side)")):
        ax.annotate("", xy=(x[i] + s * v[0], y[i] + s * v[1]), xytext=(x[i], y[i]),
                    arrowprops=dict(arrowstyle="->", color=c, lw=1.5))
        ax.text(x[i] + 1.1 * s * v[0], y[i] + 1.1 * s * v[1], t, color=c, fontsize=8)
    fn = F / np.linalg.norm(F)
    ax.annotate("", xy=(x[-1] + s * fn[0], y[-1] + s * fn[1]), xytext=(x[-1], y[-1]),
                arrowprops=dict(arrowstyle="->", color="tab:red", lw=2))
    ax.text(x[-1] + s * fn[0], y[-1] + s * fn[1], " applied end force F", color="tab:red", fontsize=8, va="top")
    n0 = np.array(res.summary["start_force"])
    ax.annotate("", xy=(x[0] + s * n0[0] / np.linalg.norm(n0), y[0] + s * n0[1] / np.linalg.norm(n0)),
                xytext=(x[0], y[0]), arrowprops=dict(arrowstyle="->", color="k", lw=2))
    ax.text(x[0] + 0.03 * L, y[0] - 0.25 * s, "start_force = n(0) = F\n(the clamp pushes with -F)\n"
            f"start_moment = m(0) = {res.summary['start_moment']:.3g} (> 0: ccw)", fontsize=7.5, va="top")
    ax.text(0.02, 0.04, r"$\theta$ = tangent angle from x; $u_2 = \theta'$ ($>0$: ccw)", transform=ax.transAxes,
            fontsize=7.5)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.legend(fontsize=7, loc="upper right")
    ax.set_title("(c) planar birod: frame and the signs of result.json forces", fontsize=9)


def panel_ring(ax, data):
    ax.plot(data["x"], data["y"], "k-", lw=1, label="centreline")
    ax.plot(data["x_minus"], data["y_minus"], label="minus rod (outside)", **MINUS)
    ax.plot(data["x_plus"], data["y_plus"], label="plus rod (inside)", **PLUS)
    for j in (10, 60, 110, 160):
        ax.annotate("", xy=(data["x"][j + 4], data["y"][j + 4]), xytext=(data["x"][j], data["y"][j]),
                    arrowprops=dict(arrowstyle="->", color="k", lw=1.5))
    ax.plot(data["x"][:1], data["y"][:1], "ko", ms=4)
    ax.text(data["x"][0], data["y"][0], "  S = 0", fontsize=8, va="top")
    ax.set_aspect("equal")
    ax.legend(fontsize=7, loc="center")
    ax.set_title(r"(d) boundary: closed: S runs ccw, $\theta(L)=\theta(0)+2\pi$", fontsize=9)


def main(out_dir=ROOT / "docs" / "figures"):
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    hprob, hres, hd = solve_helix()
    fine = hprob.samples(hres, 2001)  # the geometric check of theta: finite differences, h^2 ~ 1e-5
    F = np.array([0.0, -0.002])
    pprob, pres, pd = solve_template("planar", "bimetal", [f"boundary.end={{force: [{F[0]}, {F[1]}], moment: 0}}"])
    _, rres, rd = solve_template("planar", "ring")
    cprob, cres, cd = solve_template("spatial", "cantilever")
    fig = plt.figure(figsize=(12, 10))
    panel_helix(fig.add_subplot(2, 2, 1, projection="3d"), hd, hres)
    panel_section(fig.add_subplot(2, 2, 2))
    panel_planar(fig.add_subplot(2, 2, 3), pd, pres, F, exaggerate=10)
    panel_ring(fig.add_subplot(2, 2, 4), rd)
    fig.suptitle("birod_ocp conventions (examples/conventions.py)")
    path = save_figure(fig, out_dir / "conventions.png", dpi=110)
    f = spatial_frames(hd)
    rl = np.hypot(rd["x_plus"] - rd["x"].mean(), rd["y_plus"] - rd["y"].mean()).mean()
    rm = np.hypot(rd["x_minus"] - rd["x"].mean(), rd["y_minus"] - rd["y"].mean()).mean()
    xL, yL = pd["x"][-1] - pd["x"][0], pd["y"][-1] - pd["y"][0]
    checks = {
        # theta of the model vs the angle from d3- to d3+ about c1, from the positions alone
        "theta_model": fine["theta"], "theta_geometry": theta_from_positions(fine),
        "helix_handedness": hres.summary["helix_minus"]["handedness"],
        "helix_torsion": float(np.mean(hd["torsion_minus"])),
        "chord_length": np.linalg.norm(f["r_plus"] - f["r_minus"], axis=1),
        "e1_model": np.column_stack([hd["e1_x"], hd["e1_y"], hd["e1_z"]]), "e1_geometry": f["e1"],
        "planar_start_force": np.array(pres.summary["start_force"]), "planar_end_force": F,
        "planar_start_moment": pres.summary["start_moment"], "moment_of_F": xL * F[1] - yL * F[0],
        "planar_plus_offset_along_d1": np.sum(np.column_stack([pd["x_plus"] - pd["x"], pd["y_plus"] - pd["y"]])
                                              * planar_frame(pd["theta"])[0], axis=1),
        "ring_turn": float(rd["theta"][-1] - rd["theta"][0]), "ring_radius_plus": rl, "ring_radius_minus": rm,
        "spatial_N0": np.array([cd["Nx"][0], cd["Ny"][0], cd["Nz"][0]]),
        "spatial_end_force": np.array([0.5, 0.0, 0.0]),
    }
    return path, checks


if __name__ == "__main__":
    p, _ = main(*(sys.argv[1:2] or []))
    print(f"wrote {p}")

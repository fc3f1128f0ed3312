"""3D birods (paper Sec. 6-7): planar limit, helices at the extrema of V (7.6), the first integral
(7.2) and the Euler-Lagrange equations of the sub-rods' energy — all independent routes."""
import casadi as ca
import numpy as np
import pytest

from birod_ocp.colloc.bvp import Guess
from birod_ocp.problem import Problem
from birod_ocp.scene import load_scene_text

PLANAR = """
model: planar
rods:
  minus: {length: 2.0, stiffness: {stretch: 5.0, bend: 0.02}, intrinsic: {u2: 1.5}}
  plus: {length: 2.2, stiffness: {stretch: 3.0, bend: 0.01}, intrinsic: {u2: 0.5}}
attachment: {distance: 0.1}
boundary: {start: clamped, end: %s}
solve: {degree: 4, intervals: 20, tolerance: 1.0e-12}
"""
# the same birod in 3D: phi- = 0, phi+ = pi align the sub-rods' frames with the planar birod's
# (d1+- = d1, d2+- = c+), in-plane bending is (EI)2; out-of-plane stiffnesses are arbitrary
SPATIAL = """
model: spatial
rods:
  minus: {length: 2.0, stiffness: {stretch: 5.0, bend: 0.05, bend2: 0.02, twist: 0.03}, intrinsic: {u2: 1.5}}
  plus: {length: 2.2, stiffness: {stretch: 3.0, bend: 0.04, bend2: 0.01, twist: 0.02}, intrinsic: {u2: 0.5}}
attachment: {distance: 0.1, polar_angle: {minus: 0.0, plus: "pi"}}
boundary: {start: clamped, end: %s}
solve: {degree: 4, intervals: 20, tolerance: 1.0e-12}
"""


def solved(text, guess=None):
    prob = Problem(load_scene_text(text)[0])
    res = prob.solve(guess=guess)
    assert res.success, res.message
    return prob, res


@pytest.mark.parametrize("end", ["free", "moment"])
def test_planar_scene_posed_as_spatial(end):
    """theta = 0 exactly; stretches, curvatures, energy and the end chord agree with the planar model."""
    pe, se = ("free", "free") if end == "free" else ("{moment: 0.004}", "{moment: [0.0, 0.004, 0.0]}")
    pp, rp = solved(PLANAR % pe)
    ps, rs = solved(SPATIAL % se)
    dp, ds = pp.samples(rp, 21), ps.samples(rs, 21)
    assert np.abs(ds["theta"]).max() < 1e-12
    for k in ("alpha_minus", "alpha_plus", "u2_minus", "u2_plus"):
        assert np.allclose(dp[k], ds[k], rtol=1e-9, atol=1e-12), k
    assert rs.summary["elastic_energy"] == pytest.approx(rp.summary["elastic_energy"], rel=1e-9)
    chord_p = np.hypot(dp["x_minus"][-1] - dp["x_minus"][0], dp["y_minus"][-1] - dp["y_minus"][0])
    chord_s = np.linalg.norm([ds["x_minus"][-1], ds["y_minus"][-1], ds["z_minus"][-1]])
    assert chord_s == pytest.approx(chord_p, rel=1e-9)


def test_tiny_theta_start_no_nan():
    """A guess with theta = 1e-8 (no 1/sin(theta) anywhere): converges to the planar state."""
    prob = Problem(load_scene_text(SPATIAL % "free")[0])
    res = prob.solve(guess=prob.model.guess().with_state(prob.bvp.x_names.index("theta"), 1e-8))
    assert res.success and np.all(np.isfinite(res.raw["x"]))
    assert abs(res.summary["theta"]["max"]) < 1e-10


HELIX = """
model: spatial
rods:
  minus: {{length: 18.0, inextensible: true, stiffness: {{bend: 1.0, bend_ratio: 1.0, twist_ratio: {G}}},
           intrinsic: {{u2: {u}}}}}
  plus: {{length: {Lp}, inextensible: true, stiffness: {{bend: 1.0, bend_ratio: 1.0, twist_ratio: {G}}},
          intrinsic: {{u2: {up}}}}}
attachment: {{distance: 1.0}}
boundary: {{start: free, end: free}}
solve: {{degree: 4, intervals: {N}, tolerance: 1.0e-11}}
"""


def theta_guess(prob, fn):
    return prob.model.guess().with_state(prob.bvp.x_names.index("theta"), fn)


@pytest.mark.parametrize("sign", [1, -1])
def test_helices_sit_at_the_extrema_of_V(sign):
    """Identical inextensible rods, free glue, g = 1: V = (1 - U2) cos th - (1 - G)/4 cos 2 th (7.6)
    has extrema at cos th = (1 - U2)/(1 - G); the birod is a helix there, with constant curvature
    and torsion equal to the frame's Darboux vector, both rods on coaxial helices."""
    G, u = 2 / 3, 0.9
    prob = Problem(load_scene_text(HELIX.format(G=G, u=u, up=u, Lp=18.0, N=20))[0])
    res = prob.solve(guess=theta_guess(prob, lambda s: sign * 0.8 + 0 * s))
    assert res.success, res.message
    th = np.arccos((1 - u) / (1 - G))
    assert res.summary["theta"]["mean"] == pytest.approx(sign * th, rel=1e-9)
    d = prob.samples(res, 21)  # the mesh points (N = 20), where the states are most accurate
    assert np.ptp(d["theta"]) < 1e-9 and np.ptp(d["curvature_minus"]) < 1e-9 and np.ptp(d["torsion_minus"]) < 1e-9
    hx = res.summary["helix_minus"]
    assert hx["handedness"] == ("left" if sign > 0 else "right")  # theta > 0 left-handed (Sec. 7.3)
    # coaxial: both centrelines at the same distance from the helix axis
    kap, tau = hx["curvature"], hx["torsion"]
    P = np.vstack([d["x_minus"], d["y_minus"], d["z_minus"]])
    Pp = np.vstack([d["x_plus"], d["y_plus"], d["z_plus"]])
    # axis direction from three consecutive points' binormal construction: fit by least squares
    c, axis = _helix_axis(P)
    dist = lambda X: np.linalg.norm(np.cross((X - c[:, None]).T, axis), axis=1)
    assert np.allclose(dist(P), kap / (kap**2 + tau**2), rtol=1e-6)
    assert np.allclose(dist(Pp), dist(P).mean(), rtol=1e-6)


def _helix_axis(P):
    """(point on the axis, unit axis) of points P (3, m) equally spaced along a circular helix, from
    the geometry alone: second differences P[i+1] - 2 P[i] + P[i-1] point at the axis, so the axis
    is the direction orthogonal to all of them; the projected points lie on a circle."""
    D = P[:, 2:] - 2 * P[:, 1:-1] + P[:, :-2]
    axis = np.linalg.svd(D.T)[2][-1]
    proj = P - np.outer(axis, axis @ P)
    e1 = np.linalg.svd(proj.T - proj.mean(axis=1))[2][0]
    e2 = np.cross(axis, e1)
    x, y = e1 @ proj, e2 @ proj
    cx, cy, _ = np.linalg.lstsq(np.column_stack([x, y, np.ones_like(x)]), x**2 + y**2, rcond=None)[0]
    return cx / 2 * e1 + cy / 2 * e2, axis


def reduced_energy(prob):
    """e(theta, omega, q1) per unit s0 as a CasADi Function of the model's own symbols, and the
    momentum p = de/d omega at fixed U = q1 + omega/2 (the paper's bending about the chord)."""
    b = prob.model.B
    e = b.post["energy_density"]
    syms = {n: v for n, v in b.x + b.z}
    th, om, q1 = syms["theta"], syms["omega"], syms["q1"]
    de_dom = ca.jacobian(e, om) - 0.5 * ca.jacobian(e, q1)  # d/d omega at fixed U
    de_dU = ca.jacobian(e, q1)
    de_dth = ca.jacobian(e, th)
    return ca.Function("E", [th, om, q1, b.s], [e, de_dom, de_dU, de_dth])


def oscillating(prob, k=2, amp=1.0):
    res = prob.solve(guess=theta_guess(prob, lambda s: amp * np.cos(k * np.pi * s)))
    assert res.success, res.message
    assert np.ptp(prob.samples(res, 41)["theta"]) > 0.1  # genuinely oscillating
    return res


def test_first_integral_conserved_on_an_oscillating_branch():
    """Homogeneous unloaded birod: H = omega p - e (the 'energy of the ball' (7.2)) is constant."""
    prob = Problem(load_scene_text(HELIX.format(G=2 / 3, u=0.9, up=0.9, Lp=18.0, N=60))[0])
    res = oscillating(prob)
    E = reduced_energy(prob)
    s = np.linspace(0, 1, 61)  # the mesh points (N = 60): superconvergent Gauss values
    d = prob.samples(res, 61)
    e, p, _, _ = (np.array(v).ravel() for v in E.map(s.size)(d["theta"], d["omega"], d["q1"], s))
    H = d["omega"] * p - e
    # between mesh points the interpolant's error (h = 0.3, degree 4) shows at ~1e-7; at the mesh
    # points H is constant to the discretisation error of order h^8
    assert np.ptp(H) < 1e-8 * max(1.0, np.abs(H).max())


@pytest.mark.parametrize("u_minus,u_plus,Lp", [(0.9, 0.9, 18.0), (1.2, 0.5, 19.8)])
def test_euler_lagrange_of_the_sub_rods_energy(u_minus, u_plus, Lp):
    """Unloaded equilibria are stationary points of int e(theta, theta', U) ds0 over the four
    functions describing the birod (Sec. 6.1): de/dU = 0 and (de/dtheta')' = de/dtheta, with
    de/dtheta' = 0 at free ends — for identical and for different sub-rods (g = 1.1)."""
    prob = Problem(load_scene_text(HELIX.format(G=2 / 3, u=u_minus, up=u_plus, Lp=Lp, N=60))[0])
    res = prob.solve(guess=theta_guess(prob, lambda s: np.cos(2 * np.pi * s)))
    assert res.success, res.message
    assert np.abs(prob.samples(res, 41)["theta"]).max() > 0.1  # a genuinely 3D equilibrium
    E = reduced_energy(prob)
    m = 2001
    s = np.linspace(0, 1, m)
    d = prob.samples(res, m)
    _, p, dU, dth = (np.array(v).ravel() for v in E.map(m)(d["theta"], d["omega"], d["q1"], s))
    scale = np.abs(dth).max() + np.abs(p).max() + 1e-12
    assert np.abs(dU).max() < 1e-8 * scale
    # weak form of (de/dtheta')' = de/dtheta: p(s) - p(0) = int_0^s de/dtheta (cumulative Simpson,
    # O(h^4) on 2001 points; avoids differentiating p across the mesh points, where the
    # collocation polynomials' derivatives jump by O(h^d))
    from scipy.integrate import cumulative_simpson
    I = cumulative_simpson(dth, x=d["s0"], initial=0.0)
    assert np.abs(p - p[0] - I).max() < 1e-7 * scale * prob.model.L0m
    assert abs(p[0]) < 1e-8 * scale and abs(p[-1]) < 1e-8 * scale


def _expm_so3(w):
    """exp([w]x) by Rodrigues' formula."""
    th = np.linalg.norm(w)
    K = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    if th < 1e-14:
        return np.eye(3) + K
    return np.eye(3) + np.sin(th) / th * K + (1 - np.cos(th)) / th**2 * K @ K


def explicit_helix_energy(th, q1, g, a, rods, h=1e-5):
    """Energy per unit S^- of two rods glued with constant angle th, built explicitly: the minus
    rod's frame E(s) = exp(s [q]x) (the only constant-th configurations: q2, q3 are fixed by the
    gluing), r^+ = r^- + a E e1; each rod's Darboux vector by central differences of its frame,
    per unit of its own reference length (|r^+'| = g); energy sum of g^+- W^+- (2.20)."""
    q = np.array([q1, (1 - g * np.cos(th)) / a, -g * np.sin(th) / a])
    E = lambda s: _expm_so3(s * q)
    Rth = _expm_so3(np.array([th, 0, 0]))
    # the gluing, checked on the explicit curves: |r^+'| = g and the tangent angle is th
    rp_dot = E(0.0) @ (np.array([0, 0, 1.0]) + a * np.cross(q, [1.0, 0, 0]))
    assert abs(np.linalg.norm(rp_dot) - g) < 1e-12
    assert abs(np.arctan2(np.cross([0, 0, 1.0], rp_dot / g)[0], rp_dot[2] / g) - th) < 1e-12
    frames = {"minus": lambda s: E(s), "plus": lambda s: E(s) @ Rth @ np.diag([-1.0, -1.0, 1.0])}  # phi+ = 0
    total = 0.0
    for k, gk in (("minus", 1.0), ("plus", g)):
        D = frames[k]
        dD = (D(h) - D(-h)) / (2 * h)
        W = D(0.0).T @ dD  # [u]x per unit s0
        u = np.array([W[2, 1], W[0, 2], W[1, 0]]) / gk
        EI, b, G, uh = rods[k]
        K = np.array([EI, b * EI, G * EI])
        total += gk * 0.5 * np.sum(K * (u - np.array([0, uh, 0])) ** 2)
    return total


@pytest.mark.parametrize("case", [
    dict(Em=1.0, Ep=1.0, bm=1.0, bp=1.0, Gm=2 / 3, Gp=2 / 3, um=0.9, up=0.9, g=1.2),
    dict(Em=1.0, Ep=2.0, bm=1.5, bp=1.0, Gm=0.5, Gp=2 / 3, um=1.5, up=0.9, g=1.3)])
def test_helix_angle_for_different_sub_rods_against_explicit_geometry(case):
    """Different sub-rods (g != 1, different stiffnesses and curvatures): the model's helix angle is
    the constant-angle configuration of least energy built from explicit glued helices (scipy
    minimisation) — and satisfies the corrected V of errata E9, not (7.4)-(7.5) as printed."""
    from scipy.optimize import minimize
    c, a = case, 1.0
    text = f"""
model: spatial
rods:
  minus: {{length: 18.0, inextensible: true,
           stiffness: {{bend: {c['Em']}, bend_ratio: {c['bm']}, twist_ratio: {c['Gm']}}}, intrinsic: {{u2: {c['um']}}}}}
  plus: {{length: {18.0 * c['g']}, inextensible: true,
          stiffness: {{bend: {c['Ep']}, bend_ratio: {c['bp']}, twist_ratio: {c['Gp']}}}, intrinsic: {{u2: {c['up']}}}}}
attachment: {{distance: {a}}}
boundary: {{start: free, end: free}}
solve: {{degree: 4, intervals: 10, tolerance: 1.0e-11}}
"""
    prob = Problem(load_scene_text(text)[0])
    res = None
    for th0 in (0.6, 1.0, 1.4, 2.0):
        res = prob.solve(guess=theta_guess(prob, lambda s: th0 + 0 * s))
        if res.success and abs(res.summary["theta"]["mean"]) > 1e-6:
            break
    assert res.success and "helix_minus" in res.summary
    th_model = abs(res.summary["theta"]["mean"])
    rods = {"minus": (c["Em"], c["bm"], c["Gm"], c["um"]), "plus": (c["Ep"], c["bp"], c["Gp"], c["up"])}
    opt = minimize(lambda v: explicit_helix_energy(v[0], v[1], c["g"], a, rods), [th_model + 0.05, 0.0],
                   method="Nelder-Mead", options={"xatol": 1e-10, "fatol": 1e-14, "maxiter": 4000})
    assert abs(opt.x[0]) == pytest.approx(th_model, abs=1e-5)  # Nelder-Mead + central differences (h = 1e-5)
    g = c["g"]
    A = g**2 * (c["bm"] - c["Gm"]) * c["Em"] + (c["bp"] - c["Gp"]) * c["Ep"] / g  # errata E9
    B = g * c["bm"] * c["Em"] * (1 - a * c["um"]) + c["bp"] * c["Ep"] * (1 - a * c["up"])
    assert np.cos(th_model) == pytest.approx(B / A, rel=1e-9)


@pytest.mark.slow
def test_all_branches_of_the_fig15_birod_and_their_count():
    """Fig. 15 parameters (identical inextensible rods, Gamma = 2/3, a u2 = 0.9, g = 1, L = 18): V is
    M-shaped; two helices (one per handedness), the planar state, and k-oscillating branches for
    k = 1..floor(kappa L / pi), kappa^2 = 2 (A - B)/(a^2 EI) from the corrected V (errata E9) and the
    chord-bending inertia L_omom = EI/2 of identical rods — an analytic count, independent of the
    enumeration's own numbers. The count does not change between N and 2N intervals."""
    from birod_ocp.models.homogeneous import classify_potential, enumerate_branches

    G, u, g, L = 2 / 3, 0.9, 1.0, 18.0
    A, B = (1 - G) * (g**2 + 1 / g), (1 + g) * (1 - u)
    K = int(np.floor(np.sqrt(2 * (A - B)) * L / np.pi))
    assert K == 5
    counts = []
    for N in (40, 80):
        prob = Problem(load_scene_text(HELIX.format(G=G, u=u, up=u, Lp=L, N=N))[0])
        assert classify_potential(prob.model)["shape"] == "M"
        br = enumerate_branches(prob)
        assert all(b.status == "success" for b in br)
        rows = [b.row() for b in br]
        counts.append(len(rows))
        assert sorted(r["handedness"] for r in rows if r["branch"] == "helix") == ["left", "right"]
        assert [r["k"] for r in rows if r["k"]] == list(range(1, K + 1))
        for b in br:  # a k-oscillating branch crosses its mean k times... has k half waves
            if b.k:
                th = prob.samples(b.result, 801)["theta"]
                assert np.sum(np.diff(np.sign(th)) != 0) == b.k
    assert counts[0] == counts[1] == 3 + K


LOADED = """
model: spatial
rods:
  minus: {{length: 1.0, stiffness: {{stretch: 100.0, bend: 0.02, bend2: 0.03, twist: 0.015}}}}
  plus: {{length: 1.0, stiffness: {{stretch: 200.0, bend: 0.01, bend2: 0.04, twist: 0.01}}}}
attachment: {{distance: 0.1, polar_angle: {{minus: 0.0, plus: "pi"}}, glue: {glue}}}
boundary: {{start: clamped, end: {{force: {F}}}}}
solve: {{degree: 4, intervals: 20, tolerance: 1.0e-12}}
"""


def test_loaded_3d_cantilever_in_and_out_of_plane_and_glue_laws():
    """Straight birod clamped at s = 0, tip force P = 1e-6 (linear regime, corrections ~1e-8):
    in the plane of the rods the deflection is P L^3 / (3 K) with K of (5.26); out of that plane,
    with a rigid glue (theta = 0 prescribed), K = (EI)1^- + (EI)1^+; a free glue lets the rods turn
    about the chord (softer), an elastic glue lies in between; I1 = l1 is reported."""
    P, a, k1, k2 = 1e-6, 0.1, 100.0, 200.0
    K_in = 0.03 + 0.04 + a**2 * k1 * k2 / (k1 + k2)
    res = Problem(load_scene_text(LOADED.format(glue="free", F=[P, 0, 0]))[0]).solve()
    assert res.success and res.summary["end_position_minus"][0] == pytest.approx(P / (3 * K_in), rel=1e-6)
    tips = {}
    for name, glue in (("rigid", "{rigid: {theta: 0.0}}"), ("elastic", "{elastic: {stiffness: 5.0}}"),
                       ("free", "free")):
        prob = Problem(load_scene_text(LOADED.format(glue=glue, F=[0, P, 0]))[0])
        r = prob.solve()
        assert r.success, r.message
        tips[name] = r.summary["end_position_minus"][1]
        if name == "rigid":
            assert "theta" not in prob.bvp.x_names  # rigid glue: theta is not an unknown
        if name == "elastic":
            d = prob.samples(r, 11)
            assert np.allclose(d["l1"], -5.0 * d["theta"])  # I1 = -dW/dtheta, W = k theta^2/2
    assert tips["rigid"] == pytest.approx(P / (3 * (0.02 + 0.01)), rel=1e-6)
    assert tips["rigid"] < tips["elastic"] < tips["free"]


def test_spatial_effects_inextensible_and_rigid_glue_sizes():
    """An inextensible rod removes its stretch unknown and law; a rigid glue removes theta, Q, omega."""
    base = Problem(load_scene_text(LOADED.format(glue="free", F=[0, 0, 0]))[0])
    rigid = Problem(load_scene_text(LOADED.format(glue="{rigid: {theta: 0.0}}", F=[0, 0, 0]))[0])
    inext = Problem(load_scene_text(LOADED.format(glue="free", F=[0, 0, 0]).replace(
        "minus: {length: 1.0, stiffness: {stretch: 100.0,",
        "minus: {length: 1.0, inextensible: true, stiffness: {"))[0])
    N, d = 20, 4
    assert base.solver.size["variables"] - inext.solver.size["variables"] == N * d  # alpha_minus
    assert base.solver.size["constraints"] - inext.solver.size["constraints"] == N * d
    # theta and Q (states: 2 (N(d+1)+1)) and omega (N d), their equations and the two Q end conditions
    assert base.solver.size["variables"] - rigid.solver.size["variables"] == 2 * (N * (d + 1) + 1) + N * d
    assert base.bvp.f[base.bvp.x_names.index("Nx")].is_zero()  # no loads: no load terms


def test_results_do_not_depend_on_the_parameterisation():
    """The same physical birod described two ways: minus rod of initial length 18 with no growth,
    or of initial length 9 grown by gamma- = 2 (so g^- = dS^-/ds0 = 2 in the model's parameter);
    the plus rod likewise. Helix angle, energy and the end-to-end distance agree."""
    base = HELIX.format(G=2 / 3, u=0.9, up=0.9, Lp=18.0, N=20)
    half = base.replace("minus: {length: 18.0", "minus: {length: 9.0").replace(
        "plus: {length: 18.0", "plus: {length: 9.0").replace(
        "attachment:", "growth: {minus: {stretch: 2.0}, plus: {stretch: 2.0}}\nattachment:")
    out = []
    for text in (base, half):
        prob = Problem(load_scene_text(text)[0])
        res = prob.solve(guess=theta_guess(prob, lambda s: 0.8 + 0 * s))
        assert res.success, res.message
        d = prob.samples(res, 21)
        chord = np.linalg.norm([d["x_minus"][-1], d["y_minus"][-1], d["z_minus"][-1]])
        out.append((res.summary["theta"]["mean"], res.summary["elastic_energy"], chord))
    assert out[0] == pytest.approx(out[1], rel=1e-9)


def test_guess_with_state_replaces_one_state_only():
    """Guess.with_state (the seeds of branches and helices): state k becomes the value (a number or
    a function of s), every other state, z and w stay the model's guess, exactly."""
    prob = Problem(load_scene_text(SPATIAL % "free")[0])
    g0, k = prob.model.guess(), prob.bvp.x_names.index("theta")
    s = np.linspace(0.0, 1.0, 7)
    for value, expected in ((0.3, np.full(s.size, 0.3)), (np.sin, np.sin(s))):
        g = g0.with_state(k, value)
        X, X0 = np.asarray(g.x(s)), np.asarray(g0.x(s))
        assert np.array_equal(X[k], expected)
        assert np.array_equal(np.delete(X, k, axis=0), np.delete(X0, k, axis=0))
        assert g.z is g0.z and g.w is g0.w
    with pytest.raises(TypeError, match="function of s"):
        Guess().with_state(0, 1.0)

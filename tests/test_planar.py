"""Planar birods (paper Sec. 5) against closed forms and an independent scipy solver."""
import numpy as np
import pytest
from scipy.integrate import solve_bvp

from birod_ocp.problem import Problem
from birod_ocp.scene import load_scene_text

from tolerances import CLOSED_FORM_RTOL


def scene(km, kp, Km, Kp, um=0.0, up=0.0, g=1.0, a=0.1, beta="diagonal", L0m=1.0, start="clamped",
          end="free", extra="", minus_extra="", plus_extra="", intervals=10, degree=3):
    return load_scene_text(f"""
model: planar
rods:
  minus: {{length: {L0m}, stiffness: {{stretch: {km}, bend: {Km}}}, intrinsic: {{u2: {um}}}{minus_extra}}}
  plus: {{length: {L0m * g}, stiffness: {{stretch: {kp}, bend: {Kp}}}, intrinsic: {{u2: {up}}}{plus_extra}}}
attachment: {{distance: {a}, centreline: {beta}}}
boundary: {{start: {start}, end: {end}}}
solve: {{degree: {degree}, intervals: {intervals}, tolerance: 1.0e-10}}
{extra}
""")[0]


def solved(sc):
    prob = Problem(sc)
    res = prob.solve()
    assert res.success, res.message
    return prob, res


def linear_reference_516(km, kp, Km, Kp, um, up, g, a, beta):
    """(g^-, uhat2, K) from the matrix form (5.12)-(5.17): an independent linear-algebra route."""
    Kp_, Km_ = np.diag([kp, Kp]), np.diag([km, Km])
    Mp, Mm = np.array([[1, -a * (1 - beta)], [0, 1]]), np.array([[1, a * beta], [0, 1]])
    K = Mp.T @ (Kp_ / g) @ Mp + Mm.T @ Km_ @ Mm  # (5.15)
    v = Mp.T @ Kp_ @ np.array([1, up]) + Mm.T @ Km_ @ np.array([1, um])
    gm, uh = np.linalg.solve(np.array([[v[0], -K[0, 1]], [v[1], -K[1, 1]]]), [K[0, 0], K[1, 0]])  # (5.16)
    return gm, uh, K / gm  # (5.17)


def explicit_518_521(km, kp, Km, Kp, um, up, g, a, beta):
    """(5.18), (5.19) as printed and (5.21) with its K22 entry corrected (a -> a^2: errata E4)."""
    kap, h, rho = kp / km, Kp / Km, Km / (km * a**2)
    delta = a * um + h * a * up
    num = kap * (1 - g) + rho * delta * (g + kap)
    au = num / (rho * (g + h) * (1 + kap) + kap * (1 + rho * delta) - beta * num)  # (5.18)
    gm = (1 + kap / g) / (1 + kap) + au * (beta - (1 - beta) * kap / g) / (1 + kap)  # (5.19)
    off = a * beta - a * (1 - beta) * kap / g
    K = km / gm * np.array([[1 + kap / g, off],
                            [off, a**2 * beta**2 + a**2 * kap / g * (1 - beta) ** 2 + (1 + h / g) * rho * a**2]])
    return gm, au / a, K


PARAMS = [dict(km=1.3, kp=2.7, Km=0.02, Kp=0.045, um=0.3, up=-0.8, g=1.15, a=0.12, beta=0.3),
          dict(km=2.0, kp=1.0, Km=0.01, Kp=0.03, um=-1.0, up=0.5, g=0.85, a=0.07, beta=0.9),
          dict(km=1.0, kp=1.0, Km=0.02, Kp=0.02, um=0.0, up=0.0, g=1.2, a=0.1, beta=0.5)]


@pytest.mark.parametrize("pars", PARAMS)
def test_linear_reference_state_and_law(pars):
    _, res = solved(scene(**pars))
    s = res.summary
    gm, uh, K = linear_reference_516(**pars)
    assert s["g_minus"]["mean"] == pytest.approx(gm, rel=CLOSED_FORM_RTOL)
    assert s["reference_curvature_uhat2"]["mean"] == pytest.approx(uh, rel=CLOSED_FORM_RTOL)
    assert np.allclose(s["stiffness_matrix"], K, rtol=CLOSED_FORM_RTOL)
    gm2, uh2, K2 = explicit_518_521(**pars)
    assert (gm2, uh2) == pytest.approx((gm, uh), rel=1e-12)
    assert np.allclose(K2, K, rtol=1e-12)


def test_diagonal_beta_uncouples_the_linear_law():
    pars = dict(PARAMS[0], beta="diagonal")
    _, res = solved(scene(**pars))
    kap, g = pars["kp"] / pars["km"], pars["g"]
    assert res.summary["beta"] == pytest.approx(kap / (g + kap), rel=CLOSED_FORM_RTOL)  # under (5.21)
    K = np.array(res.summary["stiffness_matrix"])
    assert abs(K[0, 1]) < 1e-9 * np.sqrt(K[0, 0] * K[1, 1])


def test_g1_closed_forms_5_25_5_27():
    km, kp, Km, Kp, um, up, a = 1.5, 2.5, 0.02, 0.04, 0.4, -0.3, 0.1
    _, res = solved(scene(km, kp, Km, Kp, um, up, g=1.0, a=a))
    k = kp + km  # (5.25)
    K = Km + Kp + a**2 * km * kp / k  # (5.26)
    uh = (Km * um + Kp * up) / K  # (5.27)
    Kmat = res.summary["stiffness_matrix"]
    assert Kmat[0][0] == pytest.approx(k, rel=CLOSED_FORM_RTOL)
    assert Kmat[1][1] == pytest.approx(K, rel=CLOSED_FORM_RTOL)
    assert res.summary["reference_curvature_uhat2"]["mean"] == pytest.approx(uh, rel=CLOSED_FORM_RTOL)


def test_extensible_inextensible_5_34():
    Km, Kp, kp, um, up, g, a = 0.02, 0.05, 3.0, 0.2, -0.4, 1.1, 0.1
    sc = load_scene_text(f"""
model: planar
rods:
  minus: {{length: 1.0, inextensible: true, stiffness: {{bend: {Km}}}, intrinsic: {{u2: {um}}}}}
  plus: {{length: {g}, stiffness: {{stretch: {kp}, bend: {Kp}}}, intrinsic: {{u2: {up}}}}}
attachment: {{distance: {a}}}
boundary: {{start: clamped, end: free}}
solve: {{degree: 3, intervals: 10, tolerance: 1.0e-10}}
""")[0]
    prob, res = solved(sc)
    K = (Kp + g * Km + a**2 * kp) / g  # (5.34)
    uh = (g * (Kp * up + Km * um) + a * kp * (1 - g)) / (Kp + g * Km + a**2 * kp)
    assert res.summary["stiffness_matrix"][0][0] == pytest.approx(K, rel=CLOSED_FORM_RTOL)
    assert res.summary["reference_curvature_uhat2"]["mean"] == pytest.approx(uh, rel=CLOSED_FORM_RTOL)
    assert "alpha" not in prob.bvp.z_names and res.summary["beta"] == 0.0


def test_effects_inextensible_and_loads():
    base = scene(1.0, 2.0, 0.01, 0.02)
    loaded = scene(1.0, 2.0, 0.01, 0.02, extra="loads: {force: [0.0, -0.1]}")
    pb, pl = Problem(base), Problem(loaded)
    for name in ("nx", "ny"):
        assert pb.bvp.f[pb.bvp.x_names.index(name)].is_zero()
    assert not pl.bvp.f[pl.bvp.x_names.index("ny")].is_zero()
    assert pb.solver.size == pl.solver.size
    inext = load_scene_text("""
model: planar
rods:
  minus: {length: 1.0, inextensible: true, stiffness: {bend: 0.01}}
  plus: {length: 1.0, stiffness: {stretch: 2.0, bend: 0.02}}
attachment: {distance: 0.1}
boundary: {start: clamped, end: free}
solve: {degree: 3, intervals: 10}
""")[0]
    pi = Problem(inext)
    N, d = 10, 3
    # no stretch unknown alpha (N d), one reference stretch fewer (ahat^-) and no diagonal-beta
    # unknown (beta sits on the inextensible rod): 2 constants, N copies each tied by N - 1
    # equalities, plus their 2 equations
    assert pb.solver.size["variables"] - pi.solver.size["variables"] == N * d + 2 * N
    assert pb.solver.size["constraints"] - pi.solver.size["constraints"] == N * d + 2 * N


def test_timoshenko_ratio_converges_first_order():
    """|u_model/u_Timo - 1| = O(dT) as dT -> 0 (5.37): fitted slope in log-log is 1."""
    h1, h2, E1, E2, w, cm, cp = 0.3, 0.5, 2e5, 1e5, 10.0, 1.2e-5, 1.9e-5
    sc = load_scene_text(f"""
model: planar
rods:
  minus: {{length: 100.0, section: {{shape: rectangle, width: {w}, thickness: {h1}}},
           material: {{youngs_modulus: {E1}}}}}
  plus: {{length: 100.0, section: {{shape: rectangle, width: {w}, thickness: {h2}}},
          material: {{youngs_modulus: {E2}}}}}
attachment: {{distance: {(h1 + h2) / 2}}}
growth: {{time: 1.0, minus: {{thermal: {cm}}}, plus: {{thermal: {cp}}}}}
boundary: {{start: clamped, end: free}}
solve: {{degree: 3, intervals: 8, tolerance: 1.0e-12}}
""")[0]
    prob = Problem(sc)
    m, n = h1 / h2, E1 / E2
    dTs = np.array([25.0, 50.0, 100.0, 200.0])
    errs, res = [], None
    for dT in dTs:
        res = prob.solve(p={"t": dT}, guess=res)
        assert res.success, res.message
        timo = 6 * (cp - cm) * dT * (1 + m) ** 2 / ((h1 + h2) * (3 * (1 + m) ** 2 + (1 + m * n) * (m**2 + 1 / (m * n))))
        errs.append(abs(abs(res.summary["reference_curvature_uhat2"]["mean"]) / timo - 1))
    slope = np.polyfit(np.log(dTs), np.log(errs), 1)[0]
    assert abs(slope - 1) < 0.05, (errs, slope)
    assert errs[0] < 1e-3


def test_biring_limits_and_trivial_fit():
    """Fig. 9 parameters: E+ -> 0 gives uhat2 -> uhat2^- and beta -> 0; E+ -> inf gives uhat2^+, beta -> 1;
    the trivially fitting biring R- = R+ + a (5.42) is stress free."""
    a, Rp, Rm = 0.1, 1.0, 0.9
    r = a / 2
    def ring(Ep, Rm=Rm):
        k = lambda E: E * np.pi * r**2
        K = lambda E: E * np.pi * r**4 / 4  # (5.44)
        return scene(k(1.0), k(Ep), K(1.0), K(Ep), um=1 / Rm, up=1 / Rp, g=Rp / Rm, a=a, L0m=2 * np.pi * Rm)
    _, lo = solved(ring(1e-7))
    _, hi = solved(ring(1e7))
    assert lo.summary["reference_curvature_uhat2"]["mean"] == pytest.approx(1 / Rm, rel=1e-5)
    assert lo.summary["beta"] < 1e-6
    assert hi.summary["reference_curvature_uhat2"]["mean"] == pytest.approx(1 / Rp, rel=1e-5)
    assert hi.summary["beta"] > 1 - 1e-6
    prob, fit = solved(ring(3.0, Rm=Rp + a))
    data = prob.samples(fit, 21)
    assert np.abs(data["n3_minus"]).max() < 1e-10 and np.abs(data["n3_plus"]).max() < 1e-10
    assert np.abs(data["m2_minus"]).max() < 1e-10 and np.abs(data["m2_plus"]).max() < 1e-10


def test_closed_ring_keeps_alpha_one_and_length():
    """App. C: closing a birod with constant reference curvature into a ring leaves alpha = 1, so
    the ring's radius is L/(2 pi) with L the open reference length."""
    open_ = scene(1.0, 2.0, 0.01, 0.03, um=2.0, up=1.0, g=1.1, a=0.1, L0m=2.0)
    closed = scene(1.0, 2.0, 0.01, 0.03, um=2.0, up=1.0, g=1.1, a=0.1, L0m=2.0, intervals=40)
    closed = closed.with_overrides(["boundary=closed"])
    assert closed.data["boundary"]["closed"]
    _, ro = solved(open_)
    pc, rc = solved(closed)
    data = pc.samples(rc, 101)
    assert np.allclose(data["alpha"], 1.0, atol=1e-9)
    L = ro.summary["reference_length_L"]
    xc, yc = data["x"][:-1].mean(), data["y"][:-1].mean()  # 100 equally spaced points of the circle
    radius = np.hypot(data["x"] - xc, data["y"] - yc)
    # samples between mesh points carry the interpolant's O(h^(d+1)) error: (1/40)^4 ~ 4e-7
    assert np.allclose(radius, L / (2 * np.pi), rtol=2e-6)
    # (5.45): L = L^-/g^- with 1/g^- = 1 + beta (g - 1) (linear laws, diagonal beta)
    beta = rc.summary["beta"]
    assert L == pytest.approx(2.0 * (1 + beta * (1.1 - 1)), rel=CLOSED_FORM_RTOL)


def test_small_tip_load_cantilever_PL3_over_3K():
    P = 1e-6
    sc = scene(1.0, 2.0, 0.01, 0.03, a=0.1, end=f"{{force: [0.0, {-P}]}}")
    _, res = solved(sc)
    K = res.summary["stiffness_matrix"][1][1]
    # linear theory error ~ (P L^2/K)^2 ~ 1e-9 relative
    assert -res.summary["end_position"][1] == pytest.approx(P / (3 * K), rel=1e-6)


def test_large_deflection_cantilever_against_scipy():
    """Tip-loaded cantilever deflecting by ~60 degrees; the birod (diagonal beta, straight
    reference, g = 1, linear laws) is the extensible elastica N3 = k (alpha - 1), M2 = K u2: solved
    independently by scipy's solve_bvp (tol 1e-12 on a fine mesh)."""
    km, kp, Km, Kp, a, P = 10.0, 20.0, 0.01, 0.03, 0.1, 0.3
    sc = scene(km, kp, Km, Kp, a=a, end=f"{{force: [0.0, {-P}]}}", intervals=40, degree=4)
    _, res = solved(sc)
    k, K = km + kp, Km + Kp + a**2 * km * kp / (km + kp)

    def rhs(s, Y):
        x, y, th, m = Y
        nx, ny = 0.0, -P
        alpha = 1 + (nx * np.cos(th) + ny * np.sin(th)) / k
        return np.vstack([alpha * np.cos(th), alpha * np.sin(th), m / K, -alpha * (np.cos(th) * ny - np.sin(th) * nx)])

    bc = lambda Ya, Yb: np.array([Ya[0], Ya[1], Ya[2], Yb[3]])
    s = np.linspace(0, 1, 201)
    Y0 = np.vstack([s, -0.3 * s**2, -0.8 * s, P * (1 - s)])
    sol = solve_bvp(rhs, bc, s, Y0, tol=1e-12, max_nodes=200000)
    assert sol.success
    x_ref, y_ref = sol.sol(1.0)[:2]
    assert abs(x_ref - res.summary["end_position"][0]) < 1e-8
    assert abs(y_ref - res.summary["end_position"][1]) < 1e-8
    assert -res.summary["end_angle"] > 0.9  # genuinely large deflection


def test_nonuniform_reference_profiles_against_pointwise_516_and_quadrature():
    """Intrinsic curvature and growth varying along the rod, beta fixed: g^-(s0), uhat2(s0) are the
    pointwise solutions of (5.16); L = int gamma^-/g^- ds0 (4.6) by scipy quadrature."""
    from scipy.integrate import quad
    km, kp, Km, Kp, a, beta = 1.0, 2.0, 0.01, 0.03, 0.1, 0.4
    sc = scene(km, kp, Km, Kp, a=a, beta=beta, L0m=1.0,
               minus_extra="", extra='growth: {plus: {stretch: "1 + 0.2*s0"}}', intervals=20, degree=4)
    sc = sc.with_overrides(['rods.minus.intrinsic.u2="0.5 + sin(2*s0)"'])
    prob, res = solved(sc)
    assert "nonuniform_reference" in res.effects and "arc_length_map" in res.effects
    data = prob.samples(res, 21)
    for s0, gm, uh in zip(data["s0"], data["g_minus"], data["uhat2"]):
        g_ref, uh_ref, _ = linear_reference_516(km, kp, Km, Kp, 0.5 + np.sin(2 * s0), 0.0, 1 + 0.2 * s0, a, beta)
        assert gm == pytest.approx(g_ref, rel=1e-9) and uh == pytest.approx(uh_ref, rel=1e-9)
    L, _ = quad(lambda s0: 1 / linear_reference_516(km, kp, Km, Kp, 0.5 + np.sin(2 * s0), 0.0, 1 + 0.2 * s0,
                                                        a, beta)[0], 0, 1, epsrel=1e-13)
    assert res.summary["reference_length_L"] == pytest.approx(L, rel=1e-9)


def test_nonlinear_tension_reference_against_fsolve_of_5_7():
    """Neo-Hookean / Fung sub-rods: (5.7) solved by scipy fsolve in the paper's own unknowns
    (g^-, uhat2) with beta fixed — an independent route from the model's (E.6) formulation."""
    from scipy.optimize import fsolve
    mum, mup, nu, Km, Kp, um, up, g, a, beta = 1.0, 0.3, 2.0, 0.02, 0.01, 0.5, 2.0, 0.9, 0.1, 0.5
    sc = load_scene_text(f"""
model: planar
rods:
  minus: {{length: 1.0, tension_law: {{neo_hookean: {{mu: {mum}}}}}, stiffness: {{bend: {Km}}},
           intrinsic: {{u2: {um}}}}}
  plus: {{length: {g}, tension_law: {{fung: {{mu: {mup}, nu: {nu}}}}}, stiffness: {{bend: {Kp}}},
          intrinsic: {{u2: {up}}}}}
attachment: {{distance: {a}, centreline: {beta}}}
boundary: {{start: clamped, end: free}}
solve: {{degree: 3, intervals: 10, tolerance: 1.0e-10}}
""")[0]
    _, res = solved(sc)
    nh = lambda x: mum * (x**2 - 1 / x)
    fung = lambda x: mup * (x**2 - 1 / x) * np.exp(nu * (x**2 + 2 / x - 3))

    def eqs(v):  # (5.6)-(5.7) at alpha = 1, u2 = uhat2 with (5.2)-(5.3), (3.26)-(3.27)
        gm, uh = v
        am, ap = (1 + a * beta * uh) / gm, (1 - a * (1 - beta) * uh) / (g * gm)
        n3m, n3p = nh(am), fung(ap)
        m2m, m2p = Km * (uh / gm - um), Kp * (uh / (g * gm) - up)
        return [n3p + n3m, m2p + m2m - a * (1 - beta) * n3p + a * beta * n3m]

    gm, uh = fsolve(eqs, [1.0, 1.0], xtol=1e-14)
    assert np.max(np.abs(eqs([gm, uh]))) < 1e-12
    assert res.summary["g_minus"]["mean"] == pytest.approx(gm, rel=1e-9)
    assert res.summary["reference_curvature_uhat2"]["mean"] == pytest.approx(uh, rel=1e-9)


def test_coupled_nonlinear_reference_state_minimises_the_glued_energy():
    """Independent route: the reference state of a uniform birod minimises the sub-rods' energy per
    unit S^- over concentric-arc configurations (alpha^-, kappa): alpha^+ = (1 - a kappa) alpha^-/g,
    u^- = kappa alpha^-, u^+ = kappa alpha^-/g (geometry of two glued arcs at distance a), with
    W = W_t(alpha) + C (alpha - 1)(u - uhat) + EI (u - uhat)^2/2 (coupled stretch-bending law)."""
    from scipy.optimize import minimize
    mum, km, Kmb, Cm, um = 1.0, 3.0, 0.02, 0.05, 0.5
    mup, nu, Kpb, Cp, up = 0.4, 1.5, 0.01, -0.02, 1.5
    g, a = 1.15, 0.1
    sc = load_scene_text(f"""
model: planar
rods:
  minus: {{length: 1.0, tension_law: {{neo_hookean: {{mu: {mum}}}}},
           stiffness: {{stretch: {km}, bend: {Kmb}, coupling: {Cm}}}, intrinsic: {{u2: {um}}}}}
  plus: {{length: {g}, tension_law: {{fung: {{mu: {mup}, nu: {nu}}}}},
          stiffness: {{stretch: 1.0, bend: {Kpb}, coupling: {Cp}}}, intrinsic: {{u2: {up}}}}}
attachment: {{distance: {a}}}
boundary: {{start: clamped, end: free}}
solve: {{degree: 3, intervals: 8, tolerance: 1.0e-10}}
""")[0]
    prob, res = solved(sc)
    Wnh = lambda x: mum * ((x**3 - 1) / 3 - np.log(x))  # int_1^x mu (s^2 - 1/s) ds
    from scipy.integrate import quad
    Wf = lambda x: quad(lambda s: mup * (s**2 - 1 / s) * np.exp(nu * (s**2 + 2 / s - 3)), 1, x, epsabs=1e-15)[0]

    def energy(v):
        am, kap = v
        ap, u_m, u_p = (1 - a * kap) * am / g, kap * am, kap * am / g
        Wm = Wnh(am) + Cm * (am - 1) * (u_m - um) + 0.5 * Kmb * (u_m - um) ** 2
        Wp = Wf(ap) + Cp * (ap - 1) * (u_p - up) + 0.5 * Kpb * (u_p - up) ** 2
        return Wm + g * Wp

    opt = minimize(energy, [1.0, 1.0], method="Nelder-Mead", options={"xatol": 1e-12, "fatol": 1e-16, "maxiter": 20000})
    am, kap = opt.x
    data = prob.samples(res, 3)
    # Nelder-Mead locates a smooth minimum to ~sqrt(fatol)-level in the arguments: 1e-6 is safe
    assert data["ahat_minus"][1] == pytest.approx(am, abs=1e-6)
    assert data["ahat_plus"][1] == pytest.approx((1 - a * kap) * am / g, abs=1e-6)
    # and the linearised law is uncoupled at the diagonal beta (generalised (E.3))
    K = np.array(res.summary["stiffness_matrix"])
    assert abs(K[0, 1]) < 1e-9 * np.sqrt(K[0, 0] * K[1, 1])


def test_distributed_load_cantilever_qL4_over_8K():
    """Uniform transverse load q per unit reference length on a clamped-free straight birod:
    tip deflection q L^4 / (8 K) and clamp moment q L^2 / 2 in the linear regime (q L^3/K = 1e-6)."""
    q = -1e-6
    sc = scene(1.0, 2.0, 0.01, 0.03, a=0.1, extra=f"loads: {{force: [0.0, {q}]}}", intervals=20, degree=4)
    _, res = solved(sc)
    assert "distributed_force" in res.effects
    K = res.summary["stiffness_matrix"][1][1]
    assert res.summary["end_position"][1] == pytest.approx(q / (8 * K), rel=1e-6)
    assert res.summary["start_force"][1] == pytest.approx(q * 1.0, rel=1e-9)  # N(0) = N(L) + int F dS = q L

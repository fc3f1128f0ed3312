"""Line birods (paper Sec. 4) against closed forms and independent scipy references."""
import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from birod_ocp.problem import Problem
from birod_ocp.scene import load_scene_text

from tolerances import CLOSED_FORM_RTOL, QUADRATURE_RTOL


def scene(minus_law, plus_law, L0m=1.0, L0p=1.0, end="{force: 0.0}", extra="", minus_extra="", plus_extra=""):
    text = f"""
name: test-line
model: line
rods:
  minus: {{length: {L0m}, {minus_law}{minus_extra}}}
  plus: {{length: {L0p}, {plus_law}{plus_extra}}}
boundary: {{start: {{position: 0.0}}, end: {end}}}
solve: {{scheme: legendre, degree: 4, intervals: 10, tolerance: 1.0e-10}}
{extra}
"""
    return load_scene_text(text)[0]


def solved(sc):
    prob = Problem(sc)
    res = prob.solve()
    assert res.success, res.message
    return prob, res


def test_linear_closed_forms_4_9_4_10():
    kp, km, g, P = 3.0, 2.0, 1.3, 0.4
    sc = scene(f"stiffness: {{stretch: {km}}}", f"stiffness: {{stretch: {kp}}}", L0p=g, end=f"{{force: {P}}}")
    _, res = solved(sc)
    s = res.summary
    g_minus = (kp + g * km) / (g * (kp + km))  # (4.9)
    L = 1.0 / g_minus  # (4.6) with uniform g^-: L = L^-/g^- (the text after (4.9) has it inverted: errata E2)
    assert s["g_minus"]["mean"] == pytest.approx(g_minus, rel=CLOSED_FORM_RTOL)
    assert s["reference_length_L"] == pytest.approx(L, rel=CLOSED_FORM_RTOL)
    assert s["birod_stiffness_dN3_dalpha"] == pytest.approx(kp + km, rel=CLOSED_FORM_RTOL)  # (4.10)
    assert s["current_length"] == pytest.approx(L * (1 + P / (kp + km)), rel=CLOSED_FORM_RTOL)


def test_neo_hookean_closed_forms_4_13_4_14():
    mup, mum, g, P = 0.5, 1.0, 0.8, 0.2
    sc = scene(f"tension_law: {{neo_hookean: {{mu: {mum}}}}}", f"tension_law: {{neo_hookean: {{mu: {mup}}}}}",
               L0p=g, end=f"{{force: {P}}}")
    _, res = solved(sc)
    s = res.summary
    r = mup / mum
    g_minus = ((1 + r / g**2) / (1 + g * r)) ** (1 / 3)  # (4.13)
    mu = mum * (1 + r / g**2) ** (1 / 3) * (1 + g * r) ** (2 / 3)  # (4.14)
    assert s["g_minus"]["mean"] == pytest.approx(g_minus, rel=CLOSED_FORM_RTOL)
    assert mu == pytest.approx(mup * g * g_minus + mum * g_minus, rel=1e-12)  # mu = mu+ g+ + mu- g-
    assert s["birod_stiffness_dN3_dalpha"] == pytest.approx(3 * mu, rel=CLOSED_FORM_RTOL)
    alpha = brentq(lambda a: mu * (a**2 - 1 / a) - P, 0.5, 2.0, xtol=1e-15)  # the birod is neo-Hookean
    assert s["current_length"] == pytest.approx(alpha / g_minus, rel=CLOSED_FORM_RTOL)


def test_fung_skin_rhubarb_against_brentq_and_corrected_4_19():
    mum, mup, nu, Lm, Lp = 1.0, 0.01, 2.0, 1.0, 0.9
    sc = scene(f"tension_law: {{neo_hookean: {{mu: {mum}}}}}", f"tension_law: {{fung: {{mu: {mup}, nu: {nu}}}}}",
               L0m=Lm, L0p=Lp, plus_extra=", section: {shape: circle, radius: 0.3}",
               minus_extra=", section: {shape: circle, radius: 0.4}")
    _, res = solved(sc)

    def N3(alpha, L):  # (4.19) corrected: the minus term is alpha^2 L^2/(L^-)^2 (errata E3)
        ap, am = alpha * L / Lp, alpha * L / Lm
        return (mup * (ap**2 - 1 / ap) * np.exp(nu * (ap**2 + 2 / ap - 3)) + mum * (am**2 - 1 / am))

    L = brentq(lambda L: N3(1.0, L), 0.5, 1.5, xtol=1e-15)
    assert res.summary["reference_length_L"] == pytest.approx(L, rel=CLOSED_FORM_RTOL)
    h = 1e-5  # central difference, truncation ~ h^2 N3''' ~ 1e-10 relative
    dN = (N3(1 + h, L) - N3(1 - h, L)) / (2 * h)
    area = np.pi * (0.3**2 + 0.4**2)
    assert res.summary["youngs_modulus_effective"] == pytest.approx(dN / area, rel=1e-7)


def test_nonuniform_reference_against_quadrature():
    """g varies along the rod (gamma+ = 1 + s0/2): g^-(s0) pointwise from (4.5), L from (4.6)."""
    kp, km = 2.0, 1.0
    sc = scene(f"stiffness: {{stretch: {km}}}", f"stiffness: {{stretch: {kp}}}",
               extra='growth: {plus: {stretch: "1 + 0.5*s0"}}')
    prob, res = solved(sc)
    assert "nonuniform_reference" in res.effects
    g = lambda s0: 1 + 0.5 * s0
    g_minus = lambda s0: (kp + g(s0) * km) / (g(s0) * (kp + km))  # (4.9) pointwise
    L, _ = quad(lambda s0: 1 / g_minus(s0), 0, 1, epsrel=1e-13)
    assert res.summary["reference_length_L"] == pytest.approx(L, rel=QUADRATURE_RTOL)
    data = prob.samples(res, 33)
    assert np.allclose(data["g_minus"], g_minus(data["s0"]), rtol=QUADRATURE_RTOL)


def test_nonuniform_nonlinear_reference():
    """Neo-Hookean skin whose modulus varies along the rod: brentq pointwise + quad for L."""
    sc = scene('tension_law: {neo_hookean: {mu: 1.0}}', 'tension_law: {neo_hookean: {mu: "0.2 + s0"}}',
               L0p=1.2)
    prob, res = solved(sc)
    g = 1.2

    def g_minus(s0):
        mup = 0.2 + g * s0  # plus modulus at the paired point G0(s0) = 1.2 s0
        return brentq(lambda x: mup * (1 / (g * x) ** 2 - g * x) + (1 / x**2 - x), 0.2, 5.0, xtol=1e-15)

    L, _ = quad(lambda s0: 1 / g_minus(s0), 0, 1, epsrel=1e-13)
    assert res.summary["reference_length_L"] == pytest.approx(L, rel=QUADRATURE_RTOL)


def test_distributed_load():
    """N3' = -F with F constant per unit reference length, end free: N3(S) = F (L - S) and the
    current length is L + F L^2 / (2 k) for linear laws (k = k+ + k-)."""
    kp, km, F = 3.0, 1.0, 0.2
    sc = scene(f"stiffness: {{stretch: {km}}}", f"stiffness: {{stretch: {kp}}}", L0p=1.1,
               extra=f"loads: {{force: {F}}}")
    _, res = solved(sc)
    L = res.summary["reference_length_L"]
    assert "distributed_force" in res.effects
    assert res.summary["N3_start"] == pytest.approx(F * L, rel=CLOSED_FORM_RTOL)
    assert res.summary["current_length"] == pytest.approx(L + F * L**2 / (2 * (kp + km)), rel=CLOSED_FORM_RTOL)


def test_inextensible_minus_rod_carries_the_reaction():
    kp, P, g = 2.0, 0.3, 1.1
    sc = scene("inextensible: true", f"stiffness: {{stretch: {kp}}}", L0p=g, end=f"{{force: {P}}}")
    prob, res = solved(sc)
    data = prob.samples(res, 11)
    assert np.allclose(data["alpha"], 1.0)
    assert np.allclose(data["n3_plus"], kp * (1 / g - 1), rtol=CLOSED_FORM_RTOL)  # alpha+ = 1/g
    assert np.allclose(data["n3_minus"] + data["n3_plus"], P, rtol=CLOSED_FORM_RTOL)
    assert res.summary["current_length"] == pytest.approx(1.0, rel=CLOSED_FORM_RTOL)


def nlp_size(sc):
    return Problem(sc).solver.size


def test_effects_change_exactly_their_unknowns():
    ext = scene("stiffness: {stretch: 1.0}", "stiffness: {stretch: 2.0}", L0p=1.2)
    inext = scene("stiffness: {stretch: 1.0}", "inextensible: true", L0p=1.2)
    nonuni = scene("stiffness: {stretch: 1.0}", "stiffness: {stretch: 2.0}", L0p=1.2,
                   extra='growth: {plus: {stretch: "1 + 0.1*s0"}}')
    N, d = 10, 4
    a, b, c = nlp_size(ext), nlp_size(inext), nlp_size(nonuni)
    # an inextensible sub-rod removes the stretch unknown alpha and its law (N d each) and fixes
    # the reference state (g^- = 1/g): the constant g^- goes too — one copy per interval (N), tied
    # by N - 1 equalities, plus its equation (4.5)
    assert a["variables"] - b["variables"] == N * d + N
    assert a["constraints"] - b["constraints"] == N * d + N
    # non-uniform reference: g^- at collocation points (N d) and the state S (N(d+1)+1) replace
    # the N copies of the constant g^-; constraints: N d laws (4.5), N d + N colloc/continuity of S
    # and S(0) = 0 replace the N - 1 copy equalities and the single reference equation
    assert c["variables"] - a["variables"] == N * d + N * (d + 1) + 1 - N
    assert c["constraints"] - a["constraints"] == N * d + (N * d + N) + 1 - (N - 1) - 1


def test_no_loads_no_load_terms():
    unloaded = Problem(scene("stiffness: {stretch: 1.0}", "stiffness: {stretch: 2.0}"))
    loaded = Problem(scene("stiffness: {stretch: 1.0}", "stiffness: {stretch: 2.0}", extra="loads: {force: 0.1}"))
    k = unloaded.bvp.x_names.index("N3")
    assert unloaded.bvp.f[k].is_zero()
    assert not loaded.bvp.f[k].is_zero()
    assert "distributed_force" not in unloaded.model.effects
    assert unloaded.solver.size == loaded.solver.size


def test_growth_time_parameter_resolve_matches_fresh_build():
    base = scene("stiffness: {stretch: 1.0}", "stiffness: {stretch: 2.0}",
                 extra="growth: {time: 0.0, plus: {thermal: 0.5}}")
    prob = Problem(base)
    assert prob.parameter_names == ("t",)
    r0 = prob.solve()
    r1 = prob.solve(p={"t": 0.4}, guess=r0)  # rebuilt nothing
    fresh = Problem(base.with_overrides(["growth.time=0.4"])).solve()
    assert r1.success and fresh.success
    for key in ("reference_length_L", "birod_stiffness_dN3_dalpha"):  # same discretisation: to rounding
        assert r1.summary[key] == pytest.approx(fresh.summary[key], rel=1e-12)
    g = 1 + 0.5 * 0.4
    assert r1.summary["g"]["mean"] == pytest.approx(g, rel=1e-12)


def test_large_mesh_over_10000_unknowns():
    """Solver settings chosen at >= 10,000 unknowns (MUMPS scaling off: see colloc/solve.py)."""
    sc = scene('tension_law: {neo_hookean: {mu: 1.0}}', 'tension_law: {fung: {mu: 0.01, nu: 2.0}}', L0p=0.9,
               end="{force: 0.01}", extra='growth: {plus: {stretch: "1 + 0.05*sin(3*s0)"}}')
    sc = sc.with_overrides(["solve.intervals=1000"])
    prob = Problem(sc)
    assert prob.solver.size["variables"] >= 10_000
    res = prob.solve()
    assert res.success, res.message
    assert res.iterations <= 20  # a near-Newton square system: measured 3-4 iterations


def test_expression_gluing_and_non_unit_lengths():
    """G0(s0) = 0.75 s0 + 0.375 s0^2 on L0- = 2, L0+ = 3: g = G0'(s0) varies; L by quadrature of (4.9)."""
    kp, km = 2.0, 1.0
    sc = scene(f"stiffness: {{stretch: {km}}}", f"stiffness: {{stretch: {kp}}}", L0m=2.0, L0p=3.0,
               extra='attachment: {gluing: "0.75*s0 + 0.375*s0^2"}')
    _, res = solved(sc)
    g = lambda s0: 0.75 + 0.75 * s0
    g_minus = lambda s0: (kp + g(s0) * km) / (g(s0) * (kp + km))
    L, _ = quad(lambda s0: 1 / g_minus(s0), 0, 2, epsrel=1e-13)
    assert res.summary["reference_length_L"] == pytest.approx(L, rel=QUADRATURE_RTOL)
    assert res.summary["g"]["min"] == pytest.approx(0.75) and res.summary["g"]["max"] == pytest.approx(2.25)

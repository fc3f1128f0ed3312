"""Errata E9 (issue 18, item 8): read with the paper's own normalisation (H.2),
E+ = (EI)+/(g (EI)), E- = (EI)-/(EI), (EI) = (EI)+/g + (EI)-, the printed (7.5) is right
(identical rods: A = (1 - Gamma)(1 - g + g^2), B = 1, as Sec. 7.3 states), and (7.3)-(7.5) give
the model's helix angle once the g in the denominator of U2 in (7.4) is removed; as printed,
(7.4) does not. The reference is the model's own helix (a collocation solve), an independent
route to the paper's closed form; the corrected closed form matches it to rel 1e-9 (solve
tolerance 1e-11, constant-theta states are exact on any mesh).
"""
import numpy as np
import pytest

from birod_ocp import Problem, load_scene_text

CASES = [dict(Em=1.0, Ep=1.0, bm=1.0, bp=1.0, Gm=2 / 3, Gp=2 / 3, um=0.9, up=0.9, g=1.2),
         dict(Em=1.0, Ep=2.0, bm=1.5, bp=1.0, Gm=0.5, Gp=2 / 3, um=1.5, up=0.9, g=1.3)]


def paper_cos_theta_m(c, a=1.0, fixed=True):
    """cos theta_m = B (g - U2) / A from (7.3)-(7.5) with E+- of (H.2) and U2+- = a (g+-/g-) u2+-
    (R = S-: g- = 1, g+ = g); fixed=False keeps the printed denominator of (7.4)."""
    g = c["g"]
    EI = c["Ep"] / g + c["Em"]  # (H.2)
    Ep, Em = c["Ep"] / (g * EI), c["Em"] / EI
    U2p, U2m = a * g * c["up"], a * c["um"]
    den = c["bp"] * Ep + c["bm"] * Em * (1.0 if fixed else g)  # (7.4): printed "+ b- E- g"
    U2 = (c["bp"] * Ep * U2p + c["bm"] * Em * g * U2m) / den
    A = (c["bp"] - c["Gp"]) * Ep + g**2 * (c["bm"] - c["Gm"]) * Em  # (7.5)
    B = c["bm"] * Em + c["bp"] * Ep
    return B * (g - U2) / A, A, B  # V' = sin(th) [A cos(th) - B (g - U2)] = 0 of (7.3)


def model_theta_m(c, a=1.0):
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
    base = prob.model.guess()
    k = prob.bvp.x_names.index("theta")
    for th0 in (0.6, 1.0, 1.4, 2.0):
        res = prob.solve(guess=base.with_state(k, th0))
        if res.success and abs(res.summary["theta"]["mean"]) > 1e-6:
            return abs(res.summary["theta"]["mean"])
    raise AssertionError("no helix found")


def test_printed_75_with_H2_gives_section_73_constants():
    for g in (0.7, 1.0, 1.2, 5.0):
        c = dict(Em=1.0, Ep=1.0, bm=1.0, bp=1.0, Gm=2 / 3, Gp=2 / 3, um=0.0, up=0.0, g=g)
        _, A, B = paper_cos_theta_m(c)
        assert A == pytest.approx((1 - 2 / 3) * (1 - g + g * g), rel=1e-14)
        assert B == pytest.approx(1.0, rel=1e-14)


@pytest.mark.parametrize("case", CASES)
def test_corrected_74_gives_the_model_helix_angle(case):
    th = model_theta_m(case)
    cos_fixed, _, _ = paper_cos_theta_m(case, fixed=True)
    cos_printed, _, _ = paper_cos_theta_m(case, fixed=False)
    assert np.cos(th) == pytest.approx(cos_fixed, rel=1e-9)
    assert abs(np.cos(th) - cos_printed) > 1e-2  # the printed (7.4) is wrong for g != 1
    if case["Ep"] == case["Em"]:  # the erratum's example: 0.2903 (correct) vs 0.5473 (printed, (H.2))
        assert cos_fixed == pytest.approx(0.2903, abs=5e-5) and cos_printed == pytest.approx(0.5473, abs=5e-5)

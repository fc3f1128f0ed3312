"""Hard cases stay stable (issue 6), for the models that have landed (line so far)."""
import numpy as np
import pytest
from scipy.optimize import brentq

from birod_ocp.colloc.bvp import Guess
from birod_ocp.problem import Problem
from birod_ocp.scene import load_scene_text


def line_scene(minus, plus, L0p=0.9, end="{force: 0.01}", extra=""):
    return load_scene_text(f"""
model: line
rods: {{minus: {{length: 1.0, {minus}}}, plus: {{length: {L0p}, {plus}}}}}
boundary: {{start: {{position: 0.0}}, end: {end}}}
solve: {{degree: 4, intervals: 10, tolerance: 1.0e-10}}
{extra}
""")[0]


@pytest.mark.parametrize("contrast", [1e-6, 1e-3, 1.0, 1e3, 1e6])
def test_stiffness_contrast(contrast):
    """E+/E- from 1e-6 to 1e6: g^- from (4.9) to rounding (direct start, no homotopy needed here)."""
    km, kp, g = 1.0, contrast, 0.9
    res = Problem(line_scene(f"stiffness: {{stretch: {km}}}", f"stiffness: {{stretch: {kp}}}",
                             end="{force: 0.0}")).solve()
    assert res.success, res.message
    g_minus = (kp + g * km) / (g * (kp + km))
    assert res.summary["g_minus"]["mean"] == pytest.approx(g_minus, rel=1e-9)


@pytest.mark.parametrize("nu", [2.0, 5.0, 10.0])
def test_fung_skin_large_nu_correct_root(nu):
    """Fung skin with nu up to 10 and mu+/mu- = 0.01: the NLP finds the unique root of (4.18)."""
    mum, mup, g = 1.0, 0.01, 0.7
    res = Problem(line_scene("tension_law: {neo_hookean: {mu: 1.0}}",
                             f"tension_law: {{fung: {{mu: {mup}, nu: {nu}}}}}", L0p=g, end="{force: 0.0}")).solve()
    assert res.success, res.message

    def ref(x):  # (4.5) with (4.16), (4.17): alpha+ = 1/(g x), alpha- = 1/x
        ap, am = 1 / (g * x), 1 / x
        return mup * (ap**2 - 1 / ap) * np.exp(nu * (ap**2 + 2 / ap - 3)) + mum * (am**2 - 1 / am)

    x = brentq(ref, 0.2, 5.0, xtol=1e-15)
    assert res.summary["g_minus"]["mean"] == pytest.approx(x, rel=1e-9)


def test_unit_rescaling_gives_the_same_dimensionless_solution():
    """m -> mm and N -> mN: lengths x1000, forces x1000; stretches and g^- unchanged to 1e-9."""
    a = line_scene("stiffness: {stretch: 2.0}", "stiffness: {stretch: 5.0}", end="{force: 0.3}",
                   extra="loads: {force: 0.1}")
    b = load_scene_text("""
model: line
units: {length: mm, force: mN}
rods: {minus: {length: 1000.0, stiffness: {stretch: 2000.0}}, plus: {length: 900.0, stiffness: {stretch: 5000.0}}}
boundary: {start: {position: 0.0}, end: {force: 300.0}}
loads: {force: 0.1}
solve: {degree: 4, intervals: 10, tolerance: 1.0e-10}
""")[0]  # distributed force: 0.1 N/m = 0.1 mN/mm
    pa, pb = Problem(a), Problem(b)
    ra, rb = pa.solve(), pb.solve()
    assert ra.success and rb.success
    da, db = pa.samples(ra, 21), pb.samples(rb, 21)
    assert np.allclose(da["alpha"], db["alpha"], rtol=1e-9, atol=0)
    assert np.allclose(1000 * da["r"], db["r"], rtol=1e-9, atol=1e-9)
    assert np.allclose(1000 * da["N3"], db["N3"], rtol=1e-9, atol=0)
    assert ra.iterations == rb.iterations  # internal scaling: the same NLP


def test_warm_restart_at_most_one_iteration_and_nan_guess_recovery():
    prob = Problem(line_scene("tension_law: {neo_hookean: {mu: 1.0}}", "tension_law: {fung: {mu: 0.01, nu: 2.0}}"))
    r1 = prob.solve()
    r2 = prob.solve(guess=r1)
    assert r2.success and r2.iterations <= 1
    bad = prob.solve(guess=Guess(x=np.nan))
    assert not bad.success and bad.status == "invalid_guess" and "NaN" in bad.message
    again = prob.solve()
    assert again.success


def test_infeasible_or_failed_solve_never_success():
    """An extensible birod pulled far beyond what its law allows from a poor start, with only 2
    iterations: the result must not claim success, and says why."""
    sc = line_scene("tension_law: {neo_hookean: {mu: 1.0}}", "tension_law: {fung: {mu: 0.01, nu: 10.0}}",
                    end="{position: 3.0}").with_overrides(["solve.max_iter=2"])
    res = Problem(sc).solve()
    assert not res.success and res.status in ("max_iter", "invalid_number", "restoration_failed")

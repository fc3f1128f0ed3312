"""The Sec. 7 examples (paper Figs 12-18) run headless and match references derived here: the
paper's formulas for identical rods ((7.6), (7.9), (7.1) with E+ E- = g/(1 + g)^2, (6.54), (6.56))
with Uhat2 = g a u2, Uhat3 = g Gamma a u3 (errata E9), and the sub-rods' bending/twist energies of
constant-angle configurations written out below. Each example's main(tmp_path) runs once.

Tolerances (why each is what it is):
POTENTIAL_ATOL: V from the model and (7.6) are the same trigonometric polynomial evaluated in
    double precision (values up to ~10): 1e-12 is ~100 ulp.
BOUNDARY_ATOL: Brent's method stops with a bracket of 1e-12 on a u2, so Uhat2 = g a u2 is known
    to 5e-12 (g <= 5); V''(0) is an exact AD derivative. 1e-9 leaves margin.
EXACT_RTOL: constant-angle states are exact on any mesh (theta, the Darboux vector and the energy
    density are constants), limited by solve.tolerance 1e-10: tolerances.CLOSED_FORM_RTOL.
FIRST_INTEGRAL_RTOL: H = L_omom omega^2/2 + V(theta) at the mesh points of Gauss collocation
    (degree 4, h = 0.6): the superconvergent mesh values carry O(h^8) errors ~1e-7 relative on
    these O(1) quantities; 1e-6 (relative to max|V|) is robust and still catches a wrong V or m.
AMPLITUDE_ATOL: oscillating branches' turning points theta(0) against the amplitude solving the
    paper's half-period integral (scipy quad, epsrel 1e-12, brentq xtol 1e-13): the collocation
    error at the superconvergent mesh points (degree 4, 60 intervals) dominates: measured <= 3e-11
    (Fig. 15) and <= 2e-10 (Fig. 17); 1e-9 leaves margin and catches a wrong V, m or length.
    Except within SEPARATRIX = 1e-4 of the helix angle theta_m (only k = 1 at g = 5, Fig. 18:
    theta_m - A = 7.7e-7): there the turning point is exponentially sensitive to the solution
    (A = theta_m - O(exp(-kappa_m L))) and 60 intervals move it by ~3e-7 (|theta(0)| and
    |theta(L)| differ by 1e-7), so the distance theta_m - |theta(0)| is compared within a factor 2.
"""
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import IntegrationWarning, quad
from scipy.optimize import brentq

from tolerances import CLOSED_FORM_RTOL as EXACT_RTOL
from examples_loader import load_example as load

ROOT = Path(__file__).resolve().parents[1]
POTENTIAL_ATOL = 1e-12
BOUNDARY_ATOL = 1e-9
FIRST_INTEGRAL_RTOL = 1e-6
AMPLITUDE_ATOL = 1e-9
SEPARATRIX = 1e-4
GAMMA = 2 / 3



# -- references: the paper's (7.6), (7.9) and (7.1) for identical rods (a = 1, EI = 1) ---------------
def V76(th, g, U2=0.0, U3=0.0, G=GAMMA):
    return (g - U2) * np.cos(th) - (1 - G) / 4 * (1 - g + g * g) * np.cos(2 * th) - U3 * np.sin(th)


def dV76(th, g, U2=0.0, U3=0.0, G=GAMMA):
    return -(g - U2) * np.sin(th) + (1 - G) / 2 * (1 - g + g * g) * np.sin(2 * th) - U3 * np.cos(th)


def EE(g):
    """E+ E- with E+ = (EI)+/(g (EI)), E- = (EI)-/(EI), (EI) = (EI)- + (EI)+/g, identical rods."""
    return (1 / (g + 1)) * (g / (g + 1))


def constant_angle_energy_density(th, g, u2, G=GAMMA, a=1.0):
    """Energy per unit S- of two identical rods glued at the constant angle th (unit EI, b = 1),
    q = (0, (1 - g cos th)/a, -g sin th/a) the Darboux vector of the minus rod's frame (the
    gluing r+ = r- + a d1 with |r+'| = g): minus rod u- = q; plus rod u+ = R(e1, th)^T q / g
    in its mirrored frame (d1+ = -d1, d2+ = -e2+); energy sum g+- K (u - uhat)^2 / 2."""
    c, s = np.cos(th), np.sin(th)
    minus = 0.5 * (((1 - g * c) / a - u2) ** 2 + G * (g * s / a) ** 2)
    plus = g * 0.5 * (((g - c) / (g * a) - u2) ** 2 + G * (s / (g * a)) ** 2)
    return minus + plus


def half_period(A, g, U2, G=GAMMA):
    """Half period in R of (7.1) about theta = 0 with turning points +-A: int dtheta/theta_R with
    theta_R^2 = 2 (V(A) - V(theta))/(E+E-) (first integral (7.2)), theta = A sin(phi); V(A) - V(theta)
    of (7.6) (Uhat3 = 0) by sum-to-product, free of cancellation near the turning points."""
    alpha, beta = (1 - G) * (1 - g + g * g), g - U2

    def f(p):
        dm = 2 * A * np.sin(np.pi / 4 - p / 2) ** 2  # A - theta
        dp = 2 * A * np.sin(np.pi / 4 + p / 2) ** 2  # A + theta
        dV = -2 * beta * np.sin(dp / 2) * np.sin(dm / 2) + alpha / 2 * np.sin(dp) * np.sin(dm)
        return A * np.cos(p) / np.sqrt(2 * dV / EE(g))

    with warnings.catch_warnings():  # roundoff warnings at epsrel 1e-12 near the separatrix
        warnings.simplefilter("ignore", IntegrationWarning)
        return quad(f, -np.pi / 2, np.pi / 2, epsrel=1e-12, limit=500)[0]


# -- Fig. 12 ------------------------------------------------------------------------------------------
def test_fig12_potential_is_7_6(tmp_path):
    out = load("fig12_potential").main(tmp_path)
    assert out["path"].stat().st_size > 0
    th = out["theta"]
    for name, panel in out["panels"].items():
        U2, phi = panel["U2"], panel["phi"]
        for r in panel["rows"]:
            g = r["g"]
            U3 = (g - U2) * np.tan(phi)  # (7.7): phi = arctan(Uhat3/(g - Uhat2))
            ref = V76(th, g, U2, U3)
            np.testing.assert_allclose(r["V"], ref - ref.min(), rtol=0, atol=POTENTIAL_ATOL)
            alpha, beta = (1 - GAMMA) * (1 - g + g * g), g - U2
            if phi == 0:  # V' = sin(th) (-beta + alpha cos th): hill iff beta > alpha, M iff 0 < beta < alpha
                assert r["shape"] == ("hill" if beta > alpha else "M" if beta > 0 else "other"), (name, g)
                if r["shape"] == "M":
                    ext = sorted(e["theta"] for e in r["extrema"])
                    np.testing.assert_allclose(ext, [-np.arccos(beta / alpha), 0, np.arccos(beta / alpha)],
                                               atol=1e-10)
            else:  # the hill's maximum moves to theta < 0 (right-handed helices, Sec. 7.3)
                assert r["shape"] == "hill"
                th_max = brentq(dV76, -np.pi / 2 + 1e-9, 0.0, args=(g, U2, U3), xtol=1e-14)
                (e,) = r["extrema"]
                assert e["V"] == "max" and e["theta"] == pytest.approx(th_max, abs=1e-10) and th_max < 0
    # the same phase from twisted polar angles (reference twist of (6.45)) as from intrinsic twist
    assert out["polar_angle_max_abs_diff"] < POTENTIAL_ATOL


# -- Fig. 13 ------------------------------------------------------------------------------------------
def test_fig13_boundary_is_the_parabola_7_9(tmp_path):
    out = load("fig13_hill_m_boundary").main(tmp_path)
    assert out["path"].stat().st_size > 0
    assert len(out["boundary"]) >= 4 and GAMMA in out["boundary"]
    for G, b in out["boundary"].items():
        g = b["g"]
        np.testing.assert_allclose(b["U2"], g - (1 - G) * (1 - g + g * g), rtol=0, atol=BOUNDARY_ATOL)
    # every grid point classified from the model's V lies on the side of (7.9) it should; 'other'
    # (maxima beyond +-pi/2) is the part of the M region with Uhat2 > g, where cos(theta_m) < 0
    grid = out["grid"]
    U2, g = np.meshgrid(grid["U2"], grid["g"])
    par = g - (1 - GAMMA) * (1 - g + g * g)
    assert np.abs(U2 - par).min() > 1e-3 and np.abs(U2 - g).min() > 1e-3  # no point on a boundary
    expected = np.where(U2 < par, "hill", np.where(U2 < g, "M", "other"))
    assert (grid["shapes"] == expected).all()
    assert {"hill", "M"} <= set(grid["shapes"].ravel())


# -- Fig. 14 ------------------------------------------------------------------------------------------
def test_fig14_single_equilibria(tmp_path):
    path, cases = load("fig14_hill_shapes").main(tmp_path)
    assert path.stat().st_size > 0
    assert all(c["success"] for c in cases.values()), {n: c["status"] for n, c in cases.items()}
    a, L = 1.0, 18.0
    for name, c in cases.items():
        if "mesh" not in c:
            continue
        g, U0, U1, U3 = c["g"], c["U0"], c["U1"], c["U3"]
        mesh = c["mesh"]
        if c["shape"] is not None:
            assert c["shape"] == "hill", name
        # (6.56): theta' = Uhat0 (per R = S-/a) at both free ends
        assert mesh["omega"][0] == pytest.approx(U0 / a, abs=1e-9)
        assert mesh["omega"][-1] == pytest.approx(U0 / a, abs=1e-9)
        # (6.54) with E+ - E- = (1 - g)/(1 + g): a U = Uhat1/2 - (E+ - E-)(a theta' - Uhat0)/2
        U_ref = U1 / 2 - (1 - g) / (1 + g) * (a * mesh["omega"] - U0) / 2
        np.testing.assert_allclose(a * mesh["U"], U_ref, rtol=0, atol=1e-8)
        if U0 == 0:  # theta stays on the maximum of (7.6)
            th_m = 0.0 if U3 == 0 else brentq(dV76, -np.pi / 2 + 1e-9, 0.0, args=(g, 0.0, U3), xtol=1e-14)
            np.testing.assert_allclose(mesh["theta"], th_m, rtol=0, atol=1e-9)
        else:  # over the maximum, ending at the height it started (first integral (7.2))
            assert np.ptp(mesh["theta"]) > 0.1
            assert c["V_ends"][0] == pytest.approx(c["V_ends"][1], abs=1e-8)
            if U3 == 0:  # symmetric V: theta(L) = -theta(0)
                assert mesh["theta"][-1] == pytest.approx(-mesh["theta"][0], abs=1e-8)
            assert c["H_ptp"] < FIRST_INTEGRAL_RTOL * max(1.0, abs(V76(0.0, g, 0.0, U3)))
        if U0 == 0 and U3 == 0:  # planar states (straight or an arc): energy of the sub-rods' laws
            ref = L * constant_angle_energy_density(0.0, g, 0.0)
            assert c["energy"] == pytest.approx(ref, rel=EXACT_RTOL, abs=1e-12)
    # Uhat1 bends the birod about the chord at no cost: its energy is that of Uhat1 = 0
    for ex in (1, 2, 3):
        assert cases[f"fig14-ex{ex}-3"]["energy"] == pytest.approx(cases[f"fig14-ex{ex}-1"]["energy"],
                                                                   rel=EXACT_RTOL, abs=1e-12)
    # Example 3 with the twist in the polar angles: the same helix (theta > 0 would be left-handed)
    pol, ref = cases["fig14-ex3-1-polar"], cases["fig14-ex3-1"]
    np.testing.assert_allclose(pol["theta"], ref["mesh"]["theta"], rtol=0, atol=1e-9)
    assert pol["energy"] == pytest.approx(ref["energy"], rel=EXACT_RTOL)
    assert ref["helix"]["handedness"] == "right"  # theta < 0: right-handed (Sec. 7.3), by geometry


# -- Figs 15-18: every branch ------------------------------------------------------------------------
def check_all_branches(out, g, U2, L, K_expected, a=1.0):
    """Counts, helix angles and energies, oscillation amplitudes and the energy ordering against
    (7.1)/(7.6) for identical rods."""
    rows = out["rows"]
    assert out["shape"]["shape"] == "M"
    assert all(r["status"] == "success" for r in rows), [(r["branch"], r["status"]) for r in rows]
    alpha, beta = (1 - GAMMA) * (1 - g + g * g), g - U2
    # small oscillations about theta = 0 of (7.1): kappa_R^2 = V''(0)/(E+E-) = (alpha - beta)/(E+E-)
    kappa = np.sqrt((alpha - beta) / EE(g)) / a  # per unit S-
    K = int(np.floor(kappa * L / np.pi))
    assert K == K_expected
    assert len(rows) == 3 + K
    assert sorted(r["k"] for r in rows if r["k"]) == list(range(1, K + 1))
    # the chord-bending inertia of identical rods: L_omom = EI/(1 + g) = a^2 (EI) E+E- / g... per s0
    assert out["L_omom"] == pytest.approx(1 / (1 + g), rel=1e-12)
    # helices at the maxima of (7.6): cos theta_m = beta/alpha; energy of the sub-rods' laws
    th_m = np.arccos(beta / alpha)
    by = {(r["branch"], r["handedness"]): r for r in rows}
    for hand, sign in (("right", -1), ("left", 1)):
        r = by[("helix", hand)]
        assert r["theta_min"] == pytest.approx(sign * th_m, abs=1e-9)
        assert r["theta_max"] == pytest.approx(sign * th_m, abs=1e-9)
        assert r["energy"] == pytest.approx(L * constant_angle_energy_density(th_m, g, U2 / (g * a)), rel=EXACT_RTOL)
        assert out["helix"][hand]["handedness"] == hand  # the sign of the centreline's torsion
    planar = by[("planar", "planar")]
    assert abs(planar["theta_max"]) < 1e-10
    assert planar["energy"] == pytest.approx(L * constant_angle_energy_density(0.0, g, U2 / (g * a)), rel=EXACT_RTOL)
    # k-oscillating: turning points at the free ends, amplitude from the half-period integral
    osc = sorted((r for r in rows if r["k"]), key=lambda r: r["k"])
    for r in osc:
        k = r["k"]
        theta = out["samples"][f"{k}-oscillating"]["theta"]
        A = brentq(lambda A: half_period(A, g, U2) - L / (a * k), 1e-6, th_m * (1 - 1e-13), xtol=1e-13)
        for end in (theta[0], theta[-1]):
            if th_m - A > SEPARATRIX:
                assert abs(end) == pytest.approx(A, abs=AMPLITUDE_ATOL), k
            else:  # exponentially close to the helices: compare the distance to them
                assert 0.5 < (th_m - abs(end)) / (th_m - A) < 2.0, k
        assert np.sum(np.diff(np.sign(theta[np.abs(theta) > 1e-12])) != 0) == k  # k crossings of theta = 0
    # energies: the helices lowest, then k = 1, 2, ..., the planar state highest
    E = [by[("helix", "right")]["energy"]] + [r["energy"] for r in osc] + [planar["energy"]]
    assert np.all(np.diff(E) > 0)
    assert by[("helix", "left")]["energy"] == pytest.approx(E[0], rel=EXACT_RTOL)


@pytest.mark.slow
def test_fig15_16_all_branches(tmp_path):
    out = load("fig15_16_large_u2").main(tmp_path)
    assert all(p.stat().st_size > 0 for p in out["paths"])
    check_all_branches(out, g=1.0, U2=0.9, L=18.0, K_expected=5)


@pytest.mark.slow
def test_fig17_18_all_branches(tmp_path):
    out = load("fig17_18_large_g").main(tmp_path)
    assert all(p.stat().st_size > 0 for p in out["paths"])
    check_all_branches(out, g=5.0, U2=0.0, L=6.08, K_expected=7)


def test_fig12_18_common_reference_rod():
    """The drawing helper's unglued rod: pure bending closes a circle of radius 1/u; bending and
    twist make a helix of radius kappa/(kappa^2 + tau^2)."""
    ref = load("fig12_18_common").reference_rod
    r = ref([0.0, 0.5, 0.0], 2 * np.pi / 0.5, n=4001)
    assert np.linalg.norm(r[:, -1] - r[:, 0]) < 1e-5
    c = 0.5 * (r.max(axis=1) + r.min(axis=1))
    assert np.abs(r[1]).max() < 1e-12  # bending about d2 = e2: the circle lies in the (e1, e3) plane
    np.testing.assert_allclose(np.linalg.norm((r - c[:, None])[[0, 2]], axis=0), 2.0, rtol=1e-5)
    kap, tau = 0.4, 0.3
    r = ref([0.0, kap, tau], 40.0, n=8001)
    axis = np.array([0.0, kap, tau]) / np.hypot(kap, tau)  # the (constant) Darboux vector
    np.testing.assert_allclose(axis @ r, np.linspace(0, 40.0, 8001) * tau / np.hypot(kap, tau), atol=1e-6)
    perp = r - np.outer(axis, axis @ r)
    c = perp.mean(axis=1)  # over ~4 turns the circle's centre is the mean, up to a partial turn
    rad = np.linalg.norm(perp - c[:, None], axis=0)
    assert np.ptp(rad) < 0.2 * kap / (kap**2 + tau**2)

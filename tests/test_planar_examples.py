"""The planar examples (paper Sec. 5) run headless and match independent references.

Each test runs an example's main(tmp_path) once and checks the numbers it returns against a
reference derived here from the sub-rods' data, not from the example's own formulas.

Tolerances (why each is what it is):
EXACT_RTOL: quantities that are constants of a uniform reference state ((E.6) unknowns: uhat2,
    L, stiffness) or exact for any mesh (constant strains); limited only by the solver tolerance
    1e-10 times small condition numbers: 1e-8 leaves margin (= tolerances.CLOSED_FORM_RTOL).
SHAPE_RTOL: radii measured on sampled shapes between collocation points (degree 3, 20
    intervals over a full turn: interpolation error ~1e-5 pointwise, ~1e-7 on the mean).
BISECTION_RTOL: the flat E+ are bisected to a bracket of 1e-8 (relative) on uhat2 values exact
    to ~1e-12; 1e-7 covers both.
"""
from pathlib import Path

import numpy as np
import pytest

from tolerances import CLOSED_FORM_RTOL as EXACT_RTOL
from examples_loader import load_example as load

ROOT = Path(__file__).resolve().parents[1]
SHAPE_RTOL = 1e-5
BISECTION_RTOL = 1e-7



def test_timoshenko_ratio_tends_to_one(tmp_path):
    path, dT, ratios = load("timoshenko_bimetal").main(tmp_path)
    assert path.stat().st_size > 0
    # (5.37) is the first-order (small c dT) result: ratio = 1 + O(c dT), c ~ 1e-5 per K
    assert abs(ratios[0] - 1) < 2e-5
    assert np.all(np.abs(ratios - 1) < 2 * 1.9e-5 * dT)
    slope = np.polyfit(dT[:4], ratios[:4], 1)
    assert slope[1] == pytest.approx(1.0, abs=1e-8)  # extrapolated to dT = 0
    # exact in g: (5.18) with delta = 0 and (5.38) (m = h+/h-, n = E+/E-), i.e. the corrected (5.39)
    # a uhat2 = 3 (1 - g)(1 + m)^2 / ((g + n m^3)(1 + 1/(m n)) + 3 (1 - beta (1 - g))(1 + m)^2);
    # at g = 1 its denominator is Timoshenko's 3 (1 + m)^2 + (1 + m n)(m^2 + 1/(m n)).
    m, n, a = 0.5 / 0.3, 1e5 / 2e5, 0.4
    g = (1 + 1.9e-5 * dT) / (1 + 1.2e-5 * dT)
    beta = m * n / (g + m * n)
    u = 3 * (1 - g) * (1 + m) ** 2 / ((g + n * m**3) * (1 + 1 / (m * n)) + 3 * (1 - beta * (1 - g)) * (1 + m) ** 2) / a
    hm, hp = 0.3, 0.5
    mt, nt = hm / hp, 2e5 / 1e5
    timo = 6 * 0.7e-5 * dT * (1 + mt) ** 2 / ((hm + hp) * (3 * (1 + mt) ** 2 + (1 + mt * nt) * (mt**2 + 1 / (mt * nt))))
    np.testing.assert_allclose(ratios * timo, np.abs(u), rtol=EXACT_RTOL)


def test_open_biring_flat_points(tmp_path):
    paths, E, u, flat = load("open_biring_fig9").main(tmp_path)
    assert all(p.stat().st_size > 0 for p in paths)
    # uhat2 = 0 <=> ah- = g ah+ in (E.6); with n3+ + n3- = 0 that gives
    # ah- - 1 = k+ (g - 1)/(k+ + g k-), and M2 = 0 becomes a k- (ah- - 1) = K+ u+ + K- u-.
    # With k = E A, K = E I, E- = 1, x = E+: I u+ x^2 + (I (g u+ + u-) - a A (g - 1)) x + I g u- = 0.
    a, Rp, Rm = 0.1, 1.0, 0.9
    A, I = np.pi * (a / 2) ** 2, np.pi * (a / 2) ** 4 / 4
    g, up, um = Rp / Rm, 1 / Rp, 1 / Rm
    roots = np.sort(np.roots([I * up, I * (g * up + um) - a * A * (g - 1), I * g * um]).real)
    np.testing.assert_allclose(flat, roots, rtol=BISECTION_RTOL)
    # Fig. 9B: uhat2 -> uhat2- as E+ -> 0, -> uhat2+ as E+ -> oo, negative between the flat points
    assert u[0] == pytest.approx(um, rel=0.05) and u[-1] == pytest.approx(up, rel=0.05)
    between = (E > roots[0]) & (E < roots[1])
    assert np.all(u[between] < 0) and np.all(u[~between] > 0)


def test_closed_biring_radius_and_stretch(tmp_path):
    path, rows, fit = load("closed_biring").main(tmp_path)
    assert path.stat().st_size > 0
    Rm, Rp = 0.9, 1.0
    for r in rows:
        kappa, g = r["E_plus"], Rp / Rm  # k+/k- (equal sections, E- = 1)
        expected = Rm * (1 + kappa * (g - 1) / (g + kappa))  # (5.45): L = 2 pi R-/g-, diagonal beta
        assert r["max_abs_alpha_minus_1"] < 1e-10  # App. C: closing does not stretch
        assert r["radius_curvature"] == pytest.approx(expected, rel=EXACT_RTOL)
        assert r["L_over_2pi"] == pytest.approx(expected, rel=EXACT_RTOL)
        assert r["radius_shape"] == pytest.approx(expected, rel=SHAPE_RTOL)
    # (5.42) R- = R+ + a: stress free; energy scale of the rods' bending, K- (2 pi R-)/R-^2 ~ 3e-5
    assert fit["elastic_energy"] < 1e-20
    assert fit["max_abs_stress"] < 1e-12
    assert fit["radius_minus"] == pytest.approx(fit["R_minus"], rel=SHAPE_RTOL)
    assert fit["radius_plus"] == pytest.approx(fit["R_plus"], rel=SHAPE_RTOL)


def test_buckling_both_directions_equal_energy(tmp_path):
    path, out = load("buckling_clamped").main(tmp_path)
    assert path.stat().st_size > 0
    km, kp, Km, Kp, a, L = 1000.0, 3000.0, 0.01, 0.02, 0.02, 1.0
    K = Km + Kp + a**2 * km * kp / (km + kp)  # (5.26), g = 1
    assert out["K"] == pytest.approx(K, rel=EXACT_RTOL)
    P_euler = 4 * np.pi**2 * K / L**2
    assert out["P_euler"] == pytest.approx(P_euler, rel=EXACT_RTOL)
    # extensible clamped-clamped bifurcation: alpha P = K (2 pi/L)^2 with alpha = 1 - P/k; the
    # A^2-extrapolation of the post-buckled branch has an O(A^4) error (~1e-8 here)
    k = km + kp
    P_ext = k / 2 * (1 - np.sqrt(1 - 4 * P_euler / k))
    assert out["P_critical"] == pytest.approx(P_ext, rel=1e-6)
    assert out["P_critical"] == pytest.approx(P_euler, rel=2 * P_euler / k)  # shift ~ P_euler/k = 0.3%
    # below delta_E straight (|y| at solver noise), above it buckled both ways
    before = out["deltas"] < P_euler * L / k
    for ys in (out["max_abs_y_up"], out["max_abs_y_down"]):
        ys = np.asarray(ys)
        assert np.all(ys[before] < 1e-9 * L) and np.all(ys[~before] > 1e-3 * L)
    assert out["y_up"] > 0 > out["y_down"]
    assert out["y_up"] == pytest.approx(-out["y_down"], rel=EXACT_RTOL)
    # with diagonal beta the birod (N3 = k(alpha - 1), M2 = K u2) and its collocation NLP are
    # symmetric under y -> -y, so the energies differ only by the solver's termination
    assert out["energy_up"] == pytest.approx(out["energy_down"], rel=EXACT_RTOL)


def test_extensible_inextensible_against_sub_rod_laws(tmp_path):
    path, out = load("extensible_inextensible").main(tmp_path)
    assert path.stat().st_size > 0
    Km, Kp, kp, um, up, a = 0.02, 0.01, 50.0, 0.5, -0.3, 0.05
    g = out["g"]
    # beta = 0 (5.31): u2- = u2, u2+ = u2/g, alpha+ = (1 - a u2)/g and, by (3.27),
    # M2(u2) = K+ (u2/g - u+) + K- (u2 - u-) - a k+ ((1 - a u2)/g - 1), linear in u2
    M2 = lambda u2: Kp * (u2 / g - up) + Km * (u2 - um) - a * kp * ((1 - a * u2) / g - 1)
    K = M2(1.0) - M2(0.0)
    uhat = -M2(0.0) / K
    assert out["beta"] == 0.0
    np.testing.assert_allclose(out["K"], K, rtol=EXACT_RTOL)
    np.testing.assert_allclose(out["uhat2"], uhat, rtol=0, atol=EXACT_RTOL * np.abs(uhat).max())
    np.testing.assert_allclose(out["uhat2_5_34"], uhat, rtol=0, atol=EXACT_RTOL * np.abs(uhat).max())  # (5.34)
    np.testing.assert_allclose(out["u2_loaded"], out["u2_loaded_expected"], rtol=EXACT_RTOL)

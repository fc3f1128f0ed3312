"""The one energy functional per model (BVP energy, integrated by the transcription with the
collocation quadrature): the glue potential is in it, it converges at the scheme's order, and the
discrete energy is stationary on the discrete kinematic constraint manifold at an equilibrium.

Tolerances (why each is what it is):
EXACT_RTOL: constant-angle helices are exact on any mesh (tolerances.CLOSED_FORM_RTOL).
ORDER_ABS: measured slopes against the declared order (tolerances.ORDER_ABS).
STATIONARY_ATOL: max |P_null grad E| in dimensionless units (energy / energy_scale per unit scaled
    unknown). For Gauss-Legendre the discrete equilibrium is exactly a KKT point of the discrete
    energy (measured 5e-15 on the cantilever, 3e-15 on the columns): the bound is the Newton
    residual (<= 1e-10) times O(1) condition numbers; 1e-9 leaves margin. A configuration that
    satisfies the kinematics but not the balance laws (the equilibrium under a 10 % larger load)
    gives 1e-3..1e-2 (measured), so the test can fail.
"""
import numpy as np
import pytest

from birod_ocp import Problem, load_scenes
from birod_ocp.models.homogeneous import _branch, classify_potential, reduced_lagrangian
from birod_ocp.stability import formulation
from tolerances import CLOSED_FORM_RTOL as EXACT_RTOL, ORDER_ABS

STATIONARY_ATOL = 1e-9
K_GLUE = 0.02


def constant_angle_energy_density(th, g, u2, G=2 / 3, a=1.0):
    """Energy per unit S- of two identical unit-EI rods glued at the constant angle th (as in
    test_spatial_examples: minus rod u- = q, plus rod u+ = R(e1, th)^T q / g, mirrored frame)."""
    c, s = np.cos(th), np.sin(th)
    minus = 0.5 * (((1 - g * c) / a - u2) ** 2 + G * (g * s / a) ** 2)
    plus = g * 0.5 * (((g - c) / (g * a) - u2) ** 2 + G * (s / (g * a)) ** 2)
    return minus + plus


def _scene(path, *overrides):
    return load_scenes(path, overrides=list(overrides))[0]


def _seeded(prob, theta):
    return prob.model.guess().with_state(prob.bvp.x_names.index("theta"), theta)


@pytest.fixture(scope="module")
def glued():
    sc = _scene("configs/fig15-16-large-u2.yaml", f"attachment.glue={{elastic: {{stiffness: {K_GLUE}}}}}",
                "solve.intervals=20", "solve.branches=one", "solve.stability=off")
    return Problem(sc)


def test_helix_energy_includes_the_glue(glued):
    """Fig. 15's birod with an elastic glue, k = 0.02: at the helix (a maximum of V) the energy has
    the glue's 1/2 k theta^2 L besides the sub-rods' energy (summary and branch table alike)."""
    prob, L = glued, 18.0
    th = max(e["theta"] for e in classify_potential(prob.model)["extrema"])
    res = prob.solve(guess=_seeded(prob, lambda s: th + 0 * s))
    assert res.success
    E = res.summary["energy_components"]
    assert E["glue"] == pytest.approx(0.5 * K_GLUE * th**2 * L, rel=EXACT_RTOL)   # ~0.27
    assert E["rods"] == pytest.approx(L * constant_angle_energy_density(th, 1.0, 0.9), rel=EXACT_RTOL)
    assert res.summary["elastic_energy"] == pytest.approx(E["rods"] + E["glue"], rel=1e-14)
    assert res.summary["total_energy"] == pytest.approx(res.summary["elastic_energy"], rel=1e-14)  # unloaded
    assert _branch(prob, res, 0).energy == res.summary["elastic_energy"]           # the branch table's


def test_potential_includes_the_glue(glued):
    """The reduced energy L(theta, 0) (V = -L) of the model with glue minus that without is the
    glue potential 1/2 k theta^2 per unit s0."""
    free = Problem(_scene("configs/fig15-16-large-u2.yaml", "solve.intervals=4", "solve.branches=one"))
    th = np.linspace(-1.5, 1.5, 7)
    Lg = np.array(reduced_lagrangian(glued.model).map(th.size)(th, 0.0)[0]).ravel()
    Lf = np.array(reduced_lagrangian(free.model).map(th.size)(th, 0.0)[0]).ravel()
    assert np.allclose(Lg - Lf, 0.5 * K_GLUE * th**2, rtol=0, atol=1e-13)


def _energy(scheme, degree, N):
    sc = _scene("configs/cantilever-large-deflection.yaml", f"solve.scheme={scheme}", f"solve.degree={degree}",
                f"solve.intervals={N}", "solve.tolerance=1e-13", "solve.stability=off")
    res = Problem(sc).solve()
    assert res.success
    return res.summary["total_energy"]


@pytest.mark.parametrize("scheme, degree, order", [("legendre", 2, 4), ("legendre", 3, 6), ("radau", 2, 3)])
def test_energy_converges_at_the_scheme_order(scheme, degree, order):
    """The collocation quadrature of the energy is the scheme applied to E' = e: its error falls
    at the mesh-point order (2d Gauss-Legendre, 2d - 1 Radau), measured on the large-deflection
    cantilever (elastic + tip-force potential) against degree 5 on 64 intervals (error < 1e-15)."""
    ref = _energy("legendre", 5, 64)
    err = np.array([abs(_energy(scheme, degree, N) - ref) for N in (4, 8, 16)])
    slopes = np.log2(err[:-1] / err[1:])
    assert np.all(np.abs(slopes - order) < ORDER_ABS), slopes


def _stationarity(prob, res, V=None):
    form = formulation(prob.solver.tr)
    return form.multipliers(res.raw["x"] if V is None else V, res.p)[1]


CASES = {
    # extensible bilayer cantilever, clamped + dead tip force, ~1 rad tip rotation
    "planar cantilever": ("configs/cantilever-large-deflection.yaml", ["solve.intervals=12", "solve.degree=3"],
                          "boundary.end.force=[0.0, -0.33]"),
    # planar, distributed dead force and moment + an end moment (their potentials -int (f.r + l theta) dS, -M theta(L))
    "planar distributed loads": ("configs/cantilever-large-deflection.yaml",
                                 ["solve.intervals=12", "solve.degree=3",
                                  "loads={force: [0.05, '-0.2*s0'], moment: 0.03}",
                                  "boundary.end={force: [0.0, -0.1], moment: 0.02}"],
                                 "loads={force: [0.05, '-0.22*s0'], moment: 0.033}"),
    # line birod (rhubarb stalk, neo-Hookean / Fung) with a distributed axial load and an end force
    "line stalk": ("configs/fig8b-rhubarb.yaml", ["solve.intervals=12", "growth.time=1.3",
                                                  "loads={force: '0.002*(1 + s0)'}", "boundary.end={force: 0.003}"],
                   "boundary.end={force: 0.0033}"),
    # 3D: clamped start, dead force at the free end (on the minus rod), across the chord e1 (bending
    # about e1 is free; in the e1 direction two glued inextensible rods are rigid)
    "spatial cantilever": ("configs/fig15-16-large-u2.yaml",
                           ["solve.intervals=16", "solve.branches=one", "rods.minus.length=2.0",
                            "rods.plus.length=2.0", "boundary={start: clamped, end: {force: [0.0, 0.3, -0.2]}}"],
                           "boundary.end.force=[0.0, 0.33, -0.22]"),
    # 3D: a dead distributed force on the minus rod (potential -int F . r^- ds0) and an end force
    "spatial distributed force": ("configs/fig15-16-large-u2.yaml",
                                  ["solve.intervals=16", "solve.branches=one", "rods.minus.length=2.0",
                                   "rods.plus.length=2.0", "loads={force: [0.0, '0.1*s0', -0.05]}",
                                   "boundary={start: clamped, end: {force: [0.0, 0.1, 0.0]}}"],
                                  "loads={force: [0.0, '0.11*s0', -0.055]}"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_energy_is_stationary_at_the_equilibrium(case):
    """Admissible variations move the configuration (positions, angles, frame, strains) subject to
    the discrete kinematics (the configuration's collocation, continuity and boundary rows);
    the stresses are their multipliers. At the solved equilibrium the discrete energy's gradient
    has no component along them: grad E = -J^T lam (least squares), residual ~ 0. A configuration
    with the same kinematics but another load's balance (the 10 % larger load's equilibrium, on
    the same mesh) is not stationary for this energy."""
    path, over, other = CASES[case]
    prob = Problem(_scene(path, *over, "solve.stability=off"))
    res = prob.solve()
    assert res.success
    assert _stationarity(prob, res) < STATIONARY_ATOL
    if other is not None:
        res2 = Problem(_scene(path, *over, other, "solve.stability=off")).solve()
        assert res2.success
        assert _stationarity(prob, res, V=res2.raw["x"]) > 1e3 * STATIONARY_ATOL


def test_radau_energy_is_stationary_to_its_order():
    """Radau IIA's transcription is not an exact KKT point of its discrete energy (its discrete
    adjoint is a different scheme): the residual is small and falls under refinement."""
    vals = []
    for N in (6, 12):
        prob = Problem(_scene("configs/cantilever-large-deflection.yaml", "solve.scheme=radau", "solve.degree=3",
                              f"solve.intervals={N}", "solve.stability=off"))
        vals.append(_stationarity(prob, prob.solve()))
    assert vals[1] < vals[0] / 8 and vals[0] < 1e-3, vals


def test_line_bar_energy_closed_form(tmp_path):
    """Uniform linear line birod (k = 1 + 3), fixed at S = 0, end force P = 0.1: alpha = 1 + P/k,
    elastic energy P^2 L / (2 k), load potential -P r(L) = -P L (1 + P/k); polynomial solution,
    exact on any mesh."""
    from test_stability import LINE_BAR

    f = tmp_path / "bar.yaml"
    f.write_text(LINE_BAR)
    res = Problem(load_scenes(str(f), overrides=["solve.stability=off"])[0]).solve()
    P, k = 0.1, 4.0
    E = res.summary["energy_components"]
    assert E["rods"] == pytest.approx(P**2 / (2 * k), rel=EXACT_RTOL)
    assert E["loads"] == pytest.approx(-P * (1 + P / k), rel=EXACT_RTOL)
    assert res.summary["total_energy"] == pytest.approx(P**2 / (2 * k) - P * (1 + P / k), rel=EXACT_RTOL)

"""Vibration modes (birod_ocp.stability.modes, `birod modes`) against closed forms (issue 25).

References, each derived here and not read from the code:
  * Euler-Bernoulli: omega_k = (beta_k L)^2 sqrt(K / (rho A L^4)), beta_k L of the cantilever
    (1.87510407, 4.69409113, 7.85475744) and of the free-free beam (4.73004074), with the birod's
    bending stiffness (5.26) K = K- + K+ + a^2 k- k+ / (k- + k+) in the plane of the sub-rods (the
    planar model; bending about d2 in 3D) and K = K- + K+ about the chord (3D), rho A = sum of the
    line densities; bending about the chord in 3D also against the birod's own closed form
    (chord_bending_frequency: the clamp holds the minus rod's frame, the glue angle theta is free).
  * the axially loaded pinned-pinned column: omega_1^2 = (pi/L)^4 (K/rho A)(1 - P/P_cr). An
    extensible rod whose end is moved in by delta carries P = k delta/L at the stretch alpha =
    1 - delta/L; its second variation per unit reference length S is (K/alpha^2) y''^2 - (P/alpha)
    y'^2 (test_stability's thresholds P alpha = pi^2 K/L^2), so with y = sin(pi S/L):
    omega_1^2 = (pi/L)^4 (K/(alpha^2 rho A)) (1 - P/P_cr), P_cr = pi^2 K/(alpha L^2) -> the
    issue's formula as alpha -> 1 (here 1 - 3e-6: it matters at 6e-6).
  * torsion of a straight clamped-clamped 3D birod: omega = (pi/L) sqrt(K_t/I_t), K_t = muJ- + muJ+
    + k_glue a^2 (test_spatial_ends), I_t = i3- + i3+ + rho A- (a/2)^2 + rho A+ (a/2)^2 (identical
    sub-rods turning about their midline, at a/2 each; i3 the polar rotary inertia per length).
Tolerances (each test says its measured error):
  EB_RTOL 1e-6 (the issue's): the birod departs from Euler-Bernoulli by its sub-rods' offset
    inertia (Rayleigh's rotary correction, relative (beta a)^2 / 16 <= 4e-8 at a = 1e-4) and the
    mesh (8 intervals, degree 4: measured <= 2.3e-8);
  bending about the chord in 3D: EB_RTOL against the birod's closed form (measured 1.5e-11 at 64
    intervals), which lies 2 l/L = 1.0e-4 below Euler-Bernoulli (l = sqrt(B/K_t) the layer where the
    plus rod turns freely about the chord at the clamp, Q = 0);
  TORSION_RTOL 5e-6: the sub-rods' own bending about the chord (B = 2 EI1 (a/2)^2) adds a boundary
    layer of width sqrt(B/K_t) = 1e-4 L at the clamps (measured 3.2e-6 at 24 and 1.4e-6 at 32 intervals).
"""
import gc
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from birod_ocp import Problem, SceneError, load_scene_text
from birod_ocp.stability.inertia import KERNELS, NoInertia, mass_matrix, total_mass
from birod_ocp.stability.modes import ModesError, sub_rod_displacements

EB_RTOL = 1e-6
TORSION_RTOL = 5e-6
CANTILEVER = (1.87510407, 4.69409113, 7.85475744)
FREE_FREE = 4.73004074

PLANAR = """
name: beam
model: planar
rods:
  minus: {length: 1.0, stiffness: {stretch: 1.0e6, bend: 0.5}, line_density: 1.0}
  plus:  {length: 1.0, stiffness: {stretch: 1.0e6, bend: 0.5}, line_density: 1.0}
attachment: {distance: 1.0e-4}
boundary: {start: clamped, end: free}
solve: {degree: 4, intervals: 8}
outputs: {samples: 41}
"""
K_PLANAR = 0.5 + 0.5 + 1.0e-8 * 1.0e6 * 1.0e6 / 2.0e6   # (5.26)
RHO_A = 2.0

SPATIAL = """
name: beam3d
model: spatial
rods:
  minus: {length: 1.0, stiffness: {stretch: 1.0e6, bend: 0.5, bend2: 1.0, twist: 0.5}, line_density: 1.0}
  plus:  {length: 1.0, stiffness: {stretch: 1.0e6, bend: 0.5, bend2: 1.0, twist: 0.5}, line_density: 1.0}
attachment: {distance: 1.0e-4, glue: {elastic: {stiffness: 1.0}}}
boundary: {start: clamped, end: free}
solve: {degree: 4, intervals: 8}
outputs: {samples: 41}
"""
K_CHORD = 1.0                                     # about d1 = the chord: K1- + K1+
K_IN_PLANE = 2.0 + 1.0e-8 * 1.0e6 * 1.0e6 / 2.0e6  # about d2: K2- + K2+ + a^2 k- k+ / k


def modes_of(text, count, overrides=()):
    prob = Problem(load_scene_text(text, overrides=list(overrides))[0])
    res = prob.solve()
    assert res.success, res.message
    return prob, res, prob.modes(res, count)


def test_inertia_kernels_live_with_their_problem():
    """The mass matrix's CasADi Functions are built once per transcription and reused (a second modes
    call on the same Problem builds nothing), and they go with the Problem: no process-wide cache
    keeps a finished Problem's maps alive (they were module-level lru_caches)."""
    gc.collect()
    before = len(KERNELS)
    prob, res, _ = modes_of(PLANAR, 2)
    kernel = KERNELS.get(prob)
    maps = dict(kernel._maps)
    prob.modes(res, 2)
    assert KERNELS.get(prob) is kernel and kernel._maps.keys() == maps.keys()
    assert all(kernel._maps[k] is maps[k] for k in maps)
    assert len(KERNELS) == before + 1
    del prob, res, kernel, maps
    gc.collect()
    assert len(KERNELS) == before


def beta_L(omega, K, L=1.0):
    return (omega**2 * RHO_A * L**4 / K) ** 0.25


def direction(prob, res, rep, k):
    """The axis (0 x, 1 y, 2 z) of mode k's largest centreline displacement."""
    vm, vp = sub_rod_displacements(prob, rep.form, res, rep.vectors[:, k], np.linspace(0, 1, 41))
    return int(np.argmax(np.abs(vm[0] + vp[0]).max(axis=1)))


def test_planar_cantilever_euler_bernoulli():
    """measured |beta L / reference - 1| = 5e-9, 2e-8, 2.3e-8."""
    _, _, rep = modes_of(PLANAR, 3)
    assert not rep.rigid.any()
    np.testing.assert_allclose(beta_L(rep.omega, K_PLANAR), CANTILEVER, rtol=EB_RTOL)
    assert rep.rayleigh_residual < 1e-9  # phi^T K phi = omega^2 for M-normalised modes
    # the first mode carries most of the transverse mass (the cantilever's 61.3 % of rho A L)
    assert rep.participation["y"][0] == pytest.approx(0.6131, abs=2e-3)


def test_mass_matrix_weighs_the_birod():
    """A unit rigid translation has kinetic form u^T M u = the birod's mass rho A L (exact quadrature)."""
    prob = Problem(load_scene_text(PLANAR)[0])
    res = prob.solve()
    form = prob.modes(res, 1).form
    M = mass_matrix(prob, form, res)
    scale = dict(zip(prob.bvp.x_names, prob.bvp.x_scale))
    for state in ("x", "y"):
        u = np.where(form.names == state, 1.0 / scale[state], 0.0)
        assert u @ M @ u == pytest.approx(RHO_A, rel=1e-12)
    assert total_mass(prob, res) == pytest.approx(RHO_A, rel=1e-12)


def chord_bending_frequency(omega_guess, K1=0.5, a=1.0e-4, muJ=0.5, k_glue=1.0, rho_A=2.0, L=1.0):
    """The cantilever's bending about the chord as the birod bends it, derived here: identical sub-rods
    at w -+ (a/2) chi (w the bending displacement, chi the chord's rotation about the tangent), energy
    per length K1 w''^2 + B chi''^2/2 + K_t chi'^2/2 (B = 2 K1 (a/2)^2, K_t = 2 muJ + k a^2: the glue
    angle is theta = a chi'), kinetic rho A w_t^2/2 + I_t chi_t^2/2 (I_t = rho A (a/2)^2). The clamp
    holds the minus rod and its frame: w - (a/2) chi = 0, chi = 0, w' - (a/2) chi' = 0, and theta is
    free there (Q = 0: the plus rod turns freely about the chord), whose natural condition is the plus
    rod's moment w'' + (a/2) chi'' = 0; the free end: w'' = w''' = chi'' = B chi''' - K_t chi' = 0.
    The 8 x 8 determinant of the exact solutions (w: cos, sin, e^{-b s}, e^{-b (L - s)}; chi: cos, sin,
    e^{-mu s}, e^{-mu (L - s)}) vanishes at omega: its root next to omega_guess. K1, muJ per sub-rod,
    rho A of both."""
    Kt, B, It = 2 * muJ + k_glue * a**2, 2 * K1 * (a / 2) ** 2, rho_A * (a / 2) ** 2

    def det(omega):
        b = (omega**2 * rho_A / (2 * K1)) ** 0.25
        disc = np.sqrt(Kt**2 + 4 * B * omega**2 * It)
        k, mu = np.sqrt(2 * omega**2 * It / (Kt + disc)), np.sqrt((Kt + disc) / (2 * B))
        trig = lambda q, s, n: [q**n * np.cos(q * s + n * np.pi / 2), q**n * np.sin(q * s + n * np.pi / 2)]
        w = lambda s, n: np.r_[trig(b, s, n), (-b) ** n * np.exp(-b * s), b**n * np.exp(-b * (L - s))]
        c = lambda s, n: np.r_[trig(k, s, n), (-mu) ** n * np.exp(-mu * s), mu**n * np.exp(-mu * (L - s))]
        z = np.zeros(4)
        A = np.array([np.r_[w(0, 0), z], np.r_[z, c(0, 0)], np.r_[w(0, 1), -a / 2 * c(0, 1)],
                      np.r_[w(0, 2), a / 2 * c(0, 2)], np.r_[w(L, 2), z], np.r_[w(L, 3), z], np.r_[z, c(L, 2)],
                      np.r_[z, B * c(L, 3) - Kt * c(L, 1)]])
        return np.linalg.det(A / np.abs(A).max(axis=1, keepdims=True))

    return brentq(det, omega_guess * (1 - 1e-3), omega_guess * (1 + 1e-6), xtol=1e-14)


def test_spatial_cantilever_both_planes():
    """In the plane of the sub-rods (about d2): Euler-Bernoulli to 1e-6 (measured 5e-8). About the
    chord: the birod's own closed form (chord_bending_frequency) to 1e-6 (measured 1.5e-11 at 64
    intervals; 1.1e-4 at 16), which lies 2 l/L = 1.0e-4 below Euler-Bernoulli: the boundary layer of
    width l = sqrt(B/K_t) = 5e-5 where the plus rod, free to turn about the chord at the clamp, makes
    it a compliant one (w'(0) = l w''(0): a beam longer by l). Euler-Bernoulli is this birod's limit
    l/L -> 0 only; 1e-6 against it needs a clamp that holds theta too (docs/guide/modes.md)."""
    prob, res, rep = modes_of(SPATIAL, 6, ["solve.intervals=64"])
    along = {0: [], 1: []}
    for k in range(rep.count):
        along[direction(prob, res, rep, k)].append(rep.omega[k])
    np.testing.assert_allclose(beta_L(np.array(along[0][:3]), K_IN_PLANE), CANTILEVER, rtol=EB_RTOL)
    euler_bernoulli = np.array([b**2 * np.sqrt(K_CHORD / RHO_A) for b in CANTILEVER])
    birod = np.array([chord_bending_frequency(w) for w in euler_bernoulli])
    np.testing.assert_allclose(along[1][:3], birod, rtol=EB_RTOL)
    layer = np.sqrt(2 * 0.5 * (1.0e-4 / 2) ** 2 / (2 * 0.5 + 1.0e-8))  # sqrt(B / K_t)
    # the departure from Euler-Bernoulli is the layer's, to O(l/L) itself (measured 1.3e-4 .. 4.6e-4 rel.)
    np.testing.assert_allclose(birod / euler_bernoulli - 1, -2 * layer, rtol=1e-3)


@pytest.mark.parametrize("end_x", [0.9999985, 0.999997])
def test_loaded_pinned_column(end_x):
    """P/P_cr = 0.30 and 0.60; measured |omega_1^2 / reference - 1| = 2.4e-8 at both."""
    k, delta = 2.0e6, 1.0 - end_x
    alpha, P = 1.0 - delta, k * delta
    K = K_PLANAR
    P_cr = np.pi**2 * K / alpha
    ref = np.pi**4 * K / (alpha**2 * RHO_A) * (1.0 - P / P_cr)
    _, _, rep = modes_of(PLANAR, 2, ["boundary.start=pinned", f"boundary.end={{position: [{end_x}, 0.0]}}"])
    assert rep.omega2[0] == pytest.approx(ref, rel=EB_RTOL)
    assert 0.25 < P / P_cr < 0.65


def test_planar_free_free():
    """Exactly 3 rigid modes (omega^2 = 0 within RIGID_TOL), then beta L = 4.73004074 (measured 3e-8)."""
    _, _, rep = modes_of(PLANAR, 4, ["boundary.start=free", "solve.intervals=16"])
    assert rep.rigid.tolist() == [True, True, True, False]
    assert set(rep.released) == {"gauge x(0)", "gauge y(0)", "gauge theta(0)"}
    assert beta_L(rep.omega[3], K_PLANAR) == pytest.approx(FREE_FREE, rel=EB_RTOL)
    # the rigid modes carry all the mass along x and y: the fractions of all modes sum to 1
    for axis in ("x", "y"):
        assert np.sum(rep.participation[axis][:3]) == pytest.approx(1.0, abs=1e-10)


def test_spatial_free_free():
    """6 rigid modes, then the first flexural mode (about the chord, K = 1): measured 2e-9."""
    _, _, rep = modes_of(SPATIAL, 7, ["boundary.start=free", "solve.intervals=16"])
    assert rep.rigid.tolist() == [True] * 6 + [False]
    assert beta_L(rep.omega[6], K_CHORD) == pytest.approx(FREE_FREE, rel=EB_RTOL)


TORSION = """
name: torsion
model: spatial
rods:
  minus: {length: 1.0, stiffness: {stretch: 1.0e4, bend: 1.0e-3, bend2: 1.0e-3, twist: 8.0e-4},
          line_density: 1.0, rotary_inertia: 1.0e-8}
  plus:  {length: 1.0, stiffness: {stretch: 1.0e4, bend: 1.0e-3, bend2: 1.0e-3, twist: 8.0e-4},
          line_density: 1.0, rotary_inertia: 1.0e-8}
attachment: {distance: 2.0e-4, glue: {elastic: {stiffness: 1.0e4}}}
boundary: {start: clamped, end: {position: [0.0, 0.0, 1.0], twist: 0.0}}
solve: {degree: 4, intervals: 32}
"""


def test_torsion_clamped_clamped():
    """The torsional mode (most of its kinetic energy in the sections' rotation: 2/3 here, the rest
    the sub-rods circling the midline) against (pi/L) sqrt(K_t/I_t); 84 softer bending modes about
    the chord lie below it. Measured 1.4e-6."""
    a, i3, m = 2.0e-4, 2.0 * 1.0e-8, 1.0   # rotary_inertia i: [i, i, 2 i] (isotropic section)
    K_t = 8.0e-4 + 8.0e-4 + 1.0e4 * a**2
    I_t = i3 + i3 + m * (a / 2) ** 2 + m * (a / 2) ** 2
    _, _, rep = modes_of(TORSION, 100)
    k = int(np.argmax(rep.kinetic["rotation"]))
    assert rep.kinetic["rotation"][k] == pytest.approx(i3 * 2 / I_t, abs=1e-3)
    assert rep.omega[k] == pytest.approx(np.pi * np.sqrt(K_t / I_t), rel=TORSION_RTOL)


def test_api_refusals():
    with pytest.raises(NoInertia, match="rods.minus.density"):
        modes_of(PLANAR.replace(", line_density: 1.0", ""), 2)
    prob = Problem(load_scene_text(PLANAR)[0])
    res = prob.solve()
    with pytest.raises(ModesError, match=r"in \[1, "):
        prob.modes(res, 0)
    with pytest.raises(ModesError, match=r"in \[1, "):
        prob.modes(res, 10_000)


# --- the command ---------------------------------------------------------------------------------
def birod(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "birod_ocp.cli", *args], capture_output=True, text=True, cwd=cwd)


def test_cli_writes_modes(tmp_path):
    scene = tmp_path / "beam.yaml"
    scene.write_text(PLANAR)
    out = tmp_path / "out"
    r = birod("modes", str(scene), "--count", "3", "--out", str(out), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    block = json.loads((out / "modes.json").read_text())
    w = [m["omega"] for m in block["modes"]]
    ref = [b**2 * np.sqrt(K_PLANAR / RHO_A) for b in CANTILEVER]
    np.testing.assert_allclose(w, ref, rtol=EB_RTOL)
    assert block["units"]["omega"] == "rad/s" and block["rigid_modes"] == 0
    with np.load(out / "modes.npz") as z:
        np.testing.assert_allclose(z["omega"], w, rtol=1e-15)
        assert z["dr_minus"].shape == (3, 3, 41)
        largest = max(np.linalg.norm(z["dr_minus"], axis=1).max(), np.linalg.norm(z["dr_plus"], axis=1).max())
        assert largest == pytest.approx(1.0, rel=1e-12)  # unit amplitude: the largest sub-rod displacement
    assert (out / "modes.png").stat().st_size > 0
    pvd = (out / "mode-01.pvd").read_text()
    assert pvd.count("<DataSet") == 24 and (out / "vtk" / "mode-03-23.vtu").is_file()


@pytest.mark.parametrize("args, scene_edit, code, message", [
    (["--count", "0"], None, 2, "--count: expected a mode count in [1, "),
    (["--count", "100000"], None, 2, "--count: expected a mode count in [1, "),
    ([], (", line_density: 1.0}", "}"), 2, "rods.minus: expected a 'density'"),
    ([], ("line_density: 1.0}", "line_density: 0.0}"), 2, "rods.minus.line_density: expected a number > 0"),
    ([], ("line_density: 1.0}", "density: 7800.0}"), 2, "rods.minus.density: expected a 'section'"),
    (["--set", "boundary.end={force: [0.0, 50.0]}", "--set", "solve.max_iter=2", "--set", "solve.homotopy=off"],
     None, 1, "solve failed, no modes"),
])
def test_cli_bad_input(tmp_path, args, scene_edit, code, message):
    text = PLANAR if scene_edit is None else PLANAR.replace(*scene_edit, 1)
    scene = tmp_path / "beam.yaml"
    scene.write_text(text)
    out = tmp_path / "out"
    r = birod("modes", str(scene), *args, "--out", str(out), cwd=tmp_path)
    assert r.returncode == code, (r.stdout, r.stderr)
    assert message in r.stderr and "Traceback" not in r.stderr
    assert not out.exists() or not any(out.iterdir())  # nothing written


# --- along a sweep -------------------------------------------------------------------------------
T_STAR = 3.2569695  # configs/sweep-buckling.yaml: k (1 - alpha) alpha L^2 = 4 pi^2 K (its header)
INERTIA = ["--set", "rods.minus.line_density=1.0", "--set", "rods.plus.line_density=1.0"]


def test_sweep_modes_agree_with_the_index(tmp_path):
    """`birod sweep --modes 3` along the buckling sweep (both buckled branches too): at every step
    the count of negative omega^2 equals the stability index (Sylvester: the signs of the pencil
    (H, M) do not depend on M > 0), and omega_1^2 through zero is the branch point the sweep
    locates: the root of omega_1^2(t) (brentq on solves) lies 4.9e-7 from the sweep's branch point
    (located by det G_V to ~5e-7, the config's header) and 1.4e-8 from the closed form."""
    out = tmp_path / "sw"
    r = birod("sweep", "configs/sweep-buckling.yaml", "--modes", "3", "--steps", "6", "--out", str(out),
              *INERTIA, cwd=Path.cwd())
    assert r.returncode == 0, r.stderr
    rows = json.loads((out / "sweep-modes.json").read_text())["steps"]
    assert len(rows) > 10 and all(row["omega2"] is not None for row in rows)
    for row in rows:
        negative = sum(w < 0 for w in row["omega2"])
        assert negative == row["index"] and row["agree"], row
    assert {row["index"] for row in rows} == {0, 1}
    (bp,) = [e["parameter"] for e in json.loads((out / "sweep.json").read_text())["events"]
             if e["type"] == "branch_point"]
    sc = load_scene_text(Path("configs/sweep-buckling.yaml").read_text(),
                         overrides=["rods.minus.line_density=1.0", "rods.plus.line_density=1.0"])[0]
    prob = Problem(sc)
    root = brentq(lambda t: prob.modes(prob.solve(p={"growth.time": t}), 1).omega2[0], 3.0, 3.5, xtol=1e-12)
    assert root == pytest.approx(bp, abs=1e-6)
    assert root == pytest.approx(T_STAR, abs=1e-6)


def test_sweep_modes_refusals(tmp_path):
    out = tmp_path / "sw"
    r = birod("sweep", "configs/sweep-buckling.yaml", "--modes", "2", "--out", str(out), cwd=Path.cwd())
    assert r.returncode == 2 and "rods.minus: expected a 'density'" in r.stderr and not out.exists()
    r = birod("sweep", "configs/sweep-buckling.yaml", "--modes", "0", "--out", str(out), *INERTIA, cwd=Path.cwd())
    assert r.returncode == 2 and "--modes: expected a mode count >= 1" in r.stderr and not out.exists()


SECTION = """
name: strip
model: planar
rods:
  minus: {length: 1.0, section: {shape: rectangle, width: 0.01, thickness: 0.001},
          material: {youngs_modulus: 1.0e9}, density: 1000.0}
  plus:  {length: 1.0, section: {shape: rectangle, width: 0.01, thickness: 0.001},
          material: {youngs_modulus: 1.0e9}, density: 1000.0}
attachment: {distance: 0.001}
boundary: {start: clamped, end: free}
solve: {degree: 4, intervals: 8}
"""


def test_density_and_section():
    """rho A = rho w h and rotary rho [h w^3/12, w h^3/12, sum] (the rectangle's moments, d2 in the
    plane of bending: the thickness h), and the birod's mass 2 rho w h L."""
    w, h, rho = 0.01, 0.001, 1000.0
    sc = load_scene_text(SECTION)[0]
    inertia = sc.data["rods"]["minus"]["inertia"]
    assert inertia["line_density"] == pytest.approx(rho * w * h, rel=1e-15)
    np.testing.assert_allclose(inertia["rotary"], rho * np.array([h * w**3 / 12, w * h**3 / 12,
                                                                  h * w**3 / 12 + w * h**3 / 12]), rtol=1e-15)
    prob = Problem(sc)
    rep = prob.modes(prob.solve(), 2)
    assert rep.mass == pytest.approx(2 * rho * w * h, rel=1e-12)
    assert 0 < rep.kinetic["rotation"][0] < 1e-3  # the sections' rotation: a small part of a bending mode


@pytest.mark.parametrize("edit, message", [
    (("density: 1000.0}", "density: 0.0}"), "rods.minus.density: expected a number > 0"),
    (("density: 1000.0}", "density: 1000.0, line_density: 1.0}"), "density"),
    (("density: 1000.0}", "rotary_inertia: 1.0}"), "rods.minus.rotary_inertia: expected a 'density'"),
])
def test_inertia_keys_refused(tmp_path, edit, message):
    scene = tmp_path / "strip.yaml"
    scene.write_text(SECTION.replace(*edit, 1))
    r = birod("validate", str(scene), cwd=tmp_path)
    assert r.returncode == 2 and message in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_spatial_cantilever_with_the_glue_angle_held():
    """`glue: held` at the clamp grips both sub-rods' sections (theta(0) = 0, spatial_ends.holds_glue):
    no boundary layer, so both bending planes are Euler-Bernoulli's to 1e-6 (the issue's check; the
    commit that first held theta measured 7e-10 about the chord at 16 intervals)."""
    clamp = "boundary.start={position: null, rotation: null, glue: held}"
    prob, res, rep = modes_of(SPATIAL, 6, [clamp, "solve.intervals=16"])
    along = {0: [], 1: []}
    for k in range(rep.count):
        along[direction(prob, res, rep, k)].append(rep.omega[k])
    np.testing.assert_allclose(beta_L(np.array(along[0][:3]), K_IN_PLANE), CANTILEVER, rtol=EB_RTOL)
    np.testing.assert_allclose(beta_L(np.array(along[1][:3]), K_CHORD), CANTILEVER, rtol=EB_RTOL)


def test_glue_held_needs_a_held_frame():
    with pytest.raises(SceneError, match=r"boundary\.end\.glue: expected a held frame"):
        load_scene_text(SPATIAL, overrides=["boundary.end={force: [0, 0, 0], glue: held}"])


def test_sweep_modes_refuses_what_birod_modes_refuses(tmp_path):
    """Was (review): `birod sweep --modes` checked only the count and the inertia, so a rigid glue
    tracebacked (ValueError, exit 1) and left steps/ and sweep.csv in --out, and a count beyond the
    mesh was accepted with a warning per step. Both are now exit 2 before any work, nothing written."""
    scene = tmp_path / "rigid.yaml"
    scene.write_text(SPATIAL.replace("glue: {elastic: {stiffness: 1.0}}", "glue: rigid"))
    for count, expect in ((2, "elastic or free glue"), (10 ** 5, "expected a mode count in [1, ")):
        text = SPATIAL if count > 10 else scene.read_text()
        scene.write_text(text)
        out = tmp_path / f"o{count}"
        r = birod("sweep", str(scene), "--over", "growth.time", "--from", "0", "--to", "1", "--steps", "2",
                  "--modes", str(count), "--out", str(out))
        assert r.returncode == 2, r.stderr
        assert expect in r.stderr and "Traceback" not in r.stderr
        assert not out.exists() or not any(out.iterdir())

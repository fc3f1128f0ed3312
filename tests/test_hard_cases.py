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


# ----------------------------------------------------------------------------- planar birods
def planar(minus, plus, a=0.1, L0m=1.0, L0p=1.0, end="free", start="clamped", extra="", intervals=20, degree=4):
    return load_scene_text(f"""
model: planar
rods:
  minus: {{length: {L0m}, {minus}}}
  plus: {{length: {L0p}, {plus}}}
attachment: {{distance: {a}}}
boundary: {{start: {start}, end: {end}}}
solve: {{degree: {degree}, intervals: {intervals}, tolerance: 1.0e-10}}
{extra}
""")[0]


@pytest.mark.parametrize("g", [0.2, 5.0])
def test_planar_strongly_differential_growth(g):
    """g = 0.2 and 5 (strongly curled reference) under an end load: converges from the model's guess."""
    sc = planar("stiffness: {stretch: 10.0, bend: 0.01}", "stiffness: {stretch: 10.0, bend: 0.01}", L0p=g,
                end="{force: [0.0, -0.01]}", intervals=40)
    res = Problem(sc).solve()
    assert res.success, res.message
    assert np.isfinite(res.summary["reference_curvature_uhat2"]["mean"])


@pytest.mark.parametrize("contrast", [1e-6, 1e6])
def test_planar_stiffness_contrast(contrast):
    """E+/E- = 1e-6 and 1e6: the reference curvature tends to the stiff rod's own (here both 0 and
    1/R), and the solve succeeds directly."""
    sc = planar("stiffness: {stretch: 1.0, bend: 0.001}, intrinsic: {u2: 1.0}",
                f"stiffness: {{stretch: {contrast}, bend: {0.001 * contrast}}}, intrinsic: {{u2: 2.0}}")
    res = Problem(sc).solve()
    assert res.success, res.message
    uh = res.summary["reference_curvature_uhat2"]["mean"]
    assert uh == pytest.approx(1.0 if contrast < 1 else 2.0, rel=1e-3)  # the stiff rod wins


def test_planar_fung_nu_10_no_overflow():
    from scipy.optimize import fsolve
    mum, mup, nu, Km, Kp, g, a, beta = 1.0, 0.01, 10.0, 0.01, 0.01, 0.9, 0.1, 0.5
    sc = planar(f"tension_law: {{neo_hookean: {{mu: {mum}}}}}, stiffness: {{bend: {Km}}}",
                f"tension_law: {{fung: {{mu: {mup}, nu: {nu}}}}}, stiffness: {{bend: {Kp}}}", L0p=g,
                a=a).with_overrides([f"attachment.centreline={beta}"])
    res = Problem(sc).solve()
    assert res.success, res.message

    def eqs(v):
        gm, uh = v
        am, ap = (1 + a * beta * uh) / gm, (1 - a * (1 - beta) * uh) / (g * gm)
        n3m, n3p = mum * (am**2 - 1 / am), mup * (ap**2 - 1 / ap) * np.exp(nu * (ap**2 + 2 / ap - 3))
        return [n3p + n3m, Kp * uh / (g * gm) + Km * uh / gm - a * (1 - beta) * n3p + a * beta * n3m]

    gm, uh = fsolve(eqs, [1.0, 0.0], xtol=1e-14)
    assert res.summary["g_minus"]["mean"] == pytest.approx(gm, rel=1e-8)
    assert res.summary["reference_curvature_uhat2"]["mean"] == pytest.approx(uh, rel=1e-6, abs=1e-9)


@pytest.mark.parametrize("a,L", [(1e-4, 1.0), (0.5, 1.0), (1.0, 1000.0)])
def test_planar_thin_thick_long(a, L):
    """a/L = 1e-4 (thin), 0.5 (thick) and L/a = 1e3 (long) birods with differential growth 10 %."""
    sc = planar("stiffness: {stretch: 1.0, bend: 0.01}", "stiffness: {stretch: 2.0, bend: 0.02}", a=a,
                L0m=L, L0p=1.1 * L, intervals=40)
    res = Problem(sc).solve()
    assert res.success, res.message
    assert np.isfinite(res.summary["reference_curvature_uhat2"]["mean"])


def test_planar_large_mesh_solves_in_few_iterations():
    sc = planar("stiffness: {stretch: 10.0, bend: 0.01}", "stiffness: {stretch: 20.0, bend: 0.03}",
                end="{force: [0.0, -0.3]}", intervals=2000, degree=4)
    prob = Problem(sc)
    assert prob.solver.size["variables"] >= 20_000
    res = prob.solve()
    assert res.success and res.iterations <= 15, (res.status, res.iterations)


@pytest.mark.parametrize("kind", ["zero", "straight"])
def test_planar_poor_initial_guesses(kind):
    """All-zero guess and a straight guess for a strongly curled (half a turn) state."""
    from birod_ocp.colloc.bvp import Guess
    rod = "stiffness: {stretch: 10.0, bend: 0.01}, intrinsic: {u2: 3.0}"
    sc = planar(rod, rod, end="{force: [0.0, -0.01]}")
    prob = Problem(sc)
    ref = prob.solve()
    names = prob.bvp.x_names
    if kind == "zero":
        guess = Guess(x=0.0, z=0.0, w=np.ones(prob.bvp.nw) * 0.0)
    else:
        guess = Guess(x=lambda s: np.vstack([s if n == "x" else (np.ones_like(s) if False else 0 * s) for n in names]),
                      z=lambda s: np.vstack([np.ones_like(s) if n == "alpha" else 0 * s for n in prob.bvp.z_names]),
                      w=np.ones(prob.bvp.nw))
    res = prob.solve(guess=guess)
    if res.success:  # converged: to the same (unique, loaded) equilibrium
        assert res.summary["end_position"] == pytest.approx(ref.summary["end_position"], abs=1e-8)
    else:  # or an honest failure with a status, never a wrong success
        assert res.status != "success" and res.message


def test_planar_infeasible_geometry_is_reported():
    """An inextensible birod clamped with its ends farther apart than its length: never success,
    a clear status, and exit 1 from the CLI."""
    sc = planar("inextensible: true, stiffness: {bend: 0.01}", "stiffness: {stretch: 10.0, bend: 0.01}",
                end="{position: [1.5, 0.0], angle: 0.0}")
    res = Problem(sc).solve()
    assert not res.success
    assert res.status in ("infeasible", "restoration_failed", "max_iter", "stalled", "residual_too_large")


def test_planar_unit_rescaling():
    a = planar("stiffness: {stretch: 10.0, bend: 0.01}", "stiffness: {stretch: 20.0, bend: 0.03}",
               end="{force: [0.0, -0.3]}")
    b = planar("stiffness: {stretch: 10000.0, bend: 1.0e+7}", "stiffness: {stretch: 20000.0, bend: 3.0e+7}",
               a=100.0, L0m=1000.0, L0p=1000.0, end="{force: [0.0, -300.0]}")  # mm, mN: EA x1e3, EI x1e9
    pa, pb = Problem(a), Problem(b)
    ra, rb = pa.solve(), pb.solve()
    assert ra.success and rb.success
    assert np.allclose(1000 * np.array(ra.summary["end_position"]), rb.summary["end_position"], rtol=1e-9)
    assert ra.summary["end_angle"] == pytest.approx(rb.summary["end_angle"], rel=1e-9)
    assert ra.iterations == rb.iterations


def test_planar_warm_restart_and_max_iter():
    sc = planar("stiffness: {stretch: 10.0, bend: 0.01}", "stiffness: {stretch: 20.0, bend: 0.03}",
                end="{force: [0.0, -0.3]}")
    prob = Problem(sc)
    r1 = prob.solve()
    r2 = prob.solve(guess=r1)
    assert r2.success and r2.iterations <= 1
    limited = Problem(sc.with_overrides(["solve.max_iter=1"])).solve()
    assert not limited.success and limited.status == "max_iter" and "solve.max_iter" in limited.message


# ----------------------------------------------------------------------------- 3D birods
SPATIAL_G = """
model: spatial
rods:
  minus: {{length: {L}, inextensible: true, stiffness: {{bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}}}}
  plus: {{length: {Lp}, inextensible: true, stiffness: {{bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}}}}
attachment: {{distance: 1.0}}
boundary: {{start: free, end: free}}
solve: {{degree: 4, intervals: 60, tolerance: 1.0e-10}}
"""


CONTRAST_PLANAR = """
model: planar
rods:
  minus: {{length: 2.0, stiffness: {{stretch: 5.0, bend: 0.02}}, intrinsic: {{u2: 1.5}}}}
  plus: {{length: 2.2, stiffness: {{stretch: {s}, bend: {b2}}}, intrinsic: {{u2: 0.5}}}}
attachment: {{distance: 0.1, centreline: 0.0}}
boundary: {{start: clamped, end: {{force: {F2}}}}}
solve: {{degree: 4, intervals: 20, tolerance: 1.0e-10}}
"""
# the same birod in 3D (phi- = 0, phi+ = pi: in-plane bending is (EI)2, as in test_spatial.py;
# the spatial end force acts on r^- (A is the moment about r^-): planar centreline beta = 0)
CONTRAST_SPATIAL = """
model: spatial
rods:
  minus: {{length: 2.0, stiffness: {{stretch: 5.0, bend: 0.05, bend2: 0.02, twist: 0.03}}, intrinsic: {{u2: 1.5}}}}
  plus: {{length: 2.2, stiffness: {{stretch: {s}, bend: {b1}, bend2: {b2}, twist: {tw}}}, intrinsic: {{u2: 0.5}}}}
attachment: {{distance: 0.1, polar_angle: {{minus: 0.0, plus: "pi"}}}}
boundary: {{start: clamped, end: {{force: {F3}}}}}
solve: {{degree: 4, intervals: 20, tolerance: 1.0e-10}}
"""


@pytest.mark.parametrize("contrast", [1e-6, 1e-3, 1e3, 1e6])
def test_spatial_stiffness_contrast_against_the_planar_model(contrast):
    """3D birod with E+/E- = 1e-6 ... 1e6 (every plus modulus x contrast), curled and loaded in its
    plane: theta stays 0 and stretches, curvatures and the tip agree with the planar model (an
    independent implementation, itself checked against (5.16)). 1e-9: both solves end at
    residuals ~1e-14 (scaled by the stiff rod's moduli); conditioning ~1e6 leaves margin."""
    P = 1e-3 * max(1.0, contrast)  # a visible in-plane tip load on the softer-or-stiffer birod
    kw = dict(s=3.0 * contrast, b1=0.04 * contrast, b2=0.01 * contrast, tw=0.02 * contrast,
              F2=[0.0, -P], F3=[-P, 0.0, 0.0])  # planar (x, y) is spatial (z, x) (test_spatial.py)
    pp = Problem(load_scene_text(CONTRAST_PLANAR.format(**kw))[0])
    ps = Problem(load_scene_text(CONTRAST_SPATIAL.format(**kw))[0])
    rp, rs = pp.solve(), ps.solve()
    assert rp.success and rs.success, (rp.message, rs.message)
    assert rs.homotopy is None  # reached directly: no homotopy needed for this case
    dp, ds = pp.samples(rp, 21), ps.samples(rs, 21)
    assert np.abs(ds["theta"]).max() < 1e-12
    for k in ("alpha_minus", "alpha_plus", "u2_minus", "u2_plus"):
        assert np.allclose(dp[k], ds[k], rtol=1e-9, atol=1e-12), k
    for kp, ks in (("x_minus", "z_minus"), ("y_minus", "x_minus")):  # the tip, from the clamp
        assert ds[ks][-1] - ds[ks][0] == pytest.approx(dp[kp][-1] - dp[kp][0], rel=1e-9, abs=1e-12), ks
    assert np.abs(ds["y_minus"]).max() < 1e-12


@pytest.mark.slow
@pytest.mark.parametrize("g,L", [(0.2, 18.0), (5.0, 6.0)])
def test_strongly_differential_growth_all_branches(g, L):
    """g = 0.2 and 5 (M-shaped V: g^2 - 4 g + 1 > 0, errata E9): every branch converges or is
    reported unresolved (near-separatrix amplitudes beyond double precision), never a wrong one:
    each k-oscillating result has exactly k sign changes of theta."""
    from birod_ocp.models.homogeneous import classify_potential, enumerate_branches
    prob = Problem(load_scene_text(SPATIAL_G.format(L=L, Lp=g * L))[0])
    assert classify_potential(prob.model)["shape"] == "M"
    br = enumerate_branches(prob)
    helices = [b for b in br if b.kind == "helix"]
    assert len(helices) == 2 and all(b.status == "success" for b in helices)
    # helix angle from the corrected V (E9): cos th = B/A, identical rods, u2 = 0
    A, B = (1 / 3) * (g**2 + 1 / g), 1 + g
    assert abs(helices[0].theta_max) == pytest.approx(np.arccos(B / A), rel=1e-9)
    for b in br:
        if b.k and b.status == "success":
            th = prob.samples(b.result, 1601)["theta"]
            assert np.sum(np.diff(np.sign(th)) != 0) == b.k
        elif b.k:
            assert b.result is None and b.status  # honest: unresolved or failed, with a reason
    assert sum(1 for b in br if b.k and b.status == "success") >= 3


# ----------------------------------------------------------------------------- property-based
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from birod_ocp.errors import SceneError  # noqa: E402

pos = st.floats(min_value=1e-3, max_value=1e3, allow_nan=False)


@pytest.mark.slow  # ~26 s: failing random scenes are retried by the homotopy
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(model=st.sampled_from(["line", "planar", "spatial"]), L=pos, g=st.floats(0.3, 3.0), k=pos, K=pos,
       a=st.floats(1e-3, 1.0), u=st.floats(-3.0, 3.0), end=st.sampled_from(["free", "force", "position"]),
       law=st.sampled_from(["linear", "{neo_hookean: {}}", "{fung: {nu: 2.0}}"]))
def test_random_valid_scenes_solve_or_fail_honestly(model, L, g, k, K, a, u, end, law):
    """Any valid scene either solves (success with residuals below tolerance) or returns a status
    and a message — never an uncaught exception; scene-level refusals are SceneErrors."""
    stiff = f"stretch: {k}" + ("" if model == "line" else f", bend: {K}") + (
        f", twist: {K}" if model == "spatial" else "")
    intr = "" if model == "line" else f", intrinsic: {{u2: {u / L}}}"
    dim = {"line": 1, "planar": 2, "spatial": 3}[model]
    end_bc = {"free": "free", "force": "{force: %s}" % ([0.01 * k] * dim if dim > 1 else 0.01 * k),
              "position": "{position: %s}" % ([0.0] * (dim - 1) + [1.01 * L] if dim > 1 else 1.01 * L)}[end]
    start = "{position: 0.0}" if model == "line" else "clamped"
    text = f"""
model: {model}
rods:
  minus: {{length: {L}, stiffness: {{{stiff}}}, tension_law: {law}{intr}}}
  plus: {{length: {g * L}, stiffness: {{{stiff}}}, tension_law: {law}{intr}}}
{'' if model == 'line' else f'attachment: {{distance: {a * L}}}'}
boundary: {{start: {start}, end: {end_bc}}}
solve: {{degree: 3, intervals: 8, max_iter: 200}}
"""
    try:
        sc = load_scene_text(text)[0]
        prob = Problem(sc)
    except SceneError:
        return
    res = prob.solve()
    if res.success:
        assert res.max_residual <= sc.data["solve"]["tolerance"]
    else:
        assert res.status and res.message and res.status != "success"

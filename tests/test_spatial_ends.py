"""3D birods held at both ends (issue 14): clamped and pinned ends at S = L, prescribed end frames and
twists, the rotation gauge of pinned ends — each against an independent route (the planar model,
the torsional stiffness from the sub-rods' energy, rigid motions of the whole set-up)."""
import numpy as np
import pytest
from scipy.integrate import simpson
from scipy.spatial.transform import Rotation

from birod_ocp.errors import SceneError
from birod_ocp.problem import Problem
from birod_ocp.scene import load_scene_text

# the planar birod of test_spatial.py, with its centreline on the minus rod (beta = 0), so that both
# models hold the same point; planar (x, y) is spatial (z, x), a planar angle psi is the rotation
# vector [0, psi, 0] and the planar moment m is A_y (test_spatial.py, test_hard_cases.py)
PLANAR = """
model: planar
rods:
  minus: {{length: 2.0, stiffness: {{stretch: 5.0, bend: 0.02}}, intrinsic: {{u2: 1.5}}}}
  plus: {{length: 2.2, stiffness: {{stretch: 3.0, bend: 0.01}}, intrinsic: {{u2: 0.5}}}}
attachment: {{distance: 0.1, centreline: 0.0}}
boundary: {{start: {start}, end: {end}}}
solve: {{degree: 4, intervals: 20, tolerance: 1.0e-12}}
"""
SPATIAL = """
model: spatial
rods:
  minus: {{length: 2.0, stiffness: {{stretch: 5.0, bend: 0.05, bend2: 0.02, twist: 0.03}}, intrinsic: {{u2: 1.5}}}}
  plus: {{length: 2.2, stiffness: {{stretch: 3.0, bend: 0.04, bend2: 0.01, twist: 0.02}}, intrinsic: {{u2: 0.5}}}}
attachment: {{distance: 0.1, polar_angle: {{minus: 0.0, plus: "pi"}}}}
boundary: {{start: {start}, end: {end}}}
solve: {{degree: 4, intervals: 20, tolerance: 1.0e-12}}
"""


def solved(text, **kw):
    prob = Problem(load_scene_text(text)[0], **kw)
    res = prob.solve()
    assert res.success, res.message
    return prob, res


def energy(prob, res, arc):
    """Elastic energy by Simpson's rule on 2001 samples (O(h^4) ~ 1e-13 here): each model's own
    density over its own parameter (planar: per unit S; spatial: per unit s0)."""
    d = prob.samples(res, 2001)
    return simpson(d["energy_density"], x=d[arc])


CASES = {  # id: (planar start, planar end, spatial start, spatial end, spatial boundary rows at S = L)
    "clamped-clamped": ("clamped", "{position: [1.2, 0.6], angle: 1.0}",
                        "clamped", "{position: [0.6, 0.0, 1.2], rotation: [0.0, 1.0, 0.0]}",
                        ["end.position.x", "end.position.y", "end.position.z", "end.frame.x", "end.frame.y",
                         "end.frame.z", "end.Q"]),
    "clamped-clamped-vectors": ("clamped", "{position: [1.2, 0.6], angle: 1.0}", "clamped",
                                "{position: [0.6, 0.0, 1.2], tangent: [0.8414709848078965, 0.0, 0.5403023058681398], "
                                "chord: [0.5403023058681398, 0.0, -0.8414709848078965]}", None),
    "pinned-pinned": ("pinned", "{position: [1.2, 0.6]}", "pinned", "{position: [0.6, 0.0, 1.2]}",
                      ["end.position.x", "end.position.y", "end.position.z", "end.moment.t1", "end.moment.t2",
                       "rotation_gauge", "end.Q"]),
    "pinned-force": ("pinned", "{force: [0.01, 0.02]}", "pinned", "{force: [0.02, 0.0, 0.01]}",
                     ["end.force.x", "end.force.y", "end.force.z", "end.moment.t1", "end.moment.t2",
                      "rotation_gauge", "end.Q"]),
    "sliding-clamp-start": ("{angle: 0.3}", "{position: [1.0, 0.9], moment: 0.003}",
                                  "{rotation: [0.0, 0.3, 0.0]}",
                                  "{position: [0.9, 0.0, 1.0], moment: [0.0, 0.003, 0.0]}",
                                  None),
}


@pytest.mark.parametrize("case", list(CASES))
def test_planar_scenes_posed_as_spatial(case):
    """A planar birod held at both ends posed in 3D: theta = 0, the same centrelines, end forces and
    moments and energy as the planar model (an independent implementation). 1e-9: both solves end
    at residuals ~1e-14; the pinned cases' positions differ by ~3e-10 (Newton stops at 0.1 tol on
    the planar side, whose conditioning is ~1e3 here)."""
    ps_, pe, ss, se, rows = CASES[case]
    pp, rp = solved(PLANAR.format(start=ps_, end=pe))
    sp, rs = solved(SPATIAL.format(start=ss, end=se))
    dp, ds = pp.samples(rp, 21), sp.samples(rs, 21)  # the mesh points (between them the two models'
    # polynomials are different O(h^5) approximations: planar and spatial unknowns differ)
    assert np.abs(ds["theta"]).max() < 1e-12 and np.abs(ds["y_minus"]).max() < 1e-12
    for kp, ks in (("x_minus", "z_minus"), ("y_minus", "x_minus"), ("x_plus", "z_plus"), ("y_plus", "x_plus"),
                   ("nx", "Nz"), ("ny", "Nx"), ("m", "Ay")):
        # 1e-3: the loads' scale
        assert np.allclose(dp[kp], ds[ks], rtol=1e-9, atol=1e-9 * max(np.abs(dp[kp]).max(), 1e-3)), (kp, ks)
    assert energy(sp, rs, "s0") == pytest.approx(energy(pp, rp, "S"), rel=1e-9)
    assert sp.bvp.is_square
    if rows is not None:  # exactly its rows at S = L (7 = 15 states - 8 rows at the start)
        assert [n for n in sp.model.B.r_names if n.startswith(("end.", "rotation_gauge"))] == rows
    if "pinned" in case:
        assert "rotation_gauge" in rs.effects and "frame:end" not in rs.effects
    if case.startswith("clamped-clamped"):
        assert "frame:end" in rs.effects and "rotation_gauge" not in rs.effects


TWIST = """
model: spatial
rods:
  minus: {{length: 1.0, stiffness: {{stretch: 100.0, bend: 0.02, bend2: 0.03, twist: {tm}}}}}
  plus: {{length: 1.0, stiffness: {{stretch: 200.0, bend: 0.01, bend2: 0.04, twist: {tp}}}}}
attachment: {{distance: {a}, polar_angle: {{minus: 0.0, plus: "pi"}}, glue: {glue}}}
boundary: {{start: clamped, end: {{position: [0, 0, 1.0], twist: {phi}}}}}
solve: {{degree: 4, intervals: 10, tolerance: 1.0e-12}}
"""


@pytest.mark.parametrize("glue,k", [("free", 0.0), ("{elastic: {stiffness: 5.0}}", 5.0)])
def test_small_twist_end_moment_is_the_torsional_stiffness(glue, k):
    """Straight birod, clamped at both ends, the end clamp turned by phi about the tangent. Derived
    from the sub-rods' energy (not the model): under a uniform twist tau = phi/L of the frame E^-,
    the plus rod winds at distance a about the minus rod, its tangent tilted by theta = -a tau
    (the gluing (I.2): q3 = -alpha+ g+ sin theta / a), both rods twist by tau and bend and stretch
    only at O(tau^2); energy per length (muJ- + muJ+ + k a^2) tau^2 / 2 with the glue W = k theta^2/2,
    so the end moment about the tangent is K_t phi / L, K_t = muJ- + muJ+ + k a^2.
    phi = 1e-4: the neglected terms are O(phi^2) ~ 1e-8 relative (measured 4e-9); 1e-6 as asked."""
    tm, tp, a, L, phi = 0.015, 0.01, 0.1, 1.0, 1e-4
    prob, res = solved(TWIST.format(tm=tm, tp=tp, a=a, glue=glue, phi=phi))
    d = prob.samples(res, 11)
    Kt = tm + tp + k * a**2
    assert d["Az"][-1] == pytest.approx(Kt * phi / L, rel=1e-6)
    assert d["Az"][0] == pytest.approx(Kt * phi / L, rel=1e-6)  # no distributed loads: A' = -r' x N, r' || N = 0
    assert np.allclose(d["theta"], -a * phi / L, rtol=1e-6)
    assert res.iterations <= 3  # the guess (a uniform twist, spatial_ends.slerp_guess) is nearly exact


def test_twist_as_an_nlp_parameter_matches_a_rebuilt_scene():
    """boundary.end.twist is promotable: one NLP re-solved at another twist = that scene built anew
    (1e-10: both converge to ~1e-14 residuals on the same mesh)."""
    base = TWIST.format(tm=0.015, tp=0.01, a=0.1, glue="free", phi=0.0)
    prob = Problem(load_scene_text(base)[0], parameters=["boundary.end.twist"])
    r0 = prob.solve()
    r1 = prob.solve(p={"boundary.end.twist": 1.2}, guess=r0)
    assert r1.success and r1.parameters["boundary.end.twist"] == 1.2
    p2, r2 = solved(TWIST.format(tm=0.015, tp=0.01, a=0.1, glue="free", phi=1.2))
    d1, d2 = prob.samples(r1, 21), p2.samples(r2, 21)
    for k in ("Az", "theta", "x_plus", "y_plus", "alpha_plus"):
        assert np.allclose(d1[k], d2[k], rtol=1e-10, atol=1e-12), k


def _rotvec_after(R, rotvec):
    return (R * Rotation.from_rotvec(rotvec)).as_rotvec().tolist()


def test_rigid_motion_of_both_clamps_moves_the_solution():
    """Rotating and translating both clamps' positions and frames by the same rigid motion (R, p)
    rotates and translates the solution: r -> p + R r, N -> R N, A -> R A (moments about r^-),
    theta, stretches and energy unchanged. 1e-9: the two NLPs are different floating-point problems
    solved to residuals ~1e-14 with a conditioning ~1e3."""
    R = Rotation.from_rotvec([0.3, -0.5, 0.7])
    p = np.array([0.2, -0.1, 0.4])
    pL, wL = np.array([0.5, 0.2, 1.5]), [0.3, 0.8, -0.2]
    base = SPATIAL.format(start="{position: [0, 0, 0], rotation: [0, 0, 0]}",
                          end=f"{{position: {pL.tolist()}, rotation: {wL}, twist: 0.4}}")
    moved = SPATIAL.format(start=f"{{position: {p.tolist()}, rotation: {R.as_rotvec().tolist()}}}",
                           end=f"{{position: {(p + R.apply(pL)).tolist()}, rotation: {_rotvec_after(R, wL)}, "
                               "twist: 0.4}")
    pb, rb = solved(base)
    pm, rm = solved(moved)
    db, dm = pb.samples(rb, 41), pm.samples(rm, 41)
    assert np.ptp(db["theta"]) > 1e-3  # a genuinely 3D equilibrium
    M = R.as_matrix()
    for v, off in (("_minus", p), ("_plus", p)):
        X = np.vstack([db[f"{c}{v}"] for c in "xyz"])
        Y = np.vstack([dm[f"{c}{v}"] for c in "xyz"])
        assert np.allclose(Y, off[:, None] + M @ X, atol=1e-9), v
    for q in ("N", "A"):
        X = np.vstack([db[f"{q}{c}"] for c in "xyz"])
        Y = np.vstack([dm[f"{q}{c}"] for c in "xyz"])
        assert np.allclose(Y, M @ X, atol=1e-9 * np.abs(X).max()), q
    for k in ("theta", "alpha_minus", "alpha_plus", "u1_minus", "u2_plus", "u3_plus"):
        assert np.allclose(db[k], dm[k], atol=1e-9), k
    assert rm.summary["elastic_energy"] == pytest.approx(rb.summary["elastic_energy"], rel=1e-9)


def test_full_turn_of_a_clamp_flips_the_quaternion_without_over_constraining():
    """A clamp turned by 2 pi: the same frame, the quaternion's opposite sign (q(L) = -q_t of the
    untwisted clamp); the 3 frame rows accept it (4 rows q(L) = q_t would be 1 too many: the norm
    is conserved) and the NLP stays square, Newton converging quadratically."""
    text = TWIST.format(tm=0.015, tp=0.01, a=0.01, glue="free", phi=2 * np.pi)  # a = 0.01: the plus
    prob, res = solved(text)  # rod's helix stretches little, the response stays near linear
    assert prob.bvp.is_square and res.method == "newton"
    assert float(np.ravel(res.trajectory["qw"](1.0))[0]) == pytest.approx(-1.0, abs=1e-9)  # q(L) = -q_t(0)
    assert float(np.ravel(res.trajectory["qw"](0.5))[0]) == pytest.approx(0.0, abs=1e-6)   # half a turn
    d = prob.samples(res, 5)
    assert d["Az"][-1] == pytest.approx(0.025 * 2 * np.pi, rel=1e-2)  # measured 1.0035 x linear


def test_pinned_start_with_a_force_at_the_other_end_refuses_no_force():
    """A pin and a free end leave every rotation free: refused at the scene layer (exit 2 in the CLI)."""
    with pytest.raises(SceneError) as info:
        load_scene_text(SPATIAL.format(start="pinned", end="free"))
    assert info.value.keypath == "boundary.end"


def test_sliding_clamp_at_the_free_translation_equilibrium_carries_no_transverse_force():
    """An end clamp that translates freely under a force F (frame held, {force, rotation}) and the same
    clamp sliding along F's axis, held across it at the first solution's end position: the same
    equilibrium (the slide's transverse reaction is zero there), 1e-9; the slide's rows are
    2 position rows and the force along the axis."""
    free = SPATIAL.format(start="clamped", end="{force: [0.0, 0.0, 0.01], rotation: [0, 0.3, 0]}")
    pa, ra = solved(free)
    da = pa.samples(ra, 21)
    x, y = float(da["x_minus"][-1]), float(da["y_minus"][-1])
    slide = SPATIAL.format(start="clamped", end=f"{{position: [{x!r}, {y!r}, 0.0], slide: {{axis: [0, 0, 1], "
                                                  "force: 0.01}, rotation: [0, 0.3, 0]}")
    pb, rb = solved(slide)
    db = pb.samples(rb, 21)
    for k in ("x_minus", "y_minus", "z_minus", "theta", "Nx", "Nz", "Ay"):
        assert np.allclose(da[k], db[k], atol=1e-9 * max(1.0, np.abs(da[k]).max())), k
    assert [n for n in pb.model.B.r_names if n.startswith("end.")][:3] == ["end.position.t1", "end.position.t2",
                                                                          "end.slide.force"]
    assert "slide" in rb.effects and pb.bvp.is_square


def _ring_text(template, boundary):
    return template.format(start="x", end="y").replace("boundary: {start: x, end: y}", f"boundary: {boundary}")


@pytest.mark.parametrize("turns", [1, -1])
def test_closed_3d_ring_without_twist_is_the_planar_ring(turns):
    """boundary: closed in 3D = the planar closed ring (App. C, itself checked against (5.45) in
    test_planar.py), both turning directions: theta = 0, the same centrelines, forces, moment and
    energy (1e-9 as for the open scenes); the quaternion ends at -q(0) (one full turn of the frame),
    which the 3 closure rows accept."""
    bd = "closed" if turns == 1 else "{closed: {turns: -1}}"
    pp, rp = solved(_ring_text(PLANAR, bd))
    sp, rs = solved(_ring_text(SPATIAL, bd))
    dp, ds = pp.samples(rp, 21), sp.samples(rs, 21)
    assert np.abs(ds["theta"]).max() < 1e-12 and np.abs(ds["y_minus"]).max() < 1e-12
    for kp, ks in (("x_minus", "z_minus"), ("y_minus", "x_minus"), ("x_plus", "z_plus"), ("y_plus", "x_plus"),
                   ("nx", "Nz"), ("ny", "Nx"), ("m", "Ay")):
        assert np.allclose(dp[kp], ds[ks], rtol=1e-9, atol=1e-9 * max(np.abs(dp[kp]).max(), 1e-3)), (kp, ks)
    assert energy(sp, rs, "s0") == pytest.approx(energy(pp, rp, "S"), rel=1e-9)
    assert float(np.ravel(rs.trajectory["qw"](1.0))[0]) == pytest.approx(-1.0, abs=1e-9)
    assert sp.bvp.is_square and "closed_ring" in rs.effects
    assert [n for n in sp.model.B.r_names if n.startswith("ring.") and "start" not in n] == [
        "ring.position.x", "ring.position.y", "ring.position.z", "ring.frame.x", "ring.frame.y", "ring.frame.z",
        "ring.theta", "ring.Q"]


def _writhe(P):
    """Writhe of the closed polygon P (3, m+1), P[:, -1] = P[:, 0]: Gauss's double integral
    (1/4 pi) sum_{i != j} (dr_i x dr_j) . (c_i - c_j) / |c_i - c_j|^3 on the segments' midpoints c."""
    dr = np.diff(P, axis=1).T
    c = 0.5 * (P[:, 1:] + P[:, :-1]).T
    D = c[:, None, :] - c[None, :, :]
    dist = np.linalg.norm(D, axis=2)
    np.fill_diagonal(dist, np.inf)
    cr = np.cross(dr[:, None, :], dr[None, :, :])
    return float(np.sum(np.einsum("ijk,ijk->ij", cr, D) / dist**3) / (4 * np.pi))


@pytest.mark.parametrize("k", [1, 2])
def test_closed_3d_ring_with_twists_has_that_link(k):
    """boundary: {closed: {twists: k}}: the chord turns k times about the tangent along the ring. The
    number of turns is topological (the closure rows only match the frames; it enters through the
    initial guess): checked by Calugareanu's theorem on the solution, Lk = Tw + Wr = k for the ribbon
    (r^-, d1), Tw = (1/2 pi) int q3 ds0 (the frame's rotation about the tangent), Wr by Gauss's
    integral on 400 segments (error ~1e-3, hence 1e-2); the quaternion's sign parity (-1)^(k+1)."""
    sp, rs = solved(_ring_text(SPATIAL, f"{{closed: {{twists: {k}}}}}"))
    d = sp.samples(rs, 401)
    Tw = simpson(d["q3"], x=d["s0"]) / (2 * np.pi)
    Wr = _writhe(np.vstack([d[f"{c}_minus"] for c in "xyz"]))
    assert Tw + Wr == pytest.approx(k, abs=1e-2)
    assert abs(Wr) > 1e-3  # a twisted ring leaves its plane (measured Wr ~ 0.05)
    assert float(np.ravel(rs.trajectory["qw"](1.0))[0]) == pytest.approx((-1.0) ** (k + 1), abs=1e-9)


def test_closed_spatial_ring_refuses_loads_and_auto():
    for bd, extra, key in (("closed", "loads: {force: [0, 0.1, 0]}\n", "loads"),
                           ("{closed: {turns: auto}}", "", "boundary.closed.turns")):
        with pytest.raises(SceneError) as info:
            load_scene_text(_ring_text(SPATIAL, bd) + extra)
        assert info.value.keypath == key


@pytest.mark.parametrize("hinged", ["end", "start"])
def test_a_hinge_about_the_plane_normal_is_the_planar_pin(hinged):
    """A hinge whose axis is the normal of the plane of bending (the frame's d3 x d1 = [0, 1, 0] in
    its own coordinates) lets that end turn in the plane only: with a pin at the other end, the
    planar pinned-pinned birod (an independent model) at the mesh points to 1e-9; the NLP has
    exactly the hinge's rows (2 frame rows and a moment row, + the quaternion's norm at the start)."""
    pp, pr = solved(PLANAR.format(start="pinned", end="{position: [1.2, 0.6]}"))
    hinge = "{position: [0.6, 0.0, 1.2], hinge: [0, 1, 0]}" if hinged == "end" else None
    spatial = SPATIAL.format(start="pinned", end=hinge) if hinged == "end" else \
        SPATIAL.format(start="{position: [0, 0, 0], hinge: [0, 1, 0]}", end="{position: [0.6, 0.0, 1.2]}")
    rows = [f"{hinged}.hinge.t1", f"{hinged}.hinge.t2", f"{hinged}.hinge.moment"]
    sp, sr = solved(spatial)
    names = sp.model.B.r_names
    assert all(r in names for r in rows) and sp.bvp.is_square and "rotation_gauge" not in names
    dp, ds = pp.samples(pr, 21), sp.samples(sr, 21)
    assert np.abs(ds["theta"]).max() < 1e-12 and np.abs(ds["y_minus"]).max() < 1e-12
    for kp, ks in (("x_minus", "z_minus"), ("y_minus", "x_minus"), ("nx", "Nz"), ("ny", "Nx"), ("m", "Ay")):
        assert np.allclose(dp[kp], ds[ks], rtol=1e-9, atol=1e-9 * max(np.abs(dp[kp]).max(), 1e-3)), (kp, ks)


def test_a_zero_hinge_axis_is_a_located_error():
    from birod_ocp.errors import SceneError

    with pytest.raises(SceneError, match=r"boundary\.end\.hinge.*nonzero axis"):
        load_scene_text(SPATIAL.format(start="clamped", end="{position: [0.6, 0.0, 1.2], hinge: [0, 0, 0]}"))

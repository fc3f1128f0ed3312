"""Examples of issue 14: tendril perversion (examples/tendril_perversion.py) and twisting a clamped
birod (examples/twist_clamped.py), each against a reference independent of its own numbers.

Tolerances, each justified:
SYMMETRY_ABS 1e-8: the symmetric set-up (identical homogeneous rods, equal clamps) is invariant
    under the reversal S -> L - S combined with the mirror y -> -y, which maps theta(S) to
    -theta(L - S); the collocation equations keep the symmetry on a uniform mesh, so the perversion
    branch is odd to the solver tolerance 1e-10 (measured 1e-14).
MESH_RTOL 1e-6: 40 vs 80 intervals, degree 4 (Gauss-Legendre, order 8 at the mesh points): the
    states agree to ~h^8 ~ 1e-12 at the shared mesh points (measured 1e-9 in theta, 1e-7 in the
    branch point, which is located to 1e-7 of its bracket).
LINEAR_RTOL 1e-3: the first sweep step, phi = 0.5: the end moment departs from K_t phi / L at
    O(phi^2) (measured 2.5e-5 relative; 3e-3 at phi = 5).
"""
import numpy as np
import pytest

from examples_loader import load_example

SYMMETRY_ABS, MESH_RTOL, LINEAR_RTOL = 1e-8, 1e-6, 1e-3


@pytest.mark.slow  # ~2.5 min: the branch point sweep and branch 1's growth, on 40 and 80 intervals
def test_tendril_perversion_two_opposite_helices_mesh_independent(tmp_path):
    ex = load_example("tendril_perversion")
    runs = {}
    for N in (40, 80):
        path, info = ex.main(tmp_path / str(N), overrides=[f"solve.intervals={N}"], dt=0.15)
        assert path.stat().st_size > 0
        runs[N] = info
        c = info["clamped"]
        S, th, tor = c["s0"], c["theta"], c["torsion_minus"]
        L = S[-1]
        # the perversion: one sign change of the torsion, at mid-length; theta odd about it
        zeros = ex.torsion_zeros(S, tor)
        assert len(zeros) == 1 and zeros[0] == pytest.approx(L / 2, abs=1e-6)
        assert np.abs(th + th[::-1]).max() < SYMMETRY_ABS
        # two helical segments of opposite handedness: torsion of one sign on each half, theta away from 0
        first, second = tor[S < 0.4 * L], tor[S > 0.6 * L]
        assert (np.all(first < 0) and np.all(second > 0)) or (np.all(first > 0) and np.all(second < 0))
        assert np.abs(th[S < 0.4 * L]).min() > 0.3
        # the two branches of the branch point are mirror images: theta_2 = -theta_1 at the same t
        b1 = [s for s in info["sweep"].steps if s.branch == 1][-1]
        d1 = info["problem"].samples(b1.result, 41)
        d2 = info["problem"].samples(info["branch2"].result, 41)
        assert info["branch2"].parameter == pytest.approx(b1.parameter, abs=1e-12)
        assert np.allclose(d2["theta"], -d1["theta"], atol=SYMMETRY_ABS)
        # released end: a single helix (no perversion), of the first segment's handedness
        f = info["free"]
        assert len(ex.torsion_zeros(f["s0"], f["torsion_minus"])) == 0
        assert np.sign(np.median(f["torsion_minus"])) == np.sign(np.median(first))
        assert info["free_result"].summary["helix_minus"]["handedness"] in ("left", "right")
    assert runs[80]["branch_points"][0] == pytest.approx(runs[40]["branch_points"][0], rel=MESH_RTOL)
    th40, th80 = runs[40]["clamped"]["theta"][::4], runs[80]["clamped"]["theta"][::4]  # 41 shared points
    assert np.allclose(th40, th80, rtol=MESH_RTOL, atol=MESH_RTOL * np.abs(th40).max())


@pytest.mark.slow  # ~2 min: two sweeps (21 and 34 natural steps) of one NLP each
def test_twisting_a_clamped_birod_linear_then_a_branch_point(tmp_path):
    ex = load_example("twist_clamped")
    path, res, Kt, events = ex.main(tmp_path)
    assert path.stat().st_size > 0 and res.success
    assert res.nlps_built == 1  # the twist is an NLP parameter: one NLP for the whole sweep
    # K_t from the scene's stiffnesses (muJ- + muJ+ + k a^2), not from the solution
    assert Kt == pytest.approx(8e-4 + 8e-4 + 1.0 * 0.02**2, rel=1e-12)
    phi, M = res.column("parameter"), res.column("end_moment.2")
    i = int(np.argmin(np.abs(phi - 0.5)))
    assert M[i] == pytest.approx(Kt * phi[i] / 1.0, rel=LINEAR_RTOL)
    assert events and events[0]["type"] == "branch_point" and 8.0 < events[0]["parameter"] < 10.5
    # a property of the branch, not of the steps: other steps locate the same point (measured 4e-7)
    _, res2, _, ev2 = ex.main(tmp_path / "b", overrides=["sweep.steps=34", "sweep.to=10.2"])
    assert ev2[0]["type"] == "branch_point" and ev2[0]["parameter"] == pytest.approx(events[0]["parameter"], abs=1e-5)
    # below the instability the response stays within 2 % of linear (measured 0.5 % at phi = 9)
    below = phi < 0.9 * events[0]["parameter"]
    assert np.all(np.abs(M[below][1:] / (Kt * phi[below][1:]) - 1) < 0.02)

"""The conventions documented in docs/guide/conventions.md and drawn by examples/conventions.py hold in
what the models compute (issue 18).

Tolerances: theta recovered from the positions alone uses second-order finite differences of
the sampled centrelines (2001 samples on L = 6, h = 3e-3, curvature ~1): error ~ h^2 ~ 1e-5, so
atol 1e-4. Chord length and direction, forces and moments are outputs of converged solves
(tolerance 1e-10 or tighter), compared at 1e-8 relative to their scales.
"""
import numpy as np
import pytest
from examples_loader import load_example as load


@pytest.fixture(scope="module")
def checks(tmp_path_factory):
    path, c = load("conventions").main(tmp_path_factory.mktemp("conv"))
    assert path.stat().st_size > 0
    return c


def test_theta_is_the_angle_from_d3_minus_to_d3_plus_about_the_chord(checks):
    np.testing.assert_allclose(checks["theta_geometry"], checks["theta_model"], rtol=0, atol=1e-4)
    np.testing.assert_allclose(checks["e1_geometry"], checks["e1_model"], rtol=0, atol=1e-8)
    np.testing.assert_allclose(checks["chord_length"], 1.0, rtol=1e-8)  # |r+ - r-| = a


def test_positive_theta_helix_is_left_handed(checks):
    assert np.all(checks["theta_model"] > 0)
    assert checks["helix_torsion"] < 0 and checks["helix_handedness"] == "left"


def test_start_force_is_the_internal_force_not_the_applied_one(checks):
    F = checks["planar_end_force"]
    # no distributed load: n is constant, so n(0) = n(L) = F (the clamp applies -F)
    np.testing.assert_allclose(checks["planar_start_force"], F, rtol=0, atol=1e-8 * np.abs(F).max())
    # m' + r' x n = 0, m(L) = 0: m(0) = (r(L) - r(0)) x F, counter-clockwise positive
    assert checks["planar_start_moment"] == pytest.approx(checks["moment_of_F"], rel=1e-8)
    np.testing.assert_allclose(checks["spatial_N0"], checks["spatial_end_force"], rtol=0, atol=1e-8)


def test_plus_rod_on_the_d1_side_and_closed_rings_turn_counter_clockwise(checks):
    off = checks["planar_plus_offset_along_d1"]
    assert np.all(off > 0) and np.ptp(off) < 1e-10  # a (1 - beta) along d1 = (-sin th, cos th)
    assert checks["ring_turn"] == pytest.approx(2 * np.pi, rel=1e-12)
    assert checks["ring_radius_plus"] < checks["ring_radius_minus"]  # +d1 is the inside

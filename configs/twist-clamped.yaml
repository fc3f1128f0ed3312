# Issue 14: twisting a straight birod (examples/twist_clamped.py). Clamped at S = 0; at S = L a
# clamp on a slide along the tangent (held across it, pulled by a tension T = 0.01), turned about
# the tangent by phi = boundary.end.twist -- an NLP parameter: the sweep is one NLP. Identical
# extensible sub-rods with isotropic sections, a = 0.02 L, elastic glue. Small phi: the end moment
# is K_t phi / L, K_t = muJ- + muJ+ + k a^2 = 2e-3 (derived in tests/test_spatial_ends.py); the
# twisted birod buckles: the sweep finds the branch point, phi = 9.73312 (40 intervals; steps of
# 0.2 and 0.3 locate it within 4e-7; natural steps: det G_V changes sign there).
# Beyond it the straight branch goes on, unstable (an arclength run shows its moment peaking near
# phi = 11.2 while the slide is drawn in).
name: twist-clamped
model: spatial
rods:
  minus: {length: 1.0, stiffness: {stretch: 10.0, bend: 1.0e-3, bend2: 1.0e-3, twist: 8.0e-4}}
  plus:  {length: 1.0, stiffness: {stretch: 10.0, bend: 1.0e-3, bend2: 1.0e-3, twist: 8.0e-4}}
attachment: {distance: 0.02, glue: {elastic: {stiffness: 1.0}}}
boundary:
  start: clamped
  end: {position: [0.0, 0.0, 1.0], slide: {axis: [0.0, 0.0, 1.0], force: 0.01}, twist: 0.0}
solve: {degree: 4, intervals: 40, tolerance: 1.0e-10}
outputs: {samples: 81}
sweep: {over: boundary.end.twist, from: 0.0, to: 10.5, steps: 21, method: natural, quantity: end_moment.2}

# Issue 14: a straight birod clamped at both ends, the end clamp turned about its tangent by
# phi = boundary.end.twist (an NLP parameter: one NLP for the whole sweep). Identical extensible
# sub-rods with isotropic sections, a = 0.02 L, elastic glue. Small phi: the end moment is
# K_t phi / L with K_t = muJ- + muJ+ + k a^2 (tests/test_spatial_ends.py); the straight twisted
# state loses stability at the first branch point found by the sweep (examples/twist_clamped.py).
name: twist-clamped
model: spatial
rods:
  minus: {length: 1.0, stiffness: {stretch: 10.0, bend: 1.0e-3, bend2: 1.0e-3, twist: 8.0e-4}}
  plus:  {length: 1.0, stiffness: {stretch: 10.0, bend: 1.0e-3, bend2: 1.0e-3, twist: 8.0e-4}}
attachment: {distance: 0.02, glue: {elastic: {stiffness: 1.0}}}
boundary:
  start: clamped
  end: {position: [0.0, 0.0, 1.0], twist: 0.0}
solve: {degree: 4, intervals: 40, tolerance: 1.0e-10}
outputs: {samples: 81}
sweep: {over: boundary.end.twist, from: 0.0, to: 40.0, steps: 40, method: natural, quantity: end_moment_twist}

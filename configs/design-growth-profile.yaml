# Design (issue 12): a piecewise-constant growth of the plus rod (4 segments of its s0) that gives
# a free-end planar birod a target reference-curvature profile uhat2(s0) = -0.5, -1.0, -1.5,
# -0.75 on the four quarters. Equal sub-rods, a = 0.05, centreline beta = 0.5. With growth
# constant on a segment the reference state there is that of a uniform birod of the same g
# (the reference state is local, (5.7)/(E.6)), so each segment's growth is checked
# (tests/test_design.py) against inverting the uniform birod's uhat2(g) by a root-finder.
name: design-growth-profile
model: planar
rods:
  minus: {length: 1.0, stiffness: {stretch: 100.0, bend: 0.01}}
  plus: {length: 1.0, stiffness: {stretch: 100.0, bend: 0.01}}
attachment: {distance: 0.05, centreline: 0.5}
boundary: {start: clamped, end: free}
solve: {degree: 3, intervals: 16, tolerance: 1.0e-10}
design:
  variables:
    growth.plus.stretch: {profile: constant, segments: 4, lower: 0.8, upper: 1.25, start: 1.0}
  objective:
    - {term: profile, quantity: uhat2,
       target: "-0.5 - 0.5*step(s0 - 0.25) - 0.5*step(s0 - 0.5) + 0.75*step(s0 - 0.75)"}

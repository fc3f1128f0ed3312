# Design (issue 12): a clamped birod whose tip must land on y = -0.4 (an equality constraint),
# with the plus rod's tension bounded below, n3+ >= -0.1, at every collocation point. Two design
# variables: the plus rod's thermal growth dT (growth.time; gamma+ = 1 + 0.01 dT) and its
# intrinsic curvature u2+; the objective keeps the design close to the start (regularisation).
# The bound is active along the whole rod (the reference state is uniform): its sensitivity
# d(objective*)/d(bound) = -sum of the rows' multipliers is checked against a finite difference
# of the optimal objective (tests/test_design.py).
name: design-tip-stress
model: planar
rods:
  minus: {length: 1.0, stiffness: {stretch: 100.0, bend: 0.01}}
  plus: {length: 1.0, stiffness: {stretch: 100.0, bend: 0.01}, intrinsic: {u2: 0.0}}
attachment: {distance: 0.05, centreline: 0.5}
growth: {time: 1.0, plus: {thermal: 0.01}}
boundary: {start: clamped, end: free}
solve: {degree: 3, intervals: 16, tolerance: 1.0e-10}
design:
  variables:
    growth.time: {lower: 0.0, upper: 20.0, start: 1.0}
    rods.plus.intrinsic.u2: {lower: -10.0, upper: 10.0, start: 0.0}
  objective:
    - {term: regularisation}
  constraints:
    - {quantity: y, at: 1.0, equals: -0.4}
    - {quantity: n3_plus, lower: -0.1}

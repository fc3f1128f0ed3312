# Planar (Sec. 5): a bilayer strip clamped at s0 = 0, the plus layer growing along its length.
name: planar-example
model: planar
rods:
  minus:
    length: 1.0
    stiffness: {stretch: 100.0, bend: 0.01}
  plus:
    length: 1.0
    section: {shape: rectangle, width: 0.01, thickness: 0.001}
    material: {youngs_modulus: 1.0e9, poisson_ratio: 0.3}
    intrinsic: {u2: "0.1*sin(pi*s0)"}    # planar: u2 only
attachment:
  distance: 0.001                        # required; glue is rigid, centreline diagonal
growth:
  time: 1.0
  plus: {stretch: "1 + 0.01*t*s0"}
loads:
  force: [0, -0.01]                      # [fx, fy] per unit reference length
boundary:
  start: clamped                         # reference position and tangent angle
  end: {force: [0, 0], moment: 0}        # same as 'free'

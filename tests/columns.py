"""The inextensible column of the stability and deflation tests: K = 0.13 (0.01 + 0.02 + a^2 k+ =
0.01^2 * 1000, (5.26), with the minus rod inextensible), L = 1, clamped at S = 0, end angle 0 and
a dead end force [-1, 0] (the tests set the end)."""
COLUMN = """
name: column
model: planar
rods:
  minus: {length: 1.0, inextensible: true, stiffness: {bend: 0.01}}
  plus: {length: 1.0, stiffness: {stretch: 1000.0, bend: 0.02}}
attachment: {distance: 0.01}
boundary: {start: clamped, end: {force: [-1.0, 0.0], angle: 0.0}}
solve: {degree: 3, intervals: 30, tolerance: 1.0e-10, homotopy: off}
outputs: {plots: false}
"""
K_INEXT = 0.13

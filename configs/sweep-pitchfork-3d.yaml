# Issue 7 / paper Sec. 7.3: a homogeneous inextensible 3D birod (identical rods, U2 = 0,
# Gamma = 2/3, free glue, free ends) whose differential growth g = t rises from 1 to 5. The
# straight (planar) state loses its hill-shaped potential at the hill/M boundary (7.9) (errata E9):
# g^2 - 4 g + 1 = 0, g* = 2 + sqrt(3) = 3.7320508, where the two helical branches are born (a
# pitchfork): on them theta is uniform, +-theta*(g) with cos theta* = B/A (E9,
# A = (1 - Gamma)(g^2 + 1/g), B = 1 + g), mirror images of each other. The k-oscillating branches
# follow on the straight branch at 3.7709, 3.8804, 4.0437, ... (8 branch points up to g = 5).
# Steps of 0.1 put the first two branch points (3.732, 3.771) inside one step, where det G_V keeps
# its sign: the even-crossing guard (birod_ocp/continuation/guard.py) halves that step and finds both.
# switch_branches: 1 follows both helical branches from g* only (not the oscillating ones).
# examples/sweep_pitchfork_3d.py draws the pitchfork against theta*(g).
name: sweep-pitchfork-3d
model: spatial
rods:
  minus: {length: 6.0, inextensible: true, stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}}
  plus:  {length: 6.0, inextensible: true, stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}}
attachment: {distance: 1.0}
growth: {time: 1.0, plus: {stretch: "t"}}     # g = gamma+ = t
boundary: {start: free, end: free}
solve: {degree: 4, intervals: 20, tolerance: 1.0e-10}
outputs: {samples: 61}
sweep: {over: growth.time, from: 1.0, to: 5.0, steps: 40, method: natural, quantity: theta.mean, switch_branches: 1}

# Issue 7 / paper Sec. 7.3: a homogeneous inextensible 3D birod (identical rods, U2 = 0,
# Gamma = 2/3, free glue, free ends) whose differential growth g = t rises. The straight (planar)
# state loses its hill-shaped potential at the hill/M boundary (7.9) (errata E9):
# g^2 - 4 g + 1 = 0, g* = 2 + sqrt(3) = 3.7320508, where the two helical branches are born
# (a pitchfork); the k-oscillating branches follow at kappa L / pi = k (3.771, 3.880, ...).
# Steps must be small enough that two branch points never share one step (a determinant sign
# test sees an even number of crossings as none).
name: sweep-pitchfork-3d
model: spatial
rods:
  minus: {length: 6.0, inextensible: true, stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}}
  plus:  {length: 6.0, inextensible: true, stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}}
attachment: {distance: 1.0}
growth: {time: 3.6, plus: {stretch: "t"}}     # g = gamma+ = t
boundary: {start: free, end: free}
solve: {degree: 4, intervals: 20, tolerance: 1.0e-10}
sweep: {over: growth.time, from: 3.6, to: 3.9, steps: 30, method: natural, quantity: elastic_energy}

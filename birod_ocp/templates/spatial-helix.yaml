# birod scene template: model spatial (paper Secs. 6-7). Two identical inextensible tubes glued
# by a free glue; the plus tube grows five-fold (g = 5), so V(theta) is M-shaped and the birod
# coils into left- and right-handed helices (Fig. 17). solve.branches: all enumerates every
# unloaded branch (helices, the planar ring, k-oscillating states), saves each into
# DIR/branches/<kind>-<k>/ and makes the lowest-energy one the result.
# Note: equal intrinsic curvature u2 on both rods does not make a helix (it gives an M-shaped V
# whose minimum is the planar state); differential growth or twist (u3, polar angles) does.
name: spatial-helix
model: spatial
rods:
  minus:
    length: 6.08
    inextensible: true
    stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}  # (EI)1 = (EI)2 = 1, muJ = 2/3
  plus:
    length: 6.08
    inextensible: true
    stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}
attachment:
  distance: 1.0                          # a; polar angles 0 (defaults), glue free (default)
growth: {plus: {stretch: 5.0}}           # g = gamma+ / gamma-
boundary: {start: free, end: free}       # unloaded: the start fixes the rigid motion
solve: {degree: 4, intervals: 40, tolerance: 1.0e-10, branches: all}

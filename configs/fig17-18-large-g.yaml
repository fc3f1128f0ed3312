# Paper Figs 17-18 (Sec. 7.4): M-shaped V(theta) from a large differential growth. Identical
# homogeneous inextensible sub-rods with isotropic sections (b = 1, Gamma = 2/3), free glue,
# L- = 6.08, a = 1, no reference curvature (Uhat0 = Uhat1 = Uhat2 = Uhat3 = 0); the plus rod
# grows five-fold: g = gamma+ = 5, so L+ = 30.4 (the longer, outer tube of the figures).
# solve.branches: all enumerates every unloaded branch: the left- and right-handed helices and
# the (multiply covered) planar ring (Fig. 17), and the k-oscillating states (Fig. 18).
# examples/fig17_18_large_g.py draws both figures.
name: fig17-18-large-g
model: spatial
rods:
  minus:
    length: 6.08
    inextensible: true
    stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}
  plus:
    length: 6.08
    inextensible: true
    stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}
attachment: {distance: 1.0}
growth: {plus: {stretch: 5.0}}     # g
boundary: {start: free, end: free}
solve: {degree: 4, intervals: 60, tolerance: 1.0e-10, branches: all}

# Paper Figs 15-16 (Sec. 7.4): M-shaped V(theta) from a large reference curvature. Identical
# homogeneous inextensible sub-rods with isotropic sections (b = 1, Gamma = 2/3), free glue,
# L+ = L- = 18, a = 1, g = 1, Uhat0 = Uhat1 = Uhat3 = 0 and Uhat2 = g a u2 = 9/10 (errata E9).
# solve.branches: all enumerates every unloaded branch: the right- and left-handed helices
# (Fig. 15 top, mid), the planar state (Fig. 15 bottom) and the k-oscillating states (Fig. 16).
# examples/fig15_16_large_u2.py draws both figures.
name: fig15-16-large-u2
model: spatial
rods:
  minus:
    length: 18.0
    inextensible: true
    stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}
    intrinsic: {u2: 0.9}
  plus:
    length: 18.0
    inextensible: true
    stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}
    intrinsic: {u2: 0.9}
attachment: {distance: 1.0}        # polar angles 0, glue free (defaults)
boundary: {start: free, end: free}
solve: {degree: 4, intervals: 60, tolerance: 1.0e-10, branches: all}

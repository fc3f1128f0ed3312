# Paper Figs 12-13 (Sec. 7.3): the potential V(theta) of (7.1) for identical, homogeneous,
# inextensible sub-rods with isotropic sections (b = 1, Gamma = 2/3), free glue, a = 1, free ends.
# The plus rod grows: g = gamma+ (equal initial lengths). examples/fig12_potential.py and
# examples/fig13_hill_m_boundary.py override g, Gamma and the intrinsic curvatures; the paper's
# parameters map to scene values as Uhat2 = g a u2, Uhat3 = g Gamma a u3 (errata E9; checked there).
# As written (g = 1, no curvature) V is hill-shaped: the straight birod is the only branch.
name: fig12-13-potential
model: spatial
rods:
  minus:
    length: 18.0
    inextensible: true
    stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}
  plus:
    length: 18.0
    inextensible: true
    stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}
attachment: {distance: 1.0}        # polar angles 0, glue free (defaults)
growth: {plus: {stretch: 1.0}}     # g
boundary: {start: free, end: free}
solve: {degree: 4, intervals: 60, tolerance: 1.0e-10, branches: all}

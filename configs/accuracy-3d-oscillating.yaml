# A 3D oscillating birod for `birod accuracy --branch 1` (README "What accuracy costs", issue 5):
# the Figs 15-16 birod (identical homogeneous inextensible isotropic sub-rods, b = 1,
# Gamma = 2/3, free glue, a = 1, Uhat2 = 9/10, M-shaped V(theta); errata E9) shortened to
# L0 = 8, so that its 1-oscillating state -- theta swinging once about the helical minimum
# theta* = +-arccos(0.3) -- lies well inside the separatrix and is well conditioned.
# (At the paper's L0 = 18 the k = 1 state nearly reaches the separatrix; there the Jacobian is
# nearly singular and the mesh-point error stalls near 1e-6: see the README.)
#   birod solve configs/accuracy-3d-oscillating.yaml                 # every branch (table)
#   birod accuracy configs/accuracy-3d-oscillating.yaml --branch 1   # the refinement study
name: accuracy-3d-oscillating
model: spatial
rods:
  minus:
    length: 8.0
    inextensible: true
    stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}
    intrinsic: {u2: 0.9}
  plus:
    length: 8.0
    inextensible: true
    stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}
    intrinsic: {u2: 0.9}
attachment: {distance: 1.0}
boundary: {start: free, end: free}
solve: {degree: 4, intervals: 24, tolerance: 1.0e-10, branches: all}  # 24: not a study mesh

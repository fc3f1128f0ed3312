# Paper Fig. 13 (Sec. 7.3) as an atlas: the homogeneous 3D birod of configs/fig12-13-potential.yaml
# (identical inextensible sub-rods, isotropic sections b = 1, Gamma = 2/3, free glue, a = 1, free
# ends) with the paper's two parameters as named symbols: g = gamma+ (equal initial lengths) and
# Uhat2 = g a u2 (errata E9), so both rods' intrinsic u2 = Uhat2/(g a).
#   birod atlas configs/atlas-fig13.yaml --out atlas-fig13      (branches: all, a row per branch)
# Constant-theta equilibria are uniform states, exact on any mesh, so a coarse mesh suffices; the
# birod is short (L0 = 0.5) so that no k-oscillating branch fits (k pi / L0 > kappa, the
# wavenumber of small oscillations about a minimum of V, on the whole map): every row is a
# constant-theta equilibrium (planar or helix) and the rows per point count them.
# examples/atlas_fig13.py draws the count over (Uhat2, g) and bisects the hill/M boundary.
name: atlas-fig13
model: spatial
parameters: {g: 1.0, U2: 0.0}
rods:
  minus:
    length: 0.5
    inextensible: true
    stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}
    intrinsic: {u2: U2/g}                # a = 1
  plus:
    length: 0.5
    inextensible: true
    stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}
    intrinsic: {u2: U2/g}
attachment: {distance: 1.0}
growth: {plus: {stretch: g}}
boundary: {start: free, end: free}
solve: {degree: 2, intervals: 4, tolerance: 1.0e-10}
atlas:
  grid: [g=0.33:4.9:9, U2=-1.9:1.45:10]
  branches: all
  quantities: [elastic_energy]
  out: atlas-fig13

# Atlas of the open inverted biring (configs/open-biring.yaml, paper Fig. 9B, Sec. 5.4.2): the
# reference curvature uhat2 over the plus rod's modulus ratio Ep = E+/E- (a named symbol scaling
# both plus stiffnesses, (5.44)) and the glue distance a. Both are NLP parameters, so every worker
# builds one NLP and re-solves it; each grid line along a is one continuation chain.
#   birod atlas configs/atlas-open-biring.yaml --workers 2 --out atlas-biring
name: atlas-open-biring
model: planar
parameters: {Ep: 1.0}
rods:
  minus:
    length: 5.654866776461628                     # 2 pi 0.9
    stiffness: {stretch: 7.853981633974483e-3, bend: 4.908738521234052e-6}   # pi (a/2)^2, pi (a/2)^4 / 4
    intrinsic: {u2: 1.1111111111111112}           # 1/R-
  plus:
    length: 6.283185307179586                     # 2 pi 1.0
    stiffness: {stretch: 7.853981633974483e-3*Ep, bend: 4.908738521234052e-6*Ep}
    intrinsic: {u2: 1.0}                          # 1/R+
attachment: {distance: 0.1}
boundary: {start: clamped, end: free}
solve: {degree: 3, intervals: 20, tolerance: 1.0e-10}
atlas:
  grid: [Ep=0.001:1000:20:log, attachment.distance=0.05:0.15:20]
  quantities: [reference_curvature_uhat2.mean, end_angle, elastic_energy]
  out: atlas-open-biring

# Open biring, paper Fig. 9B/C (Sec. 5.4.2): the inverted biring R- = R+ - a. The minus rod is on
# the outside when uhat2 > 0 (d1 = (-sin th, cos th) points from the minus to the plus rod, i.e.
# inward on a counter-clockwise arc). Reference radii R+ = 1.0, R- = 0.9, a = 0.1:
#   L0-+ = 2 pi R-+, proportional gluing -> g = R+/R- (5.41); intrinsic u2-+ = 1/R-+ (5.41).
# Circular sections of radius a/2 = 0.05 (5.44): k = E pi (a/2)^2, K = E pi (a/2)^4 / 4.
# E- = 1; E+ = 1 here, examples/open_biring_fig9.py overrides the plus stiffnesses for each E+.
# Free-free would leave the rigid motion undetermined: the start is clamped at the reference
# (origin, tangent along x), the end free, so the solved shape is the reference state.
name: open-biring
model: planar
rods:
  minus:
    length: 5.654866776461628                     # 2 pi 0.9
    stiffness: {stretch: 7.853981633974483e-3,    # pi 0.05^2
                bend: 4.908738521234052e-6}       # pi 0.05^4 / 4
    intrinsic: {u2: 1.1111111111111112}           # 1/R-
  plus:
    length: 6.283185307179586                     # 2 pi 1.0
    stiffness: {stretch: 7.853981633974483e-3, bend: 4.908738521234052e-6}
    intrinsic: {u2: 1.0}                          # 1/R+
attachment: {distance: 0.1}                       # centreline: diagonal (E.3) = kappa/(g + kappa)
boundary: {start: clamped, end: free}
solve: {degree: 3, intervals: 20, tolerance: 1.0e-10}

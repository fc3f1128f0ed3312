# birod scene template: model planar (paper Sec. 5.4, App. C), a closed biring. Two rods with
# intrinsic curvatures 1/R- and 1/R+ glued into a ring; `boundary: closed` joins the ends with
# one full counter-clockwise turn theta(L) = theta(0) + 2 pi.
name: planar-ring
model: planar
rods:
  minus:
    length: 5.654866776461628            # 2 pi R-, R- = 0.9
    stiffness: {stretch: 7.853981633974483e-3, bend: 4.908738521234052e-6}
    intrinsic: {u2: 1.1111111111111112}  # 1/R-
  plus:
    length: 6.283185307179586            # 2 pi R+, R+ = 1.0
    stiffness: {stretch: 7.853981633974483e-3, bend: 4.908738521234052e-6}
    intrinsic: {u2: 1.0}                 # 1/R+
attachment: {distance: 0.1}
boundary: closed
solve: {degree: 3, intervals: 20, tolerance: 1.0e-10}

# Closed birings (paper Sec. 5.4, App. C). Scene 1: the open biring of Fig. 9 (R+ = 1, R- = 0.9,
# a = 0.1, E- = E+ = 1, sections of radius a/2, see configs/open-biring.yaml) with its ends joined:
# `boundary: closed` holds x, y, theta at S = 0 and closes x, y with one full turn
# theta(L) = theta(0) + 2 pi. Expected: alpha = 1 everywhere, radius L/(2 pi) (5.45).
# Scene 2: the trivially fitting biring (5.42) R- = R+ + a (R+ = 0.9, R- = 1.0), plus rod 3x
# stiffer: the sub-rods fit in their reference state, so the closed biring is stress free.
name: closed-biring
model: planar
rods:
  minus:
    length: 5.654866776461628                     # 2 pi 0.9
    stiffness: {stretch: 7.853981633974483e-3, bend: 4.908738521234052e-6}
    intrinsic: {u2: 1.1111111111111112}           # 1/0.9
  plus:
    length: 6.283185307179586                     # 2 pi 1.0
    stiffness: {stretch: 7.853981633974483e-3, bend: 4.908738521234052e-6}
    intrinsic: {u2: 1.0}
attachment: {distance: 0.1}
boundary: closed
solve: {degree: 3, intervals: 20, tolerance: 1.0e-10}
---
name: fitting-biring
model: planar
rods:
  minus:
    length: 6.283185307179586                     # 2 pi 1.0: outside
    stiffness: {stretch: 7.853981633974483e-3, bend: 4.908738521234052e-6}
    intrinsic: {u2: 1.0}
  plus:
    length: 5.654866776461628                     # 2 pi 0.9: inside, R+ = R- - a
    stiffness: {stretch: 2.356194490192345e-2, bend: 1.4726215563702156e-5}
    intrinsic: {u2: 1.1111111111111112}
attachment: {distance: 0.1}
boundary: closed
solve: {degree: 3, intervals: 20, tolerance: 1.0e-10}

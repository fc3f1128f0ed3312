# Euler buckling of a clamped-clamped birod that grows against fixed ends (a pitchfork).
# Two different sub-rods of equal length (k = k- + k+ = 4000, K = K- + K+ + a^2 k- k+ / k = 0.33,
# (5.25)-(5.26)) grow equally, gamma = 1 + 1e-3 t (g = 1: straight, no residual stress), while
# both ends stay clamped at s0 = 0 and at [1, 0]: the reference length L = 1 + 1e-3 t exceeds the
# end distance, so the straight birod is compressed, alpha = 1/L, N3 = k (alpha - 1). The linear,
# diagonal birod law makes the problem exactly symmetric under y -> -y (Sec. 5.4, closing remark),
# and the straight branch loses stability where the first clamped-clamped mode appears:
#     k (1 - alpha) alpha L^2 = 4 pi^2 K,   i.e.   t* = 1000 * 4 pi^2 K / k = 3.2569695,
# (linearising K theta'' + alpha P theta = -alpha dny about the straight state; P = -N3).
# `switch_branches: true` follows both buckled branches (up and down) from the branch point.
name: sweep-buckling
model: planar
rods:
  minus:
    length: 1.0
    stiffness: {stretch: 1000.0, bend: 0.01}
  plus:
    length: 1.0
    stiffness: {stretch: 3000.0, bend: 0.02}
attachment: {distance: 0.02}
growth:
  time: 0.0
  minus: {thermal: 1.0e-3}
  plus: {thermal: 1.0e-3}
boundary:
  start: clamped
  end: {position: [1.0, 0.0], angle: 0.0}
solve: {degree: 3, intervals: 20, tolerance: 1.0e-10}
outputs: {samples: 41}
sweep:
  over: growth.time
  from: 0.0
  to: 6.0
  steps: 12
  method: natural
  quantity: start_moment
  switch_branches: true

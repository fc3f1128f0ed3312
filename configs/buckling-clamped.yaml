# Clamped-clamped buckling of a straight birod (paper Sec. 5.4, closing remark). Two different
# sub-rods of equal length, no growth (g = 1), diagonal beta: the birod is straight and stress
# free in its reference state, with N3 = k (alpha - 1), M2 = K u2, k = k+ + k- = 4000,
# K = K- + K+ + a^2 k- k+/k = 0.33 (5.25)-(5.26). examples/buckling_clamped.py prescribes the
# end at [L - delta, 0] for increasing delta. The distributed load [0, 0.05 t] is an imperfection
# switched by the NLP parameter t (nothing else depends on t): t = +-1 selects a buckling
# direction, t = 0 removes it.
name: buckling-clamped
model: planar
rods:
  minus:
    length: 1.0
    stiffness: {stretch: 1000.0, bend: 0.01}
  plus:
    length: 1.0
    stiffness: {stretch: 3000.0, bend: 0.02}
attachment: {distance: 0.02}
loads:
  force: [0, "0.05*t"]
boundary:
  start: clamped
  end: {position: [0.999, 0.0], angle: 0.0}
solve: {degree: 3, intervals: 30, tolerance: 1.0e-10}

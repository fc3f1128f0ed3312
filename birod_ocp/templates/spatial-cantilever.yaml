# birod scene template: model spatial (paper Sec. 6), a loaded 3D birod: an inextensible rod
# glued elastically to an extensible tube, clamped at the start, pushed sideways at the end.
name: spatial-cantilever
model: spatial
rods:
  minus:
    length: 1.0
    inextensible: true
    stiffness: {bend: 1.0, bend_ratio: 2.0, twist_ratio: 0.8}   # (EI)1 = 1, (EI)2 = 2, muJ = 0.8
  plus:
    length: 1.0
    stiffness: {stretch: 100.0, bend: 1.0, twist_ratio: 0.8}
attachment:
  distance: 0.05
  glue: {elastic: {stiffness: 10.0}}     # V(theta) = 10 theta^2 / 2 per unit length
boundary:
  start: clamped                         # minus rod at the origin, d3- along z, chord d1 along x
  end: {force: [0.5, 0, 0]}              # force applied ON the birod; moment [0, 0, 0]
solve: {degree: 4, intervals: 20}

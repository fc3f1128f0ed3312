# Design (issue 12), 3D: the growth ratio g and the glue angle theta of a homogeneous, inextensible
# birod (free ends, rigid glue at a prescribed theta, Gamma = 2/3, a = 1) whose minus rod is a helix
# of radius 1.5 and pitch 5 (Sec. 7.3: a constant theta gives helices). Non-unique: exchanging the
# rods' roles (g -> 1/g) puts the minus rod on the outside of the same helical pair, its radius
# R -> R + a; so g > 1 and g < 1 both reach the target, found from starts on either side of g = 1
# (multistart). The helix term uses the minus rod's curvature and torsion at mid-length; the test
# re-measures radius and pitch from the centreline's positions (tests/test_design.py).
name: design-helix-3d
model: spatial
rods:
  minus: {length: 6.0, inextensible: true, stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}}
  plus: {length: 6.0, inextensible: true, stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}}
attachment: {distance: 1.0, glue: {rigid: {theta: 0.6}}}
growth: {plus: {stretch: 1.5}}
boundary: {start: free, end: free}
solve: {degree: 4, intervals: 30, tolerance: 1.0e-10}
design:
  variables:
    growth.plus.stretch: {lower: 0.2, upper: 5.0, start: [1.5, 0.6], scale: log}
    attachment.glue.rigid.theta: {lower: 0.05, upper: 1.5, start: 0.6}
  objective:
    - {term: helix, radius: 1.5, pitch: 5.0}

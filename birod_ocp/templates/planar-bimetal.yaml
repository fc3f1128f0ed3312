# birod scene template: model planar (paper Sec. 5). Timoshenko's bimetallic strip: steel and
# brass strips welded along their length curl when heated (Sec. 5.3, (5.37)). The growth time t
# is the temperature change dT [K]: gamma+- = 1 + c+- dT.
name: planar-bimetal
model: planar
units: {length: mm, force: N, temperature: K}
rods:
  minus:                                 # steel-like strip: h- = 0.3 mm, E- = 2e5 N/mm^2
    length: 100.0
    section: {shape: rectangle, width: 10.0, thickness: 0.3}
    material: {youngs_modulus: 2.0e5}
  plus:                                  # brass-like strip: h+ = 0.5 mm, E+ = 1e5 N/mm^2
    length: 100.0
    section: {shape: rectangle, width: 10.0, thickness: 0.5}
    material: {youngs_modulus: 1.0e5}
attachment:
  distance: 0.4                          # a = (h- + h+)/2 between the strip centrelines
growth:
  time: 50.0                             # dT [K]
  minus: {thermal: 1.2e-5}               # expansion coefficient c- [1/K]
  plus: {thermal: 1.9e-5}                # c+ [1/K]: the plus strip (at +d1, +y at the clamp) grows
boundary:                                # more, so the strip curls towards -y (end angle < 0)
  start: clamped                         # reference position and tangent angle at S = 0
  end: free                              # force [0, 0], moment 0
solve: {degree: 3, intervals: 20, tolerance: 1.0e-10}

# Timoshenko's bimetallic strip (configs/timoshenko-bimetal.yaml; paper Sec. 3.1.3 ex. 1, Sec. 5.3)
# as an atlas over the temperature change dT (the growth time t) and the thickness ratio
# r = h+/h- (a named symbol): h- = 0.3 mm, h+ = 0.3 r mm, width w = 10 mm, E- = 2e5, E+ = 1e5 N/mm^2,
# c- = 1.2e-5, c+ = 1.9e-5 1/K. The rectangular sections are written as their stiffnesses, so that r
# is an NLP parameter (a section thickness is not: it selects the section formulas):
#   k = E w h (stretch), K = E w h^3 / 12 (bend), a = (h- + h+)/2 = 0.15 (1 + r).
# One NLP for the whole atlas; each line along dT is one continuation chain.
#   birod atlas configs/atlas-bimetal.yaml --out atlas-bimetal
# examples/atlas_bimetal.py compares every point with (5.16) and with Timoshenko's (5.37).
name: atlas-bimetal
model: planar
units: {length: mm, force: N, temperature: K}
parameters: {r: 1.6666666666666667}              # the strips of timoshenko-bimetal.yaml
rods:
  minus:                                          # E- w h- = 6e5 N, E- w h-^3/12 = 4500 N mm^2
    length: 100.0
    stiffness: {stretch: 6.0e5, bend: 4500.0}
  plus:                                           # E+ w h+ = 3e5 r N, E+ w h+^3/12 = 2250 r^3 N mm^2
    length: 100.0
    stiffness: {stretch: 3.0e5*r, bend: 2250.0*r^3}
attachment: {distance: 0.15*(1 + r)}
growth:
  time: 1.0                                       # dT [K]
  minus: {thermal: 1.2e-5}
  plus: {thermal: 1.9e-5}
boundary: {start: clamped, end: free}
solve: {degree: 3, intervals: 20, tolerance: 1.0e-10}
atlas:
  grid: [r=0.2:5:13:log, growth.time=10:500:15]
  quantities: [reference_curvature_uhat2.mean, g_minus.mean, beta]
  out: atlas-bimetal

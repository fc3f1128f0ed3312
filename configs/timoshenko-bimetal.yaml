# Timoshenko's bimetallic strip (paper Sec. 3.1.3 ex. 1, Sec. 5.3; Timoshenko 1925, eq. (4)).
# Two strips of width 10 mm welded along their length, straight and stress free at the reference
# temperature. The growth time t is the temperature change dT: gamma-+ = 1 + c-+ dT (3.8).
# a = (h- + h+)/2 is the distance between the strip centrelines; h- + h+ = 0.8 mm is the
# thickness called 2a in (5.37). examples/timoshenko_bimetal.py sweeps t = dT.
name: timoshenko-bimetal
model: planar
units: {length: mm, force: N, temperature: K}
rods:
  minus:                                          # steel-like: h- = 0.3 mm, E- = 2e5 N/mm^2
    length: 100.0
    section: {shape: rectangle, width: 10.0, thickness: 0.3}
    material: {youngs_modulus: 2.0e5}
  plus:                                           # brass-like: h+ = 0.5 mm, E+ = 1e5 N/mm^2
    length: 100.0
    section: {shape: rectangle, width: 10.0, thickness: 0.5}
    material: {youngs_modulus: 1.0e5}
attachment: {distance: 0.4}                       # a = (0.3 + 0.5)/2
growth:
  time: 1.0                                       # dT [K]
  minus: {thermal: 1.2e-5}                        # c- [1/K]
  plus: {thermal: 1.9e-5}                         # c+ [1/K]
boundary: {start: clamped, end: free}
solve: {degree: 3, intervals: 20, tolerance: 1.0e-10}

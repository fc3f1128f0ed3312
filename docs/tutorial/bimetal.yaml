# A bimetallic strip (paper Sec. 3.1.3, 5.3): steel-like and brass-like strips welded along
# their length, clamped at one end. The growth time t is the temperature change dT [K]:
# each strip grows thermally, gamma = 1 + c dT.
name: bimetal
model: planar
units: {length: mm, force: N, temperature: K}
rods:
  minus:                                   # steel: E = 2e5 N/mm^2, 0.3 mm thick
    length: 100.0
    section: {shape: rectangle, width: 10.0, thickness: 0.3}
    material: {youngs_modulus: 2.0e5}
  plus:                                    # brass: E = 1e5 N/mm^2, 0.5 mm thick
    length: 100.0
    section: {shape: rectangle, width: 10.0, thickness: 0.5}
    material: {youngs_modulus: 1.0e5}
attachment: {distance: 0.4}                # centreline distance (0.3 + 0.5)/2
growth:
  time: 100.0                              # heated by 100 K
  minus: {thermal: 1.2e-5}                 # c- [1/K]
  plus: {thermal: 1.9e-5}                  # c+ [1/K]: brass expands more
boundary: {start: clamped, end: free}
solve: {degree: 3, intervals: 20, tolerance: 1.0e-10}

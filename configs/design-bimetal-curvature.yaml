# Design (issue 12): which temperature rise dT curls Timoshenko's bimetal (configs/timoshenko-
# bimetal.yaml: steel-like h- = 0.3 mm, brass-like h+ = 0.5 mm) to a reference curvature of
# -1e-3 /mm (radius 1 m)? The growth time t is dT; the design variable is growth.time. The
# answer is checked (tests/test_design.py) against a root-finder on the forward solve and, for a
# small target, against Timoshenko's linear formula (5.37).
name: design-bimetal-curvature
model: planar
units: {length: mm, force: N, temperature: K}
rods:
  minus:
    length: 100.0
    section: {shape: rectangle, width: 10.0, thickness: 0.3}
    material: {youngs_modulus: 2.0e5}
  plus:
    length: 100.0
    section: {shape: rectangle, width: 10.0, thickness: 0.5}
    material: {youngs_modulus: 1.0e5}
attachment: {distance: 0.4}
growth:
  time: 50.0
  minus: {thermal: 1.2e-5}
  plus: {thermal: 1.9e-5}
boundary: {start: clamped, end: free}
solve: {degree: 3, intervals: 20, tolerance: 1.0e-10}
design:
  variables:
    growth.time: {lower: 0.0, upper: 1000.0, start: 50.0}
  objective:
    - {term: profile, quantity: uhat2, target: -1.0e-3}

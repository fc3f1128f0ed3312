# A thick, soft bilayer heated from dT = 0 to dT = 200 K (paper Sec. 3.1.3 ex. 1, Sec. 5.3):
# examples/sweep_bimetal.py compares the birod's curvature with Timoshenko's linear law (5.37).
# Two polymer-like strips (E- = 2 MPa, E+ = 1 MPa, each 1 mm thick, 10 mm wide, 40 mm long);
# only the plus strip expands, gamma+ = 1 + c+ dT with c+ = 2e-3 /K, so at dT = 200 K it is 40 %
# longer: far outside Timoshenko's small-strain regime, where the birod's exact dependence on g
# (5.39) bends less than the linear law. a = (h- + h+)/2 = 1 mm; clamped at s0 = 0, free end.
# The growth time t is dT: `birod sweep configs/sweep-bimetal.yaml --out DIR`.
name: sweep-bimetal
model: planar
units: {length: mm, force: N, temperature: K}
rods:
  minus:
    length: 40.0
    section: {shape: rectangle, width: 10.0, thickness: 1.0}
    material: {youngs_modulus: 2.0}
  plus:
    length: 40.0
    section: {shape: rectangle, width: 10.0, thickness: 1.0}
    material: {youngs_modulus: 1.0}
attachment: {distance: 1.0}
growth:
  time: 0.0
  minus: {thermal: 0.0}
  plus: {thermal: 2.0e-3}
boundary: {start: clamped, end: free}
solve: {degree: 3, intervals: 20, tolerance: 1.0e-10}
outputs: {samples: 101}
sweep:
  over: growth.time
  from: 0.0
  to: 200.0
  steps: 100
  method: natural
  quantity: reference_curvature_uhat2.mean

# Design (issue 12): which plus-rod modulus E+ makes the open biring of Fig. 9 flat (uhat2 = 0)?
# The inverted biring R- = R+ - a of configs/open-biring.yaml (Sec. 5.4.2, circular sections of
# radius a/2, (5.44)) with the plus stiffnesses written in a named parameter Eplus = E+/E-.
# Fig. 9B: uhat2(E+) passes through zero twice; the paper gives E+ = 0.0797742 and 15.4758. The
# design minimises int_0^1 uhat2^2 over log E+ in [1e-3, 1e3], from two starts (multistart):
# one root each. `birod design configs/design-open-biring-flat.yaml --out DIR`
name: design-open-biring-flat
model: planar
parameters: {Eplus: 1.0}
rods:
  minus:
    length: 5.654866776461628                     # 2 pi 0.9
    stiffness: {stretch: 7.853981633974483e-3, bend: 4.908738521234052e-6}
    intrinsic: {u2: 1.1111111111111112}           # 1/R-
  plus:
    length: 6.283185307179586                     # 2 pi 1.0
    stiffness: {stretch: "7.853981633974483e-3*Eplus", bend: "4.908738521234052e-6*Eplus"}
    intrinsic: {u2: 1.0}                          # 1/R+
attachment: {distance: 0.1}
boundary: {start: clamped, end: free}
solve: {degree: 3, intervals: 20, tolerance: 1.0e-10}
design:
  variables:
    Eplus: {lower: 1.0e-3, upper: 1.0e3, start: [0.02, 10.0], scale: log}
  objective:
    - {term: profile, quantity: uhat2, target: 0.0}

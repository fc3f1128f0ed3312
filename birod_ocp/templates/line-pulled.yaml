# birod scene template: model line (paper Sec. 4), non-uniform growth and an end force.
# The plus rod grows more towards the tip, gamma+ = 1 + 0.1 t s0 / L0, and the end is pulled.
name: line-pulled
model: line
units: {length: m, force: N}
rods:
  minus:
    length: 1.0
    stiffness: {stretch: 1.0}            # EA- [force]
  plus:
    length: 1.0
    stiffness: {stretch: 1.0}            # EA+ [force]
    tension_law: {neo_hookean: {mu: 0.333333333333}}   # nonlinear law of the plus rod (2.x)
growth:
  time: 1.0
  plus: {stretch: "1 + 0.1*t*s0"}        # expr(s0, t): non-uniform growth
loads:
  force: "-0.05"                         # distributed axial load per unit reference length
boundary:
  start: fixed
  end: {force: 0.2}                      # the force applied ON the birod: N3(L) = 0.2
solve: {degree: 3, intervals: 20}

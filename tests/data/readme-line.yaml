# Line (Sec. 4): two linear-elastic strips glued on a line; the plus strip grows thermally.
name: line-example
model: line
rods:
  minus:
    length: 1.0
    stiffness: {stretch: 2.0}            # EA- = 2
  plus:
    length: 1.0
    section: {shape: rectangle, width: 0.1, thickness: 0.01}
    material: {youngs_modulus: 1.0e3}    # EA+ = E w h = 1
growth:
  time: 1.0
  plus: {thermal: 0.05}                  # gamma+ = 1 + 0.05 t
loads:
  force: "-0.01*sin(pi*s0)"              # distributed axial load
boundary:
  start: fixed                           # r(0) = 0
  end: {force: 0.1}                      # pulls on the end: N3(L) = 0.1
solve: {degree: 3, intervals: 10}
outputs: {plots: false}

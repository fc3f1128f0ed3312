# A line birod (paper Sec. 4): two strips glued on a line; the plus strip grows more towards
# its tip, gamma+ = 1 + 0.2 t s0 / L0. With a free end the glue puts the strips in opposite
# tensions that vary along the rod.
name: nonuniform
model: line
rods:
  minus: {length: 1.0, stiffness: {stretch: 2.0}}   # EA- = 2
  plus: {length: 1.0, stiffness: {stretch: 1.0}}    # EA+ = 1
growth:
  time: 1.0
  plus: {stretch: "1 + 0.2*t*s0"}
boundary: {start: fixed, end: free}
solve: {degree: 4, intervals: 20}

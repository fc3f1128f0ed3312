# A loaded planar birod: a cantilever bilayer (two different sub-rods, g = 1, diagonal beta)
# bent by a tip force far into the nonlinear range (tip rotation ~ 1 rad). Used for the
# "What accuracy costs" study in the README and the benchmarks against scipy's solve_bvp.
name: cantilever-large-deflection
model: planar
units: {length: m, force: N}
rods:
  minus: {length: 1.0, stiffness: {stretch: 10.0, bend: 0.01}}
  plus:  {length: 1.0, stiffness: {stretch: 20.0, bend: 0.03}}
attachment: {distance: 0.1}
boundary:
  start: clamped
  end: {force: [0.0, -0.3]}
solve: {scheme: legendre, degree: 4, intervals: 20, tolerance: 1.0e-12}

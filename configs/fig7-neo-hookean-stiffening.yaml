# Paper Fig. 7 (Sec. 4.2.2): two neo-Hookean sub-rods on the line, mu+/mu- = 1. The plus rod's
# growth stretch is the growth time t, so g = t; examples/fig7_stiffening.py sweeps t.
name: fig7-neo-hookean-stiffening
model: line
rods:
  minus: {length: 1.0, tension_law: {neo_hookean: {mu: 1.0}}}
  plus:  {length: 1.0, tension_law: {neo_hookean: {mu: 1.0}}}
growth:
  time: 1.0
  plus: {stretch: "t"}          # gamma+ = t  ->  g = t
boundary: {start: {position: 0.0}, end: free}
solve: {scheme: legendre, degree: 2, intervals: 4, tolerance: 1.0e-10}

# Paper Fig. 8b (Sec. 4.3): rhubarb stalk. Neo-Hookean pith (minus, (4.16)) and Fung skin (plus,
# (4.17)), mu+/mu- = 0.01, total section area A+ + A- = 1. g = L+/L- is swept through the skin's
# growth stretch gamma+ = t by examples/fig8b_rhubarb.py, for several nu.
name: fig8b-rhubarb
model: line
rods:
  minus:
    length: 1.0
    section: {shape: circle, radius: 0.3989422804014327}   # area 0.5
    tension_law: {neo_hookean: {mu: 1.0}}
  plus:
    length: 1.0
    section: {shape: circle, radius: 0.3989422804014327}   # area 0.5
    tension_law: {fung: {mu: 0.01, nu: 1.0}}
growth:
  time: 1.0
  plus: {stretch: "t"}          # gamma+ = t  ->  g = t
boundary: {start: {position: 0.0}, end: free}
solve: {scheme: legendre, degree: 2, intervals: 4, tolerance: 1.0e-10}

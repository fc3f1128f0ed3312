# The embedded default scene of `birod solve` (no argument): a rhubarb-like stalk on the line
# (paper Sec. 4.3): a neo-Hookean pith (minus) glued to a shorter, stiffening Fung skin (plus),
# pulled at its free end by a small axial force.
name: rhubarb-stalk
model: line
units: {length: m, force: N}
rods:
  minus:                      # pith, neo-Hookean (4.16)
    length: 1.0
    tension_law: {neo_hookean: {mu: 1.0}}
  plus:                       # skin, Fung (4.17): mu+/mu- = 0.01, nu = 2
    length: 0.9
    tension_law: {fung: {mu: 0.01, nu: 2.0}}
attachment:
  gluing: proportional        # G0(S0-) = (L0+/L0-) S0-
boundary:
  start: {position: 0.0}
  end: {force: 0.01}          # axial force pulling the end
solve: {scheme: legendre, degree: 4, intervals: 20, tolerance: 1.0e-10}

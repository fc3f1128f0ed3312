# Issue 14: tendril perversion (Goriely & Tabor 1998, McMillen & Goriely 2002) in a birod
# (examples/tendril_perversion.py). Two identical extensible sub-rods, glued at a = 0.1 with a free
# glue, twist cheap against bending (Gamma = muJ/EI = 0.25); the plus rod grows, g = 1 + t. Free, the
# grown birod would coil into a helix of either handedness once V(theta) is M-shaped ((7.9) for
# these rods: (1 - Gamma)(g^2 - g + 1) > g, g > 1.77): its helical tendency comes from the
# differential growth alone. Here both ends are clamped with no end rotation at their initial
# distance, so the total twist stays zero: past the first branch point of the growth sweep the
# straight birod turns into two helices of opposite handedness joined by a perversion at mid-length.
# The sweep below finds that branch point and both (mirror-image) branches; the example grows
# branch 1 on to t = 1.2 (g = 2.2) and then releases the end clamp: a single helix.
name: tendril-perversion
model: spatial
rods:
  minus: {length: 1.0, stiffness: {stretch: 1000.0, bend: 1.0, bend2: 1.0, twist: 0.25}}
  plus:  {length: 1.0, stiffness: {stretch: 1000.0, bend: 1.0, bend2: 1.0, twist: 0.25}}
attachment: {distance: 0.1}
growth: {time: 0.0, plus: {stretch: "1 + t"}}
boundary:
  start: clamped
  end: {position: [0.0, 0.0, 1.0], rotation: [0.0, 0.0, 0.0]}
solve: {degree: 4, intervals: 40, tolerance: 1.0e-10}
outputs: {samples: 81}
sweep: {over: growth.time, from: 0.0, to: 0.05, steps: 2, method: natural, quantity: theta.max, switch_branches: 1}

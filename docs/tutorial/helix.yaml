# Two identical inextensible tubes glued by a free glue; the plus tube has grown five-fold
# (g = 5). The mismatch is relieved by coiling: solve.branches: all finds every unloaded state.
name: helix
model: spatial
rods:
  minus:
    length: 6.08
    inextensible: true
    stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}
  plus:
    length: 6.08
    inextensible: true
    stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}
attachment: {distance: 1.0}
growth: {plus: {stretch: 5.0}}             # g = 5
boundary: {start: free, end: free}
solve: {degree: 4, intervals: 40, tolerance: 1.0e-10, branches: all}

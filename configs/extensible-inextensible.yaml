# Linear extensible-inextensible birod (paper Sec. 5.2.3): the minus rod is inextensible, so
# beta = 0 (the centreline is the minus rod), g- = 1, alpha = 1 and M2 = K (u2 - uhat2) (5.33)
# with K and uhat2 from (5.34). The plus rod grows: gamma+ = t, so g = t;
# examples/extensible_inextensible.py sweeps t.
name: extensible-inextensible
model: planar
rods:
  minus:
    length: 1.0
    inextensible: true
    stiffness: {bend: 0.02}                       # K-
    intrinsic: {u2: 0.5}                          # uhat2-
  plus:
    length: 1.0
    stiffness: {stretch: 50.0, bend: 0.01}        # k+, K+
    intrinsic: {u2: -0.3}                         # uhat2+
attachment: {distance: 0.05}
growth:
  time: 1.1
  plus: {stretch: "t"}                            # g = t
boundary: {start: clamped, end: free}
solve: {degree: 3, intervals: 20, tolerance: 1.0e-10}

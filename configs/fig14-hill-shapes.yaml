# Paper Fig. 14 (Sec. 7.4): unloaded birods with hill-shaped V(theta), a single equilibrium each.
# Identical inextensible isotropic sub-rods (b = 1, Gamma = 2/3), free glue, a = 1, L0 = 18, free ends.
# Examples 1-3: (g, Uhat2, Uhat3) = (1, 0, 0), (5/4, 0, 0), (1, 0, 1/5); each with
# (Uhat0, Uhat1) = (0, 0), (1/2, 0), (0, 1/2)  ->  scenes fig14-ex<example>-<1|2|3>.
# Paper -> scene (identical rods, phi+- = 0, so d1 = d1- = -d1+; (6.45)):
#   Uhat0, Uhat1 = a (g u+ -+ u-).d1   ->  u1- = (Uhat1 - Uhat0)/(2a),  u1+ = -(Uhat0 + Uhat1)/(2 a g)
#   Uhat3 = g Gamma a u3 (both rods; errata E9, checked by examples/fig12_potential.py)
# The last scene realises Example 3 with twisted polar angles instead of intrinsic twist:
# dphi+-/dS+- plays the role of u3+- (6.45); phi+- = 0.3 s0 at g = 1.
# examples/fig14_hill_shapes.py solves every scene; `birod solve` solves each into DIR/<name>/.
name: fig14-ex1-1          # g = 1, Uhat3 = 0, Uhat0 = 0, Uhat1 = 0
model: spatial
rods:
  minus: {length: 18.0, inextensible: true, stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}}
  plus: {length: 18.0, inextensible: true, stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}}
attachment: {distance: 1.0}
boundary: {start: free, end: free}
solve: {degree: 4, intervals: 30, tolerance: 1.0e-10}
---
name: fig14-ex1-2          # g = 1, Uhat3 = 0, Uhat0 = 0.5, Uhat1 = 0
model: spatial
rods:
  minus: {length: 18.0, inextensible: true, stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}, intrinsic: {u1: -0.25}}
  plus: {length: 18.0, inextensible: true, stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}, intrinsic: {u1: -0.25}}
attachment: {distance: 1.0}
boundary: {start: free, end: free}
solve: {degree: 4, intervals: 30, tolerance: 1.0e-10}
---
name: fig14-ex1-3          # g = 1, Uhat3 = 0, Uhat0 = 0, Uhat1 = 0.5
model: spatial
rods:
  minus: {length: 18.0, inextensible: true, stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}, intrinsic: {u1: 0.25}}
  plus: {length: 18.0, inextensible: true, stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}, intrinsic: {u1: -0.25}}
attachment: {distance: 1.0}
boundary: {start: free, end: free}
solve: {degree: 4, intervals: 30, tolerance: 1.0e-10}
---
name: fig14-ex2-1          # g = 1.25, Uhat3 = 0, Uhat0 = 0, Uhat1 = 0
model: spatial
rods:
  minus: {length: 18.0, inextensible: true, stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}}
  plus: {length: 18.0, inextensible: true, stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}}
attachment: {distance: 1.0}
growth: {plus: {stretch: 1.25}}
boundary: {start: free, end: free}
solve: {degree: 4, intervals: 30, tolerance: 1.0e-10}
---
name: fig14-ex2-2          # g = 1.25, Uhat3 = 0, Uhat0 = 0.5, Uhat1 = 0
model: spatial
rods:
  minus: {length: 18.0, inextensible: true, stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}, intrinsic: {u1: -0.25}}
  plus: {length: 18.0, inextensible: true, stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}, intrinsic: {u1: -0.2}}
attachment: {distance: 1.0}
growth: {plus: {stretch: 1.25}}
boundary: {start: free, end: free}
solve: {degree: 4, intervals: 30, tolerance: 1.0e-10}
---
name: fig14-ex2-3          # g = 1.25, Uhat3 = 0, Uhat0 = 0, Uhat1 = 0.5
model: spatial
rods:
  minus: {length: 18.0, inextensible: true, stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}, intrinsic: {u1: 0.25}}
  plus: {length: 18.0, inextensible: true, stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}, intrinsic: {u1: -0.2}}
attachment: {distance: 1.0}
growth: {plus: {stretch: 1.25}}
boundary: {start: free, end: free}
solve: {degree: 4, intervals: 30, tolerance: 1.0e-10}
---
name: fig14-ex3-1          # g = 1, Uhat3 = 0.2, Uhat0 = 0, Uhat1 = 0
model: spatial
rods:
  minus: {length: 18.0, inextensible: true, stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}, intrinsic: {u3: 0.3}}
  plus: {length: 18.0, inextensible: true, stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}, intrinsic: {u3: 0.3}}
attachment: {distance: 1.0}
boundary: {start: free, end: free}
solve: {degree: 4, intervals: 30, tolerance: 1.0e-10}
---
name: fig14-ex3-2          # g = 1, Uhat3 = 0.2, Uhat0 = 0.5, Uhat1 = 0
model: spatial
rods:
  minus: {length: 18.0, inextensible: true, stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}, intrinsic: {u1: -0.25, u3: 0.3}}
  plus: {length: 18.0, inextensible: true, stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}, intrinsic: {u1: -0.25, u3: 0.3}}
attachment: {distance: 1.0}
boundary: {start: free, end: free}
solve: {degree: 4, intervals: 30, tolerance: 1.0e-10}
---
name: fig14-ex3-3          # g = 1, Uhat3 = 0.2, Uhat0 = 0, Uhat1 = 0.5
model: spatial
rods:
  minus: {length: 18.0, inextensible: true, stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}, intrinsic: {u1: 0.25, u3: 0.3}}
  plus: {length: 18.0, inextensible: true, stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}, intrinsic: {u1: -0.25, u3: 0.3}}
attachment: {distance: 1.0}
boundary: {start: free, end: free}
solve: {degree: 4, intervals: 30, tolerance: 1.0e-10}
---
name: fig14-ex3-1-polar    # Example 3, (Uhat0, Uhat1) = (0, 0), twist from the polar angles
model: spatial
rods:
  minus: {length: 18.0, inextensible: true, stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}}
  plus: {length: 18.0, inextensible: true, stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6666666666666666}}
attachment: {distance: 1.0, polar_angle: {minus: "0.3*s0", plus: "0.3*s0"}}
boundary: {start: free, end: free}
solve: {degree: 4, intervals: 30, tolerance: 1.0e-10}

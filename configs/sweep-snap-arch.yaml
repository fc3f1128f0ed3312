# Snap-through of a shallow clamped-clamped birod arch (a fold passed by pseudo-arclength).
# Two equal sub-rods (stretch 1000, bend 0.001, a = 0.01) whose plus rod has grown 0.5 % longer
# (gamma+ = 1.005, time independent): the reference state is an arc with uhat2 = -0.48 (5.18),
# about 0.48 rad of turning over L = 1, rise 0.058 (~ L/17) above its chord, rise / radius of
# gyration sqrt(K/k) ~ 11 (K = 0.052, k = 2000). Both ends are clamped at their reference positions and
# angles, so the arch is stress free at t = 0. A uniform dead load t (per unit reference length)
# pushes it towards its chord, tilted 0.1 rad from the chord normal: the small asymmetry makes
# the arch lose stability at a fold (limit point) instead of an asymmetric branch point, which a
# perfectly symmetric load gives here (t ~ 1.75, just before the symmetric limit point 1.81).
# Along the branch: limit load t = 1.686 (fold), the unstable branch back down to t = 0.577 (fold),
# then the snapped, inverted arch stiffening up to t = 3. Natural continuation stops at the first
# fold; `method: arclength` passes both. The load is the scene's only time dependence, so t is
# the NLP parameter swept (growth.time -> t). examples/sweep_snap_arch.py draws the S-curve.
name: sweep-snap-arch
model: planar
rods:
  minus:
    length: 1.0
    stiffness: {stretch: 1000.0, bend: 0.001}
  plus:
    length: 1.0
    stiffness: {stretch: 1000.0, bend: 0.001}
attachment: {distance: 0.01}
growth:
  time: 0.0
  plus: {stretch: 1.005}
loads:
  force: ["-0.1395*t", "-0.9902*t"]     # t (sin(psi - 0.1), -cos(psi - 0.1)), chord angle psi = -0.24
boundary: {start: clamped, end: clamped}
solve: {degree: 3, intervals: 16, tolerance: 1.0e-10}
outputs: {samples: 41}
sweep:
  over: growth.time
  from: 0.0
  to: 3.0
  steps: 10
  method: arclength
  quantity: elastic_energy
  max_step: 0.6

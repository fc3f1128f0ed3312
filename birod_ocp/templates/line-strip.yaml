# birod scene template: model line (paper Sec. 4). Two sub-rods glued on a line, r+ = r- (4.1);
# the plus strip grows thermally, so the glue puts the minus strip in tension and the plus strip
# in compression. Solve with:  birod solve THIS.yaml --out out/
# Every key is documented in docs/reference/scene.md (the scene reference); units below only label the figures.
name: line-strip
model: line
units: {length: m, force: N}
rods:
  minus:
    length: 1.0                          # L0- [length]
    stiffness: {stretch: 2.0}            # EA- [force]; linear law n3 = EA (alpha - 1)
  plus:
    length: 1.0                          # L0+; the gluing map is proportional by default
    section: {shape: rectangle, width: 0.1, thickness: 0.01}
    material: {youngs_modulus: 1.0e3}    # EA+ = E w h = 1
growth:
  time: 1.0                              # growth time t of the solve
  plus: {thermal: 0.05}                  # gamma+ = 1 + 0.05 t  (gamma- = 1)
boundary:
  start: fixed                           # r(0) = 0
  end: free                              # N3(L) = 0
solve: {degree: 3, intervals: 10}        # collocation degree and mesh intervals
outputs: {samples: 101}                  # points in solution.npz / .csv / .vtu

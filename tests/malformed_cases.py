"""Valid reference scenes and malformed variants, each with where its error must point.

``CASES``: ``(id, yaml_text, expected_keypath_substring, expected_line or None)`` -- each
text is malformed on its own (write it to a file and load it).  ``SET_CASES``: valid texts
with ``--set`` overrides that must fail with source ``'<--set>'``.
"""

VALID_LINE_SCENE = """\
name: rhubarb
model: line
rods:
  minus:                       # pith
    length: 1.0
    tension_law: {neo_hookean: {mu: 1.0}}
  plus:                        # skin
    length: 0.9
    tension_law: {fung: {mu: 0.01, nu: 2}}
attachment:
  gluing: proportional
boundary:
  start: fixed
  end: {force: 0.001}
"""

VALID_PLANAR_SCENE = """\
name: bimetal-strip
model: planar
rods:
  minus:
    length: 100.0
    section: {shape: rectangle, width: 10.0, thickness: 0.3}
    material: {youngs_modulus: 2.0e+5}
    tension_law: linear
    intrinsic: {u2: 0.0}
  plus:
    length: 100.0
    section: {shape: rectangle, width: 10.0, thickness: 0.5}
    material: {youngs_modulus: 1.0e+5}
attachment:
  distance: 0.4
  gluing: proportional
  centreline: diagonal
growth:
  time: 50.0
  minus: {stretch: "1 + 1.2e-5*t"}
  plus:  {stretch: "1 + 1.9e-5*t"}
boundary:
  start: clamped
  end: free
solve: {scheme: legendre, degree: 4, intervals: 40, tolerance: 1.0e-10}
"""

VALID_SPATIAL_SCENE = """\
name: helical-birod
model: spatial
rods:
  minus:
    length: 18.0
    inextensible: true
    stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6667}
    intrinsic: {u1: 0.0, u2: 0.9, u3: 0.0}
  plus:
    length: 18.0
    inextensible: true
    stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6667}
    intrinsic: {u1: 0.0, u2: 0.9, u3: 0.0}
attachment:
  distance: 1.0
  polar_angle: {minus: 0.0, plus: 0.0}
  glue: free
boundary: {start: free, end: free}
solve: {branches: all}
"""


def _sub(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


L, P, S = VALID_LINE_SCENE, VALID_PLANAR_SCENE, VALID_SPATIAL_SCENE

CASES = [
    ("unknown-key-did-you-mean",
     _sub(P, "    section: {shape: rectangle, width: 10.0, thickness: 0.5}",
          "    stifness: {stretch: 1.0, bend: 1.0}"), "rods.plus.stifness", 12),
    ("missing-required-model", _sub(L, "model: line\n", ""), "", None),
    ("missing-rod-length", _sub(L, "    length: 0.9\n", ""), "rods.plus", 7),
    ("wrong-type-length", _sub(L, "length: 0.9", "length: [0.9]"), "rods.plus.length", 8),
    ("distance-zero", _sub(P, "distance: 0.4", "distance: 0"), "attachment.distance", 15),
    ("distance-negative-in-t", _sub(P, "distance: 0.4", "distance: '0.4 - 0.01*t'"),
     "attachment.distance", 15),
    ("length-nonpositive", _sub(L, "length: 1.0", "length: -1.0"), "rods.minus.length", 5),
    ("stiffness-negative", _sub(S, "stiffness: {bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6667}\n"
                                   "    intrinsic: {u1: 0.0, u2: 0.9, u3: 0.0}\n  plus",
                                "stiffness: {bend: -3.0, bend_ratio: 1.0, twist_ratio: 0.6667}\n"
                                "    intrinsic: {u1: 0.0, u2: 0.9, u3: 0.0}\n  plus"),
     "rods.minus.stiffness.bend", 7),
    ("growth-stretch-negative-near-end",
     _sub(P, 'minus: {stretch: "1 + 1.2e-5*t"}', 'minus: {stretch: "1 - 0.0101*s0"}'),
     "growth.minus.stretch", 20),
    ("gluing-not-monotone", _sub(L, "gluing: proportional", "gluing: '0.9*s0 + 0.5*sin(2*pi*s0)'"),
     "attachment.gluing", 11),
    ("gluing-wrong-endpoint", _sub(L, "gluing: proportional", "gluing: 's0'"),
     "attachment.gluing", 11),
    ("gluing-wrong-start", _sub(L, "gluing: proportional", "gluing: '0.1 + 0.8*s0'"),
     "attachment.gluing", 11),
    ("nan-length", _sub(L, "length: 0.9", "length: .nan"), "rods.plus.length", 8),
    ("inf-mu", _sub(L, "mu: 1.0", "mu: .inf"), "rods.minus.tension_law.neo_hookean.mu", 6),
    ("expression-unknown-symbol", _sub(P, '"1 + 1.9e-5*t"', '"1 + 1.9e-5*T"'),
     "growth.plus.stretch", 21),
    ("bad-scheme", _sub(P, "scheme: legendre", "scheme: gauss"), "solve.scheme", 25),
    ("degree-10", _sub(P, "degree: 4", "degree: 10"), "solve.degree", 25),
    ("intrinsic-in-line", _sub(L, "    length: 0.9\n", "    length: 0.9\n    intrinsic: {u2: 1.0}\n"),
     "rods.plus.intrinsic", 9),
    ("moment-in-line", L + "loads: {moment: 1.0}\n", "loads.moment", 15),
    ("polar-angle-in-planar", _sub(P, "  centreline: diagonal\n",
                                   "  centreline: diagonal\n  polar_angle: {minus: 0.1}\n"),
     "attachment.polar_angle", 18),
    ("duplicate-key", _sub(L, "    length: 0.9\n", "    length: 0.9\n    length: 0.8\n"),
     "rods.plus.length", 9),
    ("stiffness-and-section", _sub(P, "    material: {youngs_modulus: 1.0e+5}\n",
                                   "    material: {youngs_modulus: 1.0e+5}\n"
                                   "    stiffness: {stretch: 1.0}\n"), "rods.plus", 12),
    ("fung-without-nu", _sub(L, "{fung: {mu: 0.01, nu: 2}}", "{fung: {mu: 0.01}}"),
     "rods.plus.tension_law.fung", 9),
    ("boolean-as-string", _sub(S, "inextensible: true", "inextensible: 'true'"),
     "rods.minus.inextensible", 6),
    ("boolean-yes", _sub(S, "inextensible: true", "inextensible: yes"),
     "rods.minus.inextensible", 6),
    ("both-inextensible-line", _sub(_sub(L, "    length: 1.0\n", "    length: 1.0\n    inextensible: true\n"),
                                    "    length: 0.9\n", "    length: 0.9\n    inextensible: true\n"),
     "inextensible", 10),
    ("planar-missing-distance", _sub(P, "  distance: 0.4\n", ""), "attachment", 14),
    ("planar-missing-bend", _sub(P, "    section: {shape: rectangle, width: 10.0, thickness: 0.5}\n"
                                    "    material: {youngs_modulus: 1.0e+5}\n",
                                 "    stiffness: {stretch: 1.0}\n"), "rods.plus", 10),
    ("spatial-missing-twist", _sub(S, "bend_ratio: 1.0, twist_ratio: 0.6667}\n"
                                      "    intrinsic: {u1: 0.0, u2: 0.9, u3: 0.0}\nattachment",
                                   "bend_ratio: 1.0}\n    intrinsic: {u1: 0.0, u2: 0.9, u3: 0.0}\nattachment"),
     "rods.plus", 9),
    ("centreline-out-of-range", _sub(P, "centreline: diagonal", "centreline: 1.5"),
     "attachment.centreline", 17),
    ("mesh-not-increasing", _sub(P, "intervals: 40", "mesh: [0, 0.5, 0.4, 1]"), "solve.mesh[2]", 25),
    ("mesh-bad-end", _sub(P, "intervals: 40", "mesh: [0, 0.5, 0.9]"), "solve.mesh[2]", 25),
    ("tolerance-zero", _sub(P, "tolerance: 1.0e-10", "tolerance: 0"), "solve.tolerance", 25),
    ("samples-one", P + "outputs: {samples: 1}\n", "outputs.samples", 26),
    ("max-iter-zero", _sub(P, "intervals: 40", "max_iter: 0"), "solve.max_iter", 25),
    ("nu-negative-poisson", _sub(P, "{youngs_modulus: 1.0e+5}", "{youngs_modulus: 1.0e+5, poisson_ratio: 0.7}"),
     "rods.plus.material.poisson_ratio", 13),
    ("fung-negative-nu", _sub(L, "nu: 2", "nu: -1"), "rods.plus.tension_law.fung.nu", 9),
    ("closed-in-line", _sub(L, "boundary:\n  start: fixed\n  end: {force: 0.001}\n", "boundary: closed\n"),
     "boundary", 12),
    ("line-end-both", _sub(L, "{force: 0.001}", "{force: 0.001, position: 1.0}"), "boundary.end", 14),
    ("planar-force-wrong-length", _sub(P, "end: free", "end: {force: [1.0, 2.0, 3.0]}"),
     "boundary.end.force", 24),
    ("expression-syntax", _sub(P, '"1 + 1.9e-5*t"', '"1 + * t"'), "growth.plus.stretch", 21),
    ("expression-import", _sub(P, '"1 + 1.9e-5*t"', "\"__import__('os')\""), "growth.plus.stretch", 21),
    ("unknown-top-key", P + "solver: {degree: 3}\n", "solver", 26),
    ("rods-extra-rod", _sub(L, "attachment:", "  middle: {length: 1.0}\nattachment:"), "rods.middle", 10),
    ("annulus-inner-ge-outer", _sub(P, "{shape: rectangle, width: 10.0, thickness: 0.5}",
                                    "{shape: annulus, inner: 2.0, outer: 1.0}"), "rods.plus.section.inner", 12),
    ("section-without-material", _sub(P, "    material: {youngs_modulus: 1.0e+5}\n", ""), "rods.plus", 10),
    ("material-without-section", _sub(P, "    section: {shape: rectangle, width: 10.0, thickness: 0.5}\n", ""),
     "rods.plus", 10),
    ("yaml-syntax", _sub(L, "  end: {force: 0.001}", "  end: {force: 0.001"), "", None),
    ("document-not-mapping", "- 1\n- 2\n", "", 1),
    ("bend2-and-ratio", _sub(S, "{bend: 1.0, bend_ratio: 1.0, twist_ratio: 0.6667}",
                             "{bend: 1.0, bend_ratio: 1.0, bend2: 2.0, twist_ratio: 0.6667}"),
     "rods.minus.stiffness.bend2", 7),
    ("neo-hookean-without-mu-or-stretch", _sub(L, "{neo_hookean: {mu: 1.0}}", "neo_hookean"),
     "rods.minus.tension_law", 6),
    ("thermal-growth-negative", _sub(P, 'minus: {stretch: "1 + 1.2e-5*t"}', "minus: {thermal: -0.05}"),
     "growth.minus.thermal", 20),
]


def _ends(start: str, end: str, extra: str = "") -> str:
    """The spatial reference scene with other ends (all on line 18) and solve.branches: one."""
    return _sub(S, "boundary: {start: free, end: free}\nsolve: {branches: all}\n",
                f"boundary: {{start: {start}, end: {end}}}\nsolve: {{branches: one}}\n{extra}")


# 3D end conditions (issue 14): held frames, pins, the rotation gauge's conditions
CASES += [
    ("spatial-end-tangent-without-chord", _ends("clamped", "{position: [0, 0, 18], tangent: [0, 0, 1]}"),
     "boundary.end", 18),
    ("spatial-end-chord-not-orthogonal",
     _ends("clamped", "{position: [0, 0, 18], tangent: [0, 0, 1], chord: [1, 0, 0.1]}"), "boundary.end.chord", 18),
    ("spatial-end-chord-zero", _ends("clamped", "{position: [0, 0, 18], tangent: [0, 0, 1], chord: [0, 0, 0]}"),
     "boundary.end.chord", 18),
    ("spatial-end-twist-and-moment", _ends("clamped", "{position: [0, 0, 18], twist: 0.1, moment: [0, 0, 1]}"),
     "boundary.end.moment", 18),
    ("spatial-end-rotation-and-vectors",
     _ends("clamped", "{position: [0, 0, 18], rotation: [0, 0, 0], tangent: [0, 0, 1], chord: [1, 0, 0]}"),
     "boundary.end.tangent", 18),
    ("spatial-end-rotation-wrong-length", _ends("clamped", "{position: [0, 0, 18], rotation: [0, 1]}"),
     "boundary.end.rotation", 18),
    ("spatial-end-twist-not-a-number", _ends("clamped", "{position: [0, 0, 18], twist: [1]}"),
     "boundary.end.twist", 18),
    ("spatial-clamped-end-without-position", _ends("clamped", "clamped"), "boundary.end.position", 18),
    ("spatial-pins-at-one-point", _ends("pinned", "{position: [0, 0, 0]}"), "boundary.end.position", 18),
    ("spatial-pin-and-free-end", _ends("pinned", "free"), "boundary.end", 18),
    ("spatial-pins-unbalanced-moments", _ends("pinned", "{position: [0, 0, 17], moment: [0, 0, 0.1]}"),
     "boundary.end.moment", 18),
    ("spatial-frames-without-position", _ends("{rotation: [0, 0, 0]}", "{force: [0, 0, 0.1], twist: 0.2}"),
     "boundary", 18),
    ("spatial-slide-without-position", _ends("clamped", "{slide: {axis: [0, 0, 1], force: 0.1}}"),
     "boundary.end.position", 18),
    ("spatial-slide-zero-axis", _ends("clamped", "{position: [0, 0, 18], slide: {axis: [0, 0, 0], force: 0.1}}"),
     "boundary.end.slide.axis", 18),
    ("spatial-slide-and-force", _ends("clamped", "{position: [0, 0, 18], slide: {axis: [0, 0, 1]}, force: [0, 0, 1]}"),
     "boundary.end.force", 18),
    ("spatial-slide-without-frame", _ends("pinned", "{position: [0, 0, 18], slide: {axis: [0, 0, 1], force: 0.1}}"),
     "boundary.end.slide", 18),
    ("planar-ring-turns-zero", _sub(P, "boundary:\n  start: clamped\n  end: free\n",
                                    "boundary: {closed: {turns: 0}}\n"),
     "boundary.closed.turns", 22),
    ("planar-ring-unknown-key", _sub(P, "boundary:\n  start: clamped\n  end: free\n",
                                     "boundary: {closed: {turn: 1}}\n"),
     "boundary.closed.turn", 22),
    ("planar-ring-twists", _sub(P, "boundary:\n  start: clamped\n  end: free\n", "boundary: {closed: {twists: 1}}\n"),
     "boundary.closed.twists", 22),
    ("spatial-ring-with-loads", _sub(S, "boundary: {start: free, end: free}\nsolve: {branches: all}\n",
                                     "boundary: closed\nloads: {force: [0, 0.1, 0]}\n"), "loads", 19),
    ("spatial-promote-end-rotation", _ends("clamped", "{position: [0, 0, 18], rotation: [0, 0.1, 0]}",
                                           "parameters: {'boundary.end.rotation[1]': null}\n"),
     "parameters", 20),
]


# Overrides (CLI --set) that must fail with source '<--set>':
# (id, yaml_text, overrides, expected_keypath_substring).
SET_CASES = [
    ("bad-set-path", P, ["solve.intervls=80"], "solve.intervls"),
    ("bad-set-parent", P, ["solv.intervals=80"], "solv"),
    ("bad-set-value", P, ["solve.intervals=0"], "solve.intervals"),
    ("bad-set-through-string", P, ["boundary.start.force=1"], "boundary.start"),
    ("bad-set-syntax", P, ["solve intervals=3"], "solve intervals"),
    ("bad-set-no-equals", P, ["no_equals_sign"], "no_equals_sign"),
    ("bad-set-index", P, ["boundary.end={force: [1, 2]}", "boundary.end.force[5]=1"],
     "boundary.end.force[5]"),
    ("bad-set-yaml", P, ["solve.degree=[1, 2"], "solve.degree"),
    ("bad-set-model-rule", L, ["rods.minus.intrinsic={u2: 1}"], "rods.minus.intrinsic"),
]

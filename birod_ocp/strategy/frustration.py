"""The frustration path of the deflated search (issue 22, strategy/deflation.py): a birod's
intrinsic curvatures and growth stretches as functions of one NLP parameter lam_u.

    uhat^+-(lam_u) = lam_u uhat^+-,      gamma^+-(lam_u) = 1 + lam_u (gamma^+- - 1)

so lam_u = 1 is the scene's own equations and lam_u -> 0 the unfrustrated birod (straight,
stress-free sub-rods of equal rest length), whose equilibrium is unique but for the glue's
neutral angle. What a frustrated birod's equilibria are made of is born along lam_u: in a
homogeneous 3D birod the helices at the hill/M transition of V(theta) (Sec. 7.3, (7.8)) and the
k-oscillating states where the wavenumber of small oscillations about the planar state reaches
k pi / L0; each a pitchfork on a branch already followed, where its stability index rises
(the defcon idea: Farrell, Beentjes & Birkisson 2016). Nothing else of the scene (moduli, loads,
lengths at the scene's growth, ends) is changed, and nothing here knows which states exist.
"""
from __future__ import annotations

import dataclasses

from ..expr import Expr, parameter

__all__ = ["FRUSTRATION", "frustration_scene", "frustration_problem"]

FRUSTRATION = "deflation.frustration"  # the NLP parameter lam_u (scene value 1)


def _zero(e) -> bool:
    return e is None or (isinstance(e, Expr) and e.is_constant and e.value == 0.0) or \
        (not isinstance(e, Expr) and float(e) == 0.0)


def _one(e) -> bool:
    return e is None or (isinstance(e, Expr) and e.is_constant and e.value == 1.0) or \
        (not isinstance(e, Expr) and float(e) == 1.0)


def frustration_scene(scene):
    """(scene', frustrated): `scene` with every non-zero intrinsic curvature component and every
    growth stretch other than 1 written as a function of the NLP parameter FRUSTRATION (module
    doc), its solves not assessed (solve.stability off); frustrated is False (and scene' unchanged)
    when there is none."""
    data = scene.data
    lam = parameter(FRUSTRATION, 1.0)
    frustrated = False
    for side in ("minus", "plus"):
        ex = data["rods"][side].get("intrinsic") or {}
        for comp, e in ex.items():
            if not _zero(e):
                ex[comp] = lam * e
                frustrated = True
        gr = (data.get("growth") or {}).get(side)
        if isinstance(gr, dict) and not _one(gr.get("stretch")):
            gr["stretch"] = 1.0 + lam * (gr["stretch"] - 1.0)
            frustrated = True
    if not frustrated:
        return scene, False
    data["parameters"]["symbols"][FRUSTRATION] = 1.0
    # no assessment with eigenvalues on each solve of the path (Problem.finish): its points' index is
    # an inertia count (strategy/deflation.py path_index) and modes are asked for where needed.
    # Measured (Fig. 15, 60 intervals): the assessments of the walks' warm solves were half the search
    data["solve"]["stability"] = "off"
    return dataclasses.replace(scene, _data=data), True


def frustration_problem(problem):
    """The frustration NLP of `problem`'s scene as a Problem like it (on its mesh), or None when
    the scene has no frustration to vary."""
    fscene, frustrated = frustration_scene(problem.scene)
    return type(problem)(fscene, mesh=problem.solver.tr.mesh) if frustrated else None

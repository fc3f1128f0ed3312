"""birod_ocp: growing birods (Moulton, Lessinnes, Goriely: Morphoelastic rods Part II) as CasADi
direct-collocation NLPs solved by IPOPT.

Layers: scene (validated YAML) -> model (line / planar / spatial physics) -> transcription
(collocation scheme) -> solve (IPOPT, honest result) -> post (files, figures).
"""
__version__ = "0.1.0"


def __getattr__(name):  # lazy public API, keeps `import birod_ocp` light
    if name in ("load_scenes", "load_scene_text"):
        from . import scene

        return getattr(scene, name)
    if name in ("Problem", "solve_scene"):
        from . import problem

        return getattr(problem, name)
    if name == "SceneError":
        from .errors import SceneError

        return SceneError
    raise AttributeError(name)


__all__ = ["load_scenes", "load_scene_text", "Problem", "solve_scene", "SceneError"]
